#include "particle_organ_model/core/shapes/contour_stack.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <sstream>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/geometry/marching_cubes.hpp"
#include "particle_organ_model/core/shapes/implicit_shapes.hpp"

namespace particle_organ_model {
namespace core {
namespace {

std::string point3(const Vec3& p) {
  return "(" + formatNumber(p.x()) + ", " + formatNumber(p.y()) + ", " + formatNumber(p.z()) + ")";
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

/// `count` points of p from index `from` on, cyclically.
Polygon2 cyclicRange(const Polygon2& p, std::size_t from, std::size_t count) {
  Polygon2 out;
  out.reserve(count);
  for (std::size_t k = 0; k < count; ++k) out.push_back(p[(from + k) % p.size()]);
  return out;
}

/// Removes zero-width cuts from the polygons of one slice: two segments traversed in opposite
/// directions whose ends are within `tol` cancel. In one contour (a keyhole cut, a spike) the
/// contour splits into the two loops on either side of the cut; in two contours (a shared edge)
/// they merge into one loop. With `even_odd`, two segments of different contours traversed in
/// the same direction also cancel after reversing one contour (orientation does not matter for
/// that rule). Repeated until no pair is left; loops that a split leaves with fewer than three
/// points (the remnants of a cut drawn with several points) are dropped.
void removeCuts(std::vector<Polygon2>* polys, double tol, bool even_odd) {
  if (!(tol > 0.0)) return;
  struct Seg {
    std::size_t poly, index;
    Vec2 mid;
  };
  std::vector<Seg> segs;
  for (;;) {
    segs.clear();
    for (std::size_t c = 0; c < polys->size(); ++c) {
      const Polygon2& p = (*polys)[c];
      const std::size_t n = p.size();
      if (n < 3) continue;
      for (std::size_t j = 0; j < n; ++j) {
        const Vec2 &a = p[j], &b = p[(j + 1) % n];
        if ((b - a).norm() > tol) segs.push_back({c, j, 0.5 * (a + b)});
      }
    }
    std::sort(segs.begin(), segs.end(),
              [](const Seg& x, const Seg& y) { return x.mid.x() < y.mid.x(); });
    bool found = false, same_direction = false;
    std::size_t pa = 0, ia = 0, pb = 0, ib = 0;
    for (std::size_t s = 0; s < segs.size() && !found; ++s) {
      for (std::size_t t = s + 1; t < segs.size() && segs[t].mid.x() - segs[s].mid.x() <= tol;
           ++t) {
        if (std::abs(segs[t].mid.y() - segs[s].mid.y()) > tol) continue;
        const Polygon2 &p = (*polys)[segs[s].poly], &q = (*polys)[segs[t].poly];
        const Vec2 &a1 = p[segs[s].index], &b1 = p[(segs[s].index + 1) % p.size()];
        const Vec2 &a2 = q[segs[t].index], &b2 = q[(segs[t].index + 1) % q.size()];
        const bool opposite = (a1 - b2).norm() <= tol && (b1 - a2).norm() <= tol;
        const bool same = even_odd && segs[s].poly != segs[t].poly && (a1 - a2).norm() <= tol &&
                          (b1 - b2).norm() <= tol;
        if (!opposite && !same) continue;
        found = true;
        same_direction = !opposite;
        pa = segs[s].poly;
        ia = segs[s].index;
        pb = segs[t].poly;
        ib = segs[t].index;
        break;
      }
    }
    if (!found) return;
    if (pa == pb) {
      // Segments i < j of P: the loop between them P[i+1 .. j-1] and the rest P[j+1 .. i-1]
      // (P[j] ~ P[i+1] and P[j+1] ~ P[i] are the cut's other ends).
      const Polygon2 p = (*polys)[pa];
      const std::size_t n = p.size(), i = std::min(ia, ib), j = std::max(ia, ib);
      Polygon2 inner = cleaned(cyclicRange(p, i + 1, j - 1 - i));
      Polygon2 outer = cleaned(cyclicRange(p, j + 1, n - j - 1 + i));
      polys->erase(polys->begin() + static_cast<std::ptrdiff_t>(pa));
      if (outer.size() >= 3) polys->push_back(std::move(outer));
      if (inner.size() >= 3) polys->push_back(std::move(inner));
    } else {
      // A[ia] -> A[ia+1] against B[ib] -> B[ib+1] (B[ib] ~ A[ia+1], B[ib+1] ~ A[ia]): all of A
      // from A[ia+1] round to A[ia], then B from B[ib+2] round to B[ib-1].
      const Polygon2& a = (*polys)[pa];
      Polygon2 b = (*polys)[pb];
      const std::size_t nb = b.size();
      if (same_direction) {
        std::reverse(b.begin(), b.end());
        ib = (2 * nb - 2 - ib) % nb;  // the segment B'[nb-2-ib] -> B'[nb-1-ib]
      }
      Polygon2 merged = cyclicRange(a, ia + 1, a.size());
      const Polygon2 rest = cyclicRange(b, ib + 2, nb - 2);
      merged.insert(merged.end(), rest.begin(), rest.end());
      merged = cleaned(merged);
      const std::size_t lo = std::min(pa, pb), hi = std::max(pa, pb);
      polys->erase(polys->begin() + static_cast<std::ptrdiff_t>(hi));
      polys->erase(polys->begin() + static_cast<std::ptrdiff_t>(lo));
      if (merged.size() >= 3) polys->push_back(std::move(merged));
    }
  }
}

/// The two neighbours of point v on the contour through segment s (v a vertex of s or inside it).
void passAt(const std::vector<Polygon2>& polys, const Segment& s, const Vec2& v, Vec2* in,
            Vec2* out) {
  const Polygon2& p = polys[s.poly];
  const std::size_t n = p.size(), i = s.index;
  *in = s.a;
  *out = s.b;
  if (v == s.a) *in = p[(i + n - 1) % n];
  if (v == s.b) *out = p[(i + 2) % n];
}

/// Segments s1, s2 (known to share a point) only touch: they meet at one point, a vertex of one
/// of them, and the two contour passes through that point do not cross (the rays of the second
/// pass lie in the same sector of the first). Overlapping or crossing segments are not a touch.
bool isTouch(const std::vector<Polygon2>& polys, const Segment& s1, const Segment& s2) {
  const double o1 = orient(s1.a, s1.b, s2.a), o2 = orient(s1.a, s1.b, s2.b);
  const double o3 = orient(s2.a, s2.b, s1.a), o4 = orient(s2.a, s2.b, s1.b);
  Vec2 v;
  if (o1 == 0.0 && o2 == 0.0) {
    if (s1.a == s2.a || s1.a == s2.b) {
      v = s1.a;
    } else if (s1.b == s2.a || s1.b == s2.b) {
      v = s1.b;
    } else {
      return false;
    }
    const Vec2 e1 = (v == s1.a ? s1.b : s1.a) - v, e2 = (v == s2.a ? s2.b : s2.a) - v;
    if (e1.dot(e2) > 0.0) return false;  // they overlap beyond the shared end
  } else if (o1 == 0.0 && onSegment(s1.a, s1.b, s2.a)) {
    v = s2.a;
  } else if (o2 == 0.0 && onSegment(s1.a, s1.b, s2.b)) {
    v = s2.b;
  } else if (o3 == 0.0 && onSegment(s2.a, s2.b, s1.a)) {
    v = s1.a;
  } else if (o4 == 0.0 && onSegment(s2.a, s2.b, s1.b)) {
    v = s1.b;
  } else {
    return false;  // a proper crossing
  }
  Vec2 in1, out1, in2, out2;
  passAt(polys, s1, v, &in1, &out1);
  passAt(polys, s2, v, &in2, &out2);
  const Vec2 r0 = in1 - v;
  constexpr double kTwoPi = 6.283185307179586;
  auto angle = [&](const Vec2& x) {  // counter-clockwise from r0, in [0, 2 pi)
    const double t = std::atan2(cross2(r0, x - v), r0.dot(x - v));
    return t < 0.0 ? t + kTwoPi : t;
  };
  const double b = angle(out1), a2 = angle(in2), b2 = angle(out2);
  constexpr double kEps = 1e-12;
  auto onRay = [&](double t) { return t < kEps || t > kTwoPi - kEps || std::abs(t - b) < kEps; };
  if (onRay(a2) || onRay(b2)) return false;  // a segment along another: an overlap
  return (a2 < b) == (b2 < b);
}

}  // namespace

// ------------------------------------------------------------------------------------------------

void ContourStackOptions::validate() const {
  if (!axis.allFinite() || !(axis.norm() > 0.0)) {
    throw InvalidArgument("ContourStackOptions.axis must be a finite non-zero vector");
  }
  if (!(std::isfinite(slice_tolerance) && slice_tolerance > 0.0)) {
    throw InvalidArgument("ContourStackOptions.slice_tolerance must be finite and > 0, got " +
                          formatNumber(slice_tolerance));
  }
  if (!(std::isfinite(single_slice_thickness) && single_slice_thickness >= 0.0)) {
    throw InvalidArgument("ContourStackOptions.single_slice_thickness must be finite and >= 0");
  }
  if (!(std::isfinite(cut_tolerance) && cut_tolerance >= 0.0)) {
    throw InvalidArgument("ContourStackOptions.cut_tolerance must be finite and >= 0, got " +
                          formatNumber(cut_tolerance));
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
                            point3(options.axis.normalized()) + ": it spans " +
                            formatNumber(wmax - wmin) + " m along it (tolerance " +
                            formatNumber(options.slice_tolerance) + " m)");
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
          throw InvalidArgument("contour stack: slice at w = " + formatNumber(s.w) +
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
    removeCuts(&slices_[k].polygons, options_.cut_tolerance,
               options_.hole_rule == HoleRule::kEvenOdd);
    if (slices_[k].polygons.empty()) {
      throw InvalidArgument("contour stack: slice " + std::to_string(k) +
                            " (w = " + formatNumber(slices_[k].w) +
                            " m): its contours are zero-width cuts only (no area)");
    }
  }

  for (std::size_t k = 0; k < slices_.size(); ++k) {
    const ContourSlice& s = slices_[k];
    const std::string where =
        "contour stack: slice " + std::to_string(k) + " (w = " + formatNumber(s.w) + " m)";
    std::vector<Segment> segs;
    for (std::size_t i = 0; i < s.polygons.size(); ++i) {
      const Polygon2& p = s.polygons[i];
      if (p.size() < 3) {
        throw InvalidArgument(where + ": contour " + std::to_string(i) + " has " +
                              std::to_string(p.size()) + " distinct points (at least 3 needed)");
      }
      // Zero area: every point on the line through p[0] and the point farthest from it (a
      // figure-eight has zero signed area too, but it is a crossing, reported below).
      std::size_t far = 0;
      for (std::size_t j = 1; j < p.size(); ++j) {
        if ((p[j] - p[0]).squaredNorm() > (p[far] - p[0]).squaredNorm()) far = j;
      }
      const Vec2 dir = p[far] - p[0];
      double off_line = 0.0;
      for (const Vec2& q : p) off_line = std::max(off_line, std::abs(cross2(dir, q - p[0])));
      if (!(off_line > 1e-12 * dir.squaredNorm())) {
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
        if (isTouch(s.polygons, s1, s2)) continue;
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
  buildIndex();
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

double ContourStack::sliceSignedDistanceBruteForce(std::size_t k, const Vec2& uv) const {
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

void ContourStack::buildIndex() {
  index_.clear();
  index_.resize(slices_.size());
  for (std::size_t k = 0; k < slices_.size(); ++k) {
    const ContourSlice& s = slices_[k];
    SliceIndex& ix = index_[k];
    Aabb box;
    for (std::size_t c = 0; c < s.polygons.size(); ++c) {
      const Polygon2& p = s.polygons[c];
      const int first = static_cast<int>(ix.a.size()), n = static_cast<int>(p.size());
      for (int i = 0; i < n; ++i) {
        ix.a.push_back(p[i]);
        ix.b.push_back(p[(i + 1) % n]);
        ix.prev.push_back(first + (i + n - 1) % n);
        ix.next.push_back(first + (i + 1) % n);
        ix.contour.push_back(static_cast<int>(c));
        box.extend(Vec3(p[i].x(), p[i].y(), 0.0));
      }
      // Membership just left and right of the midpoint of the contour's longest edge.
      int longest = 0;
      for (int i = 1; i < n; ++i) {
        if ((p[(i + 1) % n] - p[i]).squaredNorm() >
            (p[(longest + 1) % n] - p[longest]).squaredNorm()) {
          longest = i;
        }
      }
      const Vec2 e = p[(longest + 1) % n] - p[longest];
      const Vec2 mid = p[longest] + 0.5 * e;
      const Vec2 left(-e.y(), e.x());
      const double eps = 1e-6;
      ix.left_in.push_back(sliceSignedDistanceBruteForce(k, mid + eps * left) < 0.0);
      ix.right_in.push_back(sliceSignedDistanceBruteForce(k, mid - eps * left) < 0.0);
    }
    const std::size_t m = ix.a.size();
    const double ext = std::max(box.size().x(), box.size().y());
    // About 4 segments per bucket on average, at most 512 x 512 buckets.
    const double target = std::sqrt(static_cast<double>(m) / 4.0);
    const int cells = std::max(1, std::min(512, static_cast<int>(std::ceil(target))));
    ix.cell = std::max(ext / cells, 1e-12);
    ix.origin = Vec2(box.min.x(), box.min.y());
    ix.nx = static_cast<int>(std::floor(box.size().x() / ix.cell)) + 1;
    ix.ny = static_cast<int>(std::floor(box.size().y() / ix.cell)) + 1;
    std::vector<int> count(static_cast<std::size_t>(ix.nx) * ix.ny + 1, 0);
    auto range = [&](std::size_t sgi, int* i0, int* i1, int* j0, int* j1) {
      const Vec2 lo = ix.a[sgi].cwiseMin(ix.b[sgi]) - ix.origin;
      const Vec2 hi = ix.a[sgi].cwiseMax(ix.b[sgi]) - ix.origin;
      *i0 = std::min(ix.nx - 1, std::max(0, static_cast<int>(std::floor(lo.x() / ix.cell))));
      *i1 = std::min(ix.nx - 1, std::max(0, static_cast<int>(std::floor(hi.x() / ix.cell))));
      *j0 = std::min(ix.ny - 1, std::max(0, static_cast<int>(std::floor(lo.y() / ix.cell))));
      *j1 = std::min(ix.ny - 1, std::max(0, static_cast<int>(std::floor(hi.y() / ix.cell))));
    };
    for (std::size_t sgi = 0; sgi < m; ++sgi) {
      int i0, i1, j0, j1;
      range(sgi, &i0, &i1, &j0, &j1);
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i) ++count[static_cast<std::size_t>(j) * ix.nx + i + 1];
      }
    }
    for (std::size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
    ix.start = count;
    ix.items.assign(static_cast<std::size_t>(count.back()), 0);
    std::vector<int> fill(ix.start.begin(), ix.start.end() - 1);
    for (std::size_t sgi = 0; sgi < m; ++sgi) {
      int i0, i1, j0, j1;
      range(sgi, &i0, &i1, &j0, &j1);
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i) {
          ix.items[fill[static_cast<std::size_t>(j) * ix.nx + i]++] = static_cast<int>(sgi);
        }
      }
    }
  }
}

double ContourStack::sliceSignedDistance(std::size_t k, const Vec2& uv) const {
  const SliceIndex& ix = index_.at(k);
  // Ring search around the query's bucket (clamped to the grid). After ring r every unvisited
  // segment is farther than dist(query, visited square), a lower bound that grows by one cell
  // per ring.
  const Vec2 g = (uv - ix.origin) / ix.cell;
  const int ci = std::min(ix.nx - 1, std::max(0, static_cast<int>(std::floor(g.x()))));
  const int cj = std::min(ix.ny - 1, std::max(0, static_cast<int>(std::floor(g.y()))));
  double best2 = 1e300;
  int best = -1;
  double best_t = 0.0;
  const int max_ring = std::max(ix.nx, ix.ny);
  for (int r = 0; r <= max_ring; ++r) {
    for (int j = cj - r; j <= cj + r; ++j) {
      if (j < 0 || j >= ix.ny) continue;
      const bool edge_row = (j == cj - r || j == cj + r);
      for (int i = ci - r; i <= ci + r; i += (edge_row ? 1 : 2 * r)) {
        if (i >= 0 && i < ix.nx) {
          const std::size_t c = static_cast<std::size_t>(j) * ix.nx + i;
          for (int q = ix.start[c]; q < ix.start[c + 1]; ++q) {
            const int sgi = ix.items[q];
            const Vec2 ab = ix.b[sgi] - ix.a[sgi];
            const double len2 = ab.squaredNorm();
            double t = len2 > 0.0 ? (uv - ix.a[sgi]).dot(ab) / len2 : 0.0;
            t = std::min(1.0, std::max(0.0, t));
            const double d2 = (ix.a[sgi] + t * ab - uv).squaredNorm();
            if (d2 < best2) {
              best2 = d2;
              best = sgi;
              best_t = t;
            }
          }
        }
        if (r == 0) break;
      }
    }
    // Lower bound on the distance to anything outside the visited square of buckets.
    const double lo_x = (ci - r) * ix.cell, hi_x = (ci + r + 1) * ix.cell;
    const double lo_y = (cj - r) * ix.cell, hi_y = (cj + r + 1) * ix.cell;
    const Vec2 rel = uv - ix.origin;
    const double margin = std::min(std::min(rel.x() - lo_x, hi_x - rel.x()),
                                   std::min(rel.y() - lo_y, hi_y - rel.y()));
    const bool covers_all =
        ci - r <= 0 && cj - r <= 0 && ci + r >= ix.nx - 1 && cj + r >= ix.ny - 1;
    if (best >= 0 && (covers_all || (margin > 0.0 && best2 <= margin * margin))) break;
  }
  const double d = std::sqrt(best2);
  if (best < 0) return sliceSignedDistanceBruteForce(k, uv);
  // Side of the nearest feature: the segment's left normal, or the bisector at a vertex.
  auto leftNormal = [&](int sgi) -> Vec2 {
    const Vec2 e = ix.b[sgi] - ix.a[sgi];
    return Vec2(-e.y(), e.x()).normalized();
  };
  bool left;
  if (best_t <= 0.0 || best_t >= 1.0) {
    const int other = best_t <= 0.0 ? ix.prev[best] : ix.next[best];
    const Vec2 v = best_t <= 0.0 ? ix.a[best] : ix.b[best];
    const Vec2 n = leftNormal(best) + leftNormal(other);
    const double side = (uv - v).dot(n);
    left = side != 0.0 ? side > 0.0 : cross2(ix.b[best] - ix.a[best], uv - ix.a[best]) > 0.0;
  } else {
    left = cross2(ix.b[best] - ix.a[best], uv - ix.a[best]) > 0.0;
  }
  const int c = ix.contour[best];
  const bool in = left ? ix.left_in[c] : ix.right_in[c];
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
  return polygoniseBoundary([this](const Vec3& p) { return signedDistance(p); }, bounds(),
                            resolution, "contour stack");
}

const VolumeArea& ContourBoundary::volumeArea() const {
  return estimate_.get(
      [this]() { return polygonisedVolumeArea(toMesh(scale_ / options_.volume_cells)); });
}

double ContourBoundary::volume() const { return volumeArea().volume; }
double ContourBoundary::area() const { return volumeArea().area; }

std::string ContourBoundary::describe() const {
  std::ostringstream os;
  os << "contour stack";
  if (!options_.name.empty()) os << " '" << options_.name << "'";
  os << " (" << stack_.slices().size() << " slices, " << stack_.totalPolygons() << " contours, "
     << stack_.totalPoints() << " points, spacing " << formatNumber(stack_.sliceSpacing()) << " m)";
  return os.str();
}

}  // namespace core
}  // namespace particle_organ_model

namespace particle_organ_model {
namespace core {

std::vector<std::vector<Vec3>> sliceBoundary(const Boundary& boundary,
                                             const std::vector<double>& positions, double cell,
                                             const Vec3& axis) {
  if (!(std::isfinite(cell) && cell > 0.0)) {
    throw InvalidArgument("sliceBoundary: cell must be finite and > 0, got " + formatNumber(cell));
  }
  if (!axis.allFinite() || !(axis.norm() > 0.0)) {
    throw InvalidArgument("sliceBoundary: axis must be a finite non-zero vector");
  }
  const Mat3 frame = frameFromAxis(axis);
  // In-plane extent: the boundary's box in stack coordinates (8 corners), padded by 2 cells.
  const Aabb world = boundary.bounds();
  Aabb local;
  for (int c = 0; c < 8; ++c) {
    local.extend(frame.transpose() * Vec3((c & 1) ? world.max.x() : world.min.x(),
                                          (c & 2) ? world.max.y() : world.min.y(),
                                          (c & 4) ? world.max.z() : world.min.z()));
  }
  const double pad = 2.0 * cell;
  // A small odd shift keeps grid lines off flat faces aligned with the axes.
  const Vec2 origin(local.min.x() - pad + 0.1372 * cell, local.min.y() - pad + 0.1372 * cell);
  const int nx = static_cast<int>(std::ceil((local.size().x() + 2 * pad) / cell)) + 1;
  const int ny = static_cast<int>(std::ceil((local.size().y() + 2 * pad) / cell)) + 1;
  if (static_cast<double>(nx) * ny > double(1 << 24)) {
    throw LimitExceeded("sliceBoundary: more than 2^24 grid points per plane; use a larger cell");
  }
  const double delta = 1e-3;
  std::vector<std::vector<Vec3>> out;
  std::vector<double> f(static_cast<std::size_t>(nx) * ny);
  for (const double w : positions) {
    if (!std::isfinite(w)) throw InvalidArgument("sliceBoundary: a plane position is not finite");
    auto point = [&](int i, int j) -> Vec2 { return origin + cell * Vec2(i, j); };
    auto at = [&](int i, int j) -> double& { return f[static_cast<std::size_t>(j) * nx + i]; };
    bool any_inside = false;
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const Vec2 uv = point(i, j);
        double v = boundary.signedDistance(frame * Vec3(uv.x(), uv.y(), w));
        if (!std::isfinite(v)) {
          throw InvalidArgument("sliceBoundary: the signed distance is not finite at " +
                                point3(frame * Vec3(uv.x(), uv.y(), w)));
        }
        if (i == 0 || j == 0 || i == nx - 1 || j == ny - 1) v = std::max(v, 0.0);
        any_inside |= v < 0.0;
        at(i, j) = v;
      }
    }
    if (!any_inside) continue;
    // Crossing vertices keyed by grid edge: (point index, direction 0 = +u, 1 = +v, 2 = diagonal).
    std::map<std::pair<std::size_t, int>, int> vertex_of;
    std::vector<Vec2> vertices;
    std::vector<int> next;
    auto crossing = [&](int i0, int j0, int i1, int j1) {
      // Edge keyed by its lower-left end and direction.
      int ia = i0, ja = j0, ib = i1, jb = j1;
      if (ib < ia || (ib == ia && jb < ja)) {
        std::swap(ia, ib);
        std::swap(ja, jb);
      }
      const int dir = (ib > ia && jb > ja) ? 2 : (ib > ia ? 0 : 1);
      const auto key = std::make_pair(static_cast<std::size_t>(ja) * nx + ia, dir);
      const auto it = vertex_of.find(key);
      if (it != vertex_of.end()) return it->second;
      const double fa = at(ia, ja), fb = at(ib, jb);
      double t = (0.0 - fa) / (fb - fa);
      t = std::min(std::max(t, delta), 1.0 - delta);
      vertices.push_back(point(ia, ja) + t * (point(ib, jb) - point(ia, ja)));
      next.push_back(-1);
      vertex_of.emplace(key, static_cast<int>(vertices.size()) - 1);
      return static_cast<int>(vertices.size()) - 1;
    };
    for (int j = 0; j + 1 < ny; ++j) {
      for (int i = 0; i + 1 < nx; ++i) {
        // Two triangles per square, split along the (i, j) - (i+1, j+1) diagonal.
        const int tris[2][3][2] = {{{i, j}, {i + 1, j}, {i + 1, j + 1}},
                                   {{i, j}, {i + 1, j + 1}, {i, j + 1}}};
        for (const auto& tri : tris) {
          int in_count = 0;
          bool in[3];
          for (int k = 0; k < 3; ++k) {
            in[k] = at(tri[k][0], tri[k][1]) < 0.0;
            in_count += in[k];
          }
          if (in_count == 0 || in_count == 3) continue;
          // The lone corner (inside or outside) and its two edges.
          int lone = 0;
          for (int k = 0; k < 3; ++k) {
            if ((in_count == 1) == in[k]) lone = k;
          }
          const int o1 = (lone + 1) % 3, o2 = (lone + 2) % 3;
          int a = crossing(tri[lone][0], tri[lone][1], tri[o1][0], tri[o1][1]);
          int b = crossing(tri[lone][0], tri[lone][1], tri[o2][0], tri[o2][1]);
          // Orient a -> b with the inside on the left.
          Vec2 inside_point = Vec2::Zero();
          for (int k = 0; k < 3; ++k) {
            if (in[k]) inside_point += point(tri[k][0], tri[k][1]) / in_count;
          }
          if (cross2(vertices[b] - vertices[a], inside_point - vertices[a]) < 0.0) std::swap(a, b);
          next[a] = b;
        }
      }
    }
    // Link into loops: every crossing vertex has exactly one successor.
    std::vector<char> used(vertices.size(), 0);
    for (std::size_t s = 0; s < vertices.size(); ++s) {
      if (used[s] || next[s] < 0) continue;
      std::vector<Vec3> loop;
      int v = static_cast<int>(s);
      while (v >= 0 && !used[v]) {
        used[v] = 1;
        loop.push_back(frame * Vec3(vertices[v].x(), vertices[v].y(), w));
        v = next[v];
      }
      if (loop.size() >= 3) out.push_back(std::move(loop));
    }
  }
  return out;
}

}  // namespace core
}  // namespace particle_organ_model
