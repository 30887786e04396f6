#include "particle_organ_model/core/anim/obstacle.hpp"

#include <algorithm>
#include <cmath>

#include "particle_organ_model/core/shapes/implicit_shapes.hpp"

namespace particle_organ_model {
namespace core {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// The distance from x to its foot point `foot` on a boundary, with the sign of the boundary's
/// signed distance `sd` at x (negative inside; 0 on the surface).
double footDistance(const Vec3& x, const Vec3& foot, double sd) {
  return sd == 0.0 ? 0.0 : std::copysign((x - foot).norm(), sd);
}

/// UV sphere-like surface of revolution around z: rings of (z, rho) profile points.
TriangleMesh revolve(const std::vector<std::pair<double, double>>& profile, int slices) {
  // profile runs from the bottom pole (rho = 0) to the top pole (rho = 0).
  TriangleMesh m;
  const int rings = static_cast<int>(profile.size());
  m.vertices.push_back(Vec3(0, 0, profile.front().first));
  for (int r = 1; r < rings - 1; ++r)
    for (int s = 0; s < slices; ++s) {
      const double a = 2 * kPi * s / slices;
      m.vertices.push_back(
          Vec3(profile[r].second * std::cos(a), profile[r].second * std::sin(a), profile[r].first));
    }
  m.vertices.push_back(Vec3(0, 0, profile.back().first));
  const Index top = static_cast<Index>(m.vertices.size() - 1);
  auto ring = [&](int r, int s) { return static_cast<Index>(1 + (r - 1) * slices + (s % slices)); };
  for (int s = 0; s < slices; ++s) m.triangles.push_back({0, ring(1, s + 1), ring(1, s)});
  for (int r = 1; r < rings - 2; ++r)
    for (int s = 0; s < slices; ++s) {
      m.triangles.push_back({ring(r, s), ring(r, s + 1), ring(r + 1, s + 1)});
      m.triangles.push_back({ring(r, s), ring(r + 1, s + 1), ring(r + 1, s)});
    }
  for (int s = 0; s < slices; ++s)
    m.triangles.push_back({ring(rings - 2, s), ring(rings - 2, s + 1), top});
  return m;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
PlaneShape::PlaneShape(const Vec3& normal, double display_half_size)
    : n_(normal.normalized()), size_(display_half_size) {}

double PlaneShape::distance(const Vec3& x, Vec3* normal) const {
  *normal = n_;
  return n_.dot(x);
}

Aabb PlaneShape::bounds() const {
  Aabb b;
  b.min = Vec3::Constant(-kInf);
  b.max = Vec3::Constant(kInf);
  return b;
}

TriangleMesh PlaneShape::mesh() const {
  const Vec3 a = n_.unitOrthogonal();
  const Vec3 b = n_.cross(a);
  TriangleMesh m;
  m.vertices = {size_ * (-a - b), size_ * (a - b), size_ * (a + b), size_ * (-a + b)};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

// ---------------------------------------------------------------------------------------------
SphereShape::SphereShape(double radius) : r_(radius) {
  if (!(radius > 0.0)) throw InvalidArgument("sphere obstacle: radius must be > 0");
}

double SphereShape::distance(const Vec3& x, Vec3* normal) const {
  const double r = x.norm();
  *normal = r > 1e-300 ? Vec3(x / r) : Vec3::UnitZ();
  return r - r_;
}

Aabb SphereShape::bounds() const {
  Aabb b;
  b.min = Vec3::Constant(-r_);
  b.max = Vec3::Constant(r_);
  return b;
}

TriangleMesh SphereShape::mesh() const {
  std::vector<std::pair<double, double>> prof;
  const int stacks = 16;
  for (int i = 0; i <= stacks; ++i) {
    const double th = kPi * (1.0 - static_cast<double>(i) / stacks);
    prof.emplace_back(r_ * std::cos(th), r_ * std::sin(th));
  }
  return revolve(prof, 24);
}

// ---------------------------------------------------------------------------------------------
CapsuleShape::CapsuleShape(double radius, double length) : r_(radius), half_(0.5 * length) {
  if (!(radius > 0.0) || !(length >= 0.0))
    throw InvalidArgument("capsule obstacle: radius must be > 0 and length >= 0");
}

double CapsuleShape::distance(const Vec3& x, Vec3* normal) const {
  const Vec3 c(0, 0, std::clamp(x.z(), -half_, half_));
  const Vec3 d = x - c;
  const double r = d.norm();
  *normal = r > 1e-300 ? Vec3(d / r) : Vec3::UnitX();
  return r - r_;
}

Aabb CapsuleShape::bounds() const {
  Aabb b;
  b.min = Vec3(-r_, -r_, -half_ - r_);
  b.max = Vec3(r_, r_, half_ + r_);
  return b;
}

TriangleMesh CapsuleShape::mesh() const {
  std::vector<std::pair<double, double>> prof;
  const int q = 8;
  for (int i = 0; i <= q; ++i) {  // bottom hemisphere
    const double th = kPi * (1.0 - 0.5 * static_cast<double>(i) / q);
    prof.emplace_back(-half_ + r_ * std::cos(th), r_ * std::sin(th));
  }
  for (int i = 0; i <= q; ++i) {  // top hemisphere
    const double th = 0.5 * kPi * (1.0 - static_cast<double>(i) / q);
    prof.emplace_back(half_ + r_ * std::cos(th), r_ * std::sin(th));
  }
  return revolve(prof, 24);
}

// ---------------------------------------------------------------------------------------------
BoxShape::BoxShape(const Vec3& half_extents) : h_(half_extents) {
  if ((h_.array() <= 0.0).any()) throw InvalidArgument("box obstacle: half extents must be > 0");
}

double BoxShape::distance(const Vec3& x, Vec3* normal) const {
  const Vec3 q = x.cwiseAbs() - h_;
  const Vec3 sign(x.x() < 0 ? -1.0 : 1.0, x.y() < 0 ? -1.0 : 1.0, x.z() < 0 ? -1.0 : 1.0);
  if ((q.array() > 0.0).any()) {
    const Vec3 out = q.cwiseMax(0.0);
    const double d = out.norm();
    *normal = out.cwiseProduct(sign) / d;
    return d;
  }
  // Inside: nearest face.
  int axis = 0;
  q.maxCoeff(&axis);
  *normal = Vec3::Zero();
  (*normal)[axis] = sign[axis];
  return q[axis];
}

Aabb BoxShape::bounds() const {
  Aabb b;
  b.min = -h_;
  b.max = h_;
  return b;
}

TriangleMesh BoxShape::mesh() const {
  TriangleMesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.push_back(
        Vec3((i & 1) ? h_.x() : -h_.x(), (i & 2) ? h_.y() : -h_.y(), (i & 4) ? h_.z() : -h_.z()));
  m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                 {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

// ---------------------------------------------------------------------------------------------
BoundaryShape::BoundaryShape(BoundaryPtr boundary, std::string type_name, double resolution,
                             double cull_spacing, const ContactGridOptions* contact)
    : b_(std::move(boundary)), type_(std::move(type_name)) {
  if (!b_) throw InvalidArgument("obstacle: null boundary");
  const Aabb box = b_->bounds();
  mesh_ = b_->toMesh(resolution > 0.0 ? resolution : std::max(box.size().norm() / 48.0, 1e-4));
  box_ = box;
  if (cull_spacing > 0.0) {
    DistanceGridOptions go;
    go.spacing = cull_spacing;
    // Values beyond a few cells are only compared with small limits (particle radii).
    go.band = 8.0 * cull_spacing;
    go.max_nodes = 4000000;
    try {
      grid_ = std::make_shared<DistanceGridBoundary>(b_, go);
    } catch (const Error&) {
      grid_.reset();  // unbounded or too large: exact queries only
    }
  }
  if (contact) {
    // The boundary's signed distance is the cheap bound (|sd| <= the Euclidean distance, the same
    // sign; implicit_shapes.hpp), distance() the exact query.
    // An implicit shape is asked for its direct closest point only: where it would search (a
    // CSG's creases), the node or check point is NaN and its cells answer exactly.
    const Boundary* b = b_.get();
    const auto* implicit = dynamic_cast<const ImplicitShape*>(b);
    ContactGrid::ExactQuery exact = [this](const Vec3& x, Vec3* n) { return distance(x, n); };
    if (implicit) {
      exact = [implicit](const Vec3& x, Vec3* n) {
        Vec3 c;
        if (!implicit->closestPointDirect(x, &c, n))
          return std::numeric_limits<double>::quiet_NaN();
        return footDistance(x, c, implicit->signedDistance(x));
      };
    }
    contact_ = std::make_shared<ContactGrid>(
        exact, [b](const Vec3& x) { return b->signedDistance(x); }, box, *contact);
  }
}

double BoundaryShape::distance(const Vec3& x, Vec3* normal) const {
  // The solid is the inside of the boundary: the distance to its closest surface point, negative
  // inside (the sign of the boundary's signed distance, exact for every boundary). For meshes and
  // exact shapes this is their signed distance; for CSG it is the Euclidean distance also where
  // the CSG's min / max value is only a lower bound (near creases, outside an intersection or a
  // difference), so that value and normal belong to the same foot point.
  Vec3 c;
  b_->closestPoint(x, &c, normal);
  return footDistance(x, c, b_->signedDistance(x));
}

Aabb BoundaryShape::bounds() const { return b_->bounds(); }

double BoundaryShape::distanceWithin(const Vec3& x, double limit, Vec3* normal) const {
  if (contact_) {
    double d;
    Vec3 n;
    const ContactGrid::Answer a = contact_->query(x, &d, &n);
    if (a == ContactGrid::Answer::kValue) {
      if (d <= limit) *normal = n;
      return d;
    }
    // Farther than the band outside: band > limit is a valid answer.
    if (a == ContactGrid::Answer::kFar && limit < contact_->band()) return contact_->band();
    // An exact-only cell (a crease, mostly): the boundary's signed distance is a lower bound of
    // the distance outside (implicit_shapes.hpp) and far cheaper than a CSG's foot-point search.
    if (a == ContactGrid::Answer::kUnknown) {
      const double lb = b_->signedDistance(x);
      if (lb > limit) return lb;
    }
  }
  if (grid_) {
    // Soundness: the grid holds g = clamp(f, -band, band) of the 1-Lipschitz signed distance f,
    // |g(x) - I(x)| <= e (distance_grid.hpp). I(x) > limit + e gives g(x) > limit and, as
    // limit < band, f(x) >= g(x) > limit. Outside the grid (or anywhere), the distance to the
    // solid is at least the distance to its bounding box.
    const double e = grid_->errorBound();
    double v;
    if (grid_->gridValue(x, &v)) {
      if (limit + e < grid_->band() && v > limit + e)
        return std::max(v - e, std::nextafter(limit, kInf));
    } else {
      const double lb = box_.distance(x);
      if (lb > limit) return lb;
    }
  }
  return distance(x, normal);
}

double BoundaryShape::distanceLowerBound(const Vec3& x) const {
  if (grid_) {
    double v;
    if (grid_->gridValue(x, &v)) return v - grid_->errorBound();
    return box_.distance(x);
  }
  Vec3 n;
  return distance(x, &n);
}

// ---------------------------------------------------------------------------------------------
Obstacle::Obstacle(const ObstacleConfig& config, std::shared_ptr<const ObstacleShape> shape)
    : config_(config), shape_(std::move(shape)), driver_(config.motion, config.pose) {
  if (!shape_) throw InvalidArgument("obstacle '" + config.name + "': no shape");
  reset(0.0);
}

void Obstacle::reset(double a0) {
  external_ = false;
  driver_ = MotionDriver(config_.motion, config_.pose);
  now_ = before_ = driver_.evaluate(0.0, a0);
  placed();
  dt_last_ = 0.0;
  t_last_ = 0.0;
}

void Obstacle::update(double t, double a) {
  if (external_) {
    before_ = now_;
    dt_last_ = t - t_last_;
    t_last_ = t;
    return;
  }
  before_ = now_;
  now_ = driver_.evaluate(t, a);
  placed();
  dt_last_ = t - t_last_;
  t_last_ = t;
}

void Obstacle::setExternalPose(const Isometry3& pose) {
  if (!pose.matrix().allFinite())
    throw InvalidArgument("obstacle '" + config_.name + "': NaN/Inf pose");
  external_ = true;
  now_.pose = pose;
  now_.scale = Vec3::Ones();
  now_.center = pose.translation();
  placed();
}

void Obstacle::placed() {
  now_inverse_ = now_.pose.inverse();
  uniform_ = now_.uniform();
  s_min_ = now_.scale.minCoeff();
  ratio_ = uniform_ ? 1.0 : s_min_ / now_.scale.maxCoeff();
  const Aabb lb = shape_->bounds();
  box_finite_ = lb.min.allFinite() && lb.max.allFinite();
  if (box_finite_) world_box_ = worldBounds(0.0);
  if (was_placed_) {
    if (box_finite_) {
      double moved = 0.0;
      for (int c = 0; c < 8; ++c) {
        const Vec3 corner((c & 1) ? lb.max.x() : lb.min.x(), (c & 2) ? lb.max.y() : lb.min.y(),
                          (c & 4) ? lb.max.z() : lb.min.z());
        moved = std::max(moved, (now_.apply(corner) - placed_.apply(corner)).norm());
      }
      travelled_ += moved;
    } else if (!now_.pose.isApprox(placed_.pose, 0.0) || now_.scale != placed_.scale ||
               now_.center != placed_.center) {
      travelled_ = kInf;
    }
  }
  placed_ = now_;
  was_placed_ = true;
}

double Obstacle::distanceLowerBound(const Vec3& x) const {
  // ratio_ and s_min_ are exactly 1 and the scale when uniform (the same bits as s * lb).
  const double box_lb = box_finite_ ? ratio_ * world_box_.distance(x) : 0.0;
  return std::max(box_lb, s_min_ * shape_->distanceLowerBound(toLocal(x)));
}

Vec3 Obstacle::toLocal(const Vec3& x) const {
  // = now_.inverse(x), with the pose inverted once per placement instead of once per query
  // (the contact loop asks for every particle at every force evaluation).
  return now_inverse_ * ((x - now_.center).cwiseQuotient(now_.scale) + now_.center);
}

double Obstacle::toWorld(double d_local, const Vec3& n_local, Vec3* normal) const {
  if (uniform_) {
    *normal = now_.pose.linear() * n_local;
    return d_local * now_.scale.x();
  }
  // g = J^T n_l with J = d x_local / d x = R^T S^-1 (obstacle.hpp, distance()).
  const Vec3 g = (now_.pose.linear() * n_local).cwiseQuotient(now_.scale);
  const double gn = g.norm();  // >= 1 / s_max > 0
  *normal = g / gn;
  return d_local / gn;
}

void Obstacle::setMotion(const MotionConfig& motion) {
  config_.motion = motion;
  driver_ = MotionDriver(motion, config_.pose);
  external_ = false;
}

double Obstacle::distance(const Vec3& x, Vec3* normal) const {
  Vec3 nl;
  const double d = shape_->distance(toLocal(x), &nl);
  return toWorld(d, nl, normal);
}

double Obstacle::distanceWithin(const Vec3& x, double limit, Vec3* normal) const {
  // Broad phase: the distance to the solid's world bounding box is a lower bound of the distance
  // (times s_min / s_max for a per-axis scale, distanceLowerBound()).
  if (box_finite_) {
    const double lb = ratio_ * world_box_.distance(x);
    if (lb > limit) return lb;
  }
  // A local distance above limit / s_min is a world distance above limit (distance() is at
  // least s_min d_l).
  Vec3 nl;
  const double local_limit = limit / s_min_;
  const double d = shape_->distanceWithin(toLocal(x), local_limit, &nl);
  if (d > local_limit) {
    const double dw = d * s_min_;
    return dw > limit ? dw : std::nextafter(limit, kInf);
  }
  return toWorld(d, nl, normal);
}

Vec3 Obstacle::velocityAt(const Vec3& x) const {
  if (!(dt_last_ > 0.0)) return Vec3::Zero();
  const Vec3 material = toLocal(x);
  return (x - before_.apply(material)) / dt_last_;
}

Aabb Obstacle::worldBounds(double margin) const {
  const Aabb lb = shape_->bounds();
  Aabb out;
  if (!lb.min.allFinite() || !lb.max.allFinite()) {
    out.min = Vec3::Constant(-kInf);
    out.max = Vec3::Constant(kInf);
    return out;
  }
  for (int i = 0; i < 8; ++i) {
    const Vec3 c((i & 1) ? lb.max.x() : lb.min.x(), (i & 2) ? lb.max.y() : lb.min.y(),
                 (i & 4) ? lb.max.z() : lb.min.z());
    out.extend(now_.apply(c));
  }
  out.min.array() -= margin;
  out.max.array() += margin;
  return out;
}

ObstacleView Obstacle::view() const {
  ObstacleView v;
  v.name = config_.name;
  v.type = shape_->type();
  // Report the placement as pose + scale: x = S R x_l + (c + S (t - c)).
  v.pose = now_.pose;
  v.pose.translation() =
      now_.center + now_.scale.cwiseProduct(now_.pose.translation() - now_.center);
  v.scale = now_.scale;
  v.mesh = shape_->mesh();
  for (auto& p : v.mesh.vertices) p = now_.apply(p);
  return v;
}

// ---------------------------------------------------------------------------------------------
double applyContactForce(const Vec3& n, const Vec3& v_rel, double friction, Vec3* f,
                         double max_friction) {
  const double fn = f->dot(n);
  if (fn >= 0.0) return 0.0;
  const double load = -fn;
  const Vec3 vt = v_rel - v_rel.dot(n) * n;
  *f += load * n;                   // f_c = -(f.n) n
  Vec3 ff = -friction * load * vt;  // f_f = -k (-f.n) v_t
  const double mag = ff.norm();
  if (mag > max_friction) ff *= max_friction / mag;
  *f += ff;
  return load;
}

void applyRestitution(const Vec3& n, const Vec3& v_obstacle, double restitution, Vec3* v) {
  const Vec3 rel = *v - v_obstacle;
  const double vn = rel.dot(n);
  if (vn >= 0.0) return;
  const Vec3 vt = rel - vn * n;
  *v = v_obstacle + vt - restitution * vn * n;
}

}  // namespace core
}  // namespace particle_organ_model
