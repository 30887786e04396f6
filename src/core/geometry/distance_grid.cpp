#include "particle_organ_model/core/geometry/distance_grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {

void DistanceGridOptions::validate() const {
  if (!(spacing > 0.0) || !std::isfinite(spacing)) {
    throw InvalidArgument("distance grid spacing must be > 0 [m], got " + std::to_string(spacing));
  }
  if (!std::isfinite(padding)) throw InvalidArgument("distance grid padding must be finite");
  if (!(band > 0.0)) throw InvalidArgument("distance grid band must be > 0 [m]");
  if (max_nodes == 0) throw InvalidArgument("distance grid max_nodes must be > 0");
}

DistanceGridBoundary::DistanceGridBoundary(BoundaryPtr base, const DistanceGridOptions& options)
    : base_(std::move(base)), options_(options) {
  if (!base_) throw InvalidArgument("DistanceGridBoundary: null base boundary");
  options_.validate();
  h_ = options_.spacing;
  error_bound_ = h_ * std::sqrt(3.0) / 2.0;
  const double pad = options_.padding < 0.0 ? 2.0 * h_ : options_.padding;
  const Aabb b = base_->bounds();
  if (b.empty() || !b.min.allFinite() || !b.max.allFinite()) {
    throw InvalidArgument("DistanceGridBoundary: the base boundary has no finite bounds");
  }
  double nodes = 1.0;
  for (int a = 0; a < 3; ++a) {
    const double ext = b.max[a] - b.min[a] + 2.0 * pad;
    const double cells = std::max(1.0, std::ceil(ext / h_));
    nodes *= cells + 1.0;
    if (nodes > static_cast<double>(options_.max_nodes)) {
      throw LimitExceeded("distance grid of spacing " + std::to_string(h_) +
                          " m would have more than " +
                          "max_nodes = " + std::to_string(options_.max_nodes) + " nodes");
    }
    n_[a] = static_cast<int>(cells) + 1;
    // Centre the grid on the padded box.
    const double centre = 0.5 * (b.min[a] + b.max[a]);
    box_.min[a] = centre - 0.5 * cells * h_;
    box_.max[a] = centre + 0.5 * cells * h_;
  }
  values_.resize(static_cast<std::size_t>(n_[0]) * n_[1] * n_[2]);
  const double band = options_.band;
  std::size_t idx = 0;
  for (int k = 0; k < n_[2]; ++k) {
    for (int j = 0; j < n_[1]; ++j) {
      for (int i = 0; i < n_[0]; ++i, ++idx) {
        const Vec3 p = box_.min + h_ * Vec3(i, j, k);
        const double v = base_->clampedSignedDistance(p, band);
        if (!std::isfinite(v)) {
          throw NumericalError(
              "DistanceGridBoundary: the base boundary returned a non-finite "
              "distance at a grid node");
        }
        values_[idx] = v;
      }
    }
  }
}

bool DistanceGridBoundary::interpolate(const Vec3& p, double* value) const {
  const Vec3 q = (p - box_.min) / h_;
  int c[3];
  double t[3];
  for (int a = 0; a < 3; ++a) {
    if (!(q[a] >= 0.0) || !(q[a] <= n_[a] - 1)) return false;  // also false for NaN
    c[a] = std::min(static_cast<int>(q[a]), n_[a] - 2);
    t[a] = q[a] - c[a];
  }
  const std::size_t sx = 1, sy = static_cast<std::size_t>(n_[0]),
                    sz = static_cast<std::size_t>(n_[0]) * n_[1];
  const std::size_t i0 = c[0] * sx + c[1] * sy + c[2] * sz;
  const double* v = values_.data();
  const double x00 = v[i0] + t[0] * (v[i0 + sx] - v[i0]);
  const double x10 = v[i0 + sy] + t[0] * (v[i0 + sy + sx] - v[i0 + sy]);
  const double x01 = v[i0 + sz] + t[0] * (v[i0 + sz + sx] - v[i0 + sz]);
  const double x11 = v[i0 + sz + sy] + t[0] * (v[i0 + sz + sy + sx] - v[i0 + sz + sy]);
  const double y0 = x00 + t[1] * (x10 - x00);
  const double y1 = x01 + t[1] * (x11 - x01);
  *value = y0 + t[2] * (y1 - y0);
  return true;
}

double DistanceGridBoundary::signedDistance(const Vec3& p) const {
  if (!p.allFinite()) {
    throw InvalidArgument("DistanceGridBoundary::signedDistance: NaN or Inf query point");
  }
  double v;
  if (interpolate(p, &v) && std::abs(v) < options_.band - error_bound_) return v;
  return base_->signedDistance(p);
}

bool DistanceGridBoundary::inside(const Vec3& p) const {
  if (!p.allFinite()) throw InvalidArgument("DistanceGridBoundary::inside: NaN or Inf query point");
  double v;
  if (interpolate(p, &v) && std::abs(v) > error_bound_) return v < 0.0;
  return base_->inside(p);
}

void DistanceGridBoundary::closestPoint(const Vec3& p, Vec3* closest, Vec3* outward_normal) const {
  base_->closestPoint(p, closest, outward_normal);
}

std::string DistanceGridBoundary::describe() const {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "distance grid %dx%dx%d, h = %g m, error <= %g m, of ", n_[0],
                n_[1], n_[2], h_, error_bound_);
  return buf + base_->describe();
}

}  // namespace core
}  // namespace particle_organ_model
