#include "particle_organ_model/core/anim/organ_placement.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "particle_organ_model/core/anim/obstacle.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/engine/neighbor_search.hpp"

namespace particle_organ_model {
namespace core {

namespace {

/// Two particles of the new organ are kept at least this fraction of R_i + R_j apart (the
/// World's anti-overlap repulsion of spring organs starts there, kSpringRepulsionScale).
constexpr double kIntraScale = 0.85;

std::string mm(double metres) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g", metres * 1e3);
  return buf;
}

}  // namespace

void OrganPlacementOptions::validate() const {
  if (relax_sweeps < 0 || relax_sweeps > 100000) {
    throw InvalidArgument("placement relax_sweeps must be in [0, 100000], got " +
                          std::to_string(relax_sweeps));
  }
  if (!(tolerance >= 0.0 && tolerance <= 1.0)) {
    throw InvalidArgument("placement tolerance must be in [0, 1], got " +
                          std::to_string(tolerance));
  }
  if (!(max_overlap_fraction >= 0.0 && max_overlap_fraction <= 1.0)) {
    throw InvalidArgument("placement max_overlap_fraction must be in [0, 1], got " +
                          std::to_string(max_overlap_fraction));
  }
  if (!(max_shift >= 0.0 && max_shift <= 100.0)) {
    throw InvalidArgument("placement max_shift must be in [0, 100], got " +
                          std::to_string(max_shift));
  }
}

std::string overlapText(const std::vector<PlacementOverlap>& overlaps) {
  std::string s;
  for (const PlacementOverlap& o : overlaps) {
    if (!s.empty()) s += ", ";
    s += (o.obstacle ? "obstacle '" : "organ '") + o.with + "' (" + std::to_string(o.particles) +
         (o.particles == 1 ? " particle" : " particles") + ", up to " + mm(o.depth) + " mm deep)";
  }
  return s;
}

PlacementResult placeOrgan(std::vector<Vec3>* position, const std::vector<double>& radius,
                           const std::vector<std::int32_t>& organ_of,
                           const std::vector<bool>& fixed, int organ,
                           const std::vector<std::string>& organ_names,
                           const std::vector<Obstacle>& obstacles,
                           const OrganPlacementOptions& options) {
  options.validate();
  std::vector<Vec3>& pos = *position;
  const std::size_t n = pos.size();
  if (radius.size() != n || organ_of.size() != n || fixed.size() != n)
    throw InvalidArgument("placeOrgan: positions, radii, organs and fixed flags differ in size");
  if (organ < 0 || static_cast<std::size_t>(organ) >= organ_names.size())
    throw InvalidArgument("placeOrgan: organ index " + std::to_string(organ) + " out of range");

  std::vector<Index> mine, others;
  for (std::size_t i = 0; i < n; ++i)
    (organ_of[i] == organ ? mine : others).push_back(static_cast<Index>(i));
  PlacementResult result;
  if (mine.empty()) return result;

  std::vector<Vec3> other_pos;
  double r_other = 0.0, r_mine = 0.0;
  for (Index j : others) {
    other_pos.push_back(pos[j]);
    r_other = std::max(r_other, radius[j]);
  }
  for (Index i : mine) r_mine = std::max(r_mine, radius[i]);
  CellGrid other_grid;
  if (!others.empty()) other_grid.build(other_pos, 2.0 * std::max(r_other, r_mine));

  // Overlaps per organ (index k) and obstacle (organ_names.size() + index).
  const std::size_t n_with = organ_names.size() + obstacles.size();
  std::vector<double> pen(n_with);
  auto measure = [&](std::size_t* overlapping) {
    std::vector<PlacementOverlap> found(n_with);
    for (Index i : mine) {
      std::fill(pen.begin(), pen.end(), 0.0);
      const double ri = radius[i];
      if (!others.empty()) {
        other_grid.forEachWithin(pos[i], ri + r_other, [&](Index jl) {
          const Index j = others[jl];
          const double p = ri + radius[j] - (pos[i] - pos[j]).norm();
          double& q = pen[organ_of[j]];
          q = std::max(q, p);
        });
      }
      for (std::size_t o = 0; o < obstacles.size(); ++o) {
        Vec3 nrm;
        const double p = ri - obstacles[o].distance(pos[i], &nrm);
        double& q = pen[organ_names.size() + o];
        q = std::max(q, p);
      }
      bool any = false;
      for (std::size_t w = 0; w < n_with; ++w) {
        if (!(pen[w] > options.tolerance * ri)) continue;
        ++found[w].particles;
        found[w].depth = std::max(found[w].depth, pen[w]);
        any = true;
      }
      if (any && overlapping) ++*overlapping;
    }
    std::vector<PlacementOverlap> out;
    for (std::size_t w = 0; w < n_with; ++w) {
      if (found[w].particles == 0) continue;
      found[w].obstacle = w >= organ_names.size();
      found[w].with = found[w].obstacle ? obstacles[w - organ_names.size()].name() : organ_names[w];
      out.push_back(found[w]);
    }
    return out;
  };

  result.particles = mine.size();
  result.before = measure(&result.overlapping);
  result.after = result.before;
  if (result.before.empty()) return result;
  if (static_cast<double>(result.overlapping) >
      options.max_overlap_fraction * static_cast<double>(mine.size()))
    return result;  // inside, not against: not relaxed

  std::vector<Vec3> start(mine.size());
  for (std::size_t a = 0; a < mine.size(); ++a) start[a] = pos[mine[a]];
  std::vector<Vec3> mine_pos(mine.size());
  for (int s = 0; s < options.relax_sweeps && !result.after.empty(); ++s) {
    for (std::size_t a = 0; a < mine.size(); ++a) mine_pos[a] = pos[mine[a]];
    CellGrid mine_grid;
    mine_grid.build(mine_pos, 2.0 * r_mine);
    for (std::size_t a = 0; a < mine.size(); ++a) {
      const Index i = mine[a];
      if (fixed[i]) continue;
      const double ri = radius[i];
      Vec3 x = pos[i];
      for (const Obstacle& ob : obstacles) {
        Vec3 nrm;
        const double d = ob.distance(x, &nrm);
        if (d < ri) x += (ri - d) * nrm;
      }
      if (!others.empty()) {
        other_grid.forEachWithin(x, ri + r_other, [&](Index jl) {
          const Index j = others[jl];
          const Vec3 e = x - pos[j];
          const double d = e.norm();
          const double c = ri + radius[j];
          if (d < c && d > 0.0) x += (c - d) / d * e;
        });
      }
      // Stale grid positions (this sweep's start): look a little farther.
      mine_grid.forEachWithin(x, ri + 3.0 * r_mine, [&](Index bl) {
        if (static_cast<std::size_t>(bl) == a) return;
        const Index j = mine[bl];
        const Vec3 e = x - pos[j];
        const double d = e.norm();
        const double c = std::min(kIntraScale * (ri + radius[j]), (start[a] - start[bl]).norm());
        if (d < c && d > 0.0) x += 0.5 * (c - d) / d * e;
      });
      const Vec3 shift = x - start[a];
      const double limit = options.max_shift * ri;
      pos[i] = shift.norm() > limit ? Vec3(start[a] + shift * (limit / shift.norm())) : x;
    }
    result.sweeps = s + 1;
    result.after = measure(nullptr);
  }
  for (std::size_t a = 0; a < mine.size(); ++a) {
    const double d = (pos[mine[a]] - start[a]).norm();
    if (d > 0.0) ++result.moved;
    result.max_displacement = std::max(result.max_displacement, d);
  }
  return result;
}

}  // namespace core
}  // namespace particle_organ_model
