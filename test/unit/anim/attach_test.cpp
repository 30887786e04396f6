// Sliding attachment of an organ to obstacles (OrganConfig::attach, the pleura): the closed-form
// hanging gap m g / k, the pull capped at the particle radius, normal following without any
// tangential drag, both time-steppers, and the config errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include "particle_organ_model/core/anim/attachment.hpp"
#include "particle_organ_model/core/anim/obstacle.hpp"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"

using namespace particle_organ_model::core;

namespace {

constexpr double kR = 0.0025;      // [m] particle radius
constexpr double kDensity = 1060;  // [kg/m^3]

// A flat organ: one plane of particles of radius kR (`fill: lattice`: a slab 3.5 mm thick, below
// the fcc lattice's plane spacing of 3.54 mm, of centres at least kR deep in a box 8.5 mm thick),
// springs between them, under `obstacles`. The plane lies within 1.75 mm of z = 0 (the lattice's
// origin is random; the tests check the particles share one z).
std::string sheetScene(const std::string& attach, const std::string& obstacles,
                       const std::string& top = "") {
  return top + R"(
integrator: {method: semi_implicit_euler, dt: 1.0e-4}
organs:
  - name: sheet
    shape: "box:x=0.03,y=0.03,z=0.0085"
    fill: lattice
    layers:
      - {name: skin, radius: 0.0025, density: 1060}
    links: {mode: springs, drag: 0.01, springs: {ks: 5.0, range: 1.5}}
)" + attach +
         "\nobstacles:\n" + obstacles;
}

// The ceiling is within kR + 4 mm of the particles at rest (their attachment band: 4 mm); the
// free side is below it.
const std::string kCeiling =
    "  - {name: ceiling, type: plane, normal: [0, 0, -1], pose: {position: [0, 0, 0.00425]}}\n";

// The particles' common z at rest (a failure when they do not share one).
double planeZ(const ParticleSet& ps) {
  for (std::size_t i = 0; i < ps.size(); ++i)
    if (std::abs(ps.position[i].z() - ps.position[0].z()) > 1e-12) {
      ADD_FAILURE() << "particle " << i << " is not in the sheet's plane";
      break;
    }
  return ps.empty() ? 0.0 : ps.position[0].z();
}

double run(World& w, double seconds) {
  while (w.time() < seconds - 1e-12) {
    const StepReport r = w.step();
    if (!r.ok) {
      ADD_FAILURE() << r.message;
      break;
    }
  }
  return w.time();
}

std::string errorOf(const std::string& yaml) {
  try {
    parseScene(yaml, "t.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

// The kernel: f = -dE/dx (central differences of the energy, a sphere obstacle whose distance is
// exact) within the reach and beyond it, the pull capped at k R, and the damping on the normal
// relative velocity only.
TEST(Attach, KernelForceIsMinusTheEnergyGradientAndCapped) {
  ObstacleConfig oc;
  oc.name = "ball";
  oc.type = ObstacleConfig::Type::kSphere;
  oc.radius = 0.05;
  Obstacle ob(oc, std::make_shared<SphereShape>(0.05));
  ob.reset(0.0);
  Attachment a;
  a.distance = 0.004;
  a.stiffness = 3.0;
  a.reach = 0.0025;
  for (const double r :
       {0.0545, 0.0552, 0.0538, 0.0600, 0.0502}) {  // gaps 0.5, 1.2, -0.2, 6, -3.8 mm
    const Vec3 x = r * Vec3(0.6, 0.0, 0.8);
    Vec3 f = Vec3::Zero();
    attachmentForce(a, ob, x, Vec3::Zero(), &f);
    const double h = 1e-7;
    for (int c = 0; c < 3; ++c) {
      Vec3 e = Vec3::Zero();
      e[c] = h;
      Vec3 dummy = Vec3::Zero();
      const double ep = attachmentForce(a, ob, x + e, Vec3::Zero(), &dummy);
      const double em = attachmentForce(a, ob, x - e, Vec3::Zero(), &dummy);
      EXPECT_NEAR(f[c], -(ep - em) / (2.0 * h), 1e-6) << "r = " << r << ", component " << c;
    }
    const double gap = std::clamp(r - 0.05 - a.distance, -a.reach, a.reach);
    EXPECT_NEAR(f.norm(), a.stiffness * std::abs(gap), 1e-12) << r;
  }
  // Damping: a tangential velocity gives no force, a normal one -c v_n.
  a.damping = 0.2;
  const Vec3 n(0.6, 0.0, 0.8), t(0.8, 0.0, -0.6);
  const Vec3 x = (0.05 + a.distance) * n;  // no gap: only the damping
  Vec3 f = Vec3::Zero();
  attachmentForce(a, ob, x, 0.3 * t, &f);
  EXPECT_NEAR(f.norm(), 0.0, 1e-12);
  f = Vec3::Zero();
  attachmentForce(a, ob, x, 0.3 * t + 0.1 * n, &f);
  EXPECT_NEAR((f - (-0.2 * 0.1) * n).norm(), 0.0, 1e-12);
}

// Who is attached: the particles within their radius plus the band of a listed obstacle at rest,
// held at their rest distance (at least their radius); fixed particles and other organs never.
TEST(Attach, FindAttachmentsTakesTheBandAtRest) {
  ObstacleConfig oc;
  oc.name = "ball";
  oc.type = ObstacleConfig::Type::kSphere;
  oc.radius = 0.05;
  std::vector<Obstacle> obs;
  obs.emplace_back(oc, std::make_shared<SphereShape>(0.05));
  obs[0].reset(0.0);
  ParticleSet ps;
  const double R = 0.002;
  const double band = 0.001;
  // Distances to the surface: 1.5 mm (inside R: d0 = R), 2.9 mm, 3.1 mm (outside R + band).
  for (const double d : {0.0015, 0.0029, 0.0031}) ps.add(Vec3(0, 0, 0.05 + d), R, 1e-3, 0, 0, 0, 0);
  ps.add(Vec3(0, 0, 0.0515), R, 1e-3, 1, 0, 0, 0);  // organ 1: no rule
  ps.add(Vec3(0, 0.0, 0.0521), R, 1e-3, 0, 0, 0, kFlagFixed);
  AttachRule rule;
  rule.obstacles = {0};
  rule.stiffness = 2.0;
  rule.band = band;
  const std::vector<Attachment> at = findAttachments(ps, ps.position, {rule}, obs);
  ASSERT_EQ(at.size(), 2u);
  EXPECT_EQ(at[0].particle, 0);
  EXPECT_NEAR(at[0].distance, R, 1e-15);
  EXPECT_EQ(at[1].particle, 1);
  EXPECT_NEAR(at[1].distance, 0.0029, 1e-12);
  EXPECT_EQ(at[1].reach, R);
  EXPECT_EQ(at[1].stiffness, 2.0);
}

// Every particle of the sheet is attached and carries its own weight: the equilibrium gap is
// m g / k below the rest distance, for the explicit scheme and for xpbd (the attachment is an
// external force inside its sub-steps).
TEST(Attach, HangingSheetSettlesAtTheClosedFormGap) {
  const double k = 1.0;  // [N/m]
  const double m = kDensity * 4.0 / 3.0 * M_PI * kR * kR * kR;
  const double gap = m * 9.81 / k;  // 0.68 mm, below the reach kR
  for (const std::string integrator :
       {"{method: semi_implicit_euler, dt: 1.0e-4}", "{method: xpbd, dt: 0.004, substeps: 10}"}) {
    std::string yaml = sheetScene("    attach: {obstacles: [ceiling], stiffness: 1.0, band: 0.004}",
                                  kCeiling, "gravity: [0, 0, -9.81]\n");
    yaml.replace(yaml.find("{method: semi_implicit_euler, dt: 1.0e-4}"), 41, integrator);
    World w(parseScene(yaml, "t.yaml"));
    const ParticleSet& ps = w.particles();
    ASSERT_GT(ps.size(), 10u);
    const double z0 = planeZ(ps);
    run(w, 0.6);
    for (std::size_t i = 0; i < ps.size(); ++i)
      EXPECT_NEAR(ps.position[i].z(), z0 - gap, 1e-3 * gap) << integrator << ": particle " << i;
  }
}

// The pull stops growing at a gap of one radius (k R): a weight above it tears the sheet off.
TEST(Attach, PullIsCappedAtOneRadius) {
  const double m = kDensity * 4.0 / 3.0 * M_PI * kR * kR * kR;
  const double k = 0.5 * m * 9.81 / kR;  // k R is half the weight
  World w(parseScene(sheetScene("    attach: {obstacles: [ceiling], stiffness: " +
                                    std::to_string(k) + ", band: 0.004}",
                                kCeiling, "gravity: [0, 0, -9.81]\n"),
                     "t.yaml"));
  const double z0 = planeZ(w.particles());
  run(w, 0.3);
  for (std::size_t i = 0; i < w.particles().size(); ++i)
    EXPECT_LT(w.particles().position[i].z(), z0 - 4.0 * kR) << i;
}

// Frictionless: a floor sliding along itself leaves the attached sheet where it was (no
// tangential force at all), and a floor moving along its normal carries it, without gravity.
TEST(Attach, FollowsTheNormalMotionAndSlidesAlongTheTangent) {
  const std::string top = "respiration: {model: sinusoid, period: 1.0, amplitude: 1.0}\n";
  auto floor = [](const std::string& direction) {
    return "  - {name: floor, type: plane, normal: [0, 0, 1], pose: {position: [0, 0, -0.00425]}, "
           "motion: {type: respiration, direction: " +
           direction + ", travel: 0.01}}\n";
  };
  const std::string attach =
      "    attach: {obstacles: [floor], stiffness: 5.0, damping: 0.01, band: 0.004}";
  World slide(parseScene(sheetScene(attach, floor("[1, 0, 0]"), top), "t.yaml"));
  const std::vector<Vec3> start = slide.particles().position;
  run(slide, 0.5);  // the floor is 1 cm along x at t = 0.5 s
  double moved = 0.0;
  for (std::size_t i = 0; i < start.size(); ++i)
    moved = std::max(moved, (slide.particles().position[i] - start[i]).norm());
  EXPECT_EQ(moved, 0.0);
  EXPECT_NEAR(slide.obstacles()[0].pose.translation().x(), 0.01, 1e-9);

  World lift(parseScene(sheetScene(attach, floor("[0, 0, -1]"), top), "t.yaml"));
  World free(parseScene(sheetScene("", floor("[0, 0, -1]"), top), "t.yaml"));
  const double z0 = planeZ(lift.particles());
  run(lift, 0.5);  // the floor 1 cm lower, at rest at the trough
  run(free, 0.5);
  double lowest = 1.0, highest = -1.0, free_low = 1.0;
  for (const Vec3& x : lift.particles().position) {
    lowest = std::min(lowest, x.z());
    highest = std::max(highest, x.z());
  }
  for (const Vec3& x : free.particles().position) free_low = std::min(free_low, x.z());
  // Held at the floor within the lag of the damped follower (gap < 0.3 mm), not left behind.
  EXPECT_NEAR(lowest, z0 - 0.01, 3e-4);
  EXPECT_NEAR(highest, z0 - 0.01, 3e-4);
  EXPECT_EQ(free_low, planeZ(free.particles()));  // without the attachment the sheet stays
}

TEST(Attach, ConfigErrorsNameTheKey) {
  const std::string ob = kCeiling;
  EXPECT_EQ(errorOf(sheetScene("    attach: {obstacles: [roof], stiffness: 1.0}", ob)),
            "t.yaml: organs[0].attach.obstacles[0]: unknown obstacle 'roof' (obstacles: ceiling)");
  EXPECT_EQ(errorOf(sheetScene("    attach: {obstacles: [ceiling, ceiling], stiffness: 1.0}", ob)),
            "t.yaml: organs[0].attach.obstacles[1]: duplicate obstacle 'ceiling'");
  EXPECT_NE(errorOf(sheetScene("    attach: {obstacles: [ceiling]}", ob)).find("stiffness"),
            std::string::npos);
  EXPECT_NE(errorOf(sheetScene("    attach: {obstacles: [ceiling], stiffness: 0}", ob))
                .find("organs[0].attach.stiffness: out of range"),
            std::string::npos);
  EXPECT_NE(errorOf(sheetScene("    attach: {obstacles: [], stiffness: 1.0}", ob))
                .find("must be a non-empty list of obstacle names"),
            std::string::npos);
  EXPECT_NE(errorOf(sheetScene("    attach: {obstacles: [ceiling], stiffness: 1.0, bnd: 1}", ob))
                .find("bnd"),
            std::string::npos);
}

// A config built in code is validated too, and xpbd refuses an attachment too stiff for its
// sub-step (an explicit force there) with a message naming both remedies.
TEST(Attach, CodeBuiltConfigAndXpbdLimitAreChecked) {
  SceneConfig s = parseScene(
      sheetScene("    attach: {obstacles: [ceiling], stiffness: 1.0, band: 0.004}", kCeiling),
      "t.yaml");
  s.organs[0].attach.stiffness = -1.0;
  try {
    s.validate();
    ADD_FAILURE() << "a negative stiffness was accepted";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "t.yaml: organs[0].attach.stiffness: must be > 0 and finite");
  }
  s.organs[0].attach.stiffness = 1.0;
  s.organs[0].attach.band = std::nan("");
  EXPECT_THROW(s.validate(), ConfigError);
  // m = 6.9e-5 kg: 2 sqrt(m / k) = 1.7e-4 s at k = 10 000 N/m, above the sub-step of 1e-4 s but
  // below 4e-3 / 10.
  std::string yaml =
      sheetScene("    attach: {obstacles: [ceiling], stiffness: 10000.0, band: 0.004}", kCeiling);
  yaml.replace(yaml.find("{method: semi_implicit_euler, dt: 1.0e-4}"), 41,
               "{method: xpbd, dt: 0.004, substeps: 10}");
  try {
    World w(parseScene(yaml, "t.yaml"));
    ADD_FAILURE() << "a too stiff attachment was accepted under xpbd";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("exceeds the stability limit"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("raise integrator.substeps or soften attach.stiffness"),
              std::string::npos)
        << e.what();
  }
  yaml.replace(yaml.find("substeps: 10"), 12, "substeps: 40");
  EXPECT_NO_THROW(World(parseScene(yaml, "t.yaml")));
}

// The size switch keeps the attachment's stiffness per unit area.
TEST(Attach, ScaledSceneKeepsTheStiffnessPerArea) {
  SceneConfig s = parseScene(
      sheetScene("    attach: {obstacles: [ceiling], stiffness: 4.0, damping: 0.4, band: 0.002}",
                 kCeiling),
      "t.yaml");
  scaleSceneResolution(&s, 8.0);
  EXPECT_NEAR(s.organs[0].attach.stiffness, 1.0, 1e-12);
  EXPECT_NEAR(s.organs[0].attach.damping, 0.1, 1e-12);
  EXPECT_NEAR(s.organs[0].attach.band, 0.001, 1e-15);
}
