/// @file particle_set.hpp
/// Particle state, one array per field (structure of arrays). Algorithms (forces, integrators,
/// neighbour search, reconstruction) live elsewhere and take a ParticleSet by reference.
#pragma once

#include <cstdint>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

/// Bit flags of a particle.
enum ParticleFlag : std::uint8_t {
  kFlagNone = 0,
  kFlagFixed = 1 << 0,     ///< never moves (integrators skip it)
  kFlagBoundary = 1 << 1,  ///< lies on the organ's surface (skin particle bound to the surface)
  kFlagTracked = 1 << 2,   ///< a tracked point
};

/// Layer indices of the default three-layer model (any number of layers is allowed).
enum DefaultLayer : std::int32_t { kLayerNucleus = 0, kLayerDerm = 1, kLayerSkin = 2 };

/// The particles of one or more organs. Every array has size() entries.
struct ParticleSet {
  std::vector<double> mass;         ///< [kg], > 0
  std::vector<double> radius;       ///< [m], > 0
  std::vector<Vec3> position;       ///< [m], patient frame
  std::vector<Vec3> velocity;       ///< [m/s]
  std::vector<Vec3> force;          ///< [N], accumulated by the force units, cleared each step
  std::vector<std::int32_t> organ;  ///< organ index (into the owning model's organ list)
  std::vector<std::int32_t> layer;  ///< layer index, 0 = innermost (nucleus)
  std::vector<std::int32_t> zone;   ///< material zone index (per-zone parameters)
  std::vector<std::uint8_t> flags;  ///< ParticleFlag bits

  std::size_t size() const { return position.size(); }
  bool empty() const { return position.empty(); }

  /// Append one particle at rest; returns its index.
  Index add(const Vec3& p, double radius_m, double mass_kg, std::int32_t organ_id = 0,
            std::int32_t layer_id = 0, std::int32_t zone_id = 0, std::uint8_t flag_bits = 0) {
    position.push_back(p);
    velocity.push_back(Vec3::Zero());
    force.push_back(Vec3::Zero());
    radius.push_back(radius_m);
    mass.push_back(mass_kg);
    organ.push_back(organ_id);
    layer.push_back(layer_id);
    zone.push_back(zone_id);
    flags.push_back(flag_bits);
    return static_cast<Index>(position.size() - 1);
  }

  void reserve(std::size_t n) {
    mass.reserve(n);
    radius.reserve(n);
    position.reserve(n);
    velocity.reserve(n);
    force.reserve(n);
    organ.reserve(n);
    layer.reserve(n);
    zone.reserve(n);
    flags.reserve(n);
  }

  void clear() { *this = ParticleSet(); }

  /// Remove the particles whose keep[i] is false, preserving order. Returns the old->new index
  /// map (-1 for removed).
  std::vector<Index> compact(const std::vector<bool>& keep) {
    std::vector<Index> map(size(), -1);
    std::size_t j = 0;
    for (std::size_t i = 0; i < size(); ++i) {
      if (!keep[i]) continue;
      map[i] = static_cast<Index>(j);
      mass[j] = mass[i];
      radius[j] = radius[i];
      position[j] = position[i];
      velocity[j] = velocity[i];
      force[j] = force[i];
      organ[j] = organ[i];
      layer[j] = layer[i];
      zone[j] = zone[i];
      flags[j] = flags[i];
      ++j;
    }
    mass.resize(j);
    radius.resize(j);
    position.resize(j);
    velocity.resize(j);
    force.resize(j);
    organ.resize(j);
    layer.resize(j);
    zone.resize(j);
    flags.resize(j);
    return map;
  }

  /// Append all particles of another set.
  void append(const ParticleSet& o) {
    mass.insert(mass.end(), o.mass.begin(), o.mass.end());
    radius.insert(radius.end(), o.radius.begin(), o.radius.end());
    position.insert(position.end(), o.position.begin(), o.position.end());
    velocity.insert(velocity.end(), o.velocity.begin(), o.velocity.end());
    force.insert(force.end(), o.force.begin(), o.force.end());
    organ.insert(organ.end(), o.organ.begin(), o.organ.end());
    layer.insert(layer.end(), o.layer.begin(), o.layer.end());
    zone.insert(zone.end(), o.zone.begin(), o.zone.end());
    flags.insert(flags.end(), o.flags.begin(), o.flags.end());
  }

  bool isFixed(std::size_t i) const { return (flags[i] & kFlagFixed) != 0; }
  void clearForces() {
    for (auto& f : force) f.setZero();
  }
};

}  // namespace core
}  // namespace particle_organ_model
