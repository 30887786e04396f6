// World: the organs assembled into one particle set: construction, the rest state (relaxation,
// bindings, springs from the reconstruction), compaction after removals, replacing an organ's
// model and placing it against the others.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "particle_organ_model/core/anim/organ_placement.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/engine/integrators.hpp"
#include "particle_organ_model/core/engine/particle_ops.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"
#include "particle_organ_model/core/recon/organ_builder.hpp"
#include "world_impl.hpp"

namespace particle_organ_model {
namespace core {

World::Impl::Impl(const SceneConfig& s, bool do_reconstruct, const Progress& progress)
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
  if (do_reconstruct && scene.contact.project_rest) {
    // contact.project_rest: a particle whose sphere crosses an obstacle's wall at rest (its organ's
    // boundary and the obstacle overlap by a few mm) is moved out before the springs take their
    // rest lengths: otherwise the first step's contact projection and attachments kick it (~1 m/s).
    const std::vector<Obstacle> walls = obstaclesAtRest();
    for (std::size_t k = 0; k < organs.size(); ++k) {
      double deepest = 0.0;
      const int moved = projectRestOutOfObstacles(static_cast<int>(k), walls, &deepest);
      if (moved > 0 && progress)
        progress(organs[k].config.name, 1.0,
                 std::to_string(moved) + " particles moved out of the obstacles (up to " +
                     formatNumber(1e3 * deepest) + " mm)");
    }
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
        throw ConfigError(scene.source + ": tracked_points[" + std::to_string(i) + "] '" + t.name +
                          "' at (" + formatNumber(t.position.x()) + ", " +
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

void World::Impl::requireParticleLimit(std::size_t total, const std::string& what) const {
  if (total > scene.max_particles)
    throw LimitExceeded(
        scene.source + ": " + what + " would make " + std::to_string(total) +
        " particles, more than max_particles = " + std::to_string(scene.max_particles));
}

int World::Impl::organIndex(const std::string& name) const {
  for (std::size_t k = 0; k < organs.size(); ++k)
    if (organs[k].config.name == name) return static_cast<int>(k);
  throw NotFound("unknown organ '" + name + "'");
}

int World::Impl::obstacleIndex(const std::string& name) const {
  for (std::size_t k = 0; k < obstacles.size(); ++k)
    if (obstacles[k].name() == name) return static_cast<int>(k);
  throw NotFound("unknown obstacle '" + name + "'");
}

bool World::Impl::anyLennardJonesOrgan() const {
  for (const auto& o : organs)
    if (o.config.links.mode == LinkMode::kLennardJones && !o.empty()) return true;
  return false;
}

std::vector<Index> World::Impl::organParticles(int organ) const {
  std::vector<Index> out;
  for (std::size_t i = 0; i < ps.size(); ++i)
    if (ps.organ[i] == organ) out.push_back(static_cast<Index>(i));
  return out;
}

std::vector<Index> World::Impl::skinParticles(int organ) const {
  const OrganRuntime& o = organs[organ];
  const int outer = static_cast<int>(o.rec.layers.size()) - 1;
  std::vector<Index> out;
  for (std::size_t i = 0; i < ps.size(); ++i)
    if (ps.organ[i] == organ && (ps.layer[i] == outer || (ps.flags[i] & kFlagBoundary)))
      out.push_back(static_cast<Index>(i));
  if (out.empty()) out = organParticles(organ);
  return out;
}

void World::Impl::appendOrgan(int k) {
  spring_dt_limit = -1.0;
  attach_stale = true;
  OrganRuntime& o = organs[k];
  o.rest_mass = 0.0;
  o.closest_rest_ratio = kInf;
  if (o.empty()) return;
  const ParticleSet& r = o.rec.particles;
  const Index first = static_cast<Index>(ps.size());
  for (std::size_t i = 0; i < r.size(); ++i) {
    const int layer = r.layer[i];
    const int zone = zoneOf(k, layer, r.position[i]);
    const int mat = materialIndex(k, layer, zone);
    const Material& m = materials[mat];
    const double e = edgeScale(k, i);
    const double radius = m.radius_override ? *m.radius_override * e : r.radius[i];
    const double mass = m.mass_override ? *m.mass_override * e * e * e : r.mass[i];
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
        o.closest_rest_ratio = std::min(o.closest_rest_ratio, l / (ps.radius[i] + ps.radius[j]));
        const Material& a = materials[ps.zone[i]];
        const Material& b = materials[ps.zone[j]];
        const double ks = a.ks + b.ks > 0 ? 2.0 * a.ks * b.ks / (a.ks + b.ks) : 0.0;
        springs.add(i, j, l, ks, 0.5 * (a.kd + b.kd), std::min(a.cohesion, b.cohesion));
      });
    }
  }
  bindOrgan(k);
}

bool World::Impl::organContains(const OrganRuntime& o, const Vec3& p) {
  if (o.rec.boundary) return o.rec.boundary->inside(p);
  return !o.rest_surface.triangles.empty() && windingNumberBruteForce(o.rest_surface, p) > 0.5;
}

void World::Impl::bindOrgan(int k) {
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

void World::Impl::rebuildAll() {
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

void World::Impl::relax() {
  int steps_needed = 0;
  for (const auto& o : organs) steps_needed = std::max(steps_needed, o.config.relax_steps);
  if (steps_needed == 0 || ps.empty()) return;
  std::vector<bool> active(organs.size());
  for (std::size_t k = 0; k < organs.size(); ++k) active[k] = organs[k].config.relax_steps > 0;
  // The quench is explicit: within half the links' stability limit, whatever the scene's dt (at
  // xpbd's large dt, or an explicit dt that the run sub-steps, a quench at dt would diverge).
  std::vector<double> diag(ps.size(), 0.0), off(ps.size(), 0.0);
  ns->update(ps.position);
  lj->addStiffness(ps, *ns, &diag, &off);
  springs.addStiffness(ps, &diag, &off);
  const double h = std::min(scene.integrator.dt, 0.5 * stableTimeStep(ps, diag, off));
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

void World::Impl::compact(const std::vector<bool>& keep) {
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

void World::Impl::replaceOrgan(int k, const OrganReconstruction& r) {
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
  if (scene.contact.project_rest) {
    // As at start (a model built elsewhere: calibration, the node's reconstruct service), against
    // the walls at rest; a saved model, already moved, stays as it is.
    double deepest = 0.0;
    copy.projectRestOutOfObstacles(k, copy.obstaclesAtRest(), &deepest);
  }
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

bool World::Impl::placeNewOrgan(int k, bool at_start) {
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
    const std::string refused = at_start ? ": the scene is refused (move the organ or the obstacle)"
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

}  // namespace core
}  // namespace particle_organ_model
