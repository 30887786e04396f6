// Generated test meshes: counts, topology (closed, oriented, Euler characteristic), vertices on
// the exact surface, and the exact volume and area of each polyhedron (closed forms of the
// polyhedra themselves, not of the smooth shapes they approximate).
#include "particle_organ_model/core/geometry/mesh_generators.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "mesh_checks.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"

using namespace particle_organ_model::core;
using particle_organ_model::test::eulerCharacteristic;
using particle_organ_model::test::orientedClosedDefect;

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

/// The first moment int_P rho dA of a polygon in the (rho, z) half-plane (shoelace form).
double firstMoment(const std::vector<Eigen::Vector2d>& p) {
  double m = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Eigen::Vector2d& a = p[i];
    const Eigen::Vector2d& b = p[(i + 1) % p.size()];
    m += (a.x() + b.x()) * (a.x() * b.y() - b.x() * a.y());
  }
  return std::abs(m) / 6.0;
}

/// Volume of the polyhedron of revolution with `sectors` planar sectors around the z axis whose
/// profile is the polygon P (vertices in the (rho, z) half-plane, rho >= 0): in a sector of angle
/// 2 pi / M the chord at distance s from the axis along the bisector has length 2 s tan(pi / M),
/// with s = rho cos(pi / M), so V = M sin(2 pi / M) int_P rho dA.
double revolvedPolyhedronVolume(const std::vector<Eigen::Vector2d>& profile, int sectors) {
  return sectors * std::sin(2.0 * M_PI / sectors) * firstMoment(profile);
}

/// Area of that polyhedron's faces between consecutive profile vertices a, b (open profile:
/// the faces between the last and first vertex are not counted): each face is an isosceles
/// trapezoid with parallel sides 2 rho sin(pi / M) and height the distance between the midpoints
/// of those sides, (rho_a - rho_b) cos(pi / M) across and z_a - z_b along the axis.
double revolvedPolyhedronArea(const std::vector<Eigen::Vector2d>& profile, int sectors,
                              bool closed) {
  const double s = std::sin(M_PI / sectors), c = std::cos(M_PI / sectors);
  double area = 0.0;
  const std::size_t n = closed ? profile.size() : profile.size() - 1;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = profile[i];
    const Eigen::Vector2d& b = profile[(i + 1) % profile.size()];
    const double h = std::hypot((a.x() - b.x()) * c, a.y() - b.y());
    area += (a.x() + b.x()) * s * h;
  }
  return sectors * area;
}

template <class F>
void expectInvalidArgument(F&& f, const std::string& message) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected: " << message;
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(message, e.what());
    EXPECT_EQ(ErrorCode::kInvalidArgument, e.code());
  }
}

TEST(MeshGenerators, UvSphereCountsTopologyAndExactPolyhedron) {
  const Vec3 c(0.1, -0.2, 0.3);
  const double r = 0.04;
  for (int stacks : {2, 3, 7}) {
    for (int slices : {3, 4, 11}) {
      SCOPED_TRACE("stacks " + std::to_string(stacks) + " slices " + std::to_string(slices));
      const TriangleMesh m = makeUvSphere(r, stacks, slices, c);
      EXPECT_EQ(static_cast<std::size_t>(2 + slices * (stacks - 1)), m.vertices.size());
      EXPECT_EQ(static_cast<std::size_t>(2 * slices * (stacks - 1)), m.triangles.size());
      EXPECT_EQ("", orientedClosedDefect(m));
      EXPECT_EQ(2, eulerCharacteristic(m));
      for (const Vec3& v : m.vertices) EXPECT_NEAR(r, (v - c).norm(), 1e-15);
      // Profile: the poles and the rings' (rho, z) at theta = pi i / stacks.
      std::vector<Eigen::Vector2d> profile;
      for (int i = 0; i <= stacks; ++i) {
        const double theta = M_PI * i / stacks;
        profile.emplace_back(r * std::sin(theta), r * std::cos(theta));
      }
      const double v = revolvedPolyhedronVolume(profile, slices);
      const double a = revolvedPolyhedronArea(profile, slices, /*closed=*/false);
      EXPECT_NEAR(v, signedVolume(m), 1e-12 * v);
      EXPECT_NEAR(a, surfaceArea(m), 1e-12 * a);
      EXPECT_LT(v, 4.0 / 3.0 * M_PI * r * r * r);
    }
  }
  // stacks = 2: a bipyramid over a regular n-gon, V = (n / 3) r^3 sin(2 pi / n).
  const TriangleMesh bipyramid = makeUvSphere(1.0, 2, 4);
  EXPECT_NEAR(4.0 / 3.0, signedVolume(bipyramid), 1e-14);  // the regular octahedron
  EXPECT_NEAR(4.0 * std::sqrt(3.0), surfaceArea(bipyramid), 1e-14);
}

TEST(MeshGenerators, IcosphereLevelZeroIsTheRegularIcosahedron) {
  const double r = 0.05;
  const TriangleMesh m = makeIcosphere(r, 0);
  ASSERT_EQ(12u, m.vertices.size());
  ASSERT_EQ(20u, m.triangles.size());
  EXPECT_EQ("", orientedClosedDefect(m));
  EXPECT_EQ(2, eulerCharacteristic(m));
  // Circumradius r = a sqrt(10 + 2 sqrt 5) / 4; V = 5 (3 + sqrt 5) a^3 / 12; A = 5 sqrt(3) a^2.
  const double a = 4.0 * r / std::sqrt(10.0 + 2.0 * std::sqrt(5.0));
  for (const Triangle& t : m.triangles) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(a, (m.vertices[t[k]] - m.vertices[t[(k + 1) % 3]]).norm(), 1e-15);
    }
  }
  EXPECT_NEAR(5.0 * (3.0 + std::sqrt(5.0)) * a * a * a / 12.0, signedVolume(m), 1e-17);
  EXPECT_NEAR(5.0 * std::sqrt(3.0) * a * a, surfaceArea(m), 1e-16);
}

TEST(MeshGenerators, IcosphereLevelsAreClosedInscribedAndGrowTowardsTheSphere) {
  const Vec3 c(-0.3, 0.2, 0.01);
  const double r = 0.02;
  const double ball = 4.0 / 3.0 * M_PI * r * r * r;
  double previous = 0.0;
  for (int level = 0; level <= 4; ++level) {
    SCOPED_TRACE("level " + std::to_string(level));
    const TriangleMesh m = makeIcosphere(r, level, c);
    const std::size_t f = 20u << (2 * level);  // 20 * 4^level
    EXPECT_EQ(f, m.triangles.size());
    EXPECT_EQ(f / 2 + 2, m.vertices.size());  // V = E - F + 2 with E = 3F / 2
    EXPECT_EQ("", orientedClosedDefect(m));
    EXPECT_EQ(2, eulerCharacteristic(m));
    for (const Vec3& v : m.vertices) EXPECT_NEAR(r, (v - c).norm(), 1e-15);
    for (const Triangle& t : m.triangles) {  // every face points away from the centre
      const Vec3 n =
          (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]);
      EXPECT_GT(n.dot(m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]] - 3.0 * c), 0.0);
    }
    const double v = signedVolume(m);
    EXPECT_GT(v, previous);
    EXPECT_LT(v, ball);  // inscribed: the tetrahedra from the centre lie inside the ball
    previous = v;
  }
  EXPECT_GT(previous, 0.99 * ball);
}

TEST(MeshGenerators, TorusHasGenusOneAndThePolyhedronsExactVolumeAndArea) {
  const Vec3 c(0.0, 0.1, -0.1);
  const double big_r = 0.05, small_r = 0.015;
  for (int major : {3, 8, 40}) {
    for (int minor : {3, 6, 24}) {
      SCOPED_TRACE("segments " + std::to_string(major) + " x " + std::to_string(minor));
      const TriangleMesh m = makeTorus(big_r, small_r, major, minor, c);
      EXPECT_EQ(static_cast<std::size_t>(major * minor), m.vertices.size());
      EXPECT_EQ(static_cast<std::size_t>(2 * major * minor), m.triangles.size());
      EXPECT_EQ("", orientedClosedDefect(m));
      EXPECT_EQ(0, eulerCharacteristic(m));
      for (const Vec3& v : m.vertices) {
        const Vec3 d = v - c;
        EXPECT_NEAR(small_r, std::hypot(std::hypot(d.x(), d.y()) - big_r, d.z()), 1e-15);
      }
      // Profile: the regular minor-gon of circumradius r around (R, 0); V = M sin(2 pi / M)
      // A_P R, which tends to Pappus' 2 pi^2 R r^2.
      std::vector<Eigen::Vector2d> profile;
      for (int j = 0; j < minor; ++j) {
        const double w = 2.0 * M_PI * j / minor;
        profile.emplace_back(big_r + small_r * std::cos(w), small_r * std::sin(w));
      }
      const double v = revolvedPolyhedronVolume(profile, major);
      const double polygon = 0.5 * minor * small_r * small_r * std::sin(2.0 * M_PI / minor);
      EXPECT_NEAR(major * std::sin(2.0 * M_PI / major) * polygon * big_r, v, 1e-15);
      EXPECT_NEAR(v, signedVolume(m), 1e-12 * v);
      const double a = revolvedPolyhedronArea(profile, major, /*closed=*/true);
      EXPECT_NEAR(a, surfaceArea(m), 1e-12 * a);
    }
  }
  const TriangleMesh fine = makeTorus(big_r, small_r, 200, 100, c);
  const double pappus = 2.0 * M_PI * M_PI * big_r * small_r * small_r;
  EXPECT_NEAR(pappus, signedVolume(fine), 2e-3 * pappus);
}

TEST(MeshGenerators, BoxIsExactForEverySubdivision) {
  const Vec3 lo(-0.01, 0.02, -0.03), hi(0.04, 0.05, 0.03);
  const Vec3 e = hi - lo;
  for (int n : {1, 2, 5}) {
    SCOPED_TRACE("n " + std::to_string(n));
    const TriangleMesh m = makeBox(lo, hi, n);
    EXPECT_EQ(static_cast<std::size_t>(12 * n * n), m.triangles.size());
    EXPECT_EQ(static_cast<std::size_t>(6 * n * n + 2), m.vertices.size());  // (n+1)^3 - (n-1)^3
    EXPECT_EQ("", orientedClosedDefect(m));
    EXPECT_EQ(2, eulerCharacteristic(m));
    EXPECT_NEAR(e.prod(), signedVolume(m), 1e-18);
    EXPECT_NEAR(2.0 * (e.x() * e.y() + e.y() * e.z() + e.z() * e.x()), surfaceArea(m), 1e-16);
    const Aabb b = boundingBox(m);
    EXPECT_LT((b.min - lo).norm(), 1e-15);
    EXPECT_LT((b.max - hi).norm(), 1e-15);
    for (const Vec3& v : m.vertices) {  // every vertex on a face of the box
      const bool on_face =
          ((v - lo).array().abs() < 1e-15).any() || ((v - hi).array().abs() < 1e-15).any();
      EXPECT_TRUE(on_face) << v.transpose();
    }
  }
}

TEST(MeshGenerators, BadParametersAreRefusedWithTheirMessage) {
  expectInvalidArgument([] { makeUvSphere(0.0, 4, 8); }, "makeUvSphere: r must be > 0");
  expectInvalidArgument([] { makeUvSphere(kNaN, 4, 8); }, "makeUvSphere: r must be > 0");
  expectInvalidArgument([] { makeUvSphere(kInf, 4, 8); }, "makeUvSphere: r must be > 0");
  expectInvalidArgument([] { makeUvSphere(1.0, 1, 8); },
                        "makeUvSphere: need stacks >= 2, slices >= 3");
  expectInvalidArgument([] { makeUvSphere(1.0, 4, 2); },
                        "makeUvSphere: need stacks >= 2, slices >= 3");
  expectInvalidArgument([] { makeIcosphere(-1.0, 1); }, "makeIcosphere: r must be > 0");
  expectInvalidArgument([] { makeIcosphere(1.0, -1); }, "makeIcosphere: level must be in 0..9");
  expectInvalidArgument([] { makeIcosphere(1.0, 10); }, "makeIcosphere: level must be in 0..9");
  expectInvalidArgument([] { makeTorus(0.05, 0.05, 8, 8); },
                        "makeTorus: need 0 < minor_r < major_r");
  expectInvalidArgument([] { makeTorus(0.05, 0.0, 8, 8); },
                        "makeTorus: need 0 < minor_r < major_r");
  expectInvalidArgument([] { makeTorus(kInf, 0.01, 8, 8); },
                        "makeTorus: need 0 < minor_r < major_r");
  expectInvalidArgument([] { makeTorus(0.05, kNaN, 8, 8); },
                        "makeTorus: need 0 < minor_r < major_r");
  expectInvalidArgument([] { makeTorus(0.05, 0.01, 2, 8); },
                        "makeTorus: need at least 3 segments each way");
  expectInvalidArgument([] { makeTorus(0.05, 0.01, 8, 2); },
                        "makeTorus: need at least 3 segments each way");
  expectInvalidArgument([] { makeBox(Vec3(0, 0, 0), Vec3(1, 0, 1)); },
                        "makeBox: need finite min < max on every axis");
  expectInvalidArgument([] { makeBox(Vec3(0, kNaN, 0), Vec3(1, 1, 1)); },
                        "makeBox: need finite min < max on every axis");
  expectInvalidArgument([] { makeBox(Vec3(0, 0, 0), Vec3(1, 1, kInf)); },
                        "makeBox: need finite min < max on every axis");
  expectInvalidArgument([] { makeBox(Vec3(0, 0, 0), Vec3(1, 1, 1), 0); },
                        "makeBox: n must be >= 1");
  // A non-finite centre would give a mesh of NaN vertices.
  const Vec3 bad(0.0, kNaN, 0.0);
  expectInvalidArgument([&] { makeUvSphere(1.0, 4, 8, bad); },
                        "makeUvSphere: centre must be finite");
  expectInvalidArgument([&] { makeIcosphere(1.0, 1, bad); },
                        "makeIcosphere: centre must be finite");
  expectInvalidArgument([&] { makeTorus(0.05, 0.01, 8, 8, bad); },
                        "makeTorus: centre must be finite");
}

}  // namespace
