#include "particle_organ_model/core/engine/neighbor_search.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/parallel.hpp"

namespace particle_organ_model {
namespace core {

namespace {

void checkFinite(const std::vector<Vec3>& points, const char* who) {
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      std::ostringstream s;
      s << who << ": position of particle " << i << " is not finite";
      throw InvalidArgument(s.str());
    }
  }
}

// Cells per axis for a span, capped so that the total stays near max_cells.
int cellsFor(double span, double cell) {
  const double n = std::floor(span / cell);
  return static_cast<int>(std::max(1.0, std::min(n, 1.0e6)));
}

inline int wrapIndex(int c, int n) {
  c %= n;
  return c < 0 ? c + n : c;
}

// Distinct cell indices along one axis around c (periodic wrap or clamp to the grid).
int axisStencil(int c, int n, bool periodic, int out[3]) {
  int k = 0;
  for (int d = -1; d <= 1; ++d) {
    int cc = c + d;
    if (periodic) {
      cc = wrapIndex(cc, n);
    } else if (cc < 0 || cc >= n) {
      continue;
    }
    bool dup = false;
    for (int q = 0; q < k; ++q) dup = dup || out[q] == cc;
    if (!dup) out[k++] = cc;
  }
  return k;
}

}  // namespace

void NeighborSearchOptions::validate() const {
  if (!std::isfinite(cutoff) || cutoff <= 0.0) {
    throw InvalidArgument("neighbor_search.cutoff must be finite and > 0, got " +
                          std::to_string(cutoff));
  }
  if (!std::isfinite(skin) || skin < 0.0) {
    throw InvalidArgument("neighbor_search.skin must be finite and >= 0, got " +
                          std::to_string(skin));
  }
  if (periodic) {
    if (box.empty() || !box.min.allFinite() || !box.max.allFinite()) {
      throw InvalidArgument("neighbor_search.box must be a finite, non-empty box when periodic");
    }
    const Vec3 len = box.size();
    const char* axes = "xyz";
    for (int a = 0; a < 3; ++a) {
      if (len[a] < 2.0 * (cutoff + skin)) {
        std::ostringstream s;
        s << "neighbor_search.box: periodic length along " << axes[a] << " (" << len[a]
          << ") must be >= 2 (cutoff + skin) = " << 2.0 * (cutoff + skin)
          << " for the minimum image convention";
        throw InvalidArgument(s.str());
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
void CellGrid::build(const std::vector<Vec3>& points, double cell_size) {
  if (!std::isfinite(cell_size) || cell_size <= 0.0) {
    throw InvalidArgument("CellGrid: cell size must be finite and > 0");
  }
  checkFinite(points, "CellGrid");
  points_ = points;
  Aabb bb;
  for (const auto& p : points_) bb.extend(p);
  if (points_.empty()) bb.extend(Vec3::Zero());
  origin_ = bb.min;
  cell_ = cell_size;
  const Vec3 span = bb.size();
  // Cap the cell count to ~ 2 #points + 64 so sparse sets do not allocate huge grids.
  const double max_cells = 2.0 * static_cast<double>(points_.size()) + 64.0;
  for (;;) {
    nx_ = cellsFor(span.x(), cell_) + 1;
    ny_ = cellsFor(span.y(), cell_) + 1;
    nz_ = cellsFor(span.z(), cell_) + 1;
    if (static_cast<double>(nx_) * ny_ * nz_ <= max_cells) break;
    cell_ *= 1.5;
  }
  const std::size_t ncell = static_cast<std::size_t>(nx_) * ny_ * nz_;
  std::vector<Index> cell_of(points_.size());
  cell_start_.assign(ncell + 1, 0);
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const Vec3 q = (points_[i] - origin_) / cell_;
    const int cx = std::min(nx_ - 1, static_cast<int>(q.x()));
    const int cy = std::min(ny_ - 1, static_cast<int>(q.y()));
    const int cz = std::min(nz_ - 1, static_cast<int>(q.z()));
    cell_of[i] = static_cast<Index>((static_cast<std::size_t>(cz) * ny_ + cy) * nx_ + cx);
    ++cell_start_[cell_of[i] + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) cell_start_[c + 1] += cell_start_[c];
  sorted_.assign(points_.size(), 0);
  std::vector<Index> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < points_.size(); ++i)
    sorted_[fill[cell_of[i]]++] = static_cast<Index>(i);
}

void CellGrid::forEachWithin(const Vec3& p, double radius,
                             const std::function<void(Index)>& fn) const {
  if (points_.empty() || !(radius > 0.0) || !p.allFinite()) return;
  const double r2 = radius * radius;
  const Vec3 lo = (p - origin_) / cell_ - Vec3::Constant(radius / cell_);
  const Vec3 hi = (p - origin_) / cell_ + Vec3::Constant(radius / cell_);
  auto clampi = [](double v, int n) {
    if (v < 0.0) return 0;
    if (v >= n - 1) return n - 1;
    return static_cast<int>(v);
  };
  if (hi.x() < 0 || hi.y() < 0 || hi.z() < 0 || lo.x() >= nx_ || lo.y() >= ny_ || lo.z() >= nz_) {
    return;
  }
  const int x0 = clampi(lo.x(), nx_), x1 = clampi(hi.x(), nx_);
  const int y0 = clampi(lo.y(), ny_), y1 = clampi(hi.y(), ny_);
  const int z0 = clampi(lo.z(), nz_), z1 = clampi(hi.z(), nz_);
  for (int cz = z0; cz <= z1; ++cz) {
    for (int cy = y0; cy <= y1; ++cy) {
      for (int cx = x0; cx <= x1; ++cx) {
        const std::size_t c = (static_cast<std::size_t>(cz) * ny_ + cy) * nx_ + cx;
        for (Index k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
          const Index j = sorted_[k];
          if ((points_[j] - p).squaredNorm() < r2) fn(j);
        }
      }
    }
  }
}

std::vector<Index> CellGrid::within(const Vec3& p, double radius) const {
  std::vector<Index> out;
  forEachWithin(p, radius, [&out](Index j) { out.push_back(j); });
  std::sort(out.begin(), out.end());
  return out;
}

bool CellGrid::anyWithin(const Vec3& p, double radius) const {
  // Small sets: the callback form is fine; an early exit is not worth a second code path.
  bool any = false;
  forEachWithin(p, radius, [&any](Index) { any = true; });
  return any;
}

// ---------------------------------------------------------------------------------------------
NeighborSearch::NeighborSearch(const NeighborSearchOptions& options) : options_(options) {
  options_.validate();
  if (options_.periodic) {
    length_ = options_.box.size();
    inv_length_ = length_.cwiseInverse();
  }
}

bool NeighborSearch::needsRebuild(const std::vector<Vec3>& positions) const {
  if (!valid_ || positions.size() != reference_.size()) return true;
  const double limit2 = 0.25 * options_.skin * options_.skin;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    // Not-finite compares false: force a rebuild, which reports the bad particle.
    if (!((positions[i] - reference_[i]).squaredNorm() <= limit2)) return true;
  }
  return false;
}

bool NeighborSearch::holdsPairsWithin(const std::vector<Vec3>& positions, double r) const {
  if (!valid_ || positions.size() != reference_.size() || !(r <= listRadius())) return false;
  const double half = 0.5 * (listRadius() - r);
  const double limit2 = half * half;
  for (std::size_t i = 0; i < positions.size(); ++i)
    if (!((positions[i] - reference_[i]).squaredNorm() <= limit2)) return false;
  return true;
}

bool NeighborSearch::update(const std::vector<Vec3>& positions, ThreadPool* pool) {
  if (!needsRebuild(positions)) return false;
  build(positions, pool);
  return true;
}

void NeighborSearch::build(const std::vector<Vec3>& positions, ThreadPool* pool) {
  checkFinite(positions, "NeighborSearch");
  const std::size_t n = positions.size();
  const double rl = listRadius();
  const double rl2 = rl * rl;
  const bool periodic = options_.periodic;

  // Grid geometry.
  Vec3 origin;
  int nc[3];
  Vec3 cell;
  if (periodic) {
    origin = options_.box.min;
    for (int k = 0; k < 3; ++k) {
      nc[k] = cellsFor(length_[k], rl);
      cell[k] = length_[k] / nc[k];
    }
  } else {
    Aabb bb;
    for (const auto& p : positions) bb.extend(p);
    if (n == 0) bb.extend(Vec3::Zero());
    origin = bb.min;
    double edge = rl;
    const double max_cells = 2.0 * static_cast<double>(n) + 64.0;
    const Vec3 span = bb.size();
    for (;;) {
      for (int k = 0; k < 3; ++k) nc[k] = cellsFor(span[k], edge) + 1;
      if (static_cast<double>(nc[0]) * nc[1] * nc[2] <= max_cells) break;
      edge *= 1.5;
    }
    cell = Vec3::Constant(edge);
  }
  const std::size_t ncell = static_cast<std::size_t>(nc[0]) * nc[1] * nc[2];
  // Below this many particles the build runs on the calling thread.
  constexpr std::size_t kParallelMin = 2048;

  // Bin (counting sort; the cells of the particles in parallel).
  std::vector<Index>& cell_of = cell_of_;
  std::vector<Index>& start = start_;
  std::vector<Index>& sorted = sorted_;
  cell_of.resize(n);
  parallelChunks(pool, n, kParallelMin, [&](std::size_t lo, std::size_t hi, int) {
    for (std::size_t i = lo; i < hi; ++i) {
      int c[3];
      for (int k = 0; k < 3; ++k) {
        const double q = std::floor((positions[i][k] - origin[k]) / cell[k]);
        if (periodic) {
          c[k] = wrapIndex(static_cast<int>(std::fmod(q, static_cast<double>(nc[k]))), nc[k]);
        } else {
          c[k] = std::min(nc[k] - 1, std::max(0, static_cast<int>(q)));
        }
      }
      cell_of[i] =
          static_cast<Index>((static_cast<std::size_t>(c[2]) * nc[1] + c[1]) * nc[0] + c[0]);
    }
  });
  start.assign(ncell + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++start[cell_of[i] + 1];
  for (std::size_t c = 0; c < ncell; ++c) start[c + 1] += start[c];
  sorted.resize(n);
  {
    std::vector<Index> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) sorted[fill[cell_of[i]]++] = static_cast<Index>(i);
  }

  // Half lists: the rows of a chunk of particles into the chunk's buffer (row lengths into
  // offsets_[i + 1]), then the buffers concatenated in chunk order.
  offsets_.assign(n + 1, 0);
  const int nt = pool && n >= kParallelMin ? pool->threads() : 1;
  parts_.resize(static_cast<std::size_t>(nt));
  parallelChunks(pool, n, kParallelMin, [&](std::size_t lo, std::size_t hi, int t) {
    std::vector<Index>& out = nt == 1 ? neighbors_ : parts_[static_cast<std::size_t>(t)];
    out.clear();
    if (nt == 1) out.reserve(n * 16);
    for (std::size_t i = lo; i < hi; ++i) {
      const std::size_t row = out.size();
      const Index ci = cell_of[i];
      const int cx = static_cast<int>(ci % nc[0]);
      const int cy = static_cast<int>((ci / nc[0]) % nc[1]);
      const int cz = static_cast<int>(ci / (static_cast<Index>(nc[0]) * nc[1]));
      int sx[3], sy[3], sz[3];
      const int kx = axisStencil(cx, nc[0], periodic, sx);
      const int ky = axisStencil(cy, nc[1], periodic, sy);
      const int kz = axisStencil(cz, nc[2], periodic, sz);
      const Vec3& pi = positions[i];
      for (int a = 0; a < kz; ++a) {
        for (int b = 0; b < ky; ++b) {
          for (int c = 0; c < kx; ++c) {
            const std::size_t cc =
                (static_cast<std::size_t>(sz[a]) * nc[1] + sy[b]) * nc[0] + sx[c];
            for (Index k = start[cc]; k < start[cc + 1]; ++k) {
              const Index j = sorted[k];
              if (j <= static_cast<Index>(i)) continue;
              if (displacement(pi, positions[j]).squaredNorm() < rl2) out.push_back(j);
            }
          }
        }
      }
      std::sort(out.begin() + static_cast<std::ptrdiff_t>(row), out.end());
      offsets_[i + 1] = static_cast<Index>(out.size() - row);
    }
  });
  for (std::size_t i = 0; i < n; ++i) offsets_[i + 1] += offsets_[i];
  if (nt > 1) {
    neighbors_.resize(static_cast<std::size_t>(offsets_[n]));
    std::vector<std::size_t> at(static_cast<std::size_t>(nt) + 1, 0);
    for (int t = 0; t < nt; ++t) at[t + 1] = at[t] + parts_[static_cast<std::size_t>(t)].size();
    parallelChunks(pool, n, kParallelMin, [&](std::size_t, std::size_t, int t) {
      const std::vector<Index>& part = parts_[static_cast<std::size_t>(t)];
      std::copy(part.begin(), part.end(), neighbors_.begin() + static_cast<std::ptrdiff_t>(at[t]));
    });
  }
  reference_ = positions;
  valid_ = true;
  ++builds_;
}

std::vector<std::pair<Index, Index>> NeighborSearch::pairsWithin(const std::vector<Vec3>& positions,
                                                                 double r) const {
  std::vector<std::pair<Index, Index>> out;
  const double r2 = r * r;
  const std::size_t n = std::min(size(), positions.size());
  for (std::size_t i = 0; i < n; ++i) {
    for (Index k = offsets_[i]; k < offsets_[i + 1]; ++k) {
      const Index j = neighbors_[k];
      if (displacement(positions[i], positions[j]).squaredNorm() < r2) {
        out.emplace_back(static_cast<Index>(i), j);
      }
    }
  }
  return out;
}

std::vector<std::pair<Index, Index>> NeighborSearch::bruteForcePairs(
    const std::vector<Vec3>& positions, double r, bool periodic, const Aabb& box) {
  std::vector<std::pair<Index, Index>> out;
  const double r2 = r * r;
  const Vec3 len = periodic ? box.size() : Vec3::Zero();
  for (std::size_t i = 0; i < positions.size(); ++i) {
    for (std::size_t j = i + 1; j < positions.size(); ++j) {
      Vec3 d = positions[j] - positions[i];
      if (periodic) {
        for (int k = 0; k < 3; ++k) d[k] -= len[k] * std::nearbyint(d[k] / len[k]);
      }
      if (d.squaredNorm() < r2) out.emplace_back(static_cast<Index>(i), static_cast<Index>(j));
    }
  }
  return out;
}

bool SymmetricNeighbors::update(const NeighborSearch& ns) {
  if (source_ == &ns && builds_ == ns.buildCount() && size() == ns.size() &&
      neighbors_.size() == 2 * ns.pairCount())
    return false;
  source_ = &ns;
  builds_ = ns.buildCount();
  const std::size_t n = ns.size();
  const auto& off = ns.offsets();
  const auto& nb = ns.neighbors();
  offsets_.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    offsets_[i + 1] += off[i + 1] - off[i];
    for (Index e = off[i]; e < off[i + 1]; ++e) ++offsets_[static_cast<std::size_t>(nb[e]) + 1];
  }
  for (std::size_t i = 0; i < n; ++i) offsets_[i + 1] += offsets_[i];
  neighbors_.resize(static_cast<std::size_t>(offsets_[n]));
  std::vector<Index> fill(offsets_.begin(), offsets_.end() - 1);
  // Lower neighbours (j < i) first, in ascending j (the outer loop), then the upper ones (> i,
  // ascending in the half list): every row ends up ascending.
  for (std::size_t i = 0; i < n; ++i)
    for (Index e = off[i]; e < off[i + 1]; ++e)
      neighbors_[static_cast<std::size_t>(fill[static_cast<std::size_t>(nb[e])]++)] =
          static_cast<Index>(i);
  for (std::size_t i = 0; i < n; ++i)
    for (Index e = off[i]; e < off[i + 1]; ++e)
      neighbors_[static_cast<std::size_t>(fill[i]++)] = nb[e];
  return true;
}

}  // namespace core
}  // namespace particle_organ_model
