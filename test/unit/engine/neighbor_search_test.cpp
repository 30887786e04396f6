// Neighbour search: cell lists + Verlet skin vs brute force, open and periodic.
#include "particle_organ_model/core/engine/neighbor_search.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/parallel.hpp"

using namespace particle_organ_model::core;

namespace {

std::vector<Vec3> randomPoints(std::size_t n, const Aabb& box, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> p(n);
  for (auto& q : p) {
    q = box.min + (box.max - box.min).cwiseProduct(Vec3(u(rng), u(rng), u(rng)));
  }
  return p;
}

Aabb makeBox(const Vec3& lo, const Vec3& hi) {
  Aabb b;
  b.extend(lo);
  b.extend(hi);
  return b;
}

}  // namespace

TEST(NeighborSearch, OpenDomainEqualsBruteForce) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Aabb box = makeBox(Vec3(-0.3, 0.1, 2.0), Vec3(0.4, 0.5, 2.6));
    const auto p = randomPoints(700, box, seed);
    NeighborSearchOptions o;
    o.cutoff = 0.05;
    o.skin = 0.01;
    NeighborSearch ns(o);
    ns.build(p);
    const auto ref = NeighborSearch::bruteForcePairs(p, o.cutoff + o.skin, false, Aabb());
    EXPECT_EQ(ns.pairsWithin(p, 1e9), ref);  // the list holds exactly the pairs within cutoff+skin
    EXPECT_EQ(ns.pairsWithin(p, o.cutoff),
              NeighborSearch::bruteForcePairs(p, o.cutoff, false, Aabb()));
    EXPECT_GT(ref.size(), 100u);
  }
}

// The rebuild in parallel (rows per chunk, concatenated in order) gives the serial lists, open and
// periodic, on 2 and 3 threads, above the 2 048 particles where it goes parallel; and equals
// brute force.
TEST(NeighborSearch, ParallelBuildGivesTheSerialLists) {
  for (bool periodic : {false, true}) {
    const Aabb box = makeBox(Vec3(-0.2, 0.0, 0.1), Vec3(0.3, 0.4, 0.5));
    const auto p = randomPoints(6000, box, 11);
    NeighborSearchOptions o;
    o.cutoff = 0.02;
    o.skin = 0.005;
    o.periodic = periodic;
    o.box = box;
    NeighborSearch serial(o);
    serial.build(p);
    ASSERT_EQ(serial.pairsWithin(p, 1e9),
              NeighborSearch::bruteForcePairs(p, o.cutoff + o.skin, periodic, box));
    ASSERT_GT(serial.pairCount(), 5000u);
    for (int threads : {2, 3}) {
      ThreadPool pool(threads);
      NeighborSearch par(o);
      par.build(p, &pool);
      EXPECT_EQ(par.offsets(), serial.offsets()) << threads << " threads, periodic " << periodic;
      EXPECT_EQ(par.neighbors(), serial.neighbors()) << threads << " threads";
      // A rebuild with the same object (its per-chunk buffers reused) after the points moved.
      auto q = p;
      for (auto& x : q) x += Vec3(0.003, -0.002, 0.001);
      NeighborSearch serial_q(o);
      serial_q.build(q);
      EXPECT_TRUE(par.update(q, &pool));
      EXPECT_EQ(par.neighbors(), serial_q.neighbors()) << threads << " threads, moved";
    }
  }
}

TEST(NeighborSearch, PeriodicEqualsBruteForceMinimumImage) {
  // Box lengths from barely 2 (cutoff + skin) (2 cells, wrap duplicates) to many cells.
  for (double lx : {0.201, 0.23, 0.37, 1.0}) {
    const Aabb box = makeBox(Vec3(-0.1, 0.0, 0.0), Vec3(-0.1 + lx, 0.5, 0.31));
    const auto p = randomPoints(600, box, 7);
    NeighborSearchOptions o;
    o.cutoff = 0.08;
    o.skin = 0.02;
    o.periodic = true;
    o.box = box;
    NeighborSearch ns(o);
    ns.build(p);
    const auto ref = NeighborSearch::bruteForcePairs(p, 0.1, true, box);
    EXPECT_EQ(ns.pairsWithin(p, 1e9), ref) << "lx = " << lx;
    // Some pairs must cross the boundary for the test to mean anything.
    bool crossing = false;
    for (auto [i, j] : ref) crossing = crossing || (p[i] - p[j]).norm() > 0.1;
    EXPECT_TRUE(crossing);
  }
}

TEST(NeighborSearch, PeriodicPositionsOutsideTheBoxAreWrapped) {
  const Aabb box = makeBox(Vec3(0, 0, 0), Vec3(1, 1, 1));
  auto p = randomPoints(300, box, 11);
  // Shift some particles by whole box lengths: same physical configuration.
  for (std::size_t i = 0; i < p.size(); i += 3) p[i] += Vec3(2.0, -1.0, 3.0);
  NeighborSearchOptions o;
  o.cutoff = 0.15;
  o.periodic = true;
  o.box = box;
  NeighborSearch ns(o);
  ns.build(p);
  EXPECT_EQ(ns.pairsWithin(p, 0.15), NeighborSearch::bruteForcePairs(p, 0.15, true, box));
}

TEST(NeighborSearch, SkinCriterionRebuildsOnlyWhenNeededAndStaysComplete) {
  const Aabb box = makeBox(Vec3(0, 0, 0), Vec3(1, 1, 1));
  auto p = randomPoints(800, box, 5);
  NeighborSearchOptions o;
  o.cutoff = 0.1;
  o.skin = 0.04;
  o.periodic = true;
  o.box = box;
  NeighborSearch ns(o);
  EXPECT_TRUE(ns.update(p));
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g(0.0, 0.004);
  int rebuilds = 0;
  for (int step = 0; step < 60; ++step) {
    for (auto& q : p) q += Vec3(g(rng), g(rng), g(rng));
    const bool expected = ns.needsRebuild(p);
    const bool rebuilt = ns.update(p);
    EXPECT_EQ(expected, rebuilt);
    rebuilds += rebuilt;
    // Whatever happened, the list must contain every pair within the cutoff.
    EXPECT_EQ(ns.pairsWithin(p, o.cutoff), NeighborSearch::bruteForcePairs(p, o.cutoff, true, box));
  }
  EXPECT_GT(rebuilds, 0);
  EXPECT_LT(rebuilds, 60);
}

TEST(NeighborSearch, SmallMotionDoesNotRebuild) {
  const Aabb box = makeBox(Vec3(0, 0, 0), Vec3(1, 1, 1));
  auto p = randomPoints(100, box, 3);
  NeighborSearchOptions o;
  o.cutoff = 0.2;
  o.skin = 0.1;
  NeighborSearch ns(o);
  ns.update(p);
  p[0].x() += 0.049;
  EXPECT_FALSE(ns.update(p));
  p[0].x() += 0.002;  // now 0.051 > skin/2
  EXPECT_TRUE(ns.update(p));
  EXPECT_EQ(ns.buildCount(), 2u);
}

// holdsPairsWithin(p, r): while it says true the list (built once, never updated) contains every
// pair closer than r, brute force; it says true past update()'s skin / 2 for r < cutoff, false
// once a particle moved more than (listRadius - r) / 2, and false after invalidate().
TEST(NeighborSearch, HoldsPairsWithinAShorterRangeAfterMoreMotion) {
  const Aabb box = makeBox(Vec3(0, 0, 0), Vec3(0.5, 0.5, 0.5));
  auto p = randomPoints(600, box, 11);
  NeighborSearchOptions o;
  o.cutoff = 0.1;
  o.skin = 0.02;
  NeighborSearch ns(o);
  ns.build(p);
  const std::vector<Vec3> p0 = p;
  const double r = 0.06;  // (listRadius - r) / 2 = 0.03 against skin / 2 = 0.01
  std::mt19937_64 rng(4);
  std::normal_distribution<double> g(0.0, 0.002);
  int held = 0, past_skin = 0;
  for (int step = 0; step < 40; ++step) {
    for (auto& q : p) q += Vec3(g(rng), g(rng), g(rng));
    double moved = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) moved = std::max(moved, (p[i] - p0[i]).norm());
    const bool holds = ns.holdsPairsWithin(p, r);
    EXPECT_EQ(holds, moved <= 0.5 * (ns.listRadius() - r)) << "step " << step;
    if (!holds) break;
    ++held;
    past_skin += ns.needsRebuild(p) ? 1 : 0;
    EXPECT_EQ(ns.pairsWithin(p, r), NeighborSearch::bruteForcePairs(p, r, false, box))
        << "step " << step;
  }
  EXPECT_GT(past_skin, 0);  // held beyond the skin criterion
  EXPECT_LT(held, 40);      // and stopped holding
  EXPECT_EQ(ns.buildCount(), 1u);
  ns.build(p);
  EXPECT_TRUE(ns.holdsPairsWithin(p, r));
  EXPECT_FALSE(ns.holdsPairsWithin(p, ns.listRadius() * 1.01));
  ns.invalidate();
  EXPECT_FALSE(ns.holdsPairsWithin(p, r));
}

TEST(NeighborSearch, RejectsBadInput) {
  NeighborSearchOptions o;
  EXPECT_THROW(NeighborSearch{o}, InvalidArgument);  // cutoff 0
  o.cutoff = 0.1;
  o.skin = -1.0;
  EXPECT_THROW(NeighborSearch{o}, InvalidArgument);
  o.skin = 0.0;
  o.periodic = true;
  o.box = makeBox(Vec3(0, 0, 0), Vec3(0.15, 1, 1));  // shorter than 2 cutoff along x
  try {
    NeighborSearch ns(o);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("along x"), std::string::npos);
  }
  o.periodic = false;
  NeighborSearch ns(o);
  std::vector<Vec3> p = {Vec3(0, 0, 0), Vec3(NAN, 0, 0)};
  EXPECT_THROW(ns.build(p), InvalidArgument);
}

TEST(NeighborSearch, EmptyAndSingle) {
  NeighborSearchOptions o;
  o.cutoff = 1.0;
  NeighborSearch ns(o);
  ns.build({});
  EXPECT_EQ(ns.pairCount(), 0u);
  ns.build({Vec3(1, 2, 3)});
  EXPECT_EQ(ns.pairCount(), 0u);
  EXPECT_EQ(ns.size(), 1u);
}

TEST(CellGrid, WithinEqualsBruteForce) {
  const Aabb box = makeBox(Vec3(0, 0, 0), Vec3(1, 2, 0.5));
  const auto p = randomPoints(1000, box, 21);
  CellGrid grid;
  grid.build(p, 0.1);
  const auto queries = randomPoints(50, makeBox(Vec3(-0.2, -0.2, -0.2), Vec3(1.2, 2.2, 0.7)), 4);
  for (const auto& q : queries) {
    for (double r : {0.05, 0.1, 0.33}) {
      std::vector<Index> ref;
      for (std::size_t i = 0; i < p.size(); ++i) {
        if ((p[i] - q).norm() < r) ref.push_back(static_cast<Index>(i));
      }
      EXPECT_EQ(grid.within(q, r), ref);
      EXPECT_EQ(grid.anyWithin(q, r), !ref.empty());
    }
  }
}

TEST(SymmetricNeighbors, HoldsEveryPairBothWaysAscendingAndFollowsRebuilds) {
  const Aabb box = makeBox(Vec3(0, 0, 0), Vec3(0.5, 0.4, 0.3));
  auto p = randomPoints(800, box, 4);
  NeighborSearchOptions o;
  o.cutoff = 0.05;
  o.skin = 0.01;
  NeighborSearch ns(o);
  SymmetricNeighbors full;
  for (int round = 0; round < 2; ++round) {
    ns.update(p);
    EXPECT_TRUE(full.update(ns));
    const auto ref = NeighborSearch::bruteForcePairs(p, o.cutoff + o.skin, false, Aabb());
    std::vector<std::vector<Index>> want(p.size());
    for (const auto& [i, j] : ref) {
      want[i].push_back(j);
      want[j].push_back(i);
    }
    ASSERT_EQ(full.size(), p.size());
    std::size_t total = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      std::sort(want[i].begin(), want[i].end());
      const std::vector<Index> got(full.neighbors().begin() + full.offsets()[i],
                                   full.neighbors().begin() + full.offsets()[i + 1]);
      EXPECT_EQ(got, want[i]) << "particle " << i;
      total += got.size();
    }
    EXPECT_EQ(total, 2 * ref.size());
    EXPECT_GT(ref.size(), 100u);
    // Far moves: the half list is rebuilt, the full list follows it.
    for (auto& q : p) q += Vec3(0.03, -0.02, 0.01);
    p[0] = Vec3(0.25, 0.2, 0.15);
  }
}

namespace {

// Every row ascending and the list equal to the brute-force pairs within cutoff + skin.
void expectExactAscendingLists(const NeighborSearch& ns, const std::vector<Vec3>& p, bool periodic,
                               const Aabb& box, const std::string& what) {
  const auto& off = ns.offsets();
  const auto& nb = ns.neighbors();
  for (std::size_t i = 0; i + 1 < off.size(); ++i)
    for (Index k = off[i]; k + 1 < off[i + 1]; ++k)
      ASSERT_LT(nb[k], nb[k + 1]) << what << " row " << i;
  EXPECT_EQ(ns.pairsWithin(p, 1e9),
            NeighborSearch::bruteForcePairs(p, ns.listRadius(), periodic, box))
      << what;
}

}  // namespace

TEST(NeighborSearch, SparseSetWithGrownCellsEqualsBruteForce) {
  // Two clusters 1 km apart: half-size cells over the whole span would exceed ~2 cells per
  // particle, so the cells grow (to the 3 x 3 x 3 stencil); the lists stay exact and ascending.
  auto p = randomPoints(400, makeBox(Vec3(0, 0, 0), Vec3(0.2, 0.2, 0.2)), 31);
  const auto far = randomPoints(400, makeBox(Vec3(1000, 0, 0), Vec3(1000.2, 0.2, 0.2)), 32);
  p.insert(p.end(), far.begin(), far.end());
  std::shuffle(p.begin(), p.end(), std::mt19937_64(3));
  NeighborSearchOptions o;
  o.cutoff = 0.04;
  o.skin = 0.01;
  NeighborSearch ns(o);
  ns.build(p);
  EXPECT_GT(ns.pairCount(), 1000u);
  expectExactAscendingLists(ns, p, false, Aabb(), "sparse");
}

TEST(NeighborSearch, PeriodicBoxOfTwoListRadiiEqualsBruteForce) {
  // x spans 2.05 (cutoff + skin): four half-size cells, so the 5-cell stencil reaches one cell
  // through both faces (two images, at most one within range); particles partly outside the box.
  const double rl = 0.1;
  const Aabb box = makeBox(Vec3(-0.3, 0.0, 0.0), Vec3(-0.3 + 2.05 * rl, 0.7, 0.5));
  auto p = randomPoints(3000, box, 41);  // above the 2 048 where the build goes parallel
  for (std::size_t i = 0; i < p.size(); i += 3)
    p[i] += Vec3(2.05 * rl * ((i % 2) ? 3.0 : -2.0), 0.7, 0.0);
  for (int threads : {1, 2}) {
    ThreadPool pool(threads);
    NeighborSearchOptions o;
    o.cutoff = 0.08;
    o.skin = rl - o.cutoff;
    o.periodic = true;
    o.box = box;
    NeighborSearch ns(o);
    ns.build(p, &pool);
    expectExactAscendingLists(ns, p, true, box, std::to_string(threads) + " threads");
  }
}

TEST(NeighborSearch, PortableBuildGivesTheSameLists) {
  // The scalar distance filter (CPUs without AVX-512) against the default one, open and periodic.
  const Aabb box = makeBox(Vec3(-0.2, 0.0, 0.1), Vec3(0.3, 0.4, 0.5));
  auto p = randomPoints(3000, box, 51);
  for (std::size_t i = 0; i < p.size(); i += 5) p[i].y() += 0.4;  // outside the box
  for (bool periodic : {false, true}) {
    NeighborSearchOptions o;
    o.cutoff = 0.03;
    o.skin = 0.006;
    o.periodic = periodic;
    o.box = box;
    NeighborSearch fast(o);
    o.portable_build = true;
    NeighborSearch portable(o);
    fast.build(p);
    portable.build(p);
    EXPECT_GT(fast.pairCount(), 5000u);
    EXPECT_EQ(portable.offsets(), fast.offsets()) << "periodic " << periodic;
    EXPECT_EQ(portable.neighbors(), fast.neighbors()) << "periodic " << periodic;
    EXPECT_EQ(portable.pairsWithin(p, 1e9),
              NeighborSearch::bruteForcePairs(p, o.cutoff + o.skin, periodic, box));
  }
}
