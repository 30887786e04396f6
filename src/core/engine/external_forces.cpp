#include "particle_organ_model/core/engine/external_forces.hpp"

#include <cmath>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {

double applyGravity(ParticleSet& ps, const Vec3& g) {
  if (!g.allFinite()) throw InvalidArgument("gravity: g must be finite");
  double energy = 0.0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    ps.force[i] += ps.mass[i] * g;
    energy -= ps.mass[i] * g.dot(ps.position[i]);
  }
  return energy;
}

void applyDrag(ParticleSet& ps, double c) {
  if (!std::isfinite(c) || c < 0.0) {
    throw InvalidArgument("drag: coefficient c must be finite and >= 0, got " + std::to_string(c));
  }
  for (std::size_t i = 0; i < ps.size(); ++i) ps.force[i] -= c * ps.velocity[i];
}

void applyMassDrag(ParticleSet& ps, double gamma) {
  if (!std::isfinite(gamma) || gamma < 0.0) {
    throw InvalidArgument("drag: rate gamma must be finite and >= 0, got " + std::to_string(gamma));
  }
  for (std::size_t i = 0; i < ps.size(); ++i) ps.force[i] -= gamma * ps.mass[i] * ps.velocity[i];
}

}  // namespace core
}  // namespace particle_organ_model
