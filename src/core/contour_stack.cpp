#include "particle_organ_model/core/contour_stack.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "particle_organ_model/core/errors.hpp"
#include "particle_organ_model/core/implicit_shapes.hpp"
#include "particle_organ_model/core/marching_cubes.hpp"

namespace particle_organ_model {
namespace core {
namespace {

std::string num(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

std::string point3(const Vec3& p) {
  return "(" + num(p.x()) + ", " + num(p.y()) + ", " + num(p.z()) + ")";
}

double cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

double signedArea(const Polygon2& poly) {
  double a = 0.0;
  for (std::size_t i = 0, n = poly.size(); i < n; ++i) a += cross2(poly[i], poly[(i + 1) % n]);
  return 0.5 * a;
}

/// Orthonormal frame with the axis as third column; the identity for +z.
Mat3 frameFromAxis(const Vec3& axis_in) {
  const Vec3 w = axis_in.normalized();
  Mat3 f;
  if ((w - Vec3::UnitZ()).norm() < 1e-12) return Mat3::Identity();
  const Vec3 seed = std::abs(w.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 u = (seed - w * w.dot(seed)).normalized();
  f.col(0) = u;
  f.col(1) = w.cross(u);
  f.col(2) = w;
  return f;
}

/// Drop repeated consecutive points and a repeated closing point.
Polygon2 cleaned(const Polygon2& in) {
  Polygon2 out;
  for (const Vec2& p : in) {
    if (out.empty() || (p - out.back()).norm() > 0.0) out.push_back(p);
  }
  while (out.size() > 1 && (out.front() - out.back()).norm() == 0.0) out.pop_back();
  return out;
}

double pointSegmentDistance2(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0.0 ? (p - a).dot(ab) / len2 : 0.0;
  t = std::min(1.0, std::max(0.0, t));
  return (a + t * ab - p).squaredNorm();
}

double orient(const Vec2& a, const Vec2& b, const Vec2& c) { return cross2(b - a, c - a); }

bool onSegment(const Vec2& a, const Vec2& b, const Vec2& p) {
  return std::min(a.x(), b.x()) <= p.x() && p.x() <= std::max(a.x(), b.x()) &&
         std::min(a.y(), b.y()) <= p.y() && p.y() <= std::max(a.y(), b.y());
}

/// Closed segments ab and cd share a point.
bool segmentsIntersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const double o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a),
               o4 = orient(c, d, b);
  if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0))) {
    return true;
  }
  if (o1 == 0 && onSegment(a, b, c)) return true;
  if (o2 == 0 && onSegment(a, b, d)) return true;
  if (o3 == 0 && onSegment(c, d, a)) return true;
  if (o4 == 0 && onSegment(c, d, b)) return true;
  return false;
}

struct Segment {
  std::size_t poly;
  std::size_t index;
  Vec2 a, b;
  double umin, umax, vmin, vmax;
};

}  // namespace

// ------------------------------------------------------------------------------------------------

void ContourStackOptions::validate() const {
  if (!axis.allFinite() || !(axis.norm() > 0.0)) {
    throw InvalidArgument("ContourStackOptions.axis must be a finite non-zero vector");
  }
  if (!(std::isfinite(slice_tolerance) && slice_tolerance > 0.0)) {
    throw InvalidArgument("ContourStackOptions.slice_tolerance must be finite and > 0, got " +
                          num(slice_tolerance));
  }
  if (!(std::isfinite(single_slice_thickness) && single_slice_thickness >= 0.0)) {
    throw InvalidArgument("ContourStackOptions.single_slice_thickness must be finite and >= 0");
  }
  if (max_points == 0) throw InvalidArgument("ContourStackOptions.max_points must be > 0");
}

ContourStack ContourStack::fromPolygons(const std::vector<std::vector<Vec3>>& polygons,
                                        const ContourStackOptions& options) {
  options.validate();
  const Mat3 frame = frameFromAxis(options.axis);
  std::size_t total = 0;
  for (const auto& p : polygons) total += p.size();
  if (total > options.max_points) {
    throw LimitExceeded("contour stack: " + std::to_string(total) + " points exceed max_points " +
                        std::to_string(options.max_points));
  }
  struct Flat {
    double w;
    Polygon2 poly;
  };
  std::vector<Flat> flat;
  for (std::size_t i = 0; i < polygons.size(); ++i) {
    const auto& poly = polygons[i];
    if (poly.empty())
      throw InvalidArgument("contour stack: contour " + std::to_string(i) + " is empty");
    double wmin = 1e300, wmax = -1e300, wsum = 0.0;
    Polygon2 p2;
    for (std::size_t j = 0; j < poly.size(); ++j) {
      if (!poly[j].allFinite()) {
        throw InvalidArgument("contour stack: contour " + std::to_string(i) + " point " +
                              std::to_string(j) + " is not finite");
      }
      const Vec3 uvw = frame.transpose() * poly[j];
      wmin = std::min(wmin, uvw.z());
      wmax = std::max(wmax, uvw.z());
      wsum += uvw.z();
      p2.emplace_back(uvw.x(), uvw.y());
    }
    if (wmax - wmin > options.slice_tolerance) {
      throw InvalidArgument("contour stack: contour " + std::to_string(i) +
                            " is not planar perpendicular to the axis " +
                            point3(options.axis.normalized()) + ": it spans " + num(wmax - wmin) +
                            " m along it (tolerance " + num(options.slice_tolerance) + " m)");
    }
    flat.push_back({wsum / poly.size(), std::move(p2)});
  }
  std::stable_sort(flat.begin(), flat.end(),
                   [](const Flat& a, const Flat& b) { return a.w < b.w; });
  std::vector<ContourSlice> slices;
  std::size_t begin = 0;
  while (begin < flat.size()) {
    std::size_t end = begin;
    double wsum = 0.0;
    ContourSlice s;
    while (end < flat.size() && flat[end].w - flat[begin].w <= options.slice_tolerance) {
      wsum += flat[end].w;
      s.polygons.push_back(std::move(flat[end].poly));
      ++end;
    }
    s.w = wsum / static_cast<double>(end - begin);
    slices.push_back(std::move(s));
    begin = end;
  }
  return ContourStack(std::move(slices), options);
}

ContourStack::ContourStack(std::vector<ContourSlice> slices, const ContourStackOptions& options)
    : slices_(std::move(slices)), options_(options) {
  options_.validate();
  frame_ = frameFromAxis(options_.axis);
  finish();
}

void ContourStack::finish() {
  std::size_t total = 0;
  for (auto& s : slices_) {
    if (!std::isfinite(s.w)) throw InvalidArgument("contour stack: a slice position is not finite");
    for (auto& p : s.polygons) {
      for (const Vec2& q : p) {
        if (!q.allFinite()) {
          throw InvalidArgument("contour stack: slice at w = " + num(s.w) +
                                " has a non-finite point");
        }
      }
      p = cleaned(p);
      total += p.size();
    }
  }
  if (total > options_.max_points) {
    throw LimitExceeded("contour stack: " + std::to_string(total) + " points exceed max_points " +
                        std::to_string(options_.max_points));
  }
  slices_.erase(std::remove_if(slices_.begin(), slices_.end(),
                               [](const ContourSlice& s) { return s.polygons.empty(); }),
                slices_.end());
  if (slices_.empty()) throw InvalidArgument("contour stack: no contours");
  std::stable_sort(slices_.begin(), slices_.end(),
                   [](const ContourSlice& a, const ContourSlice& b) { return a.w < b.w; });
  // Merge slices closer than the tolerance.
  std::vector<ContourSlice> merged;
  for (auto& s : slices_) {
    if (!merged.empty() && s.w - merged.back().w <= options_.slice_tolerance) {
      for (auto& p : s.polygons) merged.back().polygons.push_back(std::move(p));
    } else {
      merged.push_back(std::move(s));
    }
  }
  slices_ = std::move(merged);

  for (std::size_t k = 0; k < slices_.size(); ++k) {
    const ContourSlice& s = slices_[k];
    const std::string where =
        "contour stack: slice " + std::to_string(k) + " (w = " + num(s.w) + " m)";
    std::vector<Segment> segs;
    for (std::size_t i = 0; i < s.polygons.size(); ++i) {
      const Polygon2& p = s.polygons[i];
      if (p.size() < 3) {
        throw InvalidArgument(where + ": contour " + std::to_string(i) + " has " +
                              std::to_string(p.size()) + " distinct points (at least 3 needed)");
      }
      double extent = 0.0;
      for (const Vec2& q : p) extent = std::max(extent, (q - p[0]).norm());
      if (!(std::abs(signedArea(p)) > 1e-12 * extent * extent)) {
        throw InvalidArgument(where + ": contour " + std::to_string(i) + " has zero area");
      }
      for (std::size_t j = 0; j < p.size(); ++j) {
        const Vec2 &a = p[j], &b = p[(j + 1) % p.size()];
        segs.push_back({i, j, a, b, std::min(a.x(), b.x()), std::max(a.x(), b.x()),
                        std::min(a.y(), b.y()), std::max(a.y(), b.y())});
      }
    }
    // Sweep over u: only segments whose u ranges overlap are tested.
    std::sort(segs.begin(), segs.end(),
              [](const Segment& a, const Segment& b) { return a.umin < b.umin; });
    for (std::size_t a = 0; a < segs.size(); ++a) {
      for (std::size_t b = a + 1; b < segs.size() && segs[b].umin <= segs[a].umax; ++b) {
        const Segment &s1 = segs[a], &s2 = segs[b];
        if (s2.vmin > s1.vmax || s1.vmin > s2.vmax) continue;
        if (s1.poly == s2.poly) {
          const std::size_t n = s.polygons[s1.poly].size();
          const std::size_t d = (s1.index + n - s2.index) % n;
          if (d == 1 || d == n - 1) {
            // Neighbours share a vertex; they only defect if they fold back onto each other.
            const Vec2 shared = (d == 1) ? s1.a : s1.b;
            const Vec2 o1 = (d == 1) ? s1.b : s1.a, o2 = (d == 1) ? s2.a : s2.b;
            if (orient(shared, o1, o2) != 0.0 || (o1 - shared).dot(o2 - shared) <= 0.0) continue;
          }
        }
        if (!segmentsIntersect(s1.a, s1.b, s2.a, s2.b)) continue;
        Vec2 x = s2.a;
        const double den = cross2(s1.b - s1.a, s2.b - s2.a);
        if (den != 0.0) x = s1.a + cross2(s2.a - s1.a, s2.b - s2.a) / den * (s1.b - s1.a);
        throw MeshDefect(
            where + ": contour " + std::to_string(s1.poly) + " segment " +
            std::to_string(s1.index) +
            (s1.poly == s2.poly ? " crosses itself at segment "
                                : " crosses contour " + std::to_string(s2.poly) + " segment ") +
            std::to_string(s2.index) + " near " + point3(frame_ * Vec3(x.x(), x.y(), s.w)) + " m");
      }
    }
  }

  const std::size_t n = slices_.size();
  if (n == 1) {
    if (!(options_.single_slice_thickness > 0.0)) {
      throw InvalidArgument(
          "contour stack: a single slice has no thickness; set "
          "ContourStackOptions.single_slice_thickness");
    }
    cap_lo_ = slices_[0].w - 0.5 * options_.single_slice_thickness;
    cap_hi_ = slices_[0].w + 0.5 * options_.single_slice_thickness;
  } else if (options_.caps == CapMode::kHalfSpacing) {
    cap_lo_ = slices_[0].w - 0.5 * (slices_[1].w - slices_[0].w);
    cap_hi_ = slices_[n - 1].w + 0.5 * (slices_[n - 1].w - slices_[n - 2].w);
  } else {
    cap_lo_ = slices_[0].w;
    cap_hi_ = slices_[n - 1].w;
  }
}

double ContourStack::sliceSpacing() const {
  if (slices_.size() < 2) return options_.single_slice_thickness;
  std::vector<double> d;
  for (std::size_t k = 1; k < slices_.size(); ++k) d.push_back(slices_[k].w - slices_[k - 1].w);
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

std::size_t ContourStack::totalPoints() const {
  std::size_t n = 0;
  for (const auto& s : slices_) {
    for (const auto& p : s.polygons) n += p.size();
  }
  return n;
}

std::size_t ContourStack::totalPolygons() const {
  std::size_t n = 0;
  for (const auto& s : slices_) n += s.polygons.size();
  return n;
}

double ContourStack::sliceSignedDistance(std::size_t k, const Vec2& uv) const {
  const ContourSlice& s = slices_.at(k);
  double d2 = 1e300;
  int crossings = 0, winding = 0;
  for (const Polygon2& p : s.polygons) {
    const std::size_t n = p.size();
    for (std::size_t i = 0; i < n; ++i) {
      const Vec2& a = p[i];
      const Vec2& b = p[(i + 1) % n];
      d2 = std::min(d2, pointSegmentDistance2(uv, a, b));
      if ((a.y() > uv.y()) != (b.y() > uv.y())) {
        const double x = a.x() + (uv.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
        if (uv.x() < x) {
          crossings ^= 1;
          winding += b.y() > a.y() ? 1 : -1;
        }
      }
    }
  }
  const bool in = options_.hole_rule == HoleRule::kEvenOdd ? crossings != 0 : winding != 0;
  const double d = std::sqrt(d2);
  return in ? -d : d;
}

bool ContourStack::sliceInside(std::size_t k, const Vec2& uv) const {
  return sliceSignedDistance(k, uv) < 0.0;
}

double ContourStack::sliceArea(std::size_t k) const {
  const ContourSlice& s = slices_.at(k);
  double area = 0.0;
  for (std::size_t i = 0; i < s.polygons.size(); ++i) {
    const double a = signedArea(s.polygons[i]);
    if (options_.hole_rule == HoleRule::kNonzeroWinding) {
      area += a;
      continue;
    }
    // Even-odd: the sign alternates with the nesting depth (contours do not cross).
    int depth = 0;
    const Vec2& probe = s.polygons[i][0];
    for (std::size_t j = 0; j < s.polygons.size(); ++j) {
      if (j == i) continue;
      const Polygon2& p = s.polygons[j];
      bool in = false;
      for (std::size_t m = 0, n = p.size(); m < n; ++m) {
        const Vec2 &a2 = p[m], &b2 = p[(m + 1) % n];
        if ((a2.y() > probe.y()) != (b2.y() > probe.y()) &&
            probe.x() < a2.x() + (probe.y() - a2.y()) * (b2.x() - a2.x()) / (b2.y() - a2.y())) {
          in = !in;
        }
      }
      depth += in;
    }
    area += (depth % 2 == 0 ? 1.0 : -1.0) * std::abs(a);
  }
  return area;
}

double ContourStack::planimetricVolume() const {
  double v = 0.0;
  const std::size_t n = slices_.size();
  for (std::size_t k = 0; k < n; ++k) {
    const double lo = k == 0 ? cap_lo_ : 0.5 * (slices_[k - 1].w + slices_[k].w);
    const double hi = k + 1 == n ? cap_hi_ : 0.5 * (slices_[k].w + slices_[k + 1].w);
    v += sliceArea(k) * (hi - lo);
  }
  return v;
}

Aabb ContourStack::stackBounds() const {
  Aabb b;
  for (const auto& s : slices_) {
    for (const auto& p : s.polygons) {
      for (const Vec2& q : p) b.extend(Vec3(q.x(), q.y(), s.w));
    }
  }
  b.min.z() = std::min(b.min.z(), cap_lo_);
  b.max.z() = std::max(b.max.z(), cap_hi_);
  return b;
}

std::vector<std::vector<Vec3>> ContourStack::polygons3d() const {
  std::vector<std::vector<Vec3>> out;
  for (const auto& s : slices_) {
    for (const auto& p : s.polygons) {
      std::vector<Vec3> q;
      for (const Vec2& x : p) q.push_back(frame_ * Vec3(x.x(), x.y(), s.w));
      out.push_back(std::move(q));
    }
  }
  return out;
}

// ------------------------------------------------------------------------------------------------

void ContourBoundaryOptions::validate() const {
  if (cache_cells < 0 || cache_cells > 4096) {
    throw InvalidArgument("ContourBoundaryOptions.cache_cells must be in [0, 4096], got " +
                          std::to_string(cache_cells));
  }
  if (volume_cells < 8 || volume_cells > 1024) {
    throw InvalidArgument("ContourBoundaryOptions.volume_cells must be in [8, 1024], got " +
                          std::to_string(volume_cells));
  }
}

ContourBoundary::ContourBoundary(ContourStack stack, const ContourBoundaryOptions& options)
    : stack_(std::move(stack)), options_(options) {
  options_.validate();
  const Aabb sb = stack_.stackBounds();
  scale_ = std::max(sb.size().maxCoeff(), 1e-9);
  if (options_.cache_cells > 0) {
    const double extent = std::max(sb.size().x(), sb.size().y());
    grid_cell_ = extent / options_.cache_cells;
    const double pad = 0.15 * extent + 2.0 * grid_cell_;
    grid_origin_ = Vec2(sb.min.x() - pad, sb.min.y() - pad);
    grid_nx_ = static_cast<int>(std::ceil((sb.size().x() + 2 * pad) / grid_cell_)) + 1;
    grid_ny_ = static_cast<int>(std::ceil((sb.size().y() + 2 * pad) / grid_cell_)) + 1;
    cache_.resize(stack_.slices().size());
    for (std::size_t k = 0; k < cache_.size(); ++k) {
      auto& v = cache_[k].values;
      v.resize(static_cast<std::size_t>(grid_nx_) * grid_ny_);
      for (int j = 0; j < grid_ny_; ++j) {
        for (int i = 0; i < grid_nx_; ++i) {
          v[static_cast<std::size_t>(j) * grid_nx_ + i] =
              stack_.sliceSignedDistance(k, grid_origin_ + grid_cell_ * Vec2(i, j));
        }
      }
    }
  }
}

double ContourBoundary::sliceDistance(std::size_t k, const Vec2& uv) const {
  if (!cache_.empty()) {
    const Vec2 g = (uv - grid_origin_) / grid_cell_;
    const int i = static_cast<int>(std::floor(g.x())), j = static_cast<int>(std::floor(g.y()));
    if (i >= 0 && j >= 0 && i + 1 < grid_nx_ && j + 1 < grid_ny_) {
      const double fx = g.x() - i, fy = g.y() - j;
      const auto& v = cache_[k].values;
      const std::size_t o = static_cast<std::size_t>(j) * grid_nx_ + i;
      const double val = (1 - fy) * ((1 - fx) * v[o] + fx * v[o + 1]) +
                         fy * ((1 - fx) * v[o + grid_nx_] + fx * v[o + grid_nx_ + 1]);
      // The distance is 1-Lipschitz, so the bilinear value is within sqrt(2) cells of it: far from
      // the contours it has the right sign and a bounded error.
      if (std::abs(val) > 1.5 * grid_cell_) return val;
    }
  }
  return stack_.sliceSignedDistance(k, uv);
}

void ContourBoundary::evaluate(const Vec3& p, double* d, double* slope, double* w) const {
  const Vec3 uvw = stack_.toStack(p);
  const Vec2 uv(uvw.x(), uvw.y());
  const auto& s = stack_.slices();
  const std::size_t n = s.size();
  *w = uvw.z();
  if (n == 1) {
    *d = sliceDistance(0, uv);
    *slope = 0.0;
    return;
  }
  // Slab k (clamped: beyond the end slices the end cross-section is extruded).
  std::size_t k = 0;
  double t = 0.0;
  if (*w >= s.back().w) {
    k = n - 2;
    t = 1.0;
  } else if (*w > s.front().w) {
    const auto it = std::upper_bound(s.begin(), s.end(), *w,
                                     [](double x, const ContourSlice& sl) { return x < sl.w; });
    k = static_cast<std::size_t>(it - s.begin()) - 1;
    t = (*w - s[k].w) / (s[k + 1].w - s[k].w);
  }
  double d0 = sliceDistance(k, uv), d1 = sliceDistance(k + 1, uv);
  // Values of opposite signs decide where the surface crosses the slab: use exact ones, so that
  // the inside test and the zero set do not depend on the cache. (Values of one sign give an
  // interpolation of that sign either way.)
  if (!cache_.empty() && (d0 < 0) != (d1 < 0)) {
    d0 = stack_.sliceSignedDistance(k, uv);
    d1 = stack_.sliceSignedDistance(k + 1, uv);
  }
  *d = (1 - t) * d0 + t * d1;
  // Axial slope for the normalisation, continuous in w: central differences at the slices
  // (one-sided at the ends), interpolated linearly across the slab, constant beyond the ends.
  auto sliceSlope = [&](std::size_t j) {
    const std::size_t lo = j == 0 ? 0 : j - 1, hi = j + 1 == n ? n - 1 : j + 1;
    auto value = [&](std::size_t m) {
      if (m == k) return d0;
      if (m == k + 1) return d1;
      return sliceDistance(m, uv);
    };
    return (value(hi) - value(lo)) / (s[hi].w - s[lo].w);
  };
  *slope = (1 - t) * sliceSlope(k) + t * sliceSlope(k + 1);
}

double ContourBoundary::interpolatedDistance(const Vec3& p) const {
  double d, slope, w;
  evaluate(p, &d, &slope, &w);
  return d;
}

double ContourBoundary::signedDistance(const Vec3& p) const {
  double d, slope, w;
  evaluate(p, &d, &slope, &w);
  const double dn = d / std::sqrt(1.0 + slope * slope);
  const double a = std::max(stack_.capBelow() - w, w - stack_.capAbove());
  return std::min(std::max(dn, a), 0.0) + std::hypot(std::max(dn, 0.0), std::max(a, 0.0));
}

bool ContourBoundary::inside(const Vec3& p) const { return signedDistance(p) < 0.0; }

Vec3 ContourBoundary::gradient(const Vec3& p) const {
  const double h = 1e-6 * scale_;
  Vec3 g;
  for (int a = 0; a < 3; ++a) {
    Vec3 e = Vec3::Zero();
    e[a] = h;
    g[a] = (signedDistance(p + e) - signedDistance(p - e)) / (2 * h);
  }
  return g;
}

void ContourBoundary::closestPoint(const Vec3& p, Vec3* closest, Vec3* outward_normal) const {
  const Vec3 c = levelSetFootPoint([this](const Vec3& y) { return signedDistance(y); },
                                   [this](const Vec3& y) { return gradient(y); }, p, p, scale_);
  if (closest) *closest = c;
  if (outward_normal) {
    const Vec3 g = gradient(c);
    *outward_normal = g.norm() > 0.0 ? Vec3(g.normalized()) : Vec3(stack_.frame().col(2));
  }
}

Aabb ContourBoundary::bounds() const {
  const Aabb sb = stack_.stackBounds();
  Aabb out;
  for (int c = 0; c < 8; ++c) {
    out.extend(
        stack_.toPatient(Vec3((c & 1) ? sb.max.x() : sb.min.x(), (c & 2) ? sb.max.y() : sb.min.y(),
                              (c & 4) ? sb.max.z() : sb.min.z())));
  }
  return out;
}

TriangleMesh ContourBoundary::toMesh(double resolution) const {
  if (!(std::isfinite(resolution) && resolution > 0.0)) {
    throw InvalidArgument("contour stack: toMesh resolution must be finite and > 0, got " +
                          num(resolution));
  }
  Aabb box = bounds();
  const Vec3 shift = Vec3::Constant(0.1372 * resolution);
  box.min += shift - Vec3::Constant(2.0 * resolution);
  box.max += shift + Vec3::Constant(2.0 * resolution);
  return polygonise([this](const Vec3& p) { return signedDistance(p); }, 0.0, box, resolution);
}

void ContourBoundary::estimate() const {
  std::call_once(estimate_once_, [this]() {
    const TriangleMesh m = toMesh(scale_ / options_.volume_cells);
    volume_ = polygonisedVolume(m);
    area_ = polygonisedArea(m);
  });
}

double ContourBoundary::volume() const {
  estimate();
  return volume_;
}

double ContourBoundary::area() const {
  estimate();
  return area_;
}

std::string ContourBoundary::describe() const {
  std::ostringstream os;
  os << "contour stack";
  if (!options_.name.empty()) os << " '" << options_.name << "'";
  os << " (" << stack_.slices().size() << " slices, " << stack_.totalPolygons() << " contours, "
     << stack_.totalPoints() << " points, spacing " << num(stack_.sliceSpacing()) << " m)";
  return os.str();
}

}  // namespace core
}  // namespace particle_organ_model
