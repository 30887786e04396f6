// World: the outputs of one organ: its deformed surface, its components and its metrics.
#include <algorithm>
#include <utility>
#include <vector>

#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"
#include "world_impl.hpp"

namespace particle_organ_model {
namespace core {

TriangleMesh World::Impl::deformedSurface(int k) const {
  const OrganRuntime& o = organs[k];
  TriangleMesh m = o.rest_surface;
  o.surface.deform(ps.position, rest, &m.vertices);
  return m;
}

int World::Impl::components(int k) const {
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

OrganMetrics World::Impl::metrics(int k) const {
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

}  // namespace core
}  // namespace particle_organ_model
