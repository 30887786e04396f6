#include "particle_organ_model/core/anim/surface_binding.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/engine/neighbor_search.hpp"

namespace particle_organ_model {
namespace core {

void SurfaceBinding::nearest(const Vec3& q, const std::vector<Vec3>& pts,
                             const std::vector<Index>& candidates, std::vector<Index>* idx,
                             std::vector<double>* w) const {
  // Brute force over the candidates (skin particles): binding happens once per organ build.
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(k_), candidates.size());
  std::vector<std::pair<double, Index>> best;
  best.reserve(k + 1);
  for (Index c : candidates) {
    const double d2 = (pts[c] - q).squaredNorm();
    if (best.size() < k) {
      best.emplace_back(d2, c);
      std::push_heap(best.begin(), best.end());
    } else if (d2 < best.front().first) {
      std::pop_heap(best.begin(), best.end());
      best.back() = {d2, c};
      std::push_heap(best.begin(), best.end());
    }
  }
  std::sort(best.begin(), best.end());
  idx->clear();
  w->clear();
  double sum = 0.0;
  for (const auto& b : best) {
    const double wi = std::pow(std::sqrt(b.first) + 1e-12, -power_);
    idx->push_back(b.second);
    w->push_back(wi);
    sum += wi;
  }
  for (double& x : *w) x /= sum;
}

void SurfaceBinding::bind(const std::vector<Vec3>& points, const std::vector<Vec3>& rest,
                          const std::vector<Index>& candidates, int k, double power) {
  if (k < 1) throw InvalidArgument("surface binding: k must be >= 1");
  if (!(power >= 0.0)) throw InvalidArgument("surface binding: power must be >= 0");
  if (candidates.empty() && !points.empty())
    throw InvalidArgument("surface binding: no particle to bind to");
  k_ = k;
  power_ = power;
  rest_points_ = points;
  offsets_.assign(1, 0);
  particles_.clear();
  weights_.clear();
  std::vector<Index> idx;
  std::vector<double> w;
  if (candidates.size() <= 256) {
    for (const Vec3& q : points) {
      nearest(q, rest, candidates, &idx, &w);
      particles_.insert(particles_.end(), idx.begin(), idx.end());
      weights_.insert(weights_.end(), w.begin(), w.end());
      offsets_.push_back(static_cast<Index>(particles_.size()));
    }
    return;
  }
  // Many candidates: a cell grid; search balls of growing radius until k candidates are inside
  // (the k nearest are then among them: exact).
  std::vector<Vec3> cpos;
  cpos.reserve(candidates.size());
  Aabb box;
  for (Index c : candidates) {
    cpos.push_back(rest[c]);
    box.extend(rest[c]);
  }
  const double vol = std::max(box.size().prod(), 1e-30);
  const double cell = std::max(std::cbrt(vol / static_cast<double>(candidates.size())) * 2.0, 1e-9);
  CellGrid grid;
  grid.build(cpos, cell);
  std::vector<Index> local;
  for (const Vec3& q : points) {
    double r = cell;
    for (int iter = 0; iter < 64; ++iter, r *= 2.0) {
      local = grid.within(q, r);
      if (static_cast<int>(local.size()) >= std::min<int>(k, static_cast<int>(candidates.size())))
        break;
    }
    std::vector<Index> sub;
    sub.reserve(local.size());
    for (Index l : local) sub.push_back(candidates[l]);
    nearest(q, rest, sub, &idx, &w);
    particles_.insert(particles_.end(), idx.begin(), idx.end());
    weights_.insert(weights_.end(), w.begin(), w.end());
    offsets_.push_back(static_cast<Index>(particles_.size()));
  }
}

Vec3 SurfaceBinding::deformed(std::size_t i, const std::vector<Vec3>& positions,
                              const std::vector<Vec3>& rest) const {
  Vec3 d = Vec3::Zero();
  for (Index e = offsets_[i]; e < offsets_[i + 1]; ++e) {
    const Index p = particles_[e];
    d += weights_[e] * (positions[p] - rest[p]);
  }
  return rest_points_[i] + d;
}

void SurfaceBinding::deform(const std::vector<Vec3>& positions, const std::vector<Vec3>& rest,
                            std::vector<Vec3>* out) const {
  out->resize(rest_points_.size());
  for (std::size_t i = 0; i < rest_points_.size(); ++i) (*out)[i] = deformed(i, positions, rest);
}

void SurfaceBinding::remap(const std::vector<Index>& old_to_new,
                           const std::vector<Vec3>& current_points,
                           const std::vector<Vec3>& positions, const std::vector<Vec3>& rest,
                           const std::vector<Index>& candidates) {
  std::vector<Index> offsets{0}, parts;
  std::vector<double> ws;
  std::vector<Index> idx;
  std::vector<double> w;
  for (std::size_t i = 0; i < rest_points_.size(); ++i) {
    double sum = 0.0;
    const std::size_t start = parts.size();
    for (Index e = offsets_[i]; e < offsets_[i + 1]; ++e) {
      const Index old = particles_[e];
      const Index nw =
          old >= 0 && static_cast<std::size_t>(old) < old_to_new.size() ? old_to_new[old] : -1;
      if (nw < 0) continue;
      parts.push_back(nw);
      ws.push_back(weights_[e]);
      sum += weights_[e];
    }
    if (parts.size() > start && sum > 0.0) {
      for (std::size_t e = start; e < ws.size(); ++e) ws[e] /= sum;
    } else {
      // Lost every particle: rebind at its current position q_now, with q_rest chosen so that
      // q(t) = q_now now: q_rest = q_now - sum w (p - p_rest).
      parts.resize(start);
      ws.resize(start);
      if (candidates.empty()) {
        offsets.push_back(static_cast<Index>(parts.size()));
        continue;
      }
      nearest(current_points[i], positions, candidates, &idx, &w);
      Vec3 d = Vec3::Zero();
      for (std::size_t e = 0; e < idx.size(); ++e) d += w[e] * (positions[idx[e]] - rest[idx[e]]);
      rest_points_[i] = current_points[i] - d;
      parts.insert(parts.end(), idx.begin(), idx.end());
      ws.insert(ws.end(), w.begin(), w.end());
    }
    offsets.push_back(static_cast<Index>(parts.size()));
  }
  offsets_ = std::move(offsets);
  particles_ = std::move(parts);
  weights_ = std::move(ws);
}

int countComponents(std::size_t n, const std::vector<std::pair<Index, Index>>& edges,
                    std::vector<Index>* label) {
  std::vector<Index> parent(n), size(n, 1);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](Index x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  };
  int count = static_cast<int>(n);
  for (const auto& e : edges) {
    Index a = find(e.first), b = find(e.second);
    if (a == b) continue;
    if (size[a] < size[b]) std::swap(a, b);
    parent[b] = a;
    size[a] += size[b];
    --count;
  }
  if (label) {
    label->assign(n, -1);
    std::vector<Index> id(n, -1);
    Index next = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const Index r = find(static_cast<Index>(i));
      if (id[r] < 0) id[r] = next++;
      (*label)[i] = id[r];
    }
  }
  return count;
}

}  // namespace core
}  // namespace particle_organ_model
