/// @file contact_grid.hpp
/// A sparse narrow-band grid of signed distances and normals around a solid, for contact queries
/// that must cost about what a box costs (obstacle contact: every particle near a wall asks at
/// every force evaluation).
///
/// What it stores: the solid's region (its bounding box grown by `band` + a cell) is cut into
/// blocks of 4 x 4 x 4 cells of side h. With a cheap lower bound lb (1-Lipschitz, the sign of the
/// exact distance d, |lb| <= |d|: a boundary's signed distance), a block is allocated when it can
/// hold a point with |d| <= band (|lb(c)| <= band + half its diagonal at its centre c); other
/// blocks only record the sign of lb(c). In an allocated block, from lb at its nodes (r = h
/// sqrt(3) / 2, the distance from any point of a cell to its nearest node), a cell is
///   far:    lb > band + r at every node: every point of it is farther than band outside;
///   inside: lb < -r at every node: every point of it is inside the solid;
///   needed: otherwise. Its eight nodes get the exact value d and outward normal n of the exact
///   query (for an obstacle: the distance to the boundary's closest point; NaN where there is no
///   direct one, see BoundaryShape).
///
/// A query blends the cell's nodes: n trilinearly (then normalised), d as the mean of the
/// trilinear interpolant and of the nodes' first-order Taylor expansions d_i + n_i . (x - x_i),
/// whose second-order errors cancel (O(h^3) for a smooth field; the trilinear value alone is
/// O(h^2)). A needed cell answers from the grid only when, checked where it is built: its nodes
/// are finite, their normals lie within `max_normal_spread` of their mean (no medial surface,
/// where the normal field jumps, runs through it), and at the cell's centre the blended value is
/// within tolerance / 2 and the normal within normal_tolerance / 2 of the exact query (half: a
/// margin for the rest of the cell, where nothing is checked). Other needed cells and inside
/// cells are exact-only: the caller asks the exact query there. The stated tolerances are thus
/// checked at one point per cell with a factor 2 of margin, not proved everywhere:
/// test/unit/geometry/contact_grid_test.cpp measures them on random points near the phantom's
/// obstacles against the exact query (brute-force reference for that query).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

/// Options of ContactGrid.
struct ContactGridOptions {
  double spacing = 0.004;  ///< h [m] of the cells, > 0
  /// [m] > 0: every point with |d| <= band lies in an allocated block.
  double band = 0.02;
  /// [m] > 0: largest difference of an interpolated value from the exact one.
  double tolerance = 1e-4;
  /// [rad] > 0: largest angle between an interpolated and the exact normal.
  double normal_tolerance = 0.02;
  /// [rad] > 0: largest angle between a cell's node normal and their mean.
  double max_normal_spread = 0.35;
  std::size_t max_nodes = 8000000;  ///< refuse larger grids (LimitExceeded)
  int threads = 1;                  ///< threads for the build (1..256)
  /// @throw InvalidArgument naming the bad field
  void validate() const;
};

/// Figures of a built grid.
struct ContactGridStats {
  std::size_t blocks = 0;            ///< blocks of the whole region
  std::size_t allocated_blocks = 0;  ///< blocks with nodes
  std::size_t nodes = 0;             ///< stored nodes (5^3 per allocated block)
  std::size_t exact_queries = 0;     ///< exact queries made by the build
  std::size_t cells = 0;             ///< cells of the allocated blocks
  std::size_t far_cells = 0;         ///< cells farther than band outside (answer kFar)
  std::size_t inside_cells = 0;      ///< cells inside the solid (exact, not checked)
  std::size_t exact_only_cells = 0;  ///< needed cells that failed a check (answered exactly)
  double max_value_error = 0.0;      ///< [m] largest value error at the centres of the
                                     ///< cells that answer from the grid
  double max_normal_error = 0.0;     ///< [rad] the same for the normal
  double build_seconds = 0.0;        ///< wall time of the build
};

/// Immutable after construction; queries are thread-safe.
class ContactGrid {
 public:
  /// The exact query: signed distance [m] (> 0 outside) and outward unit normal at x.
  using ExactQuery = std::function<double(const Vec3& x, Vec3* normal)>;

  /// What query() found.
  enum class Answer {
    kValue,    ///< *d and *n are set (within the tolerances of the checked points)
    kFar,      ///< x is farther than band() outside the solid (nothing set)
    kUnknown,  ///< ask the exact query (an exact-only cell, deep inside, or a non-finite x)
  };

  /// A cheap bound used to skip the exact query far from the surface: 1-Lipschitz, the sign of
  /// the exact distance d and |value| <= |d| (a boundary's signed distance: exact, or a CSG's
  /// min / max of exact children).
  using LowerBound = std::function<double(const Vec3& x)>;

  /// Builds the grid over `bounds` (the solid's bounding box, finite) grown by band + spacing.
  /// @param lower may be null (then the exact query's value is used)
  /// @throw InvalidArgument bad options, empty or non-finite bounds, null query
  /// @throw LimitExceeded when the allocated blocks would hold more than max_nodes nodes
  ContactGrid(const ExactQuery& exact, const LowerBound& lower, const Aabb& bounds,
              const ContactGridOptions& options);

  Answer query(const Vec3& x, double* d, Vec3* n) const;

  double band() const { return options_.band; }
  double spacing() const { return h_; }
  const ContactGridOptions& options() const { return options_; }
  const ContactGridStats& stats() const { return stats_; }
  /// The region the blocks cover [m]; outside it the answer is kFar.
  const Aabb& region() const { return region_; }

 private:
  static constexpr int kB = 4;       ///< cells per block side
  static constexpr int kN = kB + 1;  ///< nodes per block side
  static constexpr std::int32_t kOutside = -1, kInside = -2;
  struct Node {
    float d, nx, ny, nz;
  };
  struct Block {
    std::array<Node, kN * kN * kN> nodes;  ///< x fastest
  };
  /// Per allocated block, apart from its nodes (a far answer reads 16 bytes, not the block).
  struct Masks {
    std::uint64_t valid = 0;  ///< bit c: cell c (x fastest) answers from the grid
    std::uint64_t far = 0;    ///< bit c: every point of cell c is farther than band outside
  };

  ContactGridOptions options_;
  double h_ = 0.0, inv_h_ = 0.0;
  Vec3 origin_ = Vec3::Zero();
  Aabb region_;
  int nb_[3] = {0, 0, 0};            ///< blocks per axis
  std::vector<std::int32_t> table_;  ///< block -> index into blocks_, or kOutside / kInside
  std::vector<Block> blocks_;
  std::vector<Masks> masks_;  ///< parallel to blocks_
  ContactGridStats stats_;
};

}  // namespace core
}  // namespace particle_organ_model
