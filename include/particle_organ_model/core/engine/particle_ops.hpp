/// @file particle_ops.hpp
/// Small whole-set helpers on a ParticleSet: energies, momentum, finiteness, checks.
#pragma once

#include <string>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/engine/particle_set.hpp"

namespace particle_organ_model {
namespace core {

class ThreadPool;

/// sum_i m_i |v_i|^2 / 2 [J].
double kineticEnergy(const ParticleSet& ps);
/// sum_i m_i v_i [kg m/s].
Vec3 totalMomentum(const ParticleSet& ps);
/// sum_i f_i [N].
Vec3 totalForce(const ParticleSet& ps);
/// Mass-weighted mean position [m] (zero for an empty set).
Vec3 centerOfMass(const ParticleSet& ps);
/// max_i |v_i| [m/s].
double maxSpeed(const ParticleSet& ps);
/// The same on the pool's fixed chunks from 2 048 particles (the maximum is exact, so the same
/// value for any thread count); null pool: maxSpeed(ps).
double maxSpeed(const ParticleSet& ps, ThreadPool* pool);
/// True when every position, velocity and force is finite.
bool allFinite(const ParticleSet& ps);
/// Index of the first particle with a non-finite position, velocity or force, or -1.
Index firstNonFinite(const ParticleSet& ps);
/// The same on the pool's fixed chunks from 2 048 particles (still the lowest such index).
Index firstNonFinite(const ParticleSet& ps, ThreadPool* pool);
/// Checks that every array has size() entries, masses and radii are finite and > 0 and
/// positions/velocities finite. @throw InvalidArgument naming the particle and the field.
void validateParticles(const ParticleSet& ps, const std::string& who = "particles");

}  // namespace core
}  // namespace particle_organ_model
