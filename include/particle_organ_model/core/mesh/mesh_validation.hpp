/// @file mesh_validation.hpp
/// Checking and repairing a triangle mesh before it is used as an organ boundary, with a report
/// that names every defect and where it is.
///
/// What is repaired (each counted in the report, each with a warning):
/// - duplicate vertices are merged (tolerance relative to the bounding-box diagonal; STL stores
///   no shared vertex),
/// - degenerate triangles (a repeated index after merging, or zero area) are removed,
/// - duplicate triangles (the same three vertices, in any order) are removed,
/// - inconsistent orientation is made consistent per connected component (breadth-first over
///   manifold edges), when the component is orientable,
/// - inside-out components (negative signed volume where a positive one is expected) are flipped;
///   a closed component nested inside another (a cavity) is expected to be negative.
/// What is only reported (warnings): open (boundary edges, up to max_boundary_edge_fraction of the
/// edges), non-manifold edges.
/// What makes the mesh unusable (errors): empty, NaN/Inf coordinates, a non-orientable component,
/// zero enclosed volume, more boundary edges than max_boundary_edge_fraction of all edges, and (for
/// a mesh that is open or not manifold, where inside tests use the generalized winding number) a
/// winding-number volume that differs from the closed-hull volume by more than
/// max_winding_volume_difference. Nothing is ever fixed silently.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

/// Options of validateAndRepairMesh.
struct MeshValidationOptions {
  bool merge_vertices = true;          ///< weld duplicate vertices
  double merge_tolerance_rel = 1e-7;   ///< weld distance / bounding-box diagonal [-]
  double degenerate_area_rel = 1e-14;  ///< triangles with area <= this * diagonal^2 are degenerate
  bool repair_orientation = true;      ///< make orientation consistent and flip inside-out parts
  /// More boundary edges (edges of one triangle) than this fraction of all edges is an error: the
  /// surface is mostly open and does not bound an organ (3 faces of a tetrahedron: 3 of 6 edges;
  /// a closed mesh with one missing triangle: 3 of ~1.5 n). In [0, 1]; 1 = never an error.
  double max_boundary_edge_fraction = 0.1;
  /// Open or non-manifold meshes (checked only when no other error was found): the volume where
  /// the generalized winding number is above 1/2 (what the fill's inside test takes as the organ,
  /// measured on a winding_volume_grid^3 grid of cell centres over the bounding box) and the
  /// closed-hull volume (the divergence-theorem volume, holes closed by cones to the bounding
  /// box's centre: the exact volume of a closed mesh) may differ by this fraction of the latter;
  /// more is an error: the holes or the overlapping sheets leave what is inside undefined (a
  /// sphere of 5 cm with its upper half cut away, a bowl: 0.34, mesh_validation_test). In [0, 10];
  /// 10 = never an error in practice.
  double max_winding_volume_difference = 0.2;
  int winding_volume_grid = 24;  ///< cells per axis of that grid, in [4, 256]
  /// Unit used to print coordinates in messages (the file's unit) and metres per that unit; the
  /// mesh itself is always in metres.
  std::string display_unit = "m";
  double display_metres_per_unit = 1.0;
  /// @throw InvalidArgument naming the bad field
  void validate() const;
};

/// One connected component (triangles connected through shared edges).
struct MeshComponent {
  std::size_t triangles = 0;
  std::size_t vertices = 0;
  std::size_t edges = 0;
  std::size_t boundary_edges = 0;
  std::size_t boundary_loops = 0;
  bool closed = false;
  long euler_characteristic = 0;  ///< V - E + F of the component
  long genus = 0;                 ///< (2 - chi - boundary_loops) / 2
  double volume_m3 = 0.0;         ///< signed, after repair
  double area_m2 = 0.0;
  int nesting_depth = 0;  ///< how many other closed components contain it (odd: a cavity)
  bool flipped = false;   ///< was inside-out and has been flipped
};

/// What validateAndRepairMesh found and did. All sizes after repair unless named input_*.
struct MeshReport {
  std::string name;  ///< e.g. the file name, used in every message
  std::size_t input_vertices = 0, input_triangles = 0;
  std::size_t vertices = 0, triangles = 0, edges = 0;
  std::size_t merged_vertices = 0;        ///< removed by welding
  std::size_t unreferenced_vertices = 0;  ///< removed (used by no triangle)
  std::size_t degenerate_faces = 0;       ///< removed
  std::size_t duplicate_faces = 0;        ///< removed
  std::size_t boundary_edges = 0;         ///< edges with one triangle
  std::size_t nonmanifold_edges = 0;      ///< edges with more than two triangles
  std::size_t boundary_loops = 0;
  std::size_t reoriented_faces = 0;       ///< flipped to make orientation consistent
  std::size_t orientation_conflicts = 0;  ///< edges no consistent orientation can satisfy
  std::size_t flipped_components = 0;     ///< inside-out components flipped
  std::size_t components = 0, closed_components = 0;
  bool closed = false;            ///< no boundary edge
  bool manifold = false;          ///< no edge with more than two triangles
  bool oriented = false;          ///< consistently oriented after repair
  bool flipped = false;           ///< some component was inside-out and has been flipped
  long euler_characteristic = 0;  ///< V - E + F
  long genus = 0;                 ///< sum over components
  double area_m2 = 0.0;
  double volume_m3 = 0.0;  ///< signed enclosed volume after repair (the closed-hull volume)
  /// [m^3] volume where the winding number is above 1/2 (grid estimate), measured for open or
  /// non-manifold meshes without another error; NaN when not measured.
  double winding_volume_m3 = std::numeric_limits<double>::quiet_NaN();
  Aabb bbox_m;  ///< bounding box of the repaired mesh [m]
  std::vector<MeshComponent> component_list;
  std::vector<std::string> warnings;  ///< usable, but repaired or imperfect
  std::vector<std::string> errors;    ///< unusable
  bool usable() const { return errors.empty(); }
  /// Human-readable report, several lines, ending with a newline.
  std::string text() const;
};

/// Checks and repairs `mesh` in place (see the file comment) and reports.
/// Never throws for a defect of the mesh (it goes into report.errors).
/// @param mesh  #V vertices [m], #F triangles; repaired in place
/// @param name  used in messages ("liver.stl")
/// @throw InvalidArgument for bad options
MeshReport validateAndRepairMesh(TriangleMesh* mesh, const std::string& name,
                                 const MeshValidationOptions& options = {});

/// @throw MeshDefect with the report's first error (and how many more) when it is not usable.
void requireUsable(const MeshReport& report);

class JsonWriter;
/// Writes the report's fields (every field above, SI units, `component_list`, `warnings`,
/// `errors`) as key/value pairs into the object `json` has open.
void writeMeshReportFields(const MeshReport& report, JsonWriter* json);
/// The report as one JSON object (indent 0: one line).
std::string meshReportJson(const MeshReport& report, int indent = 0);

}  // namespace core
}  // namespace particle_organ_model
