// Damped springs: f = -grad E, damping along the axis, fracture exactly past the threshold.
#include "particle_organ_model/core/engine/spring.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "particle_organ_model/core/common/errors.hpp"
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
