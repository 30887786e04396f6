/// @file world.hpp
/// A World holds every organ of a scene (particles of all organs in one ParticleSet, tagged by
/// organ index), the obstacles and their drivers, the respiration signal and the integrator, and
/// advances them in time. It is not thread-safe: the node serialises access with its own mutex.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "particle_organ_model/core/anim/organ_placement.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/engine/particle_set.hpp"

namespace particle_organ_model {
namespace core {

struct SceneConfig;          // scene.hpp: the parsed, validated scene / patient config YAML
struct OrganReconstruction;  // reconstruction.hpp: a filled organ (particles, layers, report)
struct XpbdPhaseTimes;       // xpbd_solver.hpp: wall time per phase of the xpbd step

/// Metrics of one organ at the current time.
struct OrganMetrics {
  std::string name;
  Vec3 centroid = Vec3::Zero();   ///< [m], mean particle position
  double volume = 0.0;            ///< [m^3], volume enclosed by the deformed surface
  double rest_volume = 0.0;       ///< [m^3], the same at rest
  double volume_ratio = 1.0;      ///< volume / rest_volume
  double kinetic_energy = 0.0;    ///< [J]
  double max_displacement = 0.0;  ///< [m], largest particle displacement from rest
  int broken_springs = 0;         ///< springs broken since the last reset
  int components = 1;             ///< connected components of the link graph
  std::size_t particles = 0;
  std::map<std::string, Vec3> tracked_points;  ///< [m], name -> current position
};

/// One obstacle as shown and published.
struct ObstacleView {
  std::string name;
  std::string type;  ///< "plane", "sphere", "capsule", "box", "mesh"
  /// Current pose and scaling in the patient frame: a local point x_l is at
  /// scale .* (pose.linear() x_l) + pose.translation() (per axis of the patient frame).
  Isometry3 pose = Isometry3::Identity();
  Vec3 scale = Vec3::Ones();  ///< current scaling (chest wall expansion, dome flattening)
  TriangleMesh mesh;          ///< display mesh in the patient frame (already posed)
};

/// Outcome of one step or of advance().
struct StepReport {
  bool ok = true;
  int substeps = 1;       ///< > 1 when a step was rolled back and retried with sub-steps
  int refused_steps = 0;  ///< steps refused (NaN/Inf, blow-up) and rolled back
  std::string message;    ///< why, when a step was refused
};

class World {
 public:
  /// Build from a validated scene. Organs are reconstructed (or loaded from a saved model) here
  /// unless `reconstruct` is false (then they are empty until reconstructOrgan()).
  /// @param progress optional callback (organ name, fraction done [0,1], text) for long fills.
  /// @throw Error (ConfigError, ParseError, MeshDefect, ...) when the scene cannot be built.
  using Progress = std::function<void(const std::string&, double, const std::string&)>;
  explicit World(const SceneConfig& scene, bool reconstruct = true, Progress progress = {});
  ~World();
  World(const World&);  ///< deep copy (used to roll back and for snapshots)
  World& operator=(const World&);

  double time() const;  ///< simulated time [s]
  double dt() const;    ///< integrator step [s]

  /// Advance by one integrator step (with rollback and sub-steps on a refused step).
  StepReport step();
  /// Advance by `duration` [s] in steps of dt().
  StepReport advance(double duration);

  const ParticleSet& particles() const;
  std::vector<std::string> organNames() const;
  std::vector<OrganMetrics> metrics() const;
  /// Deformed surface of every organ, in the patient frame [m].
  std::vector<NamedMesh> surfaces() const;
  std::vector<ObstacleView> obstacles() const;

  /// Replace one organ's model by a new reconstruction (only on success: on throw, unchanged).
  /// With placementOptions().check, a model overlapping another organ or an obstacle (at their
  /// current positions) is relaxed against them first, the relaxed positions becoming its rest
  /// state, or refused when the relaxation cannot free it (organ_placement.hpp).
  /// @throw InvalidArgument naming the overlap (organ / obstacle, particles, depth in mm), or
  /// for an empty or invalid model; LimitExceeded above max_particles.
  void replaceOrgan(const std::string& organ, const OrganReconstruction& rec);
  /// How replaceOrgan places a new model (default: checked, relaxed or refused).
  /// @throw InvalidArgument for bad options
  void setPlacementOptions(const OrganPlacementOptions& options);
  const OrganPlacementOptions& placementOptions() const;
  /// What the placement of the last accepted replaceOrgan found and did (empty when none ran).
  const PlacementResult& lastPlacement() const;
  /// The current reconstruction of an organ (rest state).
  const OrganReconstruction& organReconstruction(const std::string& organ) const;

  /// Respiration: push a live surrogate sample (amplitude in the driver's units, normally
  /// [0,1] with 0 = exhale), or set the driver by YAML text of the scene's `respiration` key
  /// (a relative trace `file` resolves against the scene's directory, SceneConfig::base_dir).
  void pushRespirationSample(double time_s, double amplitude, std::optional<double> phase = {});
  /// @throw ConfigError for a bad driver, or one whose amplitude range takes an obstacle's
  ///        scale 1 + e a to 0 or below (the previous driver is kept).
  void setRespiration(const std::string& yaml_driver);
  /// Live input (the node's ~respiration_signal): a sample applied at the current simulated
  /// time; samples fed within one step go 1 ns apart (the live signal keeps increasing times
  /// only, so the newest wins). With a rate limit the amplitude given to the signal approaches
  /// the newest sample by at most rate * dt() before each step (a phase is applied at once): a
  /// signal that jumps moves the obstacles at a bounded speed instead of within one step, which
  /// would be refused as a blow-up again and again. setRespiration() and reset() forget the input.
  /// @throw InvalidArgument for a NaN/Inf amplitude or phase.
  void feedRespiration(double amplitude, std::optional<double> phase = {});
  /// [1/s] largest change of the live amplitude per second of simulated time; 0 = no limit.
  /// @throw InvalidArgument when negative or not finite.
  void setRespirationRateLimit(double rate);
  /// False while a rate-limited amplitude has not reached the newest sample yet.
  bool respirationInputSettled() const;
  double respirationAmplitude() const;  ///< current amplitude
  double respirationPhase() const;      ///< current phase [0,1)

  /// Obstacles: set a driver (YAML text of an obstacle's `motion` key) or an external pose.
  /// @throw NotFound for an unknown obstacle name, ConfigError for a bad driver.
  void setObstacleMotion(const std::string& obstacle, const std::string& yaml_motion);
  void setObstaclePose(const std::string& obstacle, const Isometry3& pose);

  /// Filling and emptying. @return the number of particles added / removed.
  int addParticles(const std::string& organ, const Vec3& where, double region_radius, int count);
  int removeParticles(const std::string& organ, const Vec3& where, double region_radius, int count);

  /// Back to the rest state of every organ; time to zero; a live respiration driver restarts
  /// from its baseline without samples.
  void reset();

  void save(const std::string& path) const;  ///< every organ's model (native format)
  /// Replace the models (validated like any input; the saved rest models are taken together, with
  /// no placement check).
  void load(const std::string& path);

  /// The scene this world was built from.
  const SceneConfig& scene() const;
  /// Potential energy [J] of the conservative forces (LJ, springs, gravity, organ pressure) in
  /// the current state. After an explicit step it is evaluated when first asked (one force
  /// evaluation on a copy of the particles: the steps do not evaluate the forces at their end).
  double potentialEnergy() const;
  /// Kinetic + potential energy [J].
  double totalEnergy() const;
  /// Metrics of one organ. @throw NotFound.
  OrganMetrics organMetrics(const std::string& organ) const;
  /// Implicit surfaces polygonised from the particles (sum of per-particle kernels, see
  /// particle_surface.hpp) of the organs whose `surface.implicit` is set, or of every organ when
  /// `all_organs`. Patient frame [m].
  std::vector<NamedMesh> implicitSurfaces(bool all_organs = false) const;
  /// Rest position of every particle (same order as particles()).
  const std::vector<Vec3>& restPositions() const;
  /// Integrator steps taken since construction / reset.
  std::size_t stepCount() const;
  /// Time step limit of the spring links [s] (+inf without springs): a bound from below of the
  /// explicit schemes' stability limit 2 / w_max; dt at or above it is sub-stepped from the start
  /// (see docs/anim.md).
  double springStepLimit() const;
  /// Worker threads for the forces (>= 1).
  void setThreads(int threads);
  /// Sum the wall time of each phase of the xpbd step from now on (on) or stop (off).
  void setTimeXpbdPhases(bool on);
  /// The phase times summed while timing was on (integrator.method xpbd).
  const XpbdPhaseTimes& xpbdPhaseTimes() const;
  /// Particles added by addParticles() start at 0.3 of their radius and grow to it linearly in
  /// this time (default of the organ key `fill_grow_time`), so the skin is pushed out smoothly.
  static constexpr double kFillGrowTime = 0.1;  ///< [s]

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace core
}  // namespace particle_organ_model
