// World: materials (the link parameters of every organ, layer and zone), the pair law between
// them and the neighbour list it needs.
#include <algorithm>
#include <cmath>
#include <string>

#include "world_impl.hpp"

namespace particle_organ_model {
namespace core {

World::Impl::Material World::Impl::resolveMaterial(int organ, int layer, int zone) const {
  const OrganRuntime& o = organs[organ];
  const LinkConfig& L = o.config.links;
  Material m;
  m.organ = organ;
  m.layer = layer;
  m.zone = zone;
  const Layer* lay =
      layer >= 0 && layer < static_cast<int>(o.rec.layers.size()) ? &o.rec.layers[layer] : nullptr;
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

double World::Impl::springRepulsionScale(int k) const {
  return std::min(kSpringRepulsionScale,
                  std::max(kRestPairFloor, kRestPairMargin * organs[k].closest_rest_ratio));
}

int World::Impl::materialIndex(int organ, int layer, int zone) {
  for (std::size_t i = 0; i < materials.size(); ++i)
    if (materials[i].organ == organ && materials[i].layer == layer && materials[i].zone == zone)
      return static_cast<int>(i);
  materials.push_back(resolveMaterial(organ, layer, zone));
  return static_cast<int>(materials.size() - 1);
}

double World::Impl::edgeScale(int organ, std::size_t i) const {
  const OrganReconstruction& rec = organs[organ].rec;
  const int layer = rec.particles.layer[i];
  if (layer < 0 || layer >= static_cast<int>(rec.layers.size())) return 1.0;
  const double R = rec.layers[layer].radius;
  const double r = rec.particles.radius[i];
  return R > 0.0 && r < R ? r / R : 1.0;
}

int World::Impl::zoneOf(int organ, int layer, const Vec3& p) const {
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

void World::Impl::rebuildLennardJones() {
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
          zp.params.r0_scale = springRepulsionScale(A.organ);
          if (xpbd()) zp.params.epsilon = 1e-300;  // anti-overlap: a constraint
        }
      }
      opt.zone_pairs.push_back(zp);
    }
  lj.emplace(opt);
  rebuildNeighbors();
}

void World::Impl::rebuildNeighbors() {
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

}  // namespace core
}  // namespace particle_organ_model
