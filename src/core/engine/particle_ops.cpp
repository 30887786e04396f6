#include "particle_organ_model/core/engine/particle_ops.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/parallel.hpp"

namespace particle_organ_model {
namespace core {

double kineticEnergy(const ParticleSet& ps) {
  double e = 0.0;
  for (std::size_t i = 0; i < ps.size(); ++i) e += 0.5 * ps.mass[i] * ps.velocity[i].squaredNorm();
  return e;
}

Vec3 totalMomentum(const ParticleSet& ps) {
  Vec3 p = Vec3::Zero();
  for (std::size_t i = 0; i < ps.size(); ++i) p += ps.mass[i] * ps.velocity[i];
  return p;
}

Vec3 totalForce(const ParticleSet& ps) {
  Vec3 f = Vec3::Zero();
  for (const auto& v : ps.force) f += v;
  return f;
}

Vec3 centerOfMass(const ParticleSet& ps) {
  Vec3 c = Vec3::Zero();
  double m = 0.0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    c += ps.mass[i] * ps.position[i];
    m += ps.mass[i];
  }
  return m > 0.0 ? Vec3(c / m) : Vec3::Zero();
}

namespace {

/// Below this many particles the pooled forms run on the calling thread.
constexpr std::size_t kParallelParticles = 2048;

double maxSquaredSpeed(const ParticleSet& ps, std::size_t b, std::size_t e) {
  double s2 = 0.0;
  for (std::size_t i = b; i < e; ++i) s2 = std::max(s2, ps.velocity[i].squaredNorm());
  return s2;
}

Index firstNonFiniteIn(const ParticleSet& ps, std::size_t b, std::size_t e) {
  for (std::size_t i = b; i < e; ++i) {
    if (!ps.position[i].allFinite() || !ps.velocity[i].allFinite() || !ps.force[i].allFinite()) {
      return static_cast<Index>(i);
    }
  }
  return -1;
}

}  // namespace

double maxSpeed(const ParticleSet& ps) { return std::sqrt(maxSquaredSpeed(ps, 0, ps.size())); }

double maxSpeed(const ParticleSet& ps, ThreadPool* pool) {
  std::vector<double> s2(pool ? static_cast<std::size_t>(pool->threads()) : 1, 0.0);
  parallelChunks(pool, ps.size(), kParallelParticles, [&](std::size_t b, std::size_t e, int t) {
    s2[static_cast<std::size_t>(t)] = maxSquaredSpeed(ps, b, e);
  });
  return std::sqrt(*std::max_element(s2.begin(), s2.end()));
}

Index firstNonFinite(const ParticleSet& ps) { return firstNonFiniteIn(ps, 0, ps.size()); }

Index firstNonFinite(const ParticleSet& ps, ThreadPool* pool) {
  std::vector<Index> first(pool ? static_cast<std::size_t>(pool->threads()) : 1, -1);
  parallelChunks(pool, ps.size(), kParallelParticles, [&](std::size_t b, std::size_t e, int t) {
    first[static_cast<std::size_t>(t)] = firstNonFiniteIn(ps, b, e);
  });
  for (Index i : first)
    if (i >= 0) return i;  // the chunks are in particle order: the first found is the lowest
  return -1;
}

bool allFinite(const ParticleSet& ps) { return firstNonFinite(ps) < 0; }

void validateParticles(const ParticleSet& ps, const std::string& who) {
  const std::size_t n = ps.size();
  if (ps.mass.size() != n || ps.radius.size() != n || ps.velocity.size() != n ||
      ps.force.size() != n || ps.organ.size() != n || ps.layer.size() != n || ps.zone.size() != n ||
      ps.flags.size() != n) {
    throw InvalidArgument(who + ": the particle arrays have different sizes");
  }
  for (std::size_t i = 0; i < n; ++i) {
    const std::string at = who + ": particle " + std::to_string(i) + ": ";
    if (!std::isfinite(ps.mass[i]) || ps.mass[i] <= 0.0) {
      throw InvalidArgument(at + "mass must be finite and > 0");
    }
    if (!std::isfinite(ps.radius[i]) || ps.radius[i] <= 0.0) {
      throw InvalidArgument(at + "radius must be finite and > 0");
    }
    if (!ps.position[i].allFinite()) throw InvalidArgument(at + "position is not finite");
    if (!ps.velocity[i].allFinite()) throw InvalidArgument(at + "velocity is not finite");
  }
}

}  // namespace core
}  // namespace particle_organ_model
