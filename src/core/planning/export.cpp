// The 4D export: phase sampling, axial slicing of the deformed surfaces, the targets' ITVs, the
// pull DVF.
#include "particle_organ_model/core/planning/export.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <unordered_map>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/geometry/boundary.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"
#include "particle_organ_model/core/planning/envelope.hpp"
#include "particle_organ_model/core/planning/target.hpp"
#include "particle_organ_model/core/recon/organ_builder.hpp"

namespace particle_organ_model {
namespace core {
namespace {

constexpr double kWeld = 1e-9;  // [m] vertices closer than this are one

double frac(double x) { return x - std::floor(x); }

/// poly6 kernel shape (1 - q^2)^3 for q = d / h < 1.
double poly6(double d2, double h2) {
  if (d2 >= h2) return 0.0;
  const double s = 1.0 - d2 / h2;
  return s * s * s;
}

double shoelace(const std::vector<Vec3>& p) {
  double a = 0.0;
  for (std::size_t q = 0; q < p.size(); ++q) {
    const Vec3& u = p[q];
    const Vec3& w = p[(q + 1) % p.size()];
    a += u.x() * w.y() - w.x() * u.y();
  }
  return 0.5 * a;
}

bool containsXY(const std::vector<Vec3>& p, const Vec3& t) {
  bool in = false;
  for (std::size_t q = 0, r = p.size() - 1; q < p.size(); r = q++) {
    if ((p[q].y() > t.y()) != (p[r].y() > t.y()) &&
        t.x() < (p[r].x() - p[q].x()) * (t.y() - p[q].y()) / (p[r].y() - p[q].y()) + p[q].x()) {
      in = !in;
    }
  }
  return in;
}

/// Particles hashed into cubic cells of size `cell` (for gathers around points).
class CellHash {
 public:
  CellHash(const std::vector<Vec3>& points, double cell) : cell_(cell) {
    for (std::size_t i = 0; i < points.size(); ++i) cells_[key(points[i])].push_back(i);
  }
  template <typename F>
  void around(const Vec3& p, F&& f) const {
    const std::array<long long, 3> c = coords(p);
    for (long long dz = -1; dz <= 1; ++dz)
      for (long long dy = -1; dy <= 1; ++dy)
        for (long long dx = -1; dx <= 1; ++dx) {
          const auto it = cells_.find(pack({{c[0] + dx, c[1] + dy, c[2] + dz}}));
          if (it == cells_.end()) continue;
          for (std::size_t i : it->second) f(i);
        }
  }

 private:
  std::array<long long, 3> coords(const Vec3& p) const {
    return {{static_cast<long long>(std::floor(p.x() / cell_)),
             static_cast<long long>(std::floor(p.y() / cell_)),
             static_cast<long long>(std::floor(p.z() / cell_))}};
  }
  static std::uint64_t pack(const std::array<long long, 3>& c) {
    return (static_cast<std::uint64_t>(c[0] & 0x1FFFFF) << 42) |
           (static_cast<std::uint64_t>(c[1] & 0x1FFFFF) << 21) |
           static_cast<std::uint64_t>(c[2] & 0x1FFFFF);
  }
  std::uint64_t key(const Vec3& p) const { return pack(coords(p)); }
  double cell_;
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> cells_;
};

std::string percentTag(int bin, int phases) {
  char buf[8];
  std::snprintf(buf, sizeof(buf), "%02d",
                static_cast<int>(std::lround(100.0 * bin / static_cast<double>(phases))));
  return buf;
}

}  // namespace

void ExportOptions::validate() const {
  if (phases < 2 || phases > 100) throw InvalidArgument("export: phases must be in [2, 100]");
  if (!std::isfinite(slice) || slice <= 0.0) throw InvalidArgument("export: slice must be > 0");
  if (!std::isfinite(dvf_voxel) || dvf_voxel <= 0.0)
    throw InvalidArgument("export: dvf_voxel must be > 0");
  if (warmup_cycles < 0) throw InvalidArgument("export: warmup_cycles must be >= 0");
  if (!std::isfinite(support) || support < 1.0 || support > 10.0)
    throw InvalidArgument("export: support must be in [1, 10] particle radii");
  if (!std::isfinite(margin) || margin < 0.0) throw InvalidArgument("export: margin must be >= 0");
  if (max_voxels < 1) throw InvalidArgument("export: max_voxels must be >= 1");
  if (!std::isfinite(max_time) || max_time <= 0.0)
    throw InvalidArgument("export: max_time must be > 0");
  if (!std::isfinite(itv_voxel) || itv_voxel < 1e-4)
    throw InvalidArgument("export: itv_voxel must be >= 0.1 mm");
  if (max_itv_voxels < 1) throw InvalidArgument("export: max_itv_voxels must be >= 1");
}

std::vector<std::vector<Vec3>> sliceMeshAxial(const TriangleMesh& mesh, double spacing,
                                              std::size_t* dropped) {
  if (!std::isfinite(spacing) || spacing <= 0.0)
    throw InvalidArgument("sliceMeshAxial: spacing must be > 0");
  if (dropped) *dropped = 0;
  // Weld coincident vertices so that a crossed edge is shared by its two triangles.
  std::map<std::array<long long, 3>, int> welded;
  std::vector<int> id(mesh.vertices.size());
  std::vector<Vec3> v;
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Vec3& p = mesh.vertices[i];
    const std::array<long long, 3> k = {
        {std::llround(p.x() / kWeld), std::llround(p.y() / kWeld), std::llround(p.z() / kWeld)}};
    const auto ins = welded.emplace(k, static_cast<int>(v.size()));
    if (ins.second) v.push_back(p);
    id[i] = ins.first->second;
  }
  Aabb b;
  for (const Vec3& p : v) b.extend(p);
  std::vector<std::vector<Vec3>> out;
  if (v.empty()) return out;
  const long long k0 = static_cast<long long>(std::ceil(b.min.z() / spacing));
  const long long k1 = static_cast<long long>(std::floor(b.max.z() / spacing));
  using Edge = std::pair<int, int>;
  for (long long k = k0; k <= k1; ++k) {
    const double z = static_cast<double>(k) * spacing;
    std::map<Edge, std::vector<Edge>> links;
    std::map<Edge, Vec3> point;
    auto crossing = [&](int a, int c) {
      const Edge e(std::min(a, c), std::max(a, c));
      if (!point.count(e)) {
        const double sa = v[e.first].z() - z, sc = v[e.second].z() - z;
        const double t = sa / (sa - sc);
        point[e] = v[e.first] + t * (v[e.second] - v[e.first]);
        point[e].z() = z;
      }
      return e;
    };
    for (const Triangle& t : mesh.triangles) {
      const int a[3] = {id[t[0]], id[t[1]], id[t[2]]};
      if (a[0] == a[1] || a[1] == a[2] || a[0] == a[2]) continue;
      bool above[3];
      int n_above = 0;
      for (int q = 0; q < 3; ++q) {
        above[q] = v[a[q]].z() >= z;  // on the plane counts as above: no degenerate crossing
        n_above += above[q] ? 1 : 0;
      }
      if (n_above == 0 || n_above == 3) continue;
      std::vector<Edge> crossed;
      for (int q = 0; q < 3; ++q)
        if (above[q] != above[(q + 1) % 3]) crossed.push_back(crossing(a[q], a[(q + 1) % 3]));
      links[crossed[0]].push_back(crossed[1]);
      links[crossed[1]].push_back(crossed[0]);
    }
    std::vector<std::vector<Vec3>> loops;
    std::map<Edge, bool> used;
    for (const auto& kv : links) {
      if (used[kv.first]) continue;
      std::vector<Vec3> loop;
      Edge cur = kv.first;
      bool closed = false;
      while (true) {
        used[cur] = true;
        const Vec3& p = point[cur];
        if (loop.empty() || (p - loop.back()).norm() > kWeld) loop.push_back(p);
        const std::vector<Edge>& nb = links[cur];
        const Edge* next = nullptr;
        for (const Edge& n : nb)
          if (!used[n]) {
            next = &n;
            break;
          }
        if (!next) {
          closed = nb.size() == 2 && (nb[0] == kv.first || nb[1] == kv.first);
          break;
        }
        cur = *next;
      }
      if (loop.size() >= 2 && (loop.front() - loop.back()).norm() <= kWeld) loop.pop_back();
      if (!closed || loop.size() < 3) {
        if (dropped) ++*dropped;
        continue;
      }
      loops.push_back(std::move(loop));
    }
    // Outer loops counter-clockwise, holes clockwise (nesting depth by containment).
    for (std::size_t q = 0; q < loops.size(); ++q) {
      int depth = 0;
      for (std::size_t r = 0; r < loops.size(); ++r)
        if (r != q && containsXY(loops[r], loops[q][0])) ++depth;
      const bool hole = depth % 2 == 1;
      if ((shoelace(loops[q]) < 0.0) != hole) std::reverse(loops[q].begin(), loops[q].end());
    }
    for (auto& l : loops) out.push_back(std::move(l));
  }
  return out;
}

double planimetricVolume(const std::vector<std::vector<Vec3>>& polygons, double spacing) {
  double a = 0.0;
  for (const auto& p : polygons) a += shoelace(p);
  return a * spacing;
}

std::vector<float> shepardField(const VoxelGrid& grid, const std::vector<Vec3>& positions,
                                const std::vector<double>& radii, const std::vector<Vec3>& values,
                                double support) {
  if (positions.size() != radii.size() || positions.size() != values.size())
    throw InvalidArgument("shepardField: positions, radii and values differ in size");
  if (!(support > 0.0)) throw InvalidArgument("shepardField: support must be > 0");
  const std::size_t n = grid.count();
  std::vector<float> out(3 * n, 0.0f), wsum(n, 0.0f);
  // Scatter: each particle adds w * value to the grid points within its support.
  for (std::size_t p = 0; p < positions.size(); ++p) {
    const double h = support * radii[p], h2 = h * h;
    const Vec3& x = positions[p];
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] =
          std::max(0, static_cast<int>(std::ceil((x[a] - h - grid.origin[a]) / grid.spacing[a])));
      hi[a] = std::min(grid.dims[a] - 1,
                       static_cast<int>(std::floor((x[a] + h - grid.origin[a]) / grid.spacing[a])));
    }
    for (int k = lo[2]; k <= hi[2]; ++k)
      for (int j = lo[1]; j <= hi[1]; ++j)
        for (int i = lo[0]; i <= hi[0]; ++i) {
          const double w = poly6((grid.centre(i, j, k) - x).squaredNorm(), h2);
          if (w <= 0.0) continue;
          const std::size_t q = grid.index(i, j, k);
          wsum[q] += static_cast<float>(w);
          for (int a = 0; a < 3; ++a) out[3 * q + a] += static_cast<float>(w * values[p][a]);
        }
  }
  for (std::size_t q = 0; q < n; ++q) {
    if (wsum[q] <= 0.0f) continue;
    for (int a = 0; a < 3; ++a) out[3 * q + a] /= wsum[q];
  }
  return out;
}

std::vector<Vec3> displacePoints(const std::vector<Vec3>& points, const std::vector<Vec3>& from,
                                 const std::vector<Vec3>& to, const std::vector<double>& radii,
                                 double support) {
  if (from.size() != to.size() || from.size() != radii.size())
    throw InvalidArgument("displacePoints: from, to and radii differ in size");
  std::vector<Vec3> out = points;
  if (from.empty()) return out;
  const double hmax = support * *std::max_element(radii.begin(), radii.end());
  const CellHash hash(from, hmax);
  for (Vec3& p : out) {
    double ws = 0.0;
    Vec3 u = Vec3::Zero();
    hash.around(p, [&](std::size_t i) {
      const double h = support * radii[i];
      const double w = poly6((p - from[i]).squaredNorm(), h * h);
      ws += w;
      u += w * (to[i] - from[i]);
    });
    if (ws > 0.0) p += u / ws;
  }
  return out;
}

namespace {

/// The rest surface of every zone that has one (shape or mesh zones), per organ index.
struct ZoneSurface {
  int organ;
  std::string name;
  TriangleMesh rest;
};

std::vector<ZoneSurface> zoneSurfaces(const World& world, double resolution) {
  std::vector<ZoneSurface> out;
  const std::vector<std::string> names = world.organNames();
  for (const OrganConfig& o : world.scene().organs) {
    const int organ =
        static_cast<int>(std::find(names.begin(), names.end(), o.name) - names.begin());
    for (const ZoneConfig& z : o.zones) {
      if (z.kind == ZoneConfig::Kind::kLayer) continue;
      ZoneSurface s;
      s.organ = organ;
      s.name = z.name;
      s.rest = makeZoneBoundary(z)->toMesh(resolution);
      out.push_back(std::move(s));
    }
  }
  return out;
}

PhaseSample takeSample(const World& world, const std::vector<ZoneSurface>& zones,
                       TargetTracker* tracker, int bin, double support) {
  PhaseSample s;
  s.bin = bin;
  s.time = world.time();
  s.phase = world.respirationPhase();
  s.amplitude = world.respirationAmplitude();
  for (NamedMesh& m : world.surfaces()) {
    s.surfaces.push_back(std::move(m));
    s.kinds.push_back("organ");
  }
  const ParticleSet& ps = world.particles();
  s.positions = ps.position;
  for (const ZoneSurface& z : zones) {
    std::vector<Vec3> from, to;
    std::vector<double> radii;
    for (std::size_t i = 0; i < ps.size(); ++i) {
      if (ps.organ[i] != z.organ) continue;
      from.push_back(world.restPositions()[i]);
      to.push_back(ps.position[i]);
      radii.push_back(ps.radius[i]);
    }
    NamedMesh m;
    m.name = z.name;
    m.mesh.triangles = z.rest.triangles;
    m.mesh.vertices = displacePoints(z.rest.vertices, from, to, radii, support);
    s.surfaces.push_back(std::move(m));
    s.kinds.push_back("zone");
  }
  // Targets with a surface, as ~targets gives them (the tracker's binding, not the zone's).
  tracker->sync(world);
  for (TargetState& t : tracker->states(world, true)) {
    if (!t.has_surface) continue;
    if (!t.finite())
      throw Error(ErrorCode::kNumericalError,
                  "export: target '" + t.name +
                      "' is not finite at t = " + formatNumber(world.time()) + " s");
    s.surfaces.push_back(NamedMesh{t.name, std::move(t.surface)});
    s.kinds.push_back("target");
  }
  for (const OrganMetrics& m : world.metrics())
    for (const auto& t : m.tracked_points) s.tracked[m.name + "." + t.first] = t.second;
  return s;
}

}  // namespace

std::vector<PhaseSample> samplePhases(
    World* world, const ExportOptions& options,
    const std::function<void(double, const std::string&)>& progress) {
  options.validate();
  const RespirationConfig::Model model = world->scene().respiration.model;
  if (model == RespirationConfig::Model::kNone || model == RespirationConfig::Model::kLive) {
    throw ConfigError(std::string("export: the scene's respiration driver is ") +
                      (model == RespirationConfig::Model::kNone ? "none" : "live") +
                      ": there is no breathing phase to bin (set respiration: lujan, sinusoid "
                      "or trace)");
  }
  const std::vector<ZoneSurface> zones = zoneSurfaces(*world, 0.5 * options.slice);
  TargetTracker tracker(*world);
  std::vector<PhaseSample> out;
  int crossings = 0;  // of phase 0
  int next_bin = -1;  // -1: warming up
  double prev = world->respirationPhase();
  const double t_end = world->time() + options.max_time;
  while (static_cast<int>(out.size()) < options.phases) {
    if (world->time() > t_end) {
      throw LimitExceeded(
          "export: the sampled cycle (after " + std::to_string(options.warmup_cycles) +
          " warm-up cycles) was not " + "complete after " + formatNumber(options.max_time) +
          " s of simulated time (" + std::to_string(crossings) + " crossings of end-exhale, " +
          std::to_string(out.size()) + " phases sampled)");
    }
    const StepReport r = world->step();
    if (!r.ok) {
      throw Error(ErrorCode::kNumericalError, "export: step refused at t = " +
                                                  formatNumber(world->time()) + " s: " + r.message);
    }
    const double p = world->respirationPhase();
    const double advance = frac(p - prev);
    // Crossed phase target: prev < target <= p going forwards (less than half a cycle per step).
    auto crossed = [&](double target) {
      const double d = frac(target - prev);
      return advance < 0.5 && d > 0.0 && d <= advance;
    };
    if (next_bin < 0) {
      if (crossed(0.0)) {
        ++crossings;
        if (crossings > options.warmup_cycles) next_bin = 0;
      }
    }
    while (next_bin >= 0 && next_bin < options.phases &&
           (next_bin == static_cast<int>(out.size())) &&
           (next_bin == 0 ? true : crossed(static_cast<double>(next_bin) / options.phases))) {
      out.push_back(takeSample(*world, zones, &tracker, next_bin, options.support));
      if (progress)
        progress(static_cast<double>(out.size()) / options.phases,
                 "phase " + percentTag(next_bin, options.phases) +
                     " % at t = " + formatNumber(world->time()) + " s");
      ++next_bin;
    }
    if (next_bin < 0 && progress && world->stepCount() % 200 == 0)
      progress(0.0, "warm-up: t = " + formatNumber(world->time()) + " s, phase " + formatNumber(p));
    prev = p;
  }
  return out;
}

std::vector<ExportItv> phaseItvs(const std::vector<PhaseSample>& samples,
                                 const ExportOptions& options) {
  options.validate();
  std::vector<ExportItv> out;
  if (samples.empty()) return out;
  EnvelopeOptions eo;
  eo.voxel = options.itv_voxel;
  eo.max_voxels = options.max_itv_voxels;
  const PhaseSample& first = samples.front();
  for (std::size_t m = 0; m < first.surfaces.size(); ++m) {
    if (first.kinds[m] != "target") continue;
    std::vector<EnvelopeSample> es;
    ExportItv itv;
    itv.target = first.surfaces[m].name;
    itv.roi = "ITV_" + itv.target;
    for (const PhaseSample& s : samples) {
      if (s.surfaces.size() != first.surfaces.size() || s.surfaces[m].name != itv.target)
        throw Error(ErrorCode::kInternal, "export: the phases' surfaces differ");
      EnvelopeSample e;
      e.time = s.time;
      e.phase = s.phase;
      const MeshMoments mm = meshMoments(s.surfaces[m].mesh);
      e.centroid = mm.centroid;
      e.volume = mm.volume;
      e.vertices = s.surfaces[m].mesh.vertices;
      es.push_back(std::move(e));
    }
    MotionEnvelope env = envelopeFromSamples(es, first.surfaces[m].mesh.triangles, eo);
    itv.mesh = std::move(env.itv);
    itv.volume = env.itv_volume;
    itv.voxels = env.itv_voxels;
    itv.target_volume_max = env.volume_max;
    out.push_back(std::move(itv));
  }
  return out;
}

VoxelGrid dvfGrid(const Aabb& bounds, const ExportOptions& options) {
  options.validate();
  if (!bounds.min.allFinite() || !bounds.max.allFinite())
    throw InvalidArgument("export: empty or non-finite bounds for the DVF grid");
  const double s = options.dvf_voxel;
  VoxelGrid g;
  g.spacing = Vec3::Constant(s);
  double voxels = 1.0;
  for (int a = 0; a < 3; ++a) {
    const double lo = std::floor((bounds.min[a] - options.margin) / s) * s;
    const double hi = std::ceil((bounds.max[a] + options.margin) / s) * s;
    const double n = std::round((hi - lo) / s) + 1.0;
    voxels *= n;
    g.origin[a] = lo;
    g.dims[a] = static_cast<int>(std::min(n, 1e9));
  }
  if (voxels > static_cast<double>(options.max_voxels)) {
    const double extent = (bounds.max - bounds.min).array().maxCoeff() + 2 * options.margin;
    const double fit =
        std::cbrt((bounds.max - bounds.min + Vec3::Constant(2 * options.margin)).prod() /
                  static_cast<double>(options.max_voxels));
    throw LimitExceeded("export: the DVF grid would have " + formatNumber(voxels) + " voxels (" +
                        formatNumber(voxels * 12.0 / 1e6) + " MB of 3 floats, " +
                        std::to_string(g.dims[0]) + " x " + std::to_string(g.dims[1]) + " x " +
                        std::to_string(g.dims[2]) + " at " + formatNumber(s * 1e3) + " mm over " +
                        formatNumber(extent * 1e3) + " mm); the limit is " +
                        std::to_string(options.max_voxels) + ": use a voxel of at least " +
                        formatNumber(std::ceil(fit * 1e4) / 10.0) + " mm");
  }
  return g;
}

ExportReport export4d(World* world, const std::string& dir, const ExportOptions& options,
                      const std::function<void(double, const std::string&)>& progress) {
  options.validate();
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir, ec))
    throw Error(ErrorCode::kAccessDenied, "export: cannot create directory " + dir);
  auto boundsOf = [](const std::vector<NamedMesh>& meshes) {
    Aabb b;
    for (const NamedMesh& m : meshes)
      for (const Vec3& p : m.mesh.vertices) b.extend(p);
    return b;
  };
  // Refuse a grid that is too large before simulating (the rest surfaces' bounds).
  if (options.write_dvf) dvfGrid(boundsOf(world->surfaces()), options);
  // ... and an ITV grid too large for a target's rest surface alone (the union only grows it;
  // envelopeFromSamples pads the box by two voxels a side).
  {
    const TargetTracker tracker(*world);
    for (std::size_t i = 0; i < tracker.size(); ++i) {
      const TriangleMesh& rest = tracker.restSurface(i);
      if (rest.vertices.empty()) continue;
      Aabb b;
      for (const Vec3& p : rest.vertices) b.extend(p);
      double voxels = 1.0;
      for (int a = 0; a < 3; ++a)
        voxels *= std::ceil((b.max[a] - b.min[a]) / options.itv_voxel) + 4;
      if (voxels > static_cast<double>(options.max_itv_voxels))
        throw LimitExceeded("export: the ITV grid of target '" + tracker.config(i).name +
                            "' would have at least " + formatNumber(voxels) + " voxels at " +
                            formatNumber(options.itv_voxel * 1e3) + " mm, more than " +
                            std::to_string(options.max_itv_voxels) + " (use a larger --itv-voxel)");
    }
  }

  ExportReport rep;
  rep.samples = samplePhases(world, options, progress);
  rep.frame_of_reference_uid = newDicomUid();
  const std::string study_uid = newDicomUid();  // one study for the phases, as one 4D CT
  const SceneConfig& scene = world->scene();
  const std::array<std::array<int, 3>, 6> palette = {{{{80, 160, 255}},
                                                      {{160, 60, 40}},
                                                      {{255, 0, 0}},
                                                      {{60, 200, 80}},
                                                      {{230, 200, 40}},
                                                      {{200, 80, 200}}}};
  std::map<std::string, std::array<int, 3>> organ_colour;
  for (const OrganConfig& o : scene.organs) {
    if (!o.surface.color) continue;
    std::array<int, 3> c;
    for (int a = 0; a < 3; ++a)
      c[a] = std::clamp(static_cast<int>(std::lround(255.0 * (*o.surface.color)[a])), 0, 255);
    organ_colour[o.name] = c;
  }
  for (const PhaseSample& s : rep.samples) {
    const std::string tag = percentTag(s.bin, options.phases);
    RtStructureSet rt;
    rt.label = "POM 4D " + tag + "%";
    if (!scene.name.empty()) rt.patient_name = scene.name.substr(0, 64);
    rt.frame_of_reference_uid = rep.frame_of_reference_uid;
    rt.study_instance_uid = study_uid;
    std::map<std::string, int> used;
    for (std::size_t m = 0; m < s.surfaces.size(); ++m) {
      RtStructRoi r;
      r.number = static_cast<int>(m) + 1;
      r.name = s.surfaces[m].name;
      if (used[r.name]++ > 0) r.name += "_" + std::to_string(used[r.name]);
      const auto oc = organ_colour.find(s.surfaces[m].name);
      r.color = s.kinds[m] == "organ" && oc != organ_colour.end() ? oc->second
                                                                  : palette[m % palette.size()];
      r.contours = sliceMeshAxial(s.surfaces[m].mesh, options.slice);
      rt.rois.push_back(std::move(r));
    }
    const std::string path = dir + "/phase_" + tag + "_rtstruct.dcm";
    writeRtStruct(path, rt);
    rep.files.push_back(path);
  }
  // The ITVs: one structure set of the same frame of reference and study.
  rep.itvs = phaseItvs(rep.samples, options);
  if (!rep.itvs.empty()) {
    RtStructureSet rt;
    rt.label = "POM 4D ITV";
    if (!scene.name.empty()) rt.patient_name = scene.name.substr(0, 64);
    rt.frame_of_reference_uid = rep.frame_of_reference_uid;
    rt.study_instance_uid = study_uid;
    for (std::size_t q = 0; q < rep.itvs.size(); ++q) {
      RtStructRoi r;
      r.number = static_cast<int>(q) + 1;
      r.name = rep.itvs[q].roi;
      r.color = palette[(q + 2) % palette.size()];
      r.contours = sliceMeshAxial(rep.itvs[q].mesh, options.slice);
      rt.rois.push_back(std::move(r));
    }
    const std::string path = dir + "/itv_rtstruct.dcm";
    writeRtStruct(path, rt);
    rep.files.push_back(path);
    const std::string itv_csv = dir + "/itv.csv";
    std::ofstream f(itv_csv);
    if (!f) throw Error(ErrorCode::kAccessDenied, "export: cannot write " + itv_csv);
    f << "target,roi,itv_volume_mm3,voxels,voxel_mm,target_volume_max_mm3\n";
    f.precision(9);
    for (const ExportItv& i : rep.itvs)
      f << i.target << "," << i.roi << "," << 1e9 * i.volume << "," << i.voxels << ","
        << 1e3 * options.itv_voxel << "," << 1e9 * i.target_volume_max << "\n";
    rep.files.push_back(itv_csv);
  }
  if (options.write_dvf) {
    Aabb b;
    for (const PhaseSample& s : rep.samples) b.extend(boundsOf(s.surfaces));
    const VoxelGrid grid_m = dvfGrid(b, options);
    rep.dvf_grid = grid_m;
    rep.dvf_grid.origin *= 1e3;
    rep.dvf_grid.spacing *= 1e3;
    const ParticleSet& ps = world->particles();
    const std::vector<Vec3>& ref = rep.samples.front().positions;
    for (const PhaseSample& s : rep.samples) {
      if (s.positions.size() != ref.size() || ps.radius.size() != ref.size())
        throw Error(ErrorCode::kInternal, "export: the particle count changed during the cycle");
      std::vector<Vec3> pull(ref.size());
      for (std::size_t i = 0; i < ref.size(); ++i) pull[i] = ref[i] - s.positions[i];
      MetaImage img;
      img.grid = rep.dvf_grid;
      img.channels = 3;
      img.data = shepardField(grid_m, s.positions, ps.radius, pull, options.support);
      for (float& x : img.data) x *= 1e3f;  // [m] -> [mm]
      const std::string path = dir + "/phase_" + percentTag(s.bin, options.phases) + "_dvf.mha";
      writeMetaImage(path, img);
      rep.files.push_back(path);
      if (progress)
        progress(1.0, "DVF " + percentTag(s.bin, options.phases) + " % written (" +
                          std::to_string(grid_m.count()) + " voxels)");
    }
  }
  const std::string csv = dir + "/phases.csv";
  std::ofstream f(csv);
  if (!f) throw Error(ErrorCode::kAccessDenied, "export: cannot write " + csv);
  f << "bin,percent,time,phase,amplitude";
  const auto& tracked = rep.samples.front().tracked;
  for (const auto& t : tracked)
    f << "," << t.first << "_x_mm," << t.first << "_y_mm," << t.first << "_z_mm";
  for (const NamedMesh& m : rep.samples.front().surfaces) f << "," << m.name << "_volume_mm3";
  f << "\n";
  f.precision(9);
  for (const PhaseSample& s : rep.samples) {
    f << s.bin << "," << percentTag(s.bin, options.phases) << "," << s.time << "," << s.phase << ","
      << s.amplitude;
    for (const auto& t : tracked) {
      const Vec3 p = s.tracked.count(t.first) ? s.tracked.at(t.first) : Vec3::Zero();
      f << "," << 1e3 * p.x() << "," << 1e3 * p.y() << "," << 1e3 * p.z();
    }
    for (const NamedMesh& m : s.surfaces) f << "," << 1e9 * signedVolume(m.mesh);
    f << "\n";
  }
  rep.files.push_back(csv);
  return rep;
}

}  // namespace core
}  // namespace particle_organ_model
