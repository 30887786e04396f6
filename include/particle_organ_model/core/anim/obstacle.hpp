/// @file obstacle.hpp
/// Rigid obstacles (plane, sphere, capsule, box, closed triangle mesh or implicit shape) with a
/// placement over time, and the particle contact of MODEL.md ("Collision with the boundary and with
/// obstacles"; the paper's Fig. 4 and 5):
///   n: outward unit normal at the closest surface point; contact when distance <= R;
///   velocity response (restitution r): v_n = (v.n) n, v_t = v - v_n; if v.n < 0: v <- v_t - r v_n
///   contact force: if f.n < 0: f_c = -(f.n) n  (f + f_c is tangent: the particle slides)
///   friction (k): f_f = -k (-f.n) v_t, only in contact
///   penetration: the particle is projected back to distance R along n.
/// For a moving obstacle the velocities above are relative to the obstacle surface velocity.
#pragma once

#include <limits>
#include <memory>
#include <string>

#include "particle_organ_model/core/anim/motion.hpp"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/geometry/boundary.hpp"
#include "particle_organ_model/core/geometry/contact_grid.hpp"
#include "particle_organ_model/core/geometry/distance_grid.hpp"

namespace particle_organ_model {
namespace core {

/// The geometry of an obstacle in its local frame.
class ObstacleShape {
 public:
  virtual ~ObstacleShape() = default;
  /// Signed distance [m] from x (local) to the surface, > 0 on the free side, and the outward unit
  /// normal (pointing to the free side) at the closest surface point.
  virtual double distance(const Vec3& x, Vec3* normal) const = 0;
  /// Local bounding box of the solid (infinite for a plane).
  virtual Aabb bounds() const = 0;
  /// distance() where it is at most `limit` [m]; where the distance is certainly larger, any
  /// value > limit (a lower bound, normal untouched) found without the exact query. The default
  /// is distance().
  virtual double distanceWithin(const Vec3& x, double /*limit*/, Vec3* normal) const {
    return distance(x, normal);
  }
  /// A lower bound [m] of distance(x) wherever it is positive (a value <= 0 says nothing),
  /// cheaper than distance() where the shape has a cached grid. The default is distance().
  virtual double distanceLowerBound(const Vec3& x) const {
    Vec3 n;
    return distance(x, &n);
  }

  /// Display mesh in the local frame.
  virtual TriangleMesh mesh() const = 0;
  virtual std::string type() const = 0;
};

/// Half-space below the plane n.x = 0 (local); the free side is n.x > 0. Display: a square of
/// half-size `size`.
class PlaneShape : public ObstacleShape {
 public:
  PlaneShape(const Vec3& normal, double display_half_size);
  double distance(const Vec3& x, Vec3* normal) const override;
  Aabb bounds() const override;
  TriangleMesh mesh() const override;
  std::string type() const override { return "plane"; }

 private:
  Vec3 n_;
  double size_;
};

class SphereShape : public ObstacleShape {
 public:
  explicit SphereShape(double radius);
  double distance(const Vec3& x, Vec3* normal) const override;
  Aabb bounds() const override;
  TriangleMesh mesh() const override;
  std::string type() const override { return "sphere"; }

 private:
  double r_;
};

/// Capsule: the points within `radius` of the segment from (0,0,-length/2) to (0,0,length/2).
class CapsuleShape : public ObstacleShape {
 public:
  CapsuleShape(double radius, double length);
  double distance(const Vec3& x, Vec3* normal) const override;
  Aabb bounds() const override;
  TriangleMesh mesh() const override;
  std::string type() const override { return "capsule"; }

 private:
  double r_, half_;
};

/// Box centred at the origin with half extents h (exact signed distance).
class BoxShape : public ObstacleShape {
 public:
  explicit BoxShape(const Vec3& half_extents);
  double distance(const Vec3& x, Vec3* normal) const override;
  Aabb bounds() const override;
  TriangleMesh mesh() const override;
  std::string type() const override { return "box"; }

 private:
  Vec3 h_;
};

/// Any closed Boundary (a triangle mesh through MeshBoundary, an implicit shape) as a solid.
/// distance(): the boundary's signed distance and the normal at its closest point (exact for
/// meshes and exact shapes; for CSG see implicit_shapes.hpp).
/// distanceWithin(x, limit), in this order:
/// - with a contact grid (ContactGrid, narrow band of half-width band() around the surface):
///   where the grid answers, its interpolated value and normal (within the grid's tolerances of
///   distance(), contact_grid.hpp), and any value > limit where the point is farther than the
///   band outside (when limit < band);
/// - with a cull grid: far points from a cached signed-distance grid (DistanceGridBoundary,
///   error <= h sqrt(3) / 2) or the distance to the bounding box;
/// - otherwise distance() (exact-only cells of the contact grid, deep inside, limits >= band).
class BoundaryShape : public ObstacleShape {
 public:
  /// @param cull_spacing [m] spacing h of the cull grid (> 0), or 0: no grid. A boundary whose
  ///        grid cannot be built (unbounded, too many nodes) has none.
  /// @param contact options of the contact grid, or null: none.
  /// @throw LimitExceeded when the contact grid would exceed its max_nodes; InvalidArgument for
  ///        bad contact options or an unbounded boundary with a contact grid
  BoundaryShape(BoundaryPtr boundary, std::string type_name, double display_resolution,
                double cull_spacing = 0.0, const ContactGridOptions* contact = nullptr);
  double distance(const Vec3& x, Vec3* normal) const override;
  double distanceWithin(const Vec3& x, double limit, Vec3* normal) const override;
  /// The cull grid's value minus its error bound (the distance to the bounding box outside the
  /// grid); distance() without a cull grid.
  double distanceLowerBound(const Vec3& x) const override;
  /// The cull grid (null without one).
  const DistanceGridBoundary* cullGrid() const { return grid_.get(); }
  /// The contact grid (null without one).
  const ContactGrid* contactGrid() const { return contact_.get(); }
  Aabb bounds() const override;
  TriangleMesh mesh() const override { return mesh_; }
  std::string type() const override { return type_; }

 private:
  BoundaryPtr b_;
  std::string type_;
  TriangleMesh mesh_;
  std::shared_ptr<const DistanceGridBoundary> grid_;
  std::shared_ptr<const ContactGrid> contact_;
  Aabb box_;  // b_->bounds()
};

/// An obstacle in the scene: shape, material, driver, and its placement now and one step ago
/// (ObstaclePlacement: pose, then a uniform or per-axis scale about a centre).
class Obstacle {
 public:
  Obstacle(const ObstacleConfig& config, std::shared_ptr<const ObstacleShape> shape);

  const std::string& name() const { return config_.name; }
  const ObstacleConfig& config() const { return config_; }
  double restitution() const { return config_.restitution; }
  double friction() const { return config_.friction; }

  /// Move to time t [s] with respiration amplitude a; the old placement is kept for velocities.
  /// Ignored while an external pose is set.
  void update(double t, double a);
  /// Fix the pose from outside (a topic, tf); the driver is suspended until setMotion().
  void setExternalPose(const Isometry3& pose);
  /// Replace the driver (base pose: the configured pose).
  void setMotion(const MotionConfig& motion);
  /// Back to the placement at time 0 (reset).
  void reset(double a0);

  /// Signed distance [m] from a world point to the surface (> 0 free side) and outward normal.
  /// Uniform scale s: s d_local and the posed local normal (exact). Per-axis scale S (the
  /// placement x = c + S (pose x_local - c)): with x_local = placement.inverse(x), J = d x_local /
  /// d x = R^T S^-1 and the local distance d_l and normal n_l,
  ///     g = J^T n_l = S^-1 R n_l,   distance = d_l / |g|,   normal = g / |g|,
  /// the first-order form near the surface (exact for a plane; the error grows with the distance
  /// and the surface's curvature: d_l / |g| lies between s_min d_l and s_max d_l, the true
  /// distance too). Every query below (distanceWithin, distanceLowerBound, the contact grids in
  /// the local frame) is consistent with this value.
  double distance(const Vec3& x, Vec3* normal) const;
  /// Velocity of the obstacle's material point at x [m/s] (finite difference over the last
  /// update interval; zero when static).
  Vec3 velocityAt(const Vec3& x) const;
  /// distance() where it is at most `limit` [m]; elsewhere any value > limit, cheaply (see
  /// ObstacleShape::distanceWithin).
  double distanceWithin(const Vec3& x, double limit, Vec3* normal) const;
  /// A cheap lower bound [m] of distance(x) wherever it is positive (a value <= 0 says nothing):
  /// the larger of s_min ObstacleShape::distanceLowerBound(x_local) (the world moves a local
  /// distance by at least the smallest axis scale s_min) and (s_min / s_max) times the distance
  /// to the world bounding box (s_min / s_max = 1 for a uniform scale; below 1 it covers the
  /// per-axis form of distance(), which lies between s_min d_l and s_max d_l).
  double distanceLowerBound(const Vec3& x) const;
  /// [m] An upper bound of how far any point of the solid has moved since construction, summed
  /// over every change of placement (driver updates, resets, external poses): at each change the
  /// largest displacement of the corners of the local bounding box (the placement, pose and
  /// per-axis scale, is affine, so no point of the box moves farther; a scale change moves a point
  /// by |delta s_i| times its distance from the centre along axis i). Monotone. 0 for an unbounded
  /// shape that never moved, and +inf once it did.
  double travelled() const { return travelled_; }
  /// The solid is bounded (not a plane).
  bool bounded() const { return box_finite_; }
  /// World bounding box of the solid inflated by `margin` (infinite for planes).
  Aabb worldBounds(double margin) const;
  const ObstaclePlacement& placement() const { return now_; }
  ObstacleView view() const;

 private:
  ObstacleConfig config_;
  std::shared_ptr<const ObstacleShape> shape_;
  MotionDriver driver_;
  /// Caches now_'s inverse pose (called whenever now_ changes).
  void placed();
  /// now_.inverse(x) with the cached inverse pose.
  Vec3 toLocal(const Vec3& x) const;
  /// The world distance and normal from the local ones under now_ (see distance()).
  double toWorld(double d_local, const Vec3& n_local, Vec3* normal) const;

  ObstaclePlacement now_, before_;
  ObstaclePlacement placed_;  ///< the placement at the last placed() (for travelled_)
  bool was_placed_ = false;
  double travelled_ = 0.0;
  Isometry3 now_inverse_ = Isometry3::Identity();  ///< now_.pose.inverse()
  bool uniform_ = true;                            ///< now_.uniform()
  double s_min_ = 1.0;                             ///< the smallest of now_.scale
  double ratio_ = 1.0;       ///< s_min / s_max of now_.scale (exactly 1 when uniform)
  Aabb world_box_;           ///< worldBounds(0) at now_ (when the shape is bounded)
  bool box_finite_ = false;  ///< the shape is bounded
  double dt_last_ = 0.0, t_last_ = 0.0;
  bool external_ = false;
};

/// MODEL.md contact force: given the total force f on a particle touching an obstacle with
/// outward normal n and relative velocity v_rel, adds the contact force f_c = -(f.n) n when f.n < 0
/// and the friction f_f = -k (-f.n) v_t, its magnitude capped at `max_friction` [N] (the World
/// passes m |v_t| / dt so that friction never reverses the sliding within one step).
/// @return the normal load -(f.n) (>= 0, 0 when pulling away).
double applyContactForce(const Vec3& n, const Vec3& v_rel, double friction, Vec3* f,
                         double max_friction = std::numeric_limits<double>::infinity());

/// MODEL.md velocity response: if v_rel.n < 0, v_rel <- v_t - r v_n. v = v_rel + v_obstacle.
void applyRestitution(const Vec3& n, const Vec3& v_obstacle, double restitution, Vec3* v);

}  // namespace core
}  // namespace particle_organ_model
