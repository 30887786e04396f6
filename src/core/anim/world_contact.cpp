// World: obstacles (their shapes with cull and contact grids, their placement at time t),
// contact (the broad phase, the projection out of obstacles after a step) and the sliding
// attachments (OrganConfig::attach).
#include <algorithm>
#include <cmath>
#include <memory>
#include <thread>

#include "particle_organ_model/core/mesh/mesh_boundary.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"
#include "world_impl.hpp"

namespace particle_organ_model {
namespace core {

namespace {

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

}  // namespace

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

void World::Impl::updateObstacles(double t) {
  if (t == obstacle_time) return;
  const double a = respiration.amplitude(t);
  for (auto& o : obstacles) {
    const double lag = o.config().motion.lag;
    o.update(t, lag > 0.0 ? respiration.amplitude(t - lag) : a);
  }
  obstacle_time = t;
}

void World::Impl::ensureAttachments() const {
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
    for (const std::string& name : ac.obstacles) rules[k].obstacles.push_back(obstacleIndex(name));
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

double World::Impl::applyAttachments(ParticleSet& p) {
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

double World::Impl::attachmentStepLimit() const {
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

void World::Impl::prepareBroadPhase(std::size_t n) {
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

void World::Impl::resolveContacts() {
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

std::vector<Obstacle> World::Impl::obstaclesAtRest() const {
  std::vector<Obstacle> at_rest = obstacles;
  for (Obstacle& ob : at_rest) ob.reset(respiration.amplitude(-ob.config().motion.lag));
  return at_rest;
}

int World::Impl::projectRestOutOfObstacles(int k, const std::vector<Obstacle>& walls,
                                           double* deepest) {
  ParticleSet& r = organs[k].rec.particles;
  int moved = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (r.isFixed(i)) continue;
    // The radius the World gives the particle: its zone's, when the zone sets one.
    const int zone = zoneOf(k, r.layer[i], r.position[i]);
    const std::optional<double>& zr =
        zone >= 0 ? organs[k].config.zones[zone].params.radius : std::optional<double>();
    const double R = zr ? *zr * edgeScale(k, i) : r.radius[i];
    bool any = false;
    for (int pass = 0; pass < 2; ++pass) {
      bool again = false;
      for (const Obstacle& ob : walls) {
        Vec3 n;
        const double d = ob.distanceWithin(r.position[i], R, &n);
        // Centres inside an obstacle are left to the placement check (an organ inside a wall).
        if (!(d > 0.0 && d < R)) continue;
        r.position[i] += (R - d) * n;
        *deepest = std::max(*deepest, R - d);
        again = any = true;
      }
      if (!again) break;
    }
    moved += any ? 1 : 0;
  }
  return moved;
}

}  // namespace core
}  // namespace particle_organ_model
