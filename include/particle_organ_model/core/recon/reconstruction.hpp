/// @file reconstruction.hpp
/// Filling a closed boundary with layered particles (Jaillet, Shariat, Vandorpe, "Volume object
/// modeling and animation with particle-based system", section 2; MODEL.md "Reconstruction").
///
///   initialise the nucleus (a seed at the deepest inner point)
///   repeat until the precision criterion is met:
///     create new particles   (random candidates around motionless seeds, see below)
///     compute the forces     (LJ between particles, contact with the boundary, viscous drag)
///     integrate              (semi-implicit Euler, drag implicit)
///     if an equilibrium is reached: start the next layer
///
/// A candidate q around a seed s (a particle whose speed is below `motionless_speed`) is drawn
/// uniformly in the shell r0 <= |q - s| <= r0 (1 + candidate_shell), r0 = R_s + R_new (near the
/// equilibrium distance), and accepted only if it is in empty space
/// (|q - p_j| >= (1 - overlap_tolerance)(R_j + R_new) for every particle j) and its depth
/// -signedDistance(q) lies in the current layer's band (layers do not mix). A seed that yields no
/// candidate in a round retires. When the front of seeds is exhausted, a scan of a grid of
/// spacing R_new over the band inserts new seeds in every empty spot (so that disconnected or
/// branched regions that the front cannot reach are filled too). The layer is done when that scan
/// finds no empty spot and the system is at equilibrium.
///
/// Equilibrium: the largest particle speed, in radii per natural period
/// T = sqrt(m / k) (k = e m n / (2R)^2), stays below `equilibrium_speed` for `equilibrium_steps`
/// consecutive steps.
/// Precision criterion (after the last layer): every one of `coverage_samples` points sampled on
/// the boundary lies within `coverage_tolerance` of the surface of an outermost-layer particle
/// (gap = max(0, |q - p| - R)); uncovered points get a new skin particle next to them, then the
/// system relaxes again, for at most `refinement_passes` passes.
/// At the end every particle whose sphere crosses the boundary is projected inside along the
/// boundary normal (or removed when it cannot be), so that no particle is outside.
///
/// Deterministic for a given seed: the random numbers of a candidate depend only on (seed, layer,
/// round, seed particle index), and forces are summed per particle in a fixed order, so the
/// result does not depend on the thread count either.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/common/units.hpp"
#include "particle_organ_model/core/engine/particle_set.hpp"
#include "particle_organ_model/core/geometry/boundary.hpp"
#include "particle_organ_model/core/recon/layers.hpp"

namespace particle_organ_model {
namespace core {

/// Every knob of a reconstruction. Speeds are dimensionless: radii per natural period T.
struct ReconstructionOptions {
  /// Layers, innermost first. Empty: defaultLayers(precision, deepest inner depth).
  std::vector<Layer> layers;
  double precision = 0.003;             ///< [m] skin radius of the default layers
  double coverage_tolerance = 0.0;      ///< [m] precision criterion; 0 = the skin radius
  std::uint64_t seed = 1;               ///< random seed
  int threads = 1;                      ///< worker threads for the forces (>= 1)
  std::size_t max_particles = 2000000;  ///< LimitExceeded beyond this
  std::size_t max_steps = 200000;       ///< integrator steps in all; the fill stops there
  /// Refuse boundaries of implausible organ size (core/recon/plausibility.hpp defaults:
  /// bounding-box diagonal in [5 mm, 1 m], volume in [10 mm^3, 200 l]), which catches mm/m mix-ups.
  bool check_plausible_size = true;

  // --- candidates (section 2.5 of the paper)
  int candidate_attempts = 16;     ///< random candidates per seed and round
  double candidate_shell = 0.05;   ///< relative width of the shell around r0
  double overlap_tolerance = 0.1;  ///< accepted overlap (fraction of r0) at creation
  double motionless_speed = 0.05;  ///< a seed creates only below this speed [R/T]
  double seed_grid_ratio = 1.0;    ///< empty-spot scan grid spacing, in new-particle radii
  /// Outermost-layer candidates less than one radius from their wall are moved onto it (depth
  /// band_min), and skin seeds on the wall grow along its tangent plane: a skin packed against
  /// the boundary, which is what the precision criterion measures.
  bool snap_skin = true;

  // --- dynamics
  double dt_safety = 0.2;      ///< dt = dt_safety * min sqrt(m / k_pair)
  double damping_ratio = 1.0;  ///< drag c = damping_ratio * 2 sqrt(k m) per particle
  double cutoff_ratio = 1.0;   ///< LJ cutoff / r0 during the fill (1 = repulsion only)
  /// Soft core during the fill: for r < force_cap_ratio r0 the LJ force keeps its value at
  /// force_cap_ratio r0, so that an overlapping new particle is pushed out without the step
  /// becoming unstable (the stiffness there is ~17 x that at r0 for 12-6).
  double force_cap_ratio = 0.85;
  double restitution = 0.0;  ///< boundary restitution r in [0, 1]
  double friction = 0.0;     ///< boundary friction k >= 0
  int steps_per_round = 6;   ///< integrator steps between two creation rounds

  // --- equilibrium and precision criteria
  double equilibrium_speed = 0.02;  ///< [R/T]
  int equilibrium_steps = 5;        ///< consecutive steps below equilibrium_speed
  int max_relax_steps = 400;        ///< per relaxation phase, then move on anyway
  /// A particle slower than this [R/T] and accelerated by less than twice this [R/T^2] (under
  /// critical damping, c = 2 m / T, the drift speed |f| / c its force would give it is then
  /// below this) stops and sleeps (skipped by the integrator) until a neighbour within the
  /// cutoff moves: the settled bulk costs nothing. Below equilibrium_speed; 0 disables sleeping.
  double sleep_threshold = 0.01;
  std::size_t coverage_samples = 0;       ///< 0 = automatic (about 8 per skin particle footprint)
  int refinement_passes = 6;              ///< precision-criterion passes at most
  double refine_overlap_tolerance = 0.3;  ///< accepted overlap of a refinement particle
  /// A refinement sample is uncovered when its gap exceeds refine_threshold * tolerance
  /// (< 1 so that the points between samples meet the tolerance too).
  double refine_threshold = 0.75;
  /// Edge particles: where a skin sphere inside the boundary cannot come within the tolerance
  /// of it (a convex edge sharper than 60 degrees, a part thinner than the skin), smaller skin
  /// particles down to edge_radius_ratio x the skin radius are added after the last
  /// relaxation (the layer's density, mass ~ r^3), of radii 0.8^k R >= edge_radius_ratio R: a
  /// ratio above 0.8 adds none. Lattice fills have none.
  double edge_radius_ratio = 0.25;

  /// @throw ConfigError naming the bad key.
  void validate() const;
};

/// Particles and volume of one layer.
struct LayerReport {
  std::string name;
  std::size_t count = 0;
  double radius = 0.0;           ///< [m]
  double particle_volume = 0.0;  ///< [m^3] sum of the particle volumes
};

/// A place on the boundary left uncovered: a sample point and its gap to the skin.
struct CoverageGap {
  Vec3 position = Vec3::Zero();  ///< [m] the boundary sample point
  double gap = 0.0;              ///< [m] distance to the nearest skin particle's surface
};

/// Quality of a reconstruction (MODEL.md: "Quality must be measured and reported").
struct QualityReport {
  std::vector<LayerReport> layers;
  std::size_t particles = 0;
  double enclosed_volume = 0.0;  ///< [m^3] Boundary::volume()
  double particle_volume = 0.0;  ///< [m^3] sum of 4/3 pi R^3
  double filled_fraction = 0.0;  ///< particle_volume / enclosed_volume
  std::size_t coverage_samples = 0;
  double coverage_max = 0.0;          ///< [m] largest gap boundary point -> skin particle surface
  double coverage_p95 = 0.0;          ///< [m] 95th percentile of that gap
  double coverage_mean = 0.0;         ///< [m]
  double coverage_tolerance = 0.0;    ///< [m] the precision criterion used
  bool precision_met = false;         ///< coverage_max <= coverage_tolerance
  std::size_t uncovered_samples = 0;  ///< samples whose gap exceeds coverage_tolerance
  /// Where the precision is not met: the largest gaps above the tolerance, largest first, at
  /// most kMaxReportedGaps, one per neighbourhood of 4 skin radii (not saved in .pom files).
  std::vector<CoverageGap> worst_gaps;
  static constexpr std::size_t kMaxReportedGaps = 8;
  double min_pair_ratio = 0.0;  ///< min |p_i - p_j| / (R_i + R_j) (2 = no pair within 2 r0)
  std::size_t outside = 0;      ///< particles whose centre is outside the boundary
  std::size_t protruding = 0;   ///< particles whose sphere crosses the boundary by > 1% R
  std::size_t projected = 0;    ///< particles moved inside at the end
  std::size_t discarded = 0;    ///< particles removed at the end (no room inside)
  std::size_t iterations = 0;   ///< integrator steps
  std::size_t candidates = 0;   ///< candidates tried
  std::size_t accepted = 0;     ///< candidates accepted (including scan seeds)
  int refinement_passes = 0;
  std::size_t edge_particles = 0;  ///< skin particles smaller than the skin radius (edges)
  double max_depth = 0.0;          ///< [m] deepest inner point found
  double seconds = 0.0;            ///< wall time of the reconstruction
  int threads = 1;

  /// Multi-line human-readable report.
  std::string toText() const;
};

/// A filled organ: what the World and the node start from.
struct OrganReconstruction {
  ParticleSet particles;          ///< at rest; `layer` indexes `layers`
  std::vector<Layer> layers;      ///< innermost first
  ReconstructionOptions options;  ///< as used (layers resolved)
  QualityReport report;
  TriangleMesh surface;                   ///< boundary surface mesh [m]
  std::string source;                     ///< e.g. "sphere:r=0.05", "mesh liver.stl"
  LengthUnit units = LengthUnit::kMetre;  ///< units of the source file (a shape spec: m)
  BoundaryPtr boundary;  ///< may be null after load: then `surface` is the boundary
};

/// What the progress callback sees.
struct ReconstructionProgress {
  int layer = 0;  ///< current layer index
  std::string layer_name;
  std::string phase;  ///< "grow", "scan", "relax", "refine", "finish"
  std::size_t particles = 0;
  double residual = 0.0;      ///< largest speed [R/T]
  std::size_t iteration = 0;  ///< integrator steps so far
  double fraction = 0.0;      ///< rough fraction done in [0, 1]
};
using ReconstructionCallback = std::function<void(const ReconstructionProgress&)>;

/// Deepest inner point of a boundary: a grid search of `resolution` cells per box side, refined
/// locally. Returns its depth [m] (-signedDistance) and writes the point.
double deepestPoint(const Boundary& boundary, Vec3* where, int resolution = 32);

/// The layers a reconstruction will use: options.layers if given, else the defaults for the
/// precision and this boundary's depth. @throw InvalidArgument if the precision does not fit the
/// organ (the skin radius exceeds the deepest inner depth).
std::vector<Layer> resolveLayers(const Boundary& boundary, const ReconstructionOptions& options);

/// A fill's particle count, estimated before filling (reconstruct() refuses above max_particles).
/// Layer k's centres lie at depths [band_min, band_max); the volume of that band is
/// V(band_min) - V(band_max), where V(t) is the volume deeper than t: V - A t (Steiner, first
/// order, exact volume V and area A of the boundary) for t up to one cell of a coarse depth grid,
/// beyond it the grid's count of deeper nodes (scaled to meet the first-order value). The count is
/// phi * band volume / (4/3 pi R_k^3), phi = 0.55 (0.8 in the outermost layer, packed against
/// the wall and refined until the boundary is covered): number density times particle volume,
/// measured on fills.
/// Measured on sphere, ellipsoid, torus and mesh-liver fills: within a factor 2 of the actual
/// count (reconstruction_test `FillEstimateIsWithinAFactorOfTheActualFill`).
struct FillEstimate {
  std::vector<double> layer_particles;  ///< estimated particles per layer, innermost first
  double particles = 0.0;               ///< their sum (a double: it may be far above any limit)
  /// "2.1e+12 particles (nucleus 3e+09, derm 5e+10, skin 2e+12)".
  std::string toText(const std::vector<Layer>& layers) const;
};

/// Estimates the particles a fill of `boundary` with `layers` creates; cost: one signed distance
/// per node of a grid of `resolution` cells along the longest box side.
/// @throw InvalidArgument for an empty or non-finite boundary box, ConfigError for bad layers.
FillEstimate estimateFill(const Boundary& boundary, const std::vector<Layer>& layers,
                          int resolution = 24);

/// Fills `boundary` with particles.
/// @param progress called every few rounds (from the calling thread).
/// @throw ConfigError for bad options, InvalidArgument when the precision does not fit the organ,
/// LimitExceeded when estimateFill() is above options.max_particles (before any particle is
/// created) or the fill passes it, NumericalError on NaN/Inf (never published).
OrganReconstruction reconstruct(const BoundaryPtr& boundary, const ReconstructionOptions& options,
                                const ReconstructionCallback& progress = {});

/// Measures the quality of a particle set against a boundary (used by reconstruct(); also on a
/// loaded model). The outermost layer present counts as the skin for the coverage.
/// @param samples boundary sample points (0 = automatic), @param tolerance coverage criterion [m],
/// @param threads for the coverage loop (the figures do not depend on it).
QualityReport measureQuality(const ParticleSet& particles, const std::vector<Layer>& layers,
                             const Boundary& boundary, std::size_t samples, double tolerance,
                             std::uint64_t seed = 1, int threads = 1);

}  // namespace core
}  // namespace particle_organ_model
