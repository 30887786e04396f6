// World: filling and emptying (particles added in a region and grown to their radius, or removed
// from it).
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "world_impl.hpp"

namespace particle_organ_model {
namespace core {

int World::Impl::addParticles(int k, const Vec3& where, double region, int count) {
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

int World::Impl::removeParticles(int k, const Vec3& where, double region, int count) {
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

}  // namespace core
}  // namespace particle_organ_model
