// The World: rest invariants, contact (no particle ever crosses an obstacle, organs do not pass
// through each other), damping, springs vs LJ behaviour, fracture, rollback, the API.
#include "particle_organ_model/core/anim/world.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <sstream>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/anim/obstacle.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"
#include "particle_organ_model/core/shapes/rtstruct.hpp"

using namespace particle_organ_model::core;

namespace {

// A small LJ ball (about 250 particles of R = 2.5 mm) above a floor.
/// ballScene's extra_organ line for the fcc lattice fill (the default is the layered
/// reconstruction).
const std::string kLattice = "    fill: lattice\n";

std::string ballScene(const std::string& links, const std::string& extra_organ = "",
                      const std::string& obstacles = "", const std::string& top = "") {
  return top + R"(
integrator: {dt: 1.0e-4}
organs:
  - name: ball
    shape: "sphere:r=0.02,center=0;0;0.021"
    layers:
      - {name: skin, radius: 0.0025, density: 1060, lj: {m: 12, n: 6, e: 1.0e-5}}
    relax_steps: 400
    links: )" +
         links + "\n" + extra_organ + R"(
obstacles:
  - {name: floor, type: plane, normal: [0, 0, 1]}
)" + obstacles;
}

}  // namespace

TEST(World, RestStateInvariants) {
  World w(parseScene(ballScene("{mode: lj, drag: 0.005}"), "t.yaml"));
  ASSERT_EQ(w.organNames().size(), 1u);
  const auto m = w.metrics();
  ASSERT_EQ(m.size(), 1u);
  EXPECT_GT(m[0].particles, 150u);
  EXPECT_EQ(m[0].volume_ratio, 1.0);
  EXPECT_EQ(m[0].max_displacement, 0.0);
  EXPECT_EQ(m[0].components, 1);
  EXPECT_EQ(m[0].broken_springs, 0);
  EXPECT_NEAR(m[0].rest_volume, 4.0 / 3.0 * M_PI * 8e-6, 0.03 * 4.0 / 3.0 * M_PI * 8e-6);
  EXPECT_EQ(w.time(), 0.0);
  EXPECT_EQ(w.restPositions().size(), w.particles().size());
}

// The quench before t = 0 is explicit: at an explicit dt far above the links' limit (which the run
// would sub-step) it stays within half that limit instead of diverging (it blew up to 1e35 m and
// the placement check then refused the scene as overlapping the floor).
TEST(World, RelaxationAtALargeExplicitStepStaysStable) {
  std::string scene = ballScene("{mode: lj, drag: 0.005}");
  const std::string from = "integrator: {dt: 1.0e-4}";
  scene.replace(scene.find(from), from.size(), "integrator: {dt: 0.01, max_substeps: 1024}");
  std::unique_ptr<World> w;
  ASSERT_NO_THROW(w = std::make_unique<World>(parseScene(scene, "t.yaml")));
  const Vec3 centre(0, 0, 0.021);
  ASSERT_GT(w->restPositions().size(), 150u);
  for (const Vec3& p : w->restPositions()) ASSERT_LT((p - centre).norm(), 0.0201);
}

// An explicit volume term is a stiffness too (K / |V0| g g^T): the step's limit counts it, so a
// stiff bulk modulus is sub-stepped from the first step instead of blowing up its breathing mode.
TEST(World, ExplicitLimitCountsTheVolumeTerm) {
  const double soft = World(parseScene(ballScene("{mode: springs}"), "t.yaml")).springStepLimit();
  const std::string bulk = "    bulk_modulus: 1.0e6\n    velocity: [0, 0, -0.5]\n";
  const double stiff =
      World(parseScene(ballScene("{mode: springs}", bulk), "t.yaml")).springStepLimit();
  ASSERT_TRUE(std::isfinite(soft));
  EXPECT_LT(stiff, 0.5 * soft);
  std::string scene = ballScene("{mode: springs}", bulk);
  const std::string from = "integrator: {dt: 1.0e-4}";
  std::ostringstream dt;
  dt << "integrator: {dt: " << 0.8 * soft << ", max_substeps: 64}";
  scene.replace(scene.find(from), from.size(), dt.str());
  World w(parseScene(scene, "t.yaml"));
  const StepReport first = w.step();
  EXPECT_TRUE(first.ok);
  EXPECT_GE(first.substeps, 2);
  const StepReport rest = w.advance(0.03);  // falls 1 mm onto the floor and bounces
  EXPECT_TRUE(rest.ok) << rest.message;
  EXPECT_EQ(rest.refused_steps, 0);
  for (const Vec3& v : w.particles().velocity) ASSERT_TRUE(v.allFinite());
  EXPECT_NEAR(w.metrics()[0].volume_ratio, 1.0, 0.02);
}

// contact.project_rest: a spring ball whose bottom crosses the floor by 1.5 mm at rest. Moved out
// before its springs take their rest lengths (and its anti-overlap starting below its closest
// rest pair), it stays at rest; without, the first contact projection kicks it. The lattice
// fill: its centres stay above the floor (the projection moves only those); the layered fill
// packs skin centres 1 mm below it, and its ball, kicked so, is refused at dt = 1e-4 s (a speed
// above max_speed).
TEST(World, ProjectRestPutsTheRestStateAtEquilibriumWithTheWalls) {
  for (const bool project : {false, true}) {
    std::string scene = ballScene("{mode: springs, drag: 0.005}", kLattice, "",
                                  project ? "contact: {project_rest: true}\n" : "");
    const std::string from = "center=0;0;0.021";
    scene.replace(scene.find(from), from.size(), "center=0;0;0.0165");
    World w(parseScene(scene, "t.yaml"));
    const ParticleSet& ps = w.particles();
    double lowest = 1.0;  // the smallest z - R at rest [m]
    for (std::size_t i = 0; i < ps.size(); ++i)
      lowest = std::min(lowest, w.restPositions()[i].z() - ps.radius[i]);
    ASSERT_TRUE(w.advance(0.01).ok);
    const double moved = w.metrics()[0].max_displacement;
    if (project) {
      EXPECT_GT(lowest, -1e-9);
      EXPECT_LT(moved, 2e-5);
    } else {
      EXPECT_LT(lowest, -1e-3);
      EXPECT_GT(moved, 2e-4);
    }
  }
  // A model built elsewhere (calibration, the node's reconstruct service) and handed to
  // replaceOrgan is moved out as well.
  std::string plain = ballScene("{mode: springs, drag: 0.005}", kLattice);
  std::string projected =
      ballScene("{mode: springs, drag: 0.005}", kLattice, "", "contact: {project_rest: true}\n");
  for (std::string* sc : {&plain, &projected}) {
    const std::string from = "center=0;0;0.021";
    sc->replace(sc->find(from), from.size(), "center=0;0;0.0165");
  }
  const OrganReconstruction model = World(parseScene(plain, "t.yaml")).organReconstruction("ball");
  World w(parseScene(projected, "t.yaml"));
  w.replaceOrgan("ball", model);
  double lowest = 1.0;
  for (std::size_t i = 0; i < w.particles().size(); ++i)
    lowest = std::min(lowest, w.restPositions()[i].z() - w.particles().radius[i]);
  EXPECT_GT(lowest, -1e-9);
}

TEST(World, DeformedSurfaceAtRestEqualsInputBoundary) {
  World w(parseScene(ballScene("{mode: springs}"), "t.yaml"));
  const auto s = w.surfaces();
  ASSERT_EQ(s.size(), 1u);
  const TriangleMesh& input = w.organReconstruction("ball").surface;
  ASSERT_EQ(s[0].mesh.vertices.size(), input.vertices.size());
  ASSERT_GT(input.vertices.size(), 100u);
  for (std::size_t i = 0; i < input.vertices.size(); ++i)
    ASSERT_EQ(s[0].mesh.vertices[i], input.vertices[i]) << i;  // bitwise: round-off free
  EXPECT_EQ(s[0].mesh.triangles, input.triangles);
  // The same after steps that do not move anything (no gravity, at rest on nothing).
  w.advance(0.002);
  const auto s2 = w.surfaces();
  double err = 0;
  for (std::size_t i = 0; i < input.vertices.size(); ++i)
    err = std::max(err, (s2[0].mesh.vertices[i] - input.vertices[i]).norm());
  EXPECT_LT(err, 1e-9);
}

TEST(World, NoParticleEverCrossesAnObstacle) {
  // A ball shot at 3 m/s into a floor, a thin plate, a sphere and a capsule, with a plate moving
  // down onto it: after every step every particle is at distance >= R from every obstacle.
  const std::string obstacles = R"(
  - {name: thin, type: box, half_extents: [0.004, 0.05, 0.05], pose: {position: [0.035, 0, 0.02]}}
  - {name: bead, type: sphere, radius: 0.01, pose: {position: [-0.03, 0, 0.01]}}
  - {name: rod, type: capsule, radius: 0.004, length: 0.1, pose: {position: [0, 0.03, 0.01], rpy: [0, 1.5707963, 0]}}
  - name: press
    type: box
    half_extents: [0.05, 0.05, 0.004]
    pose: {position: [0, 0, 0.06]}
    motion: {type: keyframes, keyframes: [{time: 0, position: [0, 0, 0.06]}, {time: 0.05, position: [0, 0, 0.03]}]}
)";
  SceneConfig sc = parseScene(
      ballScene("{mode: lj, drag: 0.001}", "    velocity: [3, 0, -2]", obstacles), "t.yaml");
  World w(sc);
  std::vector<std::shared_ptr<Obstacle>> obs;
  for (const auto& oc : sc.obstacles) {
    std::shared_ptr<ObstacleShape> shape;
    if (oc.type == ObstacleConfig::Type::kPlane)
      shape = std::make_shared<PlaneShape>(oc.normal, oc.size);
    if (oc.type == ObstacleConfig::Type::kBox) shape = std::make_shared<BoxShape>(oc.half_extents);
    if (oc.type == ObstacleConfig::Type::kSphere) shape = std::make_shared<SphereShape>(oc.radius);
    if (oc.type == ObstacleConfig::Type::kCapsule)
      shape = std::make_shared<CapsuleShape>(oc.radius, oc.length);
    obs.push_back(std::make_shared<Obstacle>(oc, shape));
  }
  double worst = 1e9;
  for (int s = 0; s < 400; ++s) {
    const StepReport r = w.step();
    ASSERT_TRUE(r.ok) << r.message;
    for (auto& o : obs) o->update(w.time(), 0.0);
    const ParticleSet& ps = w.particles();
    for (std::size_t i = 0; i < ps.size(); ++i)
      for (auto& o : obs) {
        Vec3 n;
        const double d = o->distance(ps.position[i], &n);
        worst = std::min(worst, d - ps.radius[i]);
      }
  }
  EXPECT_GE(worst, -1e-9);
}

// motion.lag: a respiration-driven obstacle follows a(t - lag); the unlagged one a(t).
TEST(World, LaggedObstacleFollowsTheSignalLater) {
  const std::string obstacles = R"(  - name: prompt
    type: sphere
    radius: 0.01
    pose: {position: [0.1, 0, 0.05]}
    motion: {type: respiration, direction: [0, 0, -1], travel: 0.02}
  - name: late
    type: sphere
    radius: 0.01
    pose: {position: [-0.1, 0, 0.05]}
    motion: {type: respiration, direction: [0, 0, -1], travel: 0.02, lag: 0.1}
)";
  const std::string top = "respiration: {model: sinusoid, period: 1.0, amplitude: 1.0}\n";
  World w(parseScene(ballScene("{mode: lj, drag: 0.005}", "", obstacles, top), "t.yaml"));
  auto z = [&](const std::string& name) {
    for (const auto& v : w.obstacles())
      if (v.name == name) return v.pose.translation().z();
    ADD_FAILURE() << "no obstacle " << name;
    return 0.0;
  };
  std::map<int, double> prompt_at;  // step -> z of the unlagged sphere
  const int lag_steps = 1000;       // 0.1 s at dt = 1e-4 s
  for (int k = 1; k <= lag_steps + 300; ++k) {
    ASSERT_TRUE(w.step().ok);
    prompt_at[k] = z("prompt");
    if (k > lag_steps && k % 50 == 0) {
      EXPECT_NEAR(z("late"), prompt_at[k - lag_steps], 1e-9) << "step " << k;
    }
  }
  EXPECT_GT(std::abs(z("late") - z("prompt")), 1e-3);  // the lag is visible
}

TEST(World, OrgansRepelAndDoNotPassThroughEachOther) {
  const std::string second = R"(
  - name: other
    shape: "sphere:r=0.02,center=0.06;0;0.021"
    layers:
      - {name: skin, radius: 0.0025, density: 1060, lj: {m: 12, n: 6, e: 1.0e-5}}
    relax_steps: 400
    velocity: [-1.5, 0, 0]
    links: {mode: lj, drag: 0.001}
)";
  World w(parseScene(ballScene("{mode: lj, drag: 0.001}", "    velocity: [1.5, 0, 0]\n" + second),
                     "t.yaml"));
  double closest = 1e9;
  for (int s = 0; s < 600; ++s) {
    ASSERT_TRUE(w.step().ok);
    const ParticleSet& ps = w.particles();
    for (std::size_t i = 0; i < ps.size(); ++i)
      for (std::size_t j = i + 1; j < ps.size(); ++j)
        if (ps.organ[i] != ps.organ[j])
          closest = std::min(
              closest, (ps.position[i] - ps.position[j]).norm() / (ps.radius[i] + ps.radius[j]));
    // The organs stay on their sides: every particle of `ball` left of every one of `other`
    // would be too strict after sliding; the centroids must never cross.
    const auto m = w.metrics();
    ASSERT_LT(m[0].centroid.x(), m[1].centroid.x());
  }
  EXPECT_LT(closest, 1.0);  // they touched
  EXPECT_GT(closest, 0.6);  // and never interpenetrated
}

TEST(World, EnergyDecreasesUnderDampingWithStaticObstacles) {
  World w(parseScene(ballScene("{mode: lj, drag: 0.01}", "    velocity: [0.5, 0.2, -1.0]", "",
                               "gravity: [0, 0, -9.81]\n"),
                     "t.yaml"));
  double e = w.totalEnergy();
  const double e0 = e;
  for (int k = 0; k < 40; ++k) {
    ASSERT_TRUE(w.advance(0.005).ok);
    const double en = w.totalEnergy();
    // Dissipation only: drag, friction, inelastic contact. Allow round-off of the LJ energy.
    EXPECT_LE(en, e + 1e-9 * std::abs(e0) + 1e-12) << "t = " << w.time();
    e = en;
  }
  EXPECT_LT(e, e0);
}

TEST(World, AskingTheEnergyDoesNotChangeTheMotion) {
  // The explicit steps do not evaluate their end forces; the energy is evaluated when asked, on
  // a copy, with the neighbour lists put back: a world that is asked every step moves bit for
  // bit like one that is never asked.
  const SceneConfig sc =
      parseScene(ballScene("{mode: lj, drag: 0.01}", "    velocity: [0.5, 0.2, -1.0]", "",
                           "gravity: [0, 0, -9.81]\n"),
                 "t.yaml");
  World asked(sc), quiet(sc);
  for (int k = 0; k < 40; ++k) {
    ASSERT_TRUE(asked.advance(0.005).ok);
    ASSERT_TRUE(quiet.advance(0.005).ok);
    const double e = asked.potentialEnergy();
    ASSERT_TRUE(std::isfinite(e)) << "t = " << asked.time();
    EXPECT_EQ(asked.potentialEnergy(), e) << "asked twice";
  }
  const ParticleSet& a = asked.particles();
  const ParticleSet& b = quiet.particles();
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.position.data(), b.position.data(), a.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(a.velocity.data(), b.velocity.data(), a.size() * sizeof(Vec3)), 0);
}

TEST(World, ExplicitStepsGiveTheSameBitsOnOneAndTwoThreads) {
  // An LJ ball (relaxed before t = 0; the two threads' ranges split it, so particles near the
  // split get pair forces from both) and a spring ball (more springs than the pooled spring
  // path's threshold) dropped on a floor: LJ, springs, contact, fracture and the neighbour lists
  // on the pool; the state after 150 steps is bitwise the one-thread state.
  const std::string y = R"(
gravity: [0, 0, -9.81]
integrator: {dt: 1.0e-4}
organs:
  - name: soft
    shape: "sphere:r=0.045,center=0;0;0.0451"
    layers:
      - {name: skin, radius: 0.0022, density: 1060, lj: {m: 12, n: 6, e: 1.0e-5}}
    relax_steps: 50
    links: {mode: lj, drag: 0.005}
  - name: firm
    shape: "sphere:r=0.03,center=0.08;0;0.0401"
    layers:
      - {name: skin, radius: 0.0022, density: 1060, lj: {m: 12, n: 6, e: 1.0e-5}}
    links: {mode: springs, drag: 0.005, springs: {ks: 20, kd: 0.001, cohesion: 0.01, range: 1.5}}
obstacles:
  - {name: floor, type: plane, normal: [0, 0, 1], friction: 0.3}
)";
  const SceneConfig sc = parseScene(y, "t.yaml");
  std::vector<ParticleSet> out;
  std::size_t w_soft_particles = 0;
  for (int t : {1, 2}) {
    World w(sc);
    w.setThreads(t);
    w_soft_particles = w.metrics()[0].particles;
    for (int k = 0; k < 150; ++k) ASSERT_TRUE(w.step().ok) << t << " threads, step " << k;
    out.push_back(w.particles());
  }
  const ParticleSet& a = out[0];
  const ParticleSet& b = out[1];
  ASSERT_GT(a.size(), 2048u);                 // above the World's serial threshold
  ASSERT_GT(w_soft_particles, a.size() / 2);  // the split lies inside the LJ ball
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.position.data(), b.position.data(), a.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(a.velocity.data(), b.velocity.data(), a.size() * sizeof(Vec3)), 0);
}

// Largest displacement from rest once the rigid translation (centroid shift) is removed.
double shapeDeformation(const World& w) {
  const ParticleSet& ps = w.particles();
  const auto& rest = w.restPositions();
  Vec3 c = Vec3::Zero(), cr = Vec3::Zero();
  for (std::size_t i = 0; i < ps.size(); ++i) {
    c += ps.position[i];
    cr += rest[i];
  }
  c /= ps.size();
  cr /= ps.size();
  double d = 0;
  for (std::size_t i = 0; i < ps.size(); ++i)
    d = std::max(d, ((ps.position[i] - c) - (rest[i] - cr)).norm());
  return d;
}

TEST(World, SpringsRecoverLjFlows) {
  // Press by 30 % and release: the spring organ returns to its rest shape (elastic), the LJ organ
  // keeps a permanent deformation (the particles slid: plastic), as the paper describes.
  const std::string plate = R"(
  - name: plate
    type: box
    half_extents: [0.05, 0.05, 0.004]
    pose: {position: [0, 0, 0.0455]}
    motion:
      type: keyframes
      keyframes: [{time: 0, position: [0, 0, 0.0455]}, {time: 0.08, position: [0, 0, 0.0335]},
                  {time: 0.16, position: [0, 0, 0.0455]}, {time: 1, position: [0, 0, 0.0455]}]
)";
  World springs(
      parseScene(ballScene("{mode: springs, drag: 0.02, springs: {ks: 20, range: 1.5}}", "", plate),
                 "t.yaml"));
  World lj(parseScene(ballScene("{mode: lj, drag: 0.02}", "", plate), "t.yaml"));
  double peak_s = 0, peak_l = 0;
  for (int k = 0; k < 35; ++k) {
    ASSERT_TRUE(springs.advance(0.01).ok);
    ASSERT_TRUE(lj.advance(0.01).ok);
    peak_s = std::max(peak_s, shapeDeformation(springs));
    peak_l = std::max(peak_l, shapeDeformation(lj));
  }
  const double after_s = shapeDeformation(springs);
  const double after_l = shapeDeformation(lj);
  EXPECT_GT(peak_s, 0.003);
  EXPECT_GT(peak_l, 0.003);
  EXPECT_LT(after_s, 0.25 * peak_s) << "springs: elastic recovery " << after_s << " / " << peak_s;
  EXPECT_GT(after_l, 0.5 * peak_l) << "LJ: plastic " << after_l << " / " << peak_l;
  EXPECT_EQ(springs.metrics()[0].components, 1);
  EXPECT_EQ(springs.metrics()[0].broken_springs, 0);
}

// The lattice fill: the layered fill's ball hitting the floor at 3 m/s is refused at dt = 1e-4 s
// (a speed above max_speed: the contact laws are not in the explicit step's limit).
TEST(World, SpringsBreakPastTheCohesionThreshold) {
  const std::string top = "gravity: [0, 0, -9.81]\n";
  World weak(parseScene(ballScene("{mode: springs, springs: {ks: 5, cohesion: 0.03, range: 1.5}}",
                                  kLattice + "    velocity: [0, 0, -3]", "", top),
                        "t.yaml"));
  World strong(parseScene(ballScene("{mode: springs, springs: {ks: 5, range: 1.5}}",
                                    kLattice + "    velocity: [0, 0, -3]", "", top),
                          "t.yaml"));
  ASSERT_TRUE(weak.advance(0.03).ok);
  ASSERT_TRUE(strong.advance(0.03).ok);
  EXPECT_GT(weak.metrics()[0].broken_springs, 0);
  EXPECT_EQ(strong.metrics()[0].broken_springs, 0);
  // Broken springs stay broken (permanent) and the count never decreases.
  const int b = weak.metrics()[0].broken_springs;
  ASSERT_TRUE(weak.advance(0.01).ok);
  EXPECT_GE(weak.metrics()[0].broken_springs, b);
}

TEST(World, SpringsTooStiffForDtAreSubSteppedFromTheStartOrRefused) {
  // dt far beyond the stability limit of stiff springs: 2 sqrt(m / k) by Gershgorin's bound is
  // 3.9e-5 s here (ks = 5000 N/m, 0.07 g particles, about 12 springs each), so dt = 2 ms needs
  // 64 sub-steps (2e-3 / 32 = 6.3e-5 is not below it, 2e-3 / 64 = 3.1e-5 is).
  SceneConfig sc = parseScene(
      ballScene("{mode: springs, springs: {ks: 5000, range: 1.5}}", "    velocity: [0, 0, -2]"),
      "t.yaml");
  sc.integrator.dt = 2e-3;
  sc.integrator.max_substeps = 32;
  try {
    World w(sc);
    ADD_FAILURE() << "a scene needing 64 sub-steps was accepted with max_substeps = 32";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("t.yaml: integrator.dt = 0.002 s exceeds the stability limit"),
              std::string::npos)
        << m;
    EXPECT_NE(m.find("of the springs of organ 'ball'"), std::string::npos) << m;
    EXPECT_NE(m.find("max_substeps = 32 (needs 64)"), std::string::npos) << m;
  }
  // With enough sub-steps every step takes exactly 64, and the motion stays bounded: the energy
  // never exceeds the initial one by more than the work of gravity (none here) and the floor.
  sc.integrator.max_substeps = 64;
  World w(sc);
  const double e0 = w.totalEnergy();
  for (int s = 0; s < 20; ++s) {
    const StepReport r = w.step();
    ASSERT_TRUE(r.ok) << r.message;
    EXPECT_EQ(r.substeps, 64);
    for (const auto& p : w.particles().position) ASSERT_TRUE(p.allFinite());
    EXPECT_LE(w.totalEnergy(), e0 * 1.05 + 1e-9) << "step " << s;
  }
}

TEST(World, TooLargeAStepIsRefusedWithoutChangingTheState) {
  // LJ links (no spring limit) at dt = 2 ms: the particles (R = 2.5 mm) falling at 2 m/s move
  // more than their radius in a step (the speed limit R / h = 1.25 m/s), so every step is
  // sub-stepped up to max_substeps = 1 and refused, and rolled back bitwise.
  SceneConfig sc =
      parseScene(ballScene("{mode: lj, drag: 0.0}", "    velocity: [0, 0, -2]"), "t.yaml");
  sc.integrator.dt = 2e-3;
  sc.integrator.max_substeps = 1;
  // No quench: at dt = 2 ms it throws the ball about 3e11 m away, through the floor (which the
  // World's start-up check then refuses: 42 % of the particles inside the floor).
  sc.organs[0].relax_steps = 0;
  // Every particle of radius R (no smaller edge particles, which would lower the speed limit).
  sc.organs[0].edge_radius_ratio = 1.0;
  World w(sc);
  const std::vector<Vec3> before = w.particles().position;
  const std::vector<Vec3> before_v = w.particles().velocity;
  const StepReport r = w.step();
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.refused_steps, 1);
  EXPECT_NE(r.message.find("refused after 1 sub-steps"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("lower integrator.dt or raise integrator.max_substeps"),
            std::string::npos)
      << r.message;
  EXPECT_EQ(w.time(), 0.0);
  EXPECT_EQ(w.stepCount(), 0u);
  EXPECT_EQ(w.particles().position, before);  // rolled back bitwise
  EXPECT_EQ(w.particles().velocity, before_v);
  // With sub-steps: at h = 1 ms the limit R / h = 2.5 m/s is above 2 m/s, so 2 are enough.
  sc.integrator.max_substeps = 8;
  World w2(sc);
  const StepReport r2 = w2.step();
  ASSERT_TRUE(r2.ok) << r2.message;
  EXPECT_EQ(r2.substeps, 2);
}

TEST(World, AZoneRadiusScalesTheFillsEdgeParticles) {
  // A box (sharp edges: the fill adds edge particles there) whose skin is a zone of radius
  // 2 mm and mass 0.1 g. An edge particle of radius r < R = 2.5 mm gets 2 mm x r / R and
  // 0.1 g x (r / R)^3: every particle keeps the zone's mass / radius^3 and stays inside.
  const SceneConfig sc = parseScene(R"(
integrator: {dt: 1.0e-4}
organs:
  - name: block
    shape: "box:x=0.03,y=0.02,z=0.015"
    layers:
      - {name: skin, radius: 0.0025, density: 1060}
    links: {mode: springs, springs: {ks: 5.0}}
    zones:
      - {name: skin_zone, layer: skin, radius: 0.002, mass: 1.0e-4}
)",
                                    "t.yaml");
  const World w(sc);
  const ParticleSet& ps = w.particles();
  ASSERT_GT(ps.size(), 20u);
  std::size_t edge = 0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    EXPECT_LE(ps.radius[i], 0.002) << i;
    edge += ps.radius[i] < 0.002;
    EXPECT_NEAR(ps.mass[i] / std::pow(ps.radius[i], 3), 1.0e-4 / std::pow(0.002, 3),
                1e-9 * 1.0e-4 / std::pow(0.002, 3))
        << i;
    // Inside the box (half sizes 15, 10, 7.5 mm), as the model's sphere was.
    const Vec3& p = ps.position[i];
    EXPECT_LE(std::abs(p.x()) + ps.radius[i], 0.015 * (1.0 + 1e-6)) << i;
    EXPECT_LE(std::abs(p.y()) + ps.radius[i], 0.010 * (1.0 + 1e-6)) << i;
    EXPECT_LE(std::abs(p.z()) + ps.radius[i], 0.0075 * (1.0 + 1e-6)) << i;
  }
  EXPECT_GT(edge, 0u);
}

TEST(World, TotalParticleLimit) {
  const std::string scene = ballScene("{mode: lj, drag: 0.005}");
  const std::size_t n0 = World(parseScene(scene, "t.yaml")).particles().size();
  ASSERT_GT(n0, 100u);
  // Built above the limit: refused, naming both numbers.
  try {
    World w(parseScene("max_particles: 100\n" + scene, "t.yaml"));
    ADD_FAILURE() << "a world of " << n0 << " particles was built with max_particles = 100";
  } catch (const LimitExceeded& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(n0) +
                                         " particles, more than max_particles = 100"),
              std::string::npos)
        << e.what();
  }
  // Filling beyond it: refused and nothing added.
  World w(parseScene("max_particles: " + std::to_string(n0 + 5) + "\n" + scene, "t.yaml"));
  EXPECT_THROW(w.addParticles("ball", Vec3(0, 0, 0.021), 0.005, 6), LimitExceeded);
  EXPECT_EQ(w.particles().size(), n0);
  EXPECT_EQ(w.addParticles("ball", Vec3(0, 0, 0.021), 0.005, 5), 5);
  EXPECT_EQ(w.particles().size(), n0 + 5);
  // A scene event adding more than the limit is refused when the scene is read.
  EXPECT_THROW(
      parseScene("max_particles: 50\n" + scene +
                     "events:\n  - {type: add_particles, time: 0.1, organ: ball, count: 51}\n",
                 "t.yaml"),
      ConfigError);
}

TEST(World, Rk4IsSelectableAndConservesMomentum) {
  // No gravity, no contact (the ball floats 1 mm above the floor), no drag: internal forces only,
  // so the centroid moves at the initial velocity: x_c(t) = x_c(0) + v t.
  SceneConfig sc =
      parseScene(ballScene("{mode: springs, drag: 0.0}", "    velocity: [0.1, 0, 0]"), "t.yaml");
  sc.integrator.method = IntegratorMethod::kRk4;
  World w(sc);
  ASSERT_TRUE(w.advance(0.01).ok);
  Vec3 c = Vec3::Zero(), c0 = Vec3::Zero(), p = Vec3::Zero();
  const ParticleSet& ps = w.particles();
  double m = 0.0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    c += ps.mass[i] * ps.position[i];
    c0 += ps.mass[i] * w.restPositions()[i];
    p += ps.mass[i] * ps.velocity[i];
    m += ps.mass[i];
  }
  EXPECT_NEAR(p.x() / m, 0.1, 1e-9);
  EXPECT_NEAR(p.y() / m, 0.0, 1e-9);
  EXPECT_NEAR((c - c0).x() / m, 0.1 * w.time(), 1e-9);
  EXPECT_NEAR(w.time(), 0.01, 1e-12);
}

TEST(World, FillingAndEmptyingApi) {
  World w(parseScene(ballScene("{mode: lj, drag: 0.005}"), "t.yaml"));
  const std::size_t n0 = w.particles().size();
  EXPECT_EQ(w.addParticles("ball", Vec3(0, 0, 0.021), 0.005, 10), 10);
  EXPECT_EQ(w.particles().size(), n0 + 10);
  ASSERT_TRUE(w.advance(0.02).ok);
  const int removed = w.removeParticles("ball", Vec3(0, 0, 0.021), 0.01, 5);
  EXPECT_EQ(removed, 5);
  EXPECT_EQ(w.particles().size(), n0 + 5);
  EXPECT_THROW(w.addParticles("nope", Vec3::Zero(), 0.01, 1), NotFound);
  EXPECT_THROW(w.addParticles("ball", Vec3(NAN, 0, 0), 0.01, 1), InvalidArgument);
  EXPECT_EQ(w.surfaces().size(), 1u);
  ASSERT_TRUE(w.advance(0.005).ok);
}

TEST(World, ObstacleAndRespirationApi) {
  SceneConfig sc = parseScene(
      ballScene("{mode: lj}", "", "", "respiration: {model: sinusoid, period: 2.0}\n"), "t.yaml");
  World w(sc);
  EXPECT_THROW(w.setObstacleMotion("nope", "{type: static}"), NotFound);
  EXPECT_THROW(w.setObstacleMotion("floor", "{type: wobble}"), ConfigError);
  try {  // a per-axis scale that would reach 0 (the sinusoid's range is [0, 1])
    w.setObstacleMotion("floor", "{type: respiration, expansion: [0, 0, -0.5]}");
    w.setObstacleMotion("floor", "{type: respiration, expansion: [0, -0.5, 0]}");
    SUCCEED();
  } catch (const ConfigError& e) {
    ADD_FAILURE() << e.what();
  }
  try {  // a new driver whose range takes the floor's scale to 0 is refused, the old one kept
    w.setRespiration("{model: sinusoid, period: 2.0, amplitude: 2.0}");
    ADD_FAILURE() << "a driver taking a scale to 0 was accepted";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "respiration: obstacle 'floor': motion.expansion: a scale reaches 0 over the new "
                 "respiration amplitude range [0, 2]; it must stay > 0 (the previous driver is "
                 "kept)");
  }
  EXPECT_EQ(w.scene().respiration.amplitude, 1.0);
  w.setObstacleMotion("floor", "{type: static}");
  try {
    w.setRespiration("{model: sinusoid, period: 2.0, amplitude: 2.0}");
    w.setObstacleMotion("floor", "{type: respiration, expansion: [0, -0.5, 0]}");
    ADD_FAILURE() << "a scale reaching 0 was accepted";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "obstacle 'floor': motion.expansion: a scale reaches 0 over the respiration "
                 "amplitude range [0, 2]; it must stay > 0");
  }
  w.setRespiration("{model: sinusoid, period: 2.0}");
  w.setObstacleMotion("floor", "{type: respiration, direction: [0, 0, -1], travel: 0.01}");
  w.advance(0.5);  // a = 0.5 at a quarter period
  const auto v = w.obstacles();
  ASSERT_EQ(v.size(), 1u);
  EXPECT_NEAR(v[0].pose.translation().z(), -0.005, 1e-9);
  EXPECT_NEAR(w.respirationAmplitude(), 0.5, 1e-9);
  EXPECT_NEAR(w.respirationPhase(), 0.25, 1e-9);
  w.setObstaclePose("floor", makePose(Vec3(0, 0, -0.1), Vec3::Zero()));
  EXPECT_NEAR(w.obstacles()[0].pose.translation().z(), -0.1, 1e-15);
  w.setRespiration("{model: live}");
  w.pushRespirationSample(0.0, 0.2);
  w.pushRespirationSample(10.0, 0.2, 0.6);
  EXPECT_NEAR(w.respirationAmplitude(), 0.2, 1e-12);
  EXPECT_THROW(w.setRespiration("{model: lujan, n: 0}"), ConfigError);
}

TEST(World, CopyIsDeepAndResetReturnsToRest) {
  World a(parseScene(ballScene("{mode: lj, drag: 0.005}", "    velocity: [0, 0, -1]"), "t.yaml"));
  World b(a);
  ASSERT_TRUE(b.advance(0.01).ok);
  EXPECT_EQ(a.time(), 0.0);
  EXPECT_EQ(a.particles().position, a.restPositions());
  EXPECT_GT(b.metrics()[0].max_displacement, 0.0);
  b.reset();
  EXPECT_EQ(b.time(), 0.0);
  EXPECT_EQ(b.particles().position, a.particles().position);
}

TEST(World, SaveLoadRoundTripAndReplaceOrgan) {
  World a(parseScene(ballScene("{mode: lj}"), "t.yaml"));
  const std::string path = ::testing::TempDir() + "/world.pomw";
  a.save(path);
  World b(parseScene(ballScene("{mode: lj}"), "t.yaml"));
  b.advance(0.002);
  b.load(path);
  EXPECT_EQ(b.particles().size(), a.particles().size());
  EXPECT_EQ(b.particles().position, a.particles().position);
  {
    std::FILE* f = std::fopen(path.c_str(), "r+b");
    std::fseek(f, 40, SEEK_SET);
    std::fputc('x', f);
    std::fclose(f);
  }
  EXPECT_THROW(b.load(path), ParseError);
  EXPECT_THROW(b.load("/nonexistent/w.pomw"), Error);
  OrganReconstruction empty;
  EXPECT_THROW(b.replaceOrgan("ball", empty), InvalidArgument);
  EXPECT_THROW(b.replaceOrgan("nope", a.organReconstruction("ball")), NotFound);
  std::remove(path.c_str());
}

TEST(World, ZonesAndTrackedPoints) {
  const std::string zones = R"(
    zones:
      - {name: core, shape: "sphere:r=0.008,center=0;0;0.021", mass: 1.0e-3, lj: {e: 5.0e-5}}
    tracked_points:
      - {name: centre, position: [0, 0, 0.021]}
)";
  // The lattice fill: at LJ equilibrium, the relaxation leaves every particle where the zone
  // took it (the layered fill's relaxation moves particles across the zone's border).
  World w(parseScene(ballScene("{mode: lj}", kLattice + zones), "t.yaml"));
  const ParticleSet& ps = w.particles();
  int heavy = 0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const bool in = (ps.position[i] - Vec3(0, 0, 0.021)).norm() < 0.0075;
    if (in) {
      EXPECT_EQ(ps.mass[i], 1.0e-3);
    }
    heavy += ps.mass[i] == 1.0e-3;
  }
  EXPECT_GT(heavy, 3);
  const auto m = w.metrics()[0];
  ASSERT_EQ(m.tracked_points.count("centre"), 1u);
  EXPECT_EQ(m.tracked_points.at("centre"), Vec3(0, 0, 0.021));  // at rest: exact
}

TEST(World, ImplicitSurfaceEnclosesTheParticles) {
  World w(parseScene(ballScene("{mode: lj}"), "t.yaml"));
  const auto s = w.implicitSurfaces(true);
  ASSERT_EQ(s.size(), 1u);
  double v = 0;
  for (const auto& t : s[0].mesh.triangles)
    v += s[0].mesh.vertices[t[0]].dot(s[0].mesh.vertices[t[1]].cross(s[0].mesh.vertices[t[2]])) / 6;
  // Between the particles' own volume and the sphere around the outermost particle surface.
  const ParticleSet& ps = w.particles();
  const Vec3 c(0, 0, 0.021);
  double rmax = 0, vp = 0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    rmax = std::max(rmax, (ps.position[i] - c).norm() + ps.radius[i]);
    vp += 4.0 / 3.0 * M_PI * std::pow(ps.radius[i], 3);
  }
  EXPECT_GT(v, vp);
  EXPECT_LT(v, 4.0 / 3.0 * M_PI * std::pow(rmax, 3));
  // Closed: every edge shared by exactly two triangles.
  std::map<std::pair<Index, Index>, int> edges;
  for (const auto& t : s[0].mesh.triangles)
    for (int e = 0; e < 3; ++e) {
      Index a = t[e], b = t[(e + 1) % 3];
      if (a > b) std::swap(a, b);
      edges[{a, b}]++;
    }
  for (const auto& e : edges) ASSERT_EQ(e.second, 2);
  EXPECT_TRUE(w.implicitSurfaces(false).empty());
}

// A fiducial stored as a POINT ROI of an RTSTRUCT becomes a tracked point at its coordinates,
// bound to the organ that contains it, and follows that organ in a breathing scene exactly as
// the same point given by position does (the same binding); a point inside no organ is refused.
TEST(World, RtStructPointRoiIsATrackedPointThatFollowsItsOrgan) {
  pom_test::TempDir dir;
  RtStructureSet set;
  RtStructRoi fiducial, outside;
  fiducial.number = 1;
  fiducial.name = "Fiducial";
  fiducial.interpreted_type = "MARKER";
  fiducial.markers = {Vec3(0.01, 0.0, 0.02)};
  outside.number = 2;
  outside.name = "Couch";
  outside.interpreted_type = "MARKER";
  outside.markers = {Vec3(0.3, 0.0, 0.0)};
  set.rois = {fiducial, outside};
  const std::string rs = dir.file("rs.dcm");
  writeRtStruct(rs, set);
  const Vec3 marker = readRtStructMarker(rs, "Fiducial");

  // The breathing scenario's liver under a diaphragm (period 1 s).
  auto scene = [&](const std::string& top, const std::string& organ_points) {
    return "integrator: {dt: 4.0e-4, max_substeps: 16}\n"
           "gravity: [0, 0, -9.81]\n"
           "respiration: {model: lujan, period: 1.0, amplitude: 1.0, n: 2, phi: 0.0}\n" +
           top +
           "organs:\n"
           "  - name: liver\n"
           "    shape: \"ellipsoid:a=0.06,b=0.04,c=0.03,center=0;0;0.0155\"\n"
           "    layers: [{name: skin, radius: 0.004, density: 1060, lj: {m: 12, n: 6, e: "
           "4.0e-5}}]\n"
           "    links: {mode: springs, drag: 2.0e-2, springs: {kd: 0.0, range: 1.5}}\n" +
           organ_points +
           "obstacles:\n"
           "  - {name: diaphragm, type: plane, normal: [0, 0, 1], friction: 0.3,\n"
           "     motion: {type: respiration, direction: [0, 0, -1], travel: 0.015}}\n"
           "  - {name: wall, type: plane, normal: [0, 0, -1], pose: {position: [0, 0, 0.0465]}}\n";
  };
  const SceneConfig sc =
      parseScene(scene("tracked_points: [{rtstruct: rs.dcm, roi: Fiducial}]\n",
                       "    tracked_points: [{name: tumour, position: [0.01, 0, 0.02]},\n"
                       "                     {rtstruct: rs.dcm, roi: Fiducial, name: fid2}]\n"),
                 "t.yaml", dir.file(""));
  ASSERT_EQ(sc.tracked_points.size(), 1u);
  EXPECT_EQ(sc.tracked_points[0].name, "Fiducial");  // the ROI name by default
  EXPECT_EQ(sc.tracked_points[0].position, marker);
  World w(sc);
  auto at = [&](const std::string& name) { return w.metrics()[0].tracked_points.at(name); };
  EXPECT_EQ(at("Fiducial"), marker);  // at rest: exactly at its coordinates
  EXPECT_EQ(at("fid2"), marker);
  double moved = 0.0;
  for (int k = 0; k < 10; ++k) {
    ASSERT_TRUE(w.advance(0.05).ok);
    EXPECT_EQ(at("Fiducial"), at("tumour")) << "t = " << w.time();
    EXPECT_EQ(at("fid2"), at("tumour"));
    moved = std::max(moved, (at("Fiducial") - marker).norm());
  }
  EXPECT_GT(moved, 0.2 * 0.015) << "the fiducial moves with the liver";
  EXPECT_LT(moved, 0.015) << "less than the diaphragm";

  // Inside no organ: refused when the world is built, naming the point.
  try {
    World bad(parseScene(scene("tracked_points: [{rtstruct: rs.dcm, roi: Couch}]\n", ""), "t.yaml",
                         dir.file("")));
    FAIL() << "no exception";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("tracked_points[0] 'Couch' at (0.3, 0, 0) m is inside "
                                         "no organ"),
              std::string::npos)
        << e.what();
  }
  // A missing ROI, an ROI with no marker, both forms at once: ConfigError naming the key.
  auto configError = [&](const std::string& entry) {
    try {
      parseScene(scene("tracked_points: [" + entry + "]\n", ""), "t.yaml", dir.file(""));
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(configError("{rtstruct: rs.dcm, roi: fiducial}").find("tracked_points[0].roi"),
            std::string::npos);
  EXPECT_NE(configError("{rtstruct: rs.dcm, roi: fiducial}").find("no ROI named 'fiducial'"),
            std::string::npos);
  EXPECT_NE(configError("{rtstruct: nope.dcm, roi: Fiducial}")
                .find("tracked_points[0].rtstruct: RTSTRUCT file not found"),
            std::string::npos);
  EXPECT_NE(configError("{rtstruct: rs.dcm, roi: Fiducial, position: [0, 0, 0]}")
                .find("give position or rtstruct, not both"),
            std::string::npos);
  EXPECT_NE(configError("{rtstruct: rs.dcm, roi: Fiducial}, {name: Fiducial, position: [0, 0, 0]}")
                .find("duplicate name 'Fiducial'"),
            std::string::npos);
}
