/// @file bvh.hpp
/// A bounding volume hierarchy over the triangles of a mesh: exact closest point queries and a
/// hierarchical generalized winding number.
///
/// Build: top-down, binned surface area heuristic (16 bins per axis, leaf cost model
/// C_trav = 1, C_tri = 1), leaves of at most 4 triangles; O(F log F).
/// Closest point: depth-first, nearer child first, pruned by the squared box distance; exact.
/// Winding number: a far-field expansion after Barill et al. (2018, "Fast winding numbers for
/// soups and clouds") on nodes farther than beta times their radius, exact Van Oosterom-Strackee
/// solid angles on the rest (Jacobson et al. 2013 for the winding number). With d = c - p,
/// K(r) = r / |r|^3 and its Jacobian J(r) = I / |r|^3 - 3 r r^T / |r|^5, a node's solid angle is
///   Omega ~ N . K(d) + sum_ij J_ij(d) M_ij = N . d / |d|^3 + tr(M) / |d|^3 - 3 d^T M d / |d|^5
/// (dipole plus first moment; the error is O((radius / |d|)^2) relative to the node's share).
#pragma once

#include <cstdint>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

/// Closest-point on a triangle, exact, with the Voronoi feature it lies in.
enum class TriangleFeature : std::uint8_t {
  kFace = 0,
  kVertex0,
  kVertex1,
  kVertex2,
  kEdge01,
  kEdge12,
  kEdge20,
};

/// Closest point to p on triangle (a, b, c) (Voronoi-region method, exact up to rounding).
/// @param feature  output (may be null): the feature the closest point lies on
Vec3 closestPointOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c,
                            TriangleFeature* feature = nullptr);

/// Result of a closest point query.
struct ClosestTriangleHit {
  Vec3 point = Vec3::Zero();  ///< closest point on the mesh [m]
  Index triangle = -1;        ///< the triangle it lies on
  TriangleFeature feature = TriangleFeature::kFace;
  double distance_sq = 0.0;  ///< squared distance [m^2]
};

/// BVH over a mesh's triangles. Keeps its own copy of the triangle corners (in leaf order) so the
/// mesh need not outlive it.
class TriangleBvh {
 public:
  struct Node {
    Aabb box;
    Index first =
        0;  ///< leaf: first entry in the triangle order; inner: left child (right = first + 1)
    Index count = 0;  ///< leaf: number of triangles (> 0); inner: 0
    // Winding number far field: area-weighted centroid, vector area, radius around the centroid.
    Vec3 centroid = Vec3::Zero();
    Vec3 area_vector = Vec3::Zero();  ///< N = sum of area * unit normal [m^2]
    Mat3 moment = Mat3::Zero();       ///< M = sum of area * n (x - centroid)^T [m^3]
    double radius = 0.0;
  };

  TriangleBvh() = default;
  /// @throw InvalidArgument when the mesh has no triangle or an index out of range
  explicit TriangleBvh(const TriangleMesh& mesh);

  /// Exact closest point on the mesh to p. @pre the BVH is not empty.
  ClosestTriangleHit closest(const Vec3& p) const;
  /// Same, only considering points closer than sqrt(max_distance_sq); triangle = -1 if none.
  ClosestTriangleHit closestWithin(const Vec3& p, double max_distance_sq) const;

  /// Generalized winding number of the mesh around p (1 inside a closed outward mesh, 0 outside,
  /// about 1/2 on the surface and in between across holes). beta >= 1: far-field acceptance
  /// (distance to a node's centroid > beta * its radius); larger is more exact and slower.
  double windingNumber(const Vec3& p, double beta = 2.0) const;

  std::size_t triangleCount() const { return order_.size(); }
  const std::vector<Node>& nodes() const { return nodes_; }
  /// Mesh triangle index of each leaf entry.
  const std::vector<Index>& order() const { return order_; }
  bool empty() const { return nodes_.empty(); }

 private:
  std::vector<Node> nodes_;
  std::vector<Index> order_;
  std::vector<Vec3> corners_;  ///< 3 per leaf entry, in leaf order
};

}  // namespace core
}  // namespace particle_organ_model
