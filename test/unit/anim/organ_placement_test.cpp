// A new organ model among the others: overlaps measured against a brute force, shallow ones
// relaxed (no particle left inside an obstacle or another organ beyond the tolerance, the others
// untouched), deep ones refused with the overlap named; through the World, the refused model
// leaves the World as it was and the relaxed one steps.
#include "particle_organ_model/core/anim/organ_placement.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "particle_organ_model/core/anim/obstacle.hpp"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"

using namespace particle_organ_model::core;

namespace {

constexpr double kR = 0.003;  // particle radius [m]

/// An n x n x nz lattice of touching particles (spacing 2 R) whose lowest corner is `corner`.
void addLattice(int n, const Vec3& corner, int organ, std::vector<Vec3>* pos,
                std::vector<std::int32_t>* organ_of, int nz = 0) {
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < (nz > 0 ? nz : n); ++k) {
        pos->push_back(corner + 2.0 * kR * Vec3(i, j, k));
        organ_of->push_back(organ);
      }
}

Obstacle plane(const std::string& name) {
  ObstacleConfig c;
  c.name = name;
  c.type = ObstacleConfig::Type::kPlane;
  return Obstacle(c, std::make_shared<PlaneShape>(Vec3(0, 0, 1), 0.1));
}

Obstacle box(const std::string& name, const Vec3& half) {
  ObstacleConfig c;
  c.name = name;
  c.type = ObstacleConfig::Type::kBox;
  return Obstacle(c, std::make_shared<BoxShape>(half));
}

std::string mm(double m) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g", m * 1e3);
  return buf;
}

}  // namespace

TEST(OrganPlacement, ShallowOverlapWithAnObstacleIsRelaxedOut) {
  // A 3 x 3 x 5 lattice whose lowest layer is 1 mm above the floor: 9 particles of 45 (20 %,
  // under the 25 % relaxed at most) penetrate it by R - 1 mm = 2 mm (0.67 R, above the tolerance
  // 0.5 R).
  std::vector<Vec3> pos;
  std::vector<std::int32_t> organ_of;
  addLattice(3, Vec3(0, 0, 0.001), 0, &pos, &organ_of, 5);
  const std::vector<double> radius(pos.size(), kR);
  const std::vector<bool> fixed(pos.size(), false);
  const std::vector<Obstacle> obstacles = {plane("floor")};
  const PlacementResult r =
      placeOrgan(&pos, radius, organ_of, fixed, 0, {"liver"}, obstacles, OrganPlacementOptions());
  ASSERT_EQ(1u, r.before.size());
  EXPECT_EQ("obstacle 'floor' (9 particles, up to 2 mm deep)", overlapText(r.before));
  EXPECT_NEAR(0.002, r.before[0].depth, 1e-15);
  EXPECT_TRUE(r.placed()) << overlapText(r.after);
  EXPECT_GT(r.sweeps, 0);
  EXPECT_GE(r.moved, 9u);
  EXPECT_LE(r.max_displacement, 2.0 * kR + 1e-15);
  for (const Vec3& p : pos) {
    EXPECT_GT(p.z(), 0.0) << "a particle centre is inside the floor";
    EXPECT_GE(p.z(), 0.5 * kR - 1e-12) << "penetrates the floor beyond the tolerance";
  }
}

TEST(OrganPlacement, ShallowOverlapWithAnotherOrganMovesOnlyTheNewOne) {
  // kidney: a 3 x 3 x 3 lattice; blob: a 2 x 2 x 5 lattice on top of it, 2.1 mm too low (its
  // lower layer, 4 of 20 particles, penetrates kidney's upper layer by 2.1 mm = 0.7 R).
  std::vector<Vec3> pos;
  std::vector<std::int32_t> organ_of;
  addLattice(3, Vec3(0, 0, 0), 0, &pos, &organ_of);
  addLattice(2, Vec3(0, 0, 6.0 * kR - 0.0021), 1, &pos, &organ_of, 5);
  const std::vector<Vec3> kidney(pos.begin(), pos.begin() + 27);
  const std::vector<double> radius(pos.size(), kR);
  const std::vector<bool> fixed(pos.size(), false);
  // Brute force of the overlap as given.
  std::size_t count = 0;
  double depth = 0.0;
  for (std::size_t i = 27; i < pos.size(); ++i) {
    double worst = 0.0;
    for (std::size_t j = 0; j < 27; ++j)
      worst = std::max(worst, 2.0 * kR - (pos[i] - pos[j]).norm());
    if (worst > 0.5 * kR) ++count;
    depth = std::max(depth, worst);
  }
  ASSERT_EQ(4u, count);
  const PlacementResult r =
      placeOrgan(&pos, radius, organ_of, fixed, 1, {"kidney", "blob"}, {}, OrganPlacementOptions());
  ASSERT_EQ(1u, r.before.size());
  EXPECT_EQ("kidney", r.before[0].with);
  EXPECT_FALSE(r.before[0].obstacle);
  EXPECT_EQ(count, r.before[0].particles);
  EXPECT_NEAR(depth, r.before[0].depth, 1e-15);
  EXPECT_TRUE(r.placed()) << overlapText(r.after);
  // kidney untouched, bitwise; every blob particle within the tolerance of every kidney one.
  EXPECT_EQ(kidney, std::vector<Vec3>(pos.begin(), pos.begin() + 27));
  for (std::size_t i = 27; i < pos.size(); ++i)
    for (std::size_t j = 0; j < 27; ++j)
      EXPECT_GE((pos[i] - pos[j]).norm(), 1.5 * kR - 1e-12) << "blob " << i << ", kidney " << j;
}

TEST(OrganPlacement, ModelInsideAnObstacleIsNotPlaced) {
  // A 2 x 2 x 2 lattice about the centre of a box of half-size 3 cm: each particle is 27 mm
  // inside (penetration R + 27 mm = 30 mm); moving at most 2 R = 6 mm leaves 24 mm.
  std::vector<Vec3> pos;
  std::vector<std::int32_t> organ_of;
  addLattice(2, Vec3(-kR, -kR, -kR), 0, &pos, &organ_of);
  const std::vector<double> radius(pos.size(), kR);
  const std::vector<bool> fixed(pos.size(), false);
  const std::vector<Obstacle> obstacles = {box("rib", Vec3::Constant(0.03))};
  // By default, all 8 overlapping (more than 25 %): inside, not against; nothing is moved.
  const std::vector<Vec3> given = pos;
  PlacementResult inside =
      placeOrgan(&pos, radius, organ_of, fixed, 0, {"blob"}, obstacles, OrganPlacementOptions());
  EXPECT_FALSE(inside.placed());
  EXPECT_EQ(8u, inside.overlapping);
  EXPECT_EQ(8u, inside.particles);
  EXPECT_EQ(0, inside.sweeps);
  EXPECT_EQ(given, pos);
  // Allowed to relax it anyway, moving at most 2 R cannot free it.
  OrganPlacementOptions anyway;
  anyway.max_overlap_fraction = 1.0;
  const PlacementResult r =
      placeOrgan(&pos, radius, organ_of, fixed, 0, {"blob"}, obstacles, anyway);
  EXPECT_FALSE(r.placed());
  EXPECT_EQ("obstacle 'rib' (8 particles, up to 30 mm deep)", overlapText(r.before));
  EXPECT_EQ(100, r.sweeps);
  EXPECT_NEAR(2.0 * kR, r.max_displacement, 1e-12);
  ASSERT_EQ(1u, r.after.size());
  EXPECT_EQ("rib", r.after[0].with);
  EXPECT_EQ(8u, r.after[0].particles);
  EXPECT_NEAR(0.024, r.after[0].depth, 1e-9);
}

TEST(OrganPlacement, NoOverlapNothingMovesAndOptionsAreChecked) {
  std::vector<Vec3> pos;
  std::vector<std::int32_t> organ_of;
  addLattice(2, Vec3(0, 0, kR), 0, &pos, &organ_of);  // resting on the floor: contact, no overlap
  const std::vector<Vec3> before = pos;
  const PlacementResult r =
      placeOrgan(&pos, std::vector<double>(pos.size(), kR), organ_of,
                 std::vector<bool>(pos.size(), false), 0, {"blob"}, {plane("floor")}, {});
  EXPECT_TRUE(r.before.empty());
  EXPECT_EQ(0, r.sweeps);
  EXPECT_EQ(before, pos);
  OrganPlacementOptions o;
  o.tolerance = 1.5;
  EXPECT_THROW(o.validate(), InvalidArgument);
  o = OrganPlacementOptions();
  o.max_shift = -1.0;
  EXPECT_THROW(o.validate(), InvalidArgument);
  o = OrganPlacementOptions();
  o.relax_sweeps = -1;
  EXPECT_THROW(o.validate(), InvalidArgument);
}

namespace {

// A springs ball (R = 2.5 mm) above a floor, and a box "rib" to the side.
const char* kScene = R"(
gravity: [0, 0, 0]
integrator: {dt: 1.0e-4}
organs:
  - name: ball
    shape: "sphere:r=0.012,center=0;0;0.03"
    layers:
      - {name: skin, radius: 0.0025, density: 1060}
    links: {mode: springs, drag: 0.02, springs: {ks: 20, range: 1.5}}
obstacles:
  - {name: floor, type: plane, normal: [0, 0, 1]}
  - {name: rib, type: box, half_extents: [0.04, 0.04, 0.04], pose: {position: [0.2, 0, 0.05]}}
)";

}  // namespace

TEST(OrganPlacement, WorldRelaxesAModelPressedIntoTheFloorAndKeepsStepping) {
  World w(parseScene(kScene, "t.yaml"));
  OrganReconstruction rec = w.organReconstruction("ball");
  double zmin = 1.0;
  for (const Vec3& p : rec.particles.position) zmin = std::min(zmin, p.z());
  // The lowest particles 0.5 mm above the floor: 2 mm (0.8 R) into it.
  for (Vec3& p : rec.particles.position) p.z() -= zmin - 0.0005;
  w.replaceOrgan("ball", rec);
  const PlacementResult& placed = w.lastPlacement();
  ASSERT_FALSE(placed.before.empty());
  EXPECT_EQ("floor", placed.before[0].with);
  EXPECT_NEAR(0.002, placed.before[0].depth, 1e-12);
  EXPECT_GT(placed.moved, 0u);
  // Live: no particle centre inside the floor, none deeper than the tolerance; it steps.
  for (std::size_t i = 0; i < w.particles().size(); ++i)
    EXPECT_GE(w.particles().position[i].z(), 0.5 * w.particles().radius[i] - 1e-12);
  const double t0 = w.time();
  ASSERT_TRUE(w.advance(0.005).ok);
  EXPECT_GT(w.time(), t0);
  for (std::size_t i = 0; i < w.particles().size(); ++i)
    EXPECT_GT(w.particles().position[i].z(), 0.0);
  // The relaxed positions are the new rest state.
  EXPECT_EQ(w.organReconstruction("ball").particles.position.size(), rec.particles.size());
  double rest_zmin = 1.0;
  for (const Vec3& p : w.organReconstruction("ball").particles.position)
    rest_zmin = std::min(rest_zmin, p.z());
  EXPECT_GE(rest_zmin, 0.5 * 0.0025 - 1e-12);
}

TEST(OrganPlacement, WorldRefusesAModelInsideAnObstacleAndKeepsThePreviousOne) {
  World w(parseScene(kScene, "t.yaml"));
  w.advance(0.002);
  const std::vector<Vec3> before = w.particles().position;
  OrganReconstruction rec = w.organReconstruction("ball");
  for (Vec3& p : rec.particles.position) p += Vec3(0.2, 0, 0.02);  // centre of the box "rib"
  // Brute force of what the message must say: every particle, the deepest R - d.
  BoxShape rib(Vec3::Constant(0.04));
  double depth = 0.0;
  for (std::size_t i = 0; i < rec.particles.size(); ++i) {
    Vec3 n;
    depth =
        std::max(depth, 0.0025 - rib.distance(rec.particles.position[i] - Vec3(0.2, 0, 0.05), &n));
  }
  const std::size_t n = rec.particles.size();
  const std::string expected = "the new model of 'ball' overlaps obstacle 'rib' (" +
                               std::to_string(n) + " particles, up to " + mm(depth) +
                               " mm deep): " + std::to_string(n) + " of its " + std::to_string(n) +
                               " particles (100 %), above the 25 % a relaxation may move: it lies "
                               "inside, not against: the model is refused, the previous one is "
                               "kept";
  try {
    w.replaceOrgan("ball", rec);
    FAIL() << "a model inside an obstacle was taken";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(expected, std::string(e.what()));
  }
  EXPECT_EQ(before, w.particles().position);
  // Relaxing it anyway: 100 sweeps cannot free it, and the message says what is left.
  OrganPlacementOptions anyway;
  anyway.max_overlap_fraction = 1.0;
  w.setPlacementOptions(anyway);
  const std::string start = "the new model of 'ball' overlaps obstacle 'rib' (" +
                            std::to_string(n) + " particles, up to " + mm(depth) +
                            " mm deep): 100 relaxation sweeps with the other organs and the "
                            "obstacles fixed (a particle moving at most 2 radii) leave obstacle "
                            "'rib' (";
  try {
    w.replaceOrgan("ball", rec);
    FAIL() << "a model inside an obstacle was taken";
  } catch (const InvalidArgument& e) {
    const std::string m = e.what();
    EXPECT_EQ(start, m.substr(0, start.size())) << m;
    const std::string end = ": the model is refused, the previous one is kept";
    EXPECT_EQ(end, m.substr(m.size() - std::min(m.size(), end.size()))) << m;
  }
  EXPECT_EQ(before, w.particles().position);
  ASSERT_TRUE(w.advance(0.002).ok);
  // Unchecked, the same model is taken as it is (the node's recovery restores models this way).
  OrganPlacementOptions unchecked;
  unchecked.check = false;
  w.setPlacementOptions(unchecked);
  EXPECT_NO_THROW(w.replaceOrgan("ball", rec));
  EXPECT_TRUE(w.lastPlacement().before.empty());
}

namespace {

std::string sceneWith(const std::string& ball_centre, const std::string& rib_position,
                      const std::string& floor_z = "0") {
  std::string s = kScene;
  s.replace(s.find("0;0;0.03"), 8, ball_centre);
  s.replace(s.find("[0.2, 0, 0.05]"), 14, rib_position);
  s.replace(s.find("normal: [0, 0, 1]}"), 18,
            "normal: [0, 0, 1], pose: {position: [0, 0, " + floor_z + "]}}");
  return s;
}

}  // namespace

TEST(OrganPlacement, AtStartAnOrganInsideAnObstacleIsRefusedAndAShallowOneTakenAsItIs) {
  // The same fill with the rib far away gives the particles the message must count.
  const World away(parseScene(sceneWith("0.2;0;0.05", "[1.0, 0, 0.05]"), "t.yaml"));
  const ParticleSet& p = away.particles();
  BoxShape rib(Vec3::Constant(0.04));
  double depth = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    Vec3 n;
    depth = std::max(depth, p.radius[i] - rib.distance(p.position[i] - Vec3(0.2, 0, 0.05), &n));
  }
  const std::string n = std::to_string(p.size());
  try {
    World w(parseScene(sceneWith("0.2;0;0.05", "[0.2, 0, 0.05]"), "t.yaml"));
    FAIL() << "a scene with an organ inside an obstacle was taken";
  } catch (const ConfigError& e) {
    EXPECT_EQ("t.yaml: the model of organ 'ball' overlaps obstacle 'rib' (" + n +
                  " particles, up to " + mm(depth) + " mm deep): " + n + " of its " + n +
                  " particles (100 %), above the 25 % a relaxation may move: it lies inside, not "
                  "against: the scene is refused (move the organ or the obstacle)",
              std::string(e.what()));
  }
  // The ball's sphere 4 mm through the floor: its lowest particles overlap it, far fewer than
  // 25 %; taken as it is (no relaxation at the start: the contacts resolve it), bitwise the model
  // of the same scene with the floor out of the way.
  const World pressed(parseScene(sceneWith("0;0;0.008", "[1.0, 0, 0.05]"), "t.yaml"));
  const World free(parseScene(sceneWith("0;0;0.008", "[1.0, 0, 0.05]", "-1"), "t.yaml"));
  EXPECT_EQ(free.particles().position, pressed.particles().position);
  double zmin = 1.0;
  for (const Vec3& x : pressed.particles().position) zmin = std::min(zmin, x.z());
  EXPECT_LT(zmin, 0.5 * 0.0025) << "the test needs particles overlapping the floor";
}
