#include "particle_organ_model/core/mesh/mesh_validation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <sstream>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/json_writer.hpp"
#include "particle_organ_model/core/geometry/bvh.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"

namespace particle_organ_model {
namespace core {

void MeshValidationOptions::validate() const {
  if (!(merge_tolerance_rel >= 0.0 && merge_tolerance_rel < 0.1)) {
    throw InvalidArgument("merge_tolerance_rel must be in [0, 0.1), got " +
                          std::to_string(merge_tolerance_rel));
  }
  if (!(degenerate_area_rel >= 0.0 && degenerate_area_rel < 1e-3)) {
    throw InvalidArgument("degenerate_area_rel must be in [0, 1e-3), got " +
                          std::to_string(degenerate_area_rel));
  }
  if (!(max_boundary_edge_fraction >= 0.0 && max_boundary_edge_fraction <= 1.0)) {
    throw InvalidArgument("max_boundary_edge_fraction must be in [0, 1], got " +
                          std::to_string(max_boundary_edge_fraction));
  }
  if (!(max_winding_volume_difference >= 0.0 && max_winding_volume_difference <= 10.0)) {
    throw InvalidArgument("max_winding_volume_difference must be in [0, 10], got " +
                          std::to_string(max_winding_volume_difference));
  }
  if (!(winding_volume_grid >= 4 && winding_volume_grid <= 256)) {
    throw InvalidArgument("winding_volume_grid must be in [4, 256], got " +
                          std::to_string(winding_volume_grid));
  }
  if (!(display_metres_per_unit > 0.0) || !std::isfinite(display_metres_per_unit)) {
    throw InvalidArgument("display_metres_per_unit must be > 0, got " +
                          std::to_string(display_metres_per_unit));
  }
  if (display_unit.empty()) throw InvalidArgument("display_unit must not be empty");
}

namespace {

std::string fmt(double v) {
  if (std::isnan(v)) return "nan";  // never "-nan"
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

/// "vertex 331 (12.5, -3, 40.1 in mm)"
std::string where(const TriangleMesh& mesh, Index v, const MeshValidationOptions& o) {
  const Vec3 p = mesh.vertices[v] / o.display_metres_per_unit;
  return "vertex " + std::to_string(v) + " (" + fmt(p.x()) + ", " + fmt(p.y()) + ", " + fmt(p.z()) +
         " in " + o.display_unit + ")";
}

std::string pointText(const Vec3& p_m, const MeshValidationOptions& o) {
  const Vec3 p = p_m / o.display_metres_per_unit;
  return "(" + fmt(p.x()) + ", " + fmt(p.y()) + ", " + fmt(p.z()) + " in " + o.display_unit + ")";
}

/// Volume [m^3] of the region where the generalized winding number is above 1/2: the cell
/// centres of an n^3 grid over the bounding box, counted.
double windingVolume(const TriangleMesh& mesh, int n) {
  const TriangleBvh bvh(mesh);
  const Aabb box = boundingBox(mesh);
  const Vec3 cell = (box.max - box.min) / n;
  std::size_t inside = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const Vec3 p =
            box.min + Vec3((i + 0.5) * cell.x(), (j + 0.5) * cell.y(), (k + 0.5) * cell.z());
        if (bvh.windingNumber(p) > 0.5) ++inside;
      }
  return static_cast<double>(inside) * cell.x() * cell.y() * cell.z();
}

Index findRoot(std::vector<Index>& parent, Index x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

void finishReport(MeshReport* r, const TriangleMesh& mesh) {
  r->vertices = mesh.vertices.size();
  r->triangles = mesh.triangles.size();
  r->bbox_m = boundingBox(mesh);
}

}  // namespace

MeshReport validateAndRepairMesh(TriangleMesh* mesh, const std::string& name,
                                 const MeshValidationOptions& o) {
  o.validate();
  MeshReport r;
  r.name = name;
  r.input_vertices = mesh->vertices.size();
  r.input_triangles = mesh->triangles.size();

  if (mesh->triangles.empty() || mesh->vertices.empty()) {
    r.errors.push_back(name + " is empty: it has no triangle");
    finishReport(&r, *mesh);
    return r;
  }
  const Index nv_in = static_cast<Index>(mesh->vertices.size());
  for (std::size_t f = 0; f < mesh->triangles.size(); ++f) {
    for (Index v : mesh->triangles[f]) {
      if (v < 0 || v >= nv_in) {
        r.errors.push_back(name + ": triangle " + std::to_string(f) + " refers to vertex " +
                           std::to_string(v) + " but there are " + std::to_string(nv_in) +
                           " vertices");
        finishReport(&r, *mesh);
        return r;
      }
    }
  }
  std::size_t bad = 0;
  if (!allFinite(*mesh, &bad)) {
    const Vec3& p = mesh->vertices[bad];
    std::string which;
    for (int k = 0; k < 3; ++k) {
      if (std::isfinite(p[k])) continue;
      which += std::string(which.empty() ? "" : ", ") + "xyz"[k] + " is " +
               (std::isnan(p[k]) ? "NaN"
                : p[k] > 0       ? "+Inf"
                                 : "-Inf");
    }
    r.errors.push_back(name + " has a non-finite coordinate at " +
                       where(*mesh, static_cast<Index>(bad), o) + ": " + which + "; refused");
    finishReport(&r, *mesh);
    return r;
  }

  const double diag = boundingBox(*mesh).size().norm();
  if (!std::isfinite(diag) || diag > 1e9) {
    r.errors.push_back(name + " has coordinates too large to be an organ (bounding-box diagonal " +
                       fmt(diag / o.display_metres_per_unit) + " " + o.display_unit +
                       "): wrong units?");
    finishReport(&r, *mesh);
    return r;
  }

  // --- vertices
  if (o.merge_vertices) r.merged_vertices = weldVertices(mesh, o.merge_tolerance_rel * diag);

  // --- degenerate triangles: a repeated index, or (near) zero area
  {
    const double min_area2 = 2.0 * o.degenerate_area_rel * diag * diag;
    std::vector<Triangle> kept;
    kept.reserve(mesh->triangles.size());
    long first = -1;
    for (std::size_t f = 0; f < mesh->triangles.size(); ++f) {
      const Triangle& t = mesh->triangles[f];
      const bool repeated = t[0] == t[1] || t[1] == t[2] || t[2] == t[0];
      const bool flat = !repeated && triangleAreaVector2(mesh->vertices[t[0]], mesh->vertices[t[1]],
                                                         mesh->vertices[t[2]])
                                             .norm() <= min_area2;
      if (repeated || flat) {
        if (first < 0) first = static_cast<long>(f);
        ++r.degenerate_faces;
        continue;
      }
      kept.push_back(t);
    }
    if (r.degenerate_faces > 0) {
      const Triangle& t = mesh->triangles[first];
      r.warnings.push_back(name + ": removed " + std::to_string(r.degenerate_faces) +
                           " degenerate triangles (zero area or a repeated vertex), the first " +
                           "(input triangle " + std::to_string(first) + ") at " +
                           pointText(mesh->vertices[t[0]], o));
    }
    mesh->triangles = std::move(kept);
  }

  // --- duplicate triangles (the same vertex set, any order or orientation)
  {
    std::vector<std::pair<Triangle, Index>> keys(mesh->triangles.size());
    for (std::size_t f = 0; f < mesh->triangles.size(); ++f) {
      Triangle s = mesh->triangles[f];
      std::sort(s.begin(), s.end());
      keys[f] = {s, static_cast<Index>(f)};
    }
    std::sort(keys.begin(), keys.end());
    std::vector<bool> drop(mesh->triangles.size(), false);
    long first = -1;
    for (std::size_t i = 1; i < keys.size(); ++i) {
      if (keys[i].first == keys[i - 1].first) {
        drop[keys[i].second] = true;
        ++r.duplicate_faces;
        if (first < 0 || keys[i].second < first) first = keys[i].second;
      }
    }
    if (r.duplicate_faces > 0) {
      r.warnings.push_back(name + ": removed " + std::to_string(r.duplicate_faces) +
                           " duplicate triangles, the first at " +
                           where(*mesh, mesh->triangles[first][0], o));
      std::vector<Triangle> kept;
      kept.reserve(mesh->triangles.size() - r.duplicate_faces);
      for (std::size_t f = 0; f < mesh->triangles.size(); ++f) {
        if (!drop[f]) kept.push_back(mesh->triangles[f]);
      }
      mesh->triangles = std::move(kept);
    }
  }
  r.unreferenced_vertices = removeUnreferencedVertices(mesh);
  if (o.merge_vertices) {
    // Welded-away vertices of a duplicate-free mesh are not "unreferenced" in the file's sense.
  }

  if (mesh->triangles.empty()) {
    r.errors.push_back(name + " has no usable triangle: all " + std::to_string(r.input_triangles) +
                       " are degenerate or duplicates");
    finishReport(&r, *mesh);
    return r;
  }

  // Reference point of the volumes: the centre of what is left (matters for open meshes only).
  const Vec3 centre = boundingBox(*mesh).center();

  // --- edges
  const std::size_t nf = mesh->triangles.size();
  const std::size_t nv = mesh->vertices.size();
  EdgeTopology topo = buildEdgeTopology(*mesh);
  r.edges = topo.edges.size();
  long first_boundary = -1, first_nonmanifold = -1;
  for (std::size_t e = 0; e < topo.edges.size(); ++e) {
    if (topo.edges[e].face_count == 1) {
      ++r.boundary_edges;
      if (first_boundary < 0) first_boundary = static_cast<long>(e);
    } else if (topo.edges[e].face_count > 2) {
      ++r.nonmanifold_edges;
      if (first_nonmanifold < 0) first_nonmanifold = static_cast<long>(e);
    }
  }
  r.closed = r.boundary_edges == 0;
  r.manifold = r.nonmanifold_edges == 0;

  // --- components through manifold edges, and consistent orientation by breadth-first search.
  // Face adjacency (CSR): neighbour and whether the shared edge runs the same way in both
  // (which means one of the two must be flipped).
  std::vector<Index> adj_start(nf + 1, 0);
  for (const MeshEdge& e : topo.edges) {
    if (e.face_count != 2) continue;
    ++adj_start[topo.edge_faces[e.first_face] + 1];
    ++adj_start[topo.edge_faces[e.first_face + 1] + 1];
  }
  std::partial_sum(adj_start.begin(), adj_start.end(), adj_start.begin());
  std::vector<std::pair<Index, bool>> adj(adj_start[nf]);
  {
    std::vector<Index> fill(adj_start.begin(), adj_start.end() - 1);
    for (const MeshEdge& e : topo.edges) {
      if (e.face_count != 2) continue;
      const Index f = topo.edge_faces[e.first_face], g = topo.edge_faces[e.first_face + 1];
      const bool same = topo.edge_forward[e.first_face] == topo.edge_forward[e.first_face + 1];
      adj[fill[f]++] = {g, same};
      adj[fill[g]++] = {f, same};
    }
  }
  std::vector<Index> comp(nf, -1);
  std::vector<char> flip(nf, 0);
  std::vector<Index> queue;
  queue.reserve(nf);
  Index ncomp = 0;
  for (std::size_t seed = 0; seed < nf; ++seed) {
    if (comp[seed] >= 0) continue;
    comp[seed] = ncomp;
    flip[seed] = 0;
    queue.clear();
    queue.push_back(static_cast<Index>(seed));
    for (std::size_t qi = 0; qi < queue.size(); ++qi) {
      const Index u = queue[qi];
      for (Index k = adj_start[u]; k < adj_start[u + 1]; ++k) {
        const Index v = adj[k].first;
        if (comp[v] >= 0) continue;
        comp[v] = ncomp;
        flip[v] = static_cast<char>(flip[u] ^ static_cast<char>(adj[k].second));
        queue.push_back(v);
      }
    }
    ++ncomp;
  }
  r.components = static_cast<std::size_t>(ncomp);
  r.component_list.assign(r.components, MeshComponent{});
  std::vector<std::size_t> conflicts(r.components, 0), flips(r.components, 0);
  std::vector<long> first_conflict(r.components, -1);
  for (std::size_t e = 0; e < topo.edges.size(); ++e) {
    const MeshEdge& me = topo.edges[e];
    if (me.face_count != 2) continue;
    const Index f = topo.edge_faces[me.first_face], g = topo.edge_faces[me.first_face + 1];
    const bool ff = topo.edge_forward[me.first_face] != static_cast<bool>(flip[f]);
    const bool fg = topo.edge_forward[me.first_face + 1] != static_cast<bool>(flip[g]);
    if (ff == fg) {
      ++conflicts[comp[f]];
      if (first_conflict[comp[f]] < 0) first_conflict[comp[f]] = static_cast<long>(e);
    }
  }
  for (std::size_t f = 0; f < nf; ++f) {
    ++r.component_list[comp[f]].triangles;
    flips[comp[f]] += flip[f] ? 1 : 0;
  }
  bool orientable = true;
  std::vector<bool> to_flip(nf, false);
  for (std::size_t c = 0; c < r.components; ++c) {
    if (conflicts[c] > 0) {
      orientable = false;
      r.orientation_conflicts += conflicts[c];
      const MeshEdge& me = topo.edges[first_conflict[c]];
      r.errors.push_back(name + " cannot be oriented consistently (a Moebius-like component): " +
                         std::to_string(conflicts[c]) + " conflicting edges in component " +
                         std::to_string(c) + ", the first at " + where(*mesh, me.v0, o));
    }
  }
  if (orientable) {
    // Keep the majority orientation in each component; the volume test below settles the rest.
    for (std::size_t f = 0; f < nf; ++f) {
      const std::size_t c = comp[f];
      const bool invert = 2 * flips[c] > r.component_list[c].triangles;
      to_flip[f] = (flip[f] != 0) != invert;
      if (to_flip[f]) ++r.reoriented_faces;
    }
    if (r.reoriented_faces > 0) {
      if (o.repair_orientation) {
        flipTriangles(mesh, &to_flip);
        r.warnings.push_back(
            name + " had inconsistent orientation: " + std::to_string(r.reoriented_faces) +
            " triangles flipped to match their neighbours");
      } else {
        r.errors.push_back(name + " has inconsistent orientation (" +
                           std::to_string(r.reoriented_faces) +
                           " triangles disagree with their neighbours) and repair_orientation "
                           "is off");
        r.reoriented_faces = 0;
      }
    }
  }
  r.oriented = orientable && (o.repair_orientation || r.reoriented_faces == 0);

  // --- per component: vertices, edges, boundary edges and loops, Euler characteristic, volume
  std::vector<Index> comp_face_start(r.components + 1, 0);
  for (std::size_t f = 0; f < nf; ++f) ++comp_face_start[comp[f] + 1];
  std::partial_sum(comp_face_start.begin(), comp_face_start.end(), comp_face_start.begin());
  std::vector<Index> comp_faces(nf);
  {
    std::vector<Index> fill(comp_face_start.begin(), comp_face_start.end() - 1);
    for (std::size_t f = 0; f < nf; ++f) comp_faces[fill[comp[f]]++] = static_cast<Index>(f);
  }
  {
    struct CompEdge {
      Index c, v0, v1;
      bool operator<(const CompEdge& o2) const {
        if (c != o2.c) return c < o2.c;
        if (v0 != o2.v0) return v0 < o2.v0;
        return v1 < o2.v1;
      }
      bool operator==(const CompEdge& o2) const { return c == o2.c && v0 == o2.v0 && v1 == o2.v1; }
    };
    std::vector<CompEdge> ce;
    ce.reserve(3 * nf);
    for (std::size_t f = 0; f < nf; ++f) {
      const Triangle& t = mesh->triangles[f];
      for (int k = 0; k < 3; ++k) {
        const Index a = t[k], b = t[(k + 1) % 3];
        ce.push_back(CompEdge{comp[f], std::min(a, b), std::max(a, b)});
      }
    }
    std::sort(ce.begin(), ce.end());
    std::vector<Index> parent(nv);
    std::iota(parent.begin(), parent.end(), 0);
    std::vector<Index> stamp(nv, -1);
    std::vector<std::vector<Index>> boundary_vertices(r.components);
    for (std::size_t i = 0; i < ce.size();) {
      std::size_t j = i;
      while (j < ce.size() && ce[j] == ce[i]) ++j;
      MeshComponent& mc = r.component_list[ce[i].c];
      ++mc.edges;
      if (j - i == 1) {
        ++mc.boundary_edges;
        const Index a = findRoot(parent, ce[i].v0), b = findRoot(parent, ce[i].v1);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
        boundary_vertices[ce[i].c].push_back(ce[i].v0);
      }
      i = j;
    }
    for (std::size_t c = 0; c < r.components; ++c) {
      MeshComponent& mc = r.component_list[c];
      for (Index k = comp_face_start[c]; k < comp_face_start[c + 1]; ++k) {
        for (Index v : mesh->triangles[comp_faces[k]]) {
          if (stamp[v] != static_cast<Index>(c)) {
            stamp[v] = static_cast<Index>(c);
            ++mc.vertices;
          }
        }
      }
      std::vector<Index> roots;
      for (Index v : boundary_vertices[c]) roots.push_back(findRoot(parent, v));
      std::sort(roots.begin(), roots.end());
      mc.boundary_loops =
          static_cast<std::size_t>(std::unique(roots.begin(), roots.end()) - roots.begin());
      mc.closed = mc.boundary_edges == 0;
      mc.euler_characteristic = static_cast<long>(mc.vertices) - static_cast<long>(mc.edges) +
                                static_cast<long>(mc.triangles);
      mc.genus = (2 - mc.euler_characteristic - static_cast<long>(mc.boundary_loops)) / 2;
      r.boundary_loops += mc.boundary_loops;
      r.genus += mc.genus;
      if (mc.closed) ++r.closed_components;
    }
  }
  r.euler_characteristic =
      static_cast<long>(nv) - static_cast<long>(r.edges) + static_cast<long>(nf);

  auto componentVolume = [&](std::size_t c) {
    double six_v = 0.0;
    for (Index k = comp_face_start[c]; k < comp_face_start[c + 1]; ++k) {
      const Triangle& t = mesh->triangles[comp_faces[k]];
      const Vec3 a = mesh->vertices[t[0]] - centre, b = mesh->vertices[t[1]] - centre,
                 cc = mesh->vertices[t[2]] - centre;
      six_v += a.dot(b.cross(cc));
    }
    return six_v / 6.0;
  };
  for (std::size_t c = 0; c < r.components; ++c) {
    r.component_list[c].volume_m3 = componentVolume(c);
    double area = 0.0;
    for (Index k = comp_face_start[c]; k < comp_face_start[c + 1]; ++k) {
      const Triangle& t = mesh->triangles[comp_faces[k]];
      area += 0.5 *
              triangleAreaVector2(mesh->vertices[t[0]], mesh->vertices[t[1]], mesh->vertices[t[2]])
                  .norm();
    }
    r.component_list[c].area_m2 = area;
  }

  // --- nesting of closed components (a cavity inside an organ must stay inside-out), and
  // inside-out components flipped. The nesting test is an exact winding number of each closed
  // component at a point of each other one; skipped (depth 0) when that would cost too much.
  if (orientable) {
    std::vector<std::size_t> closed_ids;
    for (std::size_t c = 0; c < r.components; ++c) {
      if (r.component_list[c].closed) closed_ids.push_back(c);
    }
    if (closed_ids.size() >= 2 && closed_ids.size() <= 64 &&
        closed_ids.size() * nf <= static_cast<std::size_t>(4e7)) {
      for (std::size_t ci : closed_ids) {
        const Triangle& t0 = mesh->triangles[comp_faces[comp_face_start[ci]]];
        const Vec3 probe =
            (mesh->vertices[t0[0]] + mesh->vertices[t0[1]] + mesh->vertices[t0[2]]) / 3.0;
        int depth = 0;
        for (std::size_t cj : closed_ids) {
          if (cj == ci) continue;
          double omega = 0.0;
          for (Index k = comp_face_start[cj]; k < comp_face_start[cj + 1]; ++k) {
            const Triangle& t = mesh->triangles[comp_faces[k]];
            omega += triangleSolidAngle(probe, mesh->vertices[t[0]], mesh->vertices[t[1]],
                                        mesh->vertices[t[2]]);
          }
          if (std::abs(omega / (4.0 * M_PI)) > 0.5) ++depth;
        }
        r.component_list[ci].nesting_depth = depth;
      }
    }
    const double tiny_volume = 1e-12 * diag * diag * diag;
    std::vector<bool> sel(nf, false);
    for (std::size_t c = 0; c < r.components; ++c) {
      MeshComponent& mc = r.component_list[c];
      const bool cavity = (mc.nesting_depth % 2) == 1;
      const bool inside_out = cavity ? mc.volume_m3 > tiny_volume : mc.volume_m3 < -tiny_volume;
      if (!inside_out) continue;
      if (!o.repair_orientation) {
        r.errors.push_back(name +
                           (r.components == 1 ? std::string() : " component " + std::to_string(c)) +
                           " is inside-out (signed volume " + fmt(mc.volume_m3) +
                           " m^3) and repair_orientation is off");
        continue;
      }
      mc.flipped = true;
      mc.volume_m3 = -mc.volume_m3;
      ++r.flipped_components;
      for (Index k = comp_face_start[c]; k < comp_face_start[c + 1]; ++k) sel[comp_faces[k]] = true;
      if (r.components == 1) {
        r.warnings.push_back(name + " is inside-out (negative signed volume " + fmt(-mc.volume_m3) +
                             " m^3): all triangles flipped");
      } else {
        r.warnings.push_back(name + " component " + std::to_string(c) + " (" +
                             std::to_string(mc.triangles) + " triangles" +
                             (cavity ? ", a cavity" : "") + ") is inside-out: flipped");
      }
    }
    if (r.flipped_components > 0) {
      flipTriangles(mesh, &sel);
      r.flipped = true;
    }
  }

  // --- totals
  r.area_m2 = surfaceArea(*mesh);
  r.volume_m3 = signedVolume(*mesh, centre);
  if (!r.closed) {
    const Index v = topo.edges[first_boundary].v0;
    r.warnings.push_back(name + " is not closed: " + std::to_string(r.boundary_edges) +
                         " boundary edges in " + std::to_string(r.boundary_loops) +
                         " loops, the first at " + where(*mesh, v, o) +
                         "; inside tests use the generalized winding number");
  }
  if (!r.manifold) {
    const MeshEdge& me = topo.edges[first_nonmanifold];
    r.warnings.push_back(name + " is not manifold: " + std::to_string(r.nonmanifold_edges) +
                         " edges with more than two triangles, the first between " +
                         where(*mesh, me.v0, o) + " and " + where(*mesh, me.v1, o));
  }
  if (std::abs(r.volume_m3) <= 1e-12 * diag * diag * diag) {
    r.errors.push_back(name + " encloses zero volume (" + fmt(r.volume_m3) +
                       " m^3): a flat or open sheet cannot bound an organ");
  }
  // After zero volume: a flat sheet is open too, and its zero volume is the first defect.
  if (!r.closed && r.edges > 0 &&
      static_cast<double>(r.boundary_edges) >
          o.max_boundary_edge_fraction * static_cast<double>(r.edges)) {
    r.errors.push_back(
        name + " is mostly open: " + std::to_string(r.boundary_edges) + " of its " +
        std::to_string(r.edges) + " edges are boundary edges (" +
        fmt(100.0 * static_cast<double>(r.boundary_edges) / static_cast<double>(r.edges)) +
        " %, above the " + fmt(100.0 * o.max_boundary_edge_fraction) +
        " % allowed): it does not bound an organ");
  }
  if (r.errors.empty() && (!r.closed || !r.manifold)) {
    r.winding_volume_m3 = windingVolume(*mesh, o.winding_volume_grid);
    const double hull = std::abs(r.volume_m3);
    const double diff = std::abs(r.winding_volume_m3 - hull) / hull;
    if (diff > o.max_winding_volume_difference) {
      r.errors.push_back(name + " does not bound a solid: its winding-number volume " +
                         fmt(r.winding_volume_m3) + " m^3 differs from its closed-hull volume " +
                         fmt(hull) + " m^3 by " + fmt(100.0 * diff) + " % (above the " +
                         fmt(100.0 * o.max_winding_volume_difference) +
                         " % allowed): its holes or overlapping sheets leave what is inside "
                         "undefined");
    }
  }
  finishReport(&r, *mesh);
  return r;
}

void requireUsable(const MeshReport& report) {
  if (report.usable()) return;
  std::string m = report.errors.front();
  if (report.errors.size() > 1) {
    m += " (and " + std::to_string(report.errors.size() - 1) + " more errors)";
  }
  throw MeshDefect(m);
}

std::string meshReportJson(const MeshReport& report, int indent) {
  JsonWriter w(indent);
  w.beginObject();
  writeMeshReportFields(report, &w);
  w.endObject();
  return w.str();
}

void writeMeshReportFields(const MeshReport& r, JsonWriter* json) {
  JsonWriter& w = *json;
  w.field("name", r.name).field("usable", r.usable());
  w.field("vertices", r.vertices).field("triangles", r.triangles).field("edges", r.edges);
  w.field("input_vertices", r.input_vertices).field("input_triangles", r.input_triangles);
  w.field("merged_vertices", r.merged_vertices);
  w.field("unreferenced_vertices", r.unreferenced_vertices);
  w.field("closed", r.closed).field("manifold", r.manifold).field("oriented", r.oriented);
  w.field("boundary_edges", r.boundary_edges).field("boundary_loops", r.boundary_loops);
  w.field("nonmanifold_edges", r.nonmanifold_edges);
  w.field("degenerate_faces", r.degenerate_faces).field("duplicate_faces", r.duplicate_faces);
  w.field("reoriented_faces", r.reoriented_faces);
  w.field("orientation_conflicts", r.orientation_conflicts);
  w.field("flipped", r.flipped).field("flipped_components", r.flipped_components);
  w.field("components", r.components).field("closed_components", r.closed_components);
  w.field("euler_characteristic", r.euler_characteristic).field("genus", r.genus);
  w.field("volume_m3", r.volume_m3).field("area_m2", r.area_m2);
  if (std::isnan(r.winding_volume_m3)) {
    w.key("winding_volume_m3").null();
  } else {
    w.field("winding_volume_m3", r.winding_volume_m3);
  }
  if (r.bbox_m.empty()) {
    w.key("bbox_min_m").null().key("bbox_max_m").null();
  } else {
    w.field("bbox_min_m", r.bbox_m.min).field("bbox_max_m", r.bbox_m.max);
  }
  w.key("component_list").beginArray();
  for (const MeshComponent& c : r.component_list) {
    w.beginObject();
    w.field("triangles", c.triangles).field("vertices", c.vertices).field("closed", c.closed);
    w.field("boundary_edges", c.boundary_edges).field("boundary_loops", c.boundary_loops);
    w.field("euler_characteristic", c.euler_characteristic).field("genus", c.genus);
    w.field("volume_m3", c.volume_m3).field("area_m2", c.area_m2);
    w.field("nesting_depth", c.nesting_depth).field("flipped", c.flipped);
    w.endObject();
  }
  w.endArray();
  w.field("warnings", r.warnings).field("errors", r.errors);
}

std::string MeshReport::text() const {
  std::ostringstream os;
  auto yn = [](bool b) { return b ? "yes" : "no"; };
  os << "mesh " << name << "\n";
  os << "  vertices        " << vertices << " (" << input_vertices << " read, " << merged_vertices
     << " merged, " << unreferenced_vertices << " unreferenced removed)\n";
  os << "  triangles       " << triangles << " (" << input_triangles << " read, "
     << degenerate_faces << " degenerate and " << duplicate_faces << " duplicate removed)\n";
  os << "  edges           " << edges << " (" << boundary_edges << " boundary in " << boundary_loops
     << " loops, " << nonmanifold_edges << " non-manifold)\n";
  os << "  closed          " << yn(closed) << "\n";
  os << "  manifold        " << yn(manifold) << "\n";
  os << "  oriented        " << yn(oriented) << " (" << reoriented_faces
     << " triangles reoriented, " << flipped_components << " inside-out components flipped)\n";
  os << "  components      " << components << " (" << closed_components << " closed)\n";
  os << "  euler (V-E+F)   " << euler_characteristic << "\n";
  os << "  genus           " << genus << "\n";
  os << "  area            " << fmt(area_m2) << " m^2\n";
  os << "  volume          " << fmt(volume_m3) << " m^3 (" << fmt(volume_m3 * 1e6) << " cm^3)\n";
  if (!std::isnan(winding_volume_m3)) {
    os << "  winding volume  " << fmt(winding_volume_m3) << " m^3 (winding number > 1/2)\n";
  }
  if (!bbox_m.empty()) {
    os << "  bounding box    [" << fmt(bbox_m.min.x()) << ", " << fmt(bbox_m.min.y()) << ", "
       << fmt(bbox_m.min.z()) << "] .. [" << fmt(bbox_m.max.x()) << ", " << fmt(bbox_m.max.y())
       << ", " << fmt(bbox_m.max.z()) << "] m\n";
  }
  if (component_list.size() > 1) {
    const std::size_t shown = std::min<std::size_t>(component_list.size(), 10);
    for (std::size_t c = 0; c < shown; ++c) {
      const MeshComponent& mc = component_list[c];
      os << "  component " << c << "     " << mc.triangles << " triangles, "
         << (mc.closed ? "closed" : "open") << ", genus " << mc.genus << ", volume "
         << fmt(mc.volume_m3) << " m^3" << (mc.nesting_depth % 2 ? " (cavity)" : "")
         << (mc.flipped ? " (flipped)" : "") << "\n";
    }
    if (shown < component_list.size()) {
      os << "  ... " << component_list.size() - shown << " more components\n";
    }
  }
  for (const std::string& w : warnings) os << "  warning: " << w << "\n";
  for (const std::string& e : errors) os << "  error: " << e << "\n";
  os << "  status          " << (usable() ? "usable" : "NOT usable") << "\n";
  return os.str();
}

}  // namespace core
}  // namespace particle_organ_model
