/// @file scene.hpp
/// The scene description (YAML), which is also the ROS node's patient config: organs (boundary
/// source, layers, link mode, zones, tracked points), obstacles with their motion drivers, the
/// respiration signal, the integrator, duration and output. The loader is strict (cartographer
/// style): a missing required key, a value out of range or an unknown key throws ConfigError whose
/// message names the file and the key path, e.g.
///   "scene.yaml: organs[1].layers[0]: unknown key 'radus'".
/// The full reference of every key is in docs/anim.md. All values are SI (metres, kilograms,
/// seconds); only mesh/contour files carry their own `units`.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/common/units.hpp"

namespace particle_organ_model {
namespace core {

/// Interpolation between keyframes.
enum class Interpolation { kLinear, kCubic };

/// One keyframe of a prescribed trajectory: the obstacle's pose at `time`.
struct KeyframeConfig {
  double time = 0.0;                       ///< [s]
  Isometry3 pose = Isometry3::Identity();  ///< pose in the patient frame
};

/// How an obstacle moves (the `motion` key of an obstacle).
struct MotionConfig {
  enum class Type { kStatic, kKeyframes, kRespiration };
  Type type = Type::kStatic;
  // keyframes
  std::vector<KeyframeConfig> keyframes;  ///< strictly increasing times
  Interpolation interpolation = Interpolation::kLinear;
  bool loop = false;  ///< repeat with period = last keyframe time
  // respiration: displacement = direction * travel * a(t), scale = 1 + expansion * a(t) about
  // `center` (per axis of the patient frame with expansion_axes: scale_i = 1 + e_i a(t)), where
  // a(t) is the scene's respiration signal (0 = exhale, amplitude at inhale).
  Vec3 direction = Vec3(0.0, 0.0, -1.0);  ///< unit vector (normalised by the loader)
  double travel = 0.0;                    ///< [m] displacement at a(t) = 1
  double expansion = 0.0;                 ///< relative uniform scaling at a(t) = 1 (0.05 = 5 %)
  /// Per-axis relative scaling [ex, ey, ez] at a(t) = 1 along the patient frame's x, y, z (the
  /// `expansion` key given as a list of 3 numbers); when set, `expansion` is 0 and unused.
  std::optional<Vec3> expansion_axes;
  std::optional<Vec3> center;  ///< [m] scaling centre (default: the obstacle origin)
  /// [s] the obstacle follows a(t - lag) instead of a(t): a phase lag between two structures
  /// driven by the same signal (rib cage behind the diaphragm gives the loop of hysteresis).
  double lag = 0.0;

  /// The smallest scale (over the axes, and 1 at rest) a respiration driver reaches for a(t) in
  /// [range.first, range.second]; 1 for the other types. A world distance d is a local one of at
  /// most d / smallestScale (the contact grids' bands cover it).
  double smallestScale(const std::pair<double, double>& range) const;
};

/// The respiration signal (the scene's `respiration` key), a(t) with 0 = end-exhale.
struct RespirationConfig {
  enum class Model { kNone, kLujan, kSinusoid, kTrace, kLive };
  Model model = Model::kNone;
  double period = 4.0;     ///< tau [s] (Lujan, sinusoid)
  double amplitude = 1.0;  ///< b: a(t) at full inhale (Lujan, sinusoid; scales a trace)
  int n = 2;               ///< Lujan exponent: cos^(2n), 1..6
  double phi = 0.0;        ///< Lujan phase [rad]: z(t) = z0 - b cos^(2n)(pi t / tau - phi)
  double phase = 0.0;      ///< sinusoid phase offset [cycles]
  double baseline = 0.0;   ///< added to a(t)
  std::string trace_file;  ///< trace: CSV of (time [s], amplitude), resolved path
  bool loop = true;        ///< trace: repeat after the last sample
  bool normalize = false;  ///< trace: rescale amplitudes to [0, 1]

  /// The range [lo, hi] of a(t) known from the config alone: {0, 0} for none; baseline +
  /// amplitude x [0, 1] for lujan, sinusoid and a normalised trace; baseline + [0, 1] for a
  /// live signal and baseline + [min(0, amplitude), max(0, amplitude)] for a raw trace (their
  /// samples are not known when the scene is read: the nominal range, 0 = exhale, 1 = inhale).
  std::pair<double, double> amplitudeRange() const;
};

/// One obstacle (rigid, posed, possibly moving).
struct ObstacleConfig {
  /// The `type` key: plane, sphere, capsule, box, mesh or shape.
  enum class Type { kPlane, kSphere, kCapsule, kBox, kMesh, kShape };
  std::string name;
  Type type = Type::kPlane;
  Isometry3 pose = Isometry3::Identity();  ///< initial / static pose (local -> patient)
  // plane: the local plane z = 0 with normal +z (after `normal` rotation), display half-size
  Vec3 normal = Vec3::UnitZ();
  double size = 0.2;                 ///< [m] plane display half-size
  double radius = 0.0;               ///< [m] sphere, capsule
  double length = 0.0;               ///< [m] capsule segment length (along local z)
  Vec3 half_extents = Vec3::Zero();  ///< [m] box
  std::string mesh_file;             ///< mesh: resolved path of a closed triangle mesh
  LengthUnit mesh_units = LengthUnit::kMillimetre;  ///< mesh: unit of the file (`units`)
  std::string shape;  ///< shape: implicit shape spec ("sphere:r=0.05")
  /// mesh / shape: spacing [m] of the contact grid (`contact_grid`; 0: none, exact queries).
  double contact_grid = 0.004;
  /// mesh / shape: the contact grid's tolerance on the distance [m] (`contact_tolerance`).
  double contact_tolerance = 1e-4;
  double restitution = 0.0;  ///< [0, 1]
  double friction = 0.0;     ///< k >= 0
  MotionConfig motion;
};

/// Particle layer (nucleus, derm, skin, innermost first), as read from an organ's `layers` key or
/// a layer file (parseLayerConfigs; one reader, one rule for both): the centres of a layer's
/// particles lie at depths [band_min, band_max) below the boundary. Only `radius` is required:
/// `name` defaults to "layer<i>", `band_min` to the radius (the sphere touches the boundary),
/// `band_max` to the next inner layer's band_min (inf for the innermost), density/mass to the
/// organ's density (1060 kg/m^3 in a layer file), `lj` to recon's defaults (layersFromConfig(),
/// recon/layers.hpp, resolves them).
struct LayerConfig {
  std::string name;
  double radius = 0.0;     ///< [m] particle radius
  double density = 0.0;    ///< [kg/m^3] mass = density 4/3 pi R^3 when mass is 0 (0: organ's)
  double mass = 0.0;       ///< [kg] particle mass
  double band_min = -1.0;  ///< [m] (< 0: the radius, i.e. the sphere touches the boundary)
  double band_max = std::numeric_limits<double>::infinity();  ///< [m] (inf: next inner band_min)
  bool band_max_set = false;
  std::optional<double> lj_m, lj_n, lj_e;  ///< LJ of the layer (unset: recon's defaults)
};

/// Per-zone material parameters; unset values inherit from the organ's links.
struct ZoneParams {
  std::optional<double> mass, radius, ks, kd, cohesion, lj_m, lj_n, lj_e, drag;
};

/// A material zone of an organ: a layer, a region given by an implicit shape, or the inside of a
/// sub-surface: a mesh (`surface`) or the closed contours of an RTSTRUCT ROI (`rtstruct` + `roi`;
/// a tumour in a lung). Later zones override earlier ones.
struct ZoneConfig {
  std::string name;
  enum class Kind { kLayer, kShape, kSurface };
  Kind kind = Kind::kLayer;
  std::string layer;                                   ///< layer name or index
  std::string shape;                                   ///< implicit shape spec
  Isometry3 pose = Isometry3::Identity();              ///< placement of the shape / surface
  std::string surface_file;                            ///< resolved path
  LengthUnit surface_units = LengthUnit::kMillimetre;  ///< unit of surface_file (`units`)
  /// kSurface from an RTSTRUCT: the resolved path of the file and the ROI (its CLOSED_PLANAR
  /// contours, closed by ContourBoundary); empty surface_file then.
  std::string rtstruct_file;
  std::string roi;
  ZoneParams params;
};

/// How an organ's particles are linked during animation.
enum class LinkMode { kSprings, kLennardJones };

struct LinkConfig {
  LinkMode mode = LinkMode::kLennardJones;
  // springs (MODEL.md: f_1 = [ks (r - l) + kd (w . u)] u), fracture when (r - l) / l > cohesion
  std::optional<double> ks;  ///< [N/m] (unset: the pair's LJ stiffness e m n / r0^2)
  double kd = 0.0;           ///< [N s/m]
  double cohesion = std::numeric_limits<double>::infinity();  ///< elongation threshold
  double link_range = 1.3;  ///< springs link pairs closer than link_range * (R_i + R_j)
  // generalized Lennard-Jones (MODEL.md), r0 = R_i + R_j
  std::optional<double> lj_m, lj_n, lj_e;  ///< override the layers' LJ (unset: layers' values)
  double cutoff = 1.8;                     ///< r_c / r0, force shifted to 0 at r_c
  double drag = 0.0;                       ///< viscous drag c [N s/m] per particle: f = -c v
};

/// A tracked point (tumour centre, fiducial): bound at rest to nearby particles.
struct TrackedPointConfig {
  std::string name;
  Vec3 position = Vec3::Zero();  ///< [m] at rest, patient frame
  std::string rtstruct_file;     ///< the RTSTRUCT the position came from (empty: given)
  std::string roi;               ///< its point ROI
};

/// Organ surface output.
struct SurfaceConfig {
  int k = 4;                   ///< skin particles each vertex is bound to
  double power = 1.0;          ///< inverse-distance weight exponent
  double resolution = 0.0;     ///< [m] display mesh edge for implicit boundaries (0: auto)
  bool implicit = false;       ///< also polygonise an implicit surface from the particles
  double implicit_cell = 0.0;  ///< [m] marching-cubes cell (0: min particle radius)
  /// Display of the surface (rviz markers): RGB in [0, 1] (empty: the node's palette) and
  /// opacity in [0, 1] (negative: the node's marker_surface_alpha). A translucent outer organ
  /// (the body) lets the inner ones be seen.
  std::optional<Vec3> color;
  double alpha = -1.0;
  bool particle_markers = true;  ///< draw the organ's particles in rviz (markers) too
};

/// How an organ's boundary is filled (the `fill` key; default `reconstruct`).
enum class FillMode {
  kLattice,      ///< `lattice`: fcc lattice per layer band (recon/organ_builder.hpp)
  kReconstruct,  ///< `reconstruct`: recon's layered reconstruction (the paper's algorithm)
};

/// Sliding attachment of an organ to obstacles (the `attach` key): the pleura that keeps a lung
/// against the chest wall and the diaphragm, the fascia of a body wall on the rib cage. Each of
/// the organ's particles whose rest position is within its radius plus `band` of a listed
/// obstacle's surface (the obstacle at rest, t = 0) is held at that rest distance d0 (at least
/// its radius) from the obstacle's current surface by a normal spring: f = -stiffness (d - d0) n -
/// damping (v_rel . n) n, n the obstacle's outward normal, the gap d - d0 capped at +- the
/// particle's radius (the pull of a particle torn farther away stops growing). There is no
/// tangential force: the organ slides along the obstacle and does not detach from it.
struct AttachConfig {
  std::vector<std::string> obstacles;  ///< obstacle names (empty: no attachment)
  double stiffness = 0.0;              ///< [N/m] per attached particle
  double damping = 0.0;                ///< [N s/m] on the normal relative velocity
  double band = 0.0;                   ///< [m] attached when d0 <= radius + band at rest
  /// @throw ConfigError naming `what`.attach.<field> for a stiffness <= 0 (with obstacles), a
  /// negative damping or band, or a non-finite value.
  void validate(const std::string& what) const;
};

/// One organ.
struct OrganConfig {
  std::string name;
  // boundary source: exactly one of shape / mesh / rtstruct (+ roi) / model
  std::string shape;                                ///< implicit shape spec
  std::string mesh_file;                            ///< resolved path
  LengthUnit mesh_units = LengthUnit::kMillimetre;  ///< unit of mesh_file (`units`)
  /// A DICOM RTSTRUCT (resolved path) and the ROI whose CLOSED_PLANAR contours (mm, patient
  /// frame) are the boundary, closed by shape-based interpolation (ContourBoundary).
  std::string rtstruct_file;
  std::string roi;
  std::string model_file;                  ///< saved reconstruction (recon's format)
  Isometry3 pose = Isometry3::Identity();  ///< placement of the boundary
  FillMode fill = FillMode::kReconstruct;
  double density = 1060.0;  ///< [kg/m^3] for layers without density/mass
  double precision = 0.0;   ///< [m] skin radius of the default layers (no layers)
  /// `fill: reconstruct`: smallest edge particle / skin radius (ReconstructionOptions; 1 = none)
  double edge_radius_ratio = 0.25;
  std::vector<LayerConfig> layers;  ///< innermost first; empty: defaults from precision
  int relax_steps = 0;              ///< damped relaxation steps before t = 0 (LJ organs)
  double fill_grow_time = 0.1;      ///< [s] growth time of particles added by filling
  /// [Pa] bulk modulus K of the organ as a whole: a global volume constraint C = V - V0 on its
  /// bound surface mesh with compliance V0 / K (xpbd), or the pressure p = K (V0 - V) / V0 on the
  /// skin (explicit schemes). 0 = no volume term. V0 follows the organ's mass when filled/emptied.
  double bulk_modulus = 0.0;
  std::uint64_t seed = 1;
  Vec3 initial_velocity = Vec3::Zero();  ///< [m/s]
  LinkConfig links;
  std::vector<ZoneConfig> zones;
  std::vector<TrackedPointConfig> tracked_points;
  SurfaceConfig surface;
  AttachConfig attach;
};

/// Time stepping of the World: the paper's explicit schemes (engine/integrators.hpp) or the
/// large-step XPBD solver (anim/xpbd_solver.hpp).
enum class IntegratorMethod { kExplicitEuler, kSemiImplicitEuler, kVelocityVerlet, kRk4, kXpbd };
/// "explicit_euler", "semi_implicit_euler", "velocity_verlet", "rk4", "xpbd".
const char* integratorMethodName(IntegratorMethod method);
/// The inverse of integratorMethodName(). @throw ConfigError listing the valid names.
IntegratorMethod integratorMethodFromName(const std::string& name);

struct IntegratorConfig {
  IntegratorMethod method = IntegratorMethod::kSemiImplicitEuler;
  double dt = 1e-4;  ///< [s]
  /// xpbd only: sub-steps per step, one constraint iteration each (Macklin et al. 2019, "Small
  /// steps"); the sub-step is dt / substeps.
  int substeps = 40;
  /// A refused step is retried with 2, 4, ... sub-steps up to this. Springs stiffer than dt
  /// allows (dt >= 2 sqrt(m / k) by Gershgorin's bound, see stableTimeStep()) are sub-stepped from
  /// the start; a scene needing more sub-steps than this is refused.
  int max_substeps = 16;
  double max_speed = 50.0;  ///< [m/s] a faster particle is a blow-up
  int threads = 1;
};

/// Contact between particles of different organs: repulsive-only LJ (cut at r0), they slide.
struct ContactConfig {
  double e = 1e-4;  ///< [J]
  double m = 12.0, n = 6.0;
  /// Per-particle candidate obstacles (anim/obstacle_broad_phase.hpp). The results are the same
  /// either way; false asks every obstacle for every particle (the reference of the checks).
  bool broad_phase = true;
  /// At start, a model particle whose sphere crosses an obstacle's wall (its centre outside, the
  /// organ's boundary and the obstacle overlapping by less than a radius) is moved out before the
  /// links take their rest lengths, so that the rest state is at equilibrium with the walls. Off
  /// by default: the rest state then depends on the obstacles' start placement, which a
  /// calibration may fit.
  bool project_rest = false;
};

/// A timed action of the scene (the paper's filling and emptying): at `time`, add or remove
/// `count` particles of `organ` within `region_radius` of `where` (World::addParticles /
/// removeParticles).
struct EventConfig {
  enum class Type { kAddParticles, kRemoveParticles };
  Type type = Type::kAddParticles;
  double time = 0.0;  ///< [s]
  std::string organ;
  Vec3 where = Vec3::Zero();    ///< [m]
  double region_radius = 0.01;  ///< [m]
  int count = 1;
};

struct OutputConfig {
  double interval = 0.01;  ///< [s] between CSV rows
  std::string csv;         ///< resolved path ("" = none unless --out)
};

/// A planning target (the scene's `targets` key): a zone of an organ that has a surface (`shape`
/// or `surface`), or a set of tracked points of that organ (its own `tracked_points` or the
/// scene's). Exactly one of `zone` / `tracked_points` (planning/target.hpp tracks it).
struct TargetConfig {
  std::string name;
  std::string organ;                        ///< organ carrying the target
  std::string zone;                         ///< zone name (empty: a point target)
  std::vector<std::string> tracked_points;  ///< tracked point names (empty: a zone target)
};

struct SceneConfig {
  std::string source = "<string>";  ///< file name used in error messages
  /// Directory that relative paths of the scene resolve against (the scene file's directory),
  /// also those of a driver set later (World::setRespiration: a trace `file`).
  std::string base_dir = ".";
  std::string name;
  double duration = 1.0;        ///< [s]
  Vec3 gravity = Vec3::Zero();  ///< [m/s^2]
  IntegratorConfig integrator;
  RespirationConfig respiration;
  ContactConfig contact;
  OutputConfig output;
  std::vector<OrganConfig> organs;
  std::vector<ObstacleConfig> obstacles;
  std::vector<EventConfig> events;  ///< sorted by time
  /// Tracked points of the scene (`tracked_points` at the top level): each is bound to every
  /// organ whose rest boundary contains it (World: ConfigError when none does).
  std::vector<TrackedPointConfig> tracked_points;
  /// Planning targets, in config order (names unique).
  std::vector<TargetConfig> targets;
  /// Total particles of the world (every organ, after reconstruction and after every
  /// add_particles event or call): LimitExceeded beyond it.
  std::size_t max_particles = 2000000;

  /// Ranges and consistency (unique names, ...). @throw ConfigError naming the key.
  void validate() const;
};

/// Load and validate a scene file; relative paths inside are resolved against its directory.
/// @throw ConfigError (bad key, with file and key path), ParseError (not YAML),
///        Error(kFileNotFound) when the file does not exist or cannot be opened.
SceneConfig loadScene(const std::string& path);

/// Parse scene YAML text. `source` names it in messages; `base_dir` resolves relative paths.
SceneConfig parseScene(const std::string& yaml_text, const std::string& source = "<string>",
                       const std::string& base_dir = ".");

/// Parse a layer file, a YAML map `{layers: [...]}` whose entries have the keys of an organ's
/// `layers` (LayerConfig; the same reader). `source` names it in messages.
/// @throw ParseError ("malformed YAML"), ConfigError naming the key path ("layers[0].radius").
std::vector<LayerConfig> parseLayerConfigs(const std::string& yaml_text,
                                           const std::string& source = "layers");

/// The `type` word of an obstacle type ("plane", ...).
const char* obstacleTypeName(ObstacleConfig::Type type);
/// The `fill` word of a fill mode ("lattice", "reconstruct").
const char* fillModeName(FillMode fill);

/// Parse the YAML of an obstacle's `motion` key alone (World::setObstacleMotion).
MotionConfig parseMotion(const std::string& yaml_text, const std::string& base_dir = ".");
/// Parse the YAML of the `respiration` key alone (World::setRespiration).
RespirationConfig parseRespiration(const std::string& yaml_text, const std::string& base_dir = ".");

/// Multiply the particle count of every organ by about `factor` (> 0) at the same material:
/// radii / factor^(1/3), masses / factor, ks / factor^(1/3), kd / factor^(2/3), LJ e / factor,
/// drag / factor (same damping rate c/m), attach stiffness and damping / factor^(2/3) (per unit
/// area), attach band / factor^(1/3), dt / factor^(1/3). Used for benchmarks (`organ_tool simulate
/// --scale`).
void scaleSceneResolution(SceneConfig* scene, double factor);

/// Pose helper: position + roll/pitch/yaw [rad] (fixed axes x, y, z: R = Rz(yaw) Ry(pitch)
/// Rx(roll)).
Isometry3 makePose(const Vec3& position, const Vec3& rpy);

}  // namespace core
}  // namespace particle_organ_model
