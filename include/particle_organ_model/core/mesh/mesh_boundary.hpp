/// @file mesh_boundary.hpp
/// A closed triangle mesh as a Boundary: signed distance, closest point with outward normal and
/// inside test, accelerated by a BVH (bvh.hpp), from a validated and repaired mesh
/// (mesh_validation.hpp). Loading from a file: loadMesh / MeshBoundary::load.
///
/// Sign of the distance:
/// - closed, manifold, consistently oriented mesh: the angle-weighted pseudo-normal of the
///   closest feature (face, edge or vertex; Baerentzen and Aanaes 2005): sign((p - c) . n) is
///   exact for such meshes, also when the closest point lies on an edge or a vertex;
/// - otherwise (open, non-manifold): the generalized winding number w(p) (Jacobson et al. 2013),
///   inside when w > 1/2, so that a mesh with small holes still has a sensible inside; the
///   load report then carries a warning.
/// inside(): on a closed mesh, within 10 mean edge lengths of the surface, the exact pseudo-normal
/// sign; elsewhere (and on open meshes) the hierarchical winding number w > 1/2, whose cost does
/// not grow deep inside. Both agree on closed meshes.
///
/// Cost: closest-point queries are fast near the surface; far from a finely tessellated curved
/// surface (worst: the centre of a sphere, where every triangle is equidistant) the exact search
/// must visit every triangle within the bounding-box slack of the minimum. For many queries deep
/// inside, wrap the boundary in a DistanceGridBoundary (distance_grid.hpp).
#pragma once

#include <memory>
#include <string>

#include "particle_organ_model/core/geometry/boundary.hpp"
#include "particle_organ_model/core/geometry/bvh.hpp"
#include "particle_organ_model/core/mesh/mesh_io.hpp"
#include "particle_organ_model/core/mesh/mesh_validation.hpp"

namespace particle_organ_model {
namespace core {

/// Options of loadMesh and MeshBoundary::load.
struct MeshLoadOptions {
  MeshReadOptions read;  ///< units (default mm), size limits
  /// Rigid transform from the file's frame (after unit scaling, so in metres) to the patient
  /// frame: p_patient = transform * (metresPerUnit(units) * p_file).
  Isometry3 transform = Isometry3::Identity();
  MeshValidationOptions validation;  ///< display unit fields are set from read.units
  /// @throw InvalidArgument naming the bad field (including a non-rigid transform)
  void validate() const;
};

/// A mesh read from a file, repaired, in the patient frame, with its report.
struct LoadedMesh {
  TriangleMesh mesh;  ///< [m], patient frame
  MeshReport report;  ///< messages name the file, coordinates in the file's unit and frame
};

/// Reads, validates and repairs, transforms. Mesh defects go into report.errors (not thrown), so
/// a caller can print the whole report (organ_tool inspect).
/// @throw Error(kFileNotFound), ParseError, LimitExceeded as readMeshFile
/// @throw InvalidArgument for bad options
LoadedMesh loadMesh(const std::string& path, const MeshLoadOptions& options = {});

/// Options of MeshBoundary.
struct MeshBoundaryOptions {
  /// Sign of the distance: automatic (pseudo-normals when closed, manifold and oriented, else
  /// winding number), or forced.
  enum class Sign { kAuto, kPseudoNormal, kWindingNumber };
  Sign sign = Sign::kAuto;
  /// Far-field acceptance of the hierarchical winding number (>= 1): measured max error 0.023
  /// (beta 2), 0.0098 (3), 0.0044 (4) on a torus, about 0.05 at the centre of a sphere (beta 2).
  double winding_beta = 2.0;
  /// @throw InvalidArgument naming the bad field
  void validate() const;
};

/// A triangle mesh boundary [m]. Immutable after construction; queries are thread-safe.
class MeshBoundary : public Boundary {
 public:
  /// Validates and repairs `mesh` (in metres, patient frame) with `validation`.
  /// @throw MeshDefect naming the defect when the mesh is not usable
  MeshBoundary(TriangleMesh mesh, const std::string& name,
               const MeshValidationOptions& validation = {},
               const MeshBoundaryOptions& options = {});
  /// From an already validated mesh (loadMesh).
  /// @throw MeshDefect when loaded.report is not usable
  explicit MeshBoundary(LoadedMesh loaded, const MeshBoundaryOptions& options = {});

  /// loadMesh + constructor. @throw as loadMesh, and MeshDefect when the mesh is not usable
  static std::shared_ptr<MeshBoundary> load(const std::string& path,
                                            const MeshLoadOptions& load_options = {},
                                            const MeshBoundaryOptions& options = {});

  double signedDistance(const Vec3& p) const override;
  /// Closest point, and the outward unit normal: the gradient of the signed distance
  /// sign * (p - c) / |p - c| away from the surface, the pseudo-normal of the closest feature on
  /// it.
  void closestPoint(const Vec3& p, Vec3* closest, Vec3* outward_normal) const override;
  bool inside(const Vec3& p) const override;
  Aabb bounds() const override { return report_.bbox_m; }
  double volume() const override { return report_.volume_m3; }
  double area() const override { return report_.area_m2; }
  /// The repaired mesh itself (resolution is ignored).
  TriangleMesh toMesh(double resolution) const override;
  std::vector<Vec3> sampleSurface(std::size_t count, std::uint64_t seed) const override;
  std::string describe() const override;

  /// clamp(signedDistance(p), -band, band), fast deep inside: the closest-point search is bounded
  /// by band (the sign there comes from the winding number). Exact where |value| < band.
  double clampedSignedDistance(const Vec3& p, double band) const override;

  /// Unsigned closest point query (exact, BVH).
  ClosestTriangleHit closest(const Vec3& p) const { return bvh_.closest(p); }
  /// Generalized winding number around p (hierarchical, see TriangleBvh::windingNumber).
  double windingNumber(const Vec3& p) const { return bvh_.windingNumber(p, options_.winding_beta); }
  /// True when the sign comes from the winding number (open or non-manifold mesh, or forced).
  bool usesWindingNumber() const { return use_winding_; }

  const TriangleMesh& mesh() const { return mesh_; }
  const MeshReport& report() const { return report_; }
  const TriangleBvh& bvh() const { return bvh_; }

 private:
  void init();
  /// Pseudo-normal (not normalised) of the feature a closest point lies on.
  Vec3 pseudoNormal(const ClosestTriangleHit& hit) const;
  /// +1 outside, -1 inside, for a point p whose closest point is hit.
  double sideOf(const Vec3& p, const ClosestTriangleHit& hit) const;

  TriangleMesh mesh_;
  MeshReport report_;
  MeshBoundaryOptions options_;
  TriangleBvh bvh_;
  bool use_winding_ = false;
  double near_radius_ = 0.0;  ///< [m] bounded search radius of inside() (10 mean edge lengths)
  std::vector<Vec3> face_normals_;                 ///< unit
  std::vector<Vec3> vertex_normals_;               ///< angle-weighted sums
  std::vector<std::array<Vec3, 3>> edge_normals_;  ///< per triangle, edge i = (v_i, v_i+1)
};

}  // namespace core
}  // namespace particle_organ_model
