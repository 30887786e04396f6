#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <unordered_map>

namespace particle_organ_model {
namespace core {

double surfaceArea(const TriangleMesh& mesh) {
  double area = 0.0;
  for (const Triangle& t : mesh.triangles) {
    area +=
        triangleAreaVector2(mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]).norm();
  }
  return 0.5 * area;
}

double signedVolume(const TriangleMesh& mesh, const Vec3& reference) {
  // Divergence theorem with the tetrahedra (reference, a, b, c); relative coordinates keep the
  // sum accurate for meshes far from the origin.
  double six_v = 0.0;
  for (const Triangle& t : mesh.triangles) {
    const Vec3 a = mesh.vertices[t[0]] - reference;
    const Vec3 b = mesh.vertices[t[1]] - reference;
    const Vec3 c = mesh.vertices[t[2]] - reference;
    six_v += a.dot(b.cross(c));
  }
  return six_v / 6.0;
}

Aabb boundingBox(const TriangleMesh& mesh) {
  Aabb box;
  for (const Vec3& v : mesh.vertices) box.extend(v);
  return box;
}

bool allFinite(const TriangleMesh& mesh, std::size_t* first_bad) {
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!mesh.vertices[i].allFinite()) {
      if (first_bad) *first_bad = i;
      return false;
    }
  }
  return true;
}

namespace {

struct CellKey {
  std::int64_t x, y, z;
  bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct CellKeyHash {
  std::size_t operator()(const CellKey& k) const {
    std::uint64_t h = static_cast<std::uint64_t>(k.x) * 73856093ull;
    h ^=
        static_cast<std::uint64_t>(k.y) * 19349663ull + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
    h ^=
        static_cast<std::uint64_t>(k.z) * 83492791ull + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h);
  }
};

}  // namespace

std::size_t weldVertices(TriangleMesh* mesh, double tolerance) {
  const std::size_t n = mesh->vertices.size();
  if (n == 0) return 0;
  const Aabb box = boundingBox(*mesh);
  // Cell size >= tolerance, and large enough that cell indices fit comfortably in 64 bits.
  const double extent = std::max(box.max.cwiseAbs().maxCoeff(), box.min.cwiseAbs().maxCoeff());
  const double cell = std::max({tolerance, extent * 1e-15, std::numeric_limits<double>::min()});
  const double tol_sq = tolerance * tolerance;
  std::unordered_map<CellKey, std::vector<Index>, CellKeyHash> grid;
  grid.reserve(n);
  std::vector<Index> remap(n);
  std::vector<Vec3> kept;
  kept.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& p = mesh->vertices[i];
    const CellKey key{static_cast<std::int64_t>(std::floor(p.x() / cell)),
                      static_cast<std::int64_t>(std::floor(p.y() / cell)),
                      static_cast<std::int64_t>(std::floor(p.z() / cell))};
    Index found = -1;
    for (int dx = -1; dx <= 1 && found < 0; ++dx) {
      for (int dy = -1; dy <= 1 && found < 0; ++dy) {
        for (int dz = -1; dz <= 1 && found < 0; ++dz) {
          auto it = grid.find(CellKey{key.x + dx, key.y + dy, key.z + dz});
          if (it == grid.end()) continue;
          for (Index j : it->second) {
            if ((kept[j] - p).squaredNorm() <= tol_sq) {
              found = j;
              break;
            }
          }
        }
      }
    }
    if (found < 0) {
      found = static_cast<Index>(kept.size());
      kept.push_back(p);
      grid[key].push_back(found);
    }
    remap[i] = found;
  }
  for (Triangle& t : mesh->triangles) {
    for (Index& v : t) v = remap[v];
  }
  const std::size_t removed = n - kept.size();
  mesh->vertices = std::move(kept);
  return removed;
}

std::size_t removeUnreferencedVertices(TriangleMesh* mesh) {
  const std::size_t n = mesh->vertices.size();
  std::vector<Index> remap(n, -1);
  for (const Triangle& t : mesh->triangles) {
    for (Index v : t) remap[v] = 0;
  }
  std::vector<Vec3> kept;
  kept.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (remap[i] < 0) continue;
    remap[i] = static_cast<Index>(kept.size());
    kept.push_back(mesh->vertices[i]);
  }
  for (Triangle& t : mesh->triangles) {
    for (Index& v : t) v = remap[v];
  }
  const std::size_t removed = n - kept.size();
  mesh->vertices = std::move(kept);
  return removed;
}

void flipTriangles(TriangleMesh* mesh, const std::vector<bool>* selected) {
  for (std::size_t i = 0; i < mesh->triangles.size(); ++i) {
    if (selected && !(*selected)[i]) continue;
    std::swap(mesh->triangles[i][1], mesh->triangles[i][2]);
  }
}

void transformVertices(TriangleMesh* mesh, const Isometry3& transform, double scale) {
  for (Vec3& v : mesh->vertices) v = transform * (scale * v);
}

std::size_t EdgeTopology::boundaryEdgeCount() const {
  return static_cast<std::size_t>(std::count_if(
      edges.begin(), edges.end(), [](const MeshEdge& e) { return e.face_count == 1; }));
}

std::size_t EdgeTopology::nonManifoldEdgeCount() const {
  return static_cast<std::size_t>(std::count_if(
      edges.begin(), edges.end(), [](const MeshEdge& e) { return e.face_count > 2; }));
}

EdgeTopology buildEdgeTopology(const TriangleMesh& mesh) {
  struct HalfEdge {
    Index v0, v1, face;
    bool forward;
  };
  std::vector<HalfEdge> half;
  half.reserve(3 * mesh.triangles.size());
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    const Triangle& t = mesh.triangles[f];
    for (int k = 0; k < 3; ++k) {
      const Index a = t[k], b = t[(k + 1) % 3];
      half.push_back(HalfEdge{std::min(a, b), std::max(a, b), static_cast<Index>(f), a < b});
    }
  }
  std::sort(half.begin(), half.end(), [](const HalfEdge& x, const HalfEdge& y) {
    if (x.v0 != y.v0) return x.v0 < y.v0;
    if (x.v1 != y.v1) return x.v1 < y.v1;
    return x.face < y.face;
  });
  EdgeTopology topo;
  topo.edge_faces.reserve(half.size());
  topo.edge_forward.reserve(half.size());
  for (std::size_t i = 0; i < half.size();) {
    std::size_t j = i;
    MeshEdge e;
    e.v0 = half[i].v0;
    e.v1 = half[i].v1;
    e.first_face = static_cast<Index>(topo.edge_faces.size());
    while (j < half.size() && half[j].v0 == e.v0 && half[j].v1 == e.v1) {
      topo.edge_faces.push_back(half[j].face);
      topo.edge_forward.push_back(half[j].forward);
      ++j;
    }
    e.face_count = static_cast<Index>(j - i);
    topo.edges.push_back(e);
    i = j;
  }
  return topo;
}

namespace {
Index findRoot(std::vector<Index>& parent, Index x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}
}  // namespace

std::size_t triangleComponents(const TriangleMesh& mesh, const EdgeTopology& topology,
                               std::vector<Index>* component) {
  const std::size_t nf = mesh.triangles.size();
  std::vector<Index> parent(nf);
  std::iota(parent.begin(), parent.end(), 0);
  for (const MeshEdge& e : topology.edges) {
    const Index f0 = topology.edge_faces[e.first_face];
    for (Index k = 1; k < e.face_count; ++k) {
      const Index a = findRoot(parent, f0),
                  b = findRoot(parent, topology.edge_faces[e.first_face + k]);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  }
  component->assign(nf, -1);
  std::vector<Index> id_of_root(nf, -1);
  Index count = 0;
  for (std::size_t f = 0; f < nf; ++f) {
    const Index r = findRoot(parent, static_cast<Index>(f));
    if (id_of_root[r] < 0) id_of_root[r] = count++;
    (*component)[f] = id_of_root[r];
  }
  return static_cast<std::size_t>(count);
}

double triangleSolidAngle(const Vec3& p, const Vec3& a_abs, const Vec3& b_abs, const Vec3& c_abs) {
  const Vec3 a = a_abs - p, b = b_abs - p, c = c_abs - p;
  const double la = a.norm(), lb = b.norm(), lc = c.norm();
  const double det = a.dot(b.cross(c));
  const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
  return 2.0 * std::atan2(det, den);
}

double windingNumberBruteForce(const TriangleMesh& mesh, const Vec3& p) {
  double sum = 0.0;
  for (const Triangle& t : mesh.triangles) {
    sum += triangleSolidAngle(p, mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]);
  }
  return sum / (4.0 * M_PI);
}

}  // namespace core
}  // namespace particle_organ_model
