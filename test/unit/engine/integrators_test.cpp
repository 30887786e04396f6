// Integrators: closed forms (explicit Euler energy growth), energy drift of velocity Verlet,
// momentum conservation, rest, fixed particles, refusal and rollback, determinism, dt bounds.
#include "particle_organ_model/core/engine/integrators.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/parallel.hpp"
#include "particle_organ_model/core/engine/external_forces.hpp"
#include "particle_organ_model/core/engine/lennard_jones.hpp"
#include "particle_organ_model/core/engine/particle_ops.hpp"
#include "particle_organ_model/core/engine/spring.hpp"
#include "particle_organ_model/lj_bench/lattice.hpp"

using namespace particle_organ_model::core;

namespace {

// One particle on a spring to a fixed anchor at the origin: w^2 = ks / m.
struct Oscillator {
  ParticleSet ps;
  SpringNetwork springs;
  Oscillator(double m, double ks, double x0) {
    ps.add(Vec3(0, 0, 0), 0.01, 1.0, 0, 0, 0, kFlagFixed);
    ps.add(Vec3(1.0 + x0, 0, 0), 0.01, m);
    springs.add(0, 1, 1.0, ks, 0.0);
  }
  ForceFunction forces() {
    return [this](ParticleSet& p, double) { return springs.compute(p); };
  }
  double energy() {
    return kineticEnergy(ps) +
           0.5 * springs.springs()[0].ks * std::pow(ps.position[1].x() - 1.0, 2);
  }
};

ParticleSet ljCrystal(int cells, double temperature, std::uint64_t seed, Aabb* box) {
  const double a = fccLatticeConstant(0.8442);
  ParticleSet ps;
  for (const auto& p : fccLattice(cells, cells, cells, a))
    ps.add(p, 0.5 * std::pow(2.0, 1.0 / 6.0), 1.0);
  ps.velocity = thermalVelocities(ps.mass, temperature, seed);
  box->extend(Vec3::Zero());
  box->extend(Vec3::Constant(cells * a));
  return ps;
}

struct LjSystem {
  LennardJones lj;
  NeighborSearch ns;
  LjSystem(const Aabb& box, LjCutoffMode mode) : lj(makeLj(mode)), ns(makeNs(box)) {}
  static LennardJonesOptions makeLj(LjCutoffMode mode) {
    LennardJonesOptions o;
    o.defaults.cutoff_factor = 2.0;  // r_c = 2 r0 = 2.245 sigma
    o.cutoff_mode = mode;
    return o;
  }
  static NeighborSearchOptions makeNs(const Aabb& box) {
    NeighborSearchOptions o;
    o.cutoff = 2.0 * std::pow(2.0, 1.0 / 6.0);
    o.skin = 0.2;
    o.periodic = true;
    o.box = box;
    return o;
  }
  ForceFunction forces() {
    return [this](ParticleSet& p, double) {
      ns.update(p.position);
      return lj.compute(p, ns);
    };
  }
};

bool bitwiseEqual(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

IntegratorOptions opts(const std::string& method, double dt) {
  IntegratorOptions o;
  o.method = method;
  o.dt = dt;
  return o;
}

}  // namespace

TEST(Integrator, NamesRoundTripAndUnknownNameIsRejected) {
  for (const char* n : {"explicit_euler", "semi_implicit_euler", "velocity_verlet", "rk4"}) {
    EXPECT_STREQ(integratorName(integratorFromName(n)), n);
  }
  EXPECT_THROW(integratorFromName("leapfrog"), InvalidArgument);
  EXPECT_THROW(Integrator(opts("rk4", 0.0)), InvalidArgument);
  EXPECT_THROW(Integrator(opts("rk4", NAN)), InvalidArgument);
}

TEST(Integrator, ExplicitEulerEnergyGrowsByOnePlusW2Dt2PerStep) {
  const double m = 0.2, ks = 50.0, dt = 0.004;
  const double w2 = ks / m;
  Oscillator osc(m, ks, 0.1);
  IntegratorOptions o = opts("explicit_euler", dt);
  Integrator integ(o);
  double e = osc.energy();
  for (int k = 0; k < 500; ++k) {
    ASSERT_TRUE(integ.step(osc.ps, osc.forces()).ok());
    const double expected = (1.0 + w2 * dt * dt) * e;
    e = osc.energy();
    EXPECT_NEAR(e, expected, 1e-10 * expected);
  }
}

TEST(Integrator, SymplecticAndRk4KeepOscillatorEnergy) {
  // Semi-implicit Euler's energy oscillates by O(w dt) = 6e-2, velocity Verlet's by
  // O((w dt)^2) = 4e-3, RK4 dissipates O((w dt)^6) per step.
  for (auto [method, tol] : {std::pair<const char*, double>{"semi_implicit_euler", 0.05},
                             {"velocity_verlet", 2e-3},
                             {"rk4", 1e-5}}) {
    Oscillator osc(0.2, 50.0, 0.1);
    Integrator integ(opts(method, 0.004));
    const double e0 = osc.energy();
    double worst = 0.0;
    for (int k = 0; k < 5000; ++k) {
      ASSERT_TRUE(integ.step(osc.ps, osc.forces()).ok());
      worst = std::max(worst, std::fabs(osc.energy() - e0) / e0);
    }
    EXPECT_LT(worst, tol) << method;
  }
}

TEST(Integrator, Rk4MatchesClosedFormTrajectory) {
  const double m = 0.2, ks = 50.0, dt = 0.004, x0 = 0.1, w = std::sqrt(ks / m);
  Oscillator osc(m, ks, x0);
  Integrator integ(opts("rk4", dt));
  for (int k = 0; k < 1000; ++k) integ.step(osc.ps, osc.forces());
  // Phase error O((w dt)^5) per step: ~1e-6 here (a 2nd-order scheme would be off by ~1e-3).
  EXPECT_NEAR(osc.ps.position[1].x() - 1.0, x0 * std::cos(w * 1000 * dt), 3e-6);
}

TEST(Integrator, VelocityVerletEnergyDriftBoundedOverTenThousandSteps) {
  Aabb box;
  ParticleSet ps = ljCrystal(3, 1.0, 42, &box);  // 108 atoms, reduced units
  LjSystem sys(box, LjCutoffMode::kShiftForce);
  Integrator integ(opts("velocity_verlet", 0.002));
  auto forces = sys.forces();
  StepResult r = integ.step(ps, forces);
  const double e0 = r.kinetic_energy + r.potential_energy;
  double worst = 0.0;
  for (int k = 0; k < 10000; ++k) {
    r = integ.step(ps, forces);
    ASSERT_TRUE(r.ok()) << r.message;
    worst = std::max(worst, std::fabs(r.kinetic_energy + r.potential_energy - e0));
  }
  EXPECT_LT(worst / std::fabs(e0), 1e-3);
}

TEST(Integrator, InternalForcesConserveMomentum) {
  Aabb box;
  ParticleSet ps = ljCrystal(3, 2.0, 7, &box);
  // Add some springs as well, between arbitrary pairs.
  SpringNetwork springs;
  for (Index i = 0; i + 5 < static_cast<Index>(ps.size()); i += 5) {
    springs.add(i, i + 5, (ps.position[i + 5] - ps.position[i]).norm(), 10.0, 0.5);
  }
  LjSystem sys(box, LjCutoffMode::kShiftForce);
  for (const char* method : {"explicit_euler", "semi_implicit_euler", "velocity_verlet", "rk4"}) {
    ParticleSet p = ps;
    Integrator integ(opts(method, 0.001));
    ForceFunction f = [&](ParticleSet& q, double) {
      sys.ns.update(q.position);
      return sys.lj.compute(q, sys.ns) + springs.compute(q);
    };
    const Vec3 p0 = totalMomentum(p);
    EXPECT_LT(p0.norm(), 1e-12);
    for (int k = 0; k < 200; ++k) ASSERT_TRUE(integ.step(p, f).ok());
    EXPECT_LT((totalMomentum(p) - p0).norm(), 1e-11) << method;
  }
}

TEST(Integrator, BodyAtRestStaysAtRest) {
  // A relaxed LJ crystal (perfect lattice, no velocity) under every integrator: nothing moves.
  Aabb box;
  ParticleSet ps = ljCrystal(3, 0.0, 1, &box);
  for (auto& v : ps.velocity) v.setZero();
  LjSystem sys(box, LjCutoffMode::kShiftForce);
  for (const char* method : {"explicit_euler", "semi_implicit_euler", "velocity_verlet", "rk4"}) {
    ParticleSet p = ps;
    Integrator integ(opts(method, 0.005));
    for (int k = 0; k < 100; ++k) ASSERT_TRUE(integ.step(p, sys.forces()).ok());
    double dmax = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i)
      dmax = std::max(dmax, (p.position[i] - ps.position[i]).norm());
    EXPECT_LT(dmax, 1e-12) << method;
    EXPECT_LT(maxSpeed(p), 1e-12) << method;
  }
}

TEST(Integrator, FixedParticlesDoNotMove) {
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.01, 1.0, 0, 0, 0, kFlagFixed);
  ps.add(Vec3(0, 0, 1), 0.01, 1.0);
  for (const char* method : {"explicit_euler", "semi_implicit_euler", "velocity_verlet", "rk4"}) {
    ParticleSet p = ps;
    Integrator integ(opts(method, 0.01));
    ForceFunction g = [](ParticleSet& q, double) { return applyGravity(q, Vec3(0, 0, -9.81)); };
    for (int k = 0; k < 10; ++k) integ.step(p, g);
    EXPECT_EQ(p.position[0], Vec3(0, 0, 0)) << method;
    EXPECT_LT(p.position[1].z(), 1.0) << method;
  }
}

TEST(Integrator, FreeFallMatchesClosedForm) {
  // Constant acceleration: velocity Verlet and RK4 are exact (up to round-off).
  for (const char* method : {"velocity_verlet", "rk4"}) {
    ParticleSet p;
    p.add(Vec3(0, 0, 10), 0.01, 2.0);
    p.velocity[0] = Vec3(1, 0, 0);
    Integrator integ(opts(method, 0.01));
    ForceFunction g = [](ParticleSet& q, double) { return applyGravity(q, Vec3(0, 0, -9.81)); };
    for (int k = 0; k < 100; ++k) integ.step(p, g);
    EXPECT_NEAR(p.position[0].z(), 10 - 0.5 * 9.81 * 1.0, 1e-9) << method;
    EXPECT_NEAR(p.position[0].x(), 1.0, 1e-12) << method;
    EXPECT_NEAR(integ.time(), 1.0, 1e-12);
  }
}

TEST(Integrator, NanStepIsRefusedAndStateUnchanged) {
  Aabb box;
  ParticleSet ps = ljCrystal(2, 1.0, 3, &box);
  bool poison = false;
  ForceFunction f = [&](ParticleSet& q, double) {
    for (auto& v : q.force) v = Vec3(1, 0, 0);
    if (poison) q.force[5].x() = NAN;
    return 0.0;
  };
  for (const char* method : {"explicit_euler", "semi_implicit_euler", "velocity_verlet", "rk4"}) {
    poison = false;
    ParticleSet p = ps;
    Integrator integ(opts(method, 0.01));
    ASSERT_TRUE(integ.step(p, f).ok());
    poison = true;
    const ParticleSet before = p;
    const StepResult r = integ.step(p, f);
    EXPECT_FALSE(r.ok()) << method;
    EXPECT_EQ(r.status, StepStatus::kNonFinite);
    EXPECT_NE(r.message.find("particle 5"), std::string::npos) << r.message;
    EXPECT_TRUE(bitwiseEqual(p.position, before.position)) << method;
    EXPECT_TRUE(bitwiseEqual(p.velocity, before.velocity)) << method;
    EXPECT_TRUE(bitwiseEqual(p.force, before.force)) << method;
    EXPECT_EQ(integ.refusedSteps(), 1u);
    EXPECT_NEAR(integ.time(), 0.01, 1e-15);
    EXPECT_THROW(integ.stepOrThrow(p, f), NumericalError);
    EXPECT_TRUE(bitwiseEqual(p.position, before.position)) << method;
  }
}

TEST(Integrator, EnergyBlowUpAndSpeedLimitAreRefused) {
  // dt far beyond 2 / w: the explicit schemes blow up within one or two steps.
  Oscillator osc(0.01, 1e4, 0.1);  // w = 1000 rad/s
  IntegratorOptions o = opts("semi_implicit_euler", 0.05);
  Integrator integ(o);
  const ParticleSet before = osc.ps;
  StepResult r = integ.step(osc.ps, osc.forces());
  EXPECT_EQ(r.status, StepStatus::kEnergyBlowUp) << r.message;
  EXPECT_TRUE(bitwiseEqual(osc.ps.position, before.position));
  Oscillator osc2(0.01, 1e4, 0.1);
  o.dt = 1e-4;
  o.max_speed = 1.0;  // max speed of this oscillator is w x0 = 100 m/s
  Integrator integ2(o);
  bool refused = false;
  for (int k = 0; k < 100 && !refused; ++k) {
    r = integ2.step(osc2.ps, osc2.forces());
    refused = r.status == StepStatus::kSpeedLimit;
  }
  EXPECT_TRUE(refused);
}

TEST(Integrator, ThrowingForceRestoresState) {
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.01, 1.0);
  ps.velocity[0] = Vec3(1, 2, 3);
  Integrator integ(opts("rk4", 0.1));
  int calls = 0;
  ForceFunction f = [&](ParticleSet&, double) -> double {
    if (++calls == 3) throw InvalidArgument("boom");
    return 0.0;
  };
  const ParticleSet before = ps;
  EXPECT_THROW(integ.step(ps, f), InvalidArgument);
  EXPECT_TRUE(bitwiseEqual(ps.position, before.position));
  EXPECT_TRUE(bitwiseEqual(ps.velocity, before.velocity));
}

TEST(Integrator, TwoRunsAreBitwiseEqual) {
  Aabb box;
  const ParticleSet ps0 = ljCrystal(3, 1.5, 99, &box);
  for (int threads : {1, 2}) {
    std::vector<Vec3> first;
    for (int run = 0; run < 2; ++run) {
      ParticleSet p = ps0;
      LjSystem sys(box, LjCutoffMode::kShiftForce);
      ThreadPool pool(threads);
      Integrator integ(opts("velocity_verlet", 0.005));
      ForceFunction f = [&](ParticleSet& q, double) {
        sys.ns.update(q.position);
        return sys.lj.compute(q, sys.ns, &pool);
      };
      for (int k = 0; k < 300; ++k) ASSERT_TRUE(integ.step(p, f).ok());
      if (run == 0) {
        first = p.position;
      } else {
        EXPECT_TRUE(bitwiseEqual(first, p.position)) << threads << " threads";
      }
    }
  }
}

TEST(Integrator, WithoutEndForcesEachStepEvaluatesOnceAndMovesTheSame) {
  // A caller that invalidates the forces every step: the end evaluation is never reused, so
  // dropping it leaves the trajectory bitwise the same and halves the evaluations.
  for (const char* method : {"explicit_euler", "semi_implicit_euler", "rk4"}) {
    Oscillator with(0.01, 1e2, 0.1), without(0.01, 1e2, 0.1);
    IntegratorOptions o = opts(method, 1e-3);
    o.max_energy_growth = std::numeric_limits<double>::infinity();
    Integrator a(o);
    o.end_forces = false;
    Integrator b(o);
    const int per_step = std::string(method) == "rk4" ? 4 : 1;
    for (int k = 0; k < 200; ++k) {
      a.invalidateForces();
      b.invalidateForces();
      const StepResult ra = a.step(with.ps, with.forces());
      const StepResult rb = b.step(without.ps, without.forces());
      ASSERT_TRUE(ra.ok() && rb.ok()) << method;
      EXPECT_EQ(ra.force_evaluations, per_step + 1) << method;
      EXPECT_EQ(rb.force_evaluations, per_step) << method;
      EXPECT_TRUE(std::isnan(rb.potential_energy)) << method << ": not evaluated, so NaN";
      EXPECT_TRUE(std::isnan(rb.kinetic_energy)) << method;
    }
    EXPECT_TRUE(bitwiseEqual(with.ps.position, without.ps.position)) << method;
    EXPECT_TRUE(bitwiseEqual(with.ps.velocity, without.ps.velocity)) << method;
  }
}

TEST(Integrator, WithoutEndForcesTheSpeedLimitStillRefusesAndRestores) {
  Oscillator osc(0.01, 1e4, 0.1);  // w = 1000 rad/s, speeds up to w x0 = 100 m/s
  IntegratorOptions o = opts("semi_implicit_euler", 1e-4);
  o.max_energy_growth = std::numeric_limits<double>::infinity();
  o.max_speed = 1.0;
  o.end_forces = false;
  Integrator integ(o);
  ParticleSet before = osc.ps;
  StepResult r;
  for (int k = 0; k < 100; ++k) {
    before = osc.ps;
    r = integ.step(osc.ps, osc.forces());
    if (!r.ok()) break;
  }
  ASSERT_EQ(r.status, StepStatus::kSpeedLimit) << r.message;
  EXPECT_TRUE(bitwiseEqual(osc.ps.position, before.position));
  EXPECT_TRUE(bitwiseEqual(osc.ps.velocity, before.velocity));
  EXPECT_TRUE(std::isfinite(r.potential_energy)) << "a refused step reports its start's energy";
}

TEST(Integrator, EndForcesAreRequiredByVelocityVerletAndTheEnergyCheck) {
  IntegratorOptions o = opts("velocity_verlet", 1e-3);
  o.max_energy_growth = std::numeric_limits<double>::infinity();
  o.end_forces = false;
  try {
    Integrator integ(o);
    ADD_FAILURE() << "velocity_verlet without end forces was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "integrator: velocity_verlet needs the forces at the end of a step");
  }
  o.method = "semi_implicit_euler";
  o.max_energy_growth = 1.0;
  try {
    Integrator integ(o);
    ADD_FAILURE() << "the energy check without end forces was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(),
                 "integrator: the energy check (max_energy_growth) needs the forces at the end "
                 "of a step");
  }
}

TEST(Integrator, PooledEulerStepsHaveTheSerialBits) {
  // 3 000 particles (above the pooled loops' threshold) on random springs, some fixed: the
  // update, the copies and the checks on 2 and 3 threads leave the serial bits; the first
  // non-finite particle is named whatever the chunking.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  ParticleSet ps0;
  for (int i = 0; i < 3000; ++i)
    ps0.add(0.1 * Vec3(u(rng), u(rng), u(rng)), 0.002, 1e-3, 0, 0, 0,
            static_cast<std::uint8_t>(i % 97 == 0 ? kFlagFixed : 0));
  SpringNetwork net;
  std::uniform_int_distribution<int> pick(0, 2999);
  for (int k = 0; k < 9000; ++k) {
    const int i = pick(rng), j = pick(rng);
    if (i != j) net.add(i, j, 0.05, 5.0, 0.0);
  }
  ForceFunction f = [&](ParticleSet& p, double) { return net.compute(p); };
  for (const char* method : {"explicit_euler", "semi_implicit_euler"}) {
    for (bool end : {true, false}) {
      IntegratorOptions o = opts(method, 1e-4);
      o.max_energy_growth = std::numeric_limits<double>::infinity();
      o.end_forces = end;
      Integrator serial(o);
      ParticleSet a = ps0;
      for (int k = 0; k < 20; ++k) ASSERT_TRUE(serial.step(a, f).ok());
      for (int threads : {2, 3}) {
        ThreadPool pool(threads);
        Integrator pooled(o);
        ParticleSet b = ps0;
        for (int k = 0; k < 20; ++k) ASSERT_TRUE(pooled.step(b, f, &pool).ok());
        EXPECT_TRUE(bitwiseEqual(a.position, b.position)) << method << " " << threads;
        EXPECT_TRUE(bitwiseEqual(a.velocity, b.velocity)) << method << " " << threads;
      }
    }
  }
  ThreadPool pool(2);
  Integrator integ(opts("semi_implicit_euler", 1e-4));
  ParticleSet p = ps0;
  ForceFunction bad = [&](ParticleSet& q, double) {
    q.force[2500] = Vec3(NAN, 0, 0);  // in the second thread's chunk
    q.force[2900] = Vec3(0, NAN, 0);
    return 0.0;
  };
  const StepResult r = integ.step(p, bad, &pool);
  EXPECT_EQ(r.status, StepStatus::kNonFinite);
  EXPECT_NE(r.message.find("of particle 2500 is not finite"), std::string::npos) << r.message;
  EXPECT_TRUE(bitwiseEqual(p.position, ps0.position));
}

TEST(StableTimeStep, SpringAndLjBounds) {
  // One mass on a spring to a fixed anchor: exactly 2 sqrt(m / ks).
  Oscillator osc(0.3, 12.0, 0.0);
  std::vector<double> diag, off;
  osc.springs.addStiffness(osc.ps, &diag, &off);
  EXPECT_NEAR(stableTimeStep(osc.ps, diag, off), 2.0 * std::sqrt(0.3 / 12.0), 1e-15);
  // Two free equal masses: 2 sqrt(m / (2 ks)) (reduced mass m / 2).
  ParticleSet two;
  two.add(Vec3(0, 0, 0), 0.01, 0.3);
  two.add(Vec3(1, 0, 0), 0.01, 0.3);
  SpringNetwork s;
  s.add(0, 1, 1.0, 12.0, 0.0);
  diag.clear();
  off.clear();
  s.addStiffness(two, &diag, &off);
  const double limit = stableTimeStep(two, diag, off);
  EXPECT_NEAR(limit, 2.0 * std::sqrt(0.15 / 12.0), 1e-15);
  EXPECT_NO_THROW(checkTimeStep(0.9 * limit, limit, "springs"));
  EXPECT_THROW(checkTimeStep(1.1 * limit, limit, "springs"), InvalidArgument);
  // The bound is sharp: just above it semi-implicit Euler is unstable, just below it is not.
  for (double factor : {0.98, 1.02}) {
    ParticleSet p = two;
    p.position[1].x() = 1.1;
    IntegratorOptions o = opts("semi_implicit_euler", factor * limit);
    o.max_energy_growth = std::numeric_limits<double>::infinity();
    Integrator integ(o);
    for (int k = 0; k < 2000; ++k)
      integ.step(p, [&](ParticleSet& q, double) { return s.compute(q); });
    const double stretch = std::fabs((p.position[1] - p.position[0]).norm() - 1.0);
    if (factor < 1) {
      EXPECT_LT(stretch, 1.0);
    } else {
      EXPECT_GT(stretch, 1.0);
    }
  }
  // Blocks: a free particle held by springs along +-x, +-y, +-z to six fixed anchors. The true
  // w^2 is 2 ks / m (K = 2 ks I); the scalar bound says 6 ks / m, the block bound is exact.
  {
    ParticleSet star;
    star.add(Vec3::Zero(), 0.01, 0.3);
    SpringNetwork net;
    for (int a = 0; a < 3; ++a) {
      for (double sgn : {-1.0, 1.0}) {
        Vec3 q = Vec3::Zero();
        q[a] = sgn;
        const Index k = star.add(q, 0.01, 1.0, 0, 0, 0, kFlagFixed);
        net.add(0, k, 1.0, 12.0, 0.0);
      }
    }
    std::vector<double> d1, o1;
    net.addStiffness(star, &d1, &o1);
    EXPECT_NEAR(stableTimeStep(star, d1, o1), 2.0 * std::sqrt(0.3 / (6 * 12.0)), 1e-15);
    std::vector<Mat3> d3;
    std::vector<double> o3;
    net.addBlockStiffness(star, &d3, &o3);
    EXPECT_NEAR(stableTimeStepBlocks(star, d3, o3), 2.0 * std::sqrt(0.3 / (2 * 12.0)), 1e-14);
    // Two free masses on one spring: the same as the scalar bound (offdiag counts ||K_ij|| = ks).
    std::vector<Mat3> t3;
    std::vector<double> to3;
    s.addBlockStiffness(two, &t3, &to3);
    EXPECT_NEAR(stableTimeStepBlocks(two, t3, to3), limit, 1e-15);
  }
  // LJ pair at r0: k = e m n / r0^2.
  ParticleSet lj2;
  lj2.add(Vec3(0, 0, 0), 0.5, 1.0);
  lj2.add(Vec3(1, 0, 0), 0.5, 1.0);
  LennardJones lj{LennardJonesOptions()};
  NeighborSearchOptions no;
  no.cutoff = lj.maxCutoff(lj2);
  NeighborSearch ns(no);
  ns.build(lj2.position);
  diag.clear();
  off.clear();
  lj.addStiffness(lj2, ns, &diag, &off);
  EXPECT_NEAR(diag[0], 72.0, 1e-9);
  EXPECT_NEAR(stableTimeStep(lj2, diag, off), 2.0 * std::sqrt(0.5 / 72.0), 1e-12);
}

// Power iteration against closed forms: a chain of N equal masses m joined by springs ks along x,
// its two ends fixed, has w_k^2 = (4 ks / m) sin^2(k pi / (2 (N + 1))), k = 1..N; a rank-one
// stiffness c g g^T has the single mode w^2 = c sum |g_i|^2 / m_i.
TEST(LargestModeSquared, ChainAndRankOneClosedForms) {
  const int n = 10;
  const double m = 0.2, ks = 5.0;
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.01, m);
  for (int i = 1; i <= n; ++i) ps.add(Vec3(i, 0, 0), 0.01, m);
  ps.add(Vec3(n + 1, 0, 0), 0.01, m);
  ps.flags[0] |= kFlagFixed;
  ps.flags[n + 1] |= kFlagFixed;
  const StiffnessProduct chain = [&](const std::vector<Vec3>& u, std::vector<Vec3>* y) {
    for (int i = 0; i <= n; ++i) {
      const double f = ks * (u[i].x() - u[i + 1].x());
      (*y)[i].x() += f;
      (*y)[i + 1].x() -= f;
    }
  };
  const double exact = 4.0 * ks / m * std::pow(std::sin(n * M_PI / (2.0 * (n + 1))), 2);
  const double estimate = largestModeSquared(ps, chain, 400);
  EXPECT_LE(estimate, exact * (1.0 + 1e-12));
  EXPECT_NEAR(estimate, exact, 1e-3 * exact);
  // Fewer iterations approach it from below.
  EXPECT_LE(largestModeSquared(ps, chain, 5), estimate * (1.0 + 1e-12));

  ParticleSet free_set;
  std::vector<Vec3> g;
  double sum = 0.0;
  for (int i = 0; i < 7; ++i) {
    const double mi = 0.1 + 0.05 * i;
    free_set.add(Vec3(i, 0, 0), 0.01, mi);
    g.emplace_back(0.3 * i - 1.0, 0.5, 0.1 * i);
    sum += g.back().squaredNorm() / mi;
  }
  const double c = 3.0;
  const StiffnessProduct rank_one = [&](const std::vector<Vec3>& u, std::vector<Vec3>* y) {
    double gu = 0.0;
    for (std::size_t i = 0; i < u.size(); ++i) gu += g[i].dot(u[i]);
    for (std::size_t i = 0; i < u.size(); ++i) (*y)[i] += c * gu * g[i];
  };
  EXPECT_NEAR(largestModeSquared(free_set, rank_one, 3), c * sum, 1e-12 * c * sum);
  // Nothing stiff: 0.
  const StiffnessProduct none = [](const std::vector<Vec3>&, std::vector<Vec3>*) {};
  EXPECT_EQ(largestModeSquared(free_set, none), 0.0);
}
