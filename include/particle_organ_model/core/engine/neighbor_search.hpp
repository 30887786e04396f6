/// @file neighbor_search.hpp
/// Neighbour search for short-range particle interactions: a uniform grid of cells (cell lists)
/// and Verlet lists with a skin, for open domains and for periodic boxes (minimum image).
///
/// Method (Allen & Tildesley, "Computer Simulation of Liquids", 2nd ed., 2017, sec. 5.3):
/// particles are binned into cubic cells of edge >= r_list = cutoff + skin; the candidate
/// neighbours of a particle lie in its own cell and the 26 around it. Every pair (i, j), i < j,
/// with |p_j - p_i| < r_list is stored once (a half list, for force loops that apply Newton's third
/// law). The list stays valid -- it contains every pair closer than `cutoff` -- as long as no
/// particle has moved more than skin / 2 since the build; update() rebuilds only then.
///
/// Variable radii: build with the largest interaction range of any pair (e.g.
/// cutoff_factor * 2 R_max) and let the force apply its own per-pair cutoff.
#pragma once

#include <cmath>
#include <cstddef>
#include <functional>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

class ThreadPool;

/// Options of a NeighborSearch.
struct NeighborSearchOptions {
  double cutoff = 0.0;    ///< [m] largest interaction distance, > 0
  double skin = 0.0;      ///< [m] Verlet skin, >= 0 (0 = rebuild on any motion)
  bool periodic = false;  ///< periodic box in x, y and z (minimum image convention)
  Aabb box;               ///< [m] the periodic box (used only when periodic)
  /// true: the build's portable distance filter (what CPUs without AVX-512 run) instead of the
  /// AVX-512 one; both give the same lists.
  bool portable_build = false;
  /// Throws InvalidArgument naming the bad field (cutoff/skin not finite or out of range, box
  /// empty, periodic box shorter than 2 (cutoff + skin) along an axis).
  void validate() const;
};

/// A uniform grid of points for fixed-radius queries (used by NeighborSearch, usable alone, e.g.
/// for the "empty space" test of reconstruction candidates). Open domain only.
class CellGrid {
 public:
  CellGrid() = default;
  /// Bin `points` into cubic cells of edge `cell_size` [m] (> 0). The grid keeps a copy of the
  /// points. The number of cells is capped (cells grow) so memory stays O(#points).
  /// @throw InvalidArgument for a non-finite point or a bad cell size.
  void build(const std::vector<Vec3>& points, double cell_size);
  /// Calls fn(index) for every point strictly closer than `radius` to p, in ascending cell order.
  /// radius may exceed the cell size (more cells are visited).
  void forEachWithin(const Vec3& p, double radius, const std::function<void(Index)>& fn) const;
  /// Indices of the points strictly closer than `radius` to p, ascending.
  std::vector<Index> within(const Vec3& p, double radius) const;
  /// True when some point is strictly closer than `radius` to p.
  bool anyWithin(const Vec3& p, double radius) const;
  std::size_t size() const { return points_.size(); }
  double cellSize() const { return cell_; }

 private:
  std::vector<Vec3> points_;
  Vec3 origin_ = Vec3::Zero();
  double cell_ = 1.0;
  int nx_ = 0, ny_ = 0, nz_ = 0;
  std::vector<Index> cell_start_;  // CSR over cells: cell c holds sorted_[cell_start_[c] .. [c+1])
  std::vector<Index> sorted_;
};

/// Cell lists + Verlet half list. Not thread-safe for concurrent update(); the lists can be read
/// from any number of threads.
class NeighborSearch {
 public:
  /// @throw InvalidArgument from options.validate().
  explicit NeighborSearch(const NeighborSearchOptions& options);

  /// Rebuild the lists if needed (first call, particle count changed, or some particle moved more
  /// than skin/2 since the last build). @return true when the lists were rebuilt.
  /// @param pool threads for the rebuild (null: the calling thread); the lists are the same for
  /// any thread count.
  /// @throw InvalidArgument for a non-finite position (the message names the particle).
  bool update(const std::vector<Vec3>& positions, ThreadPool* pool = nullptr);
  /// Rebuild unconditionally (parallel over particles with `pool`, rows concatenated in particle
  /// order). @throw InvalidArgument for a non-finite position.
  void build(const std::vector<Vec3>& positions, ThreadPool* pool = nullptr);
  /// True when update() would rebuild.
  bool needsRebuild(const std::vector<Vec3>& positions) const;
  /// True when the current lists still hold every pair closer than r [m] at `positions`: they
  /// are valid for this particle count, r <= listRadius(), and no particle moved more than
  /// (listRadius() - r) / 2 since the build (a pair closer than r now was closer than
  /// listRadius() then). For r < cutoff this allows more motion than update()'s skin / 2.
  bool holdsPairsWithin(const std::vector<Vec3>& positions, double r) const;
  /// Force a rebuild at the next update() (e.g. after particles were added, removed or moved by
  /// hand).
  void invalidate() { valid_ = false; }

  /// Half list in CSR form: the neighbours j > i of particle i are
  /// neighbors()[offsets()[i] .. offsets()[i+1]), ascending. offsets() has size()+1 entries.
  const std::vector<Index>& offsets() const { return offsets_; }
  const std::vector<Index>& neighbors() const { return neighbors_; }
  std::size_t size() const { return offsets_.empty() ? 0 : offsets_.size() - 1; }
  std::size_t pairCount() const { return neighbors_.size(); }

  /// Minimum-image displacement b - a [m] (plain difference in an open domain).
  Vec3 displacement(const Vec3& a, const Vec3& b) const {
    Vec3 d = b - a;
    if (options_.periodic) {
      for (int k = 0; k < 3; ++k) d[k] -= length_[k] * std::nearbyint(d[k] * inv_length_[k]);
    }
    return d;
  }
  /// All pairs (i < j) of the current list whose distance at `positions` is < r (r <= cutoff is
  /// guaranteed complete while the list is valid). Sorted by (i, j).
  std::vector<std::pair<Index, Index>> pairsWithin(const std::vector<Vec3>& positions,
                                                   double r) const;

  const NeighborSearchOptions& options() const { return options_; }
  double listRadius() const { return options_.cutoff + options_.skin; }
  std::size_t buildCount() const { return builds_; }

  /// Brute-force O(N^2) reference: all pairs i < j with distance < r (minimum image when
  /// `periodic`). For tests and small sets.
  static std::vector<std::pair<Index, Index>> bruteForcePairs(const std::vector<Vec3>& positions,
                                                              double r, bool periodic,
                                                              const Aabb& box);

 private:
  NeighborSearchOptions options_;
  Vec3 length_ = Vec3::Zero();      // periodic box edge lengths
  Vec3 inv_length_ = Vec3::Zero();  // their inverses
  bool valid_ = false;
  std::size_t builds_ = 0;
  std::vector<Vec3> reference_;  // positions at the last build
  std::vector<Index> offsets_;
  std::vector<Index> neighbors_;
  std::vector<std::vector<Index>> parts_;        // per chunk of a parallel build (scratch)
  std::vector<Index> cell_of_, start_, sorted_;  // the build's bins (scratch)
  std::vector<Index> lower_;                     // per particle: its lower neighbours (scratch)
  std::vector<double> sx_, sy_, sz_;             // coordinates in cell order (scratch)
  std::vector<Vec3> wrapped_;                    // periodic: positions wrapped into the box
};

/// The full (symmetric) form of a NeighborSearch half list: the neighbours of particle i are
/// every j with (i, j) or (j, i) listed, ascending, so that a loop over particles can sum each
/// particle's own interactions without writing to another particle: parallel over particles
/// with results that do not depend on the thread count.
class SymmetricNeighbors {
 public:
  /// Rebuild from ns when ns was rebuilt since the last call (or its size changed).
  /// @return true when rebuilt.
  bool update(const NeighborSearch& ns);
  /// Rebuild at the next update() (call when the NeighborSearch was replaced).
  void invalidate() { source_ = nullptr; }
  /// Neighbours of i: neighbors()[offsets()[i] .. offsets()[i+1]), ascending.
  const std::vector<Index>& offsets() const { return offsets_; }
  const std::vector<Index>& neighbors() const { return neighbors_; }
  std::size_t size() const { return offsets_.empty() ? 0 : offsets_.size() - 1; }

 private:
  const NeighborSearch* source_ = nullptr;
  std::size_t builds_ = 0;
  std::vector<Index> offsets_;
  std::vector<Index> neighbors_;
};

}  // namespace core
}  // namespace particle_organ_model
