// The XPBD solver of the World (integrator.method: xpbd): the same equilibria as the explicit
// reference, stability at dt = 1/60 s, the volume term, no crossing of obstacles, and results
// independent of the thread count.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "particle_organ_model/core/anim/obstacle.hpp"
#include "particle_organ_model/core/anim/surface_binding.hpp"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/anim/xpbd_solver.hpp"
#include "particle_organ_model/core/common/parallel.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/engine/neighbor_search.hpp"
#include "particle_organ_model/core/engine/spring.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"

using namespace particle_organ_model::core;

namespace {

constexpr double kFrame = 1.0 / 60.0;
/// ballScene's organ_extra for the fcc lattice fill (the default is the layered reconstruction).
const char* const kLattice = "    fill: lattice\n";

// A spring ball (r = 3 cm, particles of R = 2.5 mm, about 900) resting on a floor, under a plate
// (`plate_z`: its lower face at rest; the plate moves to `plate_to` in 0.5 s and holds).
std::string ballScene(const std::string& integrator, const std::string& organ_extra = "",
                      double plate_z = 0.0, double plate_to = 0.0, double height = 0.0301,
                      double friction = 0.0) {
  std::ostringstream os;
  os << "gravity: [0, 0, -9.81]\n"
     << "integrator: " << integrator << "\n"
     << "organs:\n"
     << "  - name: ball\n"
     << "    shape: \"sphere:r=0.03,center=0;0;" << height << "\"\n"
     << "    layers:\n"
     << "      - {name: skin, radius: 0.0025, density: 1060, lj: {m: 12, n: 6, e: 4.0e-5}}\n"
     << "    links: {mode: springs, drag: 1.0e-2, springs: {kd: 0.0, range: 1.5}}\n"
     << organ_extra << "obstacles:\n"
     << "  - {name: floor, type: plane, normal: [0, 0, 1], friction: " << friction << "}\n";
  if (plate_z > 0.0)
    os << "  - name: plate\n"
       << "    type: box\n"
       << "    half_extents: [0.08, 0.08, 0.005]\n"
       << "    pose: {position: [0, 0, " << plate_z + 0.005 << "]}\n"
       << "    friction: " << friction << "\n"
       << "    motion:\n"
       << "      type: keyframes\n"
       << "      interpolation: cubic\n"
       << "      keyframes:\n"
       << "        - {time: 0.0, position: [0, 0, " << plate_z + 0.005 << "]}\n"
       << "        - {time: 0.5, position: [0, 0, " << plate_to + 0.005 << "]}\n"
       << "        - {time: 9.0, position: [0, 0, " << plate_to + 0.005 << "]}\n";
  return os.str();
}

const char* kExplicit = "{method: semi_implicit_euler, dt: 1.0e-4}";
// The default sub-steps (40).
const char* kXpbd = "{method: xpbd, dt: 0.016666666666666666}";

double maxDistance(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  EXPECT_EQ(a.size(), b.size());
  double d = 0.0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) d = std::max(d, (a[i] - b[i]).norm());
  return d;
}

std::vector<Vec3> settle(const std::string& yaml, double duration) {
  World w(parseScene(yaml, "t.yaml"));
  const StepReport r = w.advance(duration);
  EXPECT_TRUE(r.ok) << r.message;
  return w.particles().position;
}

}  // namespace

TEST(Xpbd, SpringColouringSharesNoParticle) {
  SpringNetwork net;
  // A ring of 7 and a star: every spring in exactly one colour, no two of a colour share a node.
  for (int i = 0; i < 7; ++i) net.add(i, (i + 1) % 7, 1.0, 1.0, 0.0);
  for (int i = 1; i < 7; ++i) net.add(0, i, 1.0, 1.0, 0.0);
  const auto colours = colourSprings(net, 7);
  std::vector<int> seen(net.size(), 0);
  for (const auto& c : colours) {
    std::vector<int> used(7, 0);
    for (std::size_t k : c) {
      ++seen[k];
      EXPECT_EQ(used[net.springs()[k].i]++, 0);
      EXPECT_EQ(used[net.springs()[k].j]++, 0);
    }
  }
  for (int s : seen) EXPECT_EQ(s, 1);
  EXPECT_GE(colours.size(), 8u);  // node 0 has degree 8
}

TEST(Xpbd, SingleSpringHangsAtTheExplicitElongation) {
  // A mass m on a spring ks from a fixed point under gravity: elongation m g / ks exactly (the
  // XPBD fixed point of one constraint), with damping, at sub-steps far above 2 sqrt(m / ks).
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.001, 1.0, 0, 0, 0, kFlagFixed);
  ps.add(Vec3(0, 0, -0.1), 0.001, 1e-3, 0, 0, 0, kFlagNone);
  SpringNetwork net;
  net.add(0, 1, 0.1, 100.0, 0.05);
  XpbdModel model;
  model.springs = &net;
  XpbdOptions o;
  o.substeps = 4;  // h = 4e-3 s against 2 sqrt(m / ks) = 6.3e-3 s ... and beyond: dt = 0.1
  auto gravity = [](ParticleSet& p, double) {
    for (std::size_t i = 0; i < p.size(); ++i) p.force[i] += p.mass[i] * Vec3(0, 0, -9.81);
    return 0.0;
  };
  for (int k = 0; k < 400; ++k) ASSERT_TRUE(xpbdStep(ps, 0.0, 0.1, o, model, gravity, {}).ok);
  EXPECT_NEAR(ps.position[1].z(), -0.1 - 1e-3 * 9.81 / 100.0, 1e-9);
}

TEST(Xpbd, RefusedStepRestoresTheState) {
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.001, 1e-3, 0, 0, 0, kFlagNone);
  ps.velocity[0] = Vec3(0, 0, 3.0);
  XpbdModel model;
  XpbdOptions o;
  o.max_speed = 1.0;
  const ParticleSet before = ps;
  const XpbdResult r = xpbdStep(ps, 0.0, kFrame, o, model, {}, {});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("exceeds max_speed"), std::string::npos) << r.message;
  EXPECT_EQ(ps.position[0], before.position[0]);
  EXPECT_EQ(ps.velocity[0], before.velocity[0]);
}

namespace {

/// A block of nx^3 particles (R = 2.5 mm, 5 mm apart) 1 mm above a floor z = 0, with springs
/// to every neighbour within 1.5 spacings.
void springBlock(int nx, ParticleSet* ps, SpringNetwork* net) {
  const double a = 0.005;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < nx; ++j)
      for (int k = 0; k < nx; ++k)
        ps->add(Vec3(a * i, a * j, 0.0035 + a * k), 0.0025, 6.9e-5, 0, 0, 0, kFlagNone);
  for (std::size_t p = 0; p < ps->size(); ++p)
    for (std::size_t q = p + 1; q < ps->size(); ++q) {
      const double l = (ps->position[q] - ps->position[p]).norm();
      if (l < 1.5 * a) net->add(static_cast<Index>(p), static_cast<Index>(q), l, 20.0, 0.0);
    }
}

bool sameBits(const ParticleSet& a, const ParticleSet& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(a.position[i].data(), b.position[i].data(), 3 * sizeof(double)) != 0 ||
        std::memcmp(a.velocity[i].data(), b.velocity[i].data(), 3 * sizeof(double)) != 0)
      return false;
  return true;
}

}  // namespace

// The scratch buffers a caller keeps across steps (the World does) change no bit of the result:
// a block dropping on a floor with friction and restitution, stepped with one workspace reused
// across steps, across a refused step and across a change of particle count, against a new
// workspace for every step.
TEST(Xpbd, AKeptWorkspaceGivesTheSameBitsAsANewOne) {
  ObstacleConfig c;
  c.name = "floor";
  c.type = ObstacleConfig::Type::kPlane;
  c.friction = 0.3;
  c.restitution = 0.2;
  const std::vector<Obstacle> obstacles{
      Obstacle(c, std::make_shared<PlaneShape>(Vec3(0, 0, 1), 0.1))};
  XpbdWorkspace kept;
  for (int nx : {6, 4}) {  // 216 particles, then 64 with the same workspace
    ParticleSet a, b;
    SpringNetwork net, net_b;
    springBlock(nx, &a, &net);
    springBlock(nx, &b, &net_b);
    const std::vector<double> drag(a.size(), 1e-4);
    XpbdModel model;
    model.springs = &net;
    model.obstacles = &obstacles;
    model.drag = &drag;
    model.gravity = Vec3(0, 0, -9.81);
    // Anti-overlap pairs (the contact list) between particles closer than 0.95 (R_i + R_j).
    NeighborSearchOptions no;
    no.cutoff = 0.0065;
    no.skin = 0.001;
    NeighborSearch ns_a(no), ns_b(no);
    model.self_contact_scale = {0.95};
    XpbdModel model_b = model;
    model_b.springs = &net_b;
    model.neighbors = &ns_a;
    model_b.neighbors = &ns_b;
    XpbdOptions o;
    o.substeps = 8;
    for (int k = 0; k < 20; ++k) {
      if (k == 5) {  // a refused step (max_speed) on both, then the same steps again
        XpbdOptions slow = o;
        slow.max_speed = 1e-6;
        ASSERT_FALSE(xpbdStep(a, k * kFrame, kFrame, slow, model, {}, {}, nullptr, &kept).ok);
        ASSERT_FALSE(xpbdStep(b, k * kFrame, kFrame, slow, model_b, {}, {}).ok);
      }
      ASSERT_TRUE(xpbdStep(a, k * kFrame, kFrame, o, model, {}, {}, nullptr, &kept).ok);
      ASSERT_TRUE(xpbdStep(b, k * kFrame, kFrame, o, model_b, {}, {}).ok);
      ASSERT_TRUE(sameBits(a, b)) << nx << "^3 particles, step " << k;
    }
    double zmin = 1.0;
    for (const Vec3& p : a.position) zmin = std::min(zmin, p.z());
    EXPECT_LT(zmin, 0.0030);  // it did fall onto the floor (from 3.5 mm)
  }
}

namespace {

/// n^3 particles of R = 2.5 mm on a lattice 4.5 mm apart (neighbours overlap by 0.5 mm), each
/// moved by up to 0.4 mm (a fixed pseudo-random pattern), centred at (0, 0, 0.08).
ParticleSet overlappingBlock(int n) {
  ParticleSet ps;
  const double a = 0.0045;
  std::uint64_t seed = 12345;
  auto jitter = [&seed] {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return 0.0004 * (static_cast<double>(seed >> 11) / 9007199254740992.0 - 0.5);
  };
  const double c = 0.5 * a * (n - 1);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const Vec3 x(a * i - c + jitter(), a * j - c + jitter(), 0.08 + a * k - c + jitter());
        ps.add(x, 0.0025, 6.9e-5, 0, 0, 0, kFlagNone);
      }
  return ps;
}

}  // namespace

// The pair constraints are projected level by level (groups of pairs that share no particle),
// the large levels in parallel: one sub-step of a block whose neighbours all overlap gives, on 1
// and on 2 threads, the bits of the serial Gauss-Seidel pass over the overlapping pairs in (i, j)
// order, computed here from the pair list (pairsWithin is checked against brute force in
// neighbor_search_test).
TEST(Xpbd, PairLevelsGiveTheSerialGaussSeidelBits) {
  const ParticleSet start = overlappingBlock(34);  // 39 304 particles
  const double lmin = 0.005;                       // R_i + R_j
  XpbdOptions o;
  o.substeps = 1;
  o.max_depenetration_speed = 0.02;  // caps a correction at 0.33 mm: some pairs are capped
  const double h = kFrame;
  // The reference: every pair closer than lmin at the start, in (i, j) order, projected in turn.
  ParticleSet ref = start;
  NeighborSearchOptions lo;
  lo.cutoff = lmin;
  NeighborSearch all(lo);
  all.build(start.position);
  const auto list = all.pairsWithin(start.position, lmin);  // sorted by (i, j)
  ASSERT_GT(list.size(), 60000u);
  const double max_corr = o.max_depenetration_speed * h;
  int capped = 0;
  for (const auto& pr : list) {
    Vec3* x = ref.position.data();
    const double wi = 1.0 / ref.mass[pr.first], wj = 1.0 / ref.mass[pr.second];
    const Vec3 d = x[pr.second] - x[pr.first];
    const double r2 = d.squaredNorm();
    if (!(r2 < lmin * lmin) || !(r2 > 0.0)) continue;
    const double r = std::sqrt(r2);
    const Vec3 u = d / r;
    capped += lmin - r > max_corr ? 1 : 0;
    const double dl = std::min(lmin - r, max_corr) / (wi + wj);
    x[pr.first] -= wi * dl * u;
    x[pr.second] += wj * dl * u;
  }
  EXPECT_GT(capped, 0);
  for (int threads : {1, 2}) {
    ParticleSet ps = start;
    NeighborSearchOptions no;
    no.cutoff = lmin;  // no contact skin: the contact list is the pairs closer than lmin
    no.skin = 0.001;
    NeighborSearch ns(no);
    XpbdModel model;
    model.neighbors = &ns;
    model.self_contact_scale = {1.0};
    ThreadPool pool(threads);
    XpbdWorkspace work;
    work.setTimePhases(true);
    ASSERT_TRUE(xpbdStep(ps, 0.0, h, o, model, {}, {}, &pool, &work).ok);
    const XpbdPhaseTimes& pt = work.phaseTimes();
    ASSERT_EQ(pt.filters, 1);
    EXPECT_EQ(pt.contacts, static_cast<long>(list.size()));
    // Some levels have more than kParallelMinPairs (512) pairs: they run in parallel.
    EXPECT_GT(pt.largest_level, 512) << pt.contact_levels << " levels";
    std::size_t differ = 0;
    for (std::size_t i = 0; i < ps.size(); ++i)
      differ += std::memcmp(ps.position[i].data(), ref.position[i].data(), 3 * sizeof(double)) != 0;
    EXPECT_EQ(differ, 0u) << threads << " threads";
  }
}

// Every phase that runs in parallel gives the bits of the serial run: 27 000 particles (the
// neighbour-list rebuild, the contact-list filter and the per-particle loops in several chunks),
// damped springs (colours of more than 512 springs), the pair levels, a volume term on a mesh of
// 20 480 triangles (the parallel form from 8 192), a floor with friction and restitution, drag
// and gravity; 1 thread against 2, over 4 steps of 10 sub-steps.
TEST(Xpbd, EveryParallelPhaseGivesTheSerialBits) {
  const ParticleSet start = overlappingBlock(30);
  SpringNetwork net;
  {
    NeighborSearchOptions so;
    so.cutoff = 0.0068;  // springs to the lattice neighbours within 1.5 spacings
    NeighborSearch near(so);
    near.build(start.position);
    for (const auto& pr : near.pairsWithin(start.position, so.cutoff))
      net.add(pr.first, pr.second, (start.position[pr.second] - start.position[pr.first]).norm(),
              20.0, 2e-3);
  }
  const auto colours = colourSprings(net, start.size());
  std::size_t largest = 0;
  for (const auto& c : colours) largest = std::max(largest, c.size());
  ASSERT_GT(largest, 512u);
  const TriangleMesh sphere = makeIcosphere(0.06, 5, Vec3(0, 0, 0.08));
  ASSERT_EQ(sphere.triangles.size(), 20480u);
  std::vector<Index> all(start.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<Index>(i);
  SurfaceBinding binding;
  binding.bind(sphere.vertices, start.position, all, 4, 1.0);
  const std::vector<Vec3> rest = start.position;
  ObstacleConfig c;
  c.name = "floor";
  c.type = ObstacleConfig::Type::kPlane;
  c.friction = 0.3;
  c.restitution = 0.2;
  const std::vector<Obstacle> obstacles{
      Obstacle(c, std::make_shared<PlaneShape>(Vec3(0, 0, 1), 0.0))};
  const std::vector<double> drag(start.size(), 1e-4);
  ParticleSet out[2];
  for (int threads : {1, 2}) {
    ParticleSet ps = start;
    NeighborSearchOptions no;
    no.cutoff = 0.0055;
    no.skin = 0.001;
    NeighborSearch ns(no);
    XpbdModel model;
    model.springs = &net;
    model.spring_colours = &colours;
    model.obstacles = &obstacles;
    model.drag = &drag;
    model.gravity = Vec3(0, 0, -9.81);
    model.neighbors = &ns;
    model.self_contact_scale = {1.0};
    XpbdVolume v;
    v.binding = &binding;
    v.triangles = &sphere.triangles;
    v.rest = &rest;
    v.reference = Vec3(0, 0, 0.08);
    v.target_volume = 1.02 * boundVolume(v, start.position);
    v.compliance = 1e-12;
    model.volumes.push_back(v);
    XpbdOptions o;
    o.substeps = 10;
    ThreadPool pool(threads);
    XpbdWorkspace work;
    for (int k = 0; k < 4; ++k) {
      const XpbdResult r = xpbdStep(ps, k * kFrame, kFrame, o, model, {}, {}, &pool, &work);
      ASSERT_TRUE(r.ok) << r.message;
    }
    out[threads - 1] = ps;
  }
  EXPECT_TRUE(sameBits(out[0], out[1]));
  double moved = 0.0;
  for (std::size_t i = 0; i < start.size(); ++i)
    moved = std::max(moved, (out[0].position[i] - start.position[i]).norm());
  EXPECT_GT(moved, 1e-4);  // the pairs and the volume term did move particles
}

// The speed test compares squared speeds first; a finite speed whose square overflows (1e200 m/s)
// against a max_speed whose square overflows too (1e160 m/s) is still refused.
TEST(Xpbd, ASpeedWhoseSquareOverflowsIsStillRefused) {
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.001, 1e-3, 0, 0, 0, kFlagNone);
  ps.velocity[0] = Vec3(1e200, 0, 0);
  XpbdModel model;
  XpbdOptions o;
  o.substeps = 1;
  o.max_speed = 1e160;
  const XpbdResult r = xpbdStep(ps, 0.0, 1e-6, o, model, {}, {});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("exceeds max_speed"), std::string::npos) << r.message;
  EXPECT_EQ(ps.velocity[0], Vec3(1e200, 0, 0));
}

// Frictionless obstacles: the explicit contact law's friction (MODEL.md) is viscous (zero at rest),
// xpbd's is Coulomb (static): with friction the two equilibria differ by design.
// The lattice fill: its regular spring network has one equilibrium that both schemes reach (on the
// layered fill's irregular network they settle 2.7 mm apart).
TEST(Xpbd, FloorEquilibriumMatchesExplicit) {
  const auto ref = settle(ballScene(kExplicit, kLattice), 1.0);
  const auto x = settle(ballScene(kXpbd, kLattice), 1.0);
  const double d = maxDistance(ref, x);
  std::printf("floor equilibrium: %zu particles, largest distance xpbd - explicit %.3f mm\n",
              ref.size(), 1e3 * d);
  EXPECT_LT(d, 0.5e-3);
}

TEST(Xpbd, SqueezeBetweenPlatesMatchesExplicit) {
  // The plate comes down from 62 mm to 50 mm (the ball's top is at 60 mm) in 0.5 s and holds.
  // The loads are larger than on the floor alone, and so is the bias of one iteration per
  // sub-step (proportional to h^2): 80 sub-steps here (0.88 mm with the default 40).
  // The lattice fill, as on the floor (the layered fill's network settles 2.5 mm apart).
  const auto ref = settle(ballScene(kExplicit, kLattice, 0.062, 0.050), 1.8);
  const auto x = settle(
      ballScene("{method: xpbd, dt: 0.016666666666666666, substeps: 80}", kLattice, 0.062, 0.050),
      1.8);
  const double d = maxDistance(ref, x);
  std::printf("squeeze equilibrium: largest distance xpbd (80 sub-steps) - explicit %.3f mm\n",
              1e3 * d);
  EXPECT_LT(d, 0.5e-3);
}

namespace {

/// Runs a scene frame by frame; every particle stays above the floor (z >= R) and below the
/// plate's lower face (when plate_to > 0, at its position from the keyframes); returns the final
/// volume ratio.
double runChecked(const std::string& yaml, double duration, double plate_z, double plate_to) {
  World w(parseScene(yaml, "t.yaml"));
  double worst = 1.0;
  while (w.time() < duration - 1e-9) {
    const StepReport r = w.step();
    EXPECT_TRUE(r.ok) << r.message;
    if (!r.ok) break;
    const double t = w.time();
    double plate = 1e9;
    if (plate_z > 0.0) {
      for (const ObstacleView& ov : w.obstacles())
        if (ov.name == "plate") plate = ov.pose.translation().z() - 0.005;
    }
    const ParticleSet& ps = w.particles();
    for (std::size_t i = 0; i < ps.size(); ++i) {
      worst = std::min(worst, ps.position[i].z() - ps.radius[i]);
      worst = std::min(worst, plate - ps.position[i].z() - ps.radius[i]);
    }
    (void)t;
    (void)plate_to;
  }
  EXPECT_GE(worst, -1e-9) << "a particle crossed an obstacle";
  return w.metrics()[0].volume_ratio;
}

}  // namespace

TEST(Xpbd, DropKeepsVolumeWithBulkModulus) {
  // Dropped from 20 mm above the floor, settles for 1 s.
  const std::string bulk = "    bulk_modulus: 1.0e6\n";
  const double with = runChecked(ballScene(kXpbd, bulk, 0.0, 0.0, 0.0501, 0.3), 1.0, 0.0, 0.0);
  const double without = runChecked(ballScene(kXpbd, "", 0.0, 0.0, 0.0501, 0.3), 1.0, 0.0, 0.0);
  std::printf("drop: volume ratio %.5f with bulk_modulus 1 MPa, %.5f without\n", with, without);
  EXPECT_NEAR(with, 1.0, 0.01);
}

TEST(Xpbd, PressKeepsVolumeWithBulkModulus) {
  // A plate presses the ball from 60 mm to 42 mm (30 % of its height) and holds.
  const std::string bulk = "    bulk_modulus: 1.0e6\n";
  const double with =
      runChecked(ballScene(kXpbd, bulk, 0.0605, 0.042, 0.0301, 0.3), 1.0, 0.0605, 0.042);
  const double without =
      runChecked(ballScene(kXpbd, "", 0.0605, 0.042, 0.0301, 0.3), 1.0, 0.0605, 0.042);
  std::printf("30 %% press: volume ratio %.5f with bulk_modulus 1 MPa, %.5f without\n", with,
              without);
  EXPECT_NEAR(with, 1.0, 0.02);
}

TEST(Xpbd, BoundVolumeAndItsGradient) {
  // An octahedron (6 vertices) bound to 6 particles at its vertices, each vertex to 2 particles
  // (weights 3/4, 1/4): V = 4/3 a^3 at rest, and grad_x V matches central differences.
  const double a = 0.02;
  TriangleMesh m;
  m.vertices = {Vec3(a, 0, 0),  Vec3(-a, 0, 0), Vec3(0, a, 0),
                Vec3(0, -a, 0), Vec3(0, 0, a),  Vec3(0, 0, -a)};
  m.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                 {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  std::vector<Vec3> rest = m.vertices;
  SurfaceBinding b;
  b.bind(m.vertices, rest, {0, 1, 2, 3, 4, 5}, 1, 1.0);
  XpbdVolume v;
  v.binding = &b;
  v.triangles = &m.triangles;
  v.rest = &rest;
  std::vector<Vec3> x = rest;
  EXPECT_NEAR(boundVolume(v, x), 4.0 / 3.0 * a * a * a, 1e-18);
  // A deformed state, then finite differences.
  for (std::size_t i = 0; i < x.size(); ++i)
    x[i] += 1e-3 * Vec3(std::sin(3.0 * i), std::cos(5.0 * i), std::sin(7.0 * i + 1));
  std::vector<Vec3> g;
  boundVolume(v, x, &g);
  const double eps = 1e-7;
  for (std::size_t i = 0; i < x.size(); ++i)
    for (int d = 0; d < 3; ++d) {
      std::vector<Vec3> p = x, q = x;
      p[i][d] += eps;
      q[i][d] -= eps;
      const double fd = (boundVolume(v, p) - boundVolume(v, q)) / (2 * eps);
      EXPECT_NEAR(g[i][d], fd, 1e-12) << i << " " << d;
    }
}

TEST(Xpbd, BreathingIsStableAndPeriodicAtOneSixtieth) {
  // config/scenarios/breathing.yaml with a 1 s cycle, at dt = 1/60 s: 10 cycles, 60 steps each.
  std::ifstream f(std::string(POM_SOURCE_DIR) + "/config/scenarios/breathing.yaml");
  std::stringstream ss;
  ss << f.rdbuf();
  std::string y = ss.str();
  auto replace = [&](const std::string& a, const std::string& b) {
    const auto at = y.find(a);
    ASSERT_NE(at, std::string::npos) << a;
    y.replace(at, a.size(), b);
  };
  replace("{method: semi_implicit_euler, dt: 2.0e-4, max_substeps: 16}", kXpbd);
  replace("period: 4.0", "period: 1.0");
  World w(parseScene(y, "breathing.yaml"));
  std::vector<std::vector<Vec3>> at_cycle;
  double e_first = 0.0, e_last = 0.0;
  for (int cycle = 0; cycle < 10; ++cycle) {
    for (int k = 0; k < 60; ++k) {
      const StepReport r = w.step();
      ASSERT_TRUE(r.ok) << r.message;
      const double e = w.totalEnergy();
      ASSERT_TRUE(std::isfinite(e));
      if (cycle == 1) e_first = std::max(e_first, std::abs(e));
      if (cycle == 9) e_last = std::max(e_last, std::abs(e));
    }
    at_cycle.push_back(w.particles().position);
  }
  const double d = maxDistance(at_cycle[8], at_cycle[9]);
  std::printf(
      "breathing at 1/60 s: cycle 9 to 10 largest distance %.4f mm, |E| max %.3g -> %.3g J\n",
      1e3 * d, e_first, e_last);
  EXPECT_LT(d, 0.2e-3);
  EXPECT_LT(e_last, 1.1 * e_first + 1e-9);
}

TEST(Xpbd, OneAndTwoThreadsGiveTheSameCsv) {
  // Two spring balls (about 1500 particles each), the upper one falling on the lower one.
  const std::string dir = ::testing::TempDir();
  const std::string scene = dir + "/xpbd_threads.yaml";
  {
    std::ofstream f(scene);
    f << "gravity: [0, 0, -9.81]\n"
      << "duration: 0.1\n"
      << "integrator: " << kXpbd << "\n"
      << "output: {interval: 0.0166}\n"
      << "organs:\n";
    for (int k = 0; k < 2; ++k)
      f << "  - name: ball" << k << "\n"
        << "    shape: \"sphere:r=0.035,center=0.01;0;" << (k ? 0.11 : 0.0351) << "\"\n"
        << "    layers:\n"
        << "      - {name: skin, radius: 0.0025, density: 1060, lj: {m: 12, n: 6, e: 4.0e-5}}\n"
        << "    bulk_modulus: 1.0e6\n"
        << "    links: {mode: springs, drag: 1.0e-2, springs: {kd: 1.0e-3, range: 1.5}}\n";
    f << "obstacles:\n"
      << "  - {name: floor, type: plane, normal: [0, 0, 1], friction: 0.3, restitution: 0.2}\n";
  }
  std::string csv[2];
  for (int t = 1; t <= 2; ++t) {
    const std::string out = dir + "/xpbd_threads_" + std::to_string(t) + ".csv";
    const std::string cmd = std::string(POM_TOOL_PATH) + " simulate " + scene +
                            " --quiet --threads " + std::to_string(t) + " --out " + out +
                            " 2>/dev/null";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    std::ifstream f(out);
    std::stringstream s;
    s << f.rdbuf();
    csv[t - 1] = s.str();
  }
  EXPECT_GT(csv[0].size(), 200u);
  EXPECT_EQ(csv[0], csv[1]);
}

namespace {

/// A shipped scenario under xpbd at dt = 1/60 s (its integrator line replaced).
SceneConfig xpbdScenario(const std::string& name) {
  const std::string path = std::string(POM_SOURCE_DIR) + "/config/scenarios/" + name + ".yaml";
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  std::string y = ss.str();
  const auto a = y.find("integrator: {");
  const auto b = y.find('}', a);
  EXPECT_NE(a, std::string::npos);
  y.replace(a, b - a + 1, std::string("integrator: ") + kXpbd);
  return parseScene(y, path);
}

}  // namespace

// The outcomes scenarios_test checks for the explicit scheme, under xpbd.
TEST(Xpbd, ScenariosKeepTheirOutcomes) {
  {
    World w(xpbdScenario("press"));  // the LJ ball keeps its volume within 3 %
    double lo = 1.0, hi = 1.0;
    while (w.time() < 0.35) {
      ASSERT_TRUE(w.step().ok);
      lo = std::min(lo, w.metrics()[0].volume_ratio);
      hi = std::max(hi, w.metrics()[0].volume_ratio);
    }
    EXPECT_GT(w.metrics()[0].max_displacement, 0.01);
    EXPECT_GT(lo, 0.97);
    EXPECT_LT(hi, 1.03);
    EXPECT_EQ(w.metrics()[0].components, 1);
  }
  {
    World weak(xpbdScenario("fall_break"));
    ASSERT_TRUE(weak.advance(weak.scene().duration).ok);
    EXPECT_GE(weak.metrics()[0].components, 3);
    World strong(xpbdScenario("fall_break_strong"));
    ASSERT_TRUE(strong.advance(strong.scene().duration).ok);
    EXPECT_EQ(strong.metrics()[0].components, 1);
    EXPECT_LT(strong.metrics()[0].centroid.z(), 0.06);
  }
  {
    World w(xpbdScenario("fill"));
    const OrganMetrics m0 = w.metrics()[0];
    const double expected = 60 * m0.rest_volume / static_cast<double>(m0.particles);
    ASSERT_TRUE(w.advance(0.3).ok);
    const OrganMetrics m1 = w.metrics()[0];
    EXPECT_EQ(m1.particles, m0.particles + 60);
    const double grown = m1.volume - m0.volume;
    EXPECT_NEAR(grown, expected, 0.3 * expected);
    EXPECT_EQ(m1.components, 1);
    ASSERT_TRUE(w.advance(0.2).ok);
    EXPECT_LT(w.metrics()[0].volume, m1.volume - 0.2 * grown);
  }
  {
    World w(xpbdScenario("anisotropic"));
    const OrganMetrics m0 = w.metrics()[0];
    ASSERT_TRUE(w.advance(w.scene().duration).ok);
    const OrganMetrics m = w.metrics()[0];
    auto height = [](const OrganMetrics& x, const std::string& zone) {
      return x.tracked_points.at(zone + "_top").z() - x.tracked_points.at(zone + "_bottom").z();
    };
    const double soft = height(m0, "soft") - height(m, "soft");
    const double stiff = height(m0, "stiff") - height(m, "stiff");
    std::printf("anisotropic under xpbd: soft %.3f mm, stiff %.3f mm\n", 1e3 * soft, 1e3 * stiff);
    EXPECT_GT(stiff, 0.0);
    EXPECT_GT(soft, 3.0 * stiff);
  }
}

TEST(Xpbd, WorldRefusedStepRollsBackBitwise) {
  // The ball thrown at 3 m/s with max_speed 1 m/s: every retry is refused, the state is unchanged.
  const std::string y =
      ballScene("{method: xpbd, dt: 0.016666666666666666, max_speed: 1.0, max_substeps: 4}",
                "    velocity: [0, 0, 3.0]\n");
  World w(parseScene(y, "t.yaml"));
  const ParticleSet before = w.particles();
  const StepReport r = w.step();
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.refused_steps, 1);
  EXPECT_NE(r.message.find("exceeds max_speed"), std::string::npos) << r.message;
  EXPECT_EQ(w.time(), 0.0);
  ASSERT_EQ(w.particles().size(), before.size());
  for (std::size_t i = 0; i < before.size(); ++i) {
    ASSERT_EQ(w.particles().position[i], before.position[i]);
    ASSERT_EQ(w.particles().velocity[i], before.velocity[i]);
  }
}

TEST(Xpbd, SpringsBreakPastTheirCohesionAndStayBroken) {
  // The ball with springs that break past 1 % elongation, thrown at 2 m/s onto the floor from
  // 30 mm: springs break on impact, the count is reported per organ and never goes down.
  std::string y = ballScene(kXpbd, "    velocity: [0, 0, -2.0]\n", 0.0, 0.0, 0.0601);
  const std::string a = "springs: {kd: 0.0, range: 1.5}";
  y.replace(y.find(a), a.size(), "springs: {kd: 0.0, range: 1.5, cohesion: 0.01}");
  World w(parseScene(y, "t.yaml"));
  int last = 0;
  for (int k = 0; k < 30; ++k) {
    ASSERT_TRUE(w.step().ok);
    const int broken = w.metrics()[0].broken_springs;
    EXPECT_GE(broken, last);
    last = broken;
  }
  std::printf("fracture under xpbd: %d springs broken\n", last);
  EXPECT_GT(last, 0);
}

// The whole sub-step parallel and deterministic: springs with a volume term, an LJ organ with a
// volume term (LJ forces and its anti-overlap constraint), contact between the organs, a plane
// and a shape obstacle with friction: the particle state after six frames is bitwise the same
// with 1 and 2 threads (about 3000 particles, above every serial threshold; the LJ organ first
// and the larger, so that the two threads' chunks split it).
TEST(Xpbd, OneAndTwoThreadsGiveBitwiseTheSameState) {
  const std::string yaml =
      std::string("gravity: [0, 0, -9.81]\n") + "integrator: " + kXpbd +
      "\n"
      "organs:\n"
      "  - name: lj\n"
      "    shape: \"sphere:r=0.035,center=0;0;0.0351\"\n"
      "    layers:\n"
      "      - {name: skin, radius: 0.0025, density: 1060, lj: {m: 12, n: 6, "
      "e: 4.0e-5}}\n"
      "    bulk_modulus: 1.0e6\n"
      "    links: {mode: lj, drag: 5.0e-3, lj: {cutoff: 1.8}}\n"
      "  - name: springs\n"
      "    shape: \"sphere:r=0.03,center=0.01;0;0.103\"\n"
      "    layers:\n"
      "      - {name: skin, radius: 0.0025, density: 1060, lj: {m: 12, n: 6, "
      "e: 4.0e-5}}\n"
      "    bulk_modulus: 1.0e6\n"
      "    links: {mode: springs, drag: 1.0e-2, springs: {kd: 1.0e-3, range: "
      "1.5}}\n"
      "obstacles:\n"
      "  - {name: floor, type: plane, normal: [0, 0, 1], friction: 0.3, "
      "restitution: 0.2}\n"
      "  - {name: post, type: shape, shape: \"sphere:r=0.02,center=0.05;0;0\", "
      "friction: 0.2}\n";
  const SceneConfig scene = parseScene(yaml, "t.yaml");
  std::vector<ParticleSet> out;
  for (int t = 1; t <= 2; ++t) {
    World w(scene);
    w.setThreads(t);
    for (int k = 0; k < 6; ++k) {
      const StepReport r = w.advance(kFrame);
      ASSERT_TRUE(r.ok) << r.message;
    }
    out.push_back(w.particles());
  }
  const ParticleSet& a = out[0];
  const ParticleSet& b = out[1];
  ASSERT_GT(a.size(), 2000u);
  ASSERT_EQ(a.size(), b.size());
  std::size_t moved = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      // Bitwise (== would also accept -0.0 for 0.0).
      EXPECT_EQ(std::memcmp(&a.position[i][k], &b.position[i][k], sizeof(double)), 0)
          << "position of particle " << i;
      EXPECT_EQ(std::memcmp(&a.velocity[i][k], &b.velocity[i][k], sizeof(double)), 0)
          << "velocity of particle " << i;
    }
    if (a.velocity[i].norm() > 1e-3) ++moved;
  }
  EXPECT_GT(moved, a.size() / 4);  // the scene did move
}

// Contact with a shape obstacle through its cull grid: a spring ball dropped on an implicit
// sphere (a "shape" obstacle) never has a particle closer than its radius to the sphere (exact
// signed distance), frame by frame, and comes to rest on it.
TEST(Xpbd, NoParticleCrossesACulledShapeObstacle) {
  const std::string yaml = std::string("gravity: [0, 0, -9.81]\n") + "integrator: " + kXpbd +
                           "\n"
                           "organs:\n"
                           "  - name: ball\n"
                           "    shape: \"sphere:r=0.02,center=0.004;0;0.048\"\n"
                           "    layers:\n"
                           "      - {name: skin, radius: 0.0025, density: 1060, lj: {m: 12, n: 6, "
                           "e: 4.0e-5}}\n"
                           "    links: {mode: springs, drag: 1.0e-2, springs: {kd: 0.0, range: "
                           "1.5}}\n"
                           "obstacles:\n"
                           "  - {name: dome, type: shape, shape: \"sphere:r=0.025,center=0;0;0\", "
                           "friction: 0.3}\n";
  World w(parseScene(yaml, "t.yaml"));
  double worst = 1.0;
  for (int k = 0; k < 30; ++k) {
    ASSERT_TRUE(w.advance(kFrame).ok);
    const ParticleSet& ps = w.particles();
    for (std::size_t i = 0; i < ps.size(); ++i)
      worst = std::min(worst, ps.position[i].norm() - 0.025 - ps.radius[i]);
  }
  std::printf("shape obstacle: smallest clearance %.4f mm\n", 1e3 * worst);
  EXPECT_GT(worst, -1e-6);  // the projection is exact: no particle inside R of the sphere
  EXPECT_LT(worst, 1e-4);   // and the ball does rest on it
}
