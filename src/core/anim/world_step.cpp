// World: the time step: forces of the explicit schemes, the xpbd step, sub-stepping and
// roll-back, the stability limits, volume terms, events and the live respiration input.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/engine/external_forces.hpp"
#include "particle_organ_model/core/engine/integrators.hpp"
#include "particle_organ_model/core/engine/particle_ops.hpp"
#include "world_impl.hpp"

namespace particle_organ_model {
namespace core {

double World::Impl::springStepLimit() const {
  if (spring_dt_limit < 0.0) {
    stiffest_organ = -1;
    spring_dt_limit = kInf;
    ensureAttachments();
    if (springs.size() || !attachments.empty()) {
      std::vector<Mat3> diag(ps.size(), Mat3::Zero());
      std::vector<double> off(ps.size(), 0.0);
      springs.addBlockStiffness(ps, &diag, &off);
      // An attachment's stiffness k n n^T is bounded by k I for any normal n.
      for (const Attachment& at : attachments) diag[at.particle] += at.stiffness * Mat3::Identity();
      std::size_t i = ps.size();
      spring_dt_limit = stableTimeStepBlocks(ps, diag, off, &i);
      if (i < ps.size()) stiffest_organ = ps.organ[i];
    }
    // The explicit volume terms (applyPressure): each adds the rank-one stiffness
    // (K / |V0|) g g^T, g = grad V, whose M^-1-weighted largest eigenvalue is
    // w_v^2 = (K / |V0|) sum_i |g_i|^2 / m_i (the organ's breathing mode). With the links' bound
    // w_l = 2 / limit, Weyl's inequality bounds w_max^2 <= w_l^2 + sum_v w_v^2, which can be twice
    // the true value; power iteration on the whole stiffness (springs, attachments as k I, the
    // volume terms) estimates w_max^2 from below, and kStiffnessSafety times it is used when that
    // allows the longer step.
    std::vector<XpbdVolume> volumes;
    std::vector<int> volume_organ;
    for (std::size_t k = 0; k < organs.size() && !xpbd(); ++k)
      if (auto v = volumeTerm(static_cast<int>(k))) {
        volumes.push_back(*v);
        volume_organ.push_back(static_cast<int>(k));
      }
    if (!volumes.empty()) {
      const double wl = std::isfinite(spring_dt_limit) ? 2.0 / spring_dt_limit : 0.0;
      double w2 = wl * wl, w2_largest = 0.0;
      int largest_organ = -1;
      std::vector<std::vector<Vec3>> grads(volumes.size());
      for (std::size_t v = 0; v < volumes.size(); ++v) {
        boundVolume(volumes[v], ps.position, &grads[v]);
        double sum = 0.0;
        for (std::size_t i = 0; i < ps.size(); ++i)
          if (ps.mass[i] > 0.0 && !ps.isFixed(i)) sum += grads[v][i].squaredNorm() / ps.mass[i];
        const double wv2 = sum / volumes[v].compliance;
        w2 += wv2;
        if (wv2 > w2_largest) {
          w2_largest = wv2;
          largest_organ = volume_organ[v];
        }
      }
      const StiffnessProduct product = [&](const std::vector<Vec3>& u, std::vector<Vec3>* y) {
        for (const Spring& sp : springs.springs()) {
          if (sp.broken) continue;
          const Vec3 d = ps.position[sp.j] - ps.position[sp.i];
          const double l = d.norm();
          if (!(l > 0.0)) continue;
          const Vec3 e = d / l;
          const Vec3 f = sp.ks * e.dot(u[sp.i] - u[sp.j]) * e;
          (*y)[sp.i] += f;
          (*y)[sp.j] -= f;
        }
        for (const Attachment& at : attachments) (*y)[at.particle] += at.stiffness * u[at.particle];
        for (std::size_t v = 0; v < volumes.size(); ++v) {
          double gu = 0.0;
          for (std::size_t i = 0; i < ps.size(); ++i) gu += grads[v][i].dot(u[i]);
          const double c = gu / volumes[v].compliance;
          for (std::size_t i = 0; i < ps.size(); ++i) (*y)[i] += c * grads[v][i];
        }
      };
      const double estimate = kStiffnessSafety * largestModeSquared(ps, product);
      const double bound = std::min(w2, std::max(estimate, wl * wl));
      // The organ named in a refusal: the largest volume term's when it dominates the links.
      if (w2_largest > wl * wl) stiffest_organ = largest_organ;
      if (bound > 0.0) spring_dt_limit = 2.0 / std::sqrt(bound);
    }
  }
  return spring_dt_limit;
}

int World::Impl::firstSubsteps(std::string* why) const {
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
       << " s of the springs" << (attachments.empty() ? "" : " and attachments")
       << (volumeTerms().empty() ? "" : " and volume terms") << organ << " (2 / w_max, "
       << (volumeTerms().empty() ? "Gershgorin's bound" : "with the volume terms' estimate")
       << ") even "
       << "with max_substeps = " << scene.integrator.max_substeps << " (needs " << n
       << "): lower integrator.dt, raise integrator.max_substeps or soften links.ks"
       << (attachments.empty() ? "" : " or attach.stiffness")
       << (volumeTerms().empty() ? "" : " or bulk_modulus");
    *why = os.str();
  }
  return n;
}

std::optional<XpbdVolume> World::Impl::volumeTerm(int k) const {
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

std::vector<XpbdVolume> World::Impl::volumeTerms() const {
  std::vector<XpbdVolume> out;
  for (std::size_t k = 0; k < organs.size(); ++k)
    if (auto v = volumeTerm(static_cast<int>(k))) out.push_back(*v);
  return out;
}

double World::Impl::applyPressure(ParticleSet& p) const {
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

double World::Impl::forces(ParticleSet& p, double t) {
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

void World::Impl::refreshPotentialEnergy() {
  pe = 0.0;
  if (ps.empty()) return;
  ps.clearForces();
  h_current = scene.integrator.dt;
  pe = forces(ps, time);
  ps.clearForces();
}

double World::Impl::potentialEnergyNow() {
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

std::uint64_t World::Impl::springKey() const {
  std::uint64_t k = 1469598103934665603ull ^ ps.size();
  auto mix = [&k](std::uint64_t v) { k = (k ^ v) * 1099511628211ull; };
  for (const Spring& s : springs.springs()) {
    mix(static_cast<std::uint32_t>(s.i));
    mix(static_cast<std::uint32_t>(s.j));
    mix(s.broken ? 1u : 0u);
  }
  return k;
}

bool World::Impl::stepXpbd(double h, std::string* why) {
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
    const double scale = spr ? springRepulsionScale(static_cast<int>(k))
                             : (m_max >= kLjStiffCoreM ? kLjContactScale : 0.0);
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

bool World::Impl::stepOnce(double h, std::string* why) {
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

bool World::Impl::finishStep(double h) {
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

World::Impl::Snapshot World::Impl::snapshot() const {
  Snapshot s{ps, rest, drag, springs, {}, growing, time, pe, steps};
  for (const auto& o : organs) s.broken.push_back(o.broken);
  return s;
}

void World::Impl::restore(const Snapshot& s) {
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

void World::Impl::applyEvents() {
  while (next_event < scene.events.size() && scene.events[next_event].time <= time + 1e-12) {
    const EventConfig& e = scene.events[next_event++];
    const int k = organIndex(e.organ);
    if (e.type == EventConfig::Type::kAddParticles)
      addParticles(k, e.where, e.region_radius, e.count);
    else
      removeParticles(k, e.where, e.region_radius, e.count);
  }
}

StepReport World::Impl::step() {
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
                : ": an explicit step's limit counts the springs, attachments and volume terms, "
                  "not the "
                  "contact laws)");
  rep.message = os.str();
  return rep;
}

void World::Impl::pushLive(double amplitude, std::optional<double> phase) {
  const double t = std::max(time, live_time + 1e-9);
  respiration.pushSample(t, amplitude, phase);
  live_time = t;
}

void World::Impl::forgetLiveInput() {
  live_time = -1.0;
  live_applied = 0.0;
  live_pending = false;
}

void World::Impl::approachLiveTarget() {
  if (!(respiration_rate > 0.0) || !live_pending) return;
  const double max_change = respiration_rate * scene.integrator.dt;
  const double diff = live_target - live_applied;
  const double a =
      std::abs(diff) <= max_change ? live_target : live_applied + std::copysign(max_change, diff);
  pushLive(a, std::nullopt);
  live_applied = a;
  if (a == live_target) live_pending = false;
}

}  // namespace core
}  // namespace particle_organ_model
