// World::Impl: the World's private state, shared by the files that implement it (not
// installed; include it only from src/core/anim/world*.cpp):
//   world.cpp            the public API (world.hpp), forwarding to the Impl
//   world_build.cpp      construction, the rest state, compaction, replacing and placing organs
//   world_materials.cpp  materials per organ, layer and zone; the pair law; the neighbour list
//   world_contact.cpp    obstacles, the broad phase, contact projection, attachments
//   world_step.cpp       the step: forces, xpbd, sub-stepping and roll-back, stability limits
//   world_filling.cpp    filling and emptying
//   world_metrics.cpp    surfaces, components and metrics of an organ
//   world_file.cpp       World::save / World::load
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "particle_organ_model/core/anim/attachment.hpp"
#include "particle_organ_model/core/anim/motion.hpp"
#include "particle_organ_model/core/anim/obstacle.hpp"
#include "particle_organ_model/core/anim/obstacle_broad_phase.hpp"
#include "particle_organ_model/core/anim/organ_placement.hpp"
#include "particle_organ_model/core/anim/surface_binding.hpp"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/anim/xpbd_solver.hpp"
#include "particle_organ_model/core/common/parallel.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/engine/integrators.hpp"
#include "particle_organ_model/core/engine/lennard_jones.hpp"
#include "particle_organ_model/core/engine/neighbor_search.hpp"
#include "particle_organ_model/core/engine/particle_set.hpp"
#include "particle_organ_model/core/engine/spring.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"

namespace particle_organ_model {
namespace core {

/// The shape of an obstacle of the scene; with `cull`, mesh and shape obstacles get a cull grid
/// (both contact paths ask distanceWithin(x, R): exact within R, a cheap lower bound beyond)
/// and their contact grid (`contact_grid`). @throw ConfigError for a grid above its max_nodes.
std::shared_ptr<const ObstacleShape> makeObstacleShape(const ObstacleConfig& c, bool cull,
                                                       const SceneConfig& scene);

struct World::Impl {
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  /// Cutoff of a repulsive-only LJ law (contact between organs, anti-overlap in spring organs):
  /// just beyond r0, where the generalized LJ force is zero, so only the repulsive branch acts.
  static constexpr double kRepulsiveCutoff = 1.0 + 1e-9;
  /// Spring organs: the anti-overlap repulsion starts at this fraction of R_i + R_j (a lattice
  /// fill's pairs rest at 1), or at kRestPairMargin times the organ's closest pair at rest when
  /// that is closer (a layered fill's refinement leaves pairs at 0.7), so that it never pushes on
  /// the rest state (springRepulsionScale()).
  static constexpr double kSpringRepulsionScale = 0.85;
  static constexpr double kRestPairMargin = 0.95;
  /// ... but not below this fraction (a near-duplicate pair must not switch the law off).
  static constexpr double kRestPairFloor = 0.5;
  /// xpbd, LJ organs: pairs closer than this times r0 are pushed apart by a constraint, so that the
  /// explicit LJ force inside a sub-step never meets the stiff core of the law (r << r0), e.g. at
  /// particles added by filling.
  static constexpr double kLjContactScale = 0.9;
  static constexpr double kLjStiffCoreM = 8.0;
  /// LJ organs: two particles closer than this times r0 are linked for the component count.
  static constexpr double kContactLinkFactor = 1.25;
  /// The explicit limit from a power-iteration estimate of w_max^2 uses this factor times it.
  static constexpr double kStiffnessSafety = 1.25;

  /// Material of one (organ, layer, zone) combination.
  struct Material {
    int organ = 0;
    int layer = 0;
    int zone = -1;  // configured zone, -1 = layer only
    double lj_m = 12, lj_n = 6, lj_e = 1e-4;
    double radius = 0;  // of the layer, for the default spring stiffness
    double ks = 0, kd = 0, cohesion = kInf, drag = 0;
    std::optional<double> radius_override, mass_override;
  };

  struct Growing {
    Index particle;
    double target;
  };

  struct OrganRuntime {
    OrganConfig config;
    OrganReconstruction rec;
    std::vector<BoundaryPtr> zone_boundaries;  // per configured zone (null for layer zones)
    TriangleMesh rest_surface;
    double rest_volume = 0.0;
    double rest_mass = 0.0;  // [kg] of the particles at rest (the volume target follows the mass)
    SurfaceBinding surface;
    SurfaceBinding tracked;
    std::vector<std::string> tracked_names;
    int broken = 0;
    /// min |p_i - p_j| / (R_i + R_j) over the organ's pairs within its link range at rest
    double closest_rest_ratio = kInf;
    bool empty() const { return rec.particles.empty(); }
  };

  /// Holds a thread pool; copies get their own (empty, made on demand).
  struct PoolHolder {
    int threads = 1;
    mutable std::unique_ptr<ThreadPool> pool;
    PoolHolder() = default;
    PoolHolder(const PoolHolder& o) : threads(o.threads) {}
    PoolHolder& operator=(const PoolHolder& o) {
      threads = o.threads;
      pool.reset();
      return *this;
    }
    ThreadPool* get() const {
      if (threads <= 1) return nullptr;
      if (!pool || pool->threads() != threads) pool = std::make_unique<ThreadPool>(threads);
      return pool.get();
    }
    /// f(i) for every i in [0, n), on the pool's fixed chunks (serial below 2048 items).
    template <class F>
    void forEach(std::size_t n, F&& f) const {
      parallelChunks(get(), n, 2048, [&](std::size_t b, std::size_t e, int) {
        for (std::size_t i = b; i < e; ++i) f(i);
      });
    }
  };

  // ---- state
  SceneConfig scene;
  ParticleSet ps;
  std::vector<Vec3> rest;
  std::vector<double> drag;
  std::vector<OrganRuntime> organs;
  std::vector<Obstacle> obstacles;
  RespirationSignal respiration;
  // Live respiration input (feedRespiration): samples at least 1 ns apart (the live signal keeps
  // increasing times only); with a rate limit [1/s] the amplitude given to the signal approaches
  // the newest sample by at most rate * dt per step.
  double respiration_rate = 0.0;
  double live_time = -1.0;    // [s] time of the latest sample given to the signal
  double live_applied = 0.0;  // latest amplitude given to the signal
  double live_target = 0.0;   // newest amplitude fed
  bool live_pending = false;  // the target is not reached yet
  SpringNetwork springs;
  /// Scratch of the spring forces and fracture test on the pool (kept across steps).
  SpringForceWorkspace spring_work;
  std::vector<Material> materials;
  std::optional<LennardJones> lj;
  mutable std::optional<NeighborSearch> ns;
  /// The full form of ns for the xpbd step's LJ forces.
  SymmetricNeighbors lj_full;
  /// The xpbd step's spring colouring, kept while the network is unchanged (springKey()).
  std::vector<std::vector<std::size_t>> spring_colours;
  std::uint64_t spring_colours_key = 0;
  /// The xpbd step's scratch buffers, kept across steps.
  XpbdWorkspace xpbd_work;
  std::vector<Growing> growing;
  std::optional<Integrator> integ;
  PoolHolder pool;
  double time = 0.0;
  double obstacle_time = -1.0;
  /// NaN: not evaluated for the current state (an explicit step does not evaluate its end
  /// forces; potentialEnergyNow() does when asked).
  double pe = 0.0;
  double h_current = 0.0;  // step of the running integrator step (friction cap)
  std::size_t steps = 0;
  std::size_t next_event = 0;
  OrganPlacementOptions placement;  // how replaceOrgan places a new model
  PlacementResult last_placement;
  // Stability limit of the springs (stableTimeStep) and the organ of the stiffest particle;
  // negative = to be recomputed (after the springs or the particles changed).
  mutable double spring_dt_limit = -1.0;
  mutable int stiffest_organ = -1;
  /// Sliding attachments (OrganConfig::attach), sorted by particle, with their per-particle
  /// ranges attach_begin[i] .. attach_begin[i + 1]; rebuilt from the rest state when stale.
  mutable std::vector<Attachment> attachments;
  /// Per-particle candidate obstacles of the contact loops (the same contacts as asking all).
  ObstacleBroadPhase broad_phase;
  std::size_t broad_phase_n = static_cast<std::size_t>(-1);  // particle count of its options
  mutable std::vector<std::size_t> attach_begin;
  mutable std::vector<Obstacle> attach_rest;  // the obstacles at rest when first attached
  mutable bool attach_stale = true;
  mutable double attach_dt_limit = -1.0;  // attachmentStepLimit(); negative: to be computed
  std::vector<double> attach_energy;      // per particle, summed in order (the same for any pool)

  bool xpbd() const { return scene.integrator.method == IntegratorMethod::kXpbd; }

  struct Snapshot {
    ParticleSet ps;
    std::vector<Vec3> rest;
    std::vector<double> drag;
    SpringNetwork springs;
    std::vector<int> broken;
    std::vector<Growing> growing;
    double time, pe;
    std::size_t steps;
  };

  Impl(const Impl&) = default;
  Impl& operator=(const Impl&) = default;
  Impl& operator=(Impl&&) = default;

  // ---- world_build.cpp: construction and the rest state
  Impl(const SceneConfig& s, bool do_reconstruct, const Progress& progress);
  /// LimitExceeded when the world would hold more than scene.max_particles particles.
  void requireParticleLimit(std::size_t total, const std::string& what) const;
  int organIndex(const std::string& name) const;
  int obstacleIndex(const std::string& name) const;
  bool anyLennardJonesOrgan() const;
  std::vector<Index> organParticles(int organ) const;
  std::vector<Index> skinParticles(int organ) const;
  /// Append the rest particles of organ k (its reconstruction), links and bindings.
  void appendOrgan(int k);
  /// The organ's rest boundary contains p (its boundary, else the winding number of its surface).
  static bool organContains(const OrganRuntime& o, const Vec3& p);
  void bindOrgan(int k);
  /// Rebuild the whole particle system from every organ's rest model.
  void rebuildAll();
  /// Damped relaxation of the organs alone (no obstacles, no gravity) before t = 0; the result
  /// becomes the rest state (positions, bindings).
  void relax();
  /// Remove particles (keep[i] false), keeping springs, bindings and growth lists consistent.
  void compact(const std::vector<bool>& keep);
  void replaceOrgan(int k, const OrganReconstruction& r);
  /// The new model of organ k (just appended) against the other organs and the obstacles at their
  /// current placement (organ_placement.hpp): by replaceOrgan, relaxed (the relaxed positions
  /// become its model and rest state) or refused (InvalidArgument). At the start (`at_start`),
  /// only a model that lies inside (more than max_overlap_fraction of its particles overlap) is
  /// refused (ConfigError); a shallower overlap is left to the contacts as before, since a driven
  /// obstacle's start position may be a parameter (a calibration's travel) that a relaxation would
  /// bake into the rest state. @return true when it was relaxed.
  bool placeNewOrgan(int k, bool at_start = false);

  // ---- world_materials.cpp: materials
  Material resolveMaterial(int organ, int layer, int zone) const;
  /// The anti-overlap scale of spring organ k: min(kSpringRepulsionScale, max(kRestPairFloor,
  /// kRestPairMargin x its closest pair at rest)).
  double springRepulsionScale(int k) const;
  int materialIndex(int organ, int layer, int zone);
  /// The configured zone of a particle at rest position p in layer `layer` (-1: none).
  int zoneOf(int organ, int layer, const Vec3& p) const;
  /// Model particle i of organ k against its layer: radius / the layer's radius, below 1 for
  /// an edge particle of the fill (docs/recon.md), 1 otherwise. A zone's radius and mass
  /// overrides are scaled by it and its cube, so that an edge particle stays inside.
  double edgeScale(int organ, std::size_t i) const;
  void rebuildLennardJones();
  void rebuildNeighbors();

  // ---- world_contact.cpp: obstacles, contact and attachments
  void updateObstacles(double t);
  /// The attachments of the rest state (OrganConfig::attach): every particle of an attached
  /// organ within its radius plus `band` of a listed obstacle's surface, the obstacle at rest.
  void ensureAttachments() const;
  /// Every particle's attachment forces; @return their energy [J], summed in particle order.
  double applyAttachments(ParticleSet& p);
  /// The attachments' explicit limit min 2 sqrt(m_i / sum k) [s] (inf without any), kept while
  /// they are unchanged.
  double attachmentStepLimit() const;
  /// The broad phase before a pass over n particles: its margin half the smallest radius, its
  /// tolerance four times the largest contact-grid tolerance.
  void prepareBroadPhase(std::size_t n);
  /// Projection out of every obstacle and the velocity response (after an accepted step).
  void resolveContacts();
  /// A copy of the obstacles placed as at t = 0 (end-exhale, each at a(-lag)).
  std::vector<Obstacle> obstaclesAtRest() const;
  /// contact.project_rest: moves organ k's model particles (organs[k].rec) whose sphere (of the
  /// radius the World gives them: their zone's when it sets one) crosses a wall of `walls`, the
  /// centre outside (0 < d < R), out of it (two passes). @return how many moved; *deepest = the
  /// largest move [m] (kept when larger).
  int projectRestOutOfObstacles(int k, const std::vector<Obstacle>& walls, double* deepest);

  // ---- world_step.cpp: the step
  /// Time step limit of the springs: 2 / w_max with the block Gershgorin bound on M^-1 K at the
  /// positions where it is computed (the rest state after a build, a replace or a removal),
  /// w_max^2 <= max_i (lambda_max(sum ks e e^T) + sum ks to free partners) / m_i
  /// (stableTimeStepBlocks). An upper bound of the true w_max there, so the limit is
  /// conservative. The LJ links are not counted (their stiffness depends on the configuration); a
  /// blow-up of theirs, or of springs stretched far from rest, is caught by the speed limit and
  /// sub-stepped.
  double springStepLimit() const;
  /// Sub-steps the springs need from the start of every step (a power of two, 1 when dt is below
  /// their limit); when it exceeds max_substeps, `why` says so.
  int firstSubsteps(std::string* why) const;
  /// The volume term of organ k (bulk_modulus > 0 and a bound surface), or none. Its target
  /// follows the organ's mass (filling raises it, emptying lowers it).
  std::optional<XpbdVolume> volumeTerm(int k) const;
  std::vector<XpbdVolume> volumeTerms() const;
  /// Explicit schemes: the pressure p = K (V_target - V) / |V0| of every volume term, as the
  /// force p grad V (energy K (V - V_target)^2 / (2 |V0|)). @return that energy [J].
  double applyPressure(ParticleSet& p) const;
  /// Every force of the explicit schemes on p at time t (links, gravity, volume terms,
  /// attachments, drag, obstacle contact), added to p.force. @return their potential energy [J].
  double forces(ParticleSet& p, double t);
  /// The potential energy of the current state (so that totalEnergy() is right before the first
  /// step); the forces are left cleared.
  void refreshPotentialEnergy();
  /// The potential energy of the current state, evaluated now when the last step did not:
  /// the forces on a copy of the particles, the neighbour lists restored afterwards, so that the
  /// simulation's own evaluations (and their bits) do not depend on whether this was asked.
  double potentialEnergyNow();
  /// A checksum of the spring network's topology (endpoints, broken flags) and the particle
  /// count: the colouring is redone when it changes.
  std::uint64_t springKey() const;
  /// One xpbd step of h; false (state restored) when refused. Sets pe.
  bool stepXpbd(double h, std::string* why);
  /// One integrator step of h; false (state restored by the integrator) when refused.
  bool stepOnce(double h, std::string* why);
  /// After an accepted step: contacts resolved, fracture, growth of filled particles.
  bool finishStep(double h);
  Snapshot snapshot() const;
  void restore(const Snapshot& s);
  void applyEvents();
  /// One step of integrator.dt: sub-stepped (2, 4, ... up to max_substeps) and rolled back when
  /// refused.
  StepReport step();
  /// Give the live signal a sample at the current time (at least 1 ns after the last).
  void pushLive(double amplitude, std::optional<double> phase);
  void forgetLiveInput();
  /// Before a step: the rate-limited amplitude moves towards the newest sample.
  void approachLiveTarget();

  // ---- world_filling.cpp: filling and emptying
  int addParticles(int k, const Vec3& where, double region, int count);
  int removeParticles(int k, const Vec3& where, double region, int count);

  // ---- world_metrics.cpp: outputs
  TriangleMesh deformedSurface(int k) const;
  int components(int k) const;
  OrganMetrics metrics(int k) const;
};

}  // namespace core
}  // namespace particle_organ_model
