#include "particle_organ_model/core/geometry/bvh.hpp"

#include <algorithm>
#include <cmath>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {

Vec3 closestPointOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c,
                            TriangleFeature* feature) {
  // Voronoi regions of the triangle's features, tested in turn (vertex a, b, edge ab, vertex c,
  // edge ac, edge bc, face), using the barycentric sub-determinants.
  TriangleFeature dummy;
  TriangleFeature& f = feature ? *feature : dummy;
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) {
    f = TriangleFeature::kVertex0;
    return a;
  }
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) {
    f = TriangleFeature::kVertex1;
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    f = TriangleFeature::kEdge01;
    const double den = d1 - d3;
    return den > 0.0 ? Vec3(a + (d1 / den) * ab) : a;
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) {
    f = TriangleFeature::kVertex2;
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    f = TriangleFeature::kEdge20;
    const double den = d2 - d6;
    return den > 0.0 ? Vec3(a + (d2 / den) * ac) : a;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    f = TriangleFeature::kEdge12;
    const double den = (d4 - d3) + (d5 - d6);
    return den > 0.0 ? Vec3(b + ((d4 - d3) / den) * (c - b)) : b;
  }
  const double sum = va + vb + vc;
  if (!(sum > 0.0)) {  // degenerate triangle: the nearest corner
    const double da = ap.squaredNorm(), db = bp.squaredNorm(), dc = cp.squaredNorm();
    if (da <= db && da <= dc) {
      f = TriangleFeature::kVertex0;
      return a;
    }
    if (db <= dc) {
      f = TriangleFeature::kVertex1;
      return b;
    }
    f = TriangleFeature::kVertex2;
    return c;
  }
  f = TriangleFeature::kFace;
  const double inv = 1.0 / sum;
  return a + ab * (vb * inv) + ac * (vc * inv);
}

namespace {

double boxDistanceSq(const Aabb& box, const Vec3& p) {
  const Vec3 d = (box.min - p).cwiseMax(p - box.max).cwiseMax(0.0);
  return d.squaredNorm();
}

double halfArea(const Aabb& b) {
  if (b.empty()) return 0.0;
  const Vec3 s = b.max - b.min;
  return s.x() * s.y() + s.y() * s.z() + s.z() * s.x();
}

constexpr int kLeafSize = 4;
constexpr int kBins = 16;
constexpr int kMaxSahDepth = 64;

struct Builder {
  const std::vector<Aabb>& boxes;
  const std::vector<Vec3>& centres;
  std::vector<Index>& items;
  std::vector<TriangleBvh::Node>& nodes;

  void build(Index node, Index begin, Index end, int depth) {
    Aabb box, cbox;
    for (Index i = begin; i < end; ++i) {
      box.extend(boxes[items[i]]);
      cbox.extend(centres[items[i]]);
    }
    nodes[node].box = box;
    const Index n = end - begin;
    if (n <= kLeafSize) {
      nodes[node].first = begin;
      nodes[node].count = n;
      return;
    }
    Index mid = -1;
    const Vec3 extent = cbox.max - cbox.min;
    int axis;
    extent.maxCoeff(&axis);
    if (extent[axis] <= 0.0) {
      mid = begin + n / 2;  // all centres equal: split the list in two
    } else if (depth < kMaxSahDepth) {
      // Binned SAH on each axis.
      double best_cost = static_cast<double>(n);  // cost of a leaf, relative (C_tri = 1)
      int best_axis = -1, best_split = -1;
      for (int ax = 0; ax < 3; ++ax) {
        if (extent[ax] <= 0.0) continue;
        Aabb bin_box[kBins];
        int bin_count[kBins] = {0};
        const double scale = kBins / extent[ax];
        for (Index i = begin; i < end; ++i) {
          int b = static_cast<int>((centres[items[i]][ax] - cbox.min[ax]) * scale);
          b = std::min(std::max(b, 0), kBins - 1);
          ++bin_count[b];
          bin_box[b].extend(boxes[items[i]]);
        }
        double right_area[kBins];
        int right_count[kBins];
        Aabb acc;
        int cnt = 0;
        for (int b = kBins - 1; b > 0; --b) {
          acc.extend(bin_box[b]);
          cnt += bin_count[b];
          right_area[b] = halfArea(acc);
          right_count[b] = cnt;
        }
        acc = Aabb();
        cnt = 0;
        const double parent_area = std::max(halfArea(box), 1e-300);
        for (int b = 0; b < kBins - 1; ++b) {
          acc.extend(bin_box[b]);
          cnt += bin_count[b];
          if (cnt == 0 || right_count[b + 1] == 0) continue;
          const double cost =
              1.0 + (halfArea(acc) * cnt + right_area[b + 1] * right_count[b + 1]) / parent_area;
          if (cost < best_cost) {
            best_cost = cost;
            best_axis = ax;
            best_split = b;
          }
        }
      }
      if (best_axis >= 0) {
        const double scale = kBins / extent[best_axis];
        const double lo = cbox.min[best_axis];
        Index* pm = std::partition(items.data() + begin, items.data() + end, [&](Index t) {
          int b = static_cast<int>((centres[t][best_axis] - lo) * scale);
          b = std::min(std::max(b, 0), kBins - 1);
          return b <= best_split;
        });
        mid = static_cast<Index>(pm - items.data());
        if (mid == begin || mid == end) mid = -1;
      } else if (n <= 4 * kLeafSize) {
        // SAH prefers a leaf, and it is small enough to be one.
        nodes[node].first = begin;
        nodes[node].count = n;
        return;
      }
    }
    if (mid < 0) {  // median split on the longest axis
      mid = begin + n / 2;
      std::nth_element(items.data() + begin, items.data() + mid, items.data() + end,
                       [&](Index x, Index y) { return centres[x][axis] < centres[y][axis]; });
    }
    const Index left = static_cast<Index>(nodes.size());
    nodes.emplace_back();
    nodes.emplace_back();
    nodes[node].first = left;
    nodes[node].count = 0;
    build(left, begin, mid, depth + 1);
    build(left + 1, mid, end, depth + 1);
  }
};

}  // namespace

TriangleBvh::TriangleBvh(const TriangleMesh& mesh) {
  const std::size_t nf = mesh.triangles.size();
  if (nf == 0) throw InvalidArgument("TriangleBvh: the mesh has no triangle");
  const Index nv = static_cast<Index>(mesh.vertices.size());
  std::vector<Aabb> boxes(nf);
  std::vector<Vec3> centres(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    for (Index v : mesh.triangles[f]) {
      if (v < 0 || v >= nv) {
        throw InvalidArgument("TriangleBvh: triangle " + std::to_string(f) + " refers to vertex " +
                              std::to_string(v) + " of " + std::to_string(nv));
      }
      boxes[f].extend(mesh.vertices[v]);
    }
    centres[f] = boxes[f].center();
  }
  order_.resize(nf);
  for (std::size_t f = 0; f < nf; ++f) order_[f] = static_cast<Index>(f);
  nodes_.reserve(2 * nf / kLeafSize + 2);
  nodes_.emplace_back();
  Builder builder{boxes, centres, order_, nodes_};
  builder.build(0, 0, static_cast<Index>(nf), 0);

  corners_.resize(3 * nf);
  for (std::size_t k = 0; k < nf; ++k) {
    const Triangle& t = mesh.triangles[order_[k]];
    for (int j = 0; j < 3; ++j) corners_[3 * k + j] = mesh.vertices[t[j]];
  }

  // Far-field data, bottom-up (children have larger indices than their parent).
  std::vector<double> node_area(nodes_.size(), 0.0);
  for (std::size_t ni = nodes_.size(); ni-- > 0;) {
    Node& n = nodes_[ni];
    if (n.count > 0) {
      Vec3 weighted = Vec3::Zero();
      Vec3 av = Vec3::Zero();
      double area = 0.0;
      for (Index k = n.first; k < n.first + n.count; ++k) {
        const Vec3& a = corners_[3 * k];
        const Vec3& b = corners_[3 * k + 1];
        const Vec3& c = corners_[3 * k + 2];
        const Vec3 v2 = (b - a).cross(c - a);
        const double ar = 0.5 * v2.norm();
        av += 0.5 * v2;
        area += ar;
        weighted += ar * (a + b + c) / 3.0;
      }
      n.centroid = area > 0.0 ? Vec3(weighted / area) : n.box.center();
      n.area_vector = av;
      node_area[ni] = area;
      Mat3 mom = Mat3::Zero();
      for (Index k = n.first; k < n.first + n.count; ++k) {
        const Vec3& a = corners_[3 * k];
        const Vec3& b = corners_[3 * k + 1];
        const Vec3& c = corners_[3 * k + 2];
        const Vec3 half_v2 = 0.5 * (b - a).cross(c - a);  // area * unit normal
        mom += half_v2 * ((a + b + c) / 3.0 - n.centroid).transpose();
      }
      n.moment = mom;
      double r2 = 0.0;
      for (Index k = 3 * n.first; k < 3 * (n.first + n.count); ++k) {
        r2 = std::max(r2, (corners_[k] - n.centroid).squaredNorm());
      }
      n.radius = std::sqrt(r2);
    } else {
      const Node& l = nodes_[n.first];
      const Node& r = nodes_[n.first + 1];
      const double al = node_area[n.first], ar = node_area[n.first + 1];
      node_area[ni] = al + ar;
      n.centroid =
          (al + ar) > 0.0 ? Vec3((al * l.centroid + ar * r.centroid) / (al + ar)) : n.box.center();
      n.area_vector = l.area_vector + r.area_vector;
      n.moment = l.moment + l.area_vector * (l.centroid - n.centroid).transpose() + r.moment +
                 r.area_vector * (r.centroid - n.centroid).transpose();
      n.radius = std::max((l.centroid - n.centroid).norm() + l.radius,
                          (r.centroid - n.centroid).norm() + r.radius);
    }
  }
}

ClosestTriangleHit TriangleBvh::closest(const Vec3& p) const {
  return closestWithin(p, std::numeric_limits<double>::infinity());
}

ClosestTriangleHit TriangleBvh::closestWithin(const Vec3& p, double max_distance_sq) const {
  ClosestTriangleHit best;
  best.distance_sq = max_distance_sq;
  if (nodes_.empty()) return best;
  Index stack[256];
  double stack_d[256];
  int top = 0;
  stack[top] = 0;
  stack_d[top] = boxDistanceSq(nodes_[0].box, p);
  ++top;
  Index best_k = -1;
  while (top > 0) {
    --top;
    if (stack_d[top] >= best.distance_sq) continue;
    const Node& n = nodes_[stack[top]];
    if (n.count > 0) {
      for (Index k = n.first; k < n.first + n.count; ++k) {
        TriangleFeature feat;
        const Vec3 q = closestPointOnTriangle(p, corners_[3 * k], corners_[3 * k + 1],
                                              corners_[3 * k + 2], &feat);
        const double d2 = (q - p).squaredNorm();
        if (d2 < best.distance_sq) {
          best.distance_sq = d2;
          best.point = q;
          best.feature = feat;
          best_k = k;
        }
      }
      continue;
    }
    const Index l = n.first, r = n.first + 1;
    const double dl = boxDistanceSq(nodes_[l].box, p), dr = boxDistanceSq(nodes_[r].box, p);
    // Push the farther first so the nearer is visited first. Boxes that both contain p (a point
    // deep inside a closed surface) tie at 0: then the box whose centre is nearer goes first,
    // which finds a tight bound early and keeps such queries from visiting most of the tree.
    bool left_first = dl < dr;
    if (dl == dr) {
      left_first =
          (nodes_[l].box.center() - p).squaredNorm() <= (nodes_[r].box.center() - p).squaredNorm();
    }
    if (left_first) {
      if (dr < best.distance_sq) {
        stack[top] = r;
        stack_d[top++] = dr;
      }
      if (dl < best.distance_sq) {
        stack[top] = l;
        stack_d[top++] = dl;
      }
    } else {
      if (dl < best.distance_sq) {
        stack[top] = l;
        stack_d[top++] = dl;
      }
      if (dr < best.distance_sq) {
        stack[top] = r;
        stack_d[top++] = dr;
      }
    }
  }
  if (best_k >= 0) best.triangle = order_[best_k];
  return best;
}

double TriangleBvh::windingNumber(const Vec3& p, double beta) const {
  if (nodes_.empty()) return 0.0;
  Index stack[256];
  int top = 0;
  stack[top++] = 0;
  double omega = 0.0;
  while (top > 0) {
    const Node& n = nodes_[stack[--top]];
    const Vec3 d = n.centroid - p;
    const double dist = d.norm();
    if (dist > beta * n.radius) {
      // Far field: dipole plus first moment (see the file comment).
      const double inv3 = 1.0 / (dist * dist * dist);
      const double inv5 = inv3 / (dist * dist);
      omega +=
          n.area_vector.dot(d) * inv3 + n.moment.trace() * inv3 - 3.0 * d.dot(n.moment * d) * inv5;
      continue;
    }
    if (n.count > 0) {
      for (Index k = n.first; k < n.first + n.count; ++k) {
        const Vec3 a = corners_[3 * k] - p, b = corners_[3 * k + 1] - p,
                   c = corners_[3 * k + 2] - p;
        const double la = a.norm(), lb = b.norm(), lc = c.norm();
        const double det = a.dot(b.cross(c));
        const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
        omega += 2.0 * std::atan2(det, den);
      }
      continue;
    }
    stack[top++] = n.first;
    stack[top++] = n.first + 1;
  }
  return omega / (4.0 * M_PI);
}

}  // namespace core
}  // namespace particle_organ_model
