#include "particle_organ_model/core/anim/particle_surface.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/engine/neighbor_search.hpp"
#include "particle_organ_model/core/geometry/marching_cubes.hpp"

namespace particle_organ_model {
namespace core {

void ParticleSurfaceOptions::validate() const {
  if (!(kernel_scale > 1.0 && kernel_scale < 10.0))
    throw InvalidArgument("particle surface: kernel_scale must be in (1, 10)");
  if (!(threshold > 0.0 && threshold < 1.0))
    throw InvalidArgument("particle surface: threshold must be in (0, 1)");
  if (!(cell >= 0.0) || !std::isfinite(cell))
    throw InvalidArgument("particle surface: cell must be >= 0");
}

TriangleMesh particleSurface(const std::vector<Vec3>& positions, const std::vector<double>& radii,
                             const std::vector<Index>& which,
                             const ParticleSurfaceOptions& options) {
  options.validate();
  if (positions.size() != radii.size()) {
    throw InvalidArgument("particle surface: " + std::to_string(positions.size()) +
                          " positions but " + std::to_string(radii.size()) + " radii");
  }
  for (Index i : which) {
    if (i < 0 || static_cast<std::size_t>(i) >= positions.size()) {
      throw InvalidArgument("particle surface: index " + std::to_string(i) + " out of range (" +
                            std::to_string(positions.size()) + " particles)");
    }
  }
  std::vector<Vec3> pts;
  std::vector<double> rad;
  if (which.empty()) {
    pts = positions;
    rad = radii;
  } else {
    for (Index i : which) {
      pts.push_back(positions[i]);
      rad.push_back(radii[i]);
    }
  }
  if (pts.empty()) return {};
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const std::string who =
        "particle surface: particle " + std::to_string(which.empty() ? i : which[i]);
    if (!pts[i].allFinite()) throw InvalidArgument(who + ": position must be finite");
    if (!(rad[i] > 0.0) || !std::isfinite(rad[i])) {
      throw InvalidArgument(who + ": radius must be finite and > 0 (got " + formatNumber(rad[i]) +
                            ")");
    }
  }
  const double h = options.kernel_scale;
  double rmax = 0.0, rmin = std::numeric_limits<double>::infinity();
  Aabb box;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    rmax = std::max(rmax, rad[i]);
    rmin = std::min(rmin, rad[i]);
    box.extend(pts[i]);
  }
  const double cell = options.cell > 0.0 ? options.cell : rmin;
  box.min.array() -= h * rmax + 2 * cell;
  box.max.array() += h * rmax + 2 * cell;
  CellGrid grid;
  grid.build(pts, h * rmax);
  const double support = h * rmax;
  auto field = [&](const Vec3& x) {
    double f = 0.0;
    grid.forEachWithin(x, support, [&](Index i) {
      const double s2 = (x - pts[i]).squaredNorm() / (h * h * rad[i] * rad[i]);
      if (s2 < 1.0) {
        const double t = 1.0 - s2;
        f += t * t * t;
      }
    });
    return -f;  // inside where -F < -T
  };
  return polygonise(field, -options.threshold, box, cell);
}

}  // namespace core
}  // namespace particle_organ_model
