// The phantom's boundary files: contour tracing (marching squares) and the generator that writes
// the meshes and the RTSTRUCT (shapes' implicit shapes and RTSTRUCT writer, mesh's writers).
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <map>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/geometry/marching_cubes.hpp"
#include "particle_organ_model/core/mesh/mesh_io.hpp"
#include "particle_organ_model/core/shapes/contour_stack.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"
#include "particle_organ_model/core/shapes/rtstruct.hpp"
#include "particle_organ_model/phantom/phantom.hpp"

namespace particle_organ_model {
namespace core {

// ---------------------------------------------------------------------------------------------
// Contour tracing (marching squares on each slice).

PlanarContours traceContours(const std::string& spec, double spacing, double pixel) {
  if (!std::isfinite(spacing) || spacing <= 0.0) {
    throw InvalidArgument("traceContours: spacing must be > 0");
  }
  if (!std::isfinite(pixel) || pixel <= 0.0) {
    throw InvalidArgument("traceContours: pixel must be > 0");
  }
  const ImplicitShapePtr shape = parseShape(spec);
  const Aabb b = shape->bounds();
  // Grid padded by two pixels so that the border is outside and every loop closes.
  const double x0 = b.min.x() - 2.0 * pixel, y0 = b.min.y() - 2.0 * pixel;
  const int nx = static_cast<int>(std::ceil((b.max.x() - b.min.x()) / pixel)) + 5;
  const int ny = static_cast<int>(std::ceil((b.max.y() - b.min.y()) / pixel)) + 5;
  if (static_cast<double>(nx) * ny > 4e7) throw LimitExceeded("traceContours: grid too large");
  // Slices on a grid aligned to multiples of `spacing` (as CT slice positions are).
  const double zs = std::ceil(b.min.z() / spacing) * spacing;

  PlanarContours out;
  std::vector<double> f(static_cast<std::size_t>(nx) * ny);
  for (int k = 0;; ++k) {
    const double z = zs + k * spacing;
    if (z > b.max.z()) break;
    bool any_inside = false;
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const bool border = i == 0 || j == 0 || i == nx - 1 || j == ny - 1;
        double v = shape->signedDistance(Vec3(x0 + i * pixel, y0 + j * pixel, z));
        if (border) v = std::max(v, pixel);
        if (v == 0.0) v = 1e-12;  // no grid value exactly on the level set
        f[static_cast<std::size_t>(j) * nx + i] = v;
        any_inside = any_inside || v < 0.0;
      }
    }
    if (!any_inside) continue;
    auto at = [&](int i, int j) { return f[static_cast<std::size_t>(j) * nx + i]; };
    // Edge ids: horizontal (i,j)-(i+1,j): 2 (j nx + i); vertical (i,j)-(i,j+1): 2 (j nx + i) + 1.
    auto hEdge = [&](int i, int j) { return 2L * (static_cast<long>(j) * nx + i); };
    auto vEdge = [&](int i, int j) { return 2L * (static_cast<long>(j) * nx + i) + 1; };
    auto edgePoint = [&](long id) {
      const long cell = id / 2;
      const int i = static_cast<int>(cell % nx), j = static_cast<int>(cell / nx);
      const double fa = at(i, j);
      const double fb = (id % 2 == 0) ? at(i + 1, j) : at(i, j + 1);
      const double t = fa / (fa - fb);
      const double x = x0 + (i + (id % 2 == 0 ? t : 0.0)) * pixel;
      const double y = y0 + (j + (id % 2 == 1 ? t : 0.0)) * pixel;
      return Vec3(x, y, z);
    };
    std::map<long, std::vector<long>> links;  // edge -> the edges it is joined to
    auto segment = [&](long a, long c) {
      links[a].push_back(c);
      links[c].push_back(a);
    };
    for (int j = 0; j + 1 < ny; ++j) {
      for (int i = 0; i + 1 < nx; ++i) {
        const int c = (at(i, j) < 0 ? 1 : 0) | (at(i + 1, j) < 0 ? 2 : 0) |
                      (at(i + 1, j + 1) < 0 ? 4 : 0) | (at(i, j + 1) < 0 ? 8 : 0);
        if (c == 0 || c == 15) continue;
        const long e0 = hEdge(i, j), e1 = vEdge(i + 1, j), e2 = hEdge(i, j + 1), e3 = vEdge(i, j);
        if (c == 5 || c == 10) {  // saddle: decide by the cell centre
          const bool centre_in =
              0.25 * (at(i, j) + at(i + 1, j) + at(i + 1, j + 1) + at(i, j + 1)) < 0.0;
          if ((c == 5) == centre_in) {
            segment(e0, e1);
            segment(e2, e3);
          } else {
            segment(e3, e0);
            segment(e1, e2);
          }
          continue;
        }
        std::vector<long> crossed;
        const bool in0 = c & 1, in1 = c & 2, in2 = c & 4, in3 = c & 8;
        if (in0 != in1) crossed.push_back(e0);
        if (in1 != in2) crossed.push_back(e1);
        if (in2 != in3) crossed.push_back(e2);
        if (in3 != in0) crossed.push_back(e3);
        if (crossed.size() == 2) segment(crossed[0], crossed[1]);
      }
    }
    // Chain the segments into loops.
    std::vector<std::vector<Vec3>> loops;
    std::map<long, bool> used;
    for (const auto& kv : links) {
      if (used[kv.first]) continue;
      std::vector<Vec3> loop;
      long prev = -1, cur = kv.first;
      while (!used[cur]) {
        used[cur] = true;
        loop.push_back(edgePoint(cur));
        const auto& nb = links[cur];
        long next = -1;
        for (long n : nb) {
          if (n != prev && !used[n]) {
            next = n;
            break;
          }
        }
        if (next < 0) break;
        prev = cur;
        cur = next;
      }
      if (loop.size() >= 3) loops.push_back(std::move(loop));
    }
    // Orientation: outer loops counter-clockwise, holes clockwise (nesting by containment).
    auto area = [](const std::vector<Vec3>& p) {
      double a = 0.0;
      for (std::size_t q = 0; q < p.size(); ++q) {
        const Vec3& u = p[q];
        const Vec3& w = p[(q + 1) % p.size()];
        a += u.x() * w.y() - w.x() * u.y();
      }
      return 0.5 * a;
    };
    auto contains = [](const std::vector<Vec3>& p, const Vec3& t) {
      bool in = false;
      for (std::size_t q = 0, r = p.size() - 1; q < p.size(); r = q++) {
        if ((p[q].y() > t.y()) != (p[r].y() > t.y()) &&
            t.x() < (p[r].x() - p[q].x()) * (t.y() - p[q].y()) / (p[r].y() - p[q].y()) + p[q].x()) {
          in = !in;
        }
      }
      return in;
    };
    for (std::size_t q = 0; q < loops.size(); ++q) {
      int depth = 0;
      for (std::size_t r = 0; r < loops.size(); ++r) {
        if (r != q && contains(loops[r], loops[q][0])) ++depth;
      }
      const bool hole = depth % 2 == 1;
      const double a = area(loops[q]);
      if ((a < 0.0) != hole) std::reverse(loops[q].begin(), loops[q].end());
    }
    out.slice_z.push_back(z);
    out.polygons.push_back(std::move(loops));
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Files.

std::vector<PhantomFile> writePhantomFiles(const std::string& dir, const PhantomDesign& d) {
  const PhantomSpecs s = phantomSpecs(d);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw Error(ErrorCode::kAccessDenied, "phantom: cannot create directory " + dir);
  std::vector<PhantomFile> files;

  auto writeMesh = [&](const std::string& organ, const std::string& spec, const std::string& name,
                       double resolution) {
    const TriangleMesh mesh = parseShape(spec)->toMesh(resolution);
    const std::string path = dir + "/" + name;
    writeMeshFile(path, mesh, LengthUnit::kMillimetre);
    PhantomFile f;
    f.organ = organ;
    f.path = path;
    f.kind = name.substr(name.size() - 3) + "-mm";
    f.volume_m3 = polygonisedVolume(mesh);
    f.elements = mesh.triangles.size();
    files.push_back(f);
  };
  writeMesh("liver", s.liver, "liver.stl", d.mesh_resolution);
  writeMesh("body", s.body, "body.obj", d.body_mesh_resolution);

  // The structure set, as a planning system would export it: every organ of the thorax traced on
  // CT-like slices; the config reads the lungs, the liver and the tumour zone from it by ROI name.
  RtStructureSet rt;
  rt.label = "POM PHANTOM";
  rt.patient_name = "PHANTOM^THORAX";
  rt.patient_id = "POM-PHANTOM-1";
  rt.frame_of_reference_uid = "1.2.826.0.1.3680043.10.1085.1.1";  // fixed: a stable frame
  const std::vector<std::pair<std::string, std::string>> rois = {{"left_lung", s.left_lung},
                                                                 {"right_lung", s.right_lung},
                                                                 {"liver", s.liver},
                                                                 {"tumour_gtv", s.tumour}};
  const std::array<std::array<int, 3>, 4> colours = {
      {{{80, 160, 255}}, {{80, 200, 255}}, {{160, 60, 40}}, {{255, 0, 0}}}};
  for (std::size_t k = 0; k < rois.size(); ++k) {
    const PlanarContours pc = traceContours(rois[k].second, d.contour_spacing, d.contour_pixel);
    RtStructRoi r;
    r.number = static_cast<int>(k) + 1;
    r.name = rois[k].first;
    r.color = colours[k];
    r.interpreted_type = rois[k].first == "tumour_gtv" ? "GTV" : "ORGAN";
    for (const auto& slice : pc.polygons)
      for (const auto& poly : slice) r.contours.push_back(poly);
    rt.rois.push_back(std::move(r));
  }
  const std::string rt_path = dir + "/thorax_rtstruct.dcm";
  writeRtStruct(rt_path, rt);
  // The config reads the lungs, the liver and the tumour zone from this file (`rtstruct` +
  // `roi`: the ROI's contours closed by ContourBoundary). One entry per ROI, read back.
  for (const auto& roi : rois) {
    const ContourStack stack = contourStackFromRoi(readRtStructRoi(rt_path, roi.first));
    PhantomFile rf;
    rf.organ = roi.first;
    rf.path = rt_path;
    rf.kind = "rtstruct";
    rf.volume_m3 = stack.planimetricVolume();
    rf.elements = stack.totalPolygons();
    files.push_back(rf);
  }
  return files;
}

}  // namespace core
}  // namespace particle_organ_model
