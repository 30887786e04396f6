/// @file marching_cubes.hpp
/// Polygonisation of the level set {p : f(p) = iso} of a scalar field on a regular grid.
///
/// Method: marching tetrahedra. Every grid cell is split into the 6 tetrahedra of the Kuhn
/// (Freudenthal) triangulation, which all share the cell's main diagonal; the split is the same
/// for every cell, so neighbouring cells agree on their shared faces and the output is watertight
/// and manifold without the ambiguity tables of classic marching cubes (Lorensen & Cline 1987;
/// Doi & Koide 1991, "An efficient method of triangulating equi-valued surfaces by using
/// tetrahedral cells"). A surface vertex lies on a tetrahedron edge whose end values straddle iso,
/// placed by linear interpolation. Vertices are shared (one per crossed grid edge).
///
/// Conventions: the INSIDE is where f(p) < iso (signed-distance convention: negative inside).
/// Triangles are counter-clockwise seen from outside (outward normals). The grid points on the
/// faces of the box are treated as outside, so the output is always a closed surface: a level set
/// that leaves the box is capped on the box faces.
///
/// Cost: one field evaluation per grid point (values are cached, two grid layers at a time), memory
/// O(nx * ny) besides the output.
#pragma once

#include <cstddef>
#include <functional>
#include <mutex>
#include <string>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

/// Options of polygonise().
struct PolygoniseOptions {
  /// Refuse grids with more cells than this (LimitExceeded) [cells].
  std::size_t max_cells = std::size_t{1} << 25;  // ~33.5 M cells
  /// Crossings closer than this fraction of an edge to a grid point are moved to it, so that no
  /// triangle degenerates when the field is exactly iso at a grid point [1].
  double min_edge_fraction = 1e-3;

  /// @throw InvalidArgument when a value is out of range (names the key).
  void validate() const;
};

/// Polygonise the level set f = iso inside `box` with grid spacing `cell_size` [m].
/// The grid has ceil(size / cell_size) cells per axis (at least 1), centred on the box.
/// @param field scalar field; must be finite at every grid point
/// @param iso level value; inside is f < iso
/// @param box region to polygonise [m]; non-empty, finite
/// @param cell_size grid spacing [m], > 0
/// @return closed, consistently outward-oriented, vertex-shared triangle mesh (empty when no grid
///         point is inside)
/// @throw InvalidArgument bad box/cell_size/iso, or a non-finite field value (names the point)
/// @throw LimitExceeded when the grid would exceed options.max_cells
TriangleMesh polygonise(const std::function<double(const Vec3&)>& field, double iso,
                        const Aabb& box, double cell_size,
                        const PolygoniseOptions& options = PolygoniseOptions());

/// Signed enclosed volume of a closed triangle mesh [m^3] (divergence theorem:
/// V = 1/6 sum_t a . (b x c)); positive for outward orientation.
double polygonisedVolume(const TriangleMesh& mesh);

/// Total triangle area of a mesh [m^2].
double polygonisedArea(const TriangleMesh& mesh);

/// polygonise() of a boundary's field {f < 0} at cell size `resolution` [m] on `bounds` padded by
/// two cells and shifted by 0.1372 of a cell, so that grid planes do not coincide with flat faces
/// (which would put crossings exactly on grid points). What toMesh() of the analytic boundaries
/// (implicit shapes, contour stacks) returns.
/// @throw InvalidArgument resolution not finite or <= 0 (the message starts with `what`).
/// @throw LimitExceeded too fine for the grid cap.
TriangleMesh polygoniseBoundary(const std::function<double(const Vec3&)>& field, const Aabb& bounds,
                                double resolution, const std::string& what);

/// Enclosed volume [m^3] and area [m^2] of a closed surface.
struct VolumeArea {
  double volume = 0.0;
  double area = 0.0;
};

/// polygonisedVolume and polygonisedArea of one mesh.
VolumeArea polygonisedVolumeArea(const TriangleMesh& mesh);

/// A volume / area pair computed once, on first use, thread-safely (std::call_once): the lazy
/// numerical estimate of the boundaries whose volume and area have no closed form (implicit shapes,
/// CSG, contour stacks). Not copyable.
class LazyVolumeArea {
 public:
  /// The cached value; `compute` runs on the first call only (concurrent callers wait for it).
  const VolumeArea& get(const std::function<VolumeArea()>& compute) const {
    std::call_once(once_, [&]() { value_ = compute(); });
    return value_;
  }

 private:
  mutable std::once_flag once_;
  mutable VolumeArea value_;
};

}  // namespace core
}  // namespace particle_organ_model
