/// @file surface_binding.hpp
/// Points (the vertices of an organ's boundary mesh, tracked points) bound to nearby particles so
/// that they move with them: at rest each point q is bound to its k nearest candidate particles
/// with inverse-distance weights w_i = d_i^-p / sum_j d_j^-p (d_i = |q - p_i,rest| + 1e-12 m), and
/// its deformed position is
///     q(t) = q_rest + sum_i w_i (p_i(t) - p_i,rest).
/// At rest every displacement is exactly zero, so the deformed points equal the input points
/// bitwise (the "deformed surface at rest == input boundary" invariant). Shepard (1968)
/// inverse-distance weighting; the paper's "each surface vertex bound to nearby skin particles".
#pragma once

#include <vector>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

class SurfaceBinding {
 public:
  /// Bind `points` to the k nearest particles among `candidates` (indices into `rest`).
  /// @throw InvalidArgument when k < 1, p < 0 or there is no candidate.
  void bind(const std::vector<Vec3>& points, const std::vector<Vec3>& rest,
            const std::vector<Index>& candidates, int k, double power);

  /// Deformed positions of every point.
  void deform(const std::vector<Vec3>& positions, const std::vector<Vec3>& rest,
              std::vector<Vec3>* out) const;
  /// Deformed position of point i.
  Vec3 deformed(std::size_t i, const std::vector<Vec3>& positions,
                const std::vector<Vec3>& rest) const;

  /// After particles were removed/renumbered (old -> new, -1 = removed). `positions`/`rest` and
  /// `candidates` are AFTER the change. A point that lost some particles keeps the others
  /// (weights renormalised); one that lost all is rebound to the k nearest candidates at its
  /// current position (so it does not jump); `current_points` are the deformed points computed
  /// just before the change.
  void remap(const std::vector<Index>& old_to_new, const std::vector<Vec3>& current_points,
             const std::vector<Vec3>& positions, const std::vector<Vec3>& rest,
             const std::vector<Index>& candidates);

  std::size_t size() const { return rest_points_.size(); }
  const std::vector<Vec3>& restPoints() const { return rest_points_; }
  /// Particles bound to point i: [offsets()[i], offsets()[i+1]) in particles()/weights().
  const std::vector<Index>& offsets() const { return offsets_; }
  const std::vector<Index>& particles() const { return particles_; }
  const std::vector<double>& weights() const { return weights_; }

 private:
  void nearest(const Vec3& q, const std::vector<Vec3>& pts, const std::vector<Index>& candidates,
               std::vector<Index>* idx, std::vector<double>* w) const;
  int k_ = 4;
  double power_ = 1.0;
  std::vector<Vec3> rest_points_;
  std::vector<Index> offsets_{0};
  std::vector<Index> particles_;
  std::vector<double> weights_;
};

/// Connected components of n nodes linked by edges (union-find with path halving and union by
/// size). @return the number of components; `label` (optional) gets a component id per node.
int countComponents(std::size_t n, const std::vector<std::pair<Index, Index>>& edges,
                    std::vector<Index>* label = nullptr);

}  // namespace core
}  // namespace particle_organ_model
