/// @file contour_stack.hpp
/// Planar contour stacks (organ outlines drawn on CT slices) and the closed boundary they define.
///
/// A stack is a set of closed polygons lying on parallel planes (slices) perpendicular to an axis
/// (the patient z axis by default); slices may be at arbitrary positions (the spacing comes from
/// the data) and carry several polygons (branches, and holes by the even-odd or the orientation
/// rule).
///
/// ContourBoundary turns the stack into a closed volume with a CONTINUOUS inside test between the
/// slices by shape-based interpolation (Raya & Udupa, "Shape-based interpolation of
/// multidimensional objects", IEEE TMI 1990; Herman, Zheng & Bucholtz, "Shape-based interpolation",
/// IEEE CG&A 1992): on every slice k the exact 2D signed distance d_k(u, v) to its contours
/// (negative inside) is defined, and between slices k and k+1 (w in [w_k, w_k+1],
/// t = (w - w_k) / (w_k+1 - w_k)) the object is { d(u, v, w) = (1 - t) d_k + t d_k+1 < 0 }.
/// A branch present on one slice only shrinks to nothing between the slices, a hole closes, etc.
/// Beyond the end slices the end cross-section is extruded to a cap plane (CapMode).
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/geometry/boundary.hpp"
#include "particle_organ_model/core/geometry/marching_cubes.hpp"

namespace particle_organ_model {
namespace core {

using Vec2 = Eigen::Vector2d;
/// A closed polygon in a slice plane, in-plane coordinates (u, v) [m]; the closing edge from the
/// last to the first point is implicit (do not repeat the first point).
using Polygon2 = std::vector<Vec2>;

/// The polygons of one slice.
struct ContourSlice {
  double w = 0.0;  ///< slice position along the stack axis [m]
  std::vector<Polygon2> polygons;
};

/// How nested polygons of a slice define the inside.
enum class HoleRule {
  kEvenOdd,         ///< inside = crossed by an odd number of contours (orientation ignored)
  kNonzeroWinding,  ///< inside = non-zero winding number (counter-clockwise outer, clockwise holes)
};

/// Where the volume ends beyond the first and last slices.
enum class CapMode {
  kHalfSpacing,  ///< half the neighbouring slice spacing beyond each end slice (a slice is the
                 ///< centre of its slab, as in CT)
  kAtEndSlices,  ///< exactly at the end slices
};

struct ContourStackOptions {
  Vec3 axis = Vec3::UnitZ();  ///< slice normal in the patient frame (normalised on use)
  HoleRule hole_rule = HoleRule::kEvenOdd;
  CapMode caps = CapMode::kHalfSpacing;
  /// Contours whose planes are closer than this along the axis share a slice; also the planarity
  /// tolerance of one contour [m] (DICOM coordinates are often rounded to 0.01 mm).
  double slice_tolerance = 2e-5;
  /// Zero-width cuts [m]: two segments of a slice traversed in opposite directions whose ends
  /// are within this distance of each other cancel (the cut of a keyhole contour, a spike, an
  /// edge shared by two touching contours), and the rest is re-linked into closed loops; 0 turns
  /// this off. DICOM coordinates are often rounded to 0.01 mm.
  double cut_tolerance = 2e-5;
  /// Slab thickness of a stack with a single slice [m]; 0 refuses single-slice stacks.
  double single_slice_thickness = 0.0;
  std::size_t max_points = 20000000;  ///< LimitExceeded beyond this many contour points

  /// @throw InvalidArgument naming the bad key.
  void validate() const;
};

/// The contours, grouped by slice, in the stack frame: p = frame * (u, v, w).
class ContourStack {
 public:
  /// From closed planar polygons in the patient frame [m] (e.g. RTSTRUCT contours). Consecutive
  /// duplicate points and a repeated closing point are dropped. Zero-width cuts (see
  /// ContourStackOptions::cut_tolerance) are removed: a keyhole contour becomes its outer boundary
  /// and its holes, two contours sharing an edge become one (with the even-odd rule an edge
  /// shared in the same direction too: one contour is reversed first). Contours touching at a
  /// point (a shared vertex, or a vertex on another segment) without crossing are kept apart:
  /// the region is their union, the point on its boundary. The slices hold the result.
  /// @throw InvalidArgument NaN/Inf, a polygon with fewer than 3 distinct points or zero area, a
  ///        polygon not planar or not perpendicular to the axis (names it), no polygons
  /// @throw MeshDefect a self-intersecting contour, two crossing contours, or segments that
  ///        overlap without cancelling (names slice, contour, segment and the crossing point)
  /// @throw LimitExceeded more than options.max_points points
  static ContourStack fromPolygons(const std::vector<std::vector<Vec3>>& polygons,
                                   const ContourStackOptions& options = ContourStackOptions());

  /// From slices in in-plane coordinates (any order; sorted by w). Same checks as fromPolygons.
  explicit ContourStack(std::vector<ContourSlice> slices,
                        const ContourStackOptions& options = ContourStackOptions());

  const std::vector<ContourSlice>& slices() const { return slices_; }
  const ContourStackOptions& options() const { return options_; }
  /// Columns: in-plane u, v and the axis w, in the patient frame.
  const Mat3& frame() const { return frame_; }
  Vec3 toStack(const Vec3& p) const { return frame_.transpose() * p; }
  Vec3 toPatient(const Vec3& uvw) const { return frame_ * uvw; }

  /// Median distance between consecutive slices [m] (single_slice_thickness for one slice).
  double sliceSpacing() const;
  /// Positions of the cap planes along the axis [m] (see CapMode).
  double capBelow() const { return cap_lo_; }
  double capAbove() const { return cap_hi_; }
  std::size_t totalPoints() const;
  std::size_t totalPolygons() const;

  /// Exact 2D signed distance [m] from (u, v) to the contours of slice k; < 0 inside.
  /// Accelerated: nearest segment by a ring search in a bucket grid of the slice's segments, the
  /// side by the segment's (or, at a vertex, the bisector's) normal, and the membership of each
  /// side of each contour precomputed by the hole rule (constant along a contour that crosses no
  /// other).
  double sliceSignedDistance(std::size_t k, const Vec2& uv) const;
  /// The same by brute force over all segments with a ray-crossing / winding-number inside test
  /// (the reference for the tests; O(points of the slice)).
  double sliceSignedDistanceBruteForce(std::size_t k, const Vec2& uv) const;
  /// Inside test of slice k by the hole rule.
  bool sliceInside(std::size_t k, const Vec2& uv) const;
  /// Cross-section area of slice k [m^2] (hole rule applied, contours assumed non-crossing).
  double sliceArea(std::size_t k) const;
  /// Planimetric volume [m^3]: sum of slice areas times the slab of each slice (from the midpoints
  /// to the neighbours, and to the caps): the convention of treatment planning systems.
  double planimetricVolume() const;
  /// In-plane bounding box of all contours (u, v) and the axial extent between the caps, as a
  /// box in stack coordinates (u, v, w) [m].
  Aabb stackBounds() const;
  /// The polygons back in the patient frame [m].
  std::vector<std::vector<Vec3>> polygons3d() const;

 private:
  void finish();
  void buildIndex();
  /// Per slice: the segments, their neighbours, the membership of each contour side, buckets.
  struct SliceIndex {
    std::vector<Vec2> a, b;               // segment ends
    std::vector<int> prev, next;          // neighbouring segments in the same contour
    std::vector<int> contour;             // contour of each segment
    std::vector<char> left_in, right_in;  // per contour: the set is on that side
    Vec2 origin = Vec2::Zero();
    double cell = 1.0;
    int nx = 0, ny = 0;
    std::vector<int> start, items;  // CSR buckets: items[start[c] .. start[c+1])
  };
  std::vector<SliceIndex> index_;
  std::vector<ContourSlice> slices_;
  ContourStackOptions options_;
  Mat3 frame_;
  double cap_lo_ = 0.0;
  double cap_hi_ = 0.0;
};

struct ContourBoundaryOptions {
  /// Cells along the largest in-plane extent of the per-slice 2D distance caches; values farther
  /// than 1.5 cells from a contour come from the cache (bilinear, error <= sqrt(2) cells), nearer
  /// ones are computed exactly. 0 disables the cache.
  int cache_cells = 96;
  /// Cells along the largest extent of the polygonisation used for volume() and area().
  int volume_cells = 100;
  std::string name;  ///< for describe()

  /// @throw InvalidArgument naming the bad key.
  void validate() const;
};

/// The closed boundary of a contour stack (see the file comment).
///
/// signedDistance: with the interpolated in-plane distance d and its axial slope g (central
/// differences of d_k at the slices, interpolated linearly in w so that the result is continuous),
/// dn = d / sqrt(1 + g^2) (the first-order distance to the interpolated surface), and the axial
/// distance a = max(cap_below - w, w - cap_above) to the cap
/// planes, sd = min(max(dn, a), 0) + |(max(dn, 0), max(a, 0))| (the prism combination: exact for
/// an exact dn). It is zero exactly on the surface, its sign is exact, and it equals the
/// Euclidean distance up to first order near the surface (exact in-plane on a slice where the
/// neighbouring slices have the same cross-section).
class ContourBoundary : public Boundary {
 public:
  /// @throw InvalidArgument bad options.
  explicit ContourBoundary(ContourStack stack,
                           const ContourBoundaryOptions& options = ContourBoundaryOptions());

  double signedDistance(const Vec3& p) const override;
  /// Foot point on the zero set by levelSetFootPoint() (Newton projection + tangent iterations).
  void closestPoint(const Vec3& p, Vec3* closest, Vec3* outward_normal) const override;
  bool inside(const Vec3& p) const override;
  Aabb bounds() const override;
  /// Volume of the polygonised surface at options.volume_cells (computed once) [m^3].
  double volume() const override;
  /// Area of the same polygonisation [m^2].
  double area() const override;
  /// Marching tetrahedra of signedDistance at cell size `resolution` [m].
  /// @throw InvalidArgument resolution <= 0; LimitExceeded too fine.
  TriangleMesh toMesh(double resolution) const override;
  std::string describe() const override;

  /// Gradient of signedDistance (central differences) [1].
  Vec3 gradient(const Vec3& p) const;
  /// The interpolated in-plane signed distance d(u, v, w) (before normalisation and caps).
  double interpolatedDistance(const Vec3& p) const;
  const ContourStack& stack() const { return stack_; }

 private:
  struct SliceCache {
    std::vector<double> values;  // (nx * ny) distances on the grid
  };
  double sliceDistance(std::size_t k, const Vec2& uv) const;
  /// Interpolated in-plane distance d, its axial slope for the normalisation, and w.
  void evaluate(const Vec3& p, double* d, double* slope, double* w) const;
  /// Volume and area of the polygonisation at options.volume_cells, computed once.
  const VolumeArea& volumeArea() const;

  ContourStack stack_;
  ContourBoundaryOptions options_;
  Vec2 grid_origin_ = Vec2::Zero();
  double grid_cell_ = 0.0;
  int grid_nx_ = 0;
  int grid_ny_ = 0;
  std::vector<SliceCache> cache_;
  double scale_ = 1.0;
  LazyVolumeArea estimate_;  ///< volume and area of the polygonisation
};

/// Planar sections of a closed boundary (to build contour stacks and RTSTRUCTs of phantoms): on
/// each plane w = positions[k] perpendicular to `axis`, the closed polygons of {signedDistance < 0}
/// by marching triangles (each grid square split along its diagonal; vertices by linear
/// interpolation on the grid edges, so they lie within O(cell^2 * curvature) of the surface) at
/// grid spacing `cell` [m], over the boundary's bounds. Outer contours are counter-clockwise and
/// holes clockwise seen from +axis (both hole rules apply). Planes that miss the object give no
/// polygon. The polygons never cross (one segment per grid triangle).
/// @return polygons in the patient frame [m], plane by plane
/// @throw InvalidArgument cell <= 0, non-finite positions or axis; LimitExceeded more than
///        2^24 grid points per plane
std::vector<std::vector<Vec3>> sliceBoundary(const Boundary& boundary,
                                             const std::vector<double>& positions, double cell,
                                             const Vec3& axis = Vec3::UnitZ());

}  // namespace core
}  // namespace particle_organ_model
