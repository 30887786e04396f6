/// @file external_forces.hpp
/// Forces from outside the particle system: gravity and viscous drag (shared/MODEL.md,
/// "External forces"). Fixed particles receive them too (integrators do not move them).
#pragma once

#include <vector>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/engine/particle_set.hpp"

namespace particle_organ_model {
namespace core {

/// Gravity f_i += m_i g. @return the potential energy sum_i -m_i g . p_i [J] (zero at the origin).
/// @param g gravitational acceleration [m/s^2], e.g. (0, 0, -9.81) with +z superior.
/// @throw InvalidArgument when g is not finite.
double applyGravity(ParticleSet& ps, const Vec3& g);

/// Viscous drag f_i += -c v_i (Stokes-like damping, used to reach equilibrium during
/// reconstruction and as tissue damping). Dissipative: no potential energy.
/// @param c damping coefficient [N s/m] = [kg/s], >= 0.
/// @throw InvalidArgument when c is negative or not finite.
void applyDrag(ParticleSet& ps, double c);

/// Drag proportional to mass, f_i += -gamma m_i v_i (a damping rate gamma [1/s], >= 0, the same
/// relaxation time 1/gamma for every particle whatever its size).
void applyMassDrag(ParticleSet& ps, double gamma);

}  // namespace core
}  // namespace particle_organ_model
