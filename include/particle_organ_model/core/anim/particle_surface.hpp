/// @file particle_surface.hpp
/// An implicit surface around particles (the paper's conclusion: "implicit functions can be used
/// to improve the quality of the display"), for organs whose topology changes (fracture, holes):
///     F(x) = sum_i phi(|x - p_i| / (h R_i)),   phi(s) = (1 - s^2)^3 for s < 1, else 0
/// (Wyvill, McPheeters, Wyvill 1986 "soft objects" kernel, compact support h R_i), and the surface
/// is F = T, polygonised with shapes' marching tetrahedra (marching_cubes.hpp). With h = 2 and
/// T = (3/4)^3 an isolated particle gives a sphere of radius R (phi(1/2) = T); in a packing the
/// surface lies about R beyond the outer particle centres.
#pragma once

#include <vector>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

struct ParticleSurfaceOptions {
  double kernel_scale = 2.0;    ///< h: support radius in particle radii, > 1
  double threshold = 0.421875;  ///< T = (3/4)^3, in (0, 1)
  double cell = 0.0;            ///< [m] grid cell (0: the smallest radius)
  /// @throw InvalidArgument naming the field.
  void validate() const;
};

/// Polygonise the implicit surface of the particles `which` (all when empty).
/// @return a closed, outward-oriented mesh [m] (empty when there is no particle).
/// @throw InvalidArgument for bad options, positions and radii of different sizes, an index of
/// `which` out of range, a non-finite position or a radius that is not finite and > 0
TriangleMesh particleSurface(const std::vector<Vec3>& positions, const std::vector<double>& radii,
                             const std::vector<Index>& which,
                             const ParticleSurfaceOptions& options = ParticleSurfaceOptions());

}  // namespace core
}  // namespace particle_organ_model
