#include "particle_organ_model/core/engine/neighbor_search.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/parallel.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#endif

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

// The candidates of one stencil row: the sorted particles [k0, k1), shifted by (hx, hy, hz)
// (a periodic image; 0 in an open domain).
struct RunRange {
  Index k0, k1;
  double hx, hy, hz;
};

// One row of the build: the particles of the runs (coordinates sx, sy, sz in cell order,
// original indices sid) that lie closer than sqrt(rl2) to (xi, yi, zi) and have an index below
// `below`, appended to out in run order. Returns their count; out has room for the sum of the
// run lengths + 16.
std::size_t lowerRowScalar(const double* sx, const double* sy, const double* sz, const Index* sid,
                           const RunRange* runs, int nruns, Index below, double xi, double yi,
                           double zi, double rl2, Index* out) {
  std::size_t count = 0;
  for (int r = 0; r < nruns; ++r) {
    const RunRange& u = runs[r];
    for (Index k = u.k0; k < u.k1; ++k) {
      // (p_j + shift) - p_i, NeighborSearch::displacement's b - a.
      const double dx = (sx[k] + u.hx) - xi, dy = (sy[k] + u.hy) - yi, dz = (sz[k] + u.hz) - zi;
      const double r2 = dx * dx + dy * dy + dz * dz;
      out[count] = sid[k];
      count += static_cast<std::size_t>((r2 < rl2) & (sid[k] < below));
    }
  }
  return count;
}

#if defined(__GNUC__) && defined(__x86_64__)
#define POM_HAVE_AVX512_ROW 1
// GCC writes most AVX-512 intrinsics as plain vector arithmetic, which -ffp-contract=fast (the
// GNU dialect's default) would fuse into multiply-adds: off, so each operation rounds as the
// scalar code's does.
#pragma GCC push_options
#pragma GCC optimize("fp-contract=off")
// The same, 8 candidates at a time (the same arithmetic, so the same decisions).
__attribute__((target("avx512f,avx512vl,popcnt"))) std::size_t lowerRowAvx512(
    const double* sx, const double* sy, const double* sz, const Index* sid, const RunRange* runs,
    int nruns, Index below, double xi, double yi, double zi, double rl2, Index* out) {
  const __m512d X = _mm512_set1_pd(xi), Y = _mm512_set1_pd(yi), Z = _mm512_set1_pd(zi);
  const __m512d R = _mm512_set1_pd(rl2);
  const __m256i B = _mm256_set1_epi32(below);
  std::size_t count = 0;
  for (int r = 0; r < nruns; ++r) {
    const RunRange& u = runs[r];
    const __m512d HX = _mm512_set1_pd(u.hx), HY = _mm512_set1_pd(u.hy), HZ = _mm512_set1_pd(u.hz);
    for (Index k = u.k0; k < u.k1; k += 8) {
      const Index left = u.k1 - k;
      const __mmask8 valid =
          left >= 8 ? static_cast<__mmask8>(0xff) : static_cast<__mmask8>((1u << left) - 1u);
      const __m512d dx = _mm512_sub_pd(_mm512_add_pd(_mm512_maskz_loadu_pd(valid, sx + k), HX), X);
      const __m512d dy = _mm512_sub_pd(_mm512_add_pd(_mm512_maskz_loadu_pd(valid, sy + k), HY), Y);
      const __m512d dz = _mm512_sub_pd(_mm512_add_pd(_mm512_maskz_loadu_pd(valid, sz + k), HZ), Z);
      const __m512d r2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                                       _mm512_mul_pd(dz, dz));
      const __m256i ids = _mm256_maskz_loadu_epi32(valid, sid + k);
      __mmask8 m = _mm512_mask_cmp_pd_mask(valid, r2, R, _CMP_LT_OQ);
      m &= _mm256_cmplt_epi32_mask(ids, B);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + count),
                          _mm256_maskz_compress_epi32(m, ids));
      count += static_cast<std::size_t>(__builtin_popcount(m));
    }
  }
  return count;
}
#pragma GCC pop_options
#endif

using LowerRowFn = std::size_t (*)(const double*, const double*, const double*, const Index*,
                                   const RunRange*, int, Index, double, double, double, double,
                                   Index*);

LowerRowFn pickLowerRow() {
#ifdef POM_HAVE_AVX512_ROW
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl")) {
    return &lowerRowAvx512;
  }
#endif
  return &lowerRowScalar;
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
  if (n > static_cast<std::size_t>(std::numeric_limits<Index>::max() / 2)) {
    throw InvalidArgument("NeighborSearch: too many particles (" + std::to_string(n) + ")");
  }
  const double rl = listRadius();
  const double rl2 = rl * rl;
  const bool periodic = options_.periodic;

  // Grid geometry: cells of edge >= rl / 2 (a stencil of 5 x 5 x 5 cells, R = 2), or >= rl
  // (3 x 3 x 3, R = 1) where the half-size cells would exceed ~ 2 #particles + 64.
  const double max_cells = 2.0 * static_cast<double>(n) + 64.0;
  Vec3 origin;
  int nc[3];
  Vec3 cell;
  int reach = 2;
  if (periodic) {
    origin = options_.box.min;
    for (int pass = 0; pass < 2; ++pass) {
      const double want = pass == 0 ? 0.5 * rl : rl;
      for (int k = 0; k < 3; ++k) {
        nc[k] = cellsFor(length_[k], want);
        cell[k] = length_[k] / nc[k];
      }
      reach = pass == 0 ? 2 : 1;
      if (static_cast<double>(nc[0]) * nc[1] * nc[2] <= max_cells) break;
    }
  } else {
    Aabb bb;
    for (const auto& p : positions) bb.extend(p);
    if (n == 0) bb.extend(Vec3::Zero());
    origin = bb.min;
    double edge = 0.5 * rl;
    const Vec3 span = bb.size();
    for (;;) {
      for (int k = 0; k < 3; ++k) nc[k] = cellsFor(span[k], edge) + 1;
      if (static_cast<double>(nc[0]) * nc[1] * nc[2] <= max_cells) break;
      edge *= 1.5;
    }
    reach = edge >= rl ? 1 : 2;
    cell = Vec3::Constant(edge);
  }
  const std::size_t ncell = static_cast<std::size_t>(nc[0]) * nc[1] * nc[2];
  // Below this many particles the build runs on the calling thread.
  constexpr std::size_t kParallelMin = 2048;

  // Bin (counting sort, stable: each cell holds its particles in ascending index). Coordinates
  // are the positions themselves in an open domain and wrapped into the box when periodic.
  std::vector<Index>& cell_of = cell_of_;
  std::vector<Index>& start = start_;
  std::vector<Index>& sorted = sorted_;
  cell_of.resize(n);
  wrapped_.resize(periodic ? n : 0);
  parallelChunks(pool, n, kParallelMin, [&](std::size_t lo, std::size_t hi, int) {
    for (std::size_t i = lo; i < hi; ++i) {
      int c[3];
      Vec3 w = positions[i];
      for (int k = 0; k < 3; ++k) {
        if (periodic) {
          double q = positions[i][k] - origin[k];
          q -= length_[k] * std::floor(q * inv_length_[k]);
          if (!(q < length_[k])) q = 0.0;
          w[k] = q;
          c[k] = std::min(nc[k] - 1, std::max(0, static_cast<int>(q / cell[k])));
        } else {
          const double q = std::floor((positions[i][k] - origin[k]) / cell[k]);
          c[k] = std::min(nc[k] - 1, std::max(0, static_cast<int>(q)));
        }
      }
      if (periodic) wrapped_[i] = w;
      cell_of[i] =
          static_cast<Index>((static_cast<std::size_t>(c[2]) * nc[1] + c[1]) * nc[0] + c[0]);
    }
  });
  const std::vector<Vec3>& coords = periodic ? wrapped_ : positions;
  start.assign(ncell + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++start[cell_of[i] + 1];
  for (std::size_t c = 0; c < ncell; ++c) start[c + 1] += start[c];
  sorted.resize(n);
  {
    std::vector<Index> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) sorted[fill[cell_of[i]]++] = static_cast<Index>(i);
  }
  // The coordinates in cell order (contiguous runs of cells along x are contiguous here).
  sx_.resize(n);
  sy_.resize(n);
  sz_.resize(n);
  parallelChunks(pool, n, kParallelMin, [&](std::size_t lo, std::size_t hi, int) {
    for (std::size_t k = lo; k < hi; ++k) {
      const Vec3& p = coords[static_cast<std::size_t>(sorted[k])];
      sx_[k] = p.x();
      sy_[k] = p.y();
      sz_[k] = p.z();
    }
  });

  // Pass 1, parallel over particles: the lower neighbours (index < j) of every particle j, in
  // stencil order, into the buffer of j's chunk (their count into lower_[j]).
  const int nt = pool && n >= kParallelMin ? pool->threads() : 1;
  parts_.resize(static_cast<std::size_t>(nt));
  lower_.resize(n);
  static const LowerRowFn best_row = pickLowerRow();
  const LowerRowFn lower_row = options_.portable_build ? &lowerRowScalar : best_row;
  parallelChunks(pool, n, kParallelMin, [&](std::size_t lo, std::size_t hi, int t) {
    std::vector<Index>& out = parts_[static_cast<std::size_t>(t)];
    std::size_t at = 0;
    RunRange runs[75];
    Index runs_cell = -1;  // the cell whose stencil `runs` holds
    int nruns = 0;
    std::size_t candidates = 0;
    for (std::size_t j = lo; j < hi; ++j) {
      const Index cj = cell_of[j];
      if (cj != runs_cell) {
        runs_cell = cj;
        const int c[3] = {static_cast<int>(cj % nc[0]), static_cast<int>((cj / nc[0]) % nc[1]),
                          static_cast<int>(cj / (static_cast<Index>(nc[0]) * nc[1]))};
        nruns = 0;
        candidates = 0;
        for (int dz = -reach; dz <= reach; ++dz) {
          int cz = c[2] + dz;
          double hz = 0.0;
          if (periodic) {
            if (cz < 0) {
              cz += nc[2];
              hz = -length_[2];
            } else if (cz >= nc[2]) {
              cz -= nc[2];
              hz = length_[2];
            }
          } else if (cz < 0 || cz >= nc[2]) {
            continue;
          }
          for (int dy = -reach; dy <= reach; ++dy) {
            int cy = c[1] + dy;
            double hy = 0.0;
            if (periodic) {
              if (cy < 0) {
                cy += nc[1];
                hy = -length_[1];
              } else if (cy >= nc[1]) {
                cy -= nc[1];
                hy = length_[1];
              }
            } else if (cy < 0 || cy >= nc[1]) {
              continue;
            }
            const std::size_t base = (static_cast<std::size_t>(cz) * nc[1] + cy) * nc[0];
            // The x cells [c - R, c + R]: up to three runs (below 0, inside, beyond nc - 1).
            const int x0 = c[0] - reach, x1 = c[0] + reach;
            auto run = [&](int a, int b, double hx) {  // cells [a, b] of this (y, z) row
              if (a > b) return;
              RunRange& u = runs[nruns++];
              u.k0 = start[base + static_cast<std::size_t>(a)];
              u.k1 = start[base + static_cast<std::size_t>(b) + 1];
              u.hx = hx;
              u.hy = hy;
              u.hz = hz;
              candidates += static_cast<std::size_t>(u.k1 - u.k0);
            };
            if (periodic) {
              run(std::max(x0, 0 - nc[0]) + nc[0], std::min(x1, -1) + nc[0], -length_[0]);
              run(std::max(x0, 0), std::min(x1, nc[0] - 1), 0.0);
              run(std::max(x0, nc[0]) - nc[0], std::min(x1, 2 * nc[0] - 1) - nc[0], length_[0]);
            } else {
              run(std::max(x0, 0), std::min(x1, nc[0] - 1), 0.0);
            }
          }
        }
      }
      if (out.size() < at + candidates + 16) out.resize(2 * (at + candidates + 16));
      const Vec3& pj = coords[j];
      const std::size_t count =
          lower_row(sx_.data(), sy_.data(), sz_.data(), sorted.data(), runs, nruns,
                    static_cast<Index>(j), pj.x(), pj.y(), pj.z(), rl2, out.data() + at);
      lower_[j] = static_cast<Index>(count);
      at += count;
    }
  });

  // Pass 2 (a counting sort by the lower index): row i of the half list collects every j whose
  // lower neighbours hold i, visiting j in ascending order, so each row comes out ascending.
  offsets_.assign(n + 1, 0);
  for (int t = 0; t < nt; ++t) {
    std::size_t lo, hi;
    ThreadPool::chunk(n, nt, t, &lo, &hi);
    const Index* q = parts_[static_cast<std::size_t>(t)].data();
    for (std::size_t j = lo; j < hi; ++j)
      for (Index e = 0; e < lower_[j]; ++e) ++offsets_[static_cast<std::size_t>(*q++) + 1];
  }
  for (std::size_t i = 0; i < n; ++i) offsets_[i + 1] += offsets_[i];
  neighbors_.resize(static_cast<std::size_t>(offsets_[n]));
  {
    std::vector<Index>& fill = cell_of;  // reused: the bins are no longer needed
    std::copy(offsets_.begin(), offsets_.end() - 1, fill.begin());
    for (int t = 0; t < nt; ++t) {
      std::size_t lo, hi;
      ThreadPool::chunk(n, nt, t, &lo, &hi);
      const Index* q = parts_[static_cast<std::size_t>(t)].data();
      for (std::size_t j = lo; j < hi; ++j)
        for (Index e = 0; e < lower_[j]; ++e)
          neighbors_[static_cast<std::size_t>(fill[static_cast<std::size_t>(*q++)]++)] =
              static_cast<Index>(j);
    }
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
