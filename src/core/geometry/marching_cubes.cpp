#include "particle_organ_model/core/geometry/marching_cubes.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/format.hpp"

namespace particle_organ_model {
namespace core {
namespace {

// Cube corners are numbered by bits: bit 0 = +x, bit 1 = +y, bit 2 = +z.
int bitX(int v) { return v & 1; }
int bitY(int v) { return (v >> 1) & 1; }
int bitZ(int v) { return (v >> 2) & 1; }

// Orientation det[b - a, c - a, d - a] of four cube corners (exact, integer).
int orientCorners(int a, int b, int c, int d) {
  const int ax = bitX(a), ay = bitY(a), az = bitZ(a);
  const int ux = bitX(b) - ax, uy = bitY(b) - ay, uz = bitZ(b) - az;
  const int vx = bitX(c) - ax, vy = bitY(c) - ay, vz = bitZ(c) - az;
  const int wx = bitX(d) - ax, wy = bitY(d) - ay, wz = bitZ(d) - az;
  return ux * (vy * wz - vz * wy) - uy * (vx * wz - vz * wx) + uz * (vx * wy - vy * wx);
}

// One surface vertex of a tetrahedron case: the edge between two cube corners.
struct EdgeRef {
  int a = 0;
  int b = 0;
};
struct TetCase {
  int triangles = 0;
  std::array<std::array<EdgeRef, 3>, 2> tri;
};

// The 6 Kuhn tetrahedra: corners 0, e_a, e_a + e_b, 7 for every permutation (a, b, c).
struct Tables {
  std::array<std::array<int, 4>, 6> tets;
  std::array<std::array<TetCase, 16>, 6> cases;  // [tet][inside mask over the tet's 4 corners]

  Tables() {
    const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    for (int t = 0; t < 6; ++t) {
      const int a = 1 << perms[t][0];
      const int b = a | (1 << perms[t][1]);
      tets[t] = {0, a, b, 7};
      for (int mask = 0; mask < 16; ++mask) cases[t][mask] = buildCase(tets[t], mask);
    }
  }

  static TetCase buildCase(const std::array<int, 4>& c, int mask) {
    TetCase out;
    std::vector<int> in, outv;
    for (int k = 0; k < 4; ++k) ((mask >> k) & 1 ? in : outv).push_back(c[k]);
    if (in.size() == 1 || outv.size() == 1) {
      // One corner p separated from the other three: a triangle on the three edges from p, whose
      // normal points away from p if p is inside and towards p if p is outside. With a', b', c'
      // on the rays p->a, p->b, p->c, n . (a' - p) has the sign of orient(p, a, b, c).
      const bool single_inside = in.size() == 1;
      const int p = single_inside ? in[0] : outv[0];
      std::vector<int> o = single_inside ? outv : in;
      const int s = orientCorners(p, o[0], o[1], o[2]);
      if ((s > 0) != single_inside) std::swap(o[1], o[2]);
      out.triangles = 1;
      out.tri[0] = {EdgeRef{p, o[0]}, EdgeRef{p, o[1]}, EdgeRef{p, o[2]}};
    } else if (in.size() == 2) {
      // A quad A B C D on edges (i0,o0) (i0,o1) (i1,o1) (i1,o0); for orient(i0,i1,o0,o1) > 0 the
      // triangles (A,B,C), (A,C,D) face the outside corners (checked on the unit tetrahedron; the
      // orientation cannot change as the crossings move along the edges, the triangles never
      // degenerate).
      int i0 = in[0], i1 = in[1], o0 = outv[0], o1 = outv[1];
      if (orientCorners(i0, i1, o0, o1) < 0) std::swap(o0, o1);
      const EdgeRef A{i0, o0}, B{i0, o1}, C{i1, o1}, D{i1, o0};
      out.triangles = 2;
      out.tri[0] = {A, B, C};
      out.tri[1] = {A, C, D};
    }
    return out;
  }
};

const Tables& tables() {
  static const Tables t;
  return t;
}

std::string formatPoint(const Vec3& p) {
  std::ostringstream os;
  os << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return os.str();
}

}  // namespace

void PolygoniseOptions::validate() const {
  if (max_cells == 0) throw InvalidArgument("PolygoniseOptions.max_cells must be > 0");
  if (!(min_edge_fraction >= 0.0 && min_edge_fraction < 0.5)) {
    throw InvalidArgument("PolygoniseOptions.min_edge_fraction must be in [0, 0.5), got " +
                          std::to_string(min_edge_fraction));
  }
}

TriangleMesh polygonise(const std::function<double(const Vec3&)>& field, double iso,
                        const Aabb& box, double cell_size, const PolygoniseOptions& options) {
  options.validate();
  if (!field) throw InvalidArgument("polygonise: empty field function");
  if (!std::isfinite(iso)) throw InvalidArgument("polygonise: iso value is not finite");
  if (!(std::isfinite(cell_size) && cell_size > 0.0)) {
    throw InvalidArgument("polygonise: cell_size must be finite and > 0, got " +
                          std::to_string(cell_size));
  }
  if (box.empty() || !box.min.allFinite() || !box.max.allFinite()) {
    throw InvalidArgument("polygonise: the box is empty or not finite");
  }
  const Vec3 size = box.size();
  std::array<long long, 3> cells;
  double total = 1.0;
  for (int a = 0; a < 3; ++a) {
    const double c = std::max(1.0, std::ceil(size[a] / cell_size - 1e-9));
    total *= c;
    if (!(total <= static_cast<double>(options.max_cells))) {
      std::ostringstream os;
      os << "polygonise: grid of more than " << options.max_cells << " cells (box size "
         << formatPoint(size) << " m, cell size " << cell_size << " m); use a larger cell size";
      throw LimitExceeded(os.str());
    }
    cells[a] = static_cast<long long>(c);
  }
  const int nx = static_cast<int>(cells[0]) + 1;
  const int ny = static_cast<int>(cells[1]) + 1;
  const int nz = static_cast<int>(cells[2]) + 1;
  const Vec3 origin =
      box.center() - 0.5 * cell_size * Vec3(cells[0], cells[1], cells[2]).cast<double>();
  const Tables& tab = tables();
  const double delta = options.min_edge_fraction;

  auto gridPoint = [&](int i, int j, int k) {
    return Vec3(origin.x() + i * cell_size, origin.y() + j * cell_size, origin.z() + k * cell_size);
  };
  const std::size_t layer_points = static_cast<std::size_t>(nx) * ny;
  std::array<std::vector<double>, 2> values{std::vector<double>(layer_points),
                                            std::vector<double>(layer_points)};
  // Vertex index of the crossing on the edge from a grid point along direction d (1..7, bits as for
  // cube corners), for the two grid layers of the current cell layer; -1 when not yet created.
  std::array<std::vector<Index>, 2> edge_vertex{std::vector<Index>(layer_points * 7, -1),
                                                std::vector<Index>(layer_points * 7, -1)};

  auto fillLayer = [&](int k, std::vector<double>& out) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const Vec3 p = gridPoint(i, j, k);
        double v = field(p);
        if (!std::isfinite(v)) {
          throw InvalidArgument("polygonise: the field is not finite at " + formatPoint(p));
        }
        // Grid points on the box faces count as outside: the surface is closed by construction.
        if (i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1) {
          v = std::max(v, iso);
        }
        out[static_cast<std::size_t>(i) + static_cast<std::size_t>(nx) * j] = v;
      }
    }
  };

  TriangleMesh mesh;
  fillLayer(0, values[0]);
  for (int k = 0; k + 1 < nz; ++k) {
    fillLayer(k + 1, values[1]);
    std::fill(edge_vertex[1].begin(), edge_vertex[1].end(), -1);
    for (int j = 0; j + 1 < ny; ++j) {
      for (int i = 0; i + 1 < nx; ++i) {
        double corner_value[8];
        int cube_mask = 0;
        for (int c = 0; c < 8; ++c) {
          const std::size_t idx =
              static_cast<std::size_t>(i + bitX(c)) + static_cast<std::size_t>(nx) * (j + bitY(c));
          corner_value[c] = values[bitZ(c)][idx];
          if (corner_value[c] < iso) cube_mask |= 1 << c;
        }
        if (cube_mask == 0 || cube_mask == 255) continue;

        auto vertexOn = [&](EdgeRef e) -> Index {
          int lo = e.a, hi = e.b;
          if ((lo & hi) != lo) std::swap(lo, hi);  // Kuhn edges join nested corners
          const int d = lo ^ hi;
          const std::size_t base = static_cast<std::size_t>(i + bitX(lo)) +
                                   static_cast<std::size_t>(nx) * (j + bitY(lo));
          Index& slot = edge_vertex[bitZ(lo)][base * 7 + (d - 1)];
          if (slot >= 0) return slot;
          const double fa = corner_value[lo], fb = corner_value[hi];
          double t = (iso - fa) / (fb - fa);
          t = std::min(std::max(t, delta), 1.0 - delta);
          const Vec3 pa = gridPoint(i + bitX(lo), j + bitY(lo), k + bitZ(lo));
          const Vec3 pb = gridPoint(i + bitX(hi), j + bitY(hi), k + bitZ(hi));
          slot = static_cast<Index>(mesh.vertices.size());
          mesh.vertices.push_back(pa + t * (pb - pa));
          return slot;
        };

        for (int t = 0; t < 6; ++t) {
          const auto& tet = tab.tets[t];
          int mask = 0;
          for (int c = 0; c < 4; ++c) {
            if ((cube_mask >> tet[c]) & 1) mask |= 1 << c;
          }
          const TetCase& tc = tab.cases[t][mask];
          for (int n = 0; n < tc.triangles; ++n) {
            mesh.triangles.push_back(
                {vertexOn(tc.tri[n][0]), vertexOn(tc.tri[n][1]), vertexOn(tc.tri[n][2])});
          }
        }
      }
    }
    // Roll the layers: the upper grid layer becomes the lower one. Its in-layer edges (d = 1, 2, 3)
    // keep their vertices; edges going up (d >= 4) start fresh (they are still -1).
    std::swap(values[0], values[1]);
    std::swap(edge_vertex[0], edge_vertex[1]);
  }
  return mesh;
}

double polygonisedVolume(const TriangleMesh& mesh) {
  if (mesh.vertices.empty()) return 0.0;
  // Relative to a vertex of the mesh, so that a mesh far from the origin keeps its precision.
  const Vec3 o = mesh.vertices.front();
  double v = 0.0;
  for (const Triangle& t : mesh.triangles) {
    v += (mesh.vertices[t[0]] - o).dot((mesh.vertices[t[1]] - o).cross(mesh.vertices[t[2]] - o));
  }
  return v / 6.0;
}

double polygonisedArea(const TriangleMesh& mesh) {
  double a = 0.0;
  for (const Triangle& t : mesh.triangles) {
    const Vec3& p = mesh.vertices[t[0]];
    a += (mesh.vertices[t[1]] - p).cross(mesh.vertices[t[2]] - p).norm();
  }
  return 0.5 * a;
}

TriangleMesh polygoniseBoundary(const std::function<double(const Vec3&)>& field, const Aabb& bounds,
                                double resolution, const std::string& what) {
  if (!(std::isfinite(resolution) && resolution > 0.0)) {
    throw InvalidArgument(what + ": toMesh resolution must be finite and > 0, got " +
                          formatNumber(resolution));
  }
  Aabb box = bounds;
  const Vec3 shift = Vec3::Constant(0.1372 * resolution);
  box.min += shift - Vec3::Constant(2.0 * resolution);
  box.max += shift + Vec3::Constant(2.0 * resolution);
  return polygonise(field, 0.0, box, resolution);
}

VolumeArea polygonisedVolumeArea(const TriangleMesh& mesh) {
  VolumeArea va;
  va.volume = polygonisedVolume(mesh);
  va.area = polygonisedArea(mesh);
  return va;
}

}  // namespace core
}  // namespace particle_organ_model
