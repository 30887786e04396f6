// The per-particle obstacle broad phase: an obstacle left out of a particle's candidates never
// answers "contact" (brute force over every particle, obstacle and step, with moving, scaling
// and grid-answered obstacles), the obstacles' odometer, and the World giving the same bits with
// and without it.
#include "particle_organ_model/core/anim/obstacle_broad_phase.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/geometry/contact_grid.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

using namespace particle_organ_model::core;

namespace {

ObstacleConfig respirationConfig(const std::string& name, const Vec3& position,
                                 const Vec3& direction, double travel, double expansion) {
  ObstacleConfig c;
  c.name = name;
  c.pose = Isometry3::Identity();
  c.pose.translation() = position;
  c.motion.type = MotionConfig::Type::kRespiration;
  c.motion.direction = direction;
  c.motion.travel = travel;
  c.motion.expansion = expansion;
  return c;
}

/// per_axis: the box and the shell scale per axis (expansion [ex, ey, ez]) instead of uniformly.
std::vector<Obstacle> movingObstacles(bool per_axis = false) {
  std::vector<Obstacle> obs;
  obs.emplace_back(respirationConfig("sphere", Vec3(0, 0, 0.05), Vec3(0, 0, -1), 0.03, 0.0),
                   std::make_shared<SphereShape>(0.03));
  ObstacleConfig box = respirationConfig("box", Vec3(0.08, 0, 0), Vec3(1, 0, 0), 0.0, 0.2);
  if (per_axis) box.motion.expansion_axes = Vec3(0.2, -0.1, 0.3);
  obs.emplace_back(box, std::make_shared<BoxShape>(Vec3(0.02, 0.03, 0.02)));
  ContactGridOptions go;
  go.spacing = 0.003;
  go.band = 0.006;
  ObstacleConfig shell = respirationConfig("shell", Vec3(0, 0, 0), Vec3(0, 1, 0), 0.01, 0.05);
  if (per_axis) {
    shell.motion.expansion_axes = Vec3(0.06, 0.0, -0.08);
    shell.motion.center = Vec3(0.0, 0.0, -0.1);
  }
  obs.emplace_back(
      shell, std::make_shared<BoundaryShape>(parseShape("difference(sphere:r=0.12 | sphere:r=0.1)"),
                                             "shape", 0.0, 0.004, &go));
  obs.emplace_back(respirationConfig("floor", Vec3(0, 0, -0.09), Vec3(0, 0, 1), 0.01, 0.0),
                   std::make_shared<PlaneShape>(Vec3(0, 0, 1), 0.2));
  for (Obstacle& o : obs) o.reset(0.0);
  return obs;
}

}  // namespace

class LeftOut : public ::testing::TestWithParam<bool> {};

// Param: the box and the shell scale per axis.
TEST_P(LeftOut, LeftOutObstaclesNeverAnswerContact) {
  std::vector<Obstacle> obs = movingObstacles(GetParam());
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const std::size_t n = 2000;
  const double R = 0.004;
  std::vector<Vec3> x(n), v(n);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = 0.1 * Vec3(u(rng), u(rng), u(rng));
    v[i] = 0.05 * Vec3(u(rng), u(rng), u(rng));  // [m/s]
  }
  ObstacleBroadPhase bp;
  bp.setOptions(0.004, 2.0 * 1e-4 + 1e-9);
  std::size_t asked = 0, left_out = 0, contacts = 0;
  const double dt = 0.005;
  for (int step = 0; step < 400; ++step) {
    const double t = step * dt;
    const double a = 0.5 * (1.0 - std::cos(2.0 * M_PI * t));  // 1 s breathing
    for (Obstacle& o : obs) o.update(t, a);
    bp.prepare(obs, n);
    for (std::size_t i = 0; i < n; ++i) {
      const ObstacleBroadPhase::Mask m = bp.candidates(i, x[i], R, obs);
      for (std::size_t k = 0; k < obs.size(); ++k) {
        Vec3 nrm;
        const double d = obs[k].distanceWithin(x[i], R, &nrm);
        contacts += d <= R ? 1 : 0;
        if (ObstacleBroadPhase::has(m, k)) {
          ++asked;
        } else {
          ++left_out;
          ASSERT_GT(d, R) << "obstacle " << obs[k].name() << ", particle " << i << ", t = " << t;
        }
      }
      x[i] += dt * v[i];
      if (x[i].cwiseAbs().maxCoeff() > 0.1) v[i] = -v[i];
    }
  }
  // The check is not empty: many pairs are left out (the plane is always asked), and contacts
  // happen.
  EXPECT_GT(2 * left_out, asked);
  EXPECT_GT(contacts, 1000u);
  EXPECT_LT(bp.rebuilds(), 400u * n / 4);  // the candidates are kept across steps
}

INSTANTIATE_TEST_SUITE_P(ObstacleBroadPhase, LeftOut, ::testing::Values(false, true));

TEST(ObstacleBroadPhase, OdometerBoundsTheMotion) {
  // A translation by s moves every point by s; a scaling by ds about the centre moves the
  // farthest corner of the box by ds times its distance to the centre.
  ObstacleConfig c = respirationConfig("box", Vec3(0, 0, 0), Vec3(0, 0, 1), 0.02, 0.0);
  Obstacle moving(c, std::make_shared<BoxShape>(Vec3(0.01, 0.02, 0.03)));
  moving.reset(0.0);
  EXPECT_EQ(moving.travelled(), 0.0);
  moving.update(0.1, 0.5);
  EXPECT_NEAR(moving.travelled(), 0.01, 1e-12);
  moving.update(0.2, 0.0);  // back: the odometer keeps counting
  EXPECT_NEAR(moving.travelled(), 0.02, 1e-12);
  ObstacleConfig g = respirationConfig("grow", Vec3(0, 0, 0), Vec3(0, 0, 1), 0.0, 0.1);
  Obstacle growing(g, std::make_shared<BoxShape>(Vec3(0.01, 0.02, 0.03)));
  growing.reset(0.0);
  growing.update(0.1, 1.0);
  EXPECT_NEAR(growing.travelled(), 0.1 * std::sqrt(0.01 * 0.01 + 0.02 * 0.02 + 0.03 * 0.03), 1e-12);
  // Per axis [0.1, 0, -0.2] about the centre: the corner moves by (0.1 x 0.01, 0, 0.2 x 0.03).
  g.motion.expansion_axes = Vec3(0.1, 0.0, -0.2);
  Obstacle axes(g, std::make_shared<BoxShape>(Vec3(0.01, 0.02, 0.03)));
  axes.reset(0.0);
  axes.update(0.1, 1.0);
  EXPECT_NEAR(axes.travelled(), std::hypot(0.1 * 0.01, 0.2 * 0.03), 1e-12);
  // A moving plane is unbounded: +inf (it stays a candidate of every particle).
  ObstacleConfig p = respirationConfig("floor", Vec3(0, 0, 0), Vec3(0, 0, 1), 0.01, 0.0);
  Obstacle plane(p, std::make_shared<PlaneShape>(Vec3(0, 0, 1), 0.2));
  plane.reset(0.0);
  EXPECT_EQ(plane.travelled(), 0.0);
  plane.update(0.1, 0.5);
  EXPECT_TRUE(std::isinf(plane.travelled()));
  // Options are validated.
  ObstacleBroadPhase bp;
  EXPECT_THROW(bp.setOptions(0.0, 0.0), InvalidArgument);
  EXPECT_THROW(bp.setOptions(0.001, -1.0), InvalidArgument);
}

// The World with and without the broad phase: the same bits (a ball falling through moving
// obstacles onto a floor, springs, two threads), under the explicit scheme and under xpbd.
TEST(ObstacleBroadPhase, WorldGivesTheSameBitsWithAndWithout) {
  const std::string scene = R"yaml(
integrator: {dt: 1.0e-4, threads: 2}
respiration: {model: sinusoid, period: 0.2}
contact: {e: 1.0e-4, m: 12, n: 6, broad_phase: BP}
organs:
  - name: ball
    shape: "sphere:r=0.02,center=0;0;0.021"
    layers:
      - {name: skin, radius: 0.0025, density: 1060}
    links: {mode: springs, drag: 0.01, springs: {ks: 20.0, range: 1.5}}
    velocity: [0.2, 0, -0.5]
obstacles:
  - {name: floor, type: plane, normal: [0, 0, 1]}
  - name: pusher
    type: sphere
    radius: 0.01
    pose: {position: [0.02, 0, 0.045]}
    motion: {type: respiration, direction: [0, 0, -1], travel: 0.01}
  - name: cup
    type: shape
    shape: "difference(sphere:r=0.05 | sphere:r=0.045)"
    pose: {position: [0, 0, 0.02]}
    motion: {type: respiration, travel: 0, expansion: EXPANSION}
)yaml";
  auto with = [&](const std::string& on, const std::string& expansion) {
    std::string y = scene;
    y.replace(y.find("BP"), 2, on);
    y.replace(y.find("EXPANSION"), 9, expansion);
    return parseScene(y, "t.yaml");
  };
  // The cup expands uniformly, then per axis (the domes and chest wall of the phantom).
  for (const std::string expansion : {"0.05", "[0.05, 0.02, -0.04]"})
    for (const std::string integrator :
         {"{dt: 1.0e-4, threads: 2}", "{method: xpbd, dt: 0.002, substeps: 10, threads: 2}"}) {
      SceneConfig on = with("true", expansion), off = with("false", expansion);
      const SceneConfig integ = parseScene("integrator: " + integrator + "\n", "i.yaml");
      on.integrator = off.integrator = integ.integrator;
      World a(on), b(off);
      std::size_t touching = 0;
      const int steps = on.integrator.dt < 1e-3 ? 1500 : 75;
      for (int s = 0; s < steps; ++s) {
        ASSERT_TRUE(a.step().ok) << integrator;
        ASSERT_TRUE(b.step().ok) << integrator;
        if (s % (steps / 15) == steps / 15 - 1) {
          for (std::size_t i = 0; i < a.particles().size(); ++i) {
            ASSERT_EQ(a.particles().position[i], b.particles().position[i]) << integrator << s;
            ASSERT_EQ(a.particles().velocity[i], b.particles().velocity[i]) << integrator << s;
            touching += a.particles().position[i].z() < 0.0026 ? 1 : 0;
          }
        }
      }
      EXPECT_GT(touching, 0u) << integrator;  // the floor is reached
    }
}
