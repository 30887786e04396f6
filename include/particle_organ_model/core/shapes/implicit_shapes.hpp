/// @file implicit_shapes.hpp
/// Analytic closed shapes implementing Boundary: sphere, ellipsoid, rounded box, capsule, torus,
/// superquadric, and their CSG combinations (union, intersection, difference).
///
/// Every shape is defined in its LOCAL frame (centred at the origin, axes as documented per shape)
/// and placed by a rigid pose (rotation + translation, Isometry3: p_world = pose * q_local).
/// Distances are invariant under the pose; all values are in metres.
///
/// Distance quality, per shape (`exactDistance()` tells at run time):
///  - sphere, rounded box, capsule, torus, ellipsoid: EXACT Euclidean signed distance everywhere
///    (ellipsoid: Eberly's reduction and bracket, "Distance from a point to an ellipse, an
///    ellipsoid, or a hyperellipsoid", Geometric Tools 2013, to double precision);
///  - superquadric: |p - y| for the foot point y (never below the distance, zero exactly on the
///    surface). Outside: EXACT (the body is convex, so the foot point is unique; the Newton result
///    is certified by the tangent-plane lower bound, to 1e-10 of the size). Inside: the nearest
///    local foot point from several starts, the distance in all brute-force tests except pointed
///    shapes (an exponent in (1.5, 2): creases of unbounded curvature; or 2 with the other below
///    0.2), where the robust fallback search stays within 0.2 % of the size above it;
///  - CSG (min / max of the children): a LOWER bound |sd| <= distance, exact on the surface, and
///    exact outside a union / inside an intersection or difference of exact children (wherever
///    the closest point is a child's own, see ImplicitCsg::localClosestPoint).
/// The sign is always exact: sd < 0 iff inside.
///
/// Volume and area: closed forms where they exist (listed per class); otherwise estimated from the
/// marching-tetrahedra polygonisation at 64 and 128 cells along the largest extent, combined by
/// Richardson extrapolation (the polygonisation error is O(h^2)); computed once, lazily.
///
/// Thread safety: all const methods may be called concurrently.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/geometry/boundary.hpp"
#include "particle_organ_model/core/geometry/marching_cubes.hpp"

namespace particle_organ_model {
namespace core {

class ImplicitShape;
using ImplicitShapePtr = std::shared_ptr<const ImplicitShape>;

/// Base of all implicit shapes: the pose, the Boundary methods in the world frame, and defaults
/// (numerical gradient, closest point by projection, numerical volume / area).
class ImplicitShape : public Boundary {
 public:
  /// @throw InvalidArgument when the pose is not finite or its linear part is not a rotation.
  explicit ImplicitShape(const Isometry3& pose);
  ImplicitShape(const ImplicitShape&) = delete;
  ImplicitShape& operator=(const ImplicitShape&) = delete;

  double signedDistance(const Vec3& p) const override;
  /// Gradient of signedDistance() at p (unit length for exact distances), world frame.
  Vec3 gradient(const Vec3& p) const;
  void closestPoint(const Vec3& p, Vec3* closest, Vec3* outward_normal) const override;
  /// closestPoint() where it is direct (no iterative search): false, outputs untouched, where
  /// a CSG would search for its foot point (a crease, another part of a child's surface; see
  /// ImplicitCsg::localClosestPoint). Where true, the same point and normal as closestPoint().
  bool closestPointDirect(const Vec3& p, Vec3* closest, Vec3* outward_normal) const;
  Aabb bounds() const override;
  double volume() const override;
  double area() const override;
  /// Polygonised with polygonise() at cell size `resolution` [m] on bounds() padded by 2 cells.
  /// @throw InvalidArgument resolution <= 0; LimitExceeded too fine for the grid cap.
  TriangleMesh toMesh(double resolution) const override;
  /// e.g. "sphere r=0.05 center=(0, 0, 0.1)".
  std::string describe() const override;

  /// "sphere", "ellipsoid", "box", "capsule", "torus", "superquadric", "union", ...
  virtual std::string typeName() const = 0;
  /// True when signedDistance() is the exact Euclidean signed distance everywhere.
  virtual bool exactDistance() const = 0;
  /// True when volume() and area() are closed forms (false: numerical estimates).
  virtual bool exactVolume() const = 0;
  /// The same shape with another pose (the pose of the copy replaces this one's).
  virtual ImplicitShapePtr withPose(const Isometry3& pose) const = 0;
  /// Shape parameters by name as in the spec syntax (e.g. {"r": 0.05}); empty for CSG.
  virtual std::map<std::string, double> parameters() const = 0;

  const Isometry3& pose() const { return pose_; }
  Vec3 toLocal(const Vec3& p) const { return rotation_.transpose() * (p - translation_); }
  Vec3 toWorld(const Vec3& q) const { return rotation_ * q + translation_; }

  /// Local-frame versions (q in the shape's frame).
  virtual double localSignedDistance(const Vec3& q) const = 0;
  /// Default: central differences of localSignedDistance (step 1e-7 of the size).
  virtual Vec3 localGradient(const Vec3& q) const;
  /// Default: exact shapes q - d grad; others Newton projection + tangent-plane foot iterations.
  virtual void localClosestPoint(const Vec3& q, Vec3* closest, Vec3* normal) const;
  /// Local closestPointDirect(); default: localClosestPoint(), true.
  virtual bool localClosestPointDirect(const Vec3& q, Vec3* closest, Vec3* normal) const {
    localClosestPoint(q, closest, normal);
    return true;
  }
  virtual Aabb localBounds() const = 0;

 protected:
  /// Closed forms; the defaults estimate numerically (see the file comment).
  virtual double localVolume() const;
  virtual double localArea() const;
  /// Largest extent of localBounds() [m] (scale for tolerances).
  double scale() const;
  /// Foot point of q on the zero level of localSignedDistance, from the projection of `start`.
  Vec3 footPointByProjection(const Vec3& q, const Vec3& start) const;
  /// "r=0.05 ..." for describe().
  virtual std::string parameterText() const;

 private:
  VolumeArea estimateVolumeArea() const;
  /// estimateVolumeArea(), computed once (LazyVolumeArea).
  const VolumeArea& estimatedVolumeArea() const;
  Isometry3 pose_;
  Mat3 rotation_;
  Vec3 translation_;
  LazyVolumeArea estimate_;
};

/// Sphere of radius r. Exact distance |q| - r. V = 4/3 pi r^3, A = 4 pi r^2.
class ImplicitSphere : public ImplicitShape {
 public:
  /// @throw InvalidArgument r not finite or <= 0.
  explicit ImplicitSphere(double r, const Isometry3& pose = Isometry3::Identity());
  double radius() const { return r_; }
  std::string typeName() const override { return "sphere"; }
  bool exactDistance() const override { return true; }
  bool exactVolume() const override { return true; }
  ImplicitShapePtr withPose(const Isometry3& pose) const override;
  std::map<std::string, double> parameters() const override { return {{"r", r_}}; }
  double localSignedDistance(const Vec3& q) const override;
  Vec3 localGradient(const Vec3& q) const override;
  Aabb localBounds() const override;

 protected:
  double localVolume() const override;
  double localArea() const override;

 private:
  double r_;
};

/// Ellipsoid with semi-axes a, b, c along local x, y, z: (x/a)^2 + (y/b)^2 + (z/c)^2 = 1.
/// Exact distance (Eberly's monotone foot-point equation, safeguarded Newton). V = 4/3 pi a b c;
/// A by Legendre's closed form with incomplete elliptic integrals F, E (a >= b >= c sorted):
/// A = 2 pi c^2 + 2 pi a b / sin(phi) (E(phi,k) sin^2(phi) + F(phi,k) cos^2(phi)),
/// cos(phi) = c/a, k^2 = a^2 (b^2 - c^2) / (b^2 (a^2 - c^2)).
class ImplicitEllipsoid : public ImplicitShape {
 public:
  /// @throw InvalidArgument a, b or c not finite or <= 0.
  ImplicitEllipsoid(double a, double b, double c, const Isometry3& pose = Isometry3::Identity());
  const Vec3& semiAxes() const { return axes_; }
  std::string typeName() const override { return "ellipsoid"; }
  bool exactDistance() const override { return true; }
  bool exactVolume() const override { return true; }
  ImplicitShapePtr withPose(const Isometry3& pose) const override;
  std::map<std::string, double> parameters() const override;
  double localSignedDistance(const Vec3& q) const override;
  Vec3 localGradient(const Vec3& q) const override;
  void localClosestPoint(const Vec3& q, Vec3* closest, Vec3* normal) const override;
  Aabb localBounds() const override;

 protected:
  double localVolume() const override;
  double localArea() const override;

 private:
  /// Closest surface point to q and the unsigned distance.
  double foot(const Vec3& q, Vec3* x) const;
  Vec3 axes_;
};

/// Box of full edge lengths x, y, z (outer size) along local x, y, z, with edges and corners
/// rounded by radius `round` (0: a sharp box; round <= min(x, y, z) / 2). Exact distance:
/// sd = |max(|q| - h, 0)| + min(max_i(|q_i| - h_i), 0) - round, h = size / 2 - round.
/// With inner sizes A, B, C = size - 2 round: V = ABC + 2 round (AB + BC + CA)
/// + pi round^2 (A + B + C) + 4/3 pi round^3, A = 2 (AB + BC + CA) + 2 pi round (A + B + C)
/// + 4 pi round^2.
class ImplicitRoundedBox : public ImplicitShape {
 public:
  /// @throw InvalidArgument a size not finite or <= 0, round < 0 or > min(size) / 2.
  ImplicitRoundedBox(const Vec3& size, double round = 0.0,
                     const Isometry3& pose = Isometry3::Identity());
  const Vec3& size() const { return size_; }
  double rounding() const { return round_; }
  std::string typeName() const override { return "box"; }
  bool exactDistance() const override { return true; }
  bool exactVolume() const override { return true; }
  ImplicitShapePtr withPose(const Isometry3& pose) const override;
  std::map<std::string, double> parameters() const override;
  double localSignedDistance(const Vec3& q) const override;
  Vec3 localGradient(const Vec3& q) const override;
  Aabb localBounds() const override;

 protected:
  double localVolume() const override;
  double localArea() const override;

 private:
  Vec3 size_;
  double round_;
  Vec3 inner_half_;
};

/// Capsule: the points within r of the segment from (0, 0, -length/2) to (0, 0, +length/2)
/// (length = the cylindrical part; the total extent along z is length + 2 r; length 0 is a sphere).
/// Exact distance. V = pi r^2 length + 4/3 pi r^3, A = 2 pi r length + 4 pi r^2.
class ImplicitCapsule : public ImplicitShape {
 public:
  /// @throw InvalidArgument r not finite or <= 0, length not finite or < 0.
  ImplicitCapsule(double r, double length, const Isometry3& pose = Isometry3::Identity());
  double radius() const { return r_; }
  double length() const { return length_; }
  std::string typeName() const override { return "capsule"; }
  bool exactDistance() const override { return true; }
  bool exactVolume() const override { return true; }
  ImplicitShapePtr withPose(const Isometry3& pose) const override;
  std::map<std::string, double> parameters() const override;
  double localSignedDistance(const Vec3& q) const override;
  Vec3 localGradient(const Vec3& q) const override;
  Aabb localBounds() const override;

 protected:
  double localVolume() const override;
  double localArea() const override;

 private:
  double r_;
  double length_;
};

/// Ring torus around the local z axis: major radius R (centre of the tube), minor radius r < R.
/// Exact distance sqrt((sqrt(x^2 + y^2) - R)^2 + z^2) - r. V = 2 pi^2 R r^2, A = 4 pi^2 R r.
/// Genus 1.
class ImplicitTorus : public ImplicitShape {
 public:
  /// @throw InvalidArgument R or r not finite or <= 0, or r >= R (not a ring torus).
  ImplicitTorus(double major_radius, double minor_radius,
                const Isometry3& pose = Isometry3::Identity());
  double majorRadius() const { return major_; }
  double minorRadius() const { return minor_; }
  std::string typeName() const override { return "torus"; }
  bool exactDistance() const override { return true; }
  bool exactVolume() const override { return true; }
  ImplicitShapePtr withPose(const Isometry3& pose) const override;
  std::map<std::string, double> parameters() const override;
  double localSignedDistance(const Vec3& q) const override;
  Vec3 localGradient(const Vec3& q) const override;
  Aabb localBounds() const override;

 protected:
  double localVolume() const override;
  double localArea() const override;

 private:
  double major_;
  double minor_;
};

/// Superellipsoid (Barr 1981): F(q) = ((|x/a|^(2/e2) + |y/b|^(2/e2))^(e2/e1) + |z/c|^(2/e1)) = 1,
/// semi-axes a, b, c, shape exponents e1 (north-south), e2 (east-west) in [0.05, 2] (the convex
/// range; 1, 1 is the ellipsoid, small values are box-like, 2 is the octahedron).
/// Distance: |q - y| for the foot point y (see the file comment), signed by F; the inside test
/// uses F alone. Foot search: by the mirror symmetries the foot point lies in q's octant, so the
/// search runs on |q| in the first octant: projected Newton on the Lagrange conditions
/// y - q + lambda grad G(y) = 0, G(y) = 1 with the analytic Hessian of the gauge G (log
/// variables for coordinates whose exponent is in (1, 2), an active set on the coordinate
/// planes, radial re-projection and backtracking). Starts: outside the radial projection q / G(q)
/// (the foot point is unique, the result certified by n . (q - y) <= distance <= |q - y|);
/// inside the nearest of the radial projection, the three axis-ray hits (closed form) and 361
/// cached octant samples. Not converged: the older robust search (all starts, Newton with a
/// difference Hessian, keep the nearest). V = 2 a b c e1 e2 B(e1/2 + 1, e1) B(e2/2, e2/2) with
/// the beta function B (Jaklic, Leonardis & Solina, "Segmentation and recovery of
/// superquadrics", 2000). Area: numerical.
class ImplicitSuperquadric : public ImplicitShape {
 public:
  /// @throw InvalidArgument a, b, c not finite or <= 0; e1, e2 outside [0.05, 2].
  ImplicitSuperquadric(double a, double b, double c, double e1, double e2,
                       const Isometry3& pose = Isometry3::Identity());
  std::string typeName() const override { return "superquadric"; }
  bool exactDistance() const override { return false; }
  bool exactVolume() const override { return false; }  // volume exact, area estimated
  ImplicitShapePtr withPose(const Isometry3& pose) const override;
  std::map<std::string, double> parameters() const override;
  /// Gauge G(q) = F(q)^(e1/2), homogeneous of degree 1: G < 1 inside, G = 1 on the surface.
  double gauge(const Vec3& q) const;
  /// Surface point of the superquadric for angles eta in [-pi/2, pi/2], omega in [-pi, pi]
  /// (local frame), the classic parametrisation.
  Vec3 surfacePoint(double eta, double omega) const;
  double localSignedDistance(const Vec3& q) const override;
  Vec3 localGradient(const Vec3& q) const override;
  void localClosestPoint(const Vec3& q, Vec3* closest, Vec3* normal) const override;
  bool inside(const Vec3& p) const override;
  Aabb localBounds() const override;

 protected:
  double localVolume() const override;

 private:
  Vec3 gaugeGradient(const Vec3& q) const;
  /// G, grad G and (if hess) the Hessian of G at y in the closed first octant, analytic.
  void gaugeJet(const Vec3& y, double* G, Vec3* grad, Mat3* hess) const;
  /// Projected Newton for the foot point of q (first octant) from `start`; true when the
  /// first-order conditions hold to 1e-12 of the size or (outside) the distance is certified to
  /// 1e-10 of the size by the tangent-plane lower bound (foot, multiplier lambda returned).
  bool newtonFoot(const Vec3& q, const Vec3& start, bool outside, Vec3* foot, double* lambda) const;
  /// The foot point (closest surface point) of q: octant reduction + Newton, else footBySearch.
  Vec3 foot(const Vec3& q) const;
  /// The slower robust search (many starts, Newton with a difference Hessian, keep the nearest).
  Vec3 footBySearch(const Vec3& q) const;
  Vec3 axes_;
  double e1_;
  double e2_;
  double p1_ = 1.0, p2_ = 1.0, r_ = 1.0;  ///< 2 / e1, 2 / e2, e2 / e1
  std::vector<Vec3> samples_;             ///< parametric surface samples (starts for footBySearch)
  std::vector<Vec3> octant_samples_;  ///< first-octant surface samples (starts for inside points)
};

/// CSG combination of shapes placed in this node's local frame (each child keeps its own pose
/// inside it). Union: min of the children's distances; intersection: max; difference A \ B:
/// max(d_A, -d_B) (for several children: the first minus all the others). A lower bound on the
/// distance (see the file comment). inside() is the boolean combination of the children's insides.
class ImplicitCsg : public ImplicitShape {
 public:
  enum class Op { kUnion, kIntersection, kDifference };
  /// @throw InvalidArgument fewer than 2 children, or a null child.
  ImplicitCsg(Op op, std::vector<ImplicitShapePtr> children,
              const Isometry3& pose = Isometry3::Identity());
  Op op() const { return op_; }
  const std::vector<ImplicitShapePtr>& children() const { return children_; }
  std::string typeName() const override;
  bool exactDistance() const override { return false; }
  bool exactVolume() const override { return false; }
  ImplicitShapePtr withPose(const Isometry3& pose) const override;
  std::map<std::string, double> parameters() const override { return {}; }
  bool inside(const Vec3& p) const override;
  double localSignedDistance(const Vec3& q) const override;
  Vec3 localGradient(const Vec3& q) const override;
  /// Exact (when the children's closest points are) if q is inside every term of the node seen
  /// as an intersection (union: q outside all children; intersection: inside all; difference:
  /// inside the first, outside the others) or if the closest point of a term that q is outside
  /// of lies on this surface; otherwise the nearest of the children's closest points projected
  /// onto this surface and of crease points (foot-point iterations). See the .cpp.
  void localClosestPoint(const Vec3& q, Vec3* closest, Vec3* normal) const override;
  /// The two direct cases of localClosestPoint (children asked directly too); false otherwise.
  bool localClosestPointDirect(const Vec3& q, Vec3* closest, Vec3* normal) const override;
  Aabb localBounds() const override;
  std::string describe() const override;

 private:
  /// The children's closest points c, normals nrm (subtracted children flipped), distances and
  /// whether q is outside each term; the index of the direct foot point or n when there is none.
  /// With `direct`, the children are asked directly: false when one of them has no direct point.
  bool directFoot(const Vec3& q, bool direct, std::vector<Vec3>* c, std::vector<Vec3>* nrm,
                  std::size_t* pick) const;
  /// Whether child i is a complemented term of this node seen as an intersection (union: every
  /// child; difference: every child after the first).
  bool complemented(std::size_t i) const;
  /// Whether y, on child i's surface, is within `tol` [m] of every other term's closure, i.e.
  /// on this node's surface.
  bool onOtherTerms(const Vec3& y, std::size_t i, double tol) const;
  /// Distance and index of the child that decides it (sign-flipped for subtracted children).
  double evaluate(const Vec3& q, std::size_t* active, bool* negated) const;
  /// Vertices of the polygonisation at 16 cells along the largest extent (local frame), built
  /// once on first use: starts for the closest-point search where no child's point is exact.
  const std::vector<Vec3>& surfaceSamples() const;
  /// Indices of the two samples nearest to q (bucket grid, exact).
  void nearestSamples(const Vec3& q, std::size_t* k1, std::size_t* k2) const;
  Eigen::Vector3i gridCell(const Vec3& q) const;
  std::size_t gridIndex(const Eigen::Vector3i& cell) const;
  Op op_;
  std::vector<ImplicitShapePtr> children_;
  mutable std::once_flag samples_once_;
  mutable std::vector<Vec3> surface_samples_;  ///< sorted by grid cell
  mutable std::vector<std::size_t> grid_start_;
  mutable Vec3 grid_lo_ = Vec3::Zero();
  mutable double grid_cell_ = 1.0;
  mutable int grid_n_[3] = {1, 1, 1};
};

/// Foot point of q on the zero level set of a field: Newton projection of `start` along the
/// gradient (y -= f grad / |grad|^2), then tangent-plane iterations (project q on the tangent plane
/// at y, project back), keeping the nearest surface point found. A surface point (|f| small) whose
/// distance to q is at most that of the first projection; the true foot point when the iteration
/// converges. `scale` [m] sets the tolerances (1e-12 scale).
Vec3 levelSetFootPoint(const std::function<double(const Vec3&)>& field,
                       const std::function<Vec3(const Vec3&)>& gradient, const Vec3& q,
                       const Vec3& start, double scale);

ImplicitShapePtr makeUnion(std::vector<ImplicitShapePtr> children,
                           const Isometry3& pose = Isometry3::Identity());
ImplicitShapePtr makeIntersection(std::vector<ImplicitShapePtr> children,
                                  const Isometry3& pose = Isometry3::Identity());
/// a minus b.
ImplicitShapePtr makeDifference(ImplicitShapePtr a, ImplicitShapePtr b,
                                const Isometry3& pose = Isometry3::Identity());

}  // namespace core
}  // namespace particle_organ_model
