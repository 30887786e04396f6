// Marching tetrahedra: topology (closed, manifold, outward), geometry (vertices on the level set,
// volume within the discretisation error and second-order convergence), caching, limits, errors.
#include "particle_organ_model/core/geometry/marching_cubes.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "mesh_checks.hpp"
#include "particle_organ_model/core/common/errors.hpp"

namespace pom = particle_organ_model;
using pom::core::Aabb;
using pom::core::kPi;
using pom::core::polygonise;
using pom::core::polygonisedArea;
using pom::core::polygonisedVolume;
using pom::core::TriangleMesh;
using pom::core::Vec3;

namespace {

Aabb cube(double half) {
  Aabb b;
  b.min = Vec3::Constant(-half);
  b.max = Vec3::Constant(half);
  return b;
}

double sphereField(const Vec3& p) { return p.norm() - 1.0; }

}  // namespace

TEST(MarchingCubes, SphereIsClosedOutwardAndOnTheLevelSet) {
  const double h = 0.05;
  const TriangleMesh m = polygonise(sphereField, 0.0, cube(1.3), h);
  ASSERT_GT(m.triangles.size(), 1000u);
  EXPECT_EQ(pom::test::orientedClosedDefect(m), "");
  EXPECT_EQ(pom::test::eulerCharacteristic(m), 2);  // a sphere
  EXPECT_GT(polygonisedVolume(m), 0.0);             // outward
  // Linear interpolation of a field with curvature 1/r puts vertices within h^2 / (8 r) of the
  // level set along an edge of length <= sqrt(3) h: |f| <= 3 h^2 / 8.
  for (const Vec3& v : m.vertices) EXPECT_LE(std::abs(sphereField(v)), 3.0 * h * h / 8.0);
  // Every triangle's normal points away from the centre.
  int inward = 0;
  for (const auto& t : m.triangles) {
    const Vec3 n = (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]);
    if (n.dot(m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) <= 0.0) ++inward;
  }
  EXPECT_EQ(inward, 0);
  EXPECT_GT(pom::test::minTriangleArea(m), 0.0);
}

TEST(MarchingCubes, SphereVolumeConvergesAtSecondOrder) {
  // The inscribed polyhedron loses volume of order h^2 (chord error h^2 / (8 r) over the area):
  // the relative error is below 2 h^2 / r^2 and falls by ~4 when h halves.
  const double exact = 4.0 / 3.0 * kPi;
  double previous_error = 0.0;
  for (double h : {0.1, 0.05, 0.025}) {
    const TriangleMesh m = polygonise(sphereField, 0.0, cube(1.2), h);
    const double rel = std::abs(polygonisedVolume(m) - exact) / exact;
    EXPECT_LT(rel, 2.0 * h * h) << "h = " << h;
    const double area_rel = std::abs(polygonisedArea(m) - 4.0 * kPi) / (4.0 * kPi);
    EXPECT_LT(area_rel, 0.03 + 2.0 * h) << "h = " << h;
    if (previous_error > 0.0) {
      EXPECT_LT(rel, previous_error / 2.5) << "h = " << h;
    }
    previous_error = rel;
  }
}

TEST(MarchingCubes, EveryGridPointIsEvaluatedOnce) {
  long calls = 0;
  auto f = [&calls](const Vec3& p) {
    ++calls;
    return p.norm() - 0.5;
  };
  Aabb box;
  box.min = Vec3(0, 0, 0);
  box.max = Vec3(1.0, 0.8, 0.6);
  const double h = 0.1;
  const TriangleMesh m = polygonise(f, 0.0, box, h);
  EXPECT_EQ(calls, 11L * 9L * 7L);
  EXPECT_EQ(pom::test::orientedClosedDefect(m), "");
}

TEST(MarchingCubes, SurfaceLeavingTheBoxIsCapped) {
  // A field that is inside everywhere: the result is the box boundary shrunk by the crossings.
  const TriangleMesh m = polygonise([](const Vec3&) { return -1.0; }, 0.0, cube(0.5), 0.1);
  EXPECT_EQ(pom::test::orientedClosedDefect(m), "");
  EXPECT_EQ(pom::test::eulerCharacteristic(m), 2);
  // The box faces are at iso, so the crossings sit on them (nudged by min_edge_fraction); the
  // tetrahedra chamfer the box edges and corners (at most a cell-wide band).
  const double v = polygonisedVolume(m);
  EXPECT_GT(v, 0.9);
  EXPECT_LE(v, 1.0);
  // A half-space z < 0 cut by the box: one closed slab.
  const TriangleMesh half = polygonise([](const Vec3& p) { return p.z(); }, 0.0, cube(0.5), 0.1);
  EXPECT_EQ(pom::test::orientedClosedDefect(half), "");
  EXPECT_GT(polygonisedVolume(half), 0.45);
  EXPECT_LE(polygonisedVolume(half), 0.5);
}

TEST(MarchingCubes, TopologyOfTwoSpheresAndATorus) {
  auto two = [](const Vec3& p) {
    return std::min((p - Vec3(-0.5, 0, 0)).norm() - 0.3, (p - Vec3(0.5, 0, 0)).norm() - 0.3);
  };
  Aabb box;
  box.min = Vec3(-1, -0.5, -0.5);
  box.max = Vec3(1, 0.5, 0.5);
  const TriangleMesh m = polygonise(two, 0.0, box, 0.04);
  EXPECT_EQ(pom::test::orientedClosedDefect(m), "");
  EXPECT_EQ(pom::test::eulerCharacteristic(m), 4);  // two spheres
  EXPECT_NEAR(polygonisedVolume(m), 2.0 * 4.0 / 3.0 * kPi * 0.027, 0.02 * 0.226);

  auto torus = [](const Vec3& p) {
    return std::hypot(std::hypot(p.x(), p.y()) - 0.6, p.z()) - 0.2;
  };
  const TriangleMesh t = polygonise(torus, 0.0, cube(1.0), 0.03);
  EXPECT_EQ(pom::test::orientedClosedDefect(t), "");
  EXPECT_EQ(pom::test::eulerCharacteristic(t), 0);  // genus 1
  const double exact = 2.0 * kPi * kPi * 0.6 * 0.04;
  EXPECT_NEAR(polygonisedVolume(t), exact, 0.01 * exact);
}

TEST(MarchingCubes, FieldExactlyAtIsoOnGridPointsStaysManifold) {
  // Planes through grid points: crossings land exactly on grid points and are nudged.
  auto f = [](const Vec3& p) {
    return std::max(std::abs(p.x()), std::max(std::abs(p.y()), std::abs(p.z()))) - 0.3;
  };
  const TriangleMesh m = polygonise(f, 0.0, cube(0.5), 0.1);
  EXPECT_EQ(pom::test::orientedClosedDefect(m), "");
  EXPECT_GT(pom::test::minTriangleArea(m), 0.0);
  // Flat faces are exact; the sharp edges and corners are chamfered within a cell.
  EXPECT_GT(polygonisedVolume(m), 0.9 * 0.216);
  EXPECT_LE(polygonisedVolume(m), 0.216 + 1e-12);
}

TEST(MarchingCubes, EmptyWhenNothingIsInside) {
  const TriangleMesh m = polygonise([](const Vec3&) { return 1.0; }, 0.0, cube(1), 0.25);
  EXPECT_TRUE(m.triangles.empty());
  EXPECT_TRUE(m.vertices.empty());
}

TEST(MarchingCubes, BadInputIsRefused) {
  EXPECT_THROW(polygonise(sphereField, 0.0, cube(1), 0.0), pom::core::InvalidArgument);
  EXPECT_THROW(polygonise(sphereField, 0.0, cube(1), -1.0), pom::core::InvalidArgument);
  EXPECT_THROW(polygonise(sphereField, std::nan(""), cube(1), 0.1), pom::core::InvalidArgument);
  EXPECT_THROW(polygonise(sphereField, 0.0, Aabb(), 0.1), pom::core::InvalidArgument);
  EXPECT_THROW(polygonise([](const Vec3& p) { return p.x() > 0.3 ? std::nan("") : -1.0; }, 0.0,
                          cube(1), 0.1),
               pom::core::InvalidArgument);
  pom::core::PolygoniseOptions small;
  small.max_cells = 1000;
  EXPECT_THROW(polygonise(sphereField, 0.0, cube(1), 0.1, small), pom::core::LimitExceeded);
  EXPECT_NO_THROW(polygonise(sphereField, 0.0, cube(1), 0.2, small));  // 10^3 cells
  EXPECT_THROW(polygonise(sphereField, 0.0, cube(1), 1e-9), pom::core::LimitExceeded);
}
