#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"

using namespace particle_organ_model::core;

namespace {

// Exact volume and area of the inscribed polyhedra are not closed forms for a UV sphere, but the
// error of an inscribed tessellation with edge angle h is O(h^2): check the bound and that halving
// h divides the error by about 4.
TEST(TriangleMeshOps, IcosphereVolumeAndAreaConvergeQuadratically) {
  const double r = 0.05;
  const double v_exact = 4.0 / 3.0 * M_PI * r * r * r, a_exact = 4.0 * M_PI * r * r;
  double prev_ev = 0.0, prev_ea = 0.0;
  for (int level = 2; level <= 5; ++level) {
    const TriangleMesh m = makeIcosphere(r, level);
    const double ev = (v_exact - signedVolume(m)) / v_exact;
    const double ea = (a_exact - surfaceArea(m)) / a_exact;
    EXPECT_GT(ev, 0.0) << "an inscribed polyhedron has less volume";
    EXPECT_GT(ea, 0.0);
    // Edge angle about 1.1 / 2^level rad; relative volume error about h^2 / 2.
    const double h = 1.107 / std::pow(2.0, level);
    EXPECT_LT(ev, 0.5 * h * h) << "level " << level;
    if (prev_ev > 0.0) {
      EXPECT_NEAR(prev_ev / ev, 4.0, 0.6) << "level " << level;
      EXPECT_NEAR(prev_ea / ea, 4.0, 0.6) << "level " << level;
    }
    prev_ev = ev;
    prev_ea = ea;
  }
}

TEST(TriangleMeshOps, UvSphereVolumeMatchesClosedForm) {
  // A UV sphere is a stack of bands: each band between polar angles t0, t1 over slices s is
  // exactly computable, but simpler: the error must shrink as O(1/n^2) with stacks = slices / 2 =
  // n.
  const double r = 2.0;
  const double v_exact = 4.0 / 3.0 * M_PI * r * r * r;
  double prev = 0.0;
  for (int n : {8, 16, 32, 64}) {
    const TriangleMesh m = makeUvSphere(r, n, 2 * n);
    const double e = (v_exact - signedVolume(m)) / v_exact;
    EXPECT_GT(e, 0.0);
    EXPECT_LT(e, 10.0 / (n * n));
    if (prev > 0.0) {
      EXPECT_NEAR(prev / e, 4.0, 0.5);
    }
    prev = e;
  }
}

TEST(TriangleMeshOps, TorusVolumeAndArea) {
  const double R = 0.1, rr = 0.03;
  const double v_exact = 2.0 * M_PI * M_PI * R * rr * rr, a_exact = 4.0 * M_PI * M_PI * R * rr;
  double prev = 0.0;
  for (int n : {16, 32, 64, 128}) {
    const TriangleMesh m = makeTorus(R, rr, 2 * n, n);
    const double ev = std::abs(v_exact - signedVolume(m)) / v_exact;
    const double ea = std::abs(a_exact - surfaceArea(m)) / a_exact;
    EXPECT_LT(ev, 20.0 / (n * n)) << n;
    EXPECT_LT(ea, 20.0 / (n * n)) << n;
    if (prev > 0.0) {
      EXPECT_NEAR(prev / ev, 4.0, 0.6) << n;
    }
    prev = ev;
  }
}

TEST(TriangleMeshOps, BoxIsExact) {
  for (int n : {1, 3, 7}) {
    const TriangleMesh m = makeBox(Vec3(-1, 2, 3), Vec3(2, 4, 3.5), n);
    EXPECT_NEAR(signedVolume(m), 3.0 * 2.0 * 0.5, 1e-12);
    EXPECT_NEAR(surfaceArea(m), 2.0 * (3 * 2 + 2 * 0.5 + 3 * 0.5), 1e-12);
    EXPECT_EQ(m.triangles.size(), static_cast<std::size_t>(12 * n * n));
    EXPECT_EQ(m.vertices.size(), static_cast<std::size_t>(6 * n * n + 2));  // V = F/2 + 2
  }
}

TEST(TriangleMeshOps, SignedVolumeIndependentOfReferenceWhenClosed) {
  const TriangleMesh m = makeTorus(1.0, 0.4, 24, 12, Vec3(5, -3, 2));
  EXPECT_NEAR(signedVolume(m), signedVolume(m, Vec3(100, 20, -7)), 1e-9);
}

TEST(TriangleMeshOps, FlipNegatesVolume) {
  TriangleMesh m = makeIcosphere(1.0, 2);
  const double v = signedVolume(m);
  flipTriangles(&m);
  EXPECT_NEAR(signedVolume(m), -v, 1e-12);
}

TEST(TriangleMeshOps, WeldMergesUnsharedVertices) {
  const TriangleMesh shared = makeIcosphere(1.0, 2);
  TriangleMesh soup;
  for (const Triangle& t : shared.triangles) {
    const Index base = static_cast<Index>(soup.vertices.size());
    for (Index v : t) soup.vertices.push_back(shared.vertices[v]);
    soup.triangles.push_back({base, base + 1, base + 2});
  }
  const std::size_t removed = weldVertices(&soup, 1e-9);
  EXPECT_EQ(soup.vertices.size(), shared.vertices.size());
  EXPECT_EQ(removed, 3 * shared.triangles.size() - shared.vertices.size());
  // Within tolerance, not beyond.
  TriangleMesh two;
  two.vertices = {Vec3(0, 0, 0), Vec3(1e-10, 0, 0), Vec3(1e-6, 0, 0)};
  EXPECT_EQ(weldVertices(&two, 1e-9), 1u);
  EXPECT_EQ(two.vertices.size(), 2u);
}

TEST(TriangleMeshOps, RemoveUnreferenced) {
  TriangleMesh m;
  m.vertices = {Vec3(0, 0, 0), Vec3(9, 9, 9), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  m.triangles = {{0, 2, 3}};
  EXPECT_EQ(removeUnreferencedVertices(&m), 1u);
  ASSERT_EQ(m.vertices.size(), 3u);
  EXPECT_EQ(m.triangles[0], (Triangle{0, 1, 2}));
  EXPECT_EQ(m.vertices[1], Vec3(1, 0, 0));
}

TEST(TriangleMeshOps, EdgeTopologyOfClosedAndOpenMeshes) {
  TriangleMesh m = makeIcosphere(1.0, 1);
  EdgeTopology t = buildEdgeTopology(m);
  EXPECT_EQ(t.edges.size(), 3 * m.triangles.size() / 2);
  EXPECT_EQ(t.boundaryEdgeCount(), 0u);
  EXPECT_EQ(t.nonManifoldEdgeCount(), 0u);
  m.triangles.pop_back();
  t = buildEdgeTopology(m);
  EXPECT_EQ(t.boundaryEdgeCount(), 3u);
  std::vector<Index> comp;
  EXPECT_EQ(triangleComponents(m, t, &comp), 1u);
}

TEST(TriangleMeshOps, SolidAngleOfOctantIsPiOverTwo) {
  // The triangle (e_x, e_y, e_z) seen from the origin covers one octant: 4 pi / 8.
  EXPECT_NEAR(triangleSolidAngle(Vec3::Zero(), Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()),
              M_PI / 2.0, 1e-12);
  EXPECT_NEAR(triangleSolidAngle(Vec3::Zero(), Vec3::UnitX(), Vec3::UnitZ(), Vec3::UnitY()),
              -M_PI / 2.0, 1e-12);
}

TEST(TriangleMeshOps, BruteForceWindingNumber) {
  const TriangleMesh m = makeTorus(1.0, 0.3, 32, 16);
  EXPECT_NEAR(windingNumberBruteForce(m, Vec3(1.0, 0, 0)), 1.0, 1e-9);
  EXPECT_NEAR(windingNumberBruteForce(m, Vec3(0, 0, 0)), 0.0, 1e-9);
  EXPECT_NEAR(windingNumberBruteForce(m, Vec3(3, 1, 2)), 0.0, 1e-9);
}

TEST(TriangleMeshOps, AllFiniteFindsTheBadVertex) {
  TriangleMesh m = makeIcosphere(1.0, 0);
  std::size_t bad = 99;
  EXPECT_TRUE(allFinite(m, &bad));
  m.vertices[7].y() = std::nan("");
  EXPECT_FALSE(allFinite(m, &bad));
  EXPECT_EQ(bad, 7u);
}

}  // namespace
