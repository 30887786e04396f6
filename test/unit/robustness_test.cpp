// Numerical robustness and state safety through the World API (core/anim/world.hpp), across units:
// a dt far beyond the stability limit, a stiffness far too high, an obstacle that jumps, NaN in
// every input, unknown names, corrupted files. In every case either the step succeeds with a
// finite state (possibly sub-stepped), or it is refused and the state after it equals the state
// before it, bitwise; a refused call leaves the world unchanged; nothing observable is NaN.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/recon/model_io.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"

namespace core = particle_organ_model::core;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// A small spring-linked ball (R = 4 mm particles, about 60) resting on a floor under a press
/// (a box above it) with gravity; `integrator` and `springs` set the numerics under test.
std::string ballScene(const std::string& integrator, const std::string& springs) {
  return R"(
name: robustness
gravity: [0, 0, -9.81]
integrator: )" +
         integrator + R"(
organs:
  - name: ball
    shape: "sphere:r=0.02,center=0;0;0.021"
    layers:
      - {name: skin, radius: 0.004, density: 1060, lj: {m: 12, n: 6, e: 1.0e-5}}
    links:
      mode: springs
      drag: 1.0e-3
      springs: )" +
         springs + R"(
    tracked_points:
      - {name: centre, position: [0, 0, 0.021]}
obstacles:
  - {name: floor, type: plane, normal: [0, 0, 1]}
  - {name: press, type: box, half_extents: [0.05, 0.05, 0.01], pose: {position: [0, 0, 0.06]}}
)";
}

template <class T>
bool bitwiseEqual(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

/// Everything a step can change, compared bitwise.
::testing::AssertionResult sameState(const core::World& a, const core::World& b) {
  const core::ParticleSet& p = a.particles();
  const core::ParticleSet& q = b.particles();
  if (!bitwiseEqual(p.position, q.position))
    return ::testing::AssertionFailure() << "positions differ";
  if (!bitwiseEqual(p.velocity, q.velocity))
    return ::testing::AssertionFailure() << "velocities differ";
  if (!bitwiseEqual(p.radius, q.radius)) return ::testing::AssertionFailure() << "radii differ";
  if (!bitwiseEqual(p.mass, q.mass)) return ::testing::AssertionFailure() << "masses differ";
  if (!bitwiseEqual(p.organ, q.organ)) return ::testing::AssertionFailure() << "organs differ";
  const double da = a.dt(), db = b.dt();
  if (std::memcmp(&da, &db, sizeof(double)) != 0)
    return ::testing::AssertionFailure() << "dt differs";
  const double ta = a.time(), tb = b.time();
  if (std::memcmp(&ta, &tb, sizeof(double)) != 0)
    return ::testing::AssertionFailure() << "time differs: " << ta << " vs " << tb;
  if (a.stepCount() != b.stepCount()) return ::testing::AssertionFailure() << "step count differs";
  return ::testing::AssertionSuccess();
}

/// Nothing the node would publish is NaN/Inf: particles, metrics, surfaces, obstacles, energy.
::testing::AssertionResult allPublishedFinite(const core::World& w) {
  const core::ParticleSet& p = w.particles();
  for (std::size_t i = 0; i < p.size(); ++i)
    if (!p.position[i].allFinite() || !p.velocity[i].allFinite())
      return ::testing::AssertionFailure() << "particle " << i << " not finite";
  for (const auto& m : w.metrics()) {
    if (!m.centroid.allFinite() || !std::isfinite(m.volume) || !std::isfinite(m.volume_ratio) ||
        !std::isfinite(m.kinetic_energy) || !std::isfinite(m.max_displacement))
      return ::testing::AssertionFailure() << "metrics of " << m.name << " not finite";
    for (const auto& [name, pt] : m.tracked_points)
      if (!pt.allFinite()) return ::testing::AssertionFailure() << "tracked point " << name;
  }
  for (const auto& s : w.surfaces())
    for (const auto& v : s.mesh.vertices)
      if (!v.allFinite()) return ::testing::AssertionFailure() << "surface of " << s.name;
  for (const auto& o : w.obstacles())
    if (!o.pose.matrix().allFinite()) return ::testing::AssertionFailure() << "obstacle " << o.name;
  if (!std::isfinite(w.totalEnergy())) return ::testing::AssertionFailure() << "energy";
  return ::testing::AssertionSuccess();
}

/// Steps `n` times; after each step either it succeeded with a finite state, or it was refused
/// and the state equals the copy taken before it. Returns the number of refused steps.
int stepChecked(core::World* w, int n, int* max_substeps = nullptr) {
  int refused = 0;
  for (int s = 0; s < n; ++s) {
    const core::World before(*w);
    const core::StepReport r = w->step();
    if (max_substeps) *max_substeps = std::max(*max_substeps, r.substeps);
    if (!r.ok) {
      ++refused;
      EXPECT_FALSE(r.message.empty()) << "a refused step must say why";
      EXPECT_TRUE(sameState(before, *w))
          << "step " << s << " refused (" << r.message << ") but the state changed";
    }
    EXPECT_TRUE(allPublishedFinite(*w)) << "after step " << s;
    if (::testing::Test::HasFailure()) break;
  }
  return refused;
}

/// Lowest particle bottom relative to the floor [m] (>= -tolerance when nothing went through).
double lowestBottom(const core::World& w) {
  double z = std::numeric_limits<double>::infinity();
  const core::ParticleSet& p = w.particles();
  for (std::size_t i = 0; i < p.size(); ++i) z = std::min(z, p.position[i].z() - p.radius[i]);
  return z;
}

}  // namespace

// The baseline: the scene is sane (so the cases below fail for their own defect).
TEST(Robustness, BaselineStepsCleanly) {
  core::World w(core::parseScene(ballScene("{dt: 1.0e-4}", "{ks: 20.0}"), "base.yaml"));
  ASSERT_GT(w.particles().size(), 20u);
  int sub = 1;
  EXPECT_EQ(stepChecked(&w, 50, &sub), 0);
  EXPECT_EQ(sub, 1);
}

// dt = 50 ms with springs whose period is ~1 ms: sub-stepped to stability, or refused cleanly;
// never a blow-up that is published.
TEST(Robustness, DtBeyondStabilityLimit) {
  core::SceneConfig scene =
      core::parseScene(ballScene("{dt: 0.05, max_substeps: 4}", "{ks: 20.0}"), "dt.yaml");
  std::unique_ptr<core::World> w;
  try {
    w = std::make_unique<core::World>(scene);
  } catch (const core::Error& e) {
    // Refusing the scene is fine, if the message says why.
    EXPECT_NE(std::string(e.what()).find("dt"), std::string::npos) << e.what();
    return;
  }
  const double e0 = w->totalEnergy();
  stepChecked(w.get(), 10);
  // Bounded: the energy of the ball cannot grow beyond what gravity can give it (it starts at
  // rest on the floor; the press does not move).
  EXPECT_LE(w->totalEnergy(), std::abs(e0) + 1e-3) << "energy grew: the blow-up was published";
  EXPECT_GE(lowestBottom(*w), -0.004) << "a particle went through the floor";
}

// ks = 1e7 N/m for 0.3 g particles at dt = 1e-4 s (period ~ 3 us): the stability limit of the
// springs (2 sqrt(m / k), Gershgorin's bound: ~2 us) needs 64 sub-steps. With max_substeps = 8
// the scene is refused when it is built, naming dt and the limit; with 128 allowed, every step is
// sub-stepped from the start and the motion stays bounded.
TEST(Robustness, StiffnessFarTooHigh) {
  core::SceneConfig scene =
      core::parseScene(ballScene("{dt: 1.0e-4, max_substeps: 8}", "{ks: 1.0e7}"), "ks.yaml");
  try {
    core::World refused(scene);
    ADD_FAILURE() << "ks = 1e7 N/m at dt = 1e-4 s with max_substeps = 8 was accepted";
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("ks.yaml: integrator.dt = 0.0001 s exceeds the "
                                         "stability limit"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("of the springs of organ 'ball'"), std::string::npos)
        << e.what();
  }
  scene.integrator.max_substeps = 128;
  core::World w(scene);
  const double e0 = w.totalEnergy();  // gravity's m g z: ~2.7 mJ
  ASSERT_GT(e0, 1e-3);
  int sub = 1;
  EXPECT_EQ(stepChecked(&w, 40, &sub), 0);
  EXPECT_EQ(sub, 64);
  EXPECT_GE(lowestBottom(w), -0.004);
  // Nothing drives the ball (the press is static, drag dissipates): the energy may not grow.
  EXPECT_LE(w.totalEnergy(), e0 * (1.0 + 1e-3)) << "energy grew: the blow-up was published";
}

// The press jumps 4.5 cm down in one step (deep into the ball): either the world absorbs it
// (contacts resolved, finite, nothing through the floor) or refuses the step and stays as it was.
TEST(Robustness, ObstacleThatJumps) {
  core::World w(
      core::parseScene(ballScene("{dt: 1.0e-4, max_substeps: 8}", "{ks: 20.0}"), "jump.yaml"));
  stepChecked(&w, 5);
  core::Isometry3 pose = core::Isometry3::Identity();
  pose.translation() = core::Vec3(0.0, 0.0, 0.015);
  w.setObstaclePose("press", pose);
  stepChecked(&w, 20);
  EXPECT_GE(lowestBottom(w), -0.004) << "the jump pushed particles through the floor";
}

// Every bad call is refused with its code, and the world is unchanged by it.
TEST(Robustness, BadCallsLeaveTheWorldUnchanged) {
  core::World w(core::parseScene(ballScene("{dt: 1.0e-4}", "{ks: 20.0}"), "calls.yaml"));
  stepChecked(&w, 3);
  const core::World before(w);
  const auto expectCode = [&](core::ErrorCode code, const std::string& what, auto&& call) {
    try {
      call();
      ADD_FAILURE() << what << ": accepted";
    } catch (const core::Error& e) {
      EXPECT_EQ(e.code(), code) << what << ": " << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << what << ": untyped exception " << e.what();
    }
    EXPECT_TRUE(sameState(before, w)) << what << " changed the world";
  };
  core::Isometry3 nan_pose = core::Isometry3::Identity();
  nan_pose.translation().x() = kNaN;
  expectCode(core::ErrorCode::kInvalidArgument, "NaN obstacle pose",
             [&] { w.setObstaclePose("press", nan_pose); });
  expectCode(core::ErrorCode::kNotFound, "unknown obstacle",
             [&] { w.setObstaclePose("pres", core::Isometry3::Identity()); });
  expectCode(core::ErrorCode::kNotFound, "unknown obstacle motion",
             [&] { w.setObstacleMotion("pres", "{type: static}"); });
  expectCode(core::ErrorCode::kInvalidArgument, "NaN respiration sample",
             [&] { w.pushRespirationSample(0.1, kNaN); });
  expectCode(core::ErrorCode::kInvalidArgument, "Inf respiration time",
             [&] { w.pushRespirationSample(std::numeric_limits<double>::infinity(), 0.5); });
  expectCode(core::ErrorCode::kNotFound, "unknown organ add",
             [&] { w.addParticles("liver", core::Vec3::Zero(), 0.01, 3); });
  expectCode(core::ErrorCode::kInvalidArgument, "NaN add point",
             [&] { w.addParticles("ball", core::Vec3(kNaN, 0, 0), 0.01, 3); });
  expectCode(core::ErrorCode::kInvalidArgument, "negative add count",
             [&] { w.addParticles("ball", core::Vec3(0, 0, 0.02), 0.01, -3); });
  expectCode(core::ErrorCode::kInvalidArgument, "NaN remove radius",
             [&] { w.removeParticles("ball", core::Vec3(0, 0, 0.02), kNaN, 3); });
  expectCode(core::ErrorCode::kNotFound, "unknown organ metrics", [&] { w.organMetrics("liver"); });
  expectCode(core::ErrorCode::kNotFound, "unknown organ replace",
             [&] { w.replaceOrgan("liver", w.organReconstruction("ball")); });
  expectCode(core::ErrorCode::kInvalidArgument, "NaN advance", [&] { w.advance(kNaN); });
  expectCode(core::ErrorCode::kInvalidArgument, "negative advance", [&] { w.advance(-1.0); });
  expectCode(core::ErrorCode::kInvalidArgument, "zero threads", [&] { w.setThreads(0); });
  // Malformed driver YAML: a parse or config error, and the old driver stays.
  for (const char* bad : {"{type: [", "{type: keyframes}", "{type: teleport}",
                          "{type: keyframes, keyframes: [{time: .nan}]}"}) {
    try {
      w.setObstacleMotion("press", bad);
      ADD_FAILURE() << "motion '" << bad << "' accepted";
    } catch (const core::Error& e) {
      EXPECT_TRUE(e.code() == core::ErrorCode::kParseError ||
                  e.code() == core::ErrorCode::kConfigError)
          << bad << ": " << e.what();
    }
    EXPECT_TRUE(sameState(before, w)) << bad;
  }
  for (const char* bad : {"{model: [", "{model: lujan, period: -4}",
                          "{model: trace, file: /nonexistent/trace.csv}"}) {
    try {
      w.setRespiration(bad);
      ADD_FAILURE() << "respiration '" << bad << "' accepted";
    } catch (const core::Error& e) {
      EXPECT_NE(e.code(), core::ErrorCode::kInternal) << bad << ": " << e.what();
    }
    EXPECT_TRUE(sameState(before, w)) << bad;
  }
  // The world still steps after all that, exactly as its copy does.
  core::World twin(before);
  w.step();
  twin.step();
  EXPECT_TRUE(sameState(twin, w)) << "the refused calls changed what the next step does";
}

// A reconstruction with a NaN particle is refused by replaceOrgan; a corrupted world file by
// load(); the previous model stays (particle count and positions unchanged).
TEST(Robustness, BadModelsDoNotReplaceTheCurrentOne) {
  core::World w(core::parseScene(ballScene("{dt: 1.0e-4}", "{ks: 20.0}"), "models.yaml"));
  const core::World before(w);
  core::OrganReconstruction bad = w.organReconstruction("ball");
  bad.particles.position[0].x() = kNaN;
  EXPECT_THROW(w.replaceOrgan("ball", bad), core::Error);
  EXPECT_TRUE(sameState(before, w));
  core::OrganReconstruction empty = w.organReconstruction("ball");
  empty.particles.clear();
  EXPECT_THROW(w.replaceOrgan("ball", empty), core::Error);
  EXPECT_TRUE(sameState(before, w));

  char tmpl[] = "/tmp/pom_robust_XXXXXX";
  const int fd = mkstemp(tmpl);
  ASSERT_GE(fd, 0);
  close(fd);
  const std::string path = tmpl;
  w.save(path);
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  ASSERT_GT(bytes.size(), 100u);
  for (const std::string& corrupt : {bytes.substr(0, bytes.size() / 2), bytes + "x",
                                     std::string("POMWORLD") + std::string(8, '\xff'), [&] {
                                       std::string b = bytes;
                                       b[b.size() - 20] ^= 1;
                                       return b;
                                     }()}) {
    {
      std::ofstream out(path, std::ios::binary | std::ios::trunc);
      out << corrupt;
    }
    EXPECT_THROW(w.load(path), core::ParseError);
    EXPECT_TRUE(sameState(before, w));
    EXPECT_EQ(w.particles().size(), before.particles().size());
  }
  std::remove(path.c_str());
}
