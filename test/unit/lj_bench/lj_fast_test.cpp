// The fast 12-6 LJ path (bench lj): energies against an independent O(N^2) sum and LAMMPS,
// agreement with the general engine, determinism, conservation, bad input.
#include "particle_organ_model/lj_bench/lj_fast.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/engine/integrators.hpp"
#include "particle_organ_model/core/engine/lennard_jones.hpp"
#include "particle_organ_model/core/engine/neighbor_search.hpp"
#include "particle_organ_model/lj_bench/lattice.hpp"

using namespace particle_organ_model::core;

namespace {

struct Bench {
  std::vector<Vec3> pos, vel;
  FastLjOptions o;
  explicit Bench(int cells, std::uint64_t seed = 87287) {
    const double a = fccLatticeConstant(0.8442);
    pos = fccLattice(cells, cells, cells, a);
    vel = thermalVelocities(std::vector<double>(pos.size(), 1.0), 1.44, seed);
    o.box = Vec3::Constant(cells * a);
  }
};

// Independent reference: every pair, minimum image, 4 (r^-12 - r^-6) for r < 2.5 (no list, no
// cells, no ghosts, no sorting, plain std::pow).
double bruteForceEnergy(const std::vector<Vec3>& p, double box) {
  double e = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      Vec3 d = p[j] - p[i];
      for (int k = 0; k < 3; ++k) d[k] -= box * std::round(d[k] / box);
      const double r = d.norm();
      if (r < 2.5) e += 4.0 * (std::pow(r, -12) - std::pow(r, -6));
    }
  }
  return e;
}

bool sameBits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

}  // namespace

TEST(FastLj, StepZeroEnergyEqualsBruteForceForBox5) {
  Bench b(5);
  FastLjSystem sys(b.o, b.pos, b.vel);
  ASSERT_EQ(sys.size(), 500u);
  const double ref = bruteForceEnergy(b.pos, b.o.box.x());
  EXPECT_NEAR(sys.potentialEnergy(), ref, 1e-10 * std::fabs(ref));
  EXPECT_NEAR(sys.temperature(), 1.44, 1e-12);
  EXPECT_LT(sys.totalMomentum().norm(), 1e-12);
}

TEST(FastLj, StepZeroEnergyOfBox20EqualsLammps) {
  Bench b(20);
  FastLjSystem sys(b.o, b.pos, b.vel);
  EXPECT_NEAR(sys.potentialEnergy() / sys.size(), -6.7733681, 1e-6);
  // LAMMPS step-0 total energy per atom: -4.6134356 (same T0, any random velocities).
  EXPECT_NEAR((sys.potentialEnergy() + sys.kineticEnergy()) / sys.size(), -4.6134356, 1e-6);
}

TEST(FastLj, ForcesEqualBruteForceAfterMotion) {
  Bench b(4);
  FastLjSystem sys(b.o, b.pos, b.vel);
  sys.run(40);  // atoms moved, lists rebuilt, some atoms crossed the box faces
  const auto p = sys.positions();
  const auto f = sys.forces();
  const double box = b.o.box.x();
  for (std::size_t i = 0; i < p.size(); i += 17) {
    Vec3 ref = Vec3::Zero();
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (j == i) continue;
      Vec3 d = p[i] - p[j];
      for (int k = 0; k < 3; ++k) d[k] -= box * std::round(d[k] / box);
      const double r2 = d.squaredNorm();
      if (r2 < 6.25) ref += 24.0 * (2.0 * std::pow(r2, -6) - std::pow(r2, -3)) / r2 * d;
    }
    EXPECT_LT((f[i] - ref).norm(), 1e-10 * (1.0 + ref.norm())) << i;
  }
  EXPECT_NEAR(sys.potentialEnergy(), bruteForceEnergy(p, box),
              1e-9 * std::fabs(sys.potentialEnergy()));
}

TEST(FastLj, AgreesWithTheGeneralEngine) {
  Bench b(4);
  FastLjSystem fast(b.o, b.pos, b.vel);
  ParticleSet ps;
  const double r0 = std::pow(2.0, 1.0 / 6.0);
  for (const auto& p : b.pos) ps.add(p, 0.5 * r0, 1.0);
  ps.velocity = b.vel;
  LennardJonesOptions lo;
  lo.defaults.r0 = r0;
  lo.defaults.cutoff_factor = 2.5 / r0;
  lo.cutoff_mode = LjCutoffMode::kTruncate;
  LennardJones lj(lo);
  NeighborSearchOptions no;
  no.cutoff = 2.5;
  no.skin = 0.3;
  no.periodic = true;
  no.box.extend(Vec3::Zero());
  no.box.extend(b.o.box);
  NeighborSearch ns(no);
  IntegratorOptions io;
  io.dt = 0.005;
  Integrator integ(io);
  StepResult r;
  for (int k = 0; k < 50; ++k) {
    r = integ.step(ps, [&](ParticleSet& q, double) {
      ns.update(q.position);
      return lj.compute(q, ns);
    });
  }
  fast.run(50);
  EXPECT_NEAR(fast.potentialEnergy(), r.potential_energy, 1e-8 * std::fabs(r.potential_energy));
  const auto p = fast.positions();
  const double box = b.o.box.x();
  for (std::size_t i = 0; i < p.size(); ++i) {
    Vec3 d = p[i] - ps.position[i];
    for (int k = 0; k < 3; ++k) d[k] -= box * std::round(d[k] / box);  // fast wraps, general not
    EXPECT_LT(d.norm(), 1e-8) << i;
  }
}

TEST(FastLj, BitwiseDeterministicAndIndependentOfThreadCount) {
  Bench b(5);
  std::vector<Vec3> ref;
  for (int threads : {1, 2, 3, 1}) {
    b.o.threads = threads;
    FastLjSystem sys(b.o, b.pos, b.vel);
    sys.run(120);
    const auto p = sys.positions();
    if (ref.empty()) {
      ref = p;
    } else {
      EXPECT_TRUE(sameBits(ref, p)) << threads << " threads";
    }
  }
}

TEST(FastLj, PortableKernelsAgree) {
  Bench b(5);
  FastLjSystem best(b.o, b.pos, b.vel);
  b.o.portable_kernels = true;
  FastLjSystem portable(b.o, b.pos, b.vel);
  EXPECT_STREQ(portable.kernels(), "portable");
  EXPECT_NEAR(best.potentialEnergy(), portable.potentialEnergy(),
              1e-12 * std::fabs(best.potentialEnergy()));
  best.run(20);
  portable.run(20);
  const auto p = best.positions(), q = portable.positions();
  for (std::size_t i = 0; i < p.size(); ++i) EXPECT_LT((p[i] - q[i]).norm(), 1e-10);
  EXPECT_EQ(best.rebuilds(), portable.rebuilds());
  EXPECT_EQ(best.neighborsPerAtom(), portable.neighborsPerAtom());
}

TEST(FastLj, ConservesMomentumAndEnergy) {
  Bench b(4);
  FastLjSystem sys(b.o, b.pos, b.vel);
  const double e0 = sys.potentialEnergy() + sys.kineticEnergy();
  sys.run(2000);
  EXPECT_LT(sys.totalMomentum().norm(), 1e-10);
  // Plain truncation makes the energy jump a little when pairs cross r_c (as in LAMMPS lj/cut).
  EXPECT_LT(std::fabs(sys.potentialEnergy() + sys.kineticEnergy() - e0) / std::fabs(e0), 5e-3);
  EXPECT_GT(sys.rebuilds(), 10u);
  EXPECT_LT(sys.rebuilds(), 2000u);
}

TEST(FastLj, RejectsBadInput) {
  Bench b(4);
  FastLjOptions o = b.o;
  o.box.x() = 5.0;  // < 2 (cutoff + skin)
  EXPECT_THROW(FastLjSystem(o, b.pos, b.vel), InvalidArgument);
  o = b.o;
  o.threads = 0;
  EXPECT_THROW(FastLjSystem(o, b.pos, b.vel), InvalidArgument);
  o = b.o;
  o.dt = NAN;
  EXPECT_THROW(FastLjSystem(o, b.pos, b.vel), InvalidArgument);
  auto pos = b.pos;
  pos[3].y() = INFINITY;
  EXPECT_THROW(FastLjSystem(b.o, pos, b.vel), InvalidArgument);
  EXPECT_THROW(FastLjSystem(b.o, b.pos, std::vector<Vec3>(3)), InvalidArgument);
}

TEST(FastLj, OverlappingAtomsBlowUpIsReported) {
  Bench b(4);
  auto pos = b.pos;
  pos[1] = pos[0] + Vec3(1e-3, 0, 0);  // enormous repulsion
  FastLjSystem sys(b.o, pos, b.vel);
  EXPECT_THROW(sys.run(20), NumericalError);
}
