/// @file organ_builder.hpp
/// From an organ's scene entry to its rest model: the boundary (implicit shape spec or mesh file,
/// placed by the organ's pose), the layers (the scene's, or recon's defaults from a precision),
/// and the filled particles: recon's reconstruction (the paper's algorithm, `fill: reconstruct`),
/// a saved model (`model:`), or a fast deterministic face-centred cubic lattice fill
/// (`fill: lattice`, for large benchmark scenes and quick tests).
///
/// Lattice fill: layer by layer from the inside out, the nodes of an fcc lattice of nearest-
/// neighbour distance 2R (cubic cell 2 sqrt(2) R, origin jittered from the seed) whose depth below
/// the boundary lies in the layer's band [band_min, band_max) and that do not overlap an inner
/// layer's particle by more than 10 % of r0. fcc is the densest sphere packing (Hales 2005), the
/// structure an LJ system relaxes to.
#pragma once

#include <string>
#include <vector>

#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/geometry/boundary.hpp"
#include "particle_organ_model/core/recon/layers.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"

namespace particle_organ_model {
namespace core {

/// A Boundary seen through a rigid pose: b'(x) = b(pose^-1 x).
class PosedBoundary : public Boundary {
 public:
  PosedBoundary(BoundaryPtr inner, const Isometry3& pose);
  double signedDistance(const Vec3& p) const override;
  void closestPoint(const Vec3& p, Vec3* closest, Vec3* outward_normal) const override;
  bool inside(const Vec3& p) const override;
  Aabb bounds() const override;
  double volume() const override { return inner_->volume(); }
  double area() const override { return inner_->area(); }
  TriangleMesh toMesh(double resolution) const override;
  std::string describe() const override;

 private:
  BoundaryPtr inner_;
  Isometry3 pose_, inv_;
};

/// The closed boundary of an organ (shape spec or mesh file, with units and pose).
/// @throw InvalidArgument (bad spec), ParseError, MeshDefect, Error(kFileNotFound).
BoundaryPtr makeOrganBoundary(const OrganConfig& organ);

/// The boundary of a zone given by a shape or a sub-surface mesh.
BoundaryPtr makeZoneBoundary(const ZoneConfig& zone);

/// The layers of an organ (recon's Layer), resolved: bands, masses, LJ parameters.
/// @throw ConfigError naming the layer key.
std::vector<Layer> organLayers(const OrganConfig& organ, const Boundary& boundary);

/// fcc lattice fill of `boundary` with `layers` (see the file comment).
/// @throw LimitExceeded beyond max_particles, InvalidArgument when nothing fits.
OrganReconstruction latticeFill(const BoundaryPtr& boundary, const std::vector<Layer>& layers,
                                std::uint64_t seed, std::size_t max_particles = 5000000);

/// The rest model of an organ from its scene entry: lattice fill, reconstruction or saved model.
OrganReconstruction buildOrganModel(const OrganConfig& organ, int threads,
                                    const ReconstructionCallback& progress = {});

}  // namespace core
}  // namespace particle_organ_model
