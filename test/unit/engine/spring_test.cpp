// Damped springs: f = -grad E, damping along the axis, fracture exactly past the threshold.
#include "particle_organ_model/core/engine/spring.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/parallel.hpp"
#include "particle_organ_model/core/engine/particle_ops.hpp"

using namespace particle_organ_model::core;

TEST(Spring, StretchedSpringPullsTogetherWithHookesLaw) {
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.01, 1.0);
  ps.add(Vec3(0.3, 0.4, 0), 0.01, 1.0);  // r = 0.5
  SpringNetwork s;
  s.add(0, 1, 0.4, 20.0, 0.0);
  const double e = s.compute(ps);
  EXPECT_NEAR(e, 0.5 * 20.0 * 0.01, 1e-15);
  const Vec3 u(0.6, 0.8, 0);
  EXPECT_LT((ps.force[0] - 20.0 * 0.1 * u).norm(), 1e-14);
  EXPECT_EQ(ps.force[1], -ps.force[0]);
}

TEST(Spring, ForceIsMinusGradientOfEnergy) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  ParticleSet ps;
  for (int i = 0; i < 6; ++i) ps.add(Vec3(u(rng), u(rng), u(rng)), 0.01, 1.0);
  SpringNetwork s;
  for (int i = 0; i < 6; ++i) {
    for (int j = i + 1; j < 6; j += 2) s.add(i, j, 0.5 + 0.1 * j, 3.0 + i, 0.0);
  }
  ps.clearForces();
  s.compute(ps);
  for (int i = 0; i < 6; ++i) {
    for (int a = 0; a < 3; ++a) {
      ParticleSet q = ps;
      const double h = 1e-6;
      q.position[i][a] += h;
      const double ep = s.compute(q);
      q.position[i][a] -= 2 * h;
      const double em = s.compute(q);
      EXPECT_NEAR(ps.force[i][a], -(ep - em) / (2 * h), 1e-7);
    }
  }
}

TEST(Spring, DampingOpposesRelativeAxialVelocityOnly) {
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.01, 1.0);
  ps.add(Vec3(1, 0, 0), 0.01, 1.0);
  ps.velocity[1] = Vec3(2.0, 5.0, 0);  // separating at 2 m/s, plus a tangential part
  SpringNetwork s;
  s.add(0, 1, 1.0, 0.0, 0.7);
  s.compute(ps);
  EXPECT_LT((ps.force[0] - Vec3(1.4, 0, 0)).norm(), 1e-15);  // particle 0 dragged along
  EXPECT_LT((ps.force[1] + Vec3(1.4, 0, 0)).norm(), 1e-15);
  EXPECT_LT(totalForce(ps).norm(), 1e-15);
}

TEST(Spring, BreaksExactlyWhenPastItsThreshold) {
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.01, 1.0);
  ps.add(Vec3(1.0, 0, 0), 0.01, 1.0);
  SpringNetwork s;
  s.add(0, 1, 1.0, 5.0, 0.0, /*break_elongation=*/0.25);
  ps.position[1].x() = 1.25;  // elongation exactly at the threshold: kept
  EXPECT_TRUE(s.applyFracture(ps).empty());
  ps.position[1].x() = std::nextafter(1.25, 2.0);  // just past it: broken
  EXPECT_GT(s.elongation(ps, 0), 0.25);
  const auto broken = s.applyFracture(ps);
  ASSERT_EQ(broken.size(), 1u);
  EXPECT_EQ(broken[0], 0u);
  EXPECT_EQ(s.brokenCount(), 1u);
  EXPECT_EQ(s.intactCount(), 0u);
  // Permanent: back at rest length it stays broken and exerts no force.
  ps.position[1].x() = 1.5;
  ps.clearForces();
  EXPECT_EQ(s.compute(ps), 0.0);
  EXPECT_EQ(ps.force[0], Vec3::Zero());
  ps.position[1].x() = 1.0;
  EXPECT_TRUE(s.applyFracture(ps).empty());
  EXPECT_TRUE(s.springs()[0].broken);
  EXPECT_EQ(s.brokenCount(), 1u);
}

TEST(Spring, CompressionNeverBreaks) {
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.01, 1.0);
  ps.add(Vec3(0.1, 0, 0), 0.01, 1.0);
  SpringNetwork s;
  s.add(0, 1, 1.0, 5.0, 0.0, 0.05);
  EXPECT_TRUE(s.applyFracture(ps).empty());
}

TEST(Spring, RemapAfterCompact) {
  ParticleSet ps;
  for (int i = 0; i < 4; ++i) ps.add(Vec3(i, 0, 0), 0.01, 1.0);
  SpringNetwork s;
  s.add(0, 1, 1.0, 1.0, 0.0);
  s.add(1, 2, 1.0, 1.0, 0.0);
  s.add(2, 3, 1.0, 1.0, 0.0);
  const auto map = ps.compact({true, false, true, true});
  s.remap(map);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s.springs()[0].i, 1);
  EXPECT_EQ(s.springs()[0].j, 2);
}

TEST(Spring, RejectsBadSprings) {
  SpringNetwork s;
  EXPECT_THROW(s.add(0, 0, 1.0, 1.0, 0.0), InvalidArgument);
  EXPECT_THROW(s.add(0, 1, 0.0, 1.0, 0.0), InvalidArgument);
  EXPECT_THROW(s.add(0, 1, 1.0, -1.0, 0.0), InvalidArgument);
  EXPECT_THROW(s.add(0, 1, 1.0, 1.0, NAN), InvalidArgument);
  EXPECT_THROW(s.add(0, 1, 1.0, 1.0, 0.0, 0.0), InvalidArgument);
  EXPECT_THROW(s.add(-1, 1, 1.0, 1.0, 0.0), InvalidArgument);
  s.add(0, 5, 1.0, 1.0, 0.0);
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.01, 1.0);
  EXPECT_THROW(s.compute(ps), InvalidArgument);
}

namespace {

/// A random network above the pooled path's threshold: damped and undamped springs, broken ones,
/// a coincident pair (no direction), finite and infinite break thresholds, and forces already
/// present on the particles (the World adds the springs after the LJ forces).
void randomNetwork(ParticleSet* ps, SpringNetwork* net) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  const int n = 3000;
  for (int i = 0; i < n; ++i) ps->add(Vec3(u(rng), u(rng), u(rng)) * 0.1, 0.002, 1e-3);
  ps->position[7] = ps->position[6];
  for (int i = 0; i < n; ++i) {
    ps->velocity[i] = Vec3(u(rng), u(rng), u(rng));
    ps->force[i] = Vec3(u(rng), u(rng), u(rng)) * 1e-3;
  }
  std::uniform_int_distribution<int> pick(0, n - 1);
  net->add(6, 7, 0.01, 50.0, 0.1);
  for (int k = 0; k < 4 * n; ++k) {
    const int i = pick(rng), j = pick(rng);
    if (i == j) continue;
    Spring s;
    s.i = i;
    s.j = j;
    s.rest_length = 0.05 + 0.1 * (u(rng) + 1);
    s.ks = 10.0 + 5.0 * u(rng);
    s.kd = k % 3 == 0 ? 0.05 : 0.0;
    s.break_elongation = k % 2 == 0 ? 0.2 + 0.2 * (u(rng) + 1) : INFINITY;
    s.broken = k % 17 == 0;
    net->add(s);
  }
}

void expectSameBits(const ParticleSet& a, const ParticleSet& b) {
  ASSERT_EQ(a.size(), b.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      if (std::memcmp(&a.force[i][c], &b.force[i][c], sizeof(double)) != 0) ++differ;
    }
  }
  EXPECT_EQ(differ, 0u) << "force components that differ from the serial loop's bits";
}

}  // namespace

TEST(Spring, PooledForcesHaveTheSerialBitsForAnyThreadCount) {
  ParticleSet ps;
  SpringNetwork net;
  randomNetwork(&ps, &net);
  ASSERT_GE(net.size(), 4096u);  // above the serial threshold
  ParticleSet serial = ps;
  const double e_serial = net.compute(serial);
  for (int threads : {2, 3}) {
    ThreadPool pool(threads);
    SpringForceWorkspace work;
    ParticleSet pooled = ps;
    const double e = net.compute(pooled, &pool, &work);
    EXPECT_EQ(e, e_serial) << threads << " threads";
    expectSameBits(pooled, serial);
    // Again with the rows kept, then after the topology changed (rows rebuilt).
    pooled = ps;
    EXPECT_EQ(net.compute(pooled, &pool, &work), e_serial);
    expectSameBits(pooled, serial);
    SpringNetwork grown = net;
    grown.add(0, 2999, 0.1, 30.0, 0.0);
    ParticleSet a = ps, b = ps;
    EXPECT_EQ(grown.compute(a, &pool, &work), grown.compute(b));
    expectSameBits(a, b);
    EXPECT_NE(a.force[0], pooled.force[0]);  // the new spring's force is there
  }
}

TEST(Spring, PooledFractureBreaksTheSerialLoopsSprings) {
  ParticleSet ps;
  SpringNetwork net;
  randomNetwork(&ps, &net);
  SpringNetwork serial = net;
  const std::vector<std::size_t> expected = serial.applyFracture(ps);
  ASSERT_GT(expected.size(), 100u);
  ThreadPool pool(2);
  SpringForceWorkspace work;
  const std::vector<std::size_t> got = net.applyFracture(ps, &pool, &work);
  EXPECT_EQ(got, expected);
  EXPECT_EQ(net.brokenCount(), serial.brokenCount());
  EXPECT_EQ(net.intactCount(), serial.intactCount());
  for (std::size_t k = 0; k < net.size(); ++k)
    EXPECT_EQ(net.springs()[k].broken, serial.springs()[k].broken) << k;
}

TEST(Spring, PooledForcesRefuseASpringOutsideTheSet) {
  ParticleSet ps;
  SpringNetwork net;
  randomNetwork(&ps, &net);
  net.add(0, 3000, 0.1, 1.0, 0.0);  // particle 3000 does not exist
  ThreadPool pool(2);
  SpringForceWorkspace work;
  std::string serial_msg, pooled_msg;
  try {
    ParticleSet q = ps;
    net.compute(q);
  } catch (const InvalidArgument& e) {
    serial_msg = e.what();
  }
  try {
    ParticleSet q = ps;
    net.compute(q, &pool, &work);
  } catch (const InvalidArgument& e) {
    pooled_msg = e.what();
  }
  EXPECT_NE(serial_msg.find("refers to a particle outside the set"), std::string::npos);
  EXPECT_EQ(pooled_msg, serial_msg);
}
