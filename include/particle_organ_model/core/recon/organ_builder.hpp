/// @file organ_builder.hpp
/// From an organ's scene entry to its rest model: the boundary (implicit shape spec or mesh file,
/// placed by the organ's pose), the layers (the scene's, or recon's defaults from a precision),
/// and the filled particles: recon's layered reconstruction (the paper's algorithm,
/// `fill: reconstruct`, the default), a saved model (`model:`), or a fast deterministic
/// face-centred cubic lattice fill (`fill: lattice`, for large benchmark scenes and tests whose
/// closed forms need a lattice). buildOrganModel() is the one
/// recipe: the World builds its organs with it at start-up and `~reconstruct`
/// (reconstruct_request.hpp) with it plus the request's overrides.
///
/// Lattice fill: layer by layer from the inside out, the nodes of an fcc lattice of nearest-
/// neighbour distance 2R (cubic cell 2 sqrt(2) R, origin jittered from the seed) whose depth below
/// the boundary lies in the layer's band [band_min, band_max) and that do not overlap an inner
/// layer's particle by more than 10 % of r0. fcc is the densest sphere packing (Hales 2005), the
/// structure an LJ system relaxes to. Its quality report is measured like a reconstruction's
/// (measureQuality(): coverage of the boundary by the outermost layer, overlaps, particles
/// outside), with the skin radius as the coverage tolerance (see latticeFill()).
#pragma once

#include <optional>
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

/// The layers of an organ (recon's Layer), resolved: bands, masses, LJ parameters. Without
/// configured layers, defaultLayers() for the organ's precision, density and deepest inner point.
/// @throw ConfigError naming the layer key, InvalidArgument when the precision exceeds the
/// deepest inner point ("is larger than the organ").
std::vector<Layer> organLayers(const OrganConfig& organ, const Boundary& boundary);

/// Default particle limit of a lattice fill.
constexpr std::size_t kLatticeMaxParticles = 5000000;

/// fcc lattice fill of `boundary` with `layers` (see the file comment). Its report has the
/// fields of a reconstruction's: measureQuality()'s figures, the deepest inner point found by the
/// reconstruction's search, `candidates` (lattice nodes tested against the bands), `accepted`
/// (particles placed) and `threads`; `iterations`, `refinement_passes`, `projected` and
/// `discarded` are 0 (a lattice fill does none of these).
/// @param threads for the report's coverage loop (the particles and figures do not depend on it)
/// @throw LimitExceeded beyond max_particles ("max_particles = N"), InvalidArgument when nothing
/// fits.
OrganReconstruction latticeFill(const BoundaryPtr& boundary, const std::vector<Layer>& layers,
                                std::uint64_t seed,
                                std::size_t max_particles = kLatticeMaxParticles, int threads = 1);

/// What a caller (the `~reconstruct` service) changes in an organ's configured recipe. Everything
/// not overridden (fill mode, seed, density, pose of the configured boundary) is the organ's.
struct OrganOverrides {
  /// The boundary to fill, patient frame [m]; null: the organ's configured one.
  BoundaryPtr boundary;
  /// Units the boundary's source was read in, recorded in the model; none: the organ's
  /// configured units.
  std::optional<LengthUnit> units;
  /// [m] > 0: recon's default layers for this skin radius instead of the configured layers.
  double precision = 0.0;
  /// Non-empty: these layers (innermost first) instead of the configured layers or precision.
  std::vector<Layer> layers;
  /// Particle limit of the fill; 0: the fill's default (reconstruction 2e6, lattice 5e6).
  std::size_t max_particles = 0;
};

/// The rest model of an organ from its scene entry: lattice fill, reconstruction or saved model
/// (`model:`, only without a boundary or layer override). Layers: overrides.layers, else the
/// default layers of overrides.precision, else organLayers(). Deterministic: the same config and
/// overrides give the same particles bitwise, whatever `threads`.
/// @param threads worker threads of a reconstruction (the scene's integrator.threads)
/// @throw ConfigError, InvalidArgument (precision larger than the organ, nothing fits, a layer
///        override of an organ loaded from a model), LimitExceeded, and the boundary's errors.
OrganReconstruction buildOrganModel(const OrganConfig& organ, int threads,
                                    const OrganOverrides& overrides,
                                    const ReconstructionCallback& progress = {});
/// The same without overrides (the World's start-up).
OrganReconstruction buildOrganModel(const OrganConfig& organ, int threads,
                                    const ReconstructionCallback& progress = {});

}  // namespace core
}  // namespace particle_organ_model
