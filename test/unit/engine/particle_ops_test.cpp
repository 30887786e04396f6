// Whole-set helpers.
#include "particle_organ_model/core/engine/particle_ops.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "particle_organ_model/core/common/errors.hpp"

using namespace particle_organ_model::core;

TEST(ParticleOps, EnergyMomentumCentre) {
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.01, 1.0);
  ps.add(Vec3(3, 0, 0), 0.01, 2.0);
  ps.velocity[0] = Vec3(2, 0, 0);
  ps.velocity[1] = Vec3(0, -1, 0);
  EXPECT_DOUBLE_EQ(kineticEnergy(ps), 0.5 * 4 + 0.5 * 2 * 1);
  EXPECT_EQ(totalMomentum(ps), Vec3(2, -2, 0));
  EXPECT_EQ(centerOfMass(ps), Vec3(2, 0, 0));
  EXPECT_DOUBLE_EQ(maxSpeed(ps), 2.0);
  EXPECT_TRUE(allFinite(ps));
  ps.force[1].z() = NAN;
  EXPECT_EQ(firstNonFinite(ps), 1);
}

TEST(ParticleOps, ValidateNamesTheDefect) {
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.01, 1.0);
  ps.add(Vec3(0, 0, 0), 0.01, -1.0);
  try {
    validateParticles(ps);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("particle 1: mass"), std::string::npos) << e.what();
  }
  ps.mass[1] = 1.0;
  ps.position[0].x() = INFINITY;
  EXPECT_THROW(validateParticles(ps), InvalidArgument);
  ps.position[0].x() = 0;
  EXPECT_NO_THROW(validateParticles(ps));
  ps.zone.pop_back();
  EXPECT_THROW(validateParticles(ps), InvalidArgument);
}
