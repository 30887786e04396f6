// The contact grid (contact_grid.hpp) of the phantom's smooth obstacles against their exact
// distance: values within the stated tolerance, normals within the stated angle, on random points
// near the surface; the exact query itself against a brute-force nearest surface sample; far and
// deep answers; bad options.
#include "particle_organ_model/core/geometry/contact_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "particle_organ_model/core/anim/obstacle.hpp"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/shapes/implicit_shapes.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

using namespace particle_organ_model::core;

namespace {

// The shipped phantom's chest wall and right hemidiaphragm (config/patients/phantom.yaml).
const char* kChestWall =
    "difference(box:x=0.244,y=0.174,z=0.354,round=0.057,center=0;0.01;0.005 | "
    "box:x=0.22,y=0.15,z=0.63,round=0.045,center=0;0.01;-0.145):center=0;-0.01;-0.005";
const char* kDome =
    "intersection(difference(sphere:r=0.105,center=-0.055;0;-0.105 | "
    "sphere:r=0.085,center=-0.055;0;-0.105) | box:x=1,y=1,z=1,center=0;0;0.395 | "
    "box:x=0.244,y=0.174,z=0.354,round=0.057,center=0;0.01;0.005):center=0.036;-0.01;0.052";
const char* kStomach = "ellipsoid:a=0.045,b=0.06,c=0.045";

double angle(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

// Points on the free side within `band` of the surface: surface samples moved along the normal.
std::vector<Vec3> nearSurface(const Boundary& b, std::size_t count, double band,
                              std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, band);
  std::vector<Vec3> out;
  for (const Vec3& s : b.sampleSurface(count, seed)) {
    Vec3 c, n;
    b.closestPoint(s, &c, &n);
    out.push_back(c + u(rng) * n);
  }
  return out;
}

ContactGridOptions options(double band) {
  ContactGridOptions o;
  o.band = band;
  o.threads = 2;
  return o;
}

}  // namespace

// For every shape: where the grid answers (distanceWithin within the band), the value is within
// the tolerance and the normal within the normal tolerance of the exact query (BoundaryShape
// without a grid); where the grid defers, the exact answer is returned (the same bits); and the
// grid answers most near-surface points (otherwise it would not save anything).
TEST(ContactGrid, MatchesTheExactDistanceNearThePhantomsSmoothObstacles) {
  const double band = 0.0145;  // the phantom's 13.75 mm lung particles x 1.05
  for (const char* spec : {kChestWall, kDome, kStomach}) {
    const BoundaryPtr b = parseShape(spec);
    const ContactGridOptions o = options(band);
    const BoundaryShape grid(b, "shape", 0.0, 0.0, &o);
    const BoundaryShape exact(b, "shape", 0.0, 0.0);
    ASSERT_NE(grid.contactGrid(), nullptr);
    const ContactGridStats& st = grid.contactGrid()->stats();
    EXPECT_LE(st.max_value_error, o.tolerance) << spec;
    EXPECT_LE(st.max_normal_error, o.normal_tolerance) << spec;
    std::size_t answered = 0, total = 0;
    double worst = 0.0, worst_n = 0.0;
    for (const Vec3& x : nearSurface(*b, 4000, band, 7)) {
      Vec3 ng, ne, nq;
      const double de = exact.distance(x, &ne);
      const double dg = grid.distanceWithin(x, band, &ng);
      ++total;
      double dq;
      if (grid.contactGrid()->query(x, &dq, &nq) == ContactGrid::Answer::kValue) {
        ++answered;
        EXPECT_NEAR(dg, de, o.tolerance) << spec << " at " << x.transpose();
        EXPECT_LE(angle(ng, ne), o.normal_tolerance) << spec << " at " << x.transpose();
        worst = std::max(worst, std::abs(dg - de));
        worst_n = std::max(worst_n, angle(ng, ne));
      } else if (de <= band) {
        EXPECT_EQ(dg, de) << spec;  // deferred: the exact query
        EXPECT_EQ(ng, ne) << spec;
      } else {
        EXPECT_GT(dg, band) << spec;
      }
    }
    EXPECT_GT(answered, total * 8 / 10) << spec;
    std::cout << spec << ": " << answered << "/" << total << " answered by the grid, worst "
              << worst * 1e3 << " mm, " << worst_n << " rad; exact-only cells "
              << st.exact_only_cells << "/" << st.cells << "\n";
  }
}

// The exact query that the grid samples (BoundaryShape::distance: the distance to the closest
// point) against a brute-force reference: the nearest of 200 000 random surface points of the
// dome, which can never be nearer than the true distance.
TEST(ContactGrid, TheExactQueryAgreesWithABruteForceNearestSurfacePoint) {
  const BoundaryPtr b = parseShape(kDome);
  const BoundaryShape exact(b, "shape", 0.0, 0.0);
  const std::vector<Vec3> samples = b->sampleSurface(200000, 11);
  for (const Vec3& s : samples) ASSERT_LT(std::abs(b->signedDistance(s)), 1e-6);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.002, 0.014);
  int checked = 0;
  for (const Vec3& s : b->sampleSurface(300, 13)) {
    Vec3 c, n;
    b->closestPoint(s, &c, &n);
    const Vec3 x = c + u(rng) * n;
    double best = 1e300;
    for (const Vec3& p : samples) best = std::min(best, (p - x).squaredNorm());
    best = std::sqrt(best);
    Vec3 ne;
    const double de = exact.distance(x, &ne);
    if (!(de > 0.0)) continue;  // a point moved inside the solid near a crease: not outside
    ++checked;
    // Not farther than the truth: no surface sample is nearer than the exact distance.
    EXPECT_LE(de, best + 1e-9) << x.transpose();
    // Not nearer than the truth: its foot point lies on the surface at that distance.
    Vec3 foot, unused;
    b->closestPoint(x, &foot, &unused);
    EXPECT_LT(std::abs(b->signedDistance(foot)), 1e-9) << x.transpose();
    EXPECT_NEAR((x - foot).norm(), de, 1e-12) << x.transpose();
    // And the samples are dense enough for the first check to mean something.
    EXPECT_LT(best - de, 5e-4) << x.transpose();
  }
  EXPECT_GT(checked, 250);
}

// The same bound through a moving Obstacle (pose and uniform scale): the grid is queried in the
// local frame; distances scale.
TEST(ContactGrid, MovingObstacleIsQueriedInItsLocalFrame) {
  const BoundaryPtr b = parseShape(kStomach);
  const ContactGridOptions o = options(0.02);
  auto grid = std::make_shared<BoundaryShape>(b, "shape", 0.0, 0.0, &o);
  auto exact = std::make_shared<BoundaryShape>(b, "shape", 0.0, 0.0);
  ObstacleConfig c;
  c.name = "stomach";
  c.type = ObstacleConfig::Type::kShape;
  c.pose = Isometry3::Identity();
  c.pose.translate(Vec3(0.06, 0.0, -0.1));
  c.pose.rotate(Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()));
  c.motion.type = MotionConfig::Type::kRespiration;
  c.motion.direction = Vec3(0, 0, -1);
  c.motion.travel = 0.015;
  c.motion.expansion = 0.1;
  c.motion.center = Vec3(0.06, 0.02, -0.1);
  Obstacle og(c, grid), oe(c, exact);
  og.update(1.0, 0.8);
  oe.update(1.0, 0.8);
  const double scale = og.placement().scale.x();
  ASSERT_NEAR(scale, 1.08, 1e-12);
  int answered = 0;
  for (const Vec3& xl : nearSurface(*b, 500, 0.015, 3)) {
    const Vec3 x = og.placement().apply(xl);
    Vec3 ng, ne;
    const double dg = og.distanceWithin(x, 0.015, &ng);
    const double de = oe.distance(x, &ne);
    ASSERT_LE(de, 0.015 * scale + 1e-12);
    if (dg > 0.015) continue;
    ++answered;
    EXPECT_NEAR(dg, de, o.tolerance * scale) << x.transpose();
    EXPECT_LE(angle(ng, ne), o.normal_tolerance) << x.transpose();
  }
  EXPECT_GT(answered, 300);
}

// Far and deep answers: beyond the band outside the answer is kFar (distanceWithin returns a
// value above the limit); deep inside, the grid defers to the exact query.
TEST(ContactGrid, FarAndInsideAnswers) {
  const BoundaryPtr b = parseShape("sphere:r=0.05");
  const ContactGridOptions o = options(0.01);
  const BoundaryShape grid(b, "shape", 0.0, 0.0, &o);
  const ContactGrid& g = *grid.contactGrid();
  double d;
  Vec3 n;
  EXPECT_EQ(g.query(Vec3(0.0, 0.0, 0.07), &d, &n), ContactGrid::Answer::kFar);     // d = 0.02
  EXPECT_EQ(g.query(Vec3(0.0, 0.0, 1.0), &d, &n), ContactGrid::Answer::kFar);      // outside region
  EXPECT_EQ(g.query(Vec3(0.0, 0.0, 0.0), &d, &n), ContactGrid::Answer::kUnknown);  // centre
  EXPECT_EQ(g.query(Vec3(0.0, 0.0, std::nan("")), &d, &n), ContactGrid::Answer::kUnknown);
  ASSERT_EQ(g.query(Vec3(0.0, 0.0, 0.055), &d, &n), ContactGrid::Answer::kValue);
  EXPECT_NEAR(d, 0.005, o.tolerance);
  EXPECT_NEAR(n.z(), 1.0, 1e-3);
  Vec3 nn;
  EXPECT_GT(grid.distanceWithin(Vec3(0.0, 0.0, 0.07), 0.005, &nn), 0.005);
  EXPECT_NEAR(grid.distanceWithin(Vec3(0.0, 0.0, 0.0), 0.005, &nn), -0.05, 1e-12);
}

TEST(ContactGrid, BadOptionsAreNamed) {
  auto expectThrow = [](ContactGridOptions o, const std::string& what) {
    try {
      o.validate();
      ADD_FAILURE() << "no throw for " << what;
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  ContactGridOptions o;
  o.spacing = 0.0;
  expectThrow(o, "spacing");
  o = ContactGridOptions();
  o.band = std::nan("");
  expectThrow(o, "band");
  o = ContactGridOptions();
  o.tolerance = -1.0;
  expectThrow(o, "tolerance");
  o = ContactGridOptions();
  o.threads = 0;
  expectThrow(o, "threads");
  // Too many nodes: LimitExceeded, not an allocation of gigabytes.
  o = ContactGridOptions();
  o.spacing = 0.0005;
  o.max_nodes = 100000;
  const BoundaryPtr b = parseShape(kChestWall);
  EXPECT_THROW(BoundaryShape(b, "shape", 0.0, 0.0, &o), LimitExceeded);
}

// A grid too fine for its obstacle is a ConfigError naming the obstacle and `contact_grid`, raised
// when the World is made (before any organ is built), not an allocation of gigabytes.
TEST(ContactGrid, TooFineAGridIsAConfigErrorNamingTheKey) {
  const std::string yaml = std::string(R"(
name: t
duration: 0.1
integrator: {method: semi_implicit_euler, dt: 1.0e-4}
organs:
  - name: ball
    shape: "sphere:r=0.02"
    layers:
      - {name: skin, radius: 0.003}
obstacles:
  - name: chest_wall
    type: shape
    contact_grid: 0.0005
    shape: ")") + kChestWall +
                           "\"\n";
  const SceneConfig scene = parseScene(yaml, "x.yaml");
  try {
    World world(scene, false);
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("obstacle 'chest_wall': contact_grid"), std::string::npos) << what;
    EXPECT_NE(what.find("too fine"), std::string::npos) << what;
  }
}
