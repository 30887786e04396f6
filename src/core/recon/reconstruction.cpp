// Reconstruction of a volume object by layered particles (Jaillet, Shariat, Vandorpe, section 2).
// See reconstruction.hpp for the algorithm, and docs/recon.md for the choices and figures.
#include "particle_organ_model/core/recon/reconstruction.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <iomanip>
#include <limits>
#include <mutex>
#include <sstream>
#include <thread>

#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/common/parallel.hpp"
#include "particle_organ_model/core/engine/lennard_jones.hpp"
#include "particle_organ_model/core/recon/plausibility.hpp"

namespace particle_organ_model {
namespace core {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Cells per longest box side of the coarse signed-distance grid (deepest point, cheap bounds).
constexpr int kDepthGridResolution = 24;
// Number density of a fill's centres times a particle's volume (estimateFill), measured on
// fills: in the inner layers, and in the outermost one (packed against the wall, and refined
// until the boundary is covered).
constexpr double kFillPackingFraction = 0.55;
constexpr double kSkinPackingFraction = 0.8;
// Refinement samples per report sample (so that the points between them are covered too).
constexpr std::size_t kRefineSampling = 2;
// A particle within this fraction of its radius of a wall of its band is in contact with it: the
// penetration projection leaves it on the wall up to rounding, and without the slack it would
// leave the contact on half of the steps (the outward force then acts for a step, a spurious
// speed that kept the relaxations from their equilibrium).
constexpr double kContactSlack = 1e-4;
// The wall cache's re-query distance [R]: at most (a flat or smooth wall), at least (a crease,
// where the linear depth along one face's normal misses the other face).
constexpr double kWallReachMax = 0.2, kWallReachMin = 0.025;
// A re-query whose exact depth differs from the linear estimate by more than this [R] halves
// the particle's re-query distance; one within it doubles it (up to kWallReachMax).
constexpr double kWallLinearError = 0.01;

// ------------------------------------------------------------------------------------------
// Where the time goes (printed on stderr when POM_RECON_DEBUG is set): wall seconds per phase,
// and the boundary queries made in each (through ProfiledBoundary, only then).

enum Phase : int {
  kPhaseSetup,     // depth grid, deepest point, estimate
  kPhaseCreate,    // creation rounds
  kPhaseGrow,      // integrator steps between creation rounds
  kPhaseRelax,     // relaxation to equilibrium before a scan
  kPhaseScan,      // the seed-grid scan
  kPhaseRefine,    // precision criterion: samples, insertion
  kPhaseRefRelax,  // relaxation after a refinement pass
  kPhaseEnforce,   // final band enforcement
  kPhaseEdge,      // edge particles where a skin sphere cannot reach the boundary
  kPhaseMeasure,   // the quality report
  kPhaseOther,     // flags, surface mesh
  kPhaseCount
};
const char* const kPhaseNames[kPhaseCount] = {"setup", "create",  "grow",      "relax",
                                              "scan",  "refine",  "ref-relax", "enforce",
                                              "edge",  "measure", "other"};

struct Profile {
  std::atomic<int> phase{kPhaseSetup};
  double seconds[kPhaseCount] = {};
  // Parts of step(): active set, forces, integration (with the walls), list rebuilds.
  double step_active = 0.0, step_force = 0.0, step_integrate = 0.0, step_lists = 0.0;
  std::uint64_t steps[kPhaseCount] = {}, active[kPhaseCount] = {};
  std::atomic<std::uint64_t> sd_calls[kPhaseCount] = {}, cp_calls[kPhaseCount] = {};
  std::atomic<std::uint64_t> sd_ns[kPhaseCount] = {}, cp_ns[kPhaseCount] = {};
  std::chrono::steady_clock::time_point mark = std::chrono::steady_clock::now();
  /// Charges the time since the last switch to the current phase, then switches.
  void enter(int p) {
    const auto now = std::chrono::steady_clock::now();
    seconds[phase.load(std::memory_order_relaxed)] +=
        std::chrono::duration<double>(now - mark).count();
    mark = now;
    phase.store(p, std::memory_order_relaxed);
  }
  void print() const {
    double total = 0.0;
    for (double s : seconds) total += s;
    std::fprintf(stderr, "profile (wall s, boundary queries: signedDistance / closestPoint):\n");
    for (int p = 0; p < kPhaseCount; ++p) {
      std::fprintf(stderr,
                   "  %-9s %8.4f s %5.1f %%  steps %6llu (mean active %7.0f)  sd %9llu (%.4f s)  "
                   "cp %9llu (%.4f s)\n",
                   kPhaseNames[p], seconds[p], total > 0 ? 100.0 * seconds[p] / total : 0.0,
                   static_cast<unsigned long long>(steps[p]),
                   steps[p] ? static_cast<double>(active[p]) / steps[p] : 0.0,
                   static_cast<unsigned long long>(sd_calls[p].load()), sd_ns[p].load() * 1e-9,
                   static_cast<unsigned long long>(cp_calls[p].load()), cp_ns[p].load() * 1e-9);
    }
    std::fprintf(stderr,
                 "  total     %8.4f s; step(): active set %.4f, forces %.4f, "
                 "integrate %.4f, lists %.4f s\n",
                 total, step_active, step_force, step_integrate, step_lists);
  }
};

/// A boundary that counts and times the queries of the wrapped one, per phase of a Profile.
class ProfiledBoundary : public Boundary {
 public:
  ProfiledBoundary(const Boundary& base, Profile* prof) : b_(base), prof_(prof) {}
  double signedDistance(const Vec3& p) const override {
    const auto t0 = std::chrono::steady_clock::now();
    const double d = b_.signedDistance(p);
    charge(prof_->sd_calls, prof_->sd_ns, t0);
    return d;
  }
  void closestPoint(const Vec3& p, Vec3* c, Vec3* n) const override {
    const auto t0 = std::chrono::steady_clock::now();
    b_.closestPoint(p, c, n);
    charge(prof_->cp_calls, prof_->cp_ns, t0);
  }
  bool inside(const Vec3& p) const override { return b_.inside(p); }
  Aabb bounds() const override { return b_.bounds(); }
  double volume() const override { return b_.volume(); }
  double area() const override { return b_.area(); }
  TriangleMesh toMesh(double r) const override { return b_.toMesh(r); }
  std::vector<Vec3> sampleSurface(std::size_t n, std::uint64_t s) const override {
    return b_.sampleSurface(n, s);
  }
  std::string describe() const override { return b_.describe(); }

 private:
  void charge(std::atomic<std::uint64_t>* calls, std::atomic<std::uint64_t>* ns,
              std::chrono::steady_clock::time_point t0) const {
    const int p = prof_->phase.load(std::memory_order_relaxed);
    const auto dt = std::chrono::steady_clock::now() - t0;
    calls[p].fetch_add(1, std::memory_order_relaxed);
    ns[p].fetch_add(std::chrono::duration_cast<std::chrono::nanoseconds>(dt).count(),
                    std::memory_order_relaxed);
  }
  const Boundary& b_;
  Profile* prof_;
};

// ------------------------------------------------------------------------------------------
// Random numbers: a counter-based generator so that a candidate's numbers depend only on
// (seed, layer, round, particle), not on the order of evaluation.

inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

class Rng {
 public:
  Rng(std::uint64_t a, std::uint64_t b, std::uint64_t c, std::uint64_t d)
      : s_(splitmix64(splitmix64(splitmix64(splitmix64(a) ^ b) ^ c) ^ d)) {}
  std::uint64_t next() {
    s_ += 0x9e3779b97f4a7c15ULL;
    return splitmix64(s_);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  /// Uniform direction on the unit sphere (rejection from the cube).
  Vec3 direction() {
    for (;;) {
      const Vec3 v(2.0 * uniform() - 1.0, 2.0 * uniform() - 1.0, 2.0 * uniform() - 1.0);
      const double n2 = v.squaredNorm();
      if (n2 > 1e-6 && n2 <= 1.0) return v / std::sqrt(n2);
    }
  }

 private:
  std::uint64_t s_;
};

/// Calls f(begin, end, t) on the pool's fixed chunks of [0, count) (serial below 256 items).
template <class F>
void parallelFor(ThreadPool* pool, std::size_t count, F&& f) {
  parallelChunks(pool, count, 256, std::forward<F>(f));
}

// ------------------------------------------------------------------------------------------
// A dense uniform grid of linked cells over a box; points outside are clamped to the border
// cells (queries are clamped the same way, so results stay exact). `next` is shared by all
// grids of a particle set (a particle lives in exactly one grid: its layer's).

class LinkedCells {
 public:
  void init(const Aabb& box, double cell) {
    const Vec3 size = box.size();
    cell_ = cell;
    for (;;) {
      nx_ = std::max(1, static_cast<int>(std::ceil(size.x() / cell_)));
      ny_ = std::max(1, static_cast<int>(std::ceil(size.y() / cell_)));
      nz_ = std::max(1, static_cast<int>(std::ceil(size.z() / cell_)));
      if (static_cast<double>(nx_) * ny_ * nz_ <= (1 << 25)) break;
      cell_ *= 1.26;
    }
    inv_ = 1.0 / cell_;
    origin_ = box.min;
    head_.assign(static_cast<std::size_t>(nx_) * ny_ * nz_, -1);
  }
  void clear() { std::fill(head_.begin(), head_.end(), -1); }
  void insert(std::int32_t i, const Vec3& p, std::vector<std::int32_t>* next) {
    const std::size_t c = index(coord(p.x(), 0), coord(p.y(), 1), coord(p.z(), 2));
    (*next)[i] = head_[c];
    head_[c] = i;
  }
  /// Calls f(j) for every particle j in the cells within `radius` of q; stops and returns true
  /// as soon as f returns true.
  template <class F>
  bool visit(const Vec3& q, double radius, const std::vector<std::int32_t>& next, F&& f) const {
    const int x0 = coord(q.x() - radius, 0), x1 = coord(q.x() + radius, 0);
    const int y0 = coord(q.y() - radius, 1), y1 = coord(q.y() + radius, 1);
    const int z0 = coord(q.z() - radius, 2), z1 = coord(q.z() + radius, 2);
    for (int z = z0; z <= z1; ++z) {
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          for (std::int32_t j = head_[index(x, y, z)]; j >= 0; j = next[j]) {
            if (f(j)) return true;
          }
        }
      }
    }
    return false;
  }
  double cell() const { return cell_; }

 private:
  int coord(double v, int axis) const {
    const int n = axis == 0 ? nx_ : (axis == 1 ? ny_ : nz_);
    const double t = (v - origin_[axis]) * inv_;
    if (!(t >= 0.0)) return 0;  // also NaN
    const int c = static_cast<int>(t);
    return c >= n ? n - 1 : c;
  }
  std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * ny_ + y) * nx_ + x;
  }
  Vec3 origin_ = Vec3::Zero();
  double cell_ = 1.0, inv_ = 1.0;
  int nx_ = 1, ny_ = 1, nz_ = 1;
  std::vector<std::int32_t> head_;
};

/// One grid per layer over the same box.
class LayerIndex {
 public:
  void init(const Aabb& box, const std::vector<double>& cell_per_layer) {
    grids_.resize(cell_per_layer.size());
    for (std::size_t l = 0; l < grids_.size(); ++l) grids_[l].init(box, cell_per_layer[l]);
  }
  void rebuild(const ParticleSet& ps) {
    for (auto& g : grids_) g.clear();
    next_.assign(ps.size(), -1);
    for (std::size_t i = 0; i < ps.size(); ++i) {
      grids_[ps.layer[i]].insert(static_cast<std::int32_t>(i), ps.position[i], &next_);
    }
  }
  void add(std::int32_t i, const Vec3& p, int layer) {
    if (static_cast<std::size_t>(i) >= next_.size()) next_.resize(i + 1, -1);
    grids_[layer].insert(i, p, &next_);
  }
  const LinkedCells& grid(int layer) const { return grids_[layer]; }
  const std::vector<std::int32_t>& next() const { return next_; }
  std::size_t layers() const { return grids_.size(); }

 private:
  std::vector<LinkedCells> grids_;
  std::vector<std::int32_t> next_;
};

// ------------------------------------------------------------------------------------------
// Coarse signed-distance samples over the box, for the deepest point and for cheap Lipschitz
// bounds: |sd(x) - sd(node)| <= |x - node| (signed distances are 1-Lipschitz).

class DepthGrid {
 public:
  void build(const Boundary& b, int resolution, ThreadPool* pool) {
    const Aabb box = b.bounds();
    const Vec3 size = box.size();
    h_ = std::max(size.maxCoeff() / resolution, 1e-9);
    origin_ = box.min - Vec3::Constant(h_);
    nx_ = static_cast<int>(std::ceil(size.x() / h_)) + 3;
    ny_ = static_cast<int>(std::ceil(size.y() / h_)) + 3;
    nz_ = static_cast<int>(std::ceil(size.z() / h_)) + 3;
    sd_.assign(static_cast<std::size_t>(nx_) * ny_ * nz_, 0.0);
    auto work = [&](std::size_t begin, std::size_t end, int) {
      for (std::size_t k = begin; k < end; ++k) sd_[k] = b.signedDistance(node(k));
    };
    parallelFor(pool, sd_.size(), work);
  }
  Vec3 node(std::size_t k) const {
    const int x = static_cast<int>(k % nx_);
    const int y = static_cast<int>((k / nx_) % ny_);
    const int z = static_cast<int>(k / (static_cast<std::size_t>(nx_) * ny_));
    return origin_ + h_ * Vec3(x, y, z);
  }
  std::size_t size() const { return sd_.size(); }
  double value(std::size_t k) const { return sd_[k]; }
  /// Bounds on the depth -sd(x): [lower, upper].
  void depthBounds(const Vec3& x, double* lower, double* upper) const {
    const Vec3 t = (x - origin_) / h_;
    const int ix = std::clamp(static_cast<int>(std::lround(t.x())), 0, nx_ - 1);
    const int iy = std::clamp(static_cast<int>(std::lround(t.y())), 0, ny_ - 1);
    const int iz = std::clamp(static_cast<int>(std::lround(t.z())), 0, nz_ - 1);
    const double d = -sd_[(static_cast<std::size_t>(iz) * ny_ + iy) * nx_ + ix];
    const double delta = (x - (origin_ + h_ * Vec3(ix, iy, iz))).norm() * 1.01 + 1e-12;
    *lower = d - delta;
    *upper = d + delta;
  }
  double spacing() const { return h_; }

 private:
  Vec3 origin_ = Vec3::Zero();
  double h_ = 1.0;
  int nx_ = 1, ny_ = 1, nz_ = 1;
  std::vector<double> sd_;
};

/// Deepest point from a depth grid, refined by a pattern search on the exact distance.
double refineDeepest(const Boundary& b, const DepthGrid& g, Vec3* where) {
  std::size_t best = 0;
  for (std::size_t k = 1; k < g.size(); ++k) {
    if (g.value(k) < g.value(best)) best = k;
  }
  Vec3 p = g.node(best);
  double d = -g.value(best);
  double step = 0.5 * g.spacing();
  while (step > 1e-4 * g.spacing()) {
    bool moved = false;
    for (int axis = 0; axis < 3; ++axis) {
      for (double s : {-1.0, 1.0}) {
        Vec3 q = p;
        q[axis] += s * step;
        const double dq = -b.signedDistance(q);
        if (dq > d) {
          d = dq;
          p = q;
          moved = true;
        }
      }
    }
    if (!moved) step *= 0.5;
  }
  *where = p;
  return d;
}

/// estimateFill() on a depth grid already built (reconstruct() reuses its own).
FillEstimate estimateFromGrid(const Boundary& b, const DepthGrid& g,
                              const std::vector<Layer>& layers) {
  validateLayers(layers);
  const double volume = b.volume();
  const double area = b.area();
  const double h = g.spacing();
  const double cell = h * h * h;
  auto grid_volume = [&](double t) {  // volume of the nodes at least t deep
    std::size_t n = 0;
    for (std::size_t k = 0; k < g.size(); ++k) n += -g.value(k) >= t ? 1 : 0;
    return static_cast<double>(n) * cell;
  };
  const double first_order_h = std::max(0.0, volume - area * h);
  const double grid_h = grid_volume(h);
  const double scale = grid_h > 0.0 ? first_order_h / grid_h : 0.0;
  auto deeper = [&](double t) {  // V(t): the volume deeper than t
    if (!(t < kInf)) return 0.0;
    if (t <= h) return std::max(0.0, volume - area * std::max(t, 0.0));
    return grid_volume(t) * scale;
  };
  FillEstimate e;
  for (std::size_t k = 0; k < layers.size(); ++k) {
    const Layer& l = layers[k];
    const double band = std::max(0.0, deeper(l.band_min) - deeper(l.band_max));
    const double phi = k + 1 == layers.size() ? kSkinPackingFraction : kFillPackingFraction;
    const double n = phi * band / l.particleVolume();
    e.layer_particles.push_back(n);
    e.particles += n;
  }
  return e;
}

/// The interaction between a particle of layer a and one of layer b: the engine's generalized
/// LJ law (shift_force cutoff) with the mixing rule of layerPairParams(), plus a soft core
/// during the fill (below rcap the force magnitude stays F(rcap)).
struct PairParams {
  LjPairKernel kernel;
  double r0 = 0.0;
  double rc2 = 0.0;    // cutoff squared
  double k = 0.0;      // stiffness E''(r0) [N/m]
  double rcap2 = 0.0;  // soft-core radius squared
  double fcap = 0.0;   // F(rcap) [N]
  /// F(r)/r [N/m] (f_i = f_over_r (p_i - p_j)); 0 beyond the cutoff.
  double forceOverR(double r2) const {
    if (r2 >= rc2 || r2 <= 0.0) return 0.0;
    if (r2 <= rcap2) return fcap / std::sqrt(r2);
    double en, f;
    kernel.evaluateSquared(r2, r0, &en, &f);
    return f;
  }
};

}  // namespace

// ------------------------------------------------------------------------------------------
// Options

void ReconstructionOptions::validate() const {
  auto positive = [](double v, const char* key) {
    if (!std::isfinite(v) || v <= 0.0) {
      throw ConfigError(std::string(key) + ": must be finite and > 0 (got " + formatNumber(v) +
                        ")");
    }
  };
  auto range = [](double v, double lo, double hi, const char* key) {
    if (!std::isfinite(v) || v < lo || v > hi) {
      throw ConfigError(std::string(key) + ": must be in [" + formatNumber(lo) + ", " +
                        formatNumber(hi) + "] (got " + formatNumber(v) + ")");
    }
  };
  positive(precision, "precision");
  if (!std::isfinite(coverage_tolerance) || coverage_tolerance < 0.0) {
    throw ConfigError("coverage_tolerance: must be finite and >= 0 (got " +
                      formatNumber(coverage_tolerance) + ")");
  }
  if (threads < 1 || threads > 256) throw ConfigError("threads: must be in [1, 256]");
  if (max_particles < 1) throw ConfigError("max_particles: must be >= 1");
  if (max_particles > 50000000) throw ConfigError("max_particles: must be <= 50000000");
  if (max_steps < 1) throw ConfigError("max_steps: must be >= 1");
  if (candidate_attempts < 1 || candidate_attempts > 1000) {
    throw ConfigError("candidate_attempts: must be in [1, 1000]");
  }
  range(candidate_shell, 0.0, 1.0, "candidate_shell");
  range(overlap_tolerance, 0.0, 0.5, "overlap_tolerance");
  positive(motionless_speed, "motionless_speed");
  range(seed_grid_ratio, 0.25, 4.0, "seed_grid_ratio");
  range(dt_safety, 1e-4, 0.5, "dt_safety");
  range(damping_ratio, 0.0, 100.0, "damping_ratio");
  range(cutoff_ratio, 1.0, 3.0, "cutoff_ratio");
  range(force_cap_ratio, 0.5, 0.99, "force_cap_ratio");
  range(restitution, 0.0, 1.0, "restitution");
  range(friction, 0.0, 100.0, "friction");
  if (steps_per_round < 1 || steps_per_round > 1000) {
    throw ConfigError("steps_per_round: must be in [1, 1000]");
  }
  positive(equilibrium_speed, "equilibrium_speed");
  range(sleep_threshold, 0.0, 0.1, "sleep_threshold");
  if (sleep_threshold >= equilibrium_speed) {
    throw ConfigError("sleep_threshold: must be below equilibrium_speed");
  }
  if (equilibrium_steps < 1) throw ConfigError("equilibrium_steps: must be >= 1");
  if (max_relax_steps < 0) throw ConfigError("max_relax_steps: must be >= 0");
  if (coverage_samples > 10000000) throw ConfigError("coverage_samples: must be <= 10000000");
  if (refinement_passes < 0 || refinement_passes > 100) {
    throw ConfigError("refinement_passes: must be in [0, 100]");
  }
  range(refine_overlap_tolerance, 0.0, 0.5, "refine_overlap_tolerance");
  range(refine_threshold, 0.1, 1.0, "refine_threshold");
  range(edge_radius_ratio, 0.05, 1.0, "edge_radius_ratio");
  if (!layers.empty()) validateLayers(layers);
}

// ------------------------------------------------------------------------------------------
// Report

std::string QualityReport::toText() const {
  std::ostringstream s;
  s << std::setprecision(4);
  s << "particles: " << particles << "\n";
  for (const auto& l : layers) {
    s << "  layer " << l.name << ": " << l.count << " particles, radius " << l.radius * 1e3
      << " mm\n";
  }
  s << "enclosed volume: " << enclosed_volume * 1e6 << " cm^3, particle volume "
    << particle_volume * 1e6 << " cm^3, filled fraction " << filled_fraction << "\n";
  s << "boundary coverage (" << coverage_samples << " samples): max " << coverage_max * 1e3
    << " mm, p95 " << coverage_p95 * 1e3 << " mm, mean " << coverage_mean * 1e3 << " mm, tolerance "
    << coverage_tolerance * 1e3 << " mm" << (precision_met ? " (met)" : " (NOT met)") << "\n";
  if (!precision_met) {
    s << "  " << uncovered_samples << " samples above the tolerance; largest gaps at";
    for (const CoverageGap& g : worst_gaps) {
      s << " (" << g.position.x() << ", " << g.position.y() << ", " << g.position.z()
        << ") m: " << g.gap * 1e3 << " mm (+" << (g.gap - coverage_tolerance) * 1e3 << ");";
    }
    s << "\n";
  }
  s << "smallest pair distance / r0: " << min_pair_ratio << "\n";
  s << "outside: " << outside << ", protruding: " << protruding << " (projected " << projected
    << ", discarded " << discarded << ")\n";
  s << "deepest inner point: " << max_depth * 1e3 << " mm\n";
  s << "iterations: " << iterations << ", candidates: " << candidates << " (accepted " << accepted
    << "), refinement passes: " << refinement_passes << ", edge particles: " << edge_particles
    << "\n";
  s << "seconds: " << seconds << " (" << threads << " thread" << (threads > 1 ? "s" : "") << ")\n";
  return s.str();
}

// ------------------------------------------------------------------------------------------

double deepestPoint(const Boundary& boundary, Vec3* where, int resolution) {
  if (resolution < 2) throw InvalidArgument("deepestPoint: resolution must be >= 2");
  DepthGrid g;
  g.build(boundary, resolution, nullptr);
  Vec3 p;
  const double d = refineDeepest(boundary, g, &p);
  if (where) *where = p;
  return d;
}

namespace {

std::vector<Layer> layersForDepth(const ReconstructionOptions& options, double depth) {
  if (!(depth > 0.0)) {
    throw InvalidArgument("boundary: no inner point found (the deepest point is " +
                          formatNumber(depth) +
                          " m inside); is the surface closed and oriented outwards?");
  }
  std::vector<Layer> layers = options.layers;
  if (layers.empty()) {
    if (options.precision > depth) {
      throw InvalidArgument("precision: " + formatNumber(options.precision) +
                            " m is larger than the organ (its deepest inner point is " +
                            formatNumber(depth) + " m from the boundary)");
    }
    layers = defaultLayers(options.precision, depth);
  }
  validateLayers(layers);
  if (layers.back().band_min > depth) {
    throw InvalidArgument("layers: the outermost layer's band_min " +
                          formatNumber(layers.back().band_min) + " m is deeper than the organ (" +
                          formatNumber(depth) + " m): no particle fits");
  }
  return layers;
}

}  // namespace

std::string FillEstimate::toText(const std::vector<Layer>& layers) const {
  std::ostringstream os;
  os << std::setprecision(2) << particles << " particles (";
  for (std::size_t l = 0; l < layer_particles.size(); ++l) {
    os << (l ? ", " : "") << (l < layers.size() ? layers[l].name : "layer " + std::to_string(l))
       << " " << layer_particles[l];
  }
  os << ")";
  return os.str();
}

FillEstimate estimateFill(const Boundary& boundary, const std::vector<Layer>& layers,
                          int resolution) {
  if (resolution < 2) throw InvalidArgument("estimateFill: resolution must be >= 2");
  const Aabb box = boundary.bounds();
  if (box.empty() || !box.min.allFinite() || !box.max.allFinite()) {
    throw InvalidArgument("estimateFill: the boundary has an empty or non-finite bounding box");
  }
  DepthGrid g;
  g.build(boundary, resolution, nullptr);
  return estimateFromGrid(boundary, g, layers);
}

std::vector<Layer> resolveLayers(const Boundary& boundary, const ReconstructionOptions& options) {
  options.validate();
  DepthGrid g;
  g.build(boundary, kDepthGridResolution, nullptr);
  Vec3 p;
  return layersForDepth(options, refineDeepest(boundary, g, &p));
}

// ------------------------------------------------------------------------------------------
// The filler

namespace {

class Filler {
 public:
  Filler(const Boundary& b, const ReconstructionOptions& o, std::vector<Layer> layers,
         const ReconstructionCallback& cb, ThreadPool* pool, const DepthGrid* depth_grid,
         const Vec3& deepest, double max_depth, Profile* prof)
      : b_(b),
        o_(o),
        layers_(std::move(layers)),
        cb_(cb),
        pool_(pool),
        dg_(*depth_grid),
        deepest_(deepest),
        max_depth_(max_depth),
        prof_(*prof) {
    const int nl = static_cast<int>(layers_.size());
    nl_ = nl;
    pairs_.resize(nl * nl);
    double dt = kInf;
    r_min_ = kInf;
    r_max_ = 0.0;
    for (int a = 0; a < nl; ++a) {
      r_min_ = std::min(r_min_, layers_[a].radius);
      r_max_ = std::max(r_max_, layers_[a].radius);
      for (int c = 0; c < nl; ++c) {
        const Layer& la = layers_[a];
        const Layer& lc = layers_[c];
        PairParams& p = pairs_[a * nl + c];
        LjPairParams lj = layerPairParams(la, lc);
        lj.cutoff_factor = std::max(o_.cutoff_ratio, 1.0 + 1e-9);
        p.kernel = LjPairKernel(lj, LjCutoffMode::kShiftForce);
        p.r0 = la.radius + lc.radius;
        const double rc = lj.cutoff_factor * p.r0;
        p.rc2 = rc * rc;
        p.k = p.kernel.stiffness(p.r0, p.r0);
        const double rcap = o_.force_cap_ratio * p.r0;
        p.rcap2 = rcap * rcap;
        p.fcap = p.kernel.force(rcap, p.r0);
        const double mmin = std::min(la.particleMass(), lc.particleMass());
        dt = std::min(dt, o_.dt_safety * std::sqrt(mmin / p.k));
      }
    }
    dt_ = dt;
    sleep_v_ = o_.sleep_threshold;
    sleep_a_ = 2.0 * o_.sleep_threshold;
    for (int a = 0; a < nl; ++a) {
      const Layer& l = layers_[a];
      const double m = l.particleMass();
      const double k = pairs_[a * nl + a].k;
      mass_.push_back(m);
      drag_.push_back(o_.damping_ratio * 2.0 * std::sqrt(k * m));
      speed_scale_.push_back(std::sqrt(m / k) / l.radius);  // |v| * T / R
      accel_scale_.push_back((m / k) / (m * l.radius));     // |f| / m * T^2 / R
      lo_.push_back(l.band_min);
      contact_eps_.push_back(kContactSlack * l.radius);
      hi_.push_back(l.band_max);
    }
    margin_ = 0.3 * r_min_;
    for (const PairParams& p : pairs_)
      max_reach_ = std::max(max_reach_, std::sqrt(p.rc2) + margin_);
    Aabb box = b_.bounds();
    const Vec3 pad = Vec3::Constant(2.0 * r_max_);
    box.min -= pad;
    box.max += pad;
    std::vector<double> cells;
    for (int a = 0; a < nl; ++a) {
      cells.push_back(2.0 * layers_[a].radius * o_.cutoff_ratio + margin_);
    }
    index_.init(box, cells);
    box_ = box;
    tolerance_ = o_.coverage_tolerance > 0.0 ? o_.coverage_tolerance : layers_.back().radius;
    start_ = std::chrono::steady_clock::now();
  }

  void run() {
    for (int l = 0; l + 1 < nl_; ++l) fillLayer(l);
    // The outermost layer: first the particles on the boundary (the skin proper), then the
    // precision criterion on them, then the rest of its band.
    if (o_.snap_skin) {
      const int skin = nl_ - 1;
      surface_only_ = true;
      fillLayer(skin);
      surface_only_ = false;
      refine(o_.refinement_passes);
      fillLayer(skin);
    } else {
      fillLayer(nl_ - 1);
      refine(o_.refinement_passes);
    }
    report_.iterations = steps_;
    report_.candidates = candidates_;
    report_.accepted = accepted_;
    if (std::getenv("POM_RECON_DEBUG")) {
      std::fprintf(stderr, "steps %zu rebuilds %zu (lists %zu) rounds %llu dt %g mean active %g\n",
                   steps_, rebuilds_, rebuilt_, static_cast<unsigned long long>(round_), dt_,
                   steps_ ? double(active_sum_) / steps_ : 0.0);
    }
  }

  ParticleSet& particles() { return ps_; }
  QualityReport& report() { return report_; }
  double tolerance() const { return tolerance_; }
  /// The precision criterion's boundary samples (empty when no refinement pass ran).
  const std::vector<Vec3>& refinementSamples() const { return samples_; }
  bool stopped() const { return steps_ >= o_.max_steps; }

 private:
  // ---- particles

  std::int32_t addParticle(const Vec3& p, int layer, double depth) {
    if (ps_.size() >= o_.max_particles) {
      throw LimitExceeded(
          "reconstruction: more than max_particles = " + std::to_string(o_.max_particles) +
          " particles (layer '" + layers_[layer].name + "'); raise the precision or max_particles");
    }
    const std::int32_t k = ps_.add(p, layers_[layer].radius, mass_[layer], 0, layer, 0, 0);
    wc_pos_.push_back(p);
    wc_depth_.push_back(depth);
    wc_n_.push_back(Vec3::Zero());
    wc_reach_.push_back(kWallReachMax);
    ref_pos_.push_back(p);
    speed_.push_back(0.0);
    awake_.push_back(1);
    waits_.push_back(0);
    index_.add(k, p, layer);
    // Verlet list of the new particle, and the new particle in its neighbours' lists. The
    // margin 1.5 x is what keeps the lists exact until the next rebuild (see rebuildLists).
    nbr_.emplace_back();
    const double extra = 1.5 * margin_;
    for (int c = 0; c < nl_; ++c) {
      const double reach = std::sqrt(pairs_[layer * nl_ + c].rc2) + extra;
      const double reach2 = reach * reach;
      index_.grid(c).visit(p, reach, index_.next(), [&](std::int32_t j) {
        if (j != k && (ps_.position[j] - p).squaredNorm() < reach2) {
          nbr_[k].push_back(j);
          nbr_[j].push_back(k);
        }
        return false;
      });
    }
    std::sort(nbr_[k].begin(), nbr_[k].end());
    ++accepted_;
    return k;
  }

  /// True when a particle of `layer` at q overlaps no particle by more than `tol` r0.
  bool isFree(const Vec3& q, int layer, double tol) const {
    for (int c = 0; c < nl_; ++c) {
      const double rad = (1.0 - tol) * pairs_[layer * nl_ + c].r0;
      const double rad2 = rad * rad;
      const bool hit = index_.grid(c).visit(q, rad, index_.next(), [&](std::int32_t j) {
        return (ps_.position[j] - q).squaredNorm() < rad2;
      });
      if (hit) return false;
    }
    return true;
  }

  /// Moves q onto the layer's outer wall (depth band_min) along the boundary normal; writes
  /// the exact depth there. False when the projection does not land in the band.
  bool snapToWall(Vec3* q, int layer, double* depth) const {
    Vec3 c, nout;
    b_.closestPoint(*q, &c, &nout);
    *q = c - nout * (lo_[layer] * (1.0 + 1e-6));
    *depth = -b_.signedDistance(*q);
    return inBand(*depth, layer);
  }

  bool inBand(double depth, int layer) const { return depth >= lo_[layer] && depth < hi_[layer]; }

  // ---- neighbour lists

  /// Rebuilds the Verlet lists (reach: cutoff + margin) of the particles that moved since their
  /// list was built and of every particle within reach of one of them; the others keep theirs
  /// (nothing around them changed). The lists are sorted, and the force loop and the active set
  /// use only the pairs within the cutoff, so the model does not depend on which lists were
  /// rebuilt when.
  void rebuildLists() {
    index_.rebuild(ps_);
    const std::size_t n = ps_.size();
    nbr_.resize(n);
    redo_.clear();
    std::size_t moved = 0;
    for (std::size_t i = 0; i < n; ++i) moved += ps_.position[i] != ref_pos_[i] ? 1 : 0;
    if (full_rebuild_ || 4 * moved > n) {
      for (std::size_t i = 0; i < n; ++i) redo_.push_back(static_cast<std::int32_t>(i));
    } else {
      mark_.assign(n, 0);
      for (std::size_t i = 0; i < n; ++i) {
        if (ps_.position[i] == ref_pos_[i]) continue;
        const Vec3& p = ps_.position[i];
        mark_[i] = 1;
        for (int c = 0; c < nl_; ++c) {
          const double reach = max_reach_;
          index_.grid(c).visit(p, reach, index_.next(), [&](std::int32_t j) {
            if ((ps_.position[j] - p).squaredNorm() < reach * reach) mark_[j] = 1;
            return false;
          });
        }
      }
      for (std::size_t i = 0; i < n; ++i) {
        if (mark_[i]) redo_.push_back(static_cast<std::int32_t>(i));
      }
    }
    auto work = [&](std::size_t begin, std::size_t end, int) {
      for (std::size_t k = begin; k < end; ++k) {
        const std::size_t i = redo_[k];
        nbr_[i].clear();  // keeps its capacity: no allocation once the lists have grown
        const int a = ps_.layer[i];
        const Vec3& p = ps_.position[i];
        for (int c = 0; c < nl_; ++c) {
          const double reach = std::sqrt(pairs_[a * nl_ + c].rc2) + margin_;
          const double reach2 = reach * reach;
          index_.grid(c).visit(p, reach, index_.next(), [&](std::int32_t j) {
            if (static_cast<std::size_t>(j) != i && (ps_.position[j] - p).squaredNorm() < reach2) {
              nbr_[i].push_back(j);
            }
            return false;
          });
        }
        // Ascending order: the force sums do not depend on the cell traversal or on when the
        // lists were rebuilt (addParticle appends the newest, largest index).
        std::sort(nbr_[i].begin(), nbr_[i].end());
      }
    };
    parallelFor(pool_, redo_.size(), work);
    for (std::int32_t i : redo_) ref_pos_[i] = ps_.position[i];
    ++rebuilds_;
    rebuilt_ += redo_.size();
  }

  // ---- walls: the layer's band [lo, hi) of depths, the outer one being the boundary itself
  // for the outermost layer (lo = R). Depth is -signedDistance, cached per particle and
  // extrapolated linearly along the inward normal while the particle moves less than its
  // re-query distance (0.2 R, down to 0.025 R where the linear estimate was found off).

  /// Returns true when particle i is within its band's walls' reach; writes the depth
  /// estimate and the inward normal.
  bool wallDepth(std::size_t i, double* depth, Vec3* n_in) {
    const int a = ps_.layer[i];
    const double r = layers_[a].radius;
    const Vec3& p = ps_.position[i];
    const double delta = (p - wc_pos_[i]).norm();
    const double reach = wc_reach_[i] * r;
    if (delta <= reach) {
      const double lower = wc_depth_[i] - delta, upper = wc_depth_[i] + delta;
      if (lower > lo_[a] + contact_eps_[a] && upper < hi_[a] - contact_eps_[a]) return false;
      if (wc_n_[i].squaredNorm() > 0.5) {
        *depth = wc_depth_[i] + wc_n_[i].dot(p - wc_pos_[i]);
        *n_in = wc_n_[i];
        return true;
      }
    }
    Vec3 c, nout;
    b_.closestPoint(p, &c, &nout);
    const double d = -b_.signedDistance(p);
    if (wc_n_[i].squaredNorm() > 0.5) {
      // Where the linear estimate was off (a crease or a corner: another face came closer),
      // query again sooner; where it held (a flat or smooth wall), later again.
      const double err = std::abs(wc_depth_[i] + wc_n_[i].dot(p - wc_pos_[i]) - d);
      wc_reach_[i] = err > kWallLinearError * r ? std::max(kWallReachMin, 0.5 * wc_reach_[i])
                                                : std::min(kWallReachMax, 2.0 * wc_reach_[i]);
    }
    wc_pos_[i] = p;
    wc_depth_[i] = d;
    wc_n_[i] = -nout;
    *depth = d;
    *n_in = -nout;
    return true;
  }

  // ---- dynamics

  /// One semi-implicit Euler step with implicit drag and boundary contact (MODEL.md).
  /// Returns the largest speed [R/T].
  double step() {
    using Clock = std::chrono::steady_clock;
    const auto t_start = Clock::now();
    const std::size_t n = ps_.size();
    const int nt = pool_->threads();
    std::vector<double> max_speed(nt, 0.0), max_disp(nt, 0.0);
    std::vector<char> bad(nt, 0);
    // Active set: the awake particles and their neighbours, ascending. A sleeping particle
    // whose neighbours all sleep keeps its position (nothing around it changed).
    mark_.assign(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
      if (!awake_[i]) continue;
      mark_[i] = 1;
      const Vec3 pi = ps_.position[i];
      const PairParams* row = &pairs_[ps_.layer[i] * nl_];
      for (std::int32_t j : nbr_[i]) {
        if ((pi - ps_.position[j]).squaredNorm() < row[ps_.layer[j]].rc2) mark_[j] = 1;
      }
    }
    act_.clear();
    for (std::size_t i = 0; i < n; ++i) {
      if (mark_[i]) act_.push_back(static_cast<std::int32_t>(i));
    }
    const std::size_t na = act_.size();
    active_sum_ += na;
    {
      const int ph = prof_.phase.load(std::memory_order_relaxed);
      ++prof_.steps[ph];
      prof_.active[ph] += na;
    }
    const auto t_active = Clock::now();
    // Forces, each particle summing its own list (deterministic order, no shared writes).
    parallelFor(pool_, na, [&](std::size_t begin, std::size_t end, int) {
      for (std::size_t k = begin; k < end; ++k) {
        const std::size_t i = act_[k];
        const int a = ps_.layer[i];
        const Vec3 pi = ps_.position[i];
        Vec3 f = Vec3::Zero();
        const PairParams* row = &pairs_[a * nl_];
        for (std::int32_t j : nbr_[i]) {
          const Vec3 d = pi - ps_.position[j];
          const double fr = row[ps_.layer[j]].forceOverR(d.squaredNorm());
          if (fr != 0.0) f += fr * d;
        }
        ps_.force[i] = f;
      }
    });
    const auto t_force = Clock::now();
    const double dt = dt_;
    parallelFor(pool_, na, [&](std::size_t begin, std::size_t end, int t) {
      double vmax = 0.0, dmax = 0.0;
      for (std::size_t k = begin; k < end; ++k) {
        const std::size_t i = act_[k];
        const int a = ps_.layer[i];
        Vec3& v = ps_.velocity[i];
        Vec3 f = ps_.force[i];
        const double m = mass_[a];
        double depth = 0.0;
        Vec3 n;
        const bool near = wallDepth(i, &depth, &n);
        const bool out_contact = near && depth <= lo_[a] + contact_eps_[a];
        const bool in_contact = near && depth >= hi_[a] - contact_eps_[a];
        if (out_contact || in_contact) {
          const Vec3 nn = out_contact ? n : Vec3(-n);  // towards the allowed side
          const double fn = f.dot(nn);
          if (fn < 0.0) {
            const Vec3 vt = v - v.dot(nn) * nn;
            f -= fn * nn;                    // contact force: slide along the wall
            f += -o_.friction * (-fn) * vt;  // Coulomb-like friction
          }
        }
        v = (v + dt / m * f) / (1.0 + dt * drag_[a] / m);
        if (out_contact || in_contact) {
          const Vec3 nn = out_contact ? n : Vec3(-n);
          const double vn = v.dot(nn);
          if (vn < 0.0) v = v - vn * nn - o_.restitution * vn * nn;  // v_t - r v_n
        }
        const double s = v.norm() * speed_scale_[a];
        // Asleep: slower than sleep_threshold R/T and accelerated by less than
        // 2 sleep_threshold R/T^2; then it stops exactly.
        if (s < sleep_v_ && f.norm() * accel_scale_[a] < sleep_a_) {
          v.setZero();
          awake_[i] = 0;
          speed_[i] = 0.0;
          continue;
        }
        awake_[i] = 1;
        Vec3& p = ps_.position[i];
        p += dt * v;
        // Penetration: project back onto the band along the normal.
        if (near) {
          const double dnew = depth + n.dot(dt * v);
          if (dnew < lo_[a]) {
            p += (lo_[a] - dnew) * n;
          } else if (dnew > hi_[a]) {
            p -= (dnew - hi_[a]) * n;
          }
        }
        if (!std::isfinite(p.x() + p.y() + p.z() + v.x() + v.y() + v.z())) bad[t] = 1;
        speed_[i] = s;
        vmax = std::max(vmax, s);
        dmax = std::max(dmax, (p - ref_pos_[i]).squaredNorm());
      }
      max_speed[t] = std::max(max_speed[t], vmax);
      max_disp[t] = std::max(max_disp[t], dmax);
    });
    for (int t = 0; t < nt; ++t) {
      if (bad[t]) {
        throw NumericalError("reconstruction: NaN/Inf after step " + std::to_string(steps_) +
                             " (dt " + formatNumber(dt_) + " s); lower dt_safety");
      }
    }
    ++steps_;
    const auto t_integrate = Clock::now();
    const double disp = std::sqrt(*std::max_element(max_disp.begin(), max_disp.end()));
    if (disp > 0.5 * margin_) rebuildLists();
    const auto t_end = Clock::now();
    prof_.step_active += std::chrono::duration<double>(t_active - t_start).count();
    prof_.step_force += std::chrono::duration<double>(t_force - t_active).count();
    prof_.step_integrate += std::chrono::duration<double>(t_integrate - t_force).count();
    prof_.step_lists += std::chrono::duration<double>(t_end - t_integrate).count();
    residual_ = *std::max_element(max_speed.begin(), max_speed.end());
    return residual_;
  }

  /// Steps until equilibrium (max speed below equilibrium_speed for equilibrium_steps steps) or
  /// max_relax_steps. Returns true at equilibrium.
  bool relax(int layer, const char* phase) {
    int calm = 0;
    for (int s = 0; s < o_.max_relax_steps && steps_ < o_.max_steps; ++s) {
      const double r = step();
      calm = r < o_.equilibrium_speed ? calm + 1 : 0;
      if (calm >= o_.equilibrium_steps) return true;
      // Often enough that a caller's callback can abandon the fill within a fraction of a second
      // (the node's wall-time bound and shutdown), at the cost of one call per 10 steps.
      if (s % 10 == 9) notify(layer, phase);
    }
    return calm >= o_.equilibrium_steps || ps_.empty();
  }

  void notify(int layer, const char* phase) {
    if (!cb_) return;
    ReconstructionProgress pr;
    pr.layer = layer;
    pr.layer_name = layers_[layer].name;
    pr.phase = phase;
    pr.particles = ps_.size();
    pr.residual = residual_;
    pr.iteration = steps_;
    pr.fraction = std::min(1.0, (layer + (std::string(phase) == "refine" ? 0.9 : 0.5)) / nl_);
    cb_(pr);
  }

  // ---- creation

  /// One creation round for `layer` around the current seeds. Returns the particles created.
  std::size_t creationRound(int layer) {
    index_.rebuild(ps_);  // cheap (linked cells); positions moved since the last round
    const Layer& l = layers_[layer];
    std::vector<std::int32_t> keep;
    std::size_t created = 0;
    const std::size_t count = active_.size();
    const bool snap = o_.snap_skin && layer == nl_ - 1;
    for (std::size_t s = 0; s < count; ++s) {
      const std::int32_t seed = active_[s];
      if (speed_[seed] > o_.motionless_speed) {  // next to motionless particles only
        if (++waits_[seed] < 20) keep.push_back(seed);
        continue;
      }
      Rng rng(o_.seed, static_cast<std::uint64_t>(layer), round_, static_cast<std::uint64_t>(seed));
      const double r0 = ps_.radius[seed] + l.radius;
      bool any = false;
      const Vec3 ps = ps_.position[seed];
      // A skin seed lying on the boundary grows along the boundary's tangent plane first.
      const bool on_wall = snap && ps_.layer[seed] == layer && wc_n_[seed].squaredNorm() > 0.5 &&
                           std::abs(wc_depth_[seed] - lo_[layer]) < 0.25 * l.radius;
      for (int t = 0; t < o_.candidate_attempts; ++t) {
        Vec3 dir = rng.direction();
        if (on_wall && (t % 2 == 0)) {
          const Vec3& n = wc_n_[seed];
          const Vec3 tangent = dir - dir.dot(n) * n;
          if (tangent.squaredNorm() > 1e-6) dir = tangent.normalized();
        }
        Vec3 q = ps + r0 * (1.0 + o_.candidate_shell * rng.uniform()) * dir;
        ++candidates_;
        if (!isFree(q, layer, o_.overlap_tolerance)) continue;
        double lower, upper;
        dg_.depthBounds(q, &lower, &upper);
        if (upper < lo_[layer] || lower >= hi_[layer]) continue;
        double depth = -b_.signedDistance(q);
        if (surface_only_ && depth >= lo_[layer] + l.radius) continue;
        if (snap && depth < lo_[layer] + l.radius && depth > lo_[layer] - 2.0 * l.radius) {
          if (!snapToWall(&q, layer, &depth)) continue;
          if ((q - ps).squaredNorm() > 2.25 * r0 * r0) continue;
          if (!isFree(q, layer, o_.overlap_tolerance)) continue;
        }
        if (!inBand(depth, layer)) continue;
        const std::int32_t k = addParticle(q, layer, depth);
        keep.push_back(k);
        any = true;
        ++created;
      }
      if (any) keep.push_back(seed);  // a productive seed tries again next round
    }
    // Deterministic order: sorted, unique.
    std::sort(keep.begin(), keep.end());
    keep.erase(std::unique(keep.begin(), keep.end()), keep.end());
    active_.swap(keep);
    ++round_;
    return created;
  }

  /// Scans a grid of spacing seed_grid_ratio * R over the band and inserts a particle in every
  /// empty spot (new seeds). Returns the count inserted.
  std::size_t scan(int layer) {
    index_.rebuild(ps_);
    const double h = o_.seed_grid_ratio * layers_[layer].radius;
    const Vec3 lo = box_.min, size = box_.size();
    const int nx = static_cast<int>(size.x() / h) + 1, ny = static_cast<int>(size.y() / h) + 1,
              nz = static_cast<int>(size.z() / h) + 1;
    const bool snap = o_.snap_skin && layer == nl_ - 1;
    // Candidates on the pool: grid nodes in the band and free of the particles there at the
    // scan's start (the costly exact depth and neighbour queries). Then, in grid order, each is
    // checked again against the particles the scan has added meanwhile: a node not free at the
    // start is not free later (particles are only added), so the model is the serial scan's.
    const std::size_t nodes = static_cast<std::size_t>(nx) * ny * nz;
    std::vector<double> depth_at(nodes, kInf);
    auto node = [&](std::size_t k) {
      const int x = static_cast<int>(k % nx), y = static_cast<int>((k / nx) % ny),
                z = static_cast<int>(k / (static_cast<std::size_t>(nx) * ny));
      return Vec3(lo + h * Vec3(x + 0.5, y + 0.5, z + 0.5));
    };
    parallelFor(pool_, nodes, [&](std::size_t begin, std::size_t end, int) {
      for (std::size_t k = begin; k < end; ++k) {
        const Vec3 q = node(k);
        double lower, upper;
        dg_.depthBounds(q, &lower, &upper);
        if (upper < lo_[layer] || lower >= hi_[layer]) continue;
        if (!isFree(q, layer, 0.0)) continue;
        const double depth = -b_.signedDistance(q);
        if (!inBand(depth, layer)) continue;
        if (surface_only_ && depth >= lo_[layer] + layers_[layer].radius) continue;
        depth_at[k] = depth;
      }
    });
    std::size_t inserted = 0;
    for (std::size_t k = 0; k < nodes; ++k) {
      if (!std::isfinite(depth_at[k])) continue;
      Vec3 at = node(k);
      double depth = depth_at[k];
      if (inserted > 0 && !isFree(at, layer, 0.0)) continue;
      if (snap && depth < lo_[layer] + layers_[layer].radius) {
        if (!snapToWall(&at, layer, &depth) || !isFree(at, layer, 0.0)) continue;
      }
      const std::int32_t k2 = addParticle(at, layer, depth);
      active_.push_back(k2);
      ++inserted;
    }
    return inserted;
  }

  void fillLayer(int layer) {
    // Seeds: every particle already there (the inner layers' front) ...
    active_.clear();
    waits_.assign(ps_.size(), 0);
    for (std::size_t i = 0; i < ps_.size(); ++i) active_.push_back(static_cast<std::int32_t>(i));
    // ... and, for the first layer to receive particles, the deepest inner point.
    if (ps_.empty() && inBand(max_depth_, layer)) {
      prof_.enter(kPhaseCreate);
      index_.rebuild(ps_);
      const std::int32_t k = addParticle(deepest_, layer, max_depth_);
      active_.push_back(k);
    }
    int scans = 0;
    while (steps_ < o_.max_steps) {
      if (!active_.empty()) {
        prof_.enter(kPhaseCreate);
        creationRound(layer);
        prof_.enter(kPhaseGrow);
        for (int s = 0; s < o_.steps_per_round && steps_ < o_.max_steps; ++s) step();
        notify(layer, "grow");
        continue;
      }
      // The front is exhausted: relax, then look for empty spots the front did not reach.
      prof_.enter(kPhaseRelax);
      relax(layer, "relax");
      ++scans;
      prof_.enter(kPhaseScan);
      const std::size_t found = scan(layer);
      notify(layer, "scan");
      if (found == 0 || scans > 20) break;
    }
  }

  // ---- precision criterion

  /// Moves a refinement candidate towards the centre of the hole it is in: a few iterations
  /// of q += 1/2 sum_j (r0_j - |q - p_j|) u_j over the overlapped neighbours, kept on the
  /// skin's wall. False when it leaves the band.
  bool centreInHole(Vec3* q, int layer) const {
    const double r = layers_[layer].radius;
    const Vec3 start = *q;
    for (int it = 0; it < 12; ++it) {
      Vec3 push = Vec3::Zero();
      double worst = 0.0;
      for (int c = 0; c < nl_; ++c) {
        const double r0 = pairs_[layer * nl_ + c].r0;
        index_.grid(c).visit(*q, r0, index_.next(), [&](std::int32_t j) {
          const Vec3 d = *q - ps_.position[j];
          const double dist = d.norm();
          if (dist < r0 && dist > 1e-12) {
            push += (r0 - dist) / dist * d;
            worst = std::max(worst, 1.0 - dist / r0);
          }
          return false;
        });
      }
      if (worst <= 0.25 * o_.refine_overlap_tolerance) break;
      const double len = push.norm();
      *q += (len > 0.5 * r ? 0.5 * r / len : 0.5) * push;
      if ((*q - start).norm() > 1.5 * r) return false;  // drifted away from the gap
      double depth = 0.0;
      if (o_.snap_skin && !snapToWall(q, layer, &depth)) return false;
    }
    return true;
  }

  /// True when some particle of `layer` has its surface within `gap` of q.
  bool covered(const Vec3& q, int layer, double gap) const {
    const double reach = gap + layers_[layer].radius;
    const double reach2 = reach * reach;
    return index_.grid(layer).visit(q, reach, index_.next(), [&](std::int32_t j) {
      return (ps_.position[j] - q).squaredNorm() <= reach2;
    });
  }

  /// The precision criterion: up to `passes` passes of targeted refinement, each followed by a
  /// relaxation (new particles may overlap by refine_overlap_tolerance: relaxed before use).
  void refine(int passes) {
    prof_.enter(kPhaseRefine);
    const int skin = nl_ - 1;
    std::size_t count = o_.coverage_samples;
    const double rs = layers_[skin].radius;
    if (count == 0) {
      count = static_cast<std::size_t>(8.0 * b_.area() / (kPi * rs * rs));
      count = std::clamp<std::size_t>(count, 2000, 200000);
    }
    // Twice the report's density, and a threshold below the tolerance, so that the points
    // between the samples are covered too (the gap is 1-Lipschitz along the surface).
    samples_ = b_.sampleSurface(kRefineSampling * count, o_.seed ^ 0x5eedc0feULL);
    const double threshold = o_.refine_threshold * tolerance_;
    const Layer& l = layers_[skin];
    for (int pass = 0; pass < passes && steps_ < o_.max_steps; ++pass) {
      prof_.enter(kPhaseRefine);
      index_.rebuild(ps_);
      std::vector<std::size_t> uncovered;
      for (std::size_t s = 0; s < samples_.size(); ++s) {
        if (!covered(samples_[s], skin, threshold)) uncovered.push_back(s);
      }
      if (uncovered.empty()) return;
      std::size_t added = 0;
      for (std::size_t s : uncovered) {
        const Vec3& q = samples_[s];
        if (covered(q, skin, threshold)) continue;  // covered meanwhile
        Vec3 c, nout;
        b_.closestPoint(q, &c, &nout);
        Vec3 cand = c - nout * (l.band_min * (1.0 + 1e-6));
        ++candidates_;
        const bool centred = centreInHole(&cand, skin);
        double depth = 0.0;
        if (!(centred && isFree(cand, skin, o_.refine_overlap_tolerance) &&
              inBand(depth = -b_.signedDistance(cand), skin))) {
          continue;
        }
        addParticle(cand, skin, depth);
        ++added;
      }
      ++report_.refinement_passes;
      if (std::getenv("POM_RECON_DEBUG")) {
        std::fprintf(stderr, "refine pass %d: uncovered %zu added %zu particles %zu\n", pass,
                     uncovered.size(), added, ps_.size());
      }
      notify(skin, "refine");
      if (added == 0) return;
      prof_.enter(kPhaseRefRelax);
      relax(skin, "refine");
    }
  }

  const Boundary& b_;
  const ReconstructionOptions& o_;
  std::vector<Layer> layers_;
  const ReconstructionCallback& cb_;
  ThreadPool* pool_;
  const DepthGrid& dg_;
  Vec3 deepest_;
  double max_depth_;
  Profile& prof_;
  int nl_ = 0;
  std::vector<PairParams> pairs_;
  std::vector<double> mass_, drag_, speed_scale_, accel_scale_, lo_, hi_, contact_eps_;
  double sleep_v_ = 0.0, sleep_a_ = 0.0;  // [R/T], [R/T^2]
  double dt_ = 0.0, r_min_ = 0.0, r_max_ = 0.0, margin_ = 0.0, tolerance_ = 0.0;
  Aabb box_;
  ParticleSet ps_;
  std::vector<Vec3> wc_pos_, wc_n_, ref_pos_;
  std::vector<double> wc_depth_, speed_;
  std::vector<double> wc_reach_;  // re-query distance of the wall cache [R]

  std::vector<std::uint8_t> awake_, mark_;  // sleeping particles are skipped by step()
  std::vector<std::int32_t> act_, redo_;
  std::size_t rebuilt_ = 0;
  double max_reach_ = 0.0;  // largest cutoff + margin of any pair of layers
  // Every list at every rebuild (POM_RECON_FULL_REBUILD set): the same model, for checking that.
  bool full_rebuild_ = std::getenv("POM_RECON_FULL_REBUILD") != nullptr;
  std::vector<std::vector<std::int32_t>> nbr_;
  LayerIndex index_;
  std::vector<std::int32_t> active_;
  std::vector<int> waits_;
  std::vector<Vec3> samples_;
  std::size_t active_sum_ = 0;
  std::size_t steps_ = 0, candidates_ = 0, accepted_ = 0, rebuilds_ = 0;
  std::uint64_t round_ = 0;
  double residual_ = 0.0;
  bool surface_only_ = false;  // creation restricted to the outer wall (skin on the boundary)
  QualityReport report_;
  std::chrono::steady_clock::time_point start_;
};

/// Moves every particle whose centre is not in its layer's band [band_min, band_max) of exact
/// depths into it along the boundary normal (for the outermost layer band_min = R: the sphere
/// lies inside); removes those that cannot be (a region thinner than the band). The in-loop
/// walls use a linearised depth, so the moves are tiny. Returns (moved > 1% R, discarded).
std::pair<std::size_t, std::size_t> enforceBands(const Boundary& b,
                                                 const std::vector<Layer>& layers,
                                                 ParticleSet* ps) {
  std::size_t projected = 0, discarded = 0;
  std::vector<bool> keep(ps->size(), true);
  for (std::size_t i = 0; i < ps->size(); ++i) {
    const Layer& l = layers[ps->layer[i]];
    const double lo = l.band_min * (1.0 + 1e-9);
    const double hi = l.band_max;
    Vec3& p = ps->position[i];
    const Vec3 start = p;
    double d = -b.signedDistance(p);
    if (d >= lo && d < hi) continue;
    for (int it = 0; it < 4 && !(d >= lo && d < hi); ++it) {
      Vec3 c, nout;
      b.closestPoint(p, &c, &nout);
      const double target =
          d < lo ? l.band_min * (1.0 + 1e-6) : std::max(l.band_min, hi - 1e-6 * l.radius);
      p += (d - target) * nout;  // depth d -> target along the inward normal -nout
      d = -b.signedDistance(p);
    }
    ps->velocity[i].setZero();
    if (!(d >= l.band_min * (1.0 - 1e-6) && d < hi)) {
      keep[i] = false;
      ++discarded;
    } else if ((p - start).norm() > 0.01 * l.radius) {
      ++projected;
    }
  }
  if (discarded) ps->compact(keep);
  return {projected, discarded};
}

/// The particles of a finished fill in a grid per layer (cells of a diameter), over the
/// boundary's box padded by the largest diameter: what the edge pass and the report query.
LayerIndex particleIndex(const Boundary& b, const std::vector<Layer>& layers,
                         const ParticleSet& ps) {
  double rmax = 0.0;
  for (const Layer& l : layers) rmax = std::max(rmax, l.radius);
  Aabb box = b.bounds();
  box.min -= Vec3::Constant(2.0 * rmax);
  box.max += Vec3::Constant(2.0 * rmax);
  LayerIndex index;
  std::vector<double> cells;
  for (const Layer& l : layers) cells.push_back(2.0 * l.radius);
  index.init(box, cells);
  index.rebuild(ps);
  return index;
}

/// Edge particles (the precision criterion where the skin cannot reach): at a sharp convex
/// edge of dihedral angle t or a part thinner than the skin, a skin sphere of radius R inside
/// the boundary stays R (1 / sin(t / 2) - 1) from the edge, above the tolerance for t < 60
/// degrees whatever the refinement does. For each refinement sample still uncovered (largest
/// gap first), spheres of radius r = 0.8^k R (k = 1, 2, ...; r >= edge_radius_ratio R) are
/// tried, the largest first: at depth r below the sample, moved inwards until the sphere lies
/// inside (in a wedge, along its bisector), then towards the centre of the hole between the
/// particles it overlaps, kept if it covers the sample within the refinement threshold and
/// overlaps no particle by more than overlap_tolerance. It joins the skin with the layer's
/// density (mass m (r / R)^3). Placed after the last relaxation: the reconstruction does not
/// relax them. Since the ladder starts at 0.8 R, a ratio above 0.8 adds none.
std::size_t addEdgeParticles(const Boundary& b, const std::vector<Layer>& layers,
                             const ReconstructionOptions& o, double tolerance,
                             const std::vector<Vec3>& samples, ParticleSet* ps) {
  if (!(o.edge_radius_ratio < 1.0) || samples.empty() || ps->empty()) return 0;
  const int nl = static_cast<int>(layers.size());
  const int skin = nl - 1;
  // No skin at all (a boundary thinner than the skin's band): the report measures the coverage
  // on the deepest layer that has particles; edge particles are not what it lacks.
  if (std::find(ps->layer.begin(), ps->layer.end(), skin) == ps->layer.end()) return 0;
  const Layer& l = layers[skin];
  const double R = l.radius;
  const double threshold = o.refine_threshold * tolerance;
  LayerIndex index = particleIndex(b, layers, *ps);
  auto gap = [&](const Vec3& q) {
    double best = kInf;
    index.grid(skin).visit(q, threshold + R, index.next(), [&](std::int32_t j) {
      best = std::min(best, (ps->position[j] - q).norm() - ps->radius[j]);
      return false;
    });
    return best;
  };
  // Free when no particle overlaps the sphere (x, r) by more than overlap_tolerance; `push`
  // is the sum of the overlaps, pointing away from the neighbours.
  auto free = [&](const Vec3& x, double r, Vec3* push) {
    bool ok = true;
    push->setZero();
    for (int c = 0; c < nl; ++c) {
      const double reach = r + layers[c].radius;
      index.grid(c).visit(x, reach, index.next(), [&](std::int32_t j) {
        const Vec3 d = x - ps->position[j];
        const double dist = d.norm(), r0 = r + ps->radius[j];
        if (dist < r0 && dist > 1e-12 * r0) *push += (r0 - dist) / dist * d;
        if (dist < (1.0 - o.overlap_tolerance) * r0) ok = false;
        return false;
      });
    }
    return ok;
  };
  // Moves x inwards until the sphere (x, r) lies inside; false if it cannot. Along the inward
  // normal of the nearest face; in a wedge, where that alternates between two faces, along
  // their bisector -(n1 + n2), on which the depth grows at the rate |n1 + n2| / 2.
  auto insideBy = [&](Vec3* x, double r) {
    double d = -b.signedDistance(*x);
    Vec3 prev = Vec3::Zero();
    for (int it = 0; it < 16 && d < r; ++it) {
      Vec3 cx, nx;
      b.closestPoint(*x, &cx, &nx);
      Vec3 u = -nx;
      double rate = 1.0;
      if (nx.dot(prev) < 0.5) {
        const Vec3 sum = nx + prev;
        if (sum.norm() > 1e-3) {
          u = -sum.normalized();
          rate = std::max(-u.dot(nx), 0.05);
        }
      }
      *x += u * ((r - d) * (1.0 + 1e-6) / rate);
      prev = nx;
      d = -b.signedDistance(*x);
    }
    return d >= r * (1.0 - 1e-9);
  };
  std::vector<std::pair<double, std::size_t>> uncovered;
  for (std::size_t s = 0; s < samples.size(); ++s) {
    const double g = gap(samples[s]);
    if (g > threshold) uncovered.push_back({g, s});
  }
  std::stable_sort(uncovered.begin(), uncovered.end(),
                   [](const auto& a, const auto& c) { return a.first > c.first; });
  const double rmin = std::max(o.edge_radius_ratio, 0.05) * R;
  std::size_t added = 0;
  for (const auto& u : uncovered) {
    const Vec3& q = samples[u.second];
    if (gap(q) <= threshold) continue;  // covered by an edge particle meanwhile
    Vec3 c, nout;
    b.closestPoint(q, &c, &nout);
    for (double r = 0.8 * R; r >= rmin * (1.0 - 1e-9); r *= 0.8) {
      Vec3 x = c - nout * r;
      bool placed = false;
      for (int it = 0; it < 8 && !placed; ++it) {
        if (!insideBy(&x, r)) break;                // not inside: a smaller sphere may be
        if ((x - q).norm() - r > threshold) break;  // too far: a smaller one sits nearer
        Vec3 push;
        if (free(x, r, &push)) {
          placed = true;
        } else {
          // Towards the centre of the hole: half the overlaps, at most half a radius.
          const double len = push.norm();
          x += (len > 0.5 * r ? 0.5 * r / len : 0.5) * push;
        }
      }
      if (!placed) continue;
      const double f = r / R;
      const auto k = ps->add(x, r, l.particleMass() * f * f * f, 0, skin, 0, 0);
      index.add(k, x, skin);
      ++added;
      break;
    }
  }
  return added;
}

}  // namespace

// ------------------------------------------------------------------------------------------

QualityReport measureQuality(const ParticleSet& ps, const std::vector<Layer>& layers,
                             const Boundary& boundary, std::size_t samples, double tolerance,
                             std::uint64_t seed, int threads) {
  QualityReport q;
  const int nl = static_cast<int>(layers.size());
  q.particles = ps.size();
  q.layers.resize(nl);
  for (int l = 0; l < nl; ++l) {
    q.layers[l].name = layers[l].name;
    q.layers[l].radius = layers[l].radius;
  }
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const int l = ps.layer[i];
    if (l < 0 || l >= nl) throw InvalidArgument("measureQuality: particle layer out of range");
    const double v = 4.0 / 3.0 * kPi * std::pow(ps.radius[i], 3);
    q.layers[l].count++;
    q.layers[l].particle_volume += v;
    q.particle_volume += v;
  }
  q.enclosed_volume = boundary.volume();
  q.filled_fraction = q.enclosed_volume > 0.0 ? q.particle_volume / q.enclosed_volume : 0.0;

  // Spatial index.
  const LayerIndex index = particleIndex(boundary, layers, ps);

  // Overlap: smallest |p_i - p_j| / (R_i + R_j) over pairs within 2 r0.
  q.min_pair_ratio = 2.0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    for (int c = 0; c < nl; ++c) {
      const double reach = 2.0 * (ps.radius[i] + layers[c].radius);
      index.grid(c).visit(ps.position[i], reach, index.next(), [&](std::int32_t j) {
        if (static_cast<std::size_t>(j) <= i) return false;
        const double ratio =
            (ps.position[j] - ps.position[i]).norm() / (ps.radius[i] + ps.radius[j]);
        q.min_pair_ratio = std::min(q.min_pair_ratio, ratio);
        return false;
      });
    }
  }

  // Outside / protruding (exact signed distance).
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const double sd = boundary.signedDistance(ps.position[i]);
    if (sd > 0.0) ++q.outside;
    if (sd > -0.99 * ps.radius[i]) ++q.protruding;
  }

  // Coverage by the outermost layer that has particles.
  int skin = nl - 1;
  while (skin > 0 && q.layers[skin].count == 0) --skin;
  const double rs = layers[skin].radius;
  if (samples == 0) {
    samples = static_cast<std::size_t>(8.0 * boundary.area() / (kPi * rs * rs));
    samples = std::clamp<std::size_t>(samples, 2000, 200000);
  }
  q.coverage_tolerance = tolerance > 0.0 ? tolerance : rs;
  const std::vector<Vec3> pts = boundary.sampleSurface(samples, seed);
  q.coverage_samples = pts.size();
  std::vector<std::int32_t> skin_ids;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (ps.layer[i] == skin) skin_ids.push_back(static_cast<std::int32_t>(i));
  }
  // Gap of a boundary point to the nearest skin particle's surface: an expanding search, then
  // all skin particles for far points.
  auto skin_gap = [&](const Vec3& x) {
    double best = kInf;
    for (double reach = 4.0 * rs; reach < 64.0 * rs && !std::isfinite(best); reach *= 2.0) {
      double found = kInf;
      index.grid(skin).visit(x, reach + rs, index.next(), [&](std::int32_t j) {
        found = std::min(found, (ps.position[j] - x).norm() - ps.radius[j]);
        return false;
      });
      if (found <= reach) best = found;
    }
    if (!std::isfinite(best)) {
      for (std::int32_t j : skin_ids) {
        best = std::min(best, (ps.position[j] - x).norm() - ps.radius[j]);
      }
    }
    return std::isfinite(best) ? std::max(0.0, best) : kInf;
  };
  std::vector<double> gaps(pts.size(), 0.0);
  ThreadPool pool(std::clamp(threads, 1, 256));
  parallelFor(&pool, pts.size(), [&](std::size_t begin, std::size_t end, int) {
    for (std::size_t s = begin; s < end; ++s) gaps[s] = skin_gap(pts[s]);
  });
  if (!gaps.empty()) {
    std::vector<double> sorted = gaps;
    std::sort(sorted.begin(), sorted.end());
    q.coverage_max = sorted.back();
    q.coverage_p95 = sorted[static_cast<std::size_t>(0.95 * (sorted.size() - 1))];
    double sum = 0.0;
    for (double g : sorted) sum += g;
    q.coverage_mean = sum / sorted.size();
  }
  // Where the tolerance is not met: the largest gaps, one per neighbourhood of 4 skin radii.
  const double limit = q.coverage_tolerance * (1.0 + 1e-9);
  std::vector<std::size_t> above;
  for (std::size_t s = 0; s < gaps.size(); ++s) {
    if (gaps[s] > limit) above.push_back(s);
  }
  q.uncovered_samples = above.size();
  std::stable_sort(above.begin(), above.end(),
                   [&](std::size_t a, std::size_t b) { return gaps[a] > gaps[b]; });
  for (std::size_t s : above) {
    if (q.worst_gaps.size() >= QualityReport::kMaxReportedGaps) break;
    bool near = false;
    for (const CoverageGap& g : q.worst_gaps)
      near = near || (g.position - pts[s]).norm() < 4.0 * rs;
    if (!near) q.worst_gaps.push_back({pts[s], gaps[s]});
  }
  q.precision_met = q.coverage_max <= q.coverage_tolerance * (1.0 + 1e-9);
  return q;
}

OrganReconstruction reconstruct(const BoundaryPtr& boundary, const ReconstructionOptions& options,
                                const ReconstructionCallback& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!boundary) throw InvalidArgument("reconstruct: no boundary");
  options.validate();
  const Aabb box = boundary->bounds();
  if (box.empty() || !box.min.allFinite() || !box.max.allFinite()) {
    throw InvalidArgument("reconstruct: the boundary has an empty or non-finite bounding box");
  }
  // A file read in the wrong units (1000 x too big or too small) is refused before filling.
  if (options.check_plausible_size) requirePlausibleOrganSize(*boundary, boundary->describe());
  const bool debug = std::getenv("POM_RECON_DEBUG") != nullptr;
  Profile prof;
  ProfiledBoundary profiled(*boundary, &prof);
  const Boundary& b = debug ? static_cast<const Boundary&>(profiled) : *boundary;
  ThreadPool pool(options.threads);
  DepthGrid dg;
  dg.build(b, kDepthGridResolution, &pool);
  Vec3 deepest;
  const double max_depth = refineDeepest(b, dg, &deepest);

  OrganReconstruction rec;
  rec.layers = layersForDepth(options, max_depth);
  // Refused before any particle exists: a fill far above the limit would run for hours before
  // reaching it (a liver at a precision of 0.1 um).
  const FillEstimate estimate = estimateFromGrid(b, dg, rec.layers);
  if (estimate.particles > static_cast<double>(options.max_particles)) {
    throw LimitExceeded("reconstruction: an estimated " + estimate.toText(rec.layers) + " for " +
                        b.describe() +
                        ", above max_particles = " + std::to_string(options.max_particles) +
                        "; raise the precision (larger particles) or max_particles");
  }
  rec.options = options;
  rec.options.layers = rec.layers;
  rec.boundary = boundary;
  rec.source = b.describe();

  Filler filler(b, rec.options, rec.layers, progress, &pool, &dg, deepest, max_depth, &prof);
  filler.run();
  rec.particles = std::move(filler.particles());
  prof.enter(kPhaseEnforce);
  const auto moved = enforceBands(b, rec.layers, &rec.particles);
  prof.enter(kPhaseEdge);
  const std::size_t edge = addEdgeParticles(b, rec.layers, rec.options, filler.tolerance(),
                                            filler.refinementSamples(), &rec.particles);
  prof.enter(kPhaseOther);
  const int skin = static_cast<int>(rec.layers.size()) - 1;
  for (std::size_t i = 0; i < rec.particles.size(); ++i) {
    rec.particles.velocity[i].setZero();
    rec.particles.force[i].setZero();
    if (rec.particles.layer[i] == skin &&
        -b.signedDistance(rec.particles.position[i]) < 1.5 * rec.particles.radius[i]) {
      rec.particles.flags[i] |= kFlagBoundary;
    }
  }
  const QualityReport& fr = filler.report();
  prof.enter(kPhaseMeasure);
  QualityReport q = measureQuality(rec.particles, rec.layers, b, rec.options.coverage_samples,
                                   filler.tolerance(), rec.options.seed, options.threads);
  q.projected = moved.first;
  q.discarded = moved.second;
  q.iterations = fr.iterations;
  q.candidates = fr.candidates;
  q.accepted = fr.accepted;
  q.refinement_passes = fr.refinement_passes;
  q.edge_particles = edge;
  q.max_depth = max_depth;
  q.threads = options.threads;
  prof.enter(kPhaseOther);
  rec.surface = b.toMesh(std::max(rec.layers.back().radius, box.size().maxCoeff() / 200.0));
  q.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  prof.enter(kPhaseOther);
  if (debug) prof.print();
  rec.report = q;
  if (progress) {
    ReconstructionProgress pr;
    pr.layer = skin;
    pr.layer_name = rec.layers.back().name;
    pr.phase = "finish";
    pr.particles = rec.particles.size();
    pr.iteration = q.iterations;
    pr.fraction = 1.0;
    progress(pr);
  }
  return rec;
}

}  // namespace core
}  // namespace particle_organ_model
