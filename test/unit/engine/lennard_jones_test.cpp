// Generalized Lennard-Jones: closed forms, f = -grad E, cutoff modes, Newton's third law.
#include "particle_organ_model/core/engine/lennard_jones.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iostream>
#include <random>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/engine/particle_ops.hpp"
#include "particle_organ_model/lj_bench/lattice.hpp"

using namespace particle_organ_model::core;

namespace {

LjPairParams params(double m, double n, double e = 2.0, double cf = 2.5) {
  LjPairParams p;
  p.m = m;
  p.n = n;
  p.epsilon = e;
  p.cutoff_factor = cf;
  return p;
}

ParticleSet randomCluster(std::size_t n, double radius_lo, double radius_hi, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ParticleSet ps;
  // Jittered cubic grid so no pair is pathologically close.
  const int side = static_cast<int>(std::ceil(std::cbrt(static_cast<double>(n))));
  for (std::size_t k = 0; k < n; ++k) {
    const int i = k % side, j = (k / side) % side, l = k / (side * side);
    const Vec3 p = 0.01 * Vec3(i, j, l) + 0.002 * Vec3(u(rng), u(rng), u(rng));
    ps.add(p, radius_lo + (radius_hi - radius_lo) * u(rng), 1e-3, 0, 0, static_cast<int>(k % 3));
  }
  return ps;
}

}  // namespace

TEST(LjPairKernel, MinimumAtR0WithDepthE) {
  for (auto mn : {std::pair<double, double>{12, 6}, {8, 4}, {6, 3}, {9.5, 2.5}}) {
    const LjPairKernel k(params(mn.first, mn.second, 3.0), LjCutoffMode::kTruncate);
    const double r0 = 0.004;
    EXPECT_NEAR(k.energy(r0, r0), -3.0, 1e-12);
    EXPECT_NEAR(k.force(r0, r0), 0.0, 1e-9);
    EXPECT_GT(k.energy(0.99 * r0, r0), -3.0);
    EXPECT_GT(k.energy(1.01 * r0, r0), -3.0);
    EXPECT_GT(k.force(0.9 * r0, r0), 0.0);  // repulsion inside r0
    EXPECT_LT(k.force(1.1 * r0, r0), 0.0);  // attraction beyond
  }
}

TEST(LjPairKernel, ClassicTwelveSixIsFourEpsilonForm) {
  // m = 12, n = 6, r0 = 2^(1/6) sigma: E = 4 e [(s/r)^12 - (s/r)^6].
  const double sigma = 1.0, r0 = std::pow(2.0, 1.0 / 6.0);
  const LjPairKernel k(params(12, 6, 1.0, 10.0), LjCutoffMode::kTruncate);
  for (double r : {0.9, 1.0, 1.3, 2.0}) {
    const double s6 = std::pow(sigma / r, 6);
    EXPECT_NEAR(k.energy(r, r0), 4.0 * (s6 * s6 - s6), 1e-12);
  }
}

TEST(LjPairKernel, ForceIsMinusDerivativeOfEnergy) {
  for (auto mn : {std::pair<double, double>{12, 6}, {10, 5}, {7, 3}, {4.5, 1.5}}) {
    for (auto mode :
         {LjCutoffMode::kTruncate, LjCutoffMode::kShiftEnergy, LjCutoffMode::kShiftForce}) {
      const LjPairKernel k(params(mn.first, mn.second, 1.7, 2.2), mode);
      const double r0 = 0.01;
      for (double x = 0.85; x < 2.15; x += 0.05) {
        const double r = x * r0, h = 1e-7 * r0;
        const double fd = -(k.energy(r + h, r0) - k.energy(r - h, r0)) / (2 * h);
        EXPECT_NEAR(k.force(r, r0), fd, 1e-6 * (1 + std::fabs(fd))) << "x=" << x;
      }
    }
  }
}

TEST(LjPairKernel, CutoffModes) {
  const double r0 = 1.0, cf = 2.0;
  const LjPairKernel tr(params(12, 6, 1.0, cf), LjCutoffMode::kTruncate);
  const LjPairKernel se(params(12, 6, 1.0, cf), LjCutoffMode::kShiftEnergy);
  const LjPairKernel sf(params(12, 6, 1.0, cf), LjCutoffMode::kShiftForce);
  const double below = cf * r0 * (1 - 1e-9), above = cf * r0 * (1 + 1e-9);
  // Beyond the cutoff: nothing.
  for (const auto* k : {&tr, &se, &sf}) {
    EXPECT_EQ(k->energy(above, r0), 0.0);
    EXPECT_EQ(k->force(above, r0), 0.0);
  }
  // Plain truncation jumps in energy and force; shift_energy is continuous in energy only.
  const double ec = std::pow(1 / cf, 12) - 2 * std::pow(1 / cf, 6);
  EXPECT_NEAR(tr.energy(below, r0), ec, 1e-8);
  EXPECT_NEAR(se.energy(below, r0), 0.0, 1e-9);
  EXPECT_LT(se.force(below, r0), -1e-3);
  EXPECT_NEAR(sf.energy(below, r0), 0.0, 1e-9);
  EXPECT_NEAR(sf.force(below, r0), 0.0, 1e-9);
  // Shifts leave the force (shift_energy) unchanged inside.
  EXPECT_DOUBLE_EQ(se.force(1.3, r0), tr.force(1.3, r0));
}

TEST(LjPairKernel, RejectsBadParameters) {
  EXPECT_THROW(LjPairKernel(params(6, 12), LjCutoffMode::kTruncate), InvalidArgument);
  EXPECT_THROW(LjPairKernel(params(12, 6, -1), LjCutoffMode::kTruncate), InvalidArgument);
  EXPECT_THROW(LjPairKernel(params(12, 6, 1, 0.9), LjCutoffMode::kTruncate), InvalidArgument);
  EXPECT_THROW(LjPairKernel(params(NAN, 6), LjCutoffMode::kTruncate), InvalidArgument);
  EXPECT_THROW(ljCutoffModeFromName("shifted"), InvalidArgument);
  EXPECT_EQ(ljCutoffModeFromName("shift_force"), LjCutoffMode::kShiftForce);
}

TEST(LennardJones, SetForcesAreMinusGradientOfTotalEnergy) {
  ParticleSet ps = randomCluster(64, 0.004, 0.006, 3);
  LennardJonesOptions o;
  o.defaults = params(12, 6, 1e-6, 2.0);
  o.zone_pairs.push_back({0, 1, params(8, 4, 2e-6, 1.8)});
  o.zone_pairs.push_back({2, 2, params(6, 3, 0.5e-6, 2.2)});
  LennardJones lj(o);
  NeighborSearchOptions no;
  no.cutoff = lj.maxCutoff(ps);
  no.skin = 0.001;
  NeighborSearch ns(no);
  ns.build(ps.position);
  ps.clearForces();
  lj.compute(ps, ns);
  const std::vector<Vec3> f = ps.force;
  for (std::size_t i = 0; i < ps.size(); i += 7) {
    for (int a = 0; a < 3; ++a) {
      const double h = 1e-8;
      ParticleSet q = ps;
      q.position[i][a] += h;
      const double ep = lj.computeBruteForce(q);
      q.position[i][a] -= 2 * h;
      const double em = lj.computeBruteForce(q);
      const double fd = -(ep - em) / (2 * h);
      EXPECT_NEAR(f[i][a], fd, 1e-5 * (std::fabs(fd) + 1e-4)) << i << " " << a;
    }
  }
}

TEST(LennardJones, NeighbourListEqualsBruteForceAndNewtonsThirdLaw) {
  ParticleSet ps = randomCluster(300, 0.003, 0.007, 8);
  LennardJonesOptions o;
  o.defaults = params(12, 6, 1e-6, 2.0);
  o.zone_pairs.push_back({1, 2, params(9, 3, 3e-6, 2.5)});
  LennardJones lj(o);
  NeighborSearchOptions no;
  no.cutoff = lj.maxCutoff(ps);
  no.skin = 0.002;
  NeighborSearch ns(no);
  ns.build(ps.position);
  ParticleSet a = ps, b = ps;
  a.clearForces();
  b.clearForces();
  const double ea = lj.compute(a, ns);
  const double eb = lj.computeBruteForce(b);
  EXPECT_NEAR(ea, eb, 1e-12 * std::fabs(eb));
  double fmax = 0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    EXPECT_LT((a.force[i] - b.force[i]).norm(), 1e-9 * (1 + b.force[i].norm()));
    fmax = std::max(fmax, a.force[i].norm());
  }
  EXPECT_LT(totalForce(a).norm(), 1e-12 * fmax * ps.size());
}

TEST(LennardJones, ThreadedHasTheSerialBitsForAnyThreadCount) {
  // Each particle receives its pair forces in the serial loop's order whatever the pool: the
  // forces (added to forces already present) and the energy are bitwise those of one thread.
  ParticleSet ps = randomCluster(1500, 0.004, 0.006, 4);
  for (std::size_t i = 0; i < ps.size(); ++i) ps.force[i] = Vec3(1e-9 * i, -2e-9, 3e-9);
  LennardJonesOptions o;
  o.defaults = params(12, 6, 1e-6, 2.0);
  o.zone_pairs.push_back({1, 2, params(9, 3, 3e-6, 2.5)});
  LennardJones lj(o);
  NeighborSearchOptions no;
  no.cutoff = lj.maxCutoff(ps);
  NeighborSearch ns(no);
  ns.build(ps.position);
  ParticleSet serial = ps;
  const double e_serial = lj.compute(serial, ns);
  ParticleSet brute = ps;
  const double e_brute = lj.computeBruteForce(brute);
  EXPECT_NEAR(e_serial, e_brute, 1e-12 * std::fabs(e_brute));
  EXPECT_GT(std::fabs(e_serial), 0.0);
  for (int threads : {2, 3, 7}) {
    ThreadPool pool(threads);
    ParticleSet p = ps;
    EXPECT_EQ(lj.compute(p, ns, &pool), e_serial) << threads << " threads";
    std::size_t differ = 0;
    for (std::size_t i = 0; i < ps.size(); ++i) {
      for (int c = 0; c < 3; ++c)
        if (std::memcmp(&p.force[i][c], &serial.force[i][c], sizeof(double)) != 0) ++differ;
    }
    EXPECT_EQ(differ, 0u) << threads << " threads: force components off the serial bits";
  }
}

TEST(LennardJones, PeriodicFccMatchesBruteForce) {
  // Bench system (B = 3), general path vs O(N^2) minimum image.
  const double a = fccLatticeConstant(0.8442);
  ParticleSet ps;
  for (const auto& p : fccLattice(4, 4, 4, a)) ps.add(p, 0.5 * std::pow(2.0, 1.0 / 6.0), 1.0);
  Aabb box;
  box.extend(Vec3::Zero());
  box.extend(Vec3::Constant(4 * a));
  LennardJonesOptions o;
  o.defaults = params(12, 6, 1.0, 2.5 / std::pow(2.0, 1.0 / 6.0));
  o.cutoff_mode = LjCutoffMode::kTruncate;
  LennardJones lj(o);
  NeighborSearchOptions no;
  no.cutoff = 2.5;
  no.skin = 0.3;
  no.periodic = true;
  no.box = box;
  NeighborSearch ns(no);
  ns.build(ps.position);
  ParticleSet b = ps;
  ps.clearForces();
  b.clearForces();
  const double e1 = lj.compute(ps, ns), e2 = lj.computeBruteForce(b, true, box);
  EXPECT_NEAR(e1, e2, 1e-10 * std::fabs(e2));
  // A perfect lattice: every force vanishes by symmetry.
  for (const auto& f : ps.force) EXPECT_LT(f.norm(), 1e-10);
}

TEST(LennardJones, FilterExcludesPairs) {
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.5, 1.0, /*organ=*/0);
  ps.add(Vec3(1.05, 0, 0), 0.5, 1.0, /*organ=*/1);
  LennardJonesOptions o;
  o.filter = [](const ParticleSet& s, Index i, Index j) { return s.organ[i] == s.organ[j]; };
  LennardJones lj(o);
  NeighborSearchOptions no;
  no.cutoff = lj.maxCutoff(ps);
  NeighborSearch ns(no);
  ns.build(ps.position);
  ps.clearForces();
  EXPECT_EQ(lj.compute(ps, ns), 0.0);
  EXPECT_EQ(ps.force[0], Vec3::Zero());
}

TEST(LennardJones, SymmetricEqualsHalfListAndDoesNotDependOnThreads) {
  // 1500 particles: above the serial threshold, so that 2 and 3 threads really split the rows.
  ParticleSet ps = randomCluster(1500, 0.004, 0.006, 5);
  LennardJonesOptions o;
  o.defaults = params(12, 6, 1e-6, 2.0);
  o.zone_pairs.push_back({1, 2, params(9, 3, 3e-6, 2.5)});
  LennardJones lj(o);
  NeighborSearchOptions no;
  no.cutoff = lj.maxCutoff(ps);
  NeighborSearch ns(no);
  ns.build(ps.position);
  SymmetricNeighbors full;
  EXPECT_TRUE(full.update(ns));
  EXPECT_FALSE(full.update(ns));  // unchanged list: not rebuilt
  ParticleSet ref = ps;
  ref.clearForces();
  const double e_ref = lj.compute(ref, ns);
  std::vector<ParticleSet> out;
  std::vector<double> energy;
  for (int t : {1, 2, 3}) {
    ThreadPool pool(t);
    ParticleSet p = ps;
    p.clearForces();
    energy.push_back(lj.computeSymmetric(p, ns, full, &pool));
    out.push_back(p);
  }
  EXPECT_NEAR(energy[0], e_ref, 1e-12 * std::fabs(e_ref));
  EXPECT_GT(std::fabs(e_ref), 0.0);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    EXPECT_LT((out[0].force[i] - ref.force[i]).norm(), 1e-12 * (1 + ref.force[i].norm()));
    for (int t = 1; t < 3; ++t) EXPECT_EQ(out[t].force[i], out[0].force[i]) << i;
  }
  EXPECT_EQ(energy[1], energy[0]);
  EXPECT_EQ(energy[2], energy[0]);
}

namespace {

// Forces and energy of compute() and computeSymmetric() on `threads` threads.
struct LjResult {
  std::vector<Vec3> half, full;
  double e_half = 0.0, e_full = 0.0;
};

LjResult evaluate(const LennardJones& lj, const ParticleSet& ps, const NeighborSearch& ns,
                  int threads) {
  ThreadPool pool(threads);
  SymmetricNeighbors sym;
  sym.update(ns);
  LjResult r;
  ParticleSet a = ps, b = ps;
  r.e_half = lj.compute(a, ns, &pool);
  r.e_full = lj.computeSymmetric(b, ns, sym, &pool);
  r.half = a.force;
  r.full = b.force;
  return r;
}

// Largest |a_i - b_i| over the largest |b_i - base_i| (the forces' scale, base = forces before).
double relativeForceError(const std::vector<Vec3>& a, const std::vector<Vec3>& b,
                          const std::vector<Vec3>& base) {
  double err = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    err = std::max(err, (a[i] - b[i]).norm());
    scale = std::max(scale, (b[i] - base[i]).norm());
  }
  return scale > 0.0 ? err / scale : err;
}

std::size_t bitsDiffer(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  std::size_t differ = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    for (int c = 0; c < 3; ++c)
      if (std::memcmp(&a[i][c], &b[i][c], sizeof(double)) != 0) ++differ;
  return differ;
}

}  // namespace

TEST(LennardJones, VectorLoopMatchesThePerPairLoop) {
  // The vector loop against the per-pair loop (scalar_kernel) on random clusters: several laws
  // per zone pair (even, odd and mixed exponents; fixed and radius-based r0) or one law for every
  // zone other than the default, every cutoff mode,
  // forces already present: forces and energy within 1e-12 relative; and the vector loop's bits
  // the same on 1, 2 and 3 threads.
  const LjCutoffMode modes[] = {LjCutoffMode::kTruncate, LjCutoffMode::kShiftEnergy,
                                LjCutoffMode::kShiftForce};
  int vector_cases = 0;
  for (std::uint64_t seed : {21u, 22u}) {
    ParticleSet ps = randomCluster(2600, 0.0035, 0.0065, seed);
    for (std::size_t i = 0; i < ps.size(); ++i) {
      ps.force[i] = Vec3(1e-7 * std::sin(i), -2e-9, 3e-9 * (i % 5));
      ps.zone[i] = static_cast<std::int32_t>((i * 7 + seed) % 4);  // zone 3: outside the table
    }
    for (LjCutoffMode mode : modes) {
      for (int table : {0, 1, 2}) {
        LennardJonesOptions o;
        o.cutoff_mode = mode;
        o.defaults = params(12, 6, 1e-6, 2.0);
        if (table) {
          o.zone_pairs.push_back({0, 1, params(9, 3, 3e-6, 2.5)});
          o.zone_pairs.push_back({1, 1, params(4, 2, 2e-6, 1.6)});
          LjPairParams fixed = params(7, 5, 5e-7, 1.8);
          fixed.r0 = 0.009;
          o.zone_pairs.push_back({2, 2, fixed});
          LjPairParams scaled = params(13, 6, 1e-6, 1.9);
          scaled.r0_scale = 0.93;
          o.zone_pairs.push_back({0, 2, scaled});
        }
        if (table == 2) {  // one law for every zone of the set, other than the default law
          for (int za = 0; za < 4; ++za)
            for (int zb = za; zb < 4; ++zb)
              o.zone_pairs.push_back({za, zb, params(8, 4, 2e-6, 1.7)});
        }
        LennardJones lj(o);
        LennardJonesOptions so = o;
        so.scalar_kernel = true;
        LennardJones ref(so);
        EXPECT_FALSE(ref.vectorKernel());
        if (lj.vectorKernel()) ++vector_cases;
        NeighborSearchOptions no;
        no.cutoff = lj.maxCutoff(ps);
        no.skin = 0.001;
        NeighborSearch ns(no);
        ns.build(ps.position);
        const LjResult want = evaluate(ref, ps, ns, 1);
        EXPECT_GT(std::fabs(want.e_half), 0.0);
        const LjResult one = evaluate(lj, ps, ns, 1);
        const std::string what =
            std::string(ljCutoffModeName(mode)) + ", table " + std::to_string(table);
        EXPECT_NEAR(one.e_half, want.e_half, 1e-12 * std::fabs(want.e_half)) << what;
        EXPECT_NEAR(one.e_full, want.e_full, 1e-12 * std::fabs(want.e_full)) << what;
        EXPECT_LT(relativeForceError(one.half, want.half, ps.force), 1e-12) << what;
        EXPECT_LT(relativeForceError(one.full, want.full, ps.force), 1e-12) << what;
        for (int threads : {2, 3}) {
          const LjResult got = evaluate(lj, ps, ns, threads);
          EXPECT_EQ(got.e_half, one.e_half) << what << ", " << threads << " threads";
          EXPECT_EQ(got.e_full, one.e_full) << what << ", " << threads << " threads";
          EXPECT_EQ(bitsDiffer(got.half, one.half), 0u) << what << ", " << threads << " threads";
          EXPECT_EQ(bitsDiffer(got.full, one.full), 0u) << what << ", " << threads << " threads";
        }
      }
    }
  }
  // The vector loop is taken on a CPU with AVX-512 (else both runs were the per-pair loop).
  if (vector_cases == 0) std::cout << "[ note ] no AVX-512: the vector loop was not exercised\n";
}

TEST(LennardJones, VectorLoopPeriodicMatchesThePerPairLoop) {
  // The bench system (minimum image in the loop), thermalised so forces do not vanish.
  const double a = fccLatticeConstant(0.8442);
  ParticleSet ps;
  std::mt19937_64 rng(9);
  std::normal_distribution<double> jitter(0.0, 0.05);
  for (const auto& p : fccLattice(6, 6, 6, a))
    ps.add(p + Vec3(jitter(rng), jitter(rng), jitter(rng)) + Vec3(0.0, 6 * a * (p.x() > 3), 0.0),
           0.5 * std::pow(2.0, 1.0 / 6.0), 1.0);
  LennardJonesOptions o;
  o.defaults = params(12, 6, 1.0, 2.5 / std::pow(2.0, 1.0 / 6.0));
  o.defaults.r0 = std::pow(2.0, 1.0 / 6.0);
  o.cutoff_mode = LjCutoffMode::kTruncate;
  LennardJones lj(o);
  LennardJonesOptions so = o;
  so.scalar_kernel = true;
  LennardJones ref(so);
  NeighborSearchOptions no;
  no.cutoff = 2.5;
  no.skin = 0.3;
  no.periodic = true;
  no.box.extend(Vec3::Zero());
  no.box.extend(Vec3::Constant(6 * a));
  NeighborSearch ns(no);
  ns.build(ps.position);
  const LjResult want = evaluate(ref, ps, ns, 1);
  ParticleSet brute = ps;
  const double e_brute = lj.computeBruteForce(brute, true, no.box);
  EXPECT_NEAR(want.e_half, e_brute, 1e-12 * std::fabs(e_brute));
  const LjResult one = evaluate(lj, ps, ns, 1);
  EXPECT_NEAR(one.e_half, want.e_half, 1e-12 * std::fabs(want.e_half));
  EXPECT_NEAR(one.e_full, want.e_full, 1e-12 * std::fabs(want.e_full));
  EXPECT_LT(relativeForceError(one.half, want.half, ps.force), 1e-12);
  EXPECT_LT(relativeForceError(one.full, want.full, ps.force), 1e-12);
  const LjResult two = evaluate(lj, ps, ns, 2);
  EXPECT_EQ(two.e_half, one.e_half);
  EXPECT_EQ(two.e_full, one.e_full);
  EXPECT_EQ(bitsDiffer(two.half, one.half), 0u);
  EXPECT_EQ(bitsDiffer(two.full, one.full), 0u);
}

TEST(LennardJones, NonIntegerExponentsOrAFilterTakeThePerPairLoop) {
  LennardJonesOptions o;
  o.defaults = params(12.5, 6, 1e-6, 2.0);
  EXPECT_FALSE(LennardJones(o).vectorKernel());
  o.defaults = params(12, 6, 1e-6, 2.0);
  o.zone_pairs.push_back({0, 1, params(9, 3.5, 1e-6, 2.0)});
  EXPECT_FALSE(LennardJones(o).vectorKernel());
  o.zone_pairs.clear();
  o.filter = [](const ParticleSet&, Index, Index) { return true; };
  EXPECT_FALSE(LennardJones(o).vectorKernel());
}
