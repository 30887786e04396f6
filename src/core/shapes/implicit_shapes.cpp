#include "particle_organ_model/core/shapes/implicit_shapes.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/geometry/marching_cubes.hpp"

namespace particle_organ_model {
namespace core {
namespace {

/// Cells along the largest extent of the polygonisation whose vertices start CSG closest points.
constexpr double kSampleCells = 16.0;

void requirePositive(const std::string& shape, const std::string& key, double v) {
  if (!std::isfinite(v)) throw InvalidArgument(shape + ": parameter '" + key + "' is not finite");
  if (!(v > 0.0)) {
    throw InvalidArgument(shape + ": parameter '" + key + "' must be > 0, got " + formatNumber(v));
  }
}

Vec3 unitOr(const Vec3& v, const Vec3& fallback) {
  const double n = v.norm();
  return n > 0.0 && std::isfinite(n) ? Vec3(v / n) : fallback;
}

double sgn(double v) { return v < 0.0 ? -1.0 : 1.0; }

// ---- Eberly's robust foot point on an ellipse / ellipsoid (first quadrant / octant, e sorted
// descending, y >= 0). The foot point x = (r_i y_i / (s + r_i)) solves a monotone equation in s,
// bracketed as Eberly does, solved by safeguarded Newton (monotoneRoot) to the last bit.

// The root of g(s) = sum_i (n_i / (s + r_i))^2 - 1 on [s0, s1] (r_min = 1): g is strictly
// decreasing and convex for s > -1, so Newton from the left end (g >= 0 there) increases
// monotonically to the root, quadratically near it. Safeguards: an iterate leaving the bracket or
// not reducing g below the previous value is replaced by bisection; the loop ends when s stops
// moving (to the last bit) or g = 0. This replaces Eberly's pure bisection (same root, ~10
// iterations instead of up to ~1000 when s is near 0).
template <int N>
double monotoneRoot(const double (&n)[N], const double (&r)[N], double s0, double s1) {
  double lo = s0, hi = s1, s = s0;
  for (int i = 0; i < 200; ++i) {
    double g = -1.0, dg = 0.0;
    for (int k = 0; k < N; ++k) {
      const double t = n[k] / (s + r[k]);
      g += t * t;
      dg -= 2.0 * t * t / (s + r[k]);
    }
    if (g == 0.0) return s;
    (g > 0.0 ? lo : hi) = s;
    double next = (dg < 0.0 && std::isfinite(g)) ? s - g / dg : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (next == s || next == lo || next == hi) return s;
    s = next;
  }
  return s;
}

double getRoot2(double r0, double z0, double z1, double g) {
  const double n[2] = {r0 * z0, z1}, r[2] = {r0, 1.0};
  const double s0 = z1 - 1.0;
  const double s1 = g < 0.0 ? 0.0 : std::hypot(n[0], z1) - 1.0;
  return monotoneRoot(n, r, s0, s1);
}

double getRoot3(double r0, double r1, double z0, double z1, double z2, double g) {
  const double n[3] = {r0 * z0, r1 * z1, z2}, r[3] = {r0, r1, 1.0};
  const double s0 = z2 - 1.0;
  const double s1 = g < 0.0 ? 0.0 : std::hypot(std::hypot(n[0], n[1]), z2) - 1.0;
  return monotoneRoot(n, r, s0, s1);
}

double distancePointEllipse(double e0, double e1, double y0, double y1, double* x0, double* x1) {
  if (y1 > 0.0) {
    if (y0 > 0.0) {
      const double z0 = y0 / e0, z1 = y1 / e1;
      const double g = z0 * z0 + z1 * z1 - 1.0;
      if (g != 0.0) {
        const double r0 = (e0 / e1) * (e0 / e1);
        const double s = getRoot2(r0, z0, z1, g);
        *x0 = r0 * y0 / (s + r0);
        *x1 = y1 / (s + 1.0);
        return std::hypot(*x0 - y0, *x1 - y1);
      }
      *x0 = y0;
      *x1 = y1;
      return 0.0;
    }
    *x0 = 0.0;
    *x1 = e1;
    return std::abs(y1 - e1);
  }
  const double numer0 = e0 * y0, denom0 = e0 * e0 - e1 * e1;
  if (numer0 < denom0) {
    const double xde0 = numer0 / denom0;
    *x0 = e0 * xde0;
    *x1 = e1 * std::sqrt(std::max(0.0, 1.0 - xde0 * xde0));
    return std::hypot(*x0 - y0, *x1);
  }
  *x0 = e0;
  *x1 = 0.0;
  return std::abs(y0 - e0);
}

double distancePointEllipsoid(const double e[3], const double y[3], double x[3]) {
  if (y[2] > 0.0) {
    if (y[1] > 0.0) {
      if (y[0] > 0.0) {
        const double z0 = y[0] / e[0], z1 = y[1] / e[1], z2 = y[2] / e[2];
        const double g = z0 * z0 + z1 * z1 + z2 * z2 - 1.0;
        if (g != 0.0) {
          const double r0 = (e[0] / e[2]) * (e[0] / e[2]), r1 = (e[1] / e[2]) * (e[1] / e[2]);
          const double s = getRoot3(r0, r1, z0, z1, z2, g);
          x[0] = r0 * y[0] / (s + r0);
          x[1] = r1 * y[1] / (s + r1);
          x[2] = y[2] / (s + 1.0);
          return std::hypot(std::hypot(x[0] - y[0], x[1] - y[1]), x[2] - y[2]);
        }
        x[0] = y[0];
        x[1] = y[1];
        x[2] = y[2];
        return 0.0;
      }
      x[0] = 0.0;
      return distancePointEllipse(e[1], e[2], y[1], y[2], &x[1], &x[2]);
    }
    if (y[0] > 0.0) {
      x[1] = 0.0;
      return distancePointEllipse(e[0], e[2], y[0], y[2], &x[0], &x[2]);
    }
    x[0] = 0.0;
    x[1] = 0.0;
    x[2] = e[2];
    return std::abs(y[2] - e[2]);
  }
  const double denom0 = e[0] * e[0] - e[2] * e[2], denom1 = e[1] * e[1] - e[2] * e[2];
  const double numer0 = e[0] * y[0], numer1 = e[1] * y[1];
  if (numer0 < denom0 && numer1 < denom1) {
    const double xde0 = numer0 / denom0, xde1 = numer1 / denom1;
    const double discr = 1.0 - xde0 * xde0 - xde1 * xde1;
    if (discr > 0.0) {
      x[0] = e[0] * xde0;
      x[1] = e[1] * xde1;
      x[2] = e[2] * std::sqrt(discr);
      return std::hypot(std::hypot(x[0] - y[0], x[1] - y[1]), x[2]);
    }
  }
  x[2] = 0.0;
  return distancePointEllipse(e[0], e[1], y[0], y[1], &x[0], &x[1]);
}

Aabb symmetricBox(const Vec3& half) {
  Aabb b;
  b.min = -half;
  b.max = half;
  return b;
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// ImplicitShape

ImplicitShape::ImplicitShape(const Isometry3& pose) : pose_(pose) {
  rotation_ = pose.linear();
  translation_ = pose.translation();
  if (!rotation_.allFinite() || !translation_.allFinite()) {
    throw InvalidArgument("implicit shape: the pose is not finite");
  }
  if ((rotation_.transpose() * rotation_ - Mat3::Identity()).cwiseAbs().maxCoeff() > 1e-9 ||
      rotation_.determinant() < 0.0) {
    throw InvalidArgument("implicit shape: the pose's linear part is not a rotation");
  }
}

double ImplicitShape::signedDistance(const Vec3& p) const {
  return localSignedDistance(toLocal(p));
}

Vec3 ImplicitShape::gradient(const Vec3& p) const { return rotation_ * localGradient(toLocal(p)); }

void ImplicitShape::closestPoint(const Vec3& p, Vec3* closest, Vec3* outward_normal) const {
  Vec3 c, n;
  localClosestPoint(toLocal(p), &c, &n);
  if (closest) *closest = toWorld(c);
  if (outward_normal) *outward_normal = rotation_ * n;
}

bool ImplicitShape::closestPointDirect(const Vec3& p, Vec3* closest, Vec3* outward_normal) const {
  Vec3 c, n;
  if (!localClosestPointDirect(toLocal(p), &c, &n)) return false;
  if (closest) *closest = toWorld(c);
  if (outward_normal) *outward_normal = rotation_ * n;
  return true;
}

Aabb ImplicitShape::bounds() const {
  const Aabb local = localBounds();
  Aabb out;
  for (int c = 0; c < 8; ++c) {
    const Vec3 corner((c & 1) ? local.max.x() : local.min.x(),
                      (c & 2) ? local.max.y() : local.min.y(),
                      (c & 4) ? local.max.z() : local.min.z());
    out.extend(toWorld(corner));
  }
  return out;
}

double ImplicitShape::volume() const { return localVolume(); }
double ImplicitShape::area() const { return localArea(); }

double ImplicitShape::scale() const {
  const Vec3 s = localBounds().size();
  return std::max(s.maxCoeff(), 1e-300);
}

TriangleMesh ImplicitShape::toMesh(double resolution) const {
  return polygoniseBoundary([this](const Vec3& p) { return signedDistance(p); }, bounds(),
                            resolution, typeName());
}

std::string ImplicitShape::parameterText() const {
  std::string s;
  for (const auto& kv : parameters()) {
    if (!s.empty()) s += " ";
    s += kv.first + "=" + formatNumber(kv.second);
  }
  return s;
}

std::string ImplicitShape::describe() const {
  std::string s = typeName();
  const std::string params = parameterText();
  if (!params.empty()) s += " " + params;
  if (!translation_.isZero(0.0)) {
    s += " center=(" + formatNumber(translation_.x()) + ", " + formatNumber(translation_.y()) +
         ", " + formatNumber(translation_.z()) + ")";
  }
  if (!rotation_.isIdentity(1e-12)) {
    const Eigen::AngleAxisd aa(rotation_);
    s += " axis=(" + formatNumber(aa.axis().x()) + ", " + formatNumber(aa.axis().y()) + ", " +
         formatNumber(aa.axis().z()) + ") angle_deg=" + formatNumber(aa.angle() * 180.0 / kPi);
  }
  return s;
}

Vec3 ImplicitShape::localGradient(const Vec3& q) const {
  const double h = 1e-7 * scale();
  Vec3 g;
  for (int a = 0; a < 3; ++a) {
    Vec3 e = Vec3::Zero();
    e[a] = h;
    g[a] = (localSignedDistance(q + e) - localSignedDistance(q - e)) / (2.0 * h);
  }
  return g;
}

Vec3 levelSetFootPoint(const std::function<double(const Vec3&)>& field,
                       const std::function<Vec3(const Vec3&)>& gradient, const Vec3& q,
                       const Vec3& start, double scale) {
  const double tol = 1e-12 * scale;
  const double max_step = 0.25 * scale;
  // Newton along the gradient, steps limited to a quarter of the size; reports convergence.
  auto project = [&](Vec3 y, bool* ok) {
    *ok = false;
    for (int it = 0; it < 60; ++it) {
      const double f = field(y);
      if (std::abs(f) <= tol) {
        *ok = true;
        break;
      }
      const Vec3 g = gradient(y);
      const double g2 = g.squaredNorm();
      if (!(g2 > 1e-24)) break;
      Vec3 step = (f / g2) * g;
      if (step.norm() > max_step) step *= max_step / step.norm();
      y -= step;
    }
    if (!*ok) *ok = std::abs(field(y)) <= 1e3 * tol;
    return y;
  };
  // Fallback: march from q along -sign(f) grad until the sign changes, then bisect.
  auto bracket = [&](bool* ok) {
    *ok = false;
    const double f0 = field(q);
    const Vec3 dir = -(f0 < 0 ? -1.0 : 1.0) * unitOr(gradient(q), Vec3::UnitZ());
    Vec3 lo = q, hi = q;
    double t = 0.0;
    for (int it = 0; it < 200 && t < 4.0 * scale; ++it) {
      const double step = std::max(std::abs(field(hi)), 1e-3 * scale);
      t += step;
      hi = q + t * dir;
      if ((field(hi) < 0) != (f0 < 0)) {
        for (int b = 0; b < 200 && (hi - lo).norm() > tol; ++b) {
          const Vec3 mid = 0.5 * (lo + hi);
          ((field(mid) < 0) == (f0 < 0) ? lo : hi) = mid;
        }
        *ok = true;
        return Vec3(0.5 * (lo + hi));
      }
      lo = hi;
    }
    return q;
  };
  bool ok = false;
  const double fs = field(start);
  Vec3 y = project(start - fs * unitOr(gradient(start), Vec3::UnitZ()), &ok);
  if (!ok) y = project(start, &ok);
  if (!ok) y = bracket(&ok);
  if (!ok) return y;  // no surface found along the gradient: best effort
  Vec3 best = y;
  double best_d = (q - y).norm();
  for (int it = 0; it < 60; ++it) {
    const Vec3 n = unitOr(gradient(y), Vec3::UnitZ());
    const Vec3 z = q - n * n.dot(q - y);  // q projected on the tangent plane at y
    bool ok2 = false;
    const Vec3 y2 = project(z, &ok2);
    if (!ok2) break;
    const double d2 = (q - y2).norm();
    if (d2 < best_d) {
      best = y2;
      best_d = d2;
    }
    if ((y2 - y).norm() <= tol) break;
    y = y2;
  }
  return best;
}

Vec3 ImplicitShape::footPointByProjection(const Vec3& q, const Vec3& start) const {
  return levelSetFootPoint([this](const Vec3& y) { return localSignedDistance(y); },
                           [this](const Vec3& y) { return localGradient(y); }, q, start, scale());
}

void ImplicitShape::localClosestPoint(const Vec3& q, Vec3* closest, Vec3* normal) const {
  if (exactDistance()) {
    const double d = localSignedDistance(q);
    const Vec3 g = unitOr(localGradient(q), Vec3::UnitZ());
    *closest = q - d * g;
    *normal = g;
    return;
  }
  *closest = footPointByProjection(q, q);
  *normal = unitOr(localGradient(*closest), Vec3::UnitZ());
}

VolumeArea ImplicitShape::estimateVolumeArea() const {
  // Polygonisations at 64 and 128 cells along the largest extent; Richardson extrapolation: the
  // O(h^2) error term cancels in (4 X_{h/2} - X_h) / 3.
  auto field = [this](const Vec3& q) { return localSignedDistance(q); };
  const VolumeArea coarse =
      polygonisedVolumeArea(polygoniseBoundary(field, localBounds(), scale() / 64, typeName()));
  const VolumeArea fine =
      polygonisedVolumeArea(polygoniseBoundary(field, localBounds(), scale() / 128, typeName()));
  VolumeArea va;
  va.volume = (4.0 * fine.volume - coarse.volume) / 3.0;
  va.area = (4.0 * fine.area - coarse.area) / 3.0;
  return va;
}

const VolumeArea& ImplicitShape::estimatedVolumeArea() const {
  return estimate_.get([this]() { return estimateVolumeArea(); });
}

double ImplicitShape::localVolume() const { return estimatedVolumeArea().volume; }
double ImplicitShape::localArea() const { return estimatedVolumeArea().area; }

// ------------------------------------------------------------------------------------------------
// Sphere

ImplicitSphere::ImplicitSphere(double r, const Isometry3& pose) : ImplicitShape(pose), r_(r) {
  requirePositive("sphere", "r", r);
}
ImplicitShapePtr ImplicitSphere::withPose(const Isometry3& pose) const {
  return std::make_shared<ImplicitSphere>(r_, pose);
}
double ImplicitSphere::localSignedDistance(const Vec3& q) const { return q.norm() - r_; }
Vec3 ImplicitSphere::localGradient(const Vec3& q) const { return unitOr(q, Vec3::UnitZ()); }
Aabb ImplicitSphere::localBounds() const { return symmetricBox(Vec3::Constant(r_)); }
double ImplicitSphere::localVolume() const { return 4.0 / 3.0 * kPi * r_ * r_ * r_; }
double ImplicitSphere::localArea() const { return 4.0 * kPi * r_ * r_; }

// ------------------------------------------------------------------------------------------------
// Ellipsoid

ImplicitEllipsoid::ImplicitEllipsoid(double a, double b, double c, const Isometry3& pose)
    : ImplicitShape(pose), axes_(a, b, c) {
  requirePositive("ellipsoid", "a", a);
  requirePositive("ellipsoid", "b", b);
  requirePositive("ellipsoid", "c", c);
}
ImplicitShapePtr ImplicitEllipsoid::withPose(const Isometry3& pose) const {
  return std::make_shared<ImplicitEllipsoid>(axes_.x(), axes_.y(), axes_.z(), pose);
}
std::map<std::string, double> ImplicitEllipsoid::parameters() const {
  return {{"a", axes_.x()}, {"b", axes_.y()}, {"c", axes_.z()}};
}

double ImplicitEllipsoid::foot(const Vec3& q, Vec3* x) const {
  int idx[3] = {0, 1, 2};
  std::sort(idx, idx + 3, [this](int i, int j) { return axes_[i] > axes_[j]; });
  double e[3], y[3], xs[3];
  for (int k = 0; k < 3; ++k) {
    e[k] = axes_[idx[k]];
    y[k] = std::abs(q[idx[k]]);
  }
  const double d = distancePointEllipsoid(e, y, xs);
  for (int k = 0; k < 3; ++k) (*x)[idx[k]] = std::copysign(xs[k], q[idx[k]]);
  return d;
}

double ImplicitEllipsoid::localSignedDistance(const Vec3& q) const {
  Vec3 x;
  const double d = foot(q, &x);
  const double g = q.cwiseQuotient(axes_).squaredNorm() - 1.0;
  return g < 0.0 ? -d : d;
}

Vec3 ImplicitEllipsoid::localGradient(const Vec3& q) const {
  Vec3 x;
  const double d = foot(q, &x);
  const Vec3 surface_normal = unitOr(x.cwiseQuotient(axes_.cwiseProduct(axes_)), Vec3::UnitZ());
  if (d <= 1e-12 * scale()) return surface_normal;
  const double g = q.cwiseQuotient(axes_).squaredNorm() - 1.0;
  return (g < 0.0 ? -1.0 : 1.0) * (q - x) / (q - x).norm();
}

void ImplicitEllipsoid::localClosestPoint(const Vec3& q, Vec3* closest, Vec3* normal) const {
  foot(q, closest);
  *normal = unitOr(closest->cwiseQuotient(axes_.cwiseProduct(axes_)), Vec3::UnitZ());
}

Aabb ImplicitEllipsoid::localBounds() const { return symmetricBox(axes_); }
double ImplicitEllipsoid::localVolume() const { return 4.0 / 3.0 * kPi * axes_.prod(); }

double ImplicitEllipsoid::localArea() const {
  double s[3] = {axes_.x(), axes_.y(), axes_.z()};
  std::sort(s, s + 3, [](double u, double v) { return u > v; });
  const double a = s[0], b = s[1], c = s[2];
  if (a - c <= 1e-12 * a) return 4.0 * kPi * a * a;
  const double phi = std::acos(c / a);
  const double sin_phi = std::sin(phi), cos_phi = c / a;
  double k2 = a * a * (b * b - c * c) / (b * b * (a * a - c * c));
  k2 = std::min(std::max(k2, 0.0), 1.0);
  const double k = std::sqrt(k2);
  const double F = std::ellint_1(k, phi), E = std::ellint_2(k, phi);
  return 2.0 * kPi * c * c +
         2.0 * kPi * a * b / sin_phi * (E * sin_phi * sin_phi + F * cos_phi * cos_phi);
}

// ------------------------------------------------------------------------------------------------
// Rounded box

ImplicitRoundedBox::ImplicitRoundedBox(const Vec3& size, double round, const Isometry3& pose)
    : ImplicitShape(pose), size_(size), round_(round) {
  requirePositive("box", "x", size.x());
  requirePositive("box", "y", size.y());
  requirePositive("box", "z", size.z());
  if (!std::isfinite(round)) throw InvalidArgument("box: parameter 'round' is not finite");
  if (round < 0.0)
    throw InvalidArgument("box: parameter 'round' must be >= 0, got " + formatNumber(round));
  if (round > 0.5 * size.minCoeff()) {
    throw InvalidArgument("box: parameter 'round' = " + formatNumber(round) +
                          " exceeds half the smallest edge (" +
                          formatNumber(0.5 * size.minCoeff()) + ")");
  }
  inner_half_ = (0.5 * size_ - Vec3::Constant(round_)).cwiseMax(0.0);
}
ImplicitShapePtr ImplicitRoundedBox::withPose(const Isometry3& pose) const {
  return std::make_shared<ImplicitRoundedBox>(size_, round_, pose);
}
std::map<std::string, double> ImplicitRoundedBox::parameters() const {
  return {{"x", size_.x()}, {"y", size_.y()}, {"z", size_.z()}, {"round", round_}};
}
double ImplicitRoundedBox::localSignedDistance(const Vec3& q) const {
  const Vec3 w = q.cwiseAbs() - inner_half_;
  return w.cwiseMax(0.0).norm() + std::min(w.maxCoeff(), 0.0) - round_;
}
Vec3 ImplicitRoundedBox::localGradient(const Vec3& q) const {
  const Vec3 w = q.cwiseAbs() - inner_half_;
  Vec3 g = Vec3::Zero();
  if (w.maxCoeff() > 0.0) {
    g = w.cwiseMax(0.0);
    g.normalize();
  } else {
    int axis = 0;
    w.maxCoeff(&axis);
    g[axis] = 1.0;
  }
  for (int a = 0; a < 3; ++a) g[a] *= sgn(q[a]);
  return g;
}
Aabb ImplicitRoundedBox::localBounds() const { return symmetricBox(0.5 * size_); }
double ImplicitRoundedBox::localVolume() const {
  const Vec3 s = 2.0 * inner_half_;
  const double A = s.x(), B = s.y(), C = s.z(), r = round_;
  return A * B * C + 2.0 * r * (A * B + B * C + C * A) + kPi * r * r * (A + B + C) +
         4.0 / 3.0 * kPi * r * r * r;
}
double ImplicitRoundedBox::localArea() const {
  const Vec3 s = 2.0 * inner_half_;
  const double A = s.x(), B = s.y(), C = s.z(), r = round_;
  return 2.0 * (A * B + B * C + C * A) + 2.0 * kPi * r * (A + B + C) + 4.0 * kPi * r * r;
}

// ------------------------------------------------------------------------------------------------
// Capsule

ImplicitCapsule::ImplicitCapsule(double r, double length, const Isometry3& pose)
    : ImplicitShape(pose), r_(r), length_(length) {
  requirePositive("capsule", "r", r);
  if (!std::isfinite(length)) throw InvalidArgument("capsule: parameter 'length' is not finite");
  if (length < 0.0) {
    throw InvalidArgument("capsule: parameter 'length' must be >= 0, got " + formatNumber(length));
  }
}
ImplicitShapePtr ImplicitCapsule::withPose(const Isometry3& pose) const {
  return std::make_shared<ImplicitCapsule>(r_, length_, pose);
}
std::map<std::string, double> ImplicitCapsule::parameters() const {
  return {{"r", r_}, {"length", length_}};
}
double ImplicitCapsule::localSignedDistance(const Vec3& q) const {
  const double h = 0.5 * length_;
  const Vec3 s(0.0, 0.0, std::min(std::max(q.z(), -h), h));
  return (q - s).norm() - r_;
}
Vec3 ImplicitCapsule::localGradient(const Vec3& q) const {
  const double h = 0.5 * length_;
  const Vec3 s(0.0, 0.0, std::min(std::max(q.z(), -h), h));
  return unitOr(q - s, Vec3::UnitX());
}
Aabb ImplicitCapsule::localBounds() const { return symmetricBox(Vec3(r_, r_, r_ + 0.5 * length_)); }
double ImplicitCapsule::localVolume() const {
  return kPi * r_ * r_ * length_ + 4.0 / 3.0 * kPi * r_ * r_ * r_;
}
double ImplicitCapsule::localArea() const { return 2.0 * kPi * r_ * length_ + 4.0 * kPi * r_ * r_; }

// ------------------------------------------------------------------------------------------------
// Torus

ImplicitTorus::ImplicitTorus(double major_radius, double minor_radius, const Isometry3& pose)
    : ImplicitShape(pose), major_(major_radius), minor_(minor_radius) {
  requirePositive("torus", "R", major_radius);
  requirePositive("torus", "r", minor_radius);
  if (minor_radius >= major_radius) {
    throw InvalidArgument("torus: minor radius r = " + formatNumber(minor_radius) +
                          " must be < major radius R = " + formatNumber(major_radius) +
                          " (only ring tori are supported)");
  }
}
ImplicitShapePtr ImplicitTorus::withPose(const Isometry3& pose) const {
  return std::make_shared<ImplicitTorus>(major_, minor_, pose);
}
std::map<std::string, double> ImplicitTorus::parameters() const {
  return {{"R", major_}, {"r", minor_}};
}
double ImplicitTorus::localSignedDistance(const Vec3& q) const {
  const double rho = std::hypot(q.x(), q.y());
  return std::hypot(rho - major_, q.z()) - minor_;
}
Vec3 ImplicitTorus::localGradient(const Vec3& q) const {
  const double rho = std::hypot(q.x(), q.y());
  const double cx = rho > 0.0 ? q.x() / rho : 1.0, cy = rho > 0.0 ? q.y() / rho : 0.0;
  const double wr = rho - major_, wz = q.z();
  const double n = std::hypot(wr, wz);
  if (!(n > 0.0)) return Vec3(cx, cy, 0.0);  // on the core circle: any radial direction
  return Vec3(wr / n * cx, wr / n * cy, wz / n);
}
Aabb ImplicitTorus::localBounds() const {
  return symmetricBox(Vec3(major_ + minor_, major_ + minor_, minor_));
}
double ImplicitTorus::localVolume() const { return 2.0 * kPi * kPi * major_ * minor_ * minor_; }
double ImplicitTorus::localArea() const { return 4.0 * kPi * kPi * major_ * minor_; }

// ------------------------------------------------------------------------------------------------
// Superquadric

ImplicitSuperquadric::ImplicitSuperquadric(double a, double b, double c, double e1, double e2,
                                           const Isometry3& pose)
    : ImplicitShape(pose), axes_(a, b, c), e1_(e1), e2_(e2) {
  requirePositive("superquadric", "a", a);
  requirePositive("superquadric", "b", b);
  requirePositive("superquadric", "c", c);
  for (const auto& kv : {std::make_pair("e1", e1), std::make_pair("e2", e2)}) {
    if (!std::isfinite(kv.second)) {
      throw InvalidArgument(std::string("superquadric: parameter '") + kv.first +
                            "' is not finite");
    }
    if (kv.second < 0.05 || kv.second > 2.0) {
      throw InvalidArgument(std::string("superquadric: parameter '") + kv.first + "' = " +
                            formatNumber(kv.second) + " is outside [0.05, 2] (the convex range)");
    }
  }
  p1_ = 2.0 / e1_;
  p2_ = 2.0 / e2_;
  r_ = e2_ / e1_;
  // First-octant starts for inside points: the parametric grid (dense near the tips of pointed
  // shapes) and the radial projections of grids on the three faces of the bounding box (dense on
  // the flat faces of box-like shapes).
  const int n_par = 12, n_face = 8;
  for (int i = 0; i <= n_par; ++i) {
    for (int j = 0; j <= n_par; ++j) {
      octant_samples_.push_back(surfacePoint(0.5 * kPi * i / n_par, 0.5 * kPi * j / n_par));
    }
  }
  for (int axis = 0; axis < 3; ++axis) {
    for (int i = 0; i < n_face; ++i) {
      for (int j = 0; j < n_face; ++j) {
        Vec3 u;
        u[axis] = 1.0;
        u[(axis + 1) % 3] = (i + 0.5) / n_face;
        u[(axis + 2) % 3] = (j + 0.5) / n_face;
        u = u.cwiseProduct(axes_);
        octant_samples_.push_back(u / gauge(u));
      }
    }
  }
  const int n_eta = 32, n_omega = 64;
  samples_.reserve(static_cast<std::size_t>(n_eta + 1) * n_omega);
  for (int i = 0; i <= n_eta; ++i) {
    for (int j = 0; j < n_omega; ++j) {
      samples_.push_back(
          surfacePoint(-0.5 * kPi + kPi * i / n_eta, -kPi + 2.0 * kPi * j / n_omega));
    }
  }
}
ImplicitShapePtr ImplicitSuperquadric::withPose(const Isometry3& pose) const {
  return std::make_shared<ImplicitSuperquadric>(axes_.x(), axes_.y(), axes_.z(), e1_, e2_, pose);
}
std::map<std::string, double> ImplicitSuperquadric::parameters() const {
  return {{"a", axes_.x()}, {"b", axes_.y()}, {"c", axes_.z()}, {"e1", e1_}, {"e2", e2_}};
}

double ImplicitSuperquadric::gauge(const Vec3& q) const {
  const Vec3 u = q.cwiseAbs().cwiseQuotient(axes_);
  const double m = u.maxCoeff();
  if (!(m > 0.0)) return 0.0;
  const Vec3 s = u / m;  // in [0, 1], one component 1: no overflow for any exponent
  const double S = std::pow(s.x(), 2.0 / e2_) + std::pow(s.y(), 2.0 / e2_);
  const double F = std::pow(S, e2_ / e1_) + std::pow(s.z(), 2.0 / e1_);
  return m * std::pow(F, 0.5 * e1_);
}

Vec3 ImplicitSuperquadric::gaugeGradient(const Vec3& q) const {
  // G is homogeneous of degree 1, so grad G is homogeneous of degree 0: evaluate at q / m.
  const Vec3 u = q.cwiseAbs().cwiseQuotient(axes_);
  const double m = u.maxCoeff();
  if (!(m > 0.0)) return Vec3::UnitZ();
  const Vec3 s = u / m;
  const double px = std::pow(s.x(), 2.0 / e2_), py = std::pow(s.y(), 2.0 / e2_);
  const double S = px + py;
  const double F = std::pow(S, e2_ / e1_) + std::pow(s.z(), 2.0 / e1_);
  Vec3 dF = Vec3::Zero();
  if (S > 0.0) {
    const double common = (2.0 / e1_) * std::pow(S, e2_ / e1_ - 1.0);
    dF.x() = common * std::pow(s.x(), 2.0 / e2_ - 1.0) * sgn(q.x()) / axes_.x();
    dF.y() = common * std::pow(s.y(), 2.0 / e2_ - 1.0) * sgn(q.y()) / axes_.y();
    if (s.x() == 0.0 && e2_ < 2.0) dF.x() = 0.0;
    if (s.y() == 0.0 && e2_ < 2.0) dF.y() = 0.0;
  }
  dF.z() = (2.0 / e1_) * std::pow(s.z(), 2.0 / e1_ - 1.0) * sgn(q.z()) / axes_.z();
  if (s.z() == 0.0 && e1_ < 2.0) dF.z() = 0.0;
  return 0.5 * e1_ * std::pow(F, 0.5 * e1_ - 1.0) * dF;
}

Vec3 ImplicitSuperquadric::surfacePoint(double eta, double omega) const {
  auto spow = [](double t, double e) { return std::copysign(std::pow(std::abs(t), e), t); };
  const double ce = spow(std::cos(eta), e1_);
  return Vec3(axes_.x() * ce * spow(std::cos(omega), e2_),
              axes_.y() * ce * spow(std::sin(omega), e2_), axes_.z() * spow(std::sin(eta), e1_));
}

Vec3 ImplicitSuperquadric::footBySearch(const Vec3& q) const {
  const double tol = 1e-13 * scale();
  const double g = gauge(q);
  std::vector<Vec3> starts;
  if (g > 0.0) starts.push_back(q / g);  // radial projection (G is homogeneous)
  {
    // The point of the bounding box nearest to q, projected radially (good for box-like shapes).
    const Vec3 c = q.cwiseMax(-axes_).cwiseMin(axes_);
    const double gc = gauge(c);
    if (gc > 0.0) starts.push_back(c / gc);
  }
  if (g < 1.0) {
    // Inside: also the hits of the rays along the axes (G is convex along a line, so each ray
    // from an inside point crosses the surface exactly once).
    const double t_max = 2.0 * axes_.maxCoeff() + q.norm();
    for (int a = 0; a < 3; ++a) {
      Vec3 dir = Vec3::Zero();
      dir[a] = sgn(q[a]);
      double lo = 0.0, hi = t_max;
      for (int it = 0; it < 80 && hi - lo > tol; ++it) {
        const double mid = 0.5 * (lo + hi);
        (gauge(q + mid * dir) < 1.0 ? lo : hi) = mid;
      }
      starts.push_back(q + 0.5 * (lo + hi) * dir);
    }
  }
  // The nearest of the cached parametric surface samples: a start in the basin of the global
  // foot point (the radial and axis starts can be in the basin of a local one).
  {
    std::size_t nearest = 0;
    double nd = 1e300;
    for (std::size_t k = 0; k < samples_.size(); ++k) {
      const double d2 = (samples_[k] - q).squaredNorm();
      if (d2 < nd) {
        nd = d2;
        nearest = k;
      }
    }
    if (!samples_.empty()) starts.push_back(samples_[nearest]);
  }
  Vec3 best = starts.front();
  double best_d = (q - best).norm();
  for (const Vec3& s : starts) {
    if ((q - s).norm() < best_d) {
      best = s;
      best_d = (q - s).norm();
    }
  }
  // Newton on the Lagrange conditions of min |q - y|^2 s.t. G(y) = 1:
  //   y - q + lambda grad G(y) = 0,  G(y) = 1,
  // with the Hessian of G by central differences of its analytic gradient; every iterate is
  // brought back onto the surface radially (y / G(y)) and the nearest one is kept, so the result
  // is always a surface point no farther than the start.
  Vec3 y = best;
  Vec3 gy = gaugeGradient(y);
  double lambda = gy.squaredNorm() > 0.0 ? (q - y).dot(gy) / gy.squaredNorm() : 0.0;
  const double hh = 1e-6 * scale();
  for (int it = 0; it < 40; ++it) {
    gy = gaugeGradient(y);
    const Vec3 r = y - q + lambda * gy;
    if (r.norm() <= tol) break;
    Mat3 H;
    for (int a = 0; a < 3; ++a) {
      Vec3 e = Vec3::Zero();
      e[a] = hh;
      H.col(a) = (gaugeGradient(y + e) - gaugeGradient(y - e)) / (2.0 * hh);
    }
    Eigen::Matrix4d J = Eigen::Matrix4d::Zero();
    J.topLeftCorner<3, 3>() = Mat3::Identity() + lambda * 0.5 * (H + H.transpose());
    J.block<3, 1>(0, 3) = gy;
    J.block<1, 3>(3, 0) = gy.transpose();
    Eigen::Vector4d rhs;
    rhs.head<3>() = -r;
    rhs[3] = 1.0 - gauge(y);
    const Eigen::Vector4d dx = J.fullPivLu().solve(rhs);
    if (!dx.allFinite()) break;
    Vec3 step = dx.head<3>();
    const double max_step = 0.25 * scale();
    if (step.norm() > max_step) step *= max_step / step.norm();
    const Vec3 z = y + step;
    const double gz = gauge(z);
    if (!(gz > 0.0)) break;
    y = z / gz;
    lambda += dx[3];
    const double d = (q - y).norm();
    if (d < best_d) {
      best = y;
      best_d = d;
    }
  }
  return best;
}

void ImplicitSuperquadric::gaugeJet(const Vec3& y, double* G, Vec3* grad, Mat3* hess) const {
  // y in the closed first octant. Normalised s = (y / axes) / m, m = max component, so that the
  // powers stay in [0, 1] for any exponent; G is homogeneous of degree 1 (G(y) = m G(s)), its
  // gradient of degree 0, its Hessian of degree -1.
  //   S = s_x^p2 + s_y^p2,  T = S^r (r = e2 / e1),  F = T + s_z^p1,  G = F^(1/p1),
  //   grad G = G / (p1 F) grad F,  H_G = G / (p1 F) (H_F + (1/p1 - 1) grad F grad F^T / F),
  // p1 = 2 / e1, p2 = 2 / e2; one-sided derivatives on the octant's faces.
  const Vec3 u = y.cwiseQuotient(axes_);
  const double m = u.maxCoeff();
  if (!(m > 0.0)) {
    *G = 0.0;
    *grad = Vec3(0.0, 0.0, 1.0 / axes_.z());
    if (hess) hess->setZero();
    return;
  }
  const Vec3 s = u / m;
  // P = s^p, first and second derivatives (the second floored at s = 1e-150: it is infinite at
  // s = 0 for 1 < p < 2, where the surface has a crease in curvature).
  auto powJet = [](double sv, double p, double* P, double* d1, double* d2) {
    if (p == 2.0) {
      *P = sv * sv;
      *d1 = 2.0 * sv;
      if (d2) *d2 = 2.0;
      return;
    }
    if (sv > 0.0) {
      *P = std::exp(p * std::log(sv));
      *d1 = p * *P / sv;
    } else {
      *P = 0.0;
      *d1 = p == 1.0 ? 1.0 : 0.0;
    }
    if (d2) {
      if (p == 1.0 || p == 2.0) {
        *d2 = p == 2.0 ? 2.0 : 0.0;
      } else {
        const double se = std::max(sv, 1e-150);
        *d2 = p * (p - 1.0) * std::exp((p - 2.0) * std::log(se));
      }
    }
  };
  const bool want_h = hess != nullptr;
  double Px, dPx, ddPx = 0.0, Py, dPy, ddPy = 0.0, Pz, dPz, ddPz = 0.0;
  powJet(s.x(), p2_, &Px, &dPx, want_h ? &ddPx : nullptr);
  powJet(s.y(), p2_, &Py, &dPy, want_h ? &ddPy : nullptr);
  powJet(s.z(), p1_, &Pz, &dPz, want_h ? &ddPz : nullptr);
  const double S = Px + Py;
  double T = 0.0, dT = 0.0, ddT = 0.0;  // T(S) and its derivatives in S
  if (r_ == 1.0) {
    T = S;
    dT = 1.0;
  } else if (S > 0.0) {
    T = std::exp(r_ * std::log(S));
    dT = r_ * T / S;
    ddT = r_ * (r_ - 1.0) * T / (S * S);
  }
  const double F = T + Pz;  // >= 1: one component of s is 1
  const double Gs = p1_ == 2.0 ? std::sqrt(F) : std::exp(std::log(F) / p1_);
  const Vec3 dF(dT * dPx, dT * dPy, dPz);
  const double k = Gs / (p1_ * F);
  *G = m * Gs;
  *grad = (k * dF).cwiseQuotient(axes_);
  if (hess) {
    Mat3 HF = Mat3::Zero();
    HF(0, 0) = ddT * dPx * dPx + dT * ddPx;
    HF(1, 1) = ddT * dPy * dPy + dT * ddPy;
    HF(0, 1) = HF(1, 0) = ddT * dPx * dPy;
    HF(2, 2) = ddPz;
    const Mat3 Hs = k * (HF + (1.0 / p1_ - 1.0) / F * dF * dF.transpose());
    const Vec3 inv = axes_.cwiseInverse();
    *hess = inv.asDiagonal() * Hs * inv.asDiagonal() / m;
  }
}

bool ImplicitSuperquadric::newtonFoot(const Vec3& q, const Vec3& start, bool outside, Vec3* foot,
                                      double* lambda_out) const {
  // Projected Newton on the Lagrange conditions of min 1/2 |y - q|^2 s.t. G(y) = 1, y >= 0 (q and
  // y in the first octant): r = y - q + lambda grad G = 0 on the free coordinates, r_k >= 0 on
  // those held at y_k = 0 (active set). lambda is the least-squares multiplier of the current
  // iterate; every iterate is brought back onto the surface radially (y / G(y); grad G is
  // homogeneous of degree 0 and H_G of degree -1, so one evaluation serves both points), and a
  // step that moves away from q is halved (backtracking on |q - y|).
  // Coordinates whose exponent is in (1, 2) have a crease of unbounded curvature on their
  // coordinate plane, near which the foot point can lie extremely close to (never on) the plane:
  // there the variable is log(y_k), Newton in the mixed variables w with y = Y(w):
  //   [D (I + lambda H) D + diag(Y''(w) r), D g; g^T D, 0] [dw; dlambda] = [-D r; 0], D = Y'(w).
  // Accepted when the tangential residual is below 1e-12 of the size, or (outside) when the
  // distance is certified: for the convex body, n . (q - y) with the unit normal n at the surface
  // point y is a lower bound on the distance (the tangent plane separates q from the body), and
  // |q - y| an upper bound; they agree to 1e-10 of the size.
  const double tol = 1e-12 * scale();
  const double dist_tol = 1e-10 * scale();
  const double max_step = 0.25 * scale();
  bool logvar[3];
  for (int a = 0; a < 3; ++a) {
    const double pa = a < 2 ? p2_ : p1_;
    logvar[a] = pa > 1.0 && pa < 2.0 && q[a] > 0.0 && start[a] > 0.0;
  }
  Vec3 y = start.cwiseMax(0.0);
  double G;
  Vec3 g;
  Mat3 H;
  gaugeJet(y, &G, &g, &H);
  if (!(G > 0.0)) return false;
  y /= G;
  H *= G;
  double d_cur = (q - y).norm();
  for (int it = 0; it < 50; ++it) {
    const double g2 = g.squaredNorm();
    if (!(g2 > 0.0)) return false;
    const Vec3 v = q - y;
    // Active set (y_k = 0 with the residual pushing outwards), then the multiplier fitted on the
    // free coordinates; repeated until the set is stable.
    bool frozen[3] = {false, false, false};
    double lambda = v.dot(g) / g2;
    for (int pass = 0; pass < 3; ++pass) {
      Vec3 gf = g;
      bool changed = false;
      for (int a = 0; a < 3; ++a) {
        const bool f = y[a] <= 0.0 && -v[a] + lambda * g[a] >= 0.0;
        changed = changed || f != frozen[a];
        frozen[a] = f;
        if (f) gf[a] = 0.0;
      }
      if (gf.squaredNorm() > 0.0) lambda = v.dot(gf) / gf.squaredNorm();
      if (!changed && pass > 0) break;
    }
    const Vec3 r = -v + lambda * g;
    double free_res = 0.0;
    for (int a = 0; a < 3; ++a) {
      if (frozen[a] && r[a] < 0.0) frozen[a] = false;
      if (!frozen[a]) free_res = std::max(free_res, std::abs(r[a]));
    }
    *foot = y;
    *lambda_out = lambda;
    if (free_res <= tol) return true;
    if (outside && lambda >= 0.0 && d_cur - v.dot(g) / std::sqrt(g2) <= dist_tol) return true;
    Vec3 D = Vec3::Ones(), D2 = Vec3::Zero();
    for (int a = 0; a < 3; ++a) {
      if (logvar[a] && y[a] > 0.0) D[a] = D2[a] = y[a];
    }
    Eigen::Matrix4d J = Eigen::Matrix4d::Zero();
    J.topLeftCorner<3, 3>() = D.asDiagonal() * (Mat3::Identity() + lambda * H) * D.asDiagonal();
    J.topLeftCorner<3, 3>().diagonal() += D2.cwiseProduct(r);
    const Vec3 Dg = D.cwiseProduct(g);
    J.block<3, 1>(0, 3) = Dg;
    J.block<1, 3>(3, 0) = Dg.transpose();
    Eigen::Vector4d rhs;
    rhs.head<3>() = -D.cwiseProduct(r);
    rhs[3] = 0.0;  // y is on the surface
    for (int a = 0; a < 3; ++a) {
      if (!frozen[a]) continue;
      J.row(a).setZero();
      J.col(a).setZero();
      J(a, a) = 1.0;
      rhs[a] = 0.0;
    }
    const Eigen::Vector4d dx = J.partialPivLu().solve(rhs);
    if (!dx.allFinite()) return false;
    // Backtracking: the new surface point must not be farther from q (8 halvings at most).
    bool moved = false;
    double t = 1.0;
    for (int ls = 0; ls < 8 && !moved; ++ls, t *= 0.5) {
      Vec3 z;
      double step2 = 0.0;
      for (int a = 0; a < 3; ++a) {
        if (D2[a] > 0.0) {
          z[a] = y[a] * std::exp(std::max(-40.0, std::min(40.0, t * dx[a])));
        } else {
          double dz = t * dx[a];
          if (std::abs(dz) > max_step) dz = std::copysign(max_step, dz);
          z[a] = std::max(0.0, y[a] + dz);
        }
        step2 += (z[a] - y[a]) * (z[a] - y[a]);
      }
      if (!(step2 > 1e-12 * tol * tol)) return false;  // stalled short of the conditions
      double Gz;
      Vec3 gz;
      Mat3 Hz;
      gaugeJet(z, &Gz, &gz, &Hz);
      if (!(Gz > 0.0)) continue;
      const Vec3 yz = z / Gz;
      const double dz = (q - yz).norm();
      if (dz <= d_cur * (1.0 + 1e-14) || ls == 7) {
        y = yz;
        g = gz;
        H = Hz * Gz;
        d_cur = dz;
        moved = true;
      }
    }
    if (!moved) return false;
  }
  return false;
}

Vec3 ImplicitSuperquadric::foot(const Vec3& q_world_local) const {
  // Mirror symmetry in the three coordinate planes: the foot point of q lies in q's closed octant
  // (reflecting a foot point across a plane separating it from q would bring it closer), so the
  // search runs in the first octant on |q| and the signs are restored at the end.
  const Vec3 sign(sgn(q_world_local.x()), sgn(q_world_local.y()), sgn(q_world_local.z()));
  const Vec3 q = q_world_local.cwiseAbs();
  double G;
  Vec3 g;
  gaugeJet(q, &G, &g, nullptr);
  Vec3 y = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  double lambda = 0.0;
  if (G > 1.0) {
    // Outside a convex body the foot point is unique and the KKT conditions (stationarity with
    // lambda >= 0) are sufficient: a converged Newton iterate from the radial projection is the
    // exact foot point.
    if (newtonFoot(q, q / G, true, &y, &lambda) && lambda >= 0.0) return y.cwiseProduct(sign);
  } else {
    // Inside: the distance has local minima (e.g. towards each end of a long axis). Starts: the
    // radial projection, the hits of the rays along the axes (closed form), and the nearest of
    // the cached octant samples; Newton from the nearest start.
    Vec3 best = Vec3::Zero();
    double best_d = 1e300;
    auto consider = [&](const Vec3& s) {
      const double d = (q - s).squaredNorm();
      if (d < best_d) {
        best_d = d;
        best = s;
      }
    };
    if (G > 0.0) consider(q / G);
    const Vec3 u = q.cwiseQuotient(axes_);
    const double px = std::pow(u.x(), p2_), py = std::pow(u.y(), p2_), pz = std::pow(u.z(), p1_);
    const double w_left = std::max(0.0, 1.0 - pz);  // S on the surface at this height
    const double s_surf = std::pow(w_left, 1.0 / r_);
    consider(Vec3(axes_.x() * std::pow(std::max(0.0, s_surf - py), 1.0 / p2_), q.y(), q.z()));
    consider(Vec3(q.x(), axes_.y() * std::pow(std::max(0.0, s_surf - px), 1.0 / p2_), q.z()));
    consider(Vec3(q.x(), q.y(),
                  axes_.z() * std::pow(std::max(0.0, 1.0 - std::pow(px + py, r_)), 1.0 / p1_)));
    for (const Vec3& s : octant_samples_) consider(s);
    const bool ok = newtonFoot(q, best, false, &y, &lambda);
    if (ok && lambda <= 0.0) return y.cwiseProduct(sign);
  }
  // Not converged (sharp creases, e near 2, or near-singular Lagrange systems): the robust search,
  // keeping the nearer of the two surface points.
  const Vec3 robust = footBySearch(q);
  if (!(y.allFinite()) || (q - robust).norm() < (q - y).norm() || std::abs(gauge(y) - 1.0) > 1e-9) {
    return robust.cwiseProduct(sign);
  }
  return y.cwiseProduct(sign);
}

double ImplicitSuperquadric::localSignedDistance(const Vec3& q) const {
  const double g = gauge(q);
  if (g == 1.0) return 0.0;
  const double d = (q - foot(q)).norm();
  return g < 1.0 ? -d : d;
}

Vec3 ImplicitSuperquadric::localGradient(const Vec3& q) const {
  const Vec3 y = foot(q);
  const Vec3 v = q - y;
  const double n = v.norm();
  if (n <= 1e-9 * scale()) return unitOr(gaugeGradient(y), Vec3::UnitZ());
  return (gauge(q) < 1.0 ? -1.0 : 1.0) * v / n;
}

void ImplicitSuperquadric::localClosestPoint(const Vec3& q, Vec3* closest, Vec3* normal) const {
  *closest = foot(q);
  *normal = unitOr(gaugeGradient(*closest), Vec3::UnitZ());
}

bool ImplicitSuperquadric::inside(const Vec3& p) const { return gauge(toLocal(p)) < 1.0; }

Aabb ImplicitSuperquadric::localBounds() const { return symmetricBox(axes_); }

double ImplicitSuperquadric::localVolume() const {
  return 2.0 * axes_.prod() * e1_ * e2_ * std::beta(0.5 * e1_ + 1.0, e1_) *
         std::beta(0.5 * e2_, 0.5 * e2_);
}

// ------------------------------------------------------------------------------------------------
// CSG

ImplicitCsg::ImplicitCsg(Op op, std::vector<ImplicitShapePtr> children, const Isometry3& pose)
    : ImplicitShape(pose), op_(op), children_(std::move(children)) {
  if (children_.size() < 2) {
    throw InvalidArgument(typeName() + ": needs at least 2 shapes, got " +
                          std::to_string(children_.size()));
  }
  for (std::size_t i = 0; i < children_.size(); ++i) {
    if (!children_[i])
      throw InvalidArgument(typeName() + ": shape " + std::to_string(i) + " is null");
  }
  if (localBounds().empty()) {
    throw InvalidArgument(typeName() + ": the shapes do not overlap (empty intersection)");
  }
}

std::string ImplicitCsg::typeName() const {
  switch (op_) {
    case Op::kUnion:
      return "union";
    case Op::kIntersection:
      return "intersection";
    case Op::kDifference:
      return "difference";
  }
  return "union";
}

ImplicitShapePtr ImplicitCsg::withPose(const Isometry3& pose) const {
  return std::make_shared<ImplicitCsg>(op_, children_, pose);
}

double ImplicitCsg::evaluate(const Vec3& q, std::size_t* active, bool* negated) const {
  double d = children_[0]->signedDistance(q);
  *active = 0;
  *negated = false;
  for (std::size_t i = 1; i < children_.size(); ++i) {
    const double di = children_[i]->signedDistance(q);
    switch (op_) {
      case Op::kUnion:
        if (di < d) {
          d = di;
          *active = i;
        }
        break;
      case Op::kIntersection:
        if (di > d) {
          d = di;
          *active = i;
        }
        break;
      case Op::kDifference:
        if (-di > d) {
          d = -di;
          *active = i;
          *negated = true;
        }
        break;
    }
  }
  return d;
}

double ImplicitCsg::localSignedDistance(const Vec3& q) const {
  std::size_t a;
  bool neg;
  return evaluate(q, &a, &neg);
}

Vec3 ImplicitCsg::localGradient(const Vec3& q) const {
  std::size_t a;
  bool neg;
  evaluate(q, &a, &neg);
  const Vec3 g = children_[a]->gradient(q);
  return neg ? Vec3(-g) : g;
}

bool ImplicitCsg::complemented(std::size_t i) const {
  return op_ == Op::kUnion || (op_ == Op::kDifference && i > 0);
}

bool ImplicitCsg::onOtherTerms(const Vec3& y, std::size_t i, double tol) const {
  for (std::size_t j = 0; j < children_.size(); ++j) {
    if (j == i) continue;
    const double d = children_[j]->signedDistance(y);
    if ((complemented(j) ? -d : d) > tol) return false;
  }
  return true;
}

bool ImplicitCsg::directFoot(const Vec3& q, bool direct, std::vector<Vec3>* cp,
                             std::vector<Vec3>* nrmp, std::size_t* pick_out) const {
  // View every node as an intersection of terms: intersection: the children; difference: the
  // first child and the complements of the others; union: the complement of the intersection of
  // the children's complements (the same surface, the roles of inside and outside swapped).
  // With c_i the nearest point of term i's surface (the child's closestPoint) and "q outside term
  // i" from the child's exact sign:
  //  (a) q inside every term: the nearest surface is that of the term with the smallest
  //      |q - c_i| (every point closer than that is inside all terms), so c_i is the foot point;
  //  (b) q outside term i and c_i on this node's surface: the node lies inside term i, so no
  //      point of it is closer than |q - c_i|; c_i is the foot point.
  // Both are exact when the children's closest points are. Otherwise (the foot point lies on
  // another part of a surface or on a crease): no direct foot point (*pick_out = n).
  const std::size_t n = children_.size();
  const double tol = 1e-10 * scale();
  std::vector<Vec3>& c = *cp;
  std::vector<Vec3>& nrm = *nrmp;
  c.assign(n, Vec3::Zero());
  nrm.assign(n, Vec3::Zero());
  std::vector<double> dist(n);
  std::vector<bool> out(n);
  *pick_out = n;
  for (std::size_t i = 0; i < n; ++i) {
    if (direct) {
      if (!children_[i]->closestPointDirect(q, &c[i], &nrm[i])) return false;
    } else {
      children_[i]->closestPoint(q, &c[i], &nrm[i]);
    }
    if (op_ == Op::kDifference && i > 0) nrm[i] = -nrm[i];
    dist[i] = (q - c[i]).norm();
    out[i] = children_[i]->inside(q) == complemented(i);
  }
  bool any_out = false;
  std::size_t pick = n;
  for (std::size_t i = 0; i < n; ++i) {
    if (!out[i]) continue;
    any_out = true;
    if ((pick == n || dist[i] > dist[pick]) && onOtherTerms(c[i], i, tol)) pick = i;
  }
  if (!any_out) {
    for (std::size_t i = 0; i < n; ++i) {
      if (pick == n || dist[i] < dist[pick]) pick = i;
    }
  }
  *pick_out = pick;
  return true;
}

bool ImplicitCsg::localClosestPointDirect(const Vec3& q, Vec3* closest, Vec3* normal) const {
  std::vector<Vec3> c, nrm;
  std::size_t pick = children_.size();
  if (!directFoot(q, true, &c, &nrm, &pick) || pick >= children_.size()) return false;
  *closest = c[pick];
  *normal = nrm[pick];
  return true;
}

void ImplicitCsg::localClosestPoint(const Vec3& q, Vec3* closest, Vec3* normal) const {
  // The direct cases (a) and (b) of directFoot(); otherwise (the foot point lies on another part
  // of a surface or on a crease): the nearest of the candidates below.
  const std::size_t n = children_.size();
  const double tol = 1e-10 * scale();
  std::vector<Vec3> c, nrm;
  std::size_t pick = n;
  directFoot(q, false, &c, &nrm, &pick);
  if (pick < n) {
    *closest = c[pick];
    *normal = nrm[pick];
    return;
  }
  // Otherwise the foot point lies on another part of a child's surface or on a crease (where two
  // children's surfaces meet), and local searches have several basins. Starts: the children's
  // closest points, each moved onto the other children's surfaces, and the 2 nearest of the
  // node's cached surface samples (vertices of a polygonisation at kSampleCells = 16 cells along
  // the largest extent). From them: crease searches (Gauss-Newton onto both zero sets, minimum-norm
  // correction with halving, alternated with a step along the crease tangent g_i x g_j towards q)
  // for the pairs of children whose surfaces pass near the start, and (from the nearest sample) the
  // level-set foot point; the nearest surface point found.
  Vec3 best = Vec3::Zero();
  double best_d = 1e300;
  auto consider = [&](const Vec3& y) {
    if (std::abs(localSignedDistance(y)) > 1e3 * tol) return;
    const double d = (q - y).norm();
    if (d < best_d) {
      best = y;
      best_d = d;
    }
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (onOtherTerms(c[i], i, tol)) consider(c[i]);
  }
  auto crease = [&](std::size_t i, std::size_t j, Vec3 y) {
    for (int it = 0; it < 40; ++it) {
      double di = children_[i]->signedDistance(y), dj = children_[j]->signedDistance(y);
      for (int k = 0; k < 12; ++k) {
        const double res = std::max(std::abs(di), std::abs(dj));
        if (res <= tol) break;
        Eigen::Matrix<double, 2, 3> J;
        J.row(0) = children_[i]->gradient(y).transpose();
        J.row(1) = children_[j]->gradient(y).transpose();
        const Eigen::Matrix2d JJt = J * J.transpose();
        if (std::abs(JJt.determinant()) < 1e-12) return;  // tangent surfaces: no crease here
        // Damped: a full step can jump to another face of a child, and so to a farther crease.
        const Vec3 step = J.transpose() * JJt.inverse() * Eigen::Vector2d(di, dj);
        double t = 1.0;
        for (int ls = 0; ls < 10; ++ls, t *= 0.5) {
          const Vec3 z = y - t * step;
          const double zi = children_[i]->signedDistance(z), zj = children_[j]->signedDistance(z);
          if (std::max(std::abs(zi), std::abs(zj)) < res || ls == 9) {
            y = z;
            di = zi;
            dj = zj;
            break;
          }
        }
      }
      const Vec3 t = children_[i]->gradient(y).cross(children_[j]->gradient(y));
      if (!(t.squaredNorm() > 1e-12)) return;
      const Vec3 step = t * (t.dot(q - y) / t.squaredNorm());
      consider(y);
      if (step.norm() <= tol) return;
      y += step;
    }
  };
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      if (j > i) crease(i, j, c[i]);
      Vec3 moved, unused;
      children_[j]->closestPoint(c[i], &moved, &unused);
      crease(std::min(i, j), std::max(i, j), moved);
    }
  }
  const std::vector<Vec3>& samples = surfaceSamples();
  const double near = 4.0 * scale() / kSampleCells;
  std::size_t k1 = samples.size(), k2 = samples.size();  // the two nearest samples
  nearestSamples(q, &k1, &k2);
  for (std::size_t k : {k1, k2}) {
    if (k >= samples.size()) continue;
    const Vec3& s = samples[k];
    if (k == k1) consider(footPointByProjection(q, s));
    for (std::size_t i = 0; i < n; ++i) {
      if (std::abs(children_[i]->signedDistance(s)) > near) continue;
      for (std::size_t j = i + 1; j < n; ++j) {
        if (std::abs(children_[j]->signedDistance(s)) <= near) crease(i, j, s);
      }
    }
  }
  if (best_d == 1e300) best = footPointByProjection(q, q);
  *closest = best;
  *normal = unitOr(localGradient(best), Vec3::UnitZ());
}

const std::vector<Vec3>& ImplicitCsg::surfaceSamples() const {
  std::call_once(samples_once_, [this]() {
    const double h = scale() / kSampleCells;
    std::vector<Vec3> v =
        polygoniseBoundary([this](const Vec3& y) { return localSignedDistance(y); }, localBounds(),
                           h, typeName())
            .vertices;
    Aabb b;
    for (const Vec3& p : v) b.extend(p);
    if (v.empty()) b.extend(Vec3::Zero());
    // Bucketed by a uniform grid of cell 2 h (counting sort by cell index).
    grid_cell_ = 2.0 * h;
    grid_lo_ = b.min;
    for (int a = 0; a < 3; ++a) {
      grid_n_[a] = std::max(1, static_cast<int>(std::ceil((b.max[a] - b.min[a]) / grid_cell_)));
    }
    const std::size_t cells = static_cast<std::size_t>(grid_n_[0]) * grid_n_[1] * grid_n_[2];
    grid_start_.assign(cells + 1, 0);
    std::vector<std::size_t> cell_of(v.size());
    for (std::size_t k = 0; k < v.size(); ++k) {
      cell_of[k] = gridIndex(gridCell(v[k]));
      ++grid_start_[cell_of[k] + 1];
    }
    for (std::size_t c = 0; c < cells; ++c) grid_start_[c + 1] += grid_start_[c];
    surface_samples_.resize(v.size());
    std::vector<std::size_t> fill(grid_start_.begin(), grid_start_.end() - 1);
    for (std::size_t k = 0; k < v.size(); ++k) surface_samples_[fill[cell_of[k]]++] = v[k];
  });
  return surface_samples_;
}

Eigen::Vector3i ImplicitCsg::gridCell(const Vec3& q) const {
  Eigen::Vector3i c;
  for (int a = 0; a < 3; ++a) {
    const double t = std::floor((q[a] - grid_lo_[a]) / grid_cell_);
    c[a] = static_cast<int>(std::min(std::max(t, 0.0), grid_n_[a] - 1.0));
  }
  return c;
}

std::size_t ImplicitCsg::gridIndex(const Eigen::Vector3i& c) const {
  return (static_cast<std::size_t>(c[2]) * grid_n_[1] + c[1]) * grid_n_[0] + c[0];
}

void ImplicitCsg::nearestSamples(const Vec3& q, std::size_t* k1, std::size_t* k2) const {
  // Rings of cells around the cell of q (clamped into the grid), until no unvisited cell can hold
  // a sample nearer than the second nearest found: an unvisited sample lies beyond a face of the
  // visited block that is not the grid's boundary, and q is on the inner side of such a face.
  const std::vector<Vec3>& samples = surfaceSamples();
  double d1 = 1e300, d2 = 1e300;
  const Eigen::Vector3i c0 = gridCell(q);
  const int max_ring = std::max(grid_n_[0], std::max(grid_n_[1], grid_n_[2]));
  for (int r = 0; r <= max_ring; ++r) {
    Eigen::Vector3i lo, hi;
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::max(0, c0[a] - r);
      hi[a] = std::min(grid_n_[a] - 1, c0[a] + r);
    }
    for (int z = lo[2]; z <= hi[2]; ++z) {
      for (int y = lo[1]; y <= hi[1]; ++y) {
        for (int x = lo[0]; x <= hi[0]; ++x) {
          const bool shell =
              std::abs(x - c0[0]) == r || std::abs(y - c0[1]) == r || std::abs(z - c0[2]) == r;
          if (!shell) continue;  // visited in an earlier ring
          const std::size_t cell = gridIndex(Eigen::Vector3i(x, y, z));
          for (std::size_t k = grid_start_[cell]; k < grid_start_[cell + 1]; ++k) {
            const double dk = (samples[k] - q).squaredNorm();
            if (dk < d2) {
              if (dk < d1) {
                *k2 = *k1;
                d2 = d1;
                *k1 = k;
                d1 = dk;
              } else {
                *k2 = k;
                d2 = dk;
              }
            }
          }
        }
      }
    }
    double bound = 1e300;
    bool all = true;
    for (int a = 0; a < 3; ++a) {
      if (lo[a] > 0) {
        all = false;
        bound = std::min(bound, q[a] - (grid_lo_[a] + lo[a] * grid_cell_));
      }
      if (hi[a] < grid_n_[a] - 1) {
        all = false;
        bound = std::min(bound, grid_lo_[a] + (hi[a] + 1) * grid_cell_ - q[a]);
      }
    }
    if (all || (d2 < 1e300 && bound >= 0.0 && bound * bound >= d2)) return;
  }
}

bool ImplicitCsg::inside(const Vec3& p) const {
  const Vec3 q = toLocal(p);
  switch (op_) {
    case Op::kUnion:
      for (const auto& c : children_)
        if (c->inside(q)) return true;
      return false;
    case Op::kIntersection:
      for (const auto& c : children_)
        if (!c->inside(q)) return false;
      return true;
    case Op::kDifference:
      if (!children_[0]->inside(q)) return false;
      for (std::size_t i = 1; i < children_.size(); ++i)
        if (children_[i]->inside(q)) return false;
      return true;
  }
  return false;
}

Aabb ImplicitCsg::localBounds() const {
  Aabb b = children_[0]->bounds();
  for (std::size_t i = 1; i < children_.size(); ++i) {
    const Aabb c = children_[i]->bounds();
    if (op_ == Op::kUnion) {
      b.extend(c);
    } else if (op_ == Op::kIntersection) {
      b.min = b.min.cwiseMax(c.min);
      b.max = b.max.cwiseMin(c.max);
    }
  }
  return b;
}

std::string ImplicitCsg::describe() const {
  std::string s = typeName() + "(";
  for (std::size_t i = 0; i < children_.size(); ++i) {
    if (i) s += " | ";
    s += children_[i]->describe();
  }
  s += ")";
  const std::string base = ImplicitShape::describe();  // type name + pose
  if (base.size() > typeName().size()) s += base.substr(typeName().size());
  return s;
}

ImplicitShapePtr makeUnion(std::vector<ImplicitShapePtr> children, const Isometry3& pose) {
  return std::make_shared<ImplicitCsg>(ImplicitCsg::Op::kUnion, std::move(children), pose);
}
ImplicitShapePtr makeIntersection(std::vector<ImplicitShapePtr> children, const Isometry3& pose) {
  return std::make_shared<ImplicitCsg>(ImplicitCsg::Op::kIntersection, std::move(children), pose);
}
ImplicitShapePtr makeDifference(ImplicitShapePtr a, ImplicitShapePtr b, const Isometry3& pose) {
  return std::make_shared<ImplicitCsg>(ImplicitCsg::Op::kDifference,
                                       std::vector<ImplicitShapePtr>{std::move(a), std::move(b)},
                                       pose);
}

}  // namespace core
}  // namespace particle_organ_model
