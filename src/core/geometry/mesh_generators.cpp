#include "particle_organ_model/core/geometry/mesh_generators.hpp"

#include <cmath>
#include <map>
#include <tuple>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {

TriangleMesh makeUvSphere(double r, int stacks, int slices, const Vec3& centre) {
  if (!(r > 0.0) || !std::isfinite(r)) throw InvalidArgument("makeUvSphere: r must be > 0");
  if (stacks < 2 || slices < 3)
    throw InvalidArgument("makeUvSphere: need stacks >= 2, slices >= 3");
  if (!centre.allFinite()) throw InvalidArgument("makeUvSphere: centre must be finite");
  TriangleMesh m;
  m.vertices.push_back(centre + Vec3(0, 0, r));
  for (int i = 1; i < stacks; ++i) {
    const double theta = M_PI * i / stacks;
    for (int j = 0; j < slices; ++j) {
      const double phi = 2.0 * M_PI * j / slices;
      m.vertices.push_back(centre + r * Vec3(std::sin(theta) * std::cos(phi),
                                             std::sin(theta) * std::sin(phi), std::cos(theta)));
    }
  }
  m.vertices.push_back(centre - Vec3(0, 0, r));
  const Index south = static_cast<Index>(m.vertices.size() - 1);
  auto ring = [&](int i, int j) { return static_cast<Index>(1 + (i - 1) * slices + (j % slices)); };
  for (int j = 0; j < slices; ++j) m.triangles.push_back({0, ring(1, j), ring(1, j + 1)});
  for (int i = 1; i < stacks - 1; ++i) {
    for (int j = 0; j < slices; ++j) {
      const Index a = ring(i, j), b = ring(i, j + 1), c = ring(i + 1, j), d = ring(i + 1, j + 1);
      m.triangles.push_back({a, c, d});
      m.triangles.push_back({a, d, b});
    }
  }
  for (int j = 0; j < slices; ++j) {
    m.triangles.push_back({south, ring(stacks - 1, j + 1), ring(stacks - 1, j)});
  }
  return m;
}

TriangleMesh makeIcosphere(double r, int level, const Vec3& centre) {
  if (!(r > 0.0) || !std::isfinite(r)) throw InvalidArgument("makeIcosphere: r must be > 0");
  if (level < 0 || level > 9) throw InvalidArgument("makeIcosphere: level must be in 0..9");
  if (!centre.allFinite()) throw InvalidArgument("makeIcosphere: centre must be finite");
  const double g = 0.5 * (1.0 + std::sqrt(5.0));
  std::vector<Vec3> v;
  for (int s1 : {-1, 1}) {
    for (int s2 : {-1, 1}) {
      v.emplace_back(s1, s2 * g, 0);
      v.emplace_back(0, s1, s2 * g);
      v.emplace_back(s2 * g, 0, s1);
    }
  }
  // Faces: the triples of vertices at mutual distance 2 (the edge length), oriented outwards.
  std::vector<Triangle> f;
  for (int a = 0; a < 12; ++a) {
    for (int b = a + 1; b < 12; ++b) {
      for (int c = b + 1; c < 12; ++c) {
        auto edge = [&](int x, int y) { return std::abs((v[x] - v[y]).norm() - 2.0) < 1e-9; };
        if (!edge(a, b) || !edge(b, c) || !edge(a, c)) continue;
        const Vec3 n = (v[b] - v[a]).cross(v[c] - v[a]);
        if (n.dot(v[a] + v[b] + v[c]) > 0) {
          f.push_back({a, b, c});
        } else {
          f.push_back({a, c, b});
        }
      }
    }
  }
  for (Vec3& p : v) p.normalize();
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<Index, Index>, Index> mid;
    auto midpoint = [&](Index a, Index b) {
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      const Index id = static_cast<Index>(v.size() - 1);
      mid.emplace(key, id);
      return id;
    };
    std::vector<Triangle> nf;
    nf.reserve(4 * f.size());
    for (const Triangle& t : f) {
      const Index ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
      nf.push_back({t[0], ab, ca});
      nf.push_back({t[1], bc, ab});
      nf.push_back({t[2], ca, bc});
      nf.push_back({ab, bc, ca});
    }
    f = std::move(nf);
  }
  TriangleMesh m;
  m.vertices.reserve(v.size());
  for (const Vec3& p : v) m.vertices.push_back(centre + r * p);
  m.triangles = std::move(f);
  return m;
}

TriangleMesh makeTorus(double major_r, double minor_r, int major_segments, int minor_segments,
                       const Vec3& centre) {
  if (!(minor_r > 0.0) || !(major_r > minor_r) || !std::isfinite(major_r)) {
    throw InvalidArgument("makeTorus: need 0 < minor_r < major_r");
  }
  if (major_segments < 3 || minor_segments < 3) {
    throw InvalidArgument("makeTorus: need at least 3 segments each way");
  }
  if (!centre.allFinite()) throw InvalidArgument("makeTorus: centre must be finite");
  TriangleMesh m;
  for (int i = 0; i < major_segments; ++i) {
    const double u = 2.0 * M_PI * i / major_segments;
    for (int j = 0; j < minor_segments; ++j) {
      const double w = 2.0 * M_PI * j / minor_segments;
      const double rho = major_r + minor_r * std::cos(w);
      m.vertices.push_back(centre +
                           Vec3(rho * std::cos(u), rho * std::sin(u), minor_r * std::sin(w)));
    }
  }
  auto id = [&](int i, int j) {
    return static_cast<Index>((i % major_segments) * minor_segments + (j % minor_segments));
  };
  for (int i = 0; i < major_segments; ++i) {
    for (int j = 0; j < minor_segments; ++j) {
      const Index a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      m.triangles.push_back({a, b, c});
      m.triangles.push_back({a, c, d});
    }
  }
  return m;
}

TriangleMesh makeBox(const Vec3& min, const Vec3& max, int n) {
  if (!min.allFinite() || !max.allFinite() || !((max - min).array() > 0.0).all()) {
    throw InvalidArgument("makeBox: need finite min < max on every axis");
  }
  if (n < 1) throw InvalidArgument("makeBox: n must be >= 1");
  TriangleMesh m;
  std::map<std::tuple<int, int, int>, Index> ids;
  auto vertex = [&](int ix, int iy, int iz) {
    const auto key = std::make_tuple(ix, iy, iz);
    auto it = ids.find(key);
    if (it != ids.end()) return it->second;
    const Vec3 t(static_cast<double>(ix) / n, static_cast<double>(iy) / n,
                 static_cast<double>(iz) / n);
    m.vertices.push_back(min + (max - min).cwiseProduct(t));
    const Index id = static_cast<Index>(m.vertices.size() - 1);
    ids.emplace(key, id);
    return id;
  };
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    for (int side : {0, n}) {
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          auto at = [&](int ib, int jc) {
            int q[3];
            q[a] = side;
            q[b] = ib;
            q[c] = jc;
            return vertex(q[0], q[1], q[2]);
          };
          const Index p0 = at(i, j), p1 = at(i + 1, j), p2 = at(i + 1, j + 1), p3 = at(i, j + 1);
          if (side == n) {  // outward +a: (b, c) counter-clockwise
            m.triangles.push_back({p0, p1, p2});
            m.triangles.push_back({p0, p2, p3});
          } else {
            m.triangles.push_back({p0, p2, p1});
            m.triangles.push_back({p0, p3, p2});
          }
        }
      }
    }
  }
  return m;
}

}  // namespace core
}  // namespace particle_organ_model
