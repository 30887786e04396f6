/// @file distance_grid.hpp
/// A cached grid of signed distances around any Boundary, interpolated trilinearly, for callers
/// that query the same boundary millions of times (reconstruction, contact).
///
/// Error bound (what is proved): let f be 1-Lipschitz (|f(p) - f(q)| <= |p - q|; true for the
/// exact signed distance to any closed surface) and I the trilinear interpolant of f on a cube of
/// side h with corner weights w_i >= 0, sum w_i = 1, sum w_i x_i = p. Then
///   |f(p) - I(p)| = |sum w_i (f(p) - f(x_i))| <= sum w_i |p - x_i|
///                 <= sqrt(sum w_i |p - x_i|^2)              (Jensen)
///                 =  h sqrt(t_x (1 - t_x) + t_y (1 - t_y) + t_z (1 - t_z)) <= h sqrt(3) / 2,
/// with t the position in the cell. So signedDistance is within errorBound() = h sqrt(3)/2 of the
/// exact value (plus rounding), inside the grid; outside the grid the base boundary answers.
/// Consequences used here:
/// - inside() is exact: when |I(p)| > errorBound() its sign is the sign of f(p); otherwise the
///   base boundary decides.
/// - With a finite `band`, grid values are clamp(f, -band, band), also 1-Lipschitz, so the bound
///   holds for it; where |I(p)| < band - errorBound() the clamp is inactive and I(p) is within the
///   bound of f(p); elsewhere signedDistance asks the base (exact), inside() still uses the grid.
///   For a MeshBoundary a band makes the build fast deep inside (a bounded closest-point search).
#pragma once

#include <cstddef>
#include <vector>

#include "particle_organ_model/core/geometry/boundary.hpp"

namespace particle_organ_model {
namespace core {

/// Options of DistanceGridBoundary.
struct DistanceGridOptions {
  double spacing = 0.0;  ///< h [m], > 0
  /// The grid covers base->bounds() grown by this [m]; < 0: 2 * spacing.
  double padding = -1.0;
  /// Grid values are clamped to [-band, band] [m]; +inf: exact everywhere (see the file comment).
  double band = std::numeric_limits<double>::infinity();
  std::size_t max_nodes = 50000000;  ///< refuse larger grids (LimitExceeded)
  /// @throw InvalidArgument naming the bad field
  void validate() const;
};

/// A Boundary that answers signedDistance from a cached grid (error <= h sqrt(3)/2) and everything
/// else from (or with the help of) the wrapped boundary. Immutable; queries are thread-safe.
class DistanceGridBoundary : public Boundary {
 public:
  /// Samples base's signed distance on the grid (cost: one exact query per node).
  /// @throw InvalidArgument for a null base or bad options
  /// @throw LimitExceeded when the grid would have more than max_nodes nodes
  DistanceGridBoundary(BoundaryPtr base, const DistanceGridOptions& options);

  double signedDistance(const Vec3& p) const override;
  bool inside(const Vec3& p) const override;
  /// The base boundary's exact closest point and normal.
  void closestPoint(const Vec3& p, Vec3* closest, Vec3* outward_normal) const override;
  Aabb bounds() const override { return base_->bounds(); }
  double volume() const override { return base_->volume(); }
  double area() const override { return base_->area(); }
  TriangleMesh toMesh(double resolution) const override { return base_->toMesh(resolution); }
  std::vector<Vec3> sampleSurface(std::size_t count, std::uint64_t seed) const override {
    return base_->sampleSurface(count, seed);
  }
  std::string describe() const override;

  /// The interpolated grid value at p (clamped to [-band, band]): within errorBound() of
  /// clamp(exact signed distance, -band, band). @return false outside the grid (value untouched).
  bool gridValue(const Vec3& p, double* value) const { return interpolate(p, value); }
  /// The band [m] the grid values are clamped to (+inf: none).
  double band() const { return options_.band; }
  /// h sqrt(3) / 2 [m]: the proved bound on |signedDistance - exact| inside the grid.
  double errorBound() const { return error_bound_; }
  double spacing() const { return h_; }
  /// The region the grid covers [m].
  const Aabb& gridBox() const { return box_; }
  /// Number of nodes per axis.
  std::array<int, 3> nodeCounts() const { return {n_[0], n_[1], n_[2]}; }
  const BoundaryPtr& base() const { return base_; }

 private:
  /// Interpolated value and whether p is in the grid.
  bool interpolate(const Vec3& p, double* value) const;

  BoundaryPtr base_;
  DistanceGridOptions options_;
  double h_ = 0.0, error_bound_ = 0.0;
  Aabb box_;
  int n_[3] = {0, 0, 0};
  std::vector<double> values_;  ///< x fastest
};

}  // namespace core
}  // namespace particle_organ_model
