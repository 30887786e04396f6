// Obstacle shapes (distance and normal against closed forms, display meshes closed and outward),
// placements, and the MODEL.md contact laws.
#include "particle_organ_model/core/anim/obstacle.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"

using namespace particle_organ_model::core;

namespace {

double meshVolume(const TriangleMesh& m) {
  double v = 0;
  for (const auto& t : m.triangles)
    v += m.vertices[t[0]].dot(m.vertices[t[1]].cross(m.vertices[t[2]])) / 6.0;
  return v;
}

// Finite-difference gradient of the distance equals the returned normal (away from edges).
void checkGradient(const ObstacleShape& s, const Vec3& x) {
  Vec3 n;
  s.distance(x, &n);
  Vec3 g;
  const double h = 1e-7;
  for (int k = 0; k < 3; ++k) {
    Vec3 a = x, b = x, dummy;
    a[k] += h;
    b[k] -= h;
    g[k] = (s.distance(a, &dummy) - s.distance(b, &dummy)) / (2 * h);
  }
  EXPECT_NEAR((g - n).norm(), 0.0, 1e-6) << s.type() << " at " << x.transpose();
}

}  // namespace

TEST(ObstacleShape, DistancesAgainstClosedForms) {
  Vec3 n;
  PlaneShape plane(Vec3(0, 0, 2), 1.0);
  EXPECT_DOUBLE_EQ(plane.distance(Vec3(1, 2, 0.3), &n), 0.3);
  EXPECT_DOUBLE_EQ(n.z(), 1.0);
  SphereShape sphere(0.1);
  EXPECT_NEAR(sphere.distance(Vec3(0, 0.3, 0), &n), 0.2, 1e-15);
  EXPECT_NEAR(sphere.distance(Vec3(0, 0.05, 0), &n), -0.05, 1e-15);
  CapsuleShape cap(0.1, 0.4);
  EXPECT_NEAR(cap.distance(Vec3(0.3, 0, 0.1), &n), 0.2, 1e-15);
  EXPECT_NEAR(cap.distance(Vec3(0, 0, 0.5), &n), 0.2, 1e-15);
  EXPECT_NEAR(n.z(), 1.0, 1e-15);
  BoxShape box(Vec3(0.1, 0.2, 0.3));
  EXPECT_NEAR(box.distance(Vec3(0.2, 0, 0), &n), 0.1, 1e-15);
  EXPECT_NEAR(box.distance(Vec3(0.2, 0.3, 0), &n), std::sqrt(0.02), 1e-15);
  EXPECT_NEAR(box.distance(Vec3(0.05, 0, 0.01), &n), -0.05, 1e-15);
  EXPECT_NEAR(n.x(), 1.0, 1e-15);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  for (int i = 0; i < 200; ++i) {
    const Vec3 x(u(rng), u(rng), u(rng));
    checkGradient(sphere, x);
    checkGradient(cap, x);
    checkGradient(box, x);
  }
}

TEST(ObstacleShape, DisplayMeshesAreClosedAndOutward) {
  const double pi = 3.14159265358979323846;
  EXPECT_NEAR(meshVolume(BoxShape(Vec3(0.1, 0.2, 0.3)).mesh()), 0.048, 1e-15);
  EXPECT_NEAR(meshVolume(SphereShape(0.1).mesh()), 4.0 / 3 * pi * 1e-3, 0.05 * 4.0 / 3 * pi * 1e-3);
  const double vc = pi * 0.01 * 0.4 + 4.0 / 3 * pi * 1e-3;
  EXPECT_NEAR(meshVolume(CapsuleShape(0.1, 0.4).mesh()), vc, 0.05 * vc);
}

TEST(Obstacle, PlacementMovesAndScalesTheShape) {
  ObstacleConfig c;
  c.name = "dome";
  c.type = ObstacleConfig::Type::kSphere;
  c.pose = makePose(Vec3(0, 0, -0.1), Vec3::Zero());
  c.motion.type = MotionConfig::Type::kRespiration;
  c.motion.direction = Vec3(0, 0, 1);
  c.motion.travel = 0.02;
  c.motion.expansion = 0.5;
  Obstacle o(c, std::make_shared<SphereShape>(0.1));
  Vec3 n;
  EXPECT_NEAR(o.distance(Vec3(0, 0, 0.1), &n), 0.1, 1e-15);
  // a = 1: pose at z = -0.08, scaled 1.5 about the base origin z = -0.1: centre at -0.07,
  // radius 0.15, top at 0.08.
  o.update(0.1, 1.0);
  EXPECT_NEAR(o.distance(Vec3(0, 0, 0.1), &n), 0.17 - 0.15, 1e-15);
  EXPECT_NEAR(n.z(), 1.0, 1e-15);
  // Surface point velocity: the top moved from z = 0 to 0.08 in 0.1 s.
  EXPECT_NEAR(o.velocityAt(Vec3(0, 0, 0.08)).z(), 0.8, 1e-12);
  const ObstacleView v = o.view();
  EXPECT_NEAR(v.scale.x(), 1.5, 1e-15);
  EXPECT_NEAR(v.pose.translation().z(), -0.07, 1e-15);
  double zmax = -1;
  for (const auto& p : v.mesh.vertices) zmax = std::max(zmax, p.z());
  EXPECT_NEAR(zmax, 0.08, 1e-12);
  o.setExternalPose(makePose(Vec3(1, 0, 0), Vec3::Zero()));
  EXPECT_NEAR(o.distance(Vec3(1, 0, 0.3), &n), 0.2, 1e-15);
}

TEST(Contact, ForceSlidesAndFrictionOpposesSliding) {
  const Vec3 n(0, 0, 1);
  Vec3 f(1.0, 0.0, -2.0);
  const double load = applyContactForce(n, Vec3(0.5, 0, 0), 0.3, &f);
  EXPECT_DOUBLE_EQ(load, 2.0);
  EXPECT_NEAR(f.z(), 0.0, 1e-15);                    // f + f_c tangent
  EXPECT_NEAR(f.x(), 1.0 - 0.3 * 2.0 * 0.5, 1e-15);  // f_f = -k (-f.n) v_t
  Vec3 g(0, 0, 1.0);                                 // pulling away: nothing
  EXPECT_EQ(applyContactForce(n, Vec3(1, 0, 0), 0.3, &g), 0.0);
  EXPECT_EQ(g, Vec3(0, 0, 1.0));
  Vec3 h(0, 0, -100.0);  // friction capped
  applyContactForce(n, Vec3(1, 0, 0), 10.0, &h, 0.5);
  EXPECT_NEAR(h.x(), -0.5, 1e-15);
}

TEST(Contact, Restitution) {
  const Vec3 n(0, 0, 1);
  Vec3 v(1.0, 0.0, -2.0);
  applyRestitution(n, Vec3::Zero(), 0.5, &v);
  EXPECT_NEAR(v.z(), 1.0, 1e-15);
  EXPECT_NEAR(v.x(), 1.0, 1e-15);
  Vec3 w(0, 0, 1.0);
  applyRestitution(n, Vec3(0, 0, 2.0), 0.0, &w);  // obstacle faster: relative approach
  EXPECT_NEAR(w.z(), 2.0, 1e-15);
}

// The cull grid of a mesh obstacle: within the limit the answer is the exact one (distance and
// normal, bit for bit), beyond it a lower bound above the limit, at most twice the grid's stated
// error below the exact distance where the grid answered; most far points never reach the mesh.
TEST(BoundaryShape, CullGridIsExactNearTheSurfaceAndALowerBoundFarFromIt) {
  auto mesh = std::make_shared<MeshBoundary>(makeIcosphere(0.03, 3), "ball");
  const BoundaryShape exact(mesh, "mesh", 0.0);
  const BoundaryShape culled(mesh, "mesh", 0.0, 0.002);
  ASSERT_EQ(exact.cullGrid(), nullptr);
  ASSERT_NE(culled.cullGrid(), nullptr);
  const double e = culled.cullGrid()->errorBound();
  EXPECT_NEAR(e, 0.002 * std::sqrt(3.0) / 2.0, 1e-15);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.06, 0.06);
  int near = 0, culled_by_grid = 0;
  for (int k = 0; k < 4000; ++k) {
    const Vec3 x(u(rng), u(rng), u(rng));
    for (double limit : {0.0025, 0.006}) {
      Vec3 n_exact, n_cull(0, 0, 0);
      const double d = exact.distance(x, &n_exact);
      const double dc = culled.distanceWithin(x, limit, &n_cull);
      if (d <= limit) {
        ++near;
        EXPECT_EQ(dc, d) << "at " << x.transpose();
        EXPECT_EQ(n_cull, n_exact);
      } else {
        EXPECT_GT(dc, limit);
        EXPECT_LE(dc, d + 1e-15);
        if (dc != d) {
          ++culled_by_grid;
          double v;
          if (culled.cullGrid()->gridValue(x, &v)) {  // the grid answered: within 2 e below
            EXPECT_GE(dc, std::min(d, culled.cullGrid()->band()) - 2.0 * e - 1e-12);
          }
        }
      }
    }
  }
  EXPECT_GT(near, 500);
  EXPECT_GT(culled_by_grid, 4000);
}
