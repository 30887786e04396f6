// Per-particle candidate obstacles (obstacle_broad_phase.hpp).
#include "particle_organ_model/core/anim/obstacle_broad_phase.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {

void ObstacleBroadPhase::setOptions(double margin, double tolerance) {
  if (!(margin > 0.0) || !std::isfinite(margin))
    throw InvalidArgument("obstacle broad phase: margin must be > 0 and finite, got " +
                          std::to_string(margin));
  if (!(tolerance >= 0.0) || !std::isfinite(tolerance))
    throw InvalidArgument("obstacle broad phase: tolerance must be >= 0 and finite, got " +
                          std::to_string(tolerance));
  margin_ = margin;
  tolerance_ = tolerance;
  std::fill(valid_.begin(), valid_.end(), 0);
}

void ObstacleBroadPhase::prepare(const std::vector<Obstacle>& obstacles, std::size_t particles) {
  if (!enabled_) return;
  bool fresh = epoch_.size() != obstacles.size() || valid_.size() != particles;
  if (!fresh) {
    moved_ = 0.0;
    for (std::size_t k = 0; k < obstacles.size(); ++k)
      if (obstacles[k].bounded()) moved_ = std::max(moved_, obstacles[k].travelled() - epoch_[k]);
    fresh = !(moved_ <= 0.5 * margin_);
  }
  if (!fresh) return;
  epoch_.resize(obstacles.size());
  for (std::size_t k = 0; k < obstacles.size(); ++k) epoch_[k] = obstacles[k].travelled();
  moved_ = 0.0;
  built_at_.resize(particles);
  built_r_.resize(particles);
  mask_.resize(particles);
  rebuilt_.resize(particles, 0);
  valid_.assign(particles, 0);
}

ObstacleBroadPhase::Mask ObstacleBroadPhase::candidates(std::size_t i, const Vec3& x, double R,
                                                        const std::vector<Obstacle>& obstacles) {
  if (!enabled_ || i >= valid_.size()) return ~Mask(0);
  if (valid_[i] && (x - built_at_[i]).norm() + moved_ + (R - built_r_[i]) <= margin_)
    return mask_[i];
  Mask m = 0;
  const double keep = R + tolerance_ + margin_;
  const std::size_t n = std::min<std::size_t>(obstacles.size(), 64);
  for (std::size_t k = 0; k < n; ++k) {
    const Obstacle& ob = obstacles[k];
    if (!ob.bounded() || !(ob.distanceLowerBound(x) > keep)) m |= Mask(1) << k;
  }
  built_at_[i] = x;
  built_r_[i] = R;
  mask_[i] = m;
  valid_[i] = 1;
  ++rebuilt_[i];
  return m;
}

std::size_t ObstacleBroadPhase::rebuilds() const {
  std::size_t n = 0;
  for (std::uint32_t r : rebuilt_) n += r;
  return n;
}

}  // namespace core
}  // namespace particle_organ_model
