#include "particle_organ_model/core/geometry/bvh.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"

using namespace particle_organ_model::core;

namespace {

// Brute force: minimise over a fine barycentric grid plus the exact edge projections.
double bruteDistanceToTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  double best = std::numeric_limits<double>::infinity();
  auto seg = [&](const Vec3& s, const Vec3& e) {
    const Vec3 d = e - s;
    double t = d.squaredNorm() > 0 ? (p - s).dot(d) / d.squaredNorm() : 0.0;
    t = std::min(1.0, std::max(0.0, t));
    best = std::min(best, (s + t * d - p).norm());
  };
  seg(a, b);
  seg(b, c);
  seg(c, a);
  const Vec3 n = (b - a).cross(c - a);
  if (n.squaredNorm() > 0) {
    const Vec3 u = n.normalized();
    const Vec3 q = p - u * u.dot(p - a);
    // q inside the triangle?
    const double w0 = (b - a).cross(q - a).dot(n), w1 = (c - b).cross(q - b).dot(n),
                 w2 = (a - c).cross(q - c).dot(n);
    if (w0 >= 0 && w1 >= 0 && w2 >= 0) best = std::min(best, (q - p).norm());
  }
  return best;
}

TEST(Bvh, ClosestPointOnTriangleMatchesBruteForce) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int i = 0; i < 20000; ++i) {
    const Vec3 a(g(rng), g(rng), g(rng)), b(g(rng), g(rng), g(rng)), c(g(rng), g(rng), g(rng));
    const Vec3 p(2 * g(rng), 2 * g(rng), 2 * g(rng));
    TriangleFeature f;
    const Vec3 q = closestPointOnTriangle(p, a, b, c, &f);
    ASSERT_NEAR((q - p).norm(), bruteDistanceToTriangle(p, a, b, c), 1e-9) << i;
    switch (f) {
      case TriangleFeature::kVertex0:
        EXPECT_EQ(q, a);
        break;
      case TriangleFeature::kVertex1:
        EXPECT_EQ(q, b);
        break;
      case TriangleFeature::kVertex2:
        EXPECT_EQ(q, c);
        break;
      default:
        break;
    }
  }
}

TEST(Bvh, ClosestPointFeatures) {
  const Vec3 a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  TriangleFeature f;
  EXPECT_TRUE(closestPointOnTriangle(Vec3(0.2, 0.2, 1), a, b, c, &f).isApprox(Vec3(0.2, 0.2, 0)));
  EXPECT_EQ(f, TriangleFeature::kFace);
  EXPECT_EQ(closestPointOnTriangle(Vec3(-1, -1, 0), a, b, c, &f), a);
  EXPECT_EQ(f, TriangleFeature::kVertex0);
  EXPECT_EQ(closestPointOnTriangle(Vec3(0.5, -1, 0), a, b, c, &f), Vec3(0.5, 0, 0));
  EXPECT_EQ(f, TriangleFeature::kEdge01);
  EXPECT_TRUE(closestPointOnTriangle(Vec3(1, 1, 0), a, b, c, &f).isApprox(Vec3(0.5, 0.5, 0)));
  EXPECT_EQ(f, TriangleFeature::kEdge12);
  EXPECT_EQ(closestPointOnTriangle(Vec3(-1, 0.5, 3), a, b, c, &f), Vec3(0, 0.5, 0));
  EXPECT_EQ(f, TriangleFeature::kEdge20);
  // A degenerate triangle returns a finite point.
  const Vec3 q = closestPointOnTriangle(Vec3(0.3, 1, 0), a, b, Vec3(2, 0, 0), &f);
  EXPECT_TRUE(q.allFinite());
}

TEST(Bvh, ClosestEqualsBruteForceOnRandomPoints) {
  const TriangleMesh meshes[] = {makeTorus(0.1, 0.03, 64, 24), makeIcosphere(1.0, 3),
                                 makeBox(Vec3(0, 0, 0), Vec3(1, 2, 3), 5)};
  std::mt19937_64 rng(7);
  for (const TriangleMesh& m : meshes) {
    const TriangleBvh bvh(m);
    const Aabb box = boundingBox(m);
    const Vec3 pad = box.size();
    for (int i = 0; i < 1000; ++i) {
      const Vec3 p = pom_test::randomPoint(rng, box.min - pad, box.max + pad);
      double best = std::numeric_limits<double>::infinity();
      for (const Triangle& t : m.triangles) {
        const Vec3 q =
            closestPointOnTriangle(p, m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]);
        best = std::min(best, (q - p).squaredNorm());
      }
      const ClosestTriangleHit hit = bvh.closest(p);
      ASSERT_NEAR(hit.distance_sq, best, 1e-14 * (1 + best));
      ASSERT_GE(hit.triangle, 0);
      const Triangle& t = m.triangles[hit.triangle];
      const Vec3 q =
          closestPointOnTriangle(p, m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]);
      EXPECT_NEAR((q - hit.point).norm(), 0.0, 1e-12);
    }
  }
}

TEST(Bvh, ClosestWithinRespectsTheRadius) {
  const TriangleMesh m = makeIcosphere(1.0, 2);
  const TriangleBvh bvh(m);
  EXPECT_EQ(bvh.closestWithin(Vec3(3, 0, 0), 1.0).triangle, -1);
  EXPECT_GE(bvh.closestWithin(Vec3(3, 0, 0), 4.1).triangle, 0);
}

TEST(Bvh, HierarchicalWindingNumberMatchesExactSum) {
  const TriangleMesh m = makeTorus(0.1, 0.04, 96, 32);
  const TriangleBvh bvh(m);
  std::mt19937_64 rng(3);
  const Aabb box = boundingBox(m);
  double max_err = 0.0, max_err3 = 0.0, max_err4 = 0.0;
  for (int i = 0; i < 300; ++i) {
    const Vec3 p = pom_test::randomPoint(rng, box.min * 1.5, box.max * 1.5);
    const double exact = windingNumberBruteForce(m, p);
    const double fast = bvh.windingNumber(p, 2.0);
    max_err = std::max(max_err, std::abs(exact - fast));
    max_err3 = std::max(max_err3, std::abs(exact - bvh.windingNumber(p, 3.0)));
    max_err4 = std::max(max_err4, std::abs(exact - bvh.windingNumber(p, 4.0)));
    EXPECT_NEAR(bvh.windingNumber(p, 1e6), exact, 1e-9) << "beta large: exact";
  }
  std::printf("winding number max error: beta 2 %g, beta 3 %g, beta 4 %g\n", max_err, max_err3,
              max_err4);
  // Measured 0.023, 0.0098, 0.0044: the error falls like beta^-2 and never flips an inside test.
  EXPECT_LT(max_err, 0.035);
  EXPECT_LT(max_err3, 0.5 * max_err);
  EXPECT_LT(max_err4, 0.5 * max_err3);
}

TEST(Bvh, RefusesBadMeshes) {
  EXPECT_THROW(TriangleBvh(TriangleMesh{}), InvalidArgument);
  TriangleMesh m;
  m.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0)};
  m.triangles = {{0, 1, 2}};
  EXPECT_THROW(TriangleBvh bvh(m), InvalidArgument);
}

TEST(Bvh, ManyCoincidentTrianglesStillBuild) {
  // All centroids equal: the builder must fall back to splitting the list.
  TriangleMesh m;
  m.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  for (int i = 0; i < 1000; ++i) m.triangles.push_back({0, 1, 2});
  const TriangleBvh bvh(m);
  EXPECT_NEAR(bvh.closest(Vec3(0.2, 0.2, 1)).distance_sq, 1.0, 1e-12);
}

}  // namespace
