#include "particle_organ_model/core/mesh/mesh_boundary.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"

using namespace particle_organ_model::core;

namespace {

MeshValidationOptions metres() { return MeshValidationOptions{}; }

// Closed form signed distance of an axis-aligned box and its gradient.
double sdBox(const Vec3& p, const Vec3& lo, const Vec3& hi, Vec3* grad) {
  const Vec3 c = 0.5 * (lo + hi), h = 0.5 * (hi - lo);
  const Vec3 d = p - c;
  const Vec3 q = d.cwiseAbs() - h;
  const Vec3 qp = q.cwiseMax(0.0);
  const double outside = qp.norm();
  if (outside > 0) {
    *grad = qp.cwiseProduct(d.cwiseSign()) / outside;
    return outside;
  }
  int axis;
  const double m = q.maxCoeff(&axis);
  *grad = Vec3::Zero();
  (*grad)[axis] = d[axis] >= 0 ? 1.0 : -1.0;
  return m;
}

// Maximum distance between an inscribed convex tessellated sphere and the sphere.
double sphereHausdorff(const TriangleMesh& m, const Vec3& centre, double r) {
  double min_plane = r;
  for (const Triangle& t : m.triangles) {
    const Vec3 n =
        triangleAreaVector2(m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]).normalized();
    min_plane = std::min(min_plane, n.dot(m.vertices[t[0]] - centre));
  }
  return r - min_plane;
}

TEST(MeshBoundary, BoxDistanceAndNormalMatchClosedForm) {
  const Vec3 lo(-0.02, 0.01, -0.03), hi(0.05, 0.04, 0.0);
  MeshBoundary b(makeBox(lo, hi, 4), "box", metres());
  EXPECT_FALSE(b.usesWindingNumber());
  EXPECT_NEAR(b.volume(), 0.07 * 0.03 * 0.03, 1e-15);
  std::mt19937_64 rng(11);
  for (int i = 0; i < 20000; ++i) {
    const Vec3 p = pom_test::randomPoint(rng, lo - Vec3::Constant(0.05), hi + Vec3::Constant(0.05));
    Vec3 grad;
    const double expected = sdBox(p, lo, hi, &grad);
    ASSERT_NEAR(b.signedDistance(p), expected, 1e-12) << p.transpose();
    EXPECT_EQ(b.inside(p), expected < 0.0);
    Vec3 c, n;
    b.closestPoint(p, &c, &n);
    EXPECT_NEAR((c - p).norm(), std::abs(expected), 1e-12);
    if (std::abs(expected) > 1e-6) {
      // The gradient is ambiguous only on the medial axis (a measure-zero set).
      if ((n - grad).norm() > 1e-6) {
        // On the medial axis of an inside point, any of the tied faces is right.
        EXPECT_LT(expected, 0.0);
        EXPECT_NEAR(std::abs(n.dot(grad)), 0.0, 1e-6);
      }
    }
    EXPECT_NEAR(n.norm(), 1.0, 1e-12);
  }
}

TEST(MeshBoundary, BoxSignIsRightAtEdgesAndCorners) {
  // Points whose closest feature is an edge or a vertex: the pseudo-normal decides.
  MeshBoundary b(makeBox(Vec3(0, 0, 0), Vec3(1, 1, 1), 1), "cube", metres());
  EXPECT_NEAR(b.signedDistance(Vec3(1.1, 1.1, 0.5)), std::sqrt(0.02), 1e-12);
  EXPECT_NEAR(b.signedDistance(Vec3(1.1, 1.1, 1.1)), std::sqrt(0.03), 1e-12);
  EXPECT_NEAR(b.signedDistance(Vec3(-0.1, -0.1, -0.1)), std::sqrt(0.03), 1e-12);
  EXPECT_NEAR(b.signedDistance(Vec3(0.5, 0.5, 0.5)), -0.5, 1e-12);
  EXPECT_NEAR(b.signedDistance(Vec3(0.9, 0.9, 0.9)), -0.1, 1e-12);
  EXPECT_DOUBLE_EQ(b.signedDistance(Vec3(1, 0.5, 0.5)), 0.0);
  Vec3 c, n;
  b.closestPoint(Vec3(1, 0.5, 0.5), &c, &n);
  EXPECT_TRUE(n.isApprox(Vec3::UnitX(), 1e-12));
  b.closestPoint(Vec3(1, 1, 1), &c, &n);  // a corner: the angle-weighted pseudo-normal
  EXPECT_TRUE(n.isApprox(Vec3(1, 1, 1).normalized(), 1e-12));
}

TEST(MeshBoundary, SphereDistanceInsideAndNormals) {
  const Vec3 centre(0.01, -0.02, 0.03);
  const double r = 0.05;
  const TriangleMesh m = makeIcosphere(r, 4, centre);
  const double h = sphereHausdorff(m, centre, r);
  MeshBoundary b(m, "sphere", metres());
  std::mt19937_64 rng(5);
  int checked = 0;
  for (int i = 0; i < 20000; ++i) {
    const Vec3 p =
        pom_test::randomPoint(rng, centre - Vec3::Constant(2 * r), centre + Vec3::Constant(2 * r));
    const double exact = (p - centre).norm() - r;
    ASSERT_NEAR(b.signedDistance(p), exact, h + 1e-12) << p.transpose();
    if (std::abs(exact) > h) {
      ++checked;
      ASSERT_EQ(b.inside(p), exact < 0.0);
    }
    if (std::abs(exact) > 0.2 * r) {
      Vec3 c, n;
      b.closestPoint(p, &c, &n);
      // Outward normal close to radial: angle error bounded by the facet size.
      EXPECT_GT(n.dot((p - centre).normalized()), std::cos(0.1)) << p.transpose();
    }
  }
  EXPECT_GT(checked, 19000);
}

TEST(MeshBoundary, TorusInsideMatchesAnalyticShape) {
  const double R = 0.08, rr = 0.03;
  const int M = 128, N = 48;
  MeshBoundary b(makeTorus(R, rr, M, N), "torus", metres());
  EXPECT_EQ(b.report().genus, 1);
  const double h = 2.0 * ((R + rr) * (1 - std::cos(M_PI / M)) + rr * (1 - std::cos(M_PI / N)));
  std::mt19937_64 rng(9);
  int checked = 0;
  for (int i = 0; i < 20000; ++i) {
    const Vec3 p = pom_test::randomPoint(rng, Vec3(-0.12, -0.12, -0.04), Vec3(0.12, 0.12, 0.04));
    const double q = std::hypot(p.x(), p.y()) - R;
    const double exact = std::hypot(q, p.z()) - rr;
    ASSERT_NEAR(b.signedDistance(p), exact, h) << p.transpose();
    if (std::abs(exact) > h) {
      ++checked;
      ASSERT_EQ(b.inside(p), exact < 0.0) << p.transpose();
    }
  }
  EXPECT_GT(checked, 19000);
}

TEST(MeshBoundary, OpenMeshUsesWindingNumber) {
  // A sphere with 3 triangles missing: small holes. Inside must still be right away from them.
  TriangleMesh m = makeIcosphere(1.0, 3);
  m.triangles.erase(m.triangles.begin() + 10, m.triangles.begin() + 13);
  MeshBoundary b(m, "holed", metres());
  EXPECT_TRUE(b.usesWindingNumber());
  EXPECT_FALSE(b.report().closed);
  EXPECT_FALSE(b.report().warnings.empty());
  EXPECT_TRUE(b.inside(Vec3(0, 0, 0)));
  EXPECT_TRUE(b.inside(Vec3(0.5, 0.3, -0.2)));
  EXPECT_FALSE(b.inside(Vec3(1.5, 0, 0)));
  EXPECT_LT(b.signedDistance(Vec3(0.1, 0.2, 0.3)), 0.0);
  EXPECT_GT(b.signedDistance(Vec3(0, 0, 1.3)), 0.0);
  EXPECT_NEAR(b.windingNumber(Vec3(0, 0, 0)), windingNumberBruteForce(b.mesh(), Vec3::Zero()),
              0.06);
}

TEST(MeshBoundary, InsideAgreesWithTheSignOfTheDistance) {
  // Closed mesh: inside() (winding number) and signedDistance (pseudo-normals) must agree,
  // also very close to the surface.
  MeshBoundary b(makeTorus(0.08, 0.03, 96, 32), "torus", metres());
  std::mt19937_64 rng(21);
  std::normal_distribution<double> g(0.0, 1.0);
  const auto samples = b.sampleSurface(3000, 4);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    for (double eps : {1e-3, 1e-5, 1e-8}) {
      const Vec3 p = samples[i] + eps * Vec3(g(rng), g(rng), g(rng));
      const double sd = b.signedDistance(p);
      if (sd == 0.0) continue;
      ASSERT_EQ(b.inside(p), sd < 0.0) << p.transpose() << " sd " << sd;
    }
  }
}

TEST(MeshBoundary, NonFiniteQueryIsRefused) {
  MeshBoundary b(makeIcosphere(1.0, 1), "s", metres());
  EXPECT_THROW(b.signedDistance(Vec3(std::nan(""), 0, 0)), InvalidArgument);
  EXPECT_THROW(b.inside(Vec3(0, INFINITY, 0)), InvalidArgument);
}

TEST(MeshBoundary, UnusableMeshThrowsMeshDefect) {
  TriangleMesh flat;
  flat.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  flat.triangles = {{0, 1, 2}};
  try {
    MeshBoundary b(flat, "flat.stl", metres());
    FAIL() << "expected MeshDefect";
  } catch (const MeshDefect& e) {
    EXPECT_NE(std::string(e.what()).find("flat.stl"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("zero volume"), std::string::npos);
  }
}

TEST(MeshBoundary, SampleSurfaceLiesOnTheSurface) {
  MeshBoundary b(makeBox(Vec3(0, 0, 0), Vec3(1, 2, 3), 2), "box", metres());
  const auto pts = b.sampleSurface(500, 42);
  ASSERT_EQ(pts.size(), 500u);
  for (const Vec3& p : pts) EXPECT_NEAR(b.signedDistance(p), 0.0, 1e-12);
  EXPECT_EQ(pts, b.sampleSurface(500, 42));
}

TEST(MeshBoundary, CavityStaysACavity) {
  // A hollow ball: outer sphere outward, inner sphere inward. Points in the shell are inside.
  TriangleMesh outer = makeIcosphere(1.0, 3);
  TriangleMesh inner = makeIcosphere(0.5, 3);
  flipTriangles(&inner);
  const Index base = static_cast<Index>(outer.vertices.size());
  for (const Vec3& v : inner.vertices) outer.vertices.push_back(v);
  for (Triangle t : inner.triangles)
    outer.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  MeshBoundary b(outer, "shell", metres());
  EXPECT_FALSE(b.report().flipped);
  EXPECT_EQ(b.report().components, 2u);
  EXPECT_FALSE(b.inside(Vec3(0, 0, 0)));
  EXPECT_TRUE(b.inside(Vec3(0.75, 0, 0)));
  EXPECT_NEAR(b.signedDistance(Vec3(0, 0, 0)), 0.5, 0.01);
  EXPECT_NEAR(b.volume(), 4.0 / 3.0 * M_PI * (1.0 - 0.125), 0.1);
}

}  // namespace
