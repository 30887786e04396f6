/// @file obstacle_broad_phase.hpp
/// Per-particle candidate obstacles, so that a particle asks only the obstacles it can touch
/// (issue #13: contact that costs nanoseconds). For particle i at x_b (the last rebuild) the
/// candidates are the obstacles k with L_k(x_b) <= R + tolerance + margin, L_k a cheap lower
/// bound of the distance (Obstacle::distanceLowerBound). The set stays valid while
///     |x - x_b| + max_k (T_k - T_k,epoch) + (R - R_b) <= margin,
/// T_k the obstacle's odometer (Obstacle::travelled(), an upper bound of how far any of its points
/// moved) and T_k,epoch its value when the epoch began (before the rebuild): for a non-candidate
/// the distance is then d_k(x) >= L_k(x_b) - |x - x_b| - (T_k - T_k,epoch) > R + tolerance,
/// which is more than the contact query's deviation from the distance (the contact grids are
/// checked to their tolerance at cell centres when built, not proved everywhere: the World passes
/// four times the largest), so the query would have answered "no contact" (> R). Skipping it
/// changes no result: the contacts and their bits are those of the loop over every obstacle. A
/// stale particle is rebuilt when asked; a new epoch (every particle stale) begins when the
/// obstacles have moved more than margin / 2 since the last one. Unbounded obstacles (planes) are
/// always candidates. A Verlet list (Verlet 1967) for particle-obstacle pairs.
#pragma once

#include <cstdint>
#include <vector>

#include "particle_organ_model/core/anim/obstacle.hpp"
#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

class ObstacleBroadPhase {
 public:
  /// Bit k set: obstacle k is a candidate. Obstacles from index 64 on are always candidates.
  using Mask = std::uint64_t;
  static bool has(Mask m, std::size_t k) { return k >= 64 || ((m >> k) & 1u) != 0; }

  /// @param margin [m] the skin (> 0): larger means more candidates and fewer rebuilds.
  /// @param tolerance [m] (>= 0) a bound of how far the contact query may answer below the
  ///        distance (the contact grids' tolerance).
  /// @throw InvalidArgument for a margin <= 0 or a negative or non-finite tolerance.
  void setOptions(double margin, double tolerance);
  /// false: every obstacle is a candidate (the reference the tests compare with).
  void setEnabled(bool on) { enabled_ = on; }
  bool enabled() const { return enabled_; }

  /// Once before a pass over the particles (serial): starts a new epoch when the obstacles
  /// moved more than margin / 2 since the last one, or the particle or obstacle count changed.
  void prepare(const std::vector<Obstacle>& obstacles, std::size_t particles);
  /// The candidates of particle i at x with contact radius R (rebuilt when stale). Safe to call
  /// from several threads for distinct i.
  Mask candidates(std::size_t i, const Vec3& x, double R, const std::vector<Obstacle>& obstacles);

  /// Rebuilds since construction (one per particle rebuilt; a diagnostic, not synchronised).
  std::size_t rebuilds() const;

 private:
  bool enabled_ = true;
  double margin_ = 1e-3, tolerance_ = 0.0;
  std::vector<double> epoch_;  // per obstacle: travelled() at the epoch's start
  double moved_ = 0.0;         // max_k travelled() - epoch_k (bounded obstacles)
  std::vector<Vec3> built_at_;
  std::vector<double> built_r_;
  std::vector<Mask> mask_;
  std::vector<std::uint8_t> valid_;
  std::vector<std::uint32_t> rebuilt_;  // per particle (summed by rebuilds())
};

}  // namespace core
}  // namespace particle_organ_model
