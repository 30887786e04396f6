// Gravity and viscous drag.
#include "particle_organ_model/core/engine/external_forces.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/engine/integrators.hpp"
#include "particle_organ_model/core/engine/particle_ops.hpp"

using namespace particle_organ_model::core;

TEST(ExternalForces, GravityForceAndPotential) {
  ParticleSet ps;
  ps.add(Vec3(0, 0, 2), 0.01, 3.0);
  ps.add(Vec3(1, 0, -1), 0.01, 0.5);
  const Vec3 g(0, 0, -9.81);
  const double e = applyGravity(ps, g);
  EXPECT_EQ(ps.force[0], 3.0 * g);
  EXPECT_EQ(ps.force[1], 0.5 * g);
  EXPECT_NEAR(e, 3.0 * 9.81 * 2 + 0.5 * 9.81 * -1, 1e-12);  // m g h
  // f = -grad E
  ParticleSet q = ps;
  q.position[0].z() += 1e-6;
  q.clearForces();
  EXPECT_NEAR(-(applyGravity(q, g) - e) / 1e-6, ps.force[0].z(), 1e-6);
  EXPECT_THROW(applyGravity(ps, Vec3(0, NAN, 0)), InvalidArgument);
}

TEST(ExternalForces, DragDecaysVelocityExponentially) {
  // m dv/dt = -c v  =>  v(t) = v0 exp(-c t / m); RK4 reproduces it closely.
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.01, 2.0);
  ps.velocity[0] = Vec3(1.0, -2.0, 0.5);
  IntegratorOptions o;
  o.method = "rk4";
  o.dt = 0.01;
  Integrator integ(o);
  for (int k = 0; k < 100; ++k) {
    integ.step(ps, [](ParticleSet& p, double) {
      applyDrag(p, 0.8);
      return 0.0;
    });
  }
  const Vec3 expected = Vec3(1.0, -2.0, 0.5) * std::exp(-0.8 * 1.0 / 2.0);
  EXPECT_LT((ps.velocity[0] - expected).norm(), 1e-9);
  EXPECT_THROW(applyDrag(ps, -1.0), InvalidArgument);
}

TEST(ExternalForces, MassDragSameRateForEveryParticle) {
  ParticleSet ps;
  ps.add(Vec3(0, 0, 0), 0.01, 2.0);
  ps.add(Vec3(0, 0, 0), 0.01, 0.1);
  ps.velocity[0] = ps.velocity[1] = Vec3(1, 0, 0);
  applyMassDrag(ps, 3.0);
  EXPECT_DOUBLE_EQ(ps.force[0].x() / ps.mass[0], -3.0);
  EXPECT_DOUBLE_EQ(ps.force[1].x() / ps.mass[1], -3.0);
  EXPECT_THROW(applyMassDrag(ps, NAN), InvalidArgument);
}
