// The implicit surface around particles F(x) = sum_i phi(|x - p_i| / (h R_i)) = T with
// phi(s) = (1 - s^2)^3: closed forms for an isolated particle (a sphere of radius
// h R sqrt(1 - T^(1/3))) and for when two particles' surfaces merge (the field at the midpoint,
// 2 phi(d / (2 h R)), reaches T), topology, subsets, and the refused inputs.
#include "particle_organ_model/core/anim/particle_surface.hpp"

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

/// Connected components of a mesh (by shared edges).
std::size_t components(const TriangleMesh& m) {
  std::vector<Index> component;
  return triangleComponents(m, buildEdgeTopology(m), &component);
}

template <class F>
std::string invalidArgument(F&& f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(ErrorCode::kInvalidArgument, e.code());
    return e.what();
  }
  return "no exception";
}

TEST(ParticleSurface, AnIsolatedParticleIsASphereOfTheClosedFormRadius) {
  const Vec3 p(0.01, -0.02, 0.3);
  const double r = 0.004;
  struct Case {
    double h, t;
  };
  // The default (h = 2, T = (3/4)^3: radius exactly R), and two others.
  for (const Case c : {Case{2.0, 0.421875}, Case{3.0, 0.125}, Case{1.5, 0.6}}) {
    SCOPED_TRACE("h " + std::to_string(c.h) + " T " + std::to_string(c.t));
    ParticleSurfaceOptions o;
    o.kernel_scale = c.h;
    o.threshold = c.t;
    const double radius = c.h * r * std::sqrt(1.0 - std::cbrt(c.t));
    o.cell = radius / 10.0;
    const TriangleMesh m = particleSurface({p}, {r}, {}, o);
    ASSERT_FALSE(m.triangles.empty());
    EXPECT_EQ("", orientedClosedDefect(m));
    EXPECT_EQ(2, eulerCharacteristic(m));
    double worst = 0.0;
    for (const Vec3& v : m.vertices) worst = std::max(worst, std::abs((v - p).norm() - radius));
    EXPECT_LT(worst, 0.02 * radius);  // linear interpolation on cell-long edges
    const double ball = 4.0 / 3.0 * M_PI * radius * radius * radius;
    EXPECT_NEAR(ball, signedVolume(m), 0.03 * ball);
  }
  // With the defaults (h = 2, T = 27/64) the radius is R.
  const ParticleSurfaceOptions defaults;
  EXPECT_DOUBLE_EQ(1.0, defaults.kernel_scale * std::sqrt(1.0 - std::cbrt(defaults.threshold)));
}

TEST(ParticleSurface, TwoParticlesMergeBelowTheClosedFormDistance) {
  const double r = 0.005, h = 2.0, t = 0.421875;
  // Merged when 2 phi(d / (2 h R)) > T: d < 2 h R sqrt(1 - (T / 2)^(1/3)) = 2.545 R.
  const double d_merge = 2.0 * h * r * std::sqrt(1.0 - std::cbrt(t / 2.0));
  EXPECT_NEAR(2.545 * r, d_merge, 0.001 * r);
  ParticleSurfaceOptions o;
  o.cell = r / 8.0;
  for (double f : {0.9, 0.97, 1.03, 1.1}) {
    SCOPED_TRACE("d = " + std::to_string(f) + " d_merge");
    const double d = f * d_merge;
    const TriangleMesh m =
        particleSurface({Vec3(-0.5 * d, 0, 0), Vec3(0.5 * d, 0, 0)}, {r, r}, {}, o);
    EXPECT_EQ("", orientedClosedDefect(m));
    if (f < 1.0) {
      EXPECT_EQ(1u, components(m));
      EXPECT_EQ(2, eulerCharacteristic(m));
    } else {
      EXPECT_EQ(2u, components(m));
      EXPECT_EQ(4, eulerCharacteristic(m));
    }
  }
}

TEST(ParticleSurface, FarParticlesGiveSeparateSpheresOfTheirOwnRadii) {
  ParticleSurfaceOptions o;
  o.cell = 0.0005;
  const std::vector<Vec3> p = {Vec3(0, 0, 0), Vec3(0.05, 0, 0)};
  const std::vector<double> r = {0.003, 0.006};
  const TriangleMesh m = particleSurface(p, r, {}, o);
  EXPECT_EQ(2u, components(m));
  EXPECT_EQ(4, eulerCharacteristic(m));
  for (const Vec3& v : m.vertices) {
    const std::size_t k = v.x() < 0.025 ? 0 : 1;
    EXPECT_NEAR(r[k], (v - p[k]).norm(), 0.03 * r[k]);
  }
  const double v_exact = 4.0 / 3.0 * M_PI * (std::pow(r[0], 3) + std::pow(r[1], 3));
  EXPECT_NEAR(v_exact, signedVolume(m), 0.03 * v_exact);
}

TEST(ParticleSurface, ASubsetIsTheSurfaceOfThoseParticlesAlone) {
  const std::vector<Vec3> p = {Vec3(0, 0, 0), Vec3(0.007, 0, 0), Vec3(0.0, 0.008, 0.001)};
  const std::vector<double> r = {0.004, 0.004, 0.005};
  const TriangleMesh subset = particleSurface(p, r, {0, 2});
  const TriangleMesh alone = particleSurface({p[0], p[2]}, {r[0], r[2]}, {});
  ASSERT_FALSE(subset.triangles.empty());
  EXPECT_EQ(alone.vertices, subset.vertices);
  EXPECT_EQ(alone.triangles, subset.triangles);
  // The default cell (the smallest radius) still gives a closed surface.
  EXPECT_EQ("", orientedClosedDefect(subset));
  EXPECT_TRUE(particleSurface({}, {}, {}).triangles.empty());
}

TEST(ParticleSurface, ASimpleCubicBlockHasACavityInEveryCube) {
  // n^3 particles at spacing 2R (the defaults h = 2, T = 27/64 = phi(1/2)): the field is
  // 2 phi(1/2) = 2T at the middle of an edge, 4 phi(1/sqrt 2) = 1/2 > T at the centre of a face,
  // but 8 phi(sqrt(3)/2) = 1/8 < T at the centre of a cube: the block is one solid with a closed
  // cavity in each of the (n-1)^3 cubes. Its outer faces lie exactly R beyond the outer centres,
  // where only the nearest particle reaches (phi(1/2) = T); neighbours at sqrt(5) R do not.
  const double r = 0.002;
  const int n = 4;
  std::vector<Vec3> p;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) p.emplace_back(2 * r * i, 2 * r * j, 2 * r * k);
  const std::vector<double> radii(p.size(), r);
  ParticleSurfaceOptions o;
  o.cell = r / 4.0;
  const TriangleMesh m = particleSurface(p, radii, {}, o);
  EXPECT_EQ("", orientedClosedDefect(m));
  const std::size_t cavities = (n - 1) * (n - 1) * (n - 1);
  EXPECT_EQ(1 + cavities, components(m));
  EXPECT_EQ(2 * static_cast<long>(1 + cavities), eulerCharacteristic(m));  // all spheres
  const Aabb b = boundingBox(m);
  const double far = 2 * r * (n - 1);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(r, -b.min[a], 0.01 * r) << a;
    EXPECT_NEAR(r, b.max[a] - far, 0.01 * r) << a;
  }
  // The cavities take volume away: less than the box [-R, far + R]^3.
  EXPECT_LT(signedVolume(m), std::pow(far + 2 * r, 3));
}

TEST(ParticleSurface, BadOptionsAndInputsAreRefusedWithTheirMessage) {
  const std::vector<Vec3> p = {Vec3(0, 0, 0), Vec3(0.01, 0, 0)};
  const std::vector<double> r = {0.004, 0.004};
  ParticleSurfaceOptions o;
  o.kernel_scale = 1.0;
  EXPECT_EQ("particle surface: kernel_scale must be in (1, 10)",
            invalidArgument([&] { particleSurface(p, r, {}, o); }));
  o = ParticleSurfaceOptions();
  o.kernel_scale = std::nan("");
  EXPECT_EQ("particle surface: kernel_scale must be in (1, 10)",
            invalidArgument([&] { o.validate(); }));
  o = ParticleSurfaceOptions();
  o.threshold = 1.0;
  EXPECT_EQ("particle surface: threshold must be in (0, 1)",
            invalidArgument([&] { o.validate(); }));
  o = ParticleSurfaceOptions();
  o.threshold = 0.0;
  EXPECT_EQ("particle surface: threshold must be in (0, 1)",
            invalidArgument([&] { o.validate(); }));
  o = ParticleSurfaceOptions();
  o.cell = -1e-3;
  EXPECT_EQ("particle surface: cell must be >= 0", invalidArgument([&] { o.validate(); }));
  o.cell = std::numeric_limits<double>::infinity();
  EXPECT_EQ("particle surface: cell must be >= 0", invalidArgument([&] { o.validate(); }));

  // Inputs that would read out of bounds or give a non-finite field.
  EXPECT_EQ("particle surface: 2 positions but 1 radii",
            invalidArgument([&] { particleSurface(p, {0.004}, {}); }));
  EXPECT_EQ("particle surface: index 2 out of range (2 particles)", invalidArgument([&] {
              particleSurface(p, r, {0, 2});
            }));
  EXPECT_EQ("particle surface: index -1 out of range (2 particles)",
            invalidArgument([&] { particleSurface(p, r, {-1}); }));
  EXPECT_EQ("particle surface: particle 1: position must be finite", invalidArgument([&] {
              particleSurface({p[0], Vec3(0, std::nan(""), 0)}, r, {});
            }));
  EXPECT_EQ("particle surface: particle 0: radius must be finite and > 0 (got 0)",
            invalidArgument([&] {
              particleSurface(p, {0.0, 0.004}, {});
            }));
}

}  // namespace
