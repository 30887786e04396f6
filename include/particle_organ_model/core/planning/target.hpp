/// @file target.hpp
/// Planning targets (the scene's `targets`): a zone of an organ that has a surface, or a set of
/// its tracked points, followed through the World's deformation.
///
/// A zone target's rest surface is the zone's closed boundary (a shape zone is polygonised) and
/// is bound to the organ's particles as organ surfaces are (anim/surface_binding.hpp: each vertex
/// follows the inverse-distance-weighted displacement of its k nearest particles,
/// q(t) = q_rest + sum_i w_i (p_i(t) - p_i,rest)). From the deformed closed surface, with
/// tetrahedra t = (o, a, b, c) from a reference point o (divergence theorem):
///     V = sum_t V_t,  V_t = (a - o) . ((b - o) x (c - o)) / 6
///     centroid c = o + sum_t V_t (a + b + c - 3 o) / 4 / V
/// and its velocity is the exact time derivative of that expression given the vertex velocities
/// q'(t) = sum_i w_i v_i (the particles' velocities, not a difference of two states):
///     V' = sum_t V_t',  c' = (sum_t [V_t' m_t + V_t m_t'] - c V') / V,  m_t = (a + b + c) / 4.
/// A point target's centroid is the mean of its deformed points and its velocity their mean
/// velocity; its volume is 0.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "particle_organ_model/core/anim/surface_binding.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/config/scene.hpp"

namespace particle_organ_model {
namespace core {

class World;

/// One target at one state of the World.
struct TargetState {
  std::string name;
  std::string organ;
  double sim_time = 0.0;             ///< [s] the World's time
  Vec3 centroid = Vec3::Zero();      ///< [m] patient frame
  Vec3 velocity = Vec3::Zero();      ///< [m/s] of the centroid
  double volume = 0.0;               ///< [m^3] of the deformed surface (0 for point targets)
  bool has_surface = false;          ///< zone target
  TriangleMesh surface;              ///< [m] deformed closed surface (filled on request)
  double respiration_amplitude = 0;  ///< [driver units] World::respirationAmplitude()
  double respiration_phase = 0;      ///< [cycles] World::respirationPhase(), 0 = end-exhale
  /// Every number above is finite.
  bool finite() const;
};

/// Options of TargetTracker.
struct TargetTrackerOptions {
  /// [m] triangle edge of the polygonised rest surface of shape zones (0: the organ's
  /// `surface.resolution`, else the smaller of its smallest particle radius and a twentieth of
  /// the zone's smallest bounding-box extent).
  double resolution = 0.0;
  /// @throw InvalidArgument naming the field when out of range.
  void validate() const;
};

/// Volume [m^3] and volume centroid [m] of a closed, outward-oriented triangle mesh, and their
/// time derivatives given a velocity per vertex (empty: not computed). See the file comment.
struct MeshMoments {
  double volume = 0.0;
  Vec3 centroid = Vec3::Zero();
  double volume_rate = 0.0;           ///< [m^3/s]
  Vec3 centroid_rate = Vec3::Zero();  ///< [m/s]
};
/// @throw InvalidArgument when `velocities` is neither empty nor one per vertex.
MeshMoments meshMoments(const TriangleMesh& mesh, const std::vector<Vec3>& velocities = {});

class TargetTracker {
 public:
  /// Bind every target of world.scene().targets to the World's rest particles.
  /// @throw ConfigError when a target cannot be bound (a tracked point of the scene inside no
  ///        particle of that organ, an empty organ, an empty zone surface), naming the target.
  explicit TargetTracker(const World& world,
                         const TargetTrackerOptions& options = TargetTrackerOptions());

  std::size_t size() const { return targets_.size(); }
  const TargetConfig& config(std::size_t i) const { return targets_.at(i).config; }
  /// Index of a target by name. @throw NotFound listing the known names.
  std::size_t index(const std::string& name) const;
  /// Rest surface of target i [m] (empty for point targets).
  const TriangleMesh& restSurface(std::size_t i) const { return targets_.at(i).rest_surface; }

  /// Rebind when the World's particles changed since binding (particles added or removed, an
  /// organ replaced or loaded): the count differs, or a bound particle's rest position or organ
  /// is not the bound one. @return true when it rebound.
  bool sync(const World& world);
  /// State of target i in the World's current state; the deformed surface only when
  /// `with_surface`. @throw InvalidArgument when the World's particles changed since binding
  /// (call sync() first).
  TargetState state(const World& world, std::size_t i, bool with_surface = true) const;
  /// Every target, in config order.
  std::vector<TargetState> states(const World& world, bool with_surface = true) const;

 private:
  struct Bound {
    TargetConfig config;
    int organ = -1;
    TriangleMesh rest_surface;      // zone targets
    std::vector<Vec3> rest_points;  // point targets
    SurfaceBinding binding;         // of rest_surface vertices or rest_points
    std::vector<Vec3> bound_rest;   // rest position of each bound particle (binding.particles())
  };
  void bindAll(const World& world);
  TargetTrackerOptions options_;
  std::vector<Bound> targets_;
  std::size_t bound_particles_ = 0;
};

}  // namespace core
}  // namespace particle_organ_model
