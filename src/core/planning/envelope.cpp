// The motion envelope of a planning target: sampling on a World, the ITV by voxelisation and
// polygonisation, excursions, mid-ventilation, histograms and phase bins.
#include "particle_organ_model/core/planning/envelope.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/geometry/marching_cubes.hpp"
#include "particle_organ_model/core/planning/target.hpp"

namespace particle_organ_model {
namespace core {

void EnvelopeOptions::validate() const {
  auto fail = [](const std::string& field, const std::string& what) {
    throw InvalidArgument("EnvelopeOptions." + field + ": " + what);
  };
  if (cycles < 1) fail("cycles", "must be >= 1 (got " + std::to_string(cycles) + ")");
  if (!(window >= 0.0) || !std::isfinite(window))
    fail("window", "must be >= 0 and finite (got " + formatNumber(window) + " s)");
  if (!(sample_interval > 0.0) || !std::isfinite(sample_interval))
    fail("sample_interval", "must be > 0 and finite (got " + formatNumber(sample_interval) + " s)");
  if (!(min_voxel > 0.0)) fail("min_voxel", "must be > 0");
  if (!(voxel >= min_voxel) || !std::isfinite(voxel))
    fail("voxel", "must be >= " + formatNumber(min_voxel) + " m and finite (got " +
                      formatNumber(voxel) + " m)");
  if (histogram_bins < 1 || histogram_bins > 1000)
    fail("histogram_bins", "must be in [1, 1000] (got " + std::to_string(histogram_bins) + ")");
  if (!(max_window > 0.0)) fail("max_window", "must be > 0");
  if (max_samples < 2) fail("max_samples", "must be >= 2");
  if (max_voxels < 1) fail("max_voxels", "must be >= 1");
}

namespace {

double frac(double x) { return x - std::floor(x); }

/// Voxel grid of the ITV: voxel (i, j, k) has its centre at origin + (i + 0.5, j + 0.5, k + 0.5)
/// voxel.
struct VoxelGrid {
  Vec3 origin = Vec3::Zero();
  double h = 1.0;
  std::array<std::size_t, 3> n{{0, 0, 0}};
  std::vector<std::uint8_t> occupied;
  std::size_t at(std::size_t i, std::size_t j, std::size_t k) const {
    return (k * n[1] + j) * n[0] + i;
  }
};

/// Grid size of a box padded by two voxels per side.
std::array<std::size_t, 3> gridSize(const Aabb& box, double h) {
  std::array<std::size_t, 3> n;
  for (int a = 0; a < 3; ++a)
    n[a] = static_cast<std::size_t>(std::ceil((box.max[a] - box.min[a]) / h)) + 4;
  return n;
}

double voxelCount(const std::array<std::size_t, 3>& n) {
  return static_cast<double>(n[0]) * static_cast<double>(n[1]) * static_cast<double>(n[2]);
}

/// Top-left rule on a projected edge direction d = (dy, dz): exactly one of d and -d owns the
/// points on the edge, so a ray through an edge shared by two triangles of the same facing is
/// counted once.
bool ownsEdge(double dy, double dz) { return dz > 0.0 || (dz == 0.0 && dy < 0.0); }

/// Mark the voxels whose centres lie inside the closed mesh (rays along +x through the centres
/// of the (j, k) rows; parity of the crossings).
void voxelise(const std::vector<Vec3>& v, const std::vector<Triangle>& tris, VoxelGrid* g) {
  const double h = g->h;
  std::vector<std::vector<double>> rows(g->n[1] * g->n[2]);
  for (const Triangle& t : tris) {
    Vec3 p0 = v[t[0]], p1 = v[t[1]], p2 = v[t[2]];
    double area = (p1.y() - p0.y()) * (p2.z() - p0.z()) - (p1.z() - p0.z()) * (p2.y() - p0.y());
    if (area == 0.0) continue;  // edge-on: its neighbours carry the crossing
    if (area < 0.0) {
      std::swap(p1, p2);
      area = -area;
    }
    const double ymin = std::min({p0.y(), p1.y(), p2.y()}),
                 ymax = std::max({p0.y(), p1.y(), p2.y()});
    const double zmin = std::min({p0.z(), p1.z(), p2.z()}),
                 zmax = std::max({p0.z(), p1.z(), p2.z()});
    const long j0 = std::max(0L, static_cast<long>(std::ceil((ymin - g->origin.y()) / h - 0.5)));
    const long j1 = std::min(static_cast<long>(g->n[1]) - 1,
                             static_cast<long>(std::floor((ymax - g->origin.y()) / h - 0.5)));
    const long k0 = std::max(0L, static_cast<long>(std::ceil((zmin - g->origin.z()) / h - 0.5)));
    const long k1 = std::min(static_cast<long>(g->n[2]) - 1,
                             static_cast<long>(std::floor((zmax - g->origin.z()) / h - 0.5)));
    const Vec3* p[3] = {&p0, &p1, &p2};
    for (long k = k0; k <= k1; ++k) {
      const double z = g->origin.z() + (k + 0.5) * h;
      for (long j = j0; j <= j1; ++j) {
        const double y = g->origin.y() + (j + 0.5) * h;
        double w[3];
        bool in = true;
        for (int e = 0; e < 3 && in; ++e) {
          const Vec3& a = *p[(e + 1) % 3];
          const Vec3& b = *p[(e + 2) % 3];
          const double dy = b.y() - a.y(), dz = b.z() - a.z();
          w[e] = dy * (z - a.z()) - dz * (y - a.y());  // weight of the vertex opposite edge e
          in = w[e] > 0.0 || (w[e] == 0.0 && ownsEdge(dy, dz));
        }
        if (!in) continue;
        const double x = (w[0] * p0.x() + w[1] * p1.x() + w[2] * p2.x()) / (w[0] + w[1] + w[2]);
        rows[static_cast<std::size_t>(k) * g->n[1] + static_cast<std::size_t>(j)].push_back(x);
      }
    }
  }
  for (std::size_t r = 0; r < rows.size(); ++r) {
    std::vector<double>& xs = rows[r];
    if (xs.size() < 2) continue;
    std::sort(xs.begin(), xs.end());
    const std::size_t j = r % g->n[1], k = r / g->n[1];
    for (std::size_t m = 0; m + 1 < xs.size(); m += 2) {
      const long i0 = std::max(0L, static_cast<long>(std::ceil((xs[m] - g->origin.x()) / h - 0.5)));
      const long i1 =
          std::min(static_cast<long>(g->n[0]) - 1,
                   static_cast<long>(std::floor((xs[m + 1] - g->origin.x()) / h - 0.5)));
      for (long i = i0; i <= i1; ++i) g->occupied[g->at(static_cast<std::size_t>(i), j, k)] = 1;
    }
  }
}

}  // namespace

MotionEnvelope envelopeFromSamples(const std::vector<EnvelopeSample>& samples,
                                   const std::vector<Triangle>& triangles,
                                   const EnvelopeOptions& options) {
  options.validate();
  if (samples.size() < 2)
    throw InvalidArgument("envelope: needs at least 2 samples (got " +
                          std::to_string(samples.size()) + ")");
  const std::size_t nv = samples.front().vertices.size();
  for (std::size_t s = 0; s < samples.size(); ++s) {
    const EnvelopeSample& e = samples[s];
    if (!std::isfinite(e.time) || !std::isfinite(e.phase) || !e.centroid.allFinite())
      throw InvalidArgument("envelope: sample " + std::to_string(s) + " is not finite");
    if (s > 0 && !(e.time > samples[s - 1].time))
      throw InvalidArgument("envelope: sample times must increase (sample " + std::to_string(s) +
                            ")");
    if (e.vertices.size() != nv)
      throw InvalidArgument("envelope: sample " + std::to_string(s) + " has " +
                            std::to_string(e.vertices.size()) + " vertices, the first " +
                            std::to_string(nv));
    for (const Vec3& v : e.vertices)
      if (!v.allFinite())
        throw InvalidArgument("envelope: sample " + std::to_string(s) + " has a non-finite vertex");
  }
  for (const Triangle& t : triangles)
    for (Index i : t)
      if (i < 0 || static_cast<std::size_t>(i) >= nv)
        throw InvalidArgument("envelope: triangle index " + std::to_string(i) + " out of range");

  MotionEnvelope env;
  env.samples = samples.size();
  env.start_time = samples.front().time;
  env.window = samples.back().time - samples.front().time;
  env.voxel = options.voxel;

  // Trapezoid time weights (exact mean of a piecewise-linear path between the samples).
  const std::size_t n = samples.size();
  std::vector<double> w(n, 0.0);
  for (std::size_t s = 0; s + 1 < n; ++s) {
    const double dt = samples[s + 1].time - samples[s].time;
    w[s] += 0.5 * dt;
    w[s + 1] += 0.5 * dt;
  }
  const double total = env.window;

  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo, mean = Vec3::Zero();
  for (std::size_t s = 0; s < n; ++s) {
    lo = lo.cwiseMin(samples[s].centroid);
    hi = hi.cwiseMax(samples[s].centroid);
    mean += w[s] * samples[s].centroid;
  }
  mean /= total;
  for (int a = 0; a < 3; ++a) env.excursion[a] = {lo[a], hi[a], hi[a] - lo[a]};
  env.volume_min = env.volume_max = samples.front().volume;
  for (const EnvelopeSample& e : samples) {
    env.volume_min = std::min(env.volume_min, e.volume);
    env.volume_max = std::max(env.volume_max, e.volume);
  }
  env.mid_ventilation = mean;
  double best = std::numeric_limits<double>::infinity();
  for (const EnvelopeSample& e : samples) {
    const double d = (e.centroid - mean).squaredNorm();
    if (d < best) {
      best = d;
      env.mid_ventilation_phase = e.phase;
      env.mid_ventilation_time = e.time;
    }
  }

  // Histograms: a range of zero width (no motion along an axis) gets bins of 1 um.
  const int nb = options.histogram_bins;
  for (int a = 0; a < 3; ++a) {
    PositionHistogram& hg = env.histograms[a];
    const double span = hi[a] - lo[a];
    hg.width = span > 0.0 ? span / nb : 1e-6;
    hg.lo = span > 0.0 ? lo[a] : lo[a] - 0.5 * nb * hg.width;
    hg.density.assign(nb, 0.0);
    for (std::size_t s = 0; s < n; ++s) {
      const int b = std::clamp(
          static_cast<int>(std::floor((samples[s].centroid[a] - hg.lo) / hg.width)), 0, nb - 1);
      hg.density[b] += w[s];
    }
    for (double& d : hg.density) d /= total * hg.width;
  }

  // Phase bins.
  for (int b = 0; b < 10; ++b) env.phase_bins[b].phase_min = b / 10.0;
  for (std::size_t s = 0; s < n; ++s) {
    const int b = std::clamp(static_cast<int>(std::floor(frac(samples[s].phase) * 10.0)), 0, 9);
    PhaseBin& pb = env.phase_bins[b];
    ++pb.samples;
    pb.time += w[s];
    pb.centroid += w[s] * samples[s].centroid;
  }
  for (PhaseBin& pb : env.phase_bins) {
    if (pb.time > 0.0) {
      pb.centroid /= pb.time;
    } else if (pb.samples > 0) {  // zero weight (cannot happen with >= 2 increasing samples)
      pb.centroid = Vec3::Zero();
    }
  }

  if (nv == 0 || triangles.empty()) return env;

  // ITV: union of the sampled volumes on one grid.
  Aabb box;
  for (const EnvelopeSample& e : samples)
    for (const Vec3& v : e.vertices) box.extend(v);
  VoxelGrid g;
  g.h = options.voxel;
  g.n = gridSize(box, g.h);
  const double count = voxelCount(g.n);
  if (count > static_cast<double>(options.max_voxels))
    throw LimitExceeded("envelope: the ITV grid would have " + formatNumber(count) +
                        " voxels at voxel " + formatNumber(options.voxel) + " m, more than " +
                        std::to_string(options.max_voxels) + " (use a larger voxel)");
  for (int a = 0; a < 3; ++a)
    g.origin[a] = 0.5 * (box.min[a] + box.max[a]) - 0.5 * static_cast<double>(g.n[a]) * g.h;
  g.occupied.assign(g.n[0] * g.n[1] * g.n[2], 0);
  for (const EnvelopeSample& e : samples) voxelise(e.vertices, triangles, &g);
  for (std::uint8_t o : g.occupied) env.itv_voxels += o;

  // Polygonise the occupancy (+0.5 outside, -0.5 inside) on a grid whose points are the voxel
  // centres: the surface passes half-way between inside and outside centres.
  auto field = [&](const Vec3& p) {
    std::array<long, 3> idx;
    for (int a = 0; a < 3; ++a) {
      idx[a] = std::lround((p[a] - g.origin[a]) / g.h - 0.5);
      if (idx[a] < 0 || idx[a] >= static_cast<long>(g.n[a])) return 0.5;
    }
    return g.occupied[g.at(idx[0], idx[1], idx[2])] ? -0.5 : 0.5;
  };
  Aabb centres;
  for (int a = 0; a < 3; ++a) {
    // (n - 1) voxel spans between the first and last centre, shrunk a little so that the
    // polygoniser's ceil() gives exactly n - 1 cells; it centres them on the box.
    const double c = g.origin[a] + 0.5 * static_cast<double>(g.n[a]) * g.h;
    const double half = 0.5 * (static_cast<double>(g.n[a]) - 1.0 - 1e-6) * g.h;
    centres.min[a] = c - half;
    centres.max[a] = c + half;
  }
  PolygoniseOptions po;
  po.max_cells = std::max(po.max_cells, options.max_voxels);
  env.itv = polygonise(field, 0.0, centres, g.h, po);
  env.itv_volume = polygonisedVolume(env.itv);
  return env;
}

double motionPeriod(const World& world) {
  const RespirationConfig& r = world.scene().respiration;
  if (r.model == RespirationConfig::Model::kLujan || r.model == RespirationConfig::Model::kSinusoid)
    return r.period;
  for (const ObstacleConfig& o : world.scene().obstacles)
    if (o.motion.type == MotionConfig::Type::kKeyframes && o.motion.loop &&
        !o.motion.keyframes.empty() && o.motion.keyframes.back().time > 0.0)
      return o.motion.keyframes.back().time;
  return 0.0;
}

MotionEnvelope computeMotionEnvelope(World* world, TargetTracker* tracker,
                                     const std::string& target, const EnvelopeOptions& options,
                                     const std::atomic<bool>* cancel) {
  options.validate();
  const std::size_t ti = tracker->index(target);
  const double period = motionPeriod(*world);
  double window = options.window;
  if (!(window > 0.0)) {
    if (!(period > 0.0))
      throw InvalidArgument(
          "envelope: cycles need a periodic motion (a lujan or sinusoid "
          "respiration, or a looping keyframed obstacle); give a window [s]");
    window = options.cycles * period;
  }
  if (window > options.max_window)
    throw LimitExceeded("envelope: window " + formatNumber(window) + " s is longer than " +
                        formatNumber(options.max_window) + " s");
  const double steps = std::ceil(window / options.sample_interval - 1e-9);
  if (steps + 1.0 > static_cast<double>(options.max_samples))
    throw LimitExceeded("envelope: " + formatNumber(steps + 1.0) + " samples (window " +
                        formatNumber(window) + " s every " + formatNumber(options.sample_interval) +
                        " s) is more than " + std::to_string(options.max_samples));
  const bool respiration = world->scene().respiration.model != RespirationConfig::Model::kNone;
  tracker->sync(*world);
  TargetState first = tracker->state(*world, ti, true);
  if (first.has_surface) {
    Aabb box;
    for (const Vec3& v : first.surface.vertices) box.extend(v);
    const double count = voxelCount(gridSize(box, options.voxel));
    if (count > static_cast<double>(options.max_voxels))
      throw LimitExceeded("envelope: the ITV grid would have at least " + formatNumber(count) +
                          " voxels at voxel " + formatNumber(options.voxel) + " m (the target " +
                          "alone), more than " + std::to_string(options.max_voxels) +
                          " (use a larger voxel)");
  }
  const TriangleMesh rest = tracker->restSurface(ti);
  const double t0 = world->time();
  std::vector<EnvelopeSample> samples;
  auto take = [&](const TargetState& s) {
    if (!s.finite())
      throw NumericalError("envelope: target '" + target +
                           "' is not finite at t = " + formatNumber(s.sim_time) + " s");
    EnvelopeSample e;
    e.time = s.sim_time;
    e.phase = respiration  ? s.respiration_phase
              : period > 0 ? frac(s.sim_time / period)
                           : std::min(1.0 - 1e-12, (s.sim_time - t0) / window);
    e.centroid = s.centroid;
    e.volume = s.volume;
    e.vertices = s.surface.vertices;
    samples.push_back(std::move(e));
  };
  take(first);
  const std::size_t n = static_cast<std::size_t>(steps);
  for (std::size_t k = 1; k <= n; ++k) {
    if (cancel && cancel->load()) throw Error(ErrorCode::kBusy, "envelope: cancelled");
    const double until = t0 + std::min(window, k * options.sample_interval);
    // Step by step so that a cancel request is seen within one step.
    while (world->time() < until - 1e-12 * std::max(1.0, until)) {
      if (cancel && cancel->load()) throw Error(ErrorCode::kBusy, "envelope: cancelled");
      const StepReport r = world->step();
      if (!r.ok) throw NumericalError("envelope: a step was refused: " + r.message);
    }
    tracker->sync(*world);
    take(tracker->state(*world, ti, true));
    if (!(samples.back().time > samples[samples.size() - 2].time)) samples.pop_back();
  }
  MotionEnvelope env = envelopeFromSamples(samples, rest.triangles, options);
  env.target = target;
  env.period = options.window > 0.0 ? 0.0 : period;
  return env;
}

}  // namespace core
}  // namespace particle_organ_model
