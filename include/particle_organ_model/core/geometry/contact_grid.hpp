/// @file contact_grid.hpp
/// A sparse narrow-band grid of signed distances and normals around a solid, for contact queries
/// that must cost about what a box costs (obstacle contact: every particle near a wall asks at
/// every force evaluation).
///
/// What it stores: the solid's region (its bounding box grown by `band` + a cell) is cut into
/// blocks of 4 x 4 x 4 cells of side h. A block is allocated when it can hold a point with
/// |d| <= band (tested at its centre with the 1-Lipschitz bound |d(c)| <= band + half its
/// diagonal); an allocated block keeps, at each of its 5 x 5 x 5 nodes, the exact value d and the
/// exact outward normal n of the given exact query (for an obstacle: BoundaryShape::distance, the
/// value and normal every contact uses without the grid). A block that is not allocated only
/// records whether its centre is outside or inside the solid.
///
/// A query interpolates d and n trilinearly (n then normalised). Checked where it is built: every
/// cell of an allocated block is compared with the exact query at its centre and at the centres of
/// its six faces (the interpolant is exact at the nodes; for a smooth field its error peaks inside
/// the cell); a cell is marked exact-only when at one of those points the value differs by more
/// than `tolerance` or the normal by more than `normal_tolerance`, when its eight node normals
/// differ from their mean by more than `max_normal_spread` (a medial surface, where the normal
/// field jumps, runs through it), or when a node value is not finite. So the grid answers
/// within the tolerances at the checked points, and the caller asks the exact query in the
/// exact-only cells (creases, the medial surface of a thin shell) and inside unallocated blocks
/// that lie inside the solid (deep penetrations). The tolerance is verified at these seven points
/// per cell, not proved everywhere: test/unit/geometry/contact_grid_test.cpp measures it on random
/// points near the surface against the exact query (brute-force reference).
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
  /// [m] > 0: largest difference of an interpolated value from the exact one accepted at a check
  /// point of a cell.
  double tolerance = 1e-4;
  /// [rad] > 0: largest angle between an interpolated and the exact normal at a check point.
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
  std::size_t exact_only_cells = 0;  ///< cells that failed a check (answered exactly)
  double max_value_error = 0.0;      ///< [m] largest value error at the check points of the
                                     ///< accepted cells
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
  static constexpr int kB = 4;            ///< cells per block side
  static constexpr int kN = kB + 1;       ///< nodes per block side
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
  int nb_[3] = {0, 0, 0};                ///< blocks per axis
  std::vector<std::int32_t> table_;      ///< block -> index into blocks_, or kOutside / kInside
  std::vector<Block> blocks_;
  std::vector<Masks> masks_;  ///< parallel to blocks_
  ContactGridStats stats_;
};

}  // namespace core
}  // namespace particle_organ_model
