// The World: every organ's particles in one ParticleSet, their links (springs or generalized LJ,
// per-zone parameters), contact between organs (repulsive-only LJ), obstacles with drivers and
// the MODEL.md contact law, the respiration signal, filling/emptying, fracture, deformed and
// implicit surfaces, metrics, and step refusal with sub-stepping.
#include "particle_organ_model/core/anim/world.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "particle_organ_model/core/anim/attachment.hpp"
#include "particle_organ_model/core/anim/motion.hpp"
#include "particle_organ_model/core/anim/obstacle.hpp"
#include "particle_organ_model/core/anim/obstacle_broad_phase.hpp"
#include "particle_organ_model/core/anim/particle_surface.hpp"
#include "particle_organ_model/core/anim/surface_binding.hpp"
#include "particle_organ_model/core/anim/xpbd_solver.hpp"
#include "particle_organ_model/core/common/bounded_read.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/common/parallel.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/engine/external_forces.hpp"
#include "particle_organ_model/core/engine/integrators.hpp"
#include "particle_organ_model/core/engine/lennard_jones.hpp"
#include "particle_organ_model/core/engine/neighbor_search.hpp"
#include "particle_organ_model/core/engine/particle_ops.hpp"
#include "particle_organ_model/core/engine/spring.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"
#include "particle_organ_model/core/recon/model_io.hpp"
#include "particle_organ_model/core/recon/organ_builder.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

namespace particle_organ_model {
namespace core {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
/// Cutoff of a repulsive-only LJ law (contact between organs, anti-overlap in spring organs):
/// just beyond r0, where the generalized LJ force is zero, so only the repulsive branch acts.
constexpr double kRepulsiveCutoff = 1.0 + 1e-9;
/// Spring organs: the anti-overlap repulsion starts at this fraction of R_i + R_j, below every
/// rest length of a fresh reconstruction, so it does not disturb the rest state.
constexpr double kSpringRepulsionScale = 0.85;
/// xpbd, LJ organs: pairs closer than this times r0 are pushed apart by a constraint, so that the
/// explicit LJ force inside a sub-step never meets the stiff core of the law (r << r0), e.g. at
/// particles added by filling.
constexpr double kLjContactScale = 0.9;
constexpr double kLjStiffCoreM = 8.0;
/// LJ organs: two particles closer than this times r0 are linked for the component count.
constexpr double kContactLinkFactor = 1.25;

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

/// Spacing [m] of a mesh or shape obstacle's cull grid: 48 cells along its longest side, at
/// least 1 mm (about 10^5 nodes for a compact solid).
double cullSpacing(const Boundary& b) {
  const Vec3 size = b.bounds().size();
  return std::max(size.maxCoeff() / 48.0, 1e-3);
}

/// The contact grid of a mesh or shape obstacle (null when `contact_grid` is 0): its band covers
/// 1.05 x the largest particle radius the scene configures (layers and zones; 0.02 m when it sets
/// none) in the obstacle's local frame (divided by the smallest scale its driver reaches), so
/// that a particle in contact is answered from the grid; larger ones ask exactly.
std::unique_ptr<ContactGridOptions> contactGridOptions(const ObstacleConfig& c,
                                                       const SceneConfig& scene) {
  if (!(c.contact_grid > 0.0)) return nullptr;
  double r = 0.0;
  for (const OrganConfig& o : scene.organs) {
    for (const LayerConfig& l : o.layers) r = std::max(r, l.radius);
    for (const ZoneConfig& z : o.zones)
      if (z.params.radius) r = std::max(r, *z.params.radius);
  }
  auto go = std::make_unique<ContactGridOptions>();
  go->spacing = c.contact_grid;
  go->tolerance = c.contact_tolerance;
  go->band =
      (r > 0.0 ? 1.05 * r : 0.02) / c.motion.smallestScale(scene.respiration.amplitudeRange());
  const unsigned hw = std::thread::hardware_concurrency();
  go->threads =
      std::max(scene.integrator.threads, static_cast<int>(std::min(2u, std::max(hw, 1u))));
  go->threads = std::min(go->threads, 256);
  return go;
}

/// The shape of a mesh or shape obstacle, with its contact grid; a grid too large for its
/// max_nodes is a ConfigError naming `contact_grid`.
std::shared_ptr<const ObstacleShape> boundaryShape(BoundaryPtr b, const char* type, double cull,
                                                   const ObstacleConfig& c,
                                                   const SceneConfig& scene) {
  const auto go = contactGridOptions(c, scene);
  try {
    return std::make_shared<BoundaryShape>(std::move(b), type, 0.0, cull, go.get());
  } catch (const LimitExceeded& e) {
    throw ConfigError("obstacle '" + c.name + "': contact_grid " + std::to_string(c.contact_grid) +
                      " m is too fine for this obstacle (" + e.what() +
                      "); use a larger spacing, or 0 for exact queries");
  }
}

/// @param cull with a cull grid for mesh and shape obstacles (both contact paths ask
///        distanceWithin(x, R): exact within R, a cheap lower bound beyond).
std::shared_ptr<const ObstacleShape> makeObstacleShape(const ObstacleConfig& c, bool cull,
                                                       const SceneConfig& scene) {
  if (c.type == ObstacleConfig::Type::kPlane) return std::make_shared<PlaneShape>(c.normal, c.size);
  if (c.type == ObstacleConfig::Type::kSphere) return std::make_shared<SphereShape>(c.radius);
  if (c.type == ObstacleConfig::Type::kCapsule)
    return std::make_shared<CapsuleShape>(c.radius, c.length);
  if (c.type == ObstacleConfig::Type::kBox) return std::make_shared<BoxShape>(c.half_extents);
  if (c.type == ObstacleConfig::Type::kShape) {
    BoundaryPtr b = parseShape(c.shape);
    const double h = cull ? cullSpacing(*b) : 0.0;
    return boundaryShape(std::move(b), "shape", h, c, scene);
  }
  if (c.type == ObstacleConfig::Type::kMesh) {
    MeshLoadOptions lo;
    lo.read.units = c.mesh_units;
    BoundaryPtr b = MeshBoundary::load(c.mesh_file, lo);
    const double h = cull ? cullSpacing(*b) : 0.0;
    return boundaryShape(std::move(b), "mesh", h, c, scene);
  }
  throw ConfigError("obstacle '" + c.name + "': unknown type '" + obstacleTypeName(c.type) + "'");
}

}  // namespace

// =============================================================================================
struct World::Impl {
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

  // ------------------------------------------------------------------ construction
  Impl(const SceneConfig& s, bool do_reconstruct, const Progress& progress)
      : scene(s), respiration(s.respiration) {
    scene.validate();
    pool.threads = scene.integrator.threads;
    for (const auto& oc : scene.obstacles)
      obstacles.emplace_back(oc, makeObstacleShape(oc, true, scene));
    for (std::size_t k = 0; k < scene.organs.size(); ++k) {
      OrganRuntime o;
      o.config = scene.organs[k];
      for (const auto& z : o.config.zones)
        o.zone_boundaries.push_back(z.kind == ZoneConfig::Kind::kLayer ? nullptr
                                                                       : makeZoneBoundary(z));
      if (do_reconstruct) {
        const std::string name = o.config.name;
        ReconstructionCallback cb;
        if (progress)
          cb = [&](const ReconstructionProgress& p) {
            progress(
                name, p.fraction,
                p.layer_name + " " + p.phase + " (" + std::to_string(p.particles) + " particles)");
          };
        if (progress) progress(name, 0.0, "building");
        o.rec = buildOrganModel(o.config, scene.integrator.threads, cb);
        if (progress) progress(name, 1.0, std::to_string(o.rec.particles.size()) + " particles");
      }
      organs.push_back(std::move(o));
    }
    rebuildAll();
    if (do_reconstruct) {
      for (std::size_t i = 0; i < scene.tracked_points.size(); ++i) {
        const TrackedPointConfig& t = scene.tracked_points[i];
        bool bound = false;
        for (const auto& o : organs) {
          bound = bound || std::find(o.tracked_names.begin(), o.tracked_names.end(), t.name) !=
                               o.tracked_names.end();
        }
        if (!bound) {
          throw ConfigError(scene.source + ": tracked_points[" + std::to_string(i) + "] '" +
                            t.name + "' at (" + formatNumber(t.position.x()) + ", " +
                            formatNumber(t.position.y()) + ", " + formatNumber(t.position.z()) +
                            ") m is inside no organ");
        }
      }
    }
    relax();
    // Each organ as built against the others and the obstacles at t = 0: refused when inside.
    if (placement.check) {
      for (std::size_t k = 0; k < organs.size(); ++k)
        if (!organs[k].empty()) placeNewOrgan(static_cast<int>(k), true);
    }
    last_placement = PlacementResult();
    requireParticleLimit(ps.size(), "the scene's organs");
    std::string why;
    if (firstSubsteps(&why) > scene.integrator.max_substeps) throw ConfigError(why);
    refreshPotentialEnergy();
  }

  /// The potential energy of the current state (so that totalEnergy() is right before the first
  /// step); the forces are left cleared.
  void refreshPotentialEnergy() {
    pe = 0.0;
    if (ps.empty()) return;
    ps.clearForces();
    h_current = scene.integrator.dt;
    pe = forces(ps, time);
    ps.clearForces();
  }

  /// The potential energy of the current state, evaluated now when the last step did not:
  /// the forces on a copy of the particles, the neighbour lists restored afterwards, so that the
  /// simulation's own evaluations (and their bits) do not depend on whether this was asked.
  double potentialEnergyNow() {
    if (!std::isnan(pe)) return pe;
    ParticleSet copy = ps;
    copy.clearForces();
    std::optional<NeighborSearch> saved = ns;
    const double h = h_current;
    pe = forces(copy, time);
    h_current = h;
    ns = std::move(saved);
    return pe;
  }

  /// LimitExceeded when the world would hold more than scene.max_particles particles.
  void requireParticleLimit(std::size_t total, const std::string& what) const {
    if (total > scene.max_particles)
      throw LimitExceeded(
          scene.source + ": " + what + " would make " + std::to_string(total) +
          " particles, more than max_particles = " + std::to_string(scene.max_particles));
  }

  /// Time step limit of the springs: 2 / w_max with the block Gershgorin bound on M^-1 K at the
  /// positions where it is computed (the rest state after a build, a replace or a removal),
  /// w_max^2 <= max_i (lambda_max(sum ks e e^T) + sum ks to free partners) / m_i
  /// (stableTimeStepBlocks). An upper bound of the true w_max there, so the limit is
  /// conservative. The LJ links are not counted (their stiffness depends on the configuration); a
  /// blow-up of theirs, or of springs stretched far from rest, is caught by the speed limit and
  /// sub-stepped.
  double springStepLimit() const {
    if (spring_dt_limit < 0.0) {
      stiffest_organ = -1;
      spring_dt_limit = kInf;
      ensureAttachments();
      if (springs.size() || !attachments.empty()) {
        std::vector<Mat3> diag(ps.size(), Mat3::Zero());
        std::vector<double> off(ps.size(), 0.0);
        springs.addBlockStiffness(ps, &diag, &off);
        // An attachment's stiffness k n n^T is bounded by k I for any normal n.
        for (const Attachment& at : attachments)
          diag[at.particle] += at.stiffness * Mat3::Identity();
        std::size_t i = ps.size();
        spring_dt_limit = stableTimeStepBlocks(ps, diag, off, &i);
        if (i < ps.size()) stiffest_organ = ps.organ[i];
      }
    }
    return spring_dt_limit;
  }

  /// The attachments' explicit limit min 2 sqrt(m_i / sum k) [s] (inf without any), kept while
  /// they are unchanged.
  double attachmentStepLimit() const {
    ensureAttachments();
    if (attach_dt_limit < 0.0) {
      std::vector<double> k(ps.size(), 0.0);
      for (const Attachment& at : attachments) k[at.particle] += at.stiffness;
      attach_dt_limit = kInf;
      for (std::size_t i = 0; i < ps.size(); ++i)
        if (k[i] > 0.0)
          attach_dt_limit = std::min(attach_dt_limit, 2.0 * std::sqrt(ps.mass[i] / k[i]));
    }
    return attach_dt_limit;
  }

  /// Sub-steps the springs need from the start of every step (a power of two, 1 when dt is below
  /// their limit); when it exceeds max_substeps, `why` says so.
  int firstSubsteps(std::string* why) const {
    if (xpbd()) {
      // No explicit limit, except the attachments: an explicit force inside the sub-steps.
      const double limit = attachmentStepLimit();
      const double hs = scene.integrator.dt / scene.integrator.substeps;
      if (!(hs < limit)) {
        std::ostringstream os;
        os << scene.source << ": the xpbd sub-step " << hs << " s exceeds the stability limit "
           << limit << " s of the attachments (2 sqrt(m / k)): raise integrator.substeps or "
           << "soften attach.stiffness";
        *why = os.str();
        return scene.integrator.max_substeps + 1;
      }
      return 1;
    }
    const double limit = springStepLimit();
    const double h = scene.integrator.dt;
    if (h < limit) return 1;
    int n = 1;
    while (!(h / n < limit) && n <= (1 << 20)) n *= 2;
    if (n > scene.integrator.max_substeps) {
      std::ostringstream os;
      const std::string organ =
          stiffest_organ >= 0 ? " of organ '" + organs[stiffest_organ].config.name + "'" : "";
      os << scene.source << ": integrator.dt = " << h << " s exceeds the stability limit " << limit
         << " s of the springs" << (attachments.empty() ? "" : " and attachments") << organ
         << " (2 / w_max, Gershgorin's bound) even "
         << "with max_substeps = " << scene.integrator.max_substeps << " (needs " << n
         << "): lower integrator.dt, raise integrator.max_substeps or soften links.ks"
         << (attachments.empty() ? "" : " or attach.stiffness");
      *why = os.str();
    }
    return n;
  }

  bool xpbd() const { return scene.integrator.method == IntegratorMethod::kXpbd; }
  bool anyLennardJonesOrgan() const {
    for (const auto& o : organs)
      if (o.config.links.mode == LinkMode::kLennardJones && !o.empty()) return true;
    return false;
  }

  int organIndex(const std::string& name) const {
    for (std::size_t k = 0; k < organs.size(); ++k)
      if (organs[k].config.name == name) return static_cast<int>(k);
    throw NotFound("unknown organ '" + name + "'");
  }
  int obstacleIndex(const std::string& name) const {
    for (std::size_t k = 0; k < obstacles.size(); ++k)
      if (obstacles[k].name() == name) return static_cast<int>(k);
    throw NotFound("unknown obstacle '" + name + "'");
  }

  // ------------------------------------------------------------------ materials
  Material resolveMaterial(int organ, int layer, int zone) const {
    const OrganRuntime& o = organs[organ];
    const LinkConfig& L = o.config.links;
    Material m;
    m.organ = organ;
    m.layer = layer;
    m.zone = zone;
    const Layer* lay = layer >= 0 && layer < static_cast<int>(o.rec.layers.size())
                           ? &o.rec.layers[layer]
                           : nullptr;
    m.lj_m = L.lj_m.value_or(lay ? lay->lj_m : 12.0);
    m.lj_n = L.lj_n.value_or(lay ? lay->lj_n : 6.0);
    m.lj_e = L.lj_e.value_or(lay && lay->lj_e > 0 ? lay->lj_e : 1e-4);
    m.radius = lay ? lay->radius : 0.0;
    m.kd = L.kd;
    m.cohesion = L.cohesion;
    m.drag = L.drag;
    std::optional<double> ks = L.ks;
    if (zone >= 0) {
      const ZoneParams& z = o.config.zones[zone].params;
      if (z.lj_m) m.lj_m = *z.lj_m;
      if (z.lj_n) m.lj_n = *z.lj_n;
      if (z.lj_e) m.lj_e = *z.lj_e;
      if (z.ks) ks = *z.ks;
      if (z.kd) m.kd = *z.kd;
      if (z.cohesion) m.cohesion = *z.cohesion;
      if (z.drag) m.drag = *z.drag;
      m.radius_override = z.radius;
      m.mass_override = z.mass;
      if (z.radius) m.radius = *z.radius;
    }
    if (!(m.lj_m > m.lj_n))
      throw ConfigError(scene.source + ": organs[" + std::to_string(organ) +
                        "]: LJ m must be greater than n");
    // Default spring stiffness: the LJ stiffness at r0 = 2R, E''(r0) = e m n / r0^2.
    const double r0 = 2.0 * std::max(m.radius, 1e-12);
    m.ks = ks ? *ks : m.lj_e * m.lj_m * m.lj_n / (r0 * r0);
    return m;
  }

  int materialIndex(int organ, int layer, int zone) {
    for (std::size_t i = 0; i < materials.size(); ++i)
      if (materials[i].organ == organ && materials[i].layer == layer && materials[i].zone == zone)
        return static_cast<int>(i);
    materials.push_back(resolveMaterial(organ, layer, zone));
    return static_cast<int>(materials.size() - 1);
  }

  /// The configured zone of a particle at rest position p in layer `layer` (-1: none).
  int zoneOf(int organ, int layer, const Vec3& p) const {
    const OrganRuntime& o = organs[organ];
    int zone = -1;
    for (std::size_t z = 0; z < o.config.zones.size(); ++z) {
      const ZoneConfig& zc = o.config.zones[z];
      bool in = false;
      if (zc.kind == ZoneConfig::Kind::kLayer) {
        const std::string& want = zc.layer;
        const std::string& lname =
            layer < static_cast<int>(o.rec.layers.size()) ? o.rec.layers[layer].name : "";
        in = want == lname || want == std::to_string(layer);
      } else {
        in = o.zone_boundaries[z]->inside(p);
      }
      if (in) zone = static_cast<int>(z);
    }
    return zone;
  }

  void rebuildLennardJones() {
    LennardJonesOptions opt;
    opt.cutoff_mode = LjCutoffMode::kShiftForce;
    opt.defaults.m = scene.contact.m;
    opt.defaults.n = scene.contact.n;
    opt.defaults.epsilon = std::max(scene.contact.e, 1e-300);
    opt.defaults.cutoff_factor = kRepulsiveCutoff;
    for (std::size_t a = 0; a < materials.size(); ++a)
      for (std::size_t b = a; b < materials.size(); ++b) {
        const Material& A = materials[a];
        const Material& B = materials[b];
        LjZonePair zp;
        zp.zone_a = static_cast<std::int32_t>(a);
        zp.zone_b = static_cast<std::int32_t>(b);
        if (A.organ != B.organ) {
          zp.params = opt.defaults;  // contact between organs: repulsion only
          // xpbd: contact between organs is a constraint, not a force.
          if (xpbd()) zp.params.epsilon = 1e-300;
        } else {
          const OrganConfig& oc = organs[A.organ].config;
          zp.params.m = 0.5 * (A.lj_m + B.lj_m);
          zp.params.n = 0.5 * (A.lj_n + B.lj_n);
          zp.params.epsilon = std::max(std::sqrt(A.lj_e * B.lj_e), 1e-300);
          if (oc.links.mode == LinkMode::kLennardJones) {
            zp.params.cutoff_factor = oc.links.cutoff;
          } else {
            zp.params.cutoff_factor = kRepulsiveCutoff;
            zp.params.r0_scale = kSpringRepulsionScale;
            if (xpbd()) zp.params.epsilon = 1e-300;  // anti-overlap: a constraint
          }
        }
        opt.zone_pairs.push_back(zp);
      }
    lj.emplace(opt);
    rebuildNeighbors();
  }

  void rebuildNeighbors() {
    if (ps.empty()) {
      ns.reset();
      return;
    }
    double rmin = kInf;
    for (double r : ps.radius) rmin = std::min(rmin, r);
    // Components use pairs within kContactLinkFactor r0: keep the list at least that long.
    double rmax = 0.0;
    for (double r : ps.radius) rmax = std::max(rmax, r);
    NeighborSearchOptions o;
    o.cutoff = std::max(lj->maxCutoff(ps), kContactLinkFactor * 2.0 * rmax);
    o.skin = 0.3 * rmin;
    ns.emplace(o);
    lj_full.invalidate();
  }

  // ------------------------------------------------------------------ organ particles
  std::vector<Index> organParticles(int organ) const {
    std::vector<Index> out;
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (ps.organ[i] == organ) out.push_back(static_cast<Index>(i));
    return out;
  }
  std::vector<Index> skinParticles(int organ) const {
    const OrganRuntime& o = organs[organ];
    const int outer = static_cast<int>(o.rec.layers.size()) - 1;
    std::vector<Index> out;
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (ps.organ[i] == organ && (ps.layer[i] == outer || (ps.flags[i] & kFlagBoundary)))
        out.push_back(static_cast<Index>(i));
    if (out.empty()) out = organParticles(organ);
    return out;
  }

  /// Append the rest particles of organ k (its reconstruction), links and bindings.
  void appendOrgan(int k) {
    spring_dt_limit = -1.0;
    attach_stale = true;
    OrganRuntime& o = organs[k];
    o.rest_mass = 0.0;
    if (o.empty()) return;
    const ParticleSet& r = o.rec.particles;
    const Index first = static_cast<Index>(ps.size());
    for (std::size_t i = 0; i < r.size(); ++i) {
      const int layer = r.layer[i];
      const int zone = zoneOf(k, layer, r.position[i]);
      const int mat = materialIndex(k, layer, zone);
      const Material& m = materials[mat];
      const double radius = m.radius_override.value_or(r.radius[i]);
      const double mass = m.mass_override.value_or(r.mass[i]);
      const Index idx = ps.add(r.position[i], radius, mass, k, layer, mat, r.flags[i]);
      ps.velocity[idx] = o.config.initial_velocity;
      rest.push_back(r.position[i]);
      drag.push_back(m.drag);
      o.rest_mass += mass;
    }
    const Index last = static_cast<Index>(ps.size());
    if (o.config.links.mode == LinkMode::kSprings) {
      // Springs to the neighbours present at the end of the reconstruction.
      std::vector<Vec3> pts(ps.position.begin() + first, ps.position.begin() + last);
      double rmax = 0.0;
      for (Index i = first; i < last; ++i) rmax = std::max(rmax, ps.radius[i]);
      const double range = o.config.links.link_range;
      CellGrid grid;
      grid.build(pts, range * 2.0 * rmax);
      for (Index i = first; i < last; ++i) {
        grid.forEachWithin(ps.position[i], range * (ps.radius[i] + rmax), [&](Index jl) {
          const Index j = first + jl;
          if (j <= i) return;
          const double l = (ps.position[j] - ps.position[i]).norm();
          if (!(l < range * (ps.radius[i] + ps.radius[j])) || !(l > 0.0)) return;
          const Material& a = materials[ps.zone[i]];
          const Material& b = materials[ps.zone[j]];
          const double ks = a.ks + b.ks > 0 ? 2.0 * a.ks * b.ks / (a.ks + b.ks) : 0.0;
          springs.add(i, j, l, ks, 0.5 * (a.kd + b.kd), std::min(a.cohesion, b.cohesion));
        });
      }
    }
    bindOrgan(k);
  }

  /// The organ's rest boundary contains p (its boundary, else the winding number of its surface).
  static bool organContains(const OrganRuntime& o, const Vec3& p) {
    if (o.rec.boundary) return o.rec.boundary->inside(p);
    return !o.rest_surface.triangles.empty() && windingNumberBruteForce(o.rest_surface, p) > 0.5;
  }

  void bindOrgan(int k) {
    OrganRuntime& o = organs[k];
    if (o.empty()) return;
    const SurfaceConfig& sc = o.config.surface;
    if (o.rest_surface.vertices.empty()) {
      // The boundary polygonised at `surface.resolution` when it is set, else the
      // reconstruction's own surface (made at the skin radius).
      if (!(sc.resolution > 0.0) || !o.rec.boundary) o.rest_surface = o.rec.surface;
      if (o.rest_surface.vertices.empty() && o.rec.boundary) {
        const double res = sc.resolution > 0 ? sc.resolution : o.rec.layers.back().radius;
        o.rest_surface = o.rec.boundary->toMesh(res);
      }
      o.rest_volume = signedVolume(o.rest_surface, o.rest_surface.vertices.empty()
                                                       ? Vec3::Zero()
                                                       : o.rest_surface.vertices.front());
    }
    o.surface.bind(o.rest_surface.vertices, rest, skinParticles(k), sc.k, sc.power);
    std::vector<Vec3> tp;
    o.tracked_names.clear();
    for (const auto& t : o.config.tracked_points) {
      tp.push_back(t.position);
      o.tracked_names.push_back(t.name);
    }
    for (const auto& t : scene.tracked_points) {
      if (!organContains(o, t.position)) continue;
      tp.push_back(t.position);
      o.tracked_names.push_back(t.name);
    }
    o.tracked.bind(tp, rest, organParticles(k), sc.k, sc.power);
  }

  /// Rebuild the whole particle system from every organ's rest model.
  void pushLive(double amplitude, std::optional<double> phase) {
    const double t = std::max(time, live_time + 1e-9);
    respiration.pushSample(t, amplitude, phase);
    live_time = t;
  }

  void forgetLiveInput() {
    live_time = -1.0;
    live_applied = 0.0;
    live_pending = false;
  }

  /// Before a step: the rate-limited amplitude moves towards the newest sample.
  void approachLiveTarget() {
    if (!(respiration_rate > 0.0) || !live_pending) return;
    const double max_change = respiration_rate * scene.integrator.dt;
    const double diff = live_target - live_applied;
    const double a =
        std::abs(diff) <= max_change ? live_target : live_applied + std::copysign(max_change, diff);
    pushLive(a, std::nullopt);
    live_applied = a;
    if (a == live_target) live_pending = false;
  }

  void rebuildAll() {
    ps.clear();
    rest.clear();
    drag.clear();
    springs.clear();
    materials.clear();
    growing.clear();
    for (auto& o : organs) {
      o.broken = 0;
      o.rest_surface = TriangleMesh();
    }
    for (std::size_t k = 0; k < organs.size(); ++k) appendOrgan(static_cast<int>(k));
    rebuildLennardJones();
    time = 0.0;
    steps = 0;
    next_event = 0;
    pe = 0.0;
    for (auto& ob : obstacles) ob.reset(respiration.amplitude(-ob.config().motion.lag));
    obstacle_time = 0.0;
  }

  /// Damped relaxation of the organs alone (no obstacles, no gravity) before t = 0; the result
  /// becomes the rest state (positions, bindings).
  void relax() {
    int steps_needed = 0;
    for (const auto& o : organs) steps_needed = std::max(steps_needed, o.config.relax_steps);
    if (steps_needed == 0 || ps.empty()) return;
    std::vector<bool> active(organs.size());
    for (std::size_t k = 0; k < organs.size(); ++k) active[k] = organs[k].config.relax_steps > 0;
    double h = scene.integrator.dt;
    if (xpbd()) {
      // The quench is explicit: at xpbd's large dt, within half the links' stability limit.
      std::vector<double> diag(ps.size(), 0.0), off(ps.size(), 0.0);
      ns->update(ps.position);
      lj->addStiffness(ps, *ns, &diag, &off);
      springs.addStiffness(ps, &diag, &off);
      h = std::min(h, 0.5 * stableTimeStep(ps, diag, off));
    }
    std::vector<Vec3> v0 = ps.velocity;
    for (auto& v : ps.velocity) v.setZero();
    // Quenched dynamics (a global FIRE-like quench, Bitzek et al. 2006 without the mixing):
    // semi-implicit Euler steps with light damping; every velocity is zeroed whenever the power
    // sum f . v turns negative (the system passed a minimum along its path).
    for (int s = 0; s < steps_needed; ++s) {
      ps.clearForces();
      ns->update(ps.position, pool.get());
      // Both kernels give the serial bits for any thread count (the quench's result becomes the
      // rest state).
      lj->compute(ps, *ns, pool.get());
      springs.compute(ps, pool.get(), &spring_work);
      double power = 0.0;
      for (std::size_t i = 0; i < ps.size(); ++i) power += ps.force[i].dot(ps.velocity[i]);
      if (power < 0.0)
        for (auto& v : ps.velocity) v.setZero();
      for (std::size_t i = 0; i < ps.size(); ++i) {
        if (!active[ps.organ[i]] || organs[ps.organ[i]].config.relax_steps <= s || ps.isFixed(i))
          continue;
        ps.velocity[i] = 0.99 * (ps.velocity[i] + h * ps.force[i] / ps.mass[i]);
        ps.position[i] += h * ps.velocity[i];
      }
      if (!allFinite(ps)) throw NumericalError("relaxation diverged: reduce integrator.dt");
    }
    ps.clearForces();
    ps.velocity = v0;
    // New rest state: particle positions, springs' rest lengths stay (spring organs do not move).
    for (std::size_t k = 0; k < organs.size(); ++k) {
      if (!active[k]) continue;
      for (std::size_t i = 0; i < ps.size(); ++i)
        if (ps.organ[i] == static_cast<int>(k)) rest[i] = ps.position[i];
      // Keep the reconstruction in step with the relaxed rest state (reset() starts from it).
      OrganRuntime& o = organs[k];
      std::size_t j = 0;
      for (std::size_t i = 0; i < ps.size(); ++i)
        if (ps.organ[i] == static_cast<int>(k)) o.rec.particles.position[j++] = ps.position[i];
      o.config.relax_steps = 0;
      bindOrgan(static_cast<int>(k));
    }
    attach_stale = true;
    ns->invalidate();
  }

  /// Remove particles (keep[i] false), keeping springs, bindings and growth lists consistent.
  void compact(const std::vector<bool>& keep) {
    spring_dt_limit = -1.0;
    attach_stale = true;
    std::vector<std::vector<Vec3>> cur_surface(organs.size()), cur_tracked(organs.size());
    for (std::size_t k = 0; k < organs.size(); ++k) {
      organs[k].surface.deform(ps.position, rest, &cur_surface[k]);
      organs[k].tracked.deform(ps.position, rest, &cur_tracked[k]);
    }
    std::vector<Index> map = ps.compact(keep);
    std::size_t j = 0;
    for (std::size_t i = 0; i < map.size(); ++i)
      if (map[i] >= 0) {
        rest[j] = rest[i];
        drag[j] = drag[i];
        ++j;
      }
    rest.resize(j);
    drag.resize(j);
    springs.remap(map);
    std::vector<Growing> g;
    for (const auto& x : growing)
      if (map[x.particle] >= 0) g.push_back({map[x.particle], x.target});
    growing = g;
    for (std::size_t k = 0; k < organs.size(); ++k) {
      if (organs[k].surface.size())
        organs[k].surface.remap(map, cur_surface[k], ps.position, rest,
                                skinParticles(static_cast<int>(k)));
      if (organs[k].tracked.size())
        organs[k].tracked.remap(map, cur_tracked[k], ps.position, rest,
                                organParticles(static_cast<int>(k)));
    }
    if (ns) ns->invalidate();
  }

  // ------------------------------------------------------------------ dynamics
  void updateObstacles(double t) {
    if (t == obstacle_time) return;
    const double a = respiration.amplitude(t);
    for (auto& o : obstacles) {
      const double lag = o.config().motion.lag;
      o.update(t, lag > 0.0 ? respiration.amplitude(t - lag) : a);
    }
    obstacle_time = t;
  }

  /// The volume term of organ k (bulk_modulus > 0 and a bound surface), or none. Its target
  /// follows the organ's mass (filling raises it, emptying lowers it).
  std::optional<XpbdVolume> volumeTerm(int k) const {
    const OrganRuntime& o = organs[k];
    if (!(o.config.bulk_modulus > 0.0) || o.rest_surface.triangles.empty() ||
        o.surface.size() != o.rest_surface.vertices.size() || !(std::abs(o.rest_volume) > 0.0))
      return std::nullopt;
    double mass = 0.0;
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (ps.organ[i] == k) mass += ps.mass[i];
    XpbdVolume v;
    v.binding = &o.surface;
    v.triangles = &o.rest_surface.triangles;
    v.rest = &rest;
    v.reference = o.rest_surface.vertices.front();
    v.target_volume = o.rest_volume * (o.rest_mass > 0.0 ? mass / o.rest_mass : 1.0);
    v.compliance = std::abs(o.rest_volume) / o.config.bulk_modulus;
    return v;
  }
  std::vector<XpbdVolume> volumeTerms() const {
    std::vector<XpbdVolume> out;
    for (std::size_t k = 0; k < organs.size(); ++k)
      if (auto v = volumeTerm(static_cast<int>(k))) out.push_back(*v);
    return out;
  }

  /// Explicit schemes: the pressure p = K (V_target - V) / |V0| of every volume term, as the
  /// force p grad V (energy K (V - V_target)^2 / (2 |V0|)). @return that energy [J].
  double applyPressure(ParticleSet& p) const {
    double energy = 0.0;
    std::vector<Vec3> g;
    for (const XpbdVolume& v : volumeTerms()) {
      const double dv = boundVolume(v, p.position, &g) - v.target_volume;
      const double kv = 1.0 / v.compliance;
      energy += 0.5 * kv * dv * dv;
      for (std::size_t i = 0; i < p.size(); ++i) p.force[i] -= kv * dv * g[i];
    }
    return energy;
  }

  /// The attachments of the rest state (OrganConfig::attach): every particle of an attached
  /// organ within its radius plus `band` of a listed obstacle's surface, the obstacle at rest.
  void ensureAttachments() const {
    if (!attach_stale && attach_begin.size() == ps.size() + 1) return;
    attach_stale = false;
    attach_dt_limit = -1.0;
    attachments.clear();
    attach_begin.assign(ps.size() + 1, 0);
    bool any = false;
    for (const auto& o : organs) any = any || !o.config.attach.obstacles.empty();
    if (!any) return;
    // The obstacles at rest as they were first placed: a later rebuild (a removal, a
    // roll-back) must not see a live signal's first sample or a changed driver as the rest.
    if (attach_rest.size() != obstacles.size()) {
      attach_rest = obstacles;
      for (Obstacle& ob : attach_rest) ob.reset(respiration.amplitude(-ob.config().motion.lag));
    }
    const std::vector<Obstacle>& at_rest = attach_rest;
    std::vector<AttachRule> rules(organs.size());
    for (std::size_t k = 0; k < organs.size(); ++k) {
      const AttachConfig& ac = organs[k].config.attach;
      for (const std::string& name : ac.obstacles)
        rules[k].obstacles.push_back(obstacleIndex(name));
      rules[k].stiffness = ac.stiffness;
      rules[k].damping = ac.damping;
      rules[k].band = ac.band;
    }
    attachments = findAttachments(ps, rest, rules, at_rest);
    std::size_t a = 0;
    for (std::size_t i = 0; i < ps.size(); ++i) {
      attach_begin[i] = a;
      while (a < attachments.size() && attachments[a].particle == static_cast<Index>(i)) ++a;
    }
    attach_begin[ps.size()] = attachments.size();
  }

  /// Every particle's attachment forces; @return their energy [J], summed in particle order.
  double applyAttachments(ParticleSet& p) {
    ensureAttachments();
    if (attachments.empty()) return 0.0;
    attach_energy.assign(p.size(), 0.0);
    pool.forEach(p.size(), [&](std::size_t i) {
      double e = 0.0;
      for (std::size_t a = attach_begin[i]; a < attach_begin[i + 1]; ++a)
        e += attachmentForce(attachments[a], obstacles[attachments[a].obstacle], p.position[i],
                             p.velocity[i], &p.force[i]);
      attach_energy[i] = e;
    });
    double energy = 0.0;
    for (double e : attach_energy) energy += e;
    return energy;
  }

  /// The broad phase before a pass over n particles: its margin half the smallest radius, its
  /// tolerance four times the largest contact-grid tolerance.
  void prepareBroadPhase(std::size_t n) {
    broad_phase.setEnabled(scene.contact.broad_phase);
    if (!broad_phase.enabled()) return;
    if (broad_phase_n != n) {
      double rmin = kInf;
      for (double r : ps.radius) rmin = std::min(rmin, r);
      // The contact grids are checked to their tolerance at cell centres when built, not proved
      // everywhere, and a scaled obstacle scales their error: four times the largest tolerance.
      double tol = 0.0;
      for (const Obstacle& ob : obstacles)
        if (ob.config().contact_grid > 0.0) tol = std::max(tol, ob.config().contact_tolerance);
      broad_phase.setOptions(std::isfinite(rmin) ? 0.5 * rmin : 1e-3, 4.0 * tol + 1e-9);
      broad_phase_n = n;
    }
    broad_phase.prepare(obstacles, n);
  }

  double forces(ParticleSet& p, double t) {
    updateObstacles(t);
    double energy = 0.0;
    if (ns && !p.empty()) {
      ns->update(p.position, pool.get());
      energy += lj->compute(p, *ns, pool.get());
    }
    if (springs.size()) energy += springs.compute(p, pool.get(), &spring_work);
    if (scene.gravity.squaredNorm() > 0.0) energy += applyGravity(p, scene.gravity);
    energy += applyPressure(p);
    energy += applyAttachments(p);
    const double h = h_current;
    prepareBroadPhase(p.size());
    pool.forEach(p.size(), [&](std::size_t i) {
      Vec3& f = p.force[i];
      if (drag[i] > 0.0) f -= drag[i] * p.velocity[i];
      const ObstacleBroadPhase::Mask near =
          broad_phase.candidates(i, p.position[i], p.radius[i] * (1.0 + 1e-9), obstacles);
      for (std::size_t k = 0; k < obstacles.size(); ++k) {
        if (!ObstacleBroadPhase::has(near, k)) continue;
        const Obstacle& ob = obstacles[k];
        Vec3 n;
        const double d = ob.distanceWithin(p.position[i], p.radius[i] * (1.0 + 1e-9), &n);
        if (d > p.radius[i] * (1.0 + 1e-9)) continue;
        const Vec3 vrel = p.velocity[i] - ob.velocityAt(p.position[i]);
        const double vt = (vrel - vrel.dot(n) * n).norm();
        applyContactForce(n, vrel, ob.friction(), &f, h > 0 ? p.mass[i] * vt / h : kInf);
      }
    });
    return energy;
  }

  /// Projection out of every obstacle and the velocity response (after an accepted step).
  void resolveContacts() {
    prepareBroadPhase(ps.size());
    pool.forEach(ps.size(), [&](std::size_t i) {
      if (ps.isFixed(i)) return;
      for (int pass = 0; pass < 2; ++pass) {
        bool moved = false;
        for (std::size_t k = 0; k < obstacles.size(); ++k) {
          // Asked per obstacle: a projection moves the particle within the pass.
          if (!ObstacleBroadPhase::has(
                  broad_phase.candidates(i, ps.position[i], ps.radius[i], obstacles), k))
            continue;
          const Obstacle& ob = obstacles[k];
          Vec3 n;
          const double R = ps.radius[i];
          const double d = ob.distanceWithin(ps.position[i], R, &n);
          if (d >= R) continue;
          ps.position[i] += (R - d) * n;
          applyRestitution(n, ob.velocityAt(ps.position[i]), ob.restitution(), &ps.velocity[i]);
          moved = true;
        }
        if (!moved) break;
      }
    });
  }

  /// A checksum of the spring network's topology (endpoints, broken flags) and the particle
  /// count: the colouring is redone when it changes.
  std::uint64_t springKey() const {
    std::uint64_t k = 1469598103934665603ull ^ ps.size();
    auto mix = [&k](std::uint64_t v) { k = (k ^ v) * 1099511628211ull; };
    for (const Spring& s : springs.springs()) {
      mix(static_cast<std::uint32_t>(s.i));
      mix(static_cast<std::uint32_t>(s.j));
      mix(s.broken ? 1u : 0u);
    }
    return k;
  }

  /// One xpbd step of h; false (state restored) when refused. Sets pe.
  bool stepXpbd(double h, std::string* why) {
    XpbdOptions xo;
    xo.substeps = scene.integrator.substeps;
    const double hs = h / xo.substeps;
    double rmin = kInf;
    for (double r : ps.radius) rmin = std::min(rmin, r);
    // No particle moves more than its radius in one sub-step (see stepOnce).
    xo.max_speed = std::min(scene.integrator.max_speed, ps.empty() ? kInf : rmin / hs);
    XpbdModel model;
    model.springs = springs.size() ? &springs : nullptr;
    if (model.springs) {
      const std::uint64_t key = springKey();
      if (key != spring_colours_key || spring_colours.empty()) {
        spring_colours = colourSprings(springs, ps.size());
        spring_colours_key = key;
      }
      model.spring_colours = &spring_colours;
    }
    model.obstacles = &obstacles;
    prepareBroadPhase(ps.size());
    if (broad_phase.enabled()) model.broad_phase = &broad_phase;
    model.volumes = volumeTerms();
    model.drag = &drag;
    bool self_contact = false;
    for (std::size_t k = 0; k < organs.size(); ++k) {
      const bool spr = organs[k].config.links.mode == LinkMode::kSprings;
      // LJ organs: only laws with a stiff core (m >= kLjStiffCoreM) need the constraint; a soft
      // law (the phantom's m = 4 foam, pressed below r0 at rest) is left to its own force.
      double m_max = 0.0;
      for (const Material& mat : materials)
        if (mat.organ == static_cast<int>(k)) m_max = std::max(m_max, mat.lj_m);
      const double scale =
          spr ? kSpringRepulsionScale : (m_max >= kLjStiffCoreM ? kLjContactScale : 0.0);
      model.self_contact_scale.push_back(scale);
      self_contact = self_contact || (scale > 0.0 && !organs[k].empty());
    }
    int nonempty = 0;
    for (const auto& o : organs) nonempty += o.empty() ? 0 : 1;
    if (ns && (self_contact || nonempty > 1)) model.neighbors = &*ns;
    const bool lj_forces = ns && anyLennardJonesOrgan();
    // Gravity is added by the solver's prediction; the LJ forces over the full list: parallel
    // and the same for any thread count.
    model.gravity = scene.gravity;
    XpbdForces ext;
    ensureAttachments();
    const bool attached = !attachments.empty();
    if (lj_forces || attached)
      ext = [&](ParticleSet& p, double /*t*/) {
        double e = 0.0;
        if (lj_forces) {
          ns->update(p.position, pool.get());
          lj_full.update(*ns);
          e += lj->computeSymmetric(p, *ns, lj_full, pool.get());
        }
        return e + applyAttachments(p);
      };
    XpbdResult r;
    try {
      r = xpbdStep(
          ps, time, h, xo, model, ext, [this](double t) { updateObstacles(t); }, pool.get(),
          &xpbd_work);
    } catch (const Error& e) {
      *why = std::string("force evaluation failed: ") + e.what();
      obstacle_time = -1.0;
      updateObstacles(time);
      return false;
    }
    if (!r.ok) {
      *why = "xpbd: " + r.message;
      obstacle_time = -1.0;
      updateObstacles(time);
      return false;
    }
    // Potential energy at the end: the external forces' (last sub-step), springs, volume terms.
    pe = r.potential_energy;
    if (springs.size()) {
      pe += springs.compute(ps, pool.get(), &spring_work);
      ps.clearForces();
    }
    for (const XpbdVolume& v : model.volumes) {
      const double dv = boundVolume(v, ps.position) - v.target_volume;
      pe += 0.5 * dv * dv / v.compliance;
    }
    return true;
  }

  /// One integrator step of h; false (state restored by the integrator) when refused.
  bool stepOnce(double h, std::string* why) {
    if (xpbd()) {
      if (!stepXpbd(h, why)) return false;
      time += h;
      updateObstacles(time);
      return finishStep(h);
    }
    IntegratorOptions io;
    io.method = integratorMethodName(scene.integrator.method);
    io.dt = h;
    double rmin = kInf;
    for (double r : ps.radius) rmin = std::min(rmin, r);
    // A particle may not move more than its radius in one step (no tunnelling through an
    // obstacle or another particle): a faster step is a blow-up and is sub-stepped.
    io.max_speed = std::min(scene.integrator.max_speed, ps.empty() ? kInf : rmin / h);
    io.max_energy_growth = kInf;  // driven obstacles do work: no energy criterion
    // The state changes after every step (contacts resolved, fracture, growth, moving
    // obstacles), so the forces at a step's end would never be reused: they are not evaluated,
    // and the potential energy is evaluated when asked (potentialEnergyNow()).
    io.end_forces = integratorFromName(io.method) == IntegratorKind::kVelocityVerlet;
    if (!integ || integ->dt() != h || integ->options().max_speed != io.max_speed ||
        integ->options().method != io.method || integ->options().end_forces != io.end_forces)
      integ.emplace(io);
    integ->setTime(time);
    integ->invalidateForces();  // obstacles moved, radii grew: forces of the last step are stale
    h_current = h;
    StepResult r;
    try {
      r = integ->step(
          ps, [this](ParticleSet& p, double t) { return forces(p, t); }, pool.get());
    } catch (const Error& e) {
      // A force evaluation refused the state (e.g. the neighbour search a non-finite position of
      // a blow-up): the integrator restored the state and rethrew; a refused step like any other.
      *why = std::string("force evaluation failed: ") + e.what();
      return false;
    }
    if (!r.ok()) {
      *why = std::string(stepStatusName(r.status)) + ": " + r.message;
      return false;
    }
    time += h;
    pe = r.potential_energy;  // NaN without end forces: evaluated when asked
    updateObstacles(time);
    return finishStep(h);
  }

  /// After an accepted step: contacts resolved, fracture, growth of filled particles.
  bool finishStep(double h) {
    resolveContacts();
    if (springs.size()) {
      for (std::size_t s : springs.applyFracture(ps, pool.get(), &spring_work))
        organs[ps.organ[springs.springs()[s].i]].broken++;
    }
    if (!growing.empty()) {
      std::vector<Growing> still;
      for (const auto& g : growing) {
        double& r = ps.radius[g.particle];
        const double tg = organs[ps.organ[g.particle]].config.fill_grow_time;
        r = std::min(g.target, r + 0.7 * g.target * h / tg);
        if (r < g.target) still.push_back(g);
      }
      growing = still;
    }
    ++steps;
    return true;
  }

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
  Snapshot snapshot() const {
    Snapshot s{ps, rest, drag, springs, {}, growing, time, pe, steps};
    for (const auto& o : organs) s.broken.push_back(o.broken);
    return s;
  }
  void restore(const Snapshot& s) {
    ps = s.ps;
    rest = s.rest;
    drag = s.drag;
    springs = s.springs;
    spring_dt_limit = -1.0;
    for (std::size_t k = 0; k < organs.size(); ++k) organs[k].broken = s.broken[k];
    growing = s.growing;
    time = s.time;
    pe = s.pe;
    steps = s.steps;
    obstacle_time = -1.0;
    updateObstacles(time);
    if (ns) ns->invalidate();
  }

  void applyEvents() {
    while (next_event < scene.events.size() && scene.events[next_event].time <= time + 1e-12) {
      const EventConfig& e = scene.events[next_event++];
      const int k = organIndex(e.organ);
      if (e.type == EventConfig::Type::kAddParticles)
        addParticles(k, e.where, e.region_radius, e.count);
      else
        removeParticles(k, e.where, e.region_radius, e.count);
    }
  }

  StepReport step() {
    applyEvents();
    StepReport rep;
    const double h = scene.integrator.dt;
    std::string why;
    // Springs stiffer than dt allows are sub-stepped from the start (a power of two).
    const int first = firstSubsteps(&why);
    rep.substeps = first;
    if (first > scene.integrator.max_substeps) {
      // Only reachable when the springs changed since construction (replaceOrgan refuses it).
      rep.ok = false;
      rep.refused_steps = 1;
      rep.substeps = scene.integrator.max_substeps;
      rep.message = "step at t = " + formatNumber(time) + " s refused: " + why;
      return rep;
    }
    if (first == 1 && stepOnce(h, &why)) return rep;
    // Rolled back by the integrator (or too stiff for one step): sub-steps first, 2 first, ...
    const Snapshot start = snapshot();
    for (int sub = first == 1 ? 2 : first; sub <= scene.integrator.max_substeps; sub *= 2) {
      bool ok = true;
      for (int k = 0; k < sub && ok; ++k) ok = stepOnce(h / sub, &why);
      if (ok) {
        rep.substeps = sub;
        return rep;
      }
      restore(start);
    }
    rep.ok = false;
    rep.refused_steps = 1;
    rep.substeps = scene.integrator.max_substeps;
    std::ostringstream os;
    os << "step at t = " << time << " s refused after " << scene.integrator.max_substeps
       << " sub-steps: " << why << " (the state is kept; lower integrator.dt or raise "
       << "integrator.max_substeps"
       << (xpbd() ? ")"
                  : ": an explicit step's limit counts the springs and attachments, not the "
                    "contact laws)");
    rep.message = os.str();
    return rep;
  }

  // ------------------------------------------------------------------ outputs
  TriangleMesh deformedSurface(int k) const {
    const OrganRuntime& o = organs[k];
    TriangleMesh m = o.rest_surface;
    o.surface.deform(ps.position, rest, &m.vertices);
    return m;
  }

  int components(int k) const {
    const std::vector<Index> idx = organParticles(k);
    if (idx.empty()) return 0;
    std::vector<Index> local(ps.size(), -1);
    for (std::size_t j = 0; j < idx.size(); ++j) local[idx[j]] = static_cast<Index>(j);
    std::vector<std::pair<Index, Index>> edges;
    if (organs[k].config.links.mode == LinkMode::kSprings) {
      for (const Spring& s : springs.springs())
        if (!s.broken && local[s.i] >= 0 && local[s.j] >= 0)
          edges.emplace_back(local[s.i], local[s.j]);
    } else if (ns) {
      ns->update(ps.position);
      const auto& off = ns->offsets();
      const auto& nb = ns->neighbors();
      for (Index i : idx)
        for (Index e = off[i]; e < off[i + 1]; ++e) {
          const Index j = nb[e];
          if (local[j] < 0) continue;
          const double lim = kContactLinkFactor * (ps.radius[i] + ps.radius[j]);
          if ((ps.position[j] - ps.position[i]).squaredNorm() < lim * lim)
            edges.emplace_back(local[i], local[j]);
        }
    }
    return countComponents(idx.size(), edges);
  }

  OrganMetrics metrics(int k) const {
    const OrganRuntime& o = organs[k];
    OrganMetrics m;
    m.name = o.config.name;
    double ke = 0.0, maxd = 0.0;
    Vec3 c = Vec3::Zero();
    std::size_t n = 0;
    for (std::size_t i = 0; i < ps.size(); ++i) {
      if (ps.organ[i] != k) continue;
      ++n;
      c += ps.position[i];
      ke += 0.5 * ps.mass[i] * ps.velocity[i].squaredNorm();
      maxd = std::max(maxd, (ps.position[i] - rest[i]).norm());
    }
    m.particles = n;
    m.centroid = n ? Vec3(c / static_cast<double>(n)) : Vec3::Zero();
    m.kinetic_energy = ke;
    m.max_displacement = maxd;
    m.broken_springs = o.broken;
    m.components = components(k);
    m.rest_volume = o.rest_volume;
    if (!o.rest_surface.vertices.empty()) {
      const TriangleMesh d = deformedSurface(k);
      m.volume = signedVolume(d, o.rest_surface.vertices.front());
    }
    m.volume_ratio = m.rest_volume > 0 ? m.volume / m.rest_volume : 1.0;
    for (std::size_t t = 0; t < o.tracked_names.size(); ++t)
      m.tracked_points[o.tracked_names[t]] = o.tracked.deformed(t, ps.position, rest);
    return m;
  }

  // ------------------------------------------------------------------ filling / emptying
  int addParticles(int k, const Vec3& where, double region, int count) {
    if (!where.allFinite() || !(region > 0.0) || !std::isfinite(region) || count < 0)
      throw InvalidArgument("addParticles: need a finite point, region_radius > 0, count >= 0");
    const std::vector<Index> idx = organParticles(k);
    if (idx.empty())
      throw InvalidArgument("addParticles: organ '" + organs[k].config.name + "' has no particles");
    // Material of the new particles: that of the organ particle nearest `where`.
    Index near = idx.front();
    for (Index i : idx)
      if ((ps.position[i] - where).squaredNorm() < (ps.position[near] - where).squaredNorm())
        near = i;
    requireParticleLimit(
        ps.size() + static_cast<std::size_t>(count),
        "adding " + std::to_string(count) + " particles to '" + organs[k].config.name + "'");
    const double radius = ps.radius[near];
    const double mass = ps.mass[near];
    std::mt19937_64 rng(0x9e3779b97f4a7c15ULL ^ static_cast<std::uint64_t>(ps.size()) ^ steps);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    int added = 0;
    for (int c = 0; c < count; ++c) {
      // Best of a few candidates in the ball: the one farthest from every particle.
      Vec3 best = where;
      double best_gap = -kInf;
      for (int a = 0; a < 32; ++a) {
        Vec3 q;
        do q = Vec3(u(rng), u(rng), u(rng));
        while (q.squaredNorm() > 1.0);
        q = where + region * q;
        double gap = kInf;
        for (std::size_t i = 0; i < ps.size(); ++i)
          gap = std::min(gap, (ps.position[i] - q).norm() - ps.radius[i]);
        if (gap > best_gap) {
          best_gap = gap;
          best = q;
        }
      }
      const Index i = ps.add(best, 0.3 * radius, mass, k, ps.layer[near], ps.zone[near], kFlagNone);
      ps.velocity[i] = ps.velocity[near];
      rest.push_back(best);
      drag.push_back(drag[near]);
      growing.push_back({i, radius});
      ++added;
    }
    if (ns) ns->invalidate();
    return added;
  }

  int removeParticles(int k, const Vec3& where, double region, int count) {
    if (!where.allFinite() || !(region > 0.0) || !std::isfinite(region) || count < 0)
      throw InvalidArgument("removeParticles: need a finite point, region_radius > 0, count >= 0");
    // Particles not bound to the surface only (the skin stays closed), nearest first.
    std::vector<bool> bound(ps.size(), false);
    for (Index p : organs[k].surface.particles()) bound[p] = true;
    std::vector<std::pair<double, Index>> cand;
    for (std::size_t i = 0; i < ps.size(); ++i) {
      if (ps.organ[i] != k || bound[i]) continue;
      const double d = (ps.position[i] - where).norm();
      if (d <= region) cand.emplace_back(d, static_cast<Index>(i));
    }
    std::sort(cand.begin(), cand.end());
    const int n = std::min<int>(count, static_cast<int>(cand.size()));
    if (n == 0) return 0;
    std::vector<bool> keep(ps.size(), true);
    for (int c = 0; c < n; ++c) keep[cand[c].second] = false;
    compact(keep);
    return n;
  }

  void replaceOrgan(int k, const OrganReconstruction& r) {
    if (r.particles.empty()) throw InvalidArgument("replaceOrgan: empty reconstruction");
    validateParticles(r.particles, "replaceOrgan(" + organs[k].config.name + ")");
    // Build the new world state on a copy so that a throw leaves this one unchanged.
    Impl copy(*this);
    std::vector<bool> keep(copy.ps.size(), true);
    for (std::size_t i = 0; i < copy.ps.size(); ++i) keep[i] = copy.ps.organ[i] != k;
    copy.organs[k].surface = SurfaceBinding();
    copy.organs[k].tracked = SurfaceBinding();
    copy.compact(keep);
    copy.organs[k].rec = r;
    copy.organs[k].rest_surface = TriangleMesh();
    copy.organs[k].broken = 0;
    copy.appendOrgan(k);
    copy.last_placement = PlacementResult();
    if (placement.check) copy.placeNewOrgan(k);
    copy.requireParticleLimit(copy.ps.size(), "the new model of '" + organs[k].config.name + "'");
    std::string why;
    if (copy.firstSubsteps(&why) > scene.integrator.max_substeps)
      throw InvalidArgument("replaceOrgan(" + organs[k].config.name + "): " + why);
    copy.rebuildLennardJones();
    *this = std::move(copy);
  }

  /// The new model of organ k (just appended) against the other organs and the obstacles at their
  /// current placement (organ_placement.hpp): by replaceOrgan, relaxed (the relaxed positions
  /// become its model and rest state) or refused (InvalidArgument). At the start (`at_start`),
  /// only a model that lies inside (more than max_overlap_fraction of its particles overlap) is
  /// refused (ConfigError); a shallower overlap is left to the contacts as before, since a driven
  /// obstacle's start position may be a parameter (a calibration's travel) that a relaxation would
  /// bake into the rest state. @return true when it was relaxed.
  bool placeNewOrgan(int k, bool at_start = false) {
    std::vector<std::string> names;
    for (const auto& o : organs) names.push_back(o.config.name);
    std::vector<bool> fixed(ps.size());
    for (std::size_t i = 0; i < ps.size(); ++i) fixed[i] = ps.isFixed(i);
    std::vector<Vec3> pos = ps.position;
    OrganPlacementOptions opt = placement;
    if (at_start) opt.relax_sweeps = 0;  // measure only
    last_placement = placeOrgan(&pos, ps.radius, ps.organ, fixed, k, names, obstacles, opt);
    const PlacementResult& pr = last_placement;
    const bool inside = static_cast<double>(pr.overlapping) >
                        placement.max_overlap_fraction * static_cast<double>(pr.particles);
    if (at_start && !inside) return false;
    if (!pr.placed()) {
      const std::string what =
          (at_start ? scene.source + ": the model of organ '" : "the new model of '") + names[k] +
          "' overlaps " + overlapText(pr.before) + ": ";
      const std::string refused = at_start
                                      ? ": the scene is refused (move the organ or the obstacle)"
                                      : ": the model is refused, the previous one is kept";
      std::string why;
      if (inside) {
        why = what + std::to_string(pr.overlapping) + " of its " + std::to_string(pr.particles) +
              " particles (" +
              formatNumber(100.0 * static_cast<double>(pr.overlapping) /
                           static_cast<double>(pr.particles)) +
              " %), above the " + formatNumber(100.0 * placement.max_overlap_fraction) +
              " % a relaxation may move: it lies inside, not against" + refused;
      } else {
        why = what + std::to_string(pr.sweeps) +
              " relaxation sweeps with the other organs and the obstacles fixed (a particle " +
              "moving at most " + formatNumber(placement.max_shift) + " radii) leave " +
              overlapText(pr.after) + refused;
      }
      if (at_start) throw ConfigError(why);
      throw InvalidArgument(why);
    }
    if (pr.moved == 0) return false;
    std::size_t j = 0;
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (ps.organ[i] == k) organs[k].rec.particles.position[j++] = pos[i];
    // Rebuilt from the relaxed model: springs, bindings and rest state follow it.
    std::vector<bool> keep(ps.size(), true);
    for (std::size_t i = 0; i < ps.size(); ++i) keep[i] = ps.organ[i] != k;
    organs[k].surface = SurfaceBinding();
    organs[k].tracked = SurfaceBinding();
    compact(keep);
    organs[k].rest_surface = TriangleMesh();
    appendOrgan(k);
    return true;
  }

  Impl(const Impl&) = default;
  Impl& operator=(const Impl&) = default;
  Impl& operator=(Impl&&) = default;
};

// =============================================================================================
World::World(const SceneConfig& scene, bool reconstruct, Progress progress)
    : impl_(std::make_unique<Impl>(scene, reconstruct, progress)) {}
World::~World() = default;
World::World(const World& o) : impl_(std::make_unique<Impl>(*o.impl_)) {}
World& World::operator=(const World& o) {
  if (this != &o) impl_ = std::make_unique<Impl>(*o.impl_);
  return *this;
}

double World::time() const { return impl_->time; }
double World::dt() const { return impl_->scene.integrator.dt; }

StepReport World::step() {
  impl_->approachLiveTarget();
  return impl_->step();
}

StepReport World::advance(double duration) {
  if (!(duration >= 0.0) || !std::isfinite(duration))
    throw InvalidArgument("advance: duration must be >= 0 and finite");
  StepReport total;
  total.substeps = 1;
  const double end = impl_->time + duration - 1e-12 * std::max(1.0, duration);
  while (impl_->time < end) {
    impl_->approachLiveTarget();
    const StepReport r = impl_->step();
    total.substeps = std::max(total.substeps, r.substeps);
    total.refused_steps += r.refused_steps;
    if (!r.ok) {
      total.ok = false;
      total.message = r.message;
      return total;
    }
  }
  return total;
}

const ParticleSet& World::particles() const { return impl_->ps; }

std::vector<std::string> World::organNames() const {
  std::vector<std::string> n;
  for (const auto& o : impl_->organs) n.push_back(o.config.name);
  return n;
}

std::vector<OrganMetrics> World::metrics() const {
  std::vector<OrganMetrics> m;
  for (std::size_t k = 0; k < impl_->organs.size(); ++k)
    m.push_back(impl_->metrics(static_cast<int>(k)));
  return m;
}

OrganMetrics World::organMetrics(const std::string& organ) const {
  return impl_->metrics(impl_->organIndex(organ));
}

std::vector<NamedMesh> World::surfaces() const {
  std::vector<NamedMesh> out;
  for (std::size_t k = 0; k < impl_->organs.size(); ++k) {
    if (impl_->organs[k].rest_surface.vertices.empty()) continue;
    out.push_back({impl_->organs[k].config.name, impl_->deformedSurface(static_cast<int>(k))});
  }
  return out;
}

std::vector<NamedMesh> World::implicitSurfaces(bool all_organs) const {
  std::vector<NamedMesh> out;
  for (std::size_t k = 0; k < impl_->organs.size(); ++k) {
    const OrganRuntime& o = impl_->organs[k];
    if (!all_organs && !o.config.surface.implicit) continue;
    const std::vector<Index> idx = impl_->organParticles(static_cast<int>(k));
    if (idx.empty()) continue;
    ParticleSurfaceOptions opt;
    opt.cell = o.config.surface.implicit_cell;
    out.push_back({o.config.name, particleSurface(impl_->ps.position, impl_->ps.radius, idx, opt)});
  }
  return out;
}

std::vector<ObstacleView> World::obstacles() const {
  std::vector<ObstacleView> v;
  for (const auto& o : impl_->obstacles) v.push_back(o.view());
  return v;
}

void World::replaceOrgan(const std::string& organ, const OrganReconstruction& rec) {
  impl_->replaceOrgan(impl_->organIndex(organ), rec);
}

void World::setPlacementOptions(const OrganPlacementOptions& options) {
  options.validate();
  impl_->placement = options;
}
const OrganPlacementOptions& World::placementOptions() const { return impl_->placement; }
const PlacementResult& World::lastPlacement() const { return impl_->last_placement; }

const OrganReconstruction& World::organReconstruction(const std::string& organ) const {
  return impl_->organs[impl_->organIndex(organ)].rec;
}

void World::pushRespirationSample(double time_s, double amplitude, std::optional<double> phase) {
  impl_->respiration.pushSample(time_s, amplitude, phase);
}

void World::setRespiration(const std::string& yaml_driver) {
  RespirationConfig c = parseRespiration(yaml_driver, impl_->scene.base_dir);
  RespirationSignal s(c);
  impl_->respiration = s;
  impl_->scene.respiration = c;
  impl_->obstacle_time = -1.0;
  impl_->forgetLiveInput();  // a new driver has no samples: a live one starts from its baseline
}

void World::feedRespiration(double amplitude, std::optional<double> phase) {
  if (!std::isfinite(amplitude) || (phase && !std::isfinite(*phase)))
    throw InvalidArgument("respiration sample: NaN/Inf value");
  Impl& w = *impl_;
  if (!(w.respiration_rate > 0.0)) {
    w.pushLive(amplitude, phase);
    return;
  }
  if (phase) w.pushLive(w.live_applied, phase);  // the phase at once, the amplitude rate-limited
  w.live_target = amplitude;
  w.live_pending = w.live_target != w.live_applied;
}

void World::setRespirationRateLimit(double rate) {
  if (!std::isfinite(rate) || rate < 0.0)
    throw InvalidArgument("respiration rate limit: must be finite and >= 0 (got " +
                          formatNumber(rate) + ")");
  impl_->respiration_rate = rate;
}

bool World::respirationInputSettled() const { return !impl_->live_pending; }

double World::respirationAmplitude() const { return impl_->respiration.amplitude(impl_->time); }
double World::respirationPhase() const { return impl_->respiration.phase(impl_->time); }

void World::setObstacleMotion(const std::string& obstacle, const std::string& yaml_motion) {
  const int k = impl_->obstacleIndex(obstacle);
  const MotionConfig motion = parseMotion(yaml_motion, impl_->scene.base_dir);
  // As SceneConfig::validate: every scale stays > 0 over the signal's amplitude range.
  const std::pair<double, double> range = impl_->scene.respiration.amplitudeRange();
  const double s_min = motion.smallestScale(range);
  if (!(s_min > 0.0))
    throw ConfigError("obstacle '" + obstacle + "': motion.expansion: a scale reaches " +
                      formatNumber(s_min) + " over the respiration amplitude range [" +
                      formatNumber(range.first) + ", " + formatNumber(range.second) +
                      "]; it must stay > 0");
  impl_->obstacles[k].setMotion(motion);
  impl_->obstacle_time = -1.0;
}

void World::setObstaclePose(const std::string& obstacle, const Isometry3& pose) {
  const int k = impl_->obstacleIndex(obstacle);
  impl_->obstacles[k].setExternalPose(pose);
}

int World::addParticles(const std::string& organ, const Vec3& where, double region_radius,
                        int count) {
  return impl_->addParticles(impl_->organIndex(organ), where, region_radius, count);
}

int World::removeParticles(const std::string& organ, const Vec3& where, double region_radius,
                           int count) {
  return impl_->removeParticles(impl_->organIndex(organ), where, region_radius, count);
}

void World::reset() {
  // The clock goes back to 0: a live driver forgets the samples it was given at later times (it
  // keeps samples in time order only) and starts again from its baseline, before the obstacles
  // are placed at time 0.
  if (impl_->scene.respiration.model == RespirationConfig::Model::kLive) {
    impl_->respiration = RespirationSignal(impl_->scene.respiration);
  }
  impl_->forgetLiveInput();
  impl_->rebuildAll();
  impl_->refreshPotentialEnergy();
}

// World file: "POMWORLD" + u32 version 1 + u32 organ count, then per organ: u32 name length,
// name bytes, u64 model length, the organ's model in recon's native format (model_io.hpp, which
// carries its own checksum).
namespace {
constexpr char kWorldMagic[8] = {'P', 'O', 'M', 'W', 'O', 'R', 'L', 'D'};
template <class T>
void putRaw(std::string* out, T v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <class T>
T getRaw(const std::string& in, std::size_t* at, const std::string& path) {
  if (*at + sizeof(T) > in.size())
    throw ParseError(path + ": truncated world file at byte " + std::to_string(*at));
  T v;
  std::memcpy(&v, in.data() + *at, sizeof(T));
  *at += sizeof(T);
  return v;
}
}  // namespace

void World::save(const std::string& path) const {
  std::string out(kWorldMagic, 8);
  putRaw<std::uint32_t>(&out, 1);
  putRaw<std::uint32_t>(&out, static_cast<std::uint32_t>(impl_->organs.size()));
  for (const auto& o : impl_->organs) {
    putRaw<std::uint32_t>(&out, static_cast<std::uint32_t>(o.config.name.size()));
    out += o.config.name;
    const std::string m = encodeModel(o.rec);
    putRaw<std::uint64_t>(&out, m.size());
    out += m;
  }
  writeFileAtomically(path, out, "world file");  // a kill mid-save leaves the old file
}

void World::load(const std::string& path) {
  const std::optional<std::string> file = readRegularFile(path, kMaxModelFileBytes, "world file");
  if (!file) throw Error(ErrorCode::kFileNotFound, path + ": cannot open");
  const std::string& in = *file;
  if (in.size() < 16 || in.compare(0, 8, std::string(kWorldMagic, 8)) != 0)
    throw ParseError(path + ": not a world file (bad magic)");
  std::size_t at = 8;
  const auto version = getRaw<std::uint32_t>(in, &at, path);
  if (version != 1)
    throw ParseError(path + ": unknown world file version " + std::to_string(version));
  const auto count = getRaw<std::uint32_t>(in, &at, path);
  if (count > 10000) throw ParseError(path + ": implausible organ count");
  std::vector<std::pair<std::string, OrganReconstruction>> models;
  for (std::uint32_t k = 0; k < count; ++k) {
    const auto n = getRaw<std::uint32_t>(in, &at, path);
    if (at + n > in.size()) throw ParseError(path + ": truncated organ name");
    std::string name = in.substr(at, n);
    at += n;
    const auto len = getRaw<std::uint64_t>(in, &at, path);
    if (at + len > in.size()) throw ParseError(path + ": truncated model of '" + name + "'");
    models.emplace_back(name, decodeModel(in.substr(at, len), path + ":" + name));
    at += len;
    impl_->organIndex(models.back().first);  // NotFound for an organ this scene does not have
  }
  if (at != in.size()) throw ParseError(path + ": trailing bytes");
  Impl copy(*impl_);
  copy.placement.check = false;  // the saved models are placed together, not one by one
  for (auto& m : models) copy.replaceOrgan(copy.organIndex(m.first), m.second);
  copy.placement = impl_->placement;
  *impl_ = std::move(copy);
}

const SceneConfig& World::scene() const { return impl_->scene; }
double World::potentialEnergy() const { return impl_->potentialEnergyNow(); }
double World::totalEnergy() const { return kineticEnergy(impl_->ps) + impl_->potentialEnergyNow(); }
const std::vector<Vec3>& World::restPositions() const { return impl_->rest; }
std::size_t World::stepCount() const { return impl_->steps; }
double World::springStepLimit() const { return impl_->springStepLimit(); }
void World::setThreads(int threads) {
  if (threads < 1 || threads > 256)
    throw InvalidArgument("setThreads: threads must be in [1, 256]");
  impl_->pool.threads = threads;
  impl_->scene.integrator.threads = threads;
}
void World::setTimeXpbdPhases(bool on) { impl_->xpbd_work.setTimePhases(on); }
const XpbdPhaseTimes& World::xpbdPhaseTimes() const { return impl_->xpbd_work.phaseTimes(); }

}  // namespace core
}  // namespace particle_organ_model
