#include "particle_organ_model/core/geometry/contact_grid.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/parallel.hpp"

namespace particle_organ_model {
namespace core {
namespace {

double angleBetween(const Vec3& a, const Vec3& b) {
  // atan2 form: accurate for small and large angles; a, b need not be unit.
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace

void ContactGridOptions::validate() const {
  auto positive = [](double v, const char* name, const char* unit) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw InvalidArgument(std::string("contact grid ") + name + " must be finite and > 0 [" +
                            unit + "], got " + std::to_string(v));
  };
  positive(spacing, "spacing", "m");
  positive(band, "band", "m");
  positive(tolerance, "tolerance", "m");
  positive(normal_tolerance, "normal_tolerance", "rad");
  positive(max_normal_spread, "max_normal_spread", "rad");
  if (max_nodes == 0) throw InvalidArgument("contact grid max_nodes must be > 0");
  if (threads < 1 || threads > 256)
    throw InvalidArgument("contact grid threads must be in 1..256, got " + std::to_string(threads));
}

namespace {

/// Blends the eight corners of a cell (weights w, corner offsets o_c in {0,1}^3): the value
/// sum w_c (d_c + 1/2 h n_c . (t - o_c)) and the unnormalised normal sum w_c n_c. The value is the
/// mean of the trilinear interpolant and of the nodes' first-order Taylor expansions, whose
/// second-order errors are opposite: for a smooth field its error is O(h^3) (the trilinear one
/// alone is O(h^2)).
template <class NodeT>
inline void blendCell(const NodeT* p, int sy, int sz, double tx, double ty, double tz, double h,
                      double* d, Vec3* n) {
  const double ux = 1.0 - tx, uy = 1.0 - ty, uz = 1.0 - tz;
  const double w[8] = {ux * uy * uz, tx * uy * uz, ux * ty * uz, tx * ty * uz,
                       ux * uy * tz, tx * uy * tz, ux * ty * tz, tx * ty * tz};
  const int off[8] = {0, 1, sy, sy + 1, sz, sz + 1, sz + sy, sz + sy + 1};
  double v = 0.0, nx = 0.0, ny = 0.0, nz = 0.0;
  for (int c = 0; c < 8; ++c) {
    const NodeT& q = p[off[c]];
    const double dx = tx - (c & 1), dy = ty - ((c >> 1) & 1), dz = tz - (c >> 2);
    v += w[c] * (q.d + 0.5 * h * (q.nx * dx + q.ny * dy + q.nz * dz));
    nx += w[c] * q.nx;
    ny += w[c] * q.ny;
    nz += w[c] * q.nz;
  }
  *d = v;
  *n = Vec3(nx, ny, nz);
}

}  // namespace

ContactGrid::ContactGrid(const ExactQuery& exact, const LowerBound& lower, const Aabb& bounds,
                         const ContactGridOptions& options)
    : options_(options) {
  const auto t_start = std::chrono::steady_clock::now();
  options_.validate();
  if (!exact) throw InvalidArgument("contact grid: null exact query");
  const LowerBound lb = lower ? lower : LowerBound([&exact](const Vec3& x) {
    Vec3 n;
    return exact(x, &n);
  });
  if (bounds.empty() || !bounds.min.allFinite() || !bounds.max.allFinite())
    throw InvalidArgument("contact grid: the solid has no finite bounds");
  h_ = options_.spacing;
  inv_h_ = 1.0 / h_;
  const double block = kB * h_;
  const double pad = options_.band + h_;
  double total_blocks = 1.0;
  for (int a = 0; a < 3; ++a) {
    const double ext = bounds.max[a] - bounds.min[a] + 2.0 * pad;
    const double nb = std::max(1.0, std::ceil(ext / block));
    total_blocks *= nb;
    // The block table alone: refuse before allocating it (max_nodes bounds it generously).
    if (total_blocks > static_cast<double>(options_.max_nodes))
      throw LimitExceeded("contact grid of spacing " + std::to_string(h_) +
                          " m: the region needs more than " + std::to_string(options_.max_nodes) +
                          " blocks");
    nb_[a] = static_cast<int>(nb);
    const double centre = 0.5 * (bounds.min[a] + bounds.max[a]);
    origin_[a] = centre - 0.5 * nb * block;
  }
  region_.min = origin_;
  region_.max = origin_ + block * Vec3(nb_[0], nb_[1], nb_[2]);
  const std::size_t nblocks = static_cast<std::size_t>(nb_[0]) * nb_[1] * nb_[2];
  stats_.blocks = nblocks;
  table_.assign(nblocks, kOutside);

  std::unique_ptr<ThreadPool> pool;
  if (options_.threads > 1) pool = std::make_unique<ThreadPool>(options_.threads);
  const auto nt = static_cast<std::size_t>(options_.threads);
  std::vector<std::size_t> exact_calls(nt, 0);
  const double band = options_.band;

  // 1. Blocks, by the lower bound at their centre (1-Lipschitz, |lb| <= |d|, the sign of d):
  //    |d(x)| >= |lb(x)| >= |lb(c)| - r for every x of the block.
  const double half_diag = 0.5 * block * std::sqrt(3.0);
  std::vector<double> centre_value(nblocks);
  auto blockIndex = [&](std::size_t b, std::size_t* bx, std::size_t* by, std::size_t* bz) {
    *bx = b % nb_[0];
    *by = (b / nb_[0]) % nb_[1];
    *bz = b / (static_cast<std::size_t>(nb_[0]) * nb_[1]);
  };
  auto blockCorner = [&](std::size_t b) {
    std::size_t bx, by, bz;
    blockIndex(b, &bx, &by, &bz);
    return Vec3(origin_ + block * Vec3(bx, by, bz));
  };
  parallelChunks(pool.get(), nblocks, 64, [&](std::size_t b0, std::size_t b1, int) {
    for (std::size_t b = b0; b < b1; ++b)
      centre_value[b] = lb(blockCorner(b) + Vec3::Constant(0.5 * block));
  });
  std::vector<std::size_t> alloc;
  for (std::size_t b = 0; b < nblocks; ++b) {
    const double v = centre_value[b];
    if (!std::isfinite(v)) throw NumericalError("contact grid: the distance bound is not finite");
    if (std::abs(v) <= band + half_diag) {
      alloc.push_back(b);
    } else {
      table_[b] = v > 0.0 ? kOutside : kInside;
    }
  }
  const std::size_t per_block = static_cast<std::size_t>(kN) * kN * kN;
  if (static_cast<double>(alloc.size()) * per_block > static_cast<double>(options_.max_nodes))
    throw LimitExceeded("contact grid of spacing " + std::to_string(h_) + " m and band " +
                        std::to_string(band) + " m needs " +
                        std::to_string(alloc.size() * per_block) + " nodes, more than " +
                        std::to_string(options_.max_nodes));
  blocks_.resize(alloc.size());
  masks_.resize(alloc.size());
  for (std::size_t k = 0; k < alloc.size(); ++k) table_[alloc[k]] = static_cast<std::int32_t>(k);
  stats_.allocated_blocks = alloc.size();
  stats_.nodes = alloc.size() * per_block;
  stats_.cells = alloc.size() * kB * kB * kB;

  // 2. The distinct nodes of the allocated blocks (a block's faces are shared with its
  //    neighbours; the blocks store them twice, so that a query reads one block), their lower
  //    bounds, and per cell: far (d > band everywhere in it), deep (d < -band everywhere) or
  //    needed, from d(x) >= lb(c) - r and d(x) <= lb(c) + r (c: the nearest node, r = h sqrt(3)/2).
  const std::size_t gx = static_cast<std::size_t>(nb_[0]) * kB + 1;
  const std::size_t gy = static_cast<std::size_t>(nb_[1]) * kB + 1;
  auto nodeKey = [&](std::size_t b, int x, int y, int z) {
    std::size_t bx, by, bz;
    blockIndex(b, &bx, &by, &bz);
    return (bx * kB + x) + gx * ((by * kB + y) + gy * (bz * kB + z));
  };
  auto keyPoint = [&](std::size_t key) {
    return Vec3(origin_ + h_ * Vec3(static_cast<double>(key % gx),
                                    static_cast<double>((key / gx) % gy),
                                    static_cast<double>(key / (gx * gy))));
  };
  std::vector<std::size_t> keys;
  keys.reserve(alloc.size() * per_block);
  for (std::size_t b : alloc)
    for (int z = 0; z < kN; ++z)
      for (int y = 0; y < kN; ++y)
        for (int x = 0; x < kN; ++x) keys.push_back(nodeKey(b, x, y, z));
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  std::vector<double> lbv(keys.size());
  parallelChunks(pool.get(), keys.size(), 256, [&](std::size_t k0, std::size_t k1, int) {
    for (std::size_t k = k0; k < k1; ++k) lbv[k] = lb(keyPoint(keys[k]));
  });
  // Node positions of every block in `keys` (block-major, 5^3 per block).
  std::vector<std::uint32_t> slot(alloc.size() * per_block);
  parallelChunks(pool.get(), alloc.size(), 2, [&](std::size_t k0, std::size_t k1, int) {
    for (std::size_t k = k0; k < k1; ++k)
      for (int z = 0, idx = 0; z < kN; ++z)
        for (int y = 0; y < kN; ++y)
          for (int x = 0; x < kN; ++x, ++idx)
            slot[k * per_block + idx] = static_cast<std::uint32_t>(
                std::lower_bound(keys.begin(), keys.end(), nodeKey(alloc[k], x, y, z)) -
                keys.begin());
  });
  const double r_cell = 0.5 * h_ * std::sqrt(3.0);
  auto cornerIdx = [](int cx, int cy, int cz, int c) {
    return (cx + (c & 1)) + kN * ((cy + ((c >> 1) & 1)) + kN * (cz + (c >> 2)));
  };
  std::vector<std::uint64_t> far_mask(alloc.size(), 0), need_mask(alloc.size(), 0);
  std::vector<char> need_node(keys.size(), 0);
  for (std::size_t k = 0; k < alloc.size(); ++k) {
    const std::uint32_t* sl = &slot[k * per_block];
    for (int cz = 0; cz < kB; ++cz)
      for (int cy = 0; cy < kB; ++cy)
        for (int cx = 0; cx < kB; ++cx) {
          const int cell = cx + kB * (cy + kB * cz);
          double lo = std::numeric_limits<double>::infinity(), hi = -lo;
          for (int c = 0; c < 8; ++c) {
            const double v = lbv[sl[cornerIdx(cx, cy, cz, c)]];
            lo = std::min(lo, v);
            hi = std::max(hi, v);
          }
          if (!std::isfinite(lo) || !std::isfinite(hi))
            throw NumericalError("contact grid: the distance bound is not finite");
          if (lo - r_cell > band) {
            far_mask[k] |= std::uint64_t(1) << cell;
          } else if (hi + r_cell >= 0.0) {
            need_mask[k] |= std::uint64_t(1) << cell;
            for (int c = 0; c < 8; ++c) need_node[sl[cornerIdx(cx, cy, cz, c)]] = 1;
          }
        }
  }

  // 3. The exact value and normal at the needed nodes.
  std::vector<Node> values(keys.size(), Node{0.f, 0.f, 0.f, 0.f});
  std::vector<char> finite(keys.size(), 0);
  parallelChunks(pool.get(), keys.size(), 256, [&](std::size_t k0, std::size_t k1, int t) {
    for (std::size_t k = k0; k < k1; ++k) {
      if (!need_node[k]) continue;
      Vec3 n;
      const double d = exact(keyPoint(keys[k]), &n);
      ++exact_calls[t];
      const double nn = n.norm();
      finite[k] = std::isfinite(d) && std::isfinite(nn) && nn > 0.5;
      if (finite[k]) n /= nn;
      values[k] = {static_cast<float>(d), static_cast<float>(n.x()), static_cast<float>(n.y()),
                   static_cast<float>(n.z())};
    }
  });

  // 4. Fill the blocks and check every needed cell at its centre against the exact query.
  std::vector<std::size_t> exact_only(nt, 0);
  std::vector<double> max_err(nt, 0.0), max_nerr(nt, 0.0);
  const double tol = options_.tolerance, ntol = options_.normal_tolerance;
  const double spread = options_.max_normal_spread;
  parallelChunks(pool.get(), alloc.size(), 2, [&](std::size_t k0, std::size_t k1, int t) {
    for (std::size_t k = k0; k < k1; ++k) {
      Block& blk = blocks_[k];
      const std::uint32_t* sl = &slot[k * per_block];
      const Vec3 corner = blockCorner(alloc[k]);
      for (std::size_t idx = 0; idx < per_block; ++idx) blk.nodes[idx] = values[sl[idx]];
      std::uint64_t valid = 0;
      for (int cz = 0; cz < kB; ++cz)
        for (int cy = 0; cy < kB; ++cy)
          for (int cx = 0; cx < kB; ++cx) {
            const int cell = cx + kB * (cy + kB * cz);
            if (!((need_mask[k] >> cell) & 1u)) continue;
            bool ok = true;
            Vec3 mean = Vec3::Zero();
            for (int c = 0; c < 8; ++c) {
              const int idx = cornerIdx(cx, cy, cz, c);
              ok = ok && finite[sl[idx]];
              const Node& nd = blk.nodes[idx];
              mean += Vec3(nd.nx, nd.ny, nd.nz);
            }
            ok = ok && mean.norm() > 1e-6;
            for (int c = 0; ok && c < 8; ++c) {
              const Node& nd = blk.nodes[cornerIdx(cx, cy, cz, c)];
              ok = angleBetween(Vec3(nd.nx, nd.ny, nd.nz), mean) <= spread;
            }
            if (ok) {  // the check point: the cell centre
              Vec3 ne;
              const double de = exact(corner + h_ * Vec3(cx + 0.5, cy + 0.5, cz + 0.5), &ne);
              ++exact_calls[t];
              double di;
              Vec3 ni;
              blendCell(&blk.nodes[cornerIdx(cx, cy, cz, 0)], kN, kN * kN, 0.5, 0.5, 0.5, h_, &di,
                        &ni);
              if (!std::isfinite(de) || !ne.allFinite() || ni.norm() < 1e-6) {
                ok = false;
              } else {
                const double err = std::abs(di - de), nerr = angleBetween(ni, ne);
                ok = err <= 0.5 * tol && nerr <= 0.5 * ntol;
                if (ok) {
                  max_err[t] = std::max(max_err[t], err);
                  max_nerr[t] = std::max(max_nerr[t], nerr);
                }
              }
            }
            if (ok) {
              valid |= std::uint64_t(1) << cell;
            } else {
              ++exact_only[t];
            }
          }
      masks_[k].valid = valid;
      masks_[k].far = far_mask[k];
    }
  });
  for (std::size_t t = 0; t < nt; ++t) {
    stats_.exact_queries += exact_calls[t];
    stats_.exact_only_cells += exact_only[t];
    stats_.max_value_error = std::max(stats_.max_value_error, max_err[t]);
    stats_.max_normal_error = std::max(stats_.max_normal_error, max_nerr[t]);
  }
  for (std::size_t k = 0; k < alloc.size(); ++k) {
    stats_.far_cells += static_cast<std::size_t>(__builtin_popcountll(far_mask[k]));
    stats_.inside_cells += static_cast<std::size_t>(
        kB * kB * kB - __builtin_popcountll(far_mask[k]) - __builtin_popcountll(need_mask[k]));
  }
  stats_.build_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
}

ContactGrid::Answer ContactGrid::query(const Vec3& x, double* d, Vec3* n) const {
  const double qx = (x.x() - origin_.x()) * inv_h_;
  const double qy = (x.y() - origin_.y()) * inv_h_;
  const double qz = (x.z() - origin_.z()) * inv_h_;
  if (!(qx >= 0.0 && qx < nb_[0] * kB && qy >= 0.0 && qy < nb_[1] * kB && qz >= 0.0 &&
        qz < nb_[2] * kB)) {
    // Outside the region (the bounding box grown by band + h): farther than band. NaN: exact.
    if (std::isnan(qx) || std::isnan(qy) || std::isnan(qz)) return Answer::kUnknown;
    return Answer::kFar;
  }
  const int ix = static_cast<int>(qx), iy = static_cast<int>(qy), iz = static_cast<int>(qz);
  const std::int32_t e =
      table_[static_cast<std::size_t>(ix / kB) +
             static_cast<std::size_t>(nb_[0]) * (static_cast<std::size_t>(iy / kB) +
                                                 static_cast<std::size_t>(nb_[1]) * (iz / kB))];
  if (e == kOutside) return Answer::kFar;
  if (e == kInside) return Answer::kUnknown;
  const Masks& m = masks_[static_cast<std::size_t>(e)];
  const int cx = ix % kB, cy = iy % kB, cz = iz % kB;
  const int cell = cx + kB * (cy + kB * cz);
  if (!((m.valid >> cell) & 1u)) return ((m.far >> cell) & 1u) ? Answer::kFar : Answer::kUnknown;
  const Block& blk = blocks_[static_cast<std::size_t>(e)];
  Vec3 nv;
  blendCell(&blk.nodes[cx + kN * (cy + kN * cz)], kN, kN * kN, qx - ix, qy - iy, qz - iz, h_, d,
            &nv);
  const double len = nv.norm();
  if (!(len > 1e-6)) return Answer::kUnknown;
  *n = nv / len;
  return Answer::kValue;
}

}  // namespace core
}  // namespace particle_organ_model
