// XPBD with small steps for the World (see xpbd_solver.hpp for the formulas and sources).
#include "particle_organ_model/core/anim/xpbd_solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "particle_organ_model/core/anim/obstacle.hpp"
#include "particle_organ_model/core/anim/obstacle_broad_phase.hpp"
#include "particle_organ_model/core/anim/surface_binding.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/parallel.hpp"
#include "particle_organ_model/core/engine/neighbor_search.hpp"
#include "particle_organ_model/core/engine/spring.hpp"

namespace particle_organ_model {
namespace core {
namespace {

/// Below this many items a loop runs on the calling thread (particles; springs of one colour).
constexpr std::size_t kParallelMin = 1024;
constexpr std::size_t kParallelMinSprings = 512;
/// A group of particle-disjoint pair constraints below this size is projected on the calling
/// thread (with the neighbouring small groups).
constexpr std::size_t kParallelMinPairs = 512;
/// A volume term's mesh with fewer triangles than this is summed on the calling thread.
constexpr std::size_t kParallelMinTriangles = 8192;

/// x += c u and x -= c u component by component: the bits of Eigen's `x += c * u`, written out
/// because the compiler stopped inlining Eigen's assignment loop into this file's hot loops (an
/// out-of-line call per spring cost 45 % more CPU on the 10k drop).
__attribute__((always_inline)) inline void addScaled(Vec3& x, double c, const Vec3& u) {
  x[0] += c * u[0];
  x[1] += c * u[1];
  x[2] += c * u[2];
}
__attribute__((always_inline)) inline void subScaled(Vec3& x, double c, const Vec3& u) {
  x[0] -= c * u[0];
  x[1] -= c * u[1];
  x[2] -= c * u[2];
}

/// Adds the wall time since the last lap to a phase total (nothing when `times` is null).
class PhaseClock {
 public:
  explicit PhaseClock(XpbdPhaseTimes* times) : times_(times) {
    if (times_) last_ = std::chrono::steady_clock::now();
  }
  XpbdPhaseTimes* times() const { return times_; }
  void lap(double XpbdPhaseTimes::*phase) {
    if (!times_) return;
    const auto now = std::chrono::steady_clock::now();
    times_->*phase += std::chrono::duration<double>(now - last_).count();
    last_ = now;
  }

 private:
  XpbdPhaseTimes* times_;
  std::chrono::steady_clock::time_point last_;
};

template <class F>
void forEach(ThreadPool* pool, std::size_t n, F&& f, std::size_t min_parallel = kParallelMin) {
  if (!pool || pool->threads() < 2 || n < min_parallel) {
    for (std::size_t i = 0; i < n; ++i) f(i);
    return;
  }
  pool->run([&](int t) {
    std::size_t b, e;
    ThreadPool::chunk(n, pool->threads(), t, &b, &e);
    for (std::size_t i = b; i < e; ++i) f(i);
  });
}

double invMass(const ParticleSet& ps, std::size_t i) {
  return ps.isFixed(i) ? 0.0 : 1.0 / ps.mass[i];
}

/// Pairs closer than l_min + kContactSkin * R_min are kept in the contact list (see the header).
constexpr double kContactSkin = 0.2;

/// A spring as the sub-steps use it: with D = (1 + gamma)(w_i + w_j) + alpha, alpha = 1 / (ks h^2)
/// and gamma = kd / (ks h) for the sub-step h, the factors w_i / D, w_j / D precomputed (32 bytes;
/// gamma, read only when some spring is damped, in an array of its own).
struct PackedSpring {
  Index i, j;
  double rest;  // l [m]
  double ai;    // w_i / D
  double aj;    // w_j / D
};

/// One distance-constraint projection (Macklin 2016, eq. 26 with its damping term; lambda reset
/// per sub-step, one iteration): dlambda = (-C - gamma grad C . (x - x_prev)) / D.
template <bool kDamped>
inline void projectSpring(const PackedSpring& s, double gamma, const Vec3* prev, Vec3* x) {
  Vec3& xi = x[s.i];
  Vec3& xj = x[s.j];
  const Vec3 d = xj - xi;
  const double r = d.norm();
  if (!(r > 0.0)) return;
  const Vec3 u = d * (1.0 / r);
  double num = s.rest - r;
  if (kDamped) num -= gamma * u.dot((xj - prev[s.j]) - (xi - prev[s.i]));
  subScaled(xi, s.ai * num, u);
  addScaled(xj, s.aj * num, u);
}

/// A candidate pair constraint: |x_j - x_i| >= lmin (w_i + w_j > 0).
struct ContactPair {
  Index i, j;
  double lmin;  // [m]
};

/// The contact list in the order of its projection, and the scratch that orders it.
struct ContactList {
  std::vector<ContactPair> pairs;      // level by level (see levelPairs)
  std::vector<std::size_t> level_off;  // level l is pairs[level_off[l] .. level_off[l + 1])
  std::vector<ContactPair> unordered;  // the neighbour list's order
  std::vector<std::vector<ContactPair>> parts;  // per chunk
  std::vector<std::uint32_t> particle_level;    // size n, zero between calls
  std::vector<std::uint32_t> pair_level;
  std::vector<Vec3> ref;  // positions at the filtering
};

/// Groups the contact list for a parallel Gauss-Seidel pass with the serial pass's bits: pair k
/// (in list order) goes to level 1 + the highest level of the earlier pairs that share a particle
/// with it. The pairs of a level share no particle (they commute exactly), and every particle
/// meets its pairs in list order, level after level: projecting the levels in order, each in any
/// order or in parallel, computes what the serial pass over the list computes.
void levelPairs(ContactList* cl) {
  const std::vector<ContactPair>& in = cl->unordered;
  std::vector<std::uint32_t>& pl = cl->particle_level;
  cl->pair_level.resize(in.size());
  std::uint32_t levels = 0;
  for (std::size_t k = 0; k < in.size(); ++k) {
    const std::uint32_t l = std::max(pl[in[k].i], pl[in[k].j]);
    cl->pair_level[k] = l;
    pl[in[k].i] = pl[in[k].j] = l + 1;
    levels = std::max(levels, l + 1);
  }
  cl->level_off.assign(levels + 1, 0);
  for (std::uint32_t l : cl->pair_level) ++cl->level_off[l + 1];
  for (std::uint32_t l = 0; l < levels; ++l) cl->level_off[l + 1] += cl->level_off[l];
  cl->pairs.resize(in.size());
  for (std::size_t k = 0; k < in.size(); ++k) cl->pairs[cl->level_off[cl->pair_level[k]]++] = in[k];
  for (std::uint32_t l = levels; l > 0; --l) cl->level_off[l] = cl->level_off[l - 1];
  cl->level_off[0] = 0;
  for (const ContactPair& p : in) pl[p.i] = pl[p.j] = 0;
}

/// The contact list: every neighbour-list pair (in its order) that has a pair constraint and is
/// closer than lmin + skin at `x`, grouped by levelPairs; `ref` = x. The neighbour list is
/// rebuilt only when it may miss a pair closer than `reach` (>= every lmin + skin). Parallel over
/// particles, chunks concatenated in order: the same list for any thread count.
void filterPairs(const XpbdModel& model, const ParticleSet& ps, const std::vector<double>& w,
                 double skin, double reach, ThreadPool* pool, ContactList* cl,
                 XpbdPhaseTimes* times) {
  std::vector<std::vector<ContactPair>>* parts = &cl->parts;
  std::vector<ContactPair>* out = &cl->unordered;
  NeighborSearch& ns = *model.neighbors;
  if (!ns.holdsPairsWithin(ps.position, reach)) ns.build(ps.position, pool);
  const auto& off = ns.offsets();
  const auto& nb = ns.neighbors();
  const std::size_t n = ps.size();
  const int nt = pool ? pool->threads() : 1;
  parts->resize(static_cast<std::size_t>(nt));
  parallelChunks(pool, n, kParallelMin, [&](std::size_t b, std::size_t e, int t) {
    std::vector<ContactPair>& part = (*parts)[static_cast<std::size_t>(t)];
    part.clear();
    for (std::size_t i = b; i < e; ++i) {
      for (Index k = off[i]; k < off[i + 1]; ++k) {
        const std::size_t j = static_cast<std::size_t>(nb[k]);
        double scale = 1.0;
        if (ps.organ[i] == ps.organ[j]) {
          const std::size_t o = static_cast<std::size_t>(ps.organ[i]);
          scale = o < model.self_contact_scale.size() ? model.self_contact_scale[o] : 0.0;
          if (!(scale > 0.0)) continue;
        }
        if (w[i] + w[j] == 0.0) continue;
        const double lmin = scale * (ps.radius[i] + ps.radius[j]);
        const double reach = lmin + skin;
        if ((ps.position[j] - ps.position[i]).squaredNorm() < reach * reach)
          part.push_back({static_cast<Index>(i), static_cast<Index>(j), lmin});
      }
    }
  });
  out->clear();
  for (int t = 0; t < nt; ++t) {
    const auto& part = (*parts)[static_cast<std::size_t>(t)];
    out->insert(out->end(), part.begin(), part.end());
  }
  cl->ref = ps.position;
  levelPairs(cl);
  if (times) {
    ++times->filters;
    times->contacts += static_cast<long>(cl->pairs.size());
    times->contact_levels += static_cast<long>(cl->level_off.size() - 1);
    for (std::size_t l = 0; l + 1 < cl->level_off.size(); ++l)
      times->largest_level = std::max(times->largest_level,
                                      static_cast<long>(cl->level_off[l + 1] - cl->level_off[l]));
  }
}

/// Scratch of the volume term, kept across the sub-steps of a step (no allocation per sub-step).
struct VolumeWork {
  std::vector<Vec3> q, gq;
  std::vector<Index> bound;  // the particles bound to the mesh, ascending, once each
  // The parallel form (see volumeParallel): per vertex its (triangle, corner) incidences in
  // triangle order, 3 t + corner; per bound particle its (vertex, w / 6) in vertex order.
  bool parallel = false;
  std::vector<Index> vtx_off, vtx_inc;
  std::vector<Index> bnd_off, bnd_vtx;
  std::vector<double> bnd_w6;
  std::vector<double> six;   // per triangle: a . (b x c)
  std::vector<double> term;  // per bound particle: w |grad|^2
};

/// The incidences of the parallel form (per step). `slot` (size n, -1 between calls) is scratch.
void prepareParallelVolume(const XpbdVolume& v, VolumeWork* wk, std::vector<int>* slot) {
  const SurfaceBinding& b = *v.binding;
  const std::vector<Triangle>& tris = *v.triangles;
  const std::size_t nv = b.size();
  wk->vtx_off.assign(nv + 1, 0);
  for (const Triangle& t : tris)
    for (int c = 0; c < 3; ++c) ++wk->vtx_off[static_cast<std::size_t>(t[c]) + 1];
  for (std::size_t i = 0; i < nv; ++i) wk->vtx_off[i + 1] += wk->vtx_off[i];
  wk->vtx_inc.resize(static_cast<std::size_t>(wk->vtx_off[nv]));
  {
    std::vector<Index>& fill = wk->bnd_off;  // borrowed as the fill pointers
    fill.assign(wk->vtx_off.begin(), wk->vtx_off.end() - 1);
    for (std::size_t k = 0; k < tris.size(); ++k)
      for (int c = 0; c < 3; ++c)
        wk->vtx_inc[static_cast<std::size_t>(fill[static_cast<std::size_t>(tris[k][c])]++)] =
            static_cast<Index>(3 * k + static_cast<std::size_t>(c));
  }
  const std::vector<Index>& bound = wk->bound;
  for (std::size_t k = 0; k < bound.size(); ++k) (*slot)[bound[k]] = static_cast<int>(k);
  const auto& off = b.offsets();
  const auto& parts = b.particles();
  const auto& w = b.weights();
  wk->bnd_off.assign(bound.size() + 1, 0);
  for (std::size_t e = 0; e < parts.size(); ++e)
    ++wk->bnd_off[static_cast<std::size_t>((*slot)[parts[e]]) + 1];
  for (std::size_t k = 0; k < bound.size(); ++k) wk->bnd_off[k + 1] += wk->bnd_off[k];
  wk->bnd_vtx.resize(parts.size());
  wk->bnd_w6.resize(parts.size());
  std::vector<Index> fill(wk->bnd_off.begin(), wk->bnd_off.end() - 1);
  for (std::size_t i = 0; i < nv; ++i)
    for (Index e = off[i]; e < off[i + 1]; ++e) {
      const std::size_t at =
          static_cast<std::size_t>(fill[static_cast<std::size_t>((*slot)[parts[e]])]++);
      wk->bnd_vtx[at] = static_cast<Index>(i);
      wk->bnd_w6[at] = w[e] / 6.0;
    }
  for (Index p : bound) (*slot)[p] = -1;
  wk->six.resize(tris.size());
  wk->term.resize(bound.size());
  wk->parallel = true;
}

/// V of the bound mesh at `x` and, in grad (size n, zero outside `bound`), its gradient.
double boundVolumeInto(const XpbdVolume& v, const std::vector<Vec3>& x, VolumeWork* wk,
                       std::vector<Vec3>* grad) {
  const SurfaceBinding& b = *v.binding;
  b.deform(x, *v.rest, &wk->q);
  const std::vector<Vec3>& q = wk->q;
  const Vec3 r = v.reference;
  double six_v = 0.0;
  wk->gq.assign(q.size(), Vec3::Zero());
  for (const Triangle& t : *v.triangles) {
    const Vec3 a = q[t[0]] - r, bb = q[t[1]] - r, c = q[t[2]] - r;
    six_v += a.dot(bb.cross(c));
    wk->gq[t[0]] += bb.cross(c);
    wk->gq[t[1]] += c.cross(a);
    wk->gq[t[2]] += a.cross(bb);
  }
  for (Index p : wk->bound) (*grad)[p] = Vec3::Zero();
  const auto& off = b.offsets();
  const auto& parts = b.particles();
  const auto& w = b.weights();
  for (std::size_t i = 0; i < q.size(); ++i)
    for (Index e = off[i]; e < off[i + 1]; ++e) (*grad)[parts[e]] += (w[e] / 6.0) * wk->gq[i];
  return six_v / 6.0;
}

/// One projection of a volume term in parallel, with the bits of the serial form in xpbdStep
/// (every sum in the same order: triangles ascending, per vertex its triangles ascending, per
/// particle its vertices ascending, the denominator over the bound particles ascending).
void volumeParallel(const XpbdVolume& vol, double h, const std::vector<double>& w,
                    const std::vector<std::uint8_t>& contact, ThreadPool* pool, VolumeWork* wk,
                    std::vector<Vec3>* grad_out, std::vector<Vec3>* xs) {
  const SurfaceBinding& b = *vol.binding;
  const std::vector<Triangle>& tris = *vol.triangles;
  const std::vector<Vec3>& rest = *vol.rest;
  std::vector<Vec3>& x = *xs;
  std::vector<Vec3>& grad = *grad_out;
  std::vector<Vec3>& q = wk->q;
  const std::size_t nv = b.size(), nt = tris.size(), nb = wk->bound.size();
  q.resize(nv);
  wk->gq.resize(nv);
  const int threads = pool->threads();
  pool->run([&](int t) {
    std::size_t lo, hi;
    ThreadPool::chunk(nv, threads, t, &lo, &hi);
    for (std::size_t i = lo; i < hi; ++i) q[i] = b.deformed(i, x, rest);
  });
  const Vec3 r = vol.reference;
  pool->run([&](int t) {
    std::size_t lo, hi;
    ThreadPool::chunk(nt, threads, t, &lo, &hi);
    for (std::size_t k = lo; k < hi; ++k) {
      const Triangle& tr = tris[k];
      const Vec3 a = q[tr[0]] - r, bb = q[tr[1]] - r, c = q[tr[2]] - r;
      wk->six[k] = a.dot(bb.cross(c));
    }
    ThreadPool::chunk(nv, threads, t, &lo, &hi);
    for (std::size_t i = lo; i < hi; ++i) {
      Vec3 g = Vec3::Zero();
      for (Index e = wk->vtx_off[i]; e < wk->vtx_off[i + 1]; ++e) {
        const std::size_t k = static_cast<std::size_t>(wk->vtx_inc[e]) / 3;
        const int corner = static_cast<int>(static_cast<std::size_t>(wk->vtx_inc[e]) % 3);
        const Triangle& tr = tris[k];
        const Vec3 a = q[tr[0]] - r, bb = q[tr[1]] - r, c = q[tr[2]] - r;
        if (corner == 0)
          g += bb.cross(c);
        else if (corner == 1)
          g += c.cross(a);
        else
          g += a.cross(bb);
      }
      wk->gq[i] = g;
    }
  });
  const std::vector<Index>& bound = wk->bound;
  pool->run([&](int t) {
    std::size_t lo, hi;
    ThreadPool::chunk(nb, threads, t, &lo, &hi);
    for (std::size_t k = lo; k < hi; ++k) {
      Vec3 g = Vec3::Zero();
      for (Index e = wk->bnd_off[k]; e < wk->bnd_off[k + 1]; ++e)
        g += wk->bnd_w6[e] * wk->gq[wk->bnd_vtx[e]];
      const Index p = bound[k];
      grad[p] = g;
      wk->term[k] = w[p] * g.squaredNorm();
    }
  });
  double six_v = 0.0;
  for (std::size_t k = 0; k < nt; ++k) six_v += wk->six[k];
  const double c = six_v / 6.0 - vol.target_volume;
  double denom = vol.compliance / (h * h);
  for (std::size_t k = 0; k < nb; ++k)
    if (!contact[bound[k]]) denom += wk->term[k];
  if (!(denom > 0.0)) return;
  const double dl = -c / denom;
  pool->run([&](int t) {
    std::size_t lo, hi;
    ThreadPool::chunk(nb, threads, t, &lo, &hi);
    for (std::size_t k = lo; k < hi; ++k) {
      const Index i = bound[k];
      if (!contact[i]) addScaled(x[i], w[i] * dl, grad[i]);
    }
  });
}

/// Obstacle contact of one particle: projection to distance R with Coulomb friction on the
/// tangential motion of the sub-step relative to the obstacle. @return true when in contact
/// (n, vobs: the last contact's normal and obstacle velocity).
/// Broad phase: `boxes` holds every obstacle's world bounding box inflated by the largest
/// particle radius (at the sub-step's placement), so that a particle outside a box cannot touch
/// that obstacle; the others answer distanceWithin(x, R), exact within R and cheap beyond. With a
/// broad phase, only the particle's candidates are asked (the same contacts).
bool projectObstacles(const std::vector<Obstacle>& obstacles, const std::vector<Aabb>& boxes,
                      ObstacleBroadPhase* broad_phase, std::size_t i, double h, const Vec3& prev,
                      ParticleSet& ps, Vec3* n_out, Vec3* vobs_out, double* restitution) {
  bool touched = false;
  Vec3& x = ps.position[i];
  const double R = ps.radius[i];
  for (int pass = 0; pass < 2; ++pass) {
    bool moved = false;
    for (std::size_t k = 0; k < obstacles.size(); ++k) {
      const Aabb& box = boxes[k];
      if ((x.array() < box.min.array()).any() || (x.array() > box.max.array()).any()) continue;
      if (broad_phase && !ObstacleBroadPhase::has(broad_phase->candidates(i, x, R, obstacles), k))
        continue;
      const Obstacle& ob = obstacles[k];
      Vec3 n;
      const double d = ob.distanceWithin(x, R, &n);
      if (!(d < R)) continue;
      const double depth = R - d;
      x += depth * n;
      const Vec3 vob = ob.velocityAt(x);
      const double mu = ob.friction();
      if (mu > 0.0) {
        const Vec3 rel = (x - prev) - h * vob;
        const Vec3 t = rel - rel.dot(n) * n;
        const double tl = t.norm();
        if (tl > 0.0) x -= (tl <= mu * depth ? 1.0 : mu * depth / tl) * t;
      }
      *n_out = n;
      *vobs_out = vob;
      *restitution = ob.restitution();
      touched = moved = true;
    }
    if (!moved) break;
  }
  return touched;
}

}  // namespace

void XpbdOptions::validate() const {
  if (substeps < 1)
    throw InvalidArgument("xpbd: substeps must be >= 1, got " + std::to_string(substeps));
  if (!(max_speed > 0.0)) throw InvalidArgument("xpbd: max_speed must be > 0");
  if (!(max_depenetration_speed > 0.0))
    throw InvalidArgument("xpbd: max_depenetration_speed must be > 0");
}

std::vector<std::vector<std::size_t>> colourSprings(const SpringNetwork& springs,
                                                    std::size_t particles) {
  // used[p]: bit mask of colours taken at particle p, in words of 64 colours.
  std::vector<std::vector<std::uint64_t>> used(particles);
  std::vector<std::vector<std::size_t>> colours;
  const auto& sp = springs.springs();
  for (std::size_t k = 0; k < sp.size(); ++k) {
    const Spring& s = sp[k];
    if (s.broken) continue;
    auto& a = used[s.i];
    auto& b = used[s.j];
    std::size_t c = 0;
    for (;; ++c) {
      const std::size_t w = c / 64;
      const std::uint64_t bit = std::uint64_t{1} << (c % 64);
      const bool ta = w < a.size() && (a[w] & bit);
      const bool tb = w < b.size() && (b[w] & bit);
      if (!ta && !tb) break;
    }
    const std::size_t w = c / 64;
    if (a.size() <= w) a.resize(w + 1, 0);
    if (b.size() <= w) b.resize(w + 1, 0);
    a[w] |= std::uint64_t{1} << (c % 64);
    b[w] |= std::uint64_t{1} << (c % 64);
    if (colours.size() <= c) colours.resize(c + 1);
    colours[c].push_back(k);
  }
  return colours;
}

double boundVolume(const XpbdVolume& v, const std::vector<Vec3>& positions,
                   std::vector<Vec3>* grad) {
  const SurfaceBinding& b = *v.binding;
  std::vector<Vec3> q;
  b.deform(positions, *v.rest, &q);
  const Vec3 r = v.reference;
  double six_v = 0.0;
  std::vector<Vec3> gq(grad ? q.size() : 0, Vec3::Zero());
  for (const Triangle& t : *v.triangles) {
    const Vec3 a = q[t[0]] - r, bb = q[t[1]] - r, c = q[t[2]] - r;
    six_v += a.dot(bb.cross(c));
    if (grad) {
      gq[t[0]] += bb.cross(c);
      gq[t[1]] += c.cross(a);
      gq[t[2]] += a.cross(bb);
    }
  }
  if (grad) {
    grad->assign(positions.size(), Vec3::Zero());
    const auto& off = b.offsets();
    const auto& parts = b.particles();
    const auto& w = b.weights();
    for (std::size_t i = 0; i < q.size(); ++i)
      for (Index e = off[i]; e < off[i + 1]; ++e) (*grad)[parts[e]] += (w[e] / 6.0) * gq[i];
  }
  return six_v / 6.0;
}

/// Every buffer of a step; sizes are set per step, capacities kept.
struct XpbdWorkspace::Data {
  std::vector<Vec3> x0, v0, f0;  // the state at the step's start (restored on refusal)
  std::vector<double> w;         // inverse masses
  std::vector<double> damp;      // 1 / (1 + h w c): the implicit drag of the prediction
  std::vector<Vec3> dv;          // h w m g: the prediction's velocity change (no `forces` only)
  std::vector<PackedSpring> packed;
  std::vector<double> gammas;
  std::vector<std::size_t> col_start, col_count;
  std::vector<std::int32_t> colour_of;
  std::vector<Vec3> prev, grad, vstart, cn, cv;
  std::vector<VolumeWork> vwork;
  std::vector<std::uint8_t> contact;
  std::vector<double> crest, vn_before;
  std::vector<Aabb> boxes;
  ContactList contacts;
  std::vector<int> slot;           // per particle, -1 (scratch of prepareParallelVolume)
  std::vector<std::uint8_t> mark;  // per particle (scratch of the bound lists)
};

XpbdWorkspace::XpbdWorkspace() : d_(std::make_unique<Data>()) {}
XpbdWorkspace::~XpbdWorkspace() = default;
XpbdWorkspace::XpbdWorkspace(const XpbdWorkspace& o)
    : d_(std::make_unique<Data>()), timing_(o.timing_), times_(o.times_) {}
XpbdWorkspace& XpbdWorkspace::operator=(const XpbdWorkspace& o) {
  d_ = std::make_unique<Data>();
  timing_ = o.timing_;
  times_ = o.times_;
  return *this;
}
XpbdWorkspace::XpbdWorkspace(XpbdWorkspace&&) noexcept = default;
XpbdWorkspace& XpbdWorkspace::operator=(XpbdWorkspace&&) noexcept = default;

XpbdResult xpbdStep(ParticleSet& ps, double t, double dt, const XpbdOptions& options,
                    const XpbdModel& model, const XpbdForces& forces,
                    const XpbdMoveObstacles& move_obstacles, ThreadPool* pool,
                    XpbdWorkspace* work) {
  options.validate();
  if (!(dt > 0.0) || !std::isfinite(dt))
    throw InvalidArgument("xpbd: dt must be finite and > 0, got " + std::to_string(dt));
  if (!model.gravity.allFinite()) throw InvalidArgument("xpbd: gravity must be finite");
  XpbdResult res;
  const std::size_t n = ps.size();
  const int N = options.substeps;
  const double h = dt / N;
  std::unique_ptr<XpbdWorkspace> own_work;
  if (!work) {
    own_work = std::make_unique<XpbdWorkspace>();
    work = own_work.get();
  }
  XpbdWorkspace::Data& wd = work->data();
  PhaseClock clock(work->timingPhases() ? &work->phaseTimes() : nullptr);
  if (clock.times()) ++clock.times()->steps;
  std::vector<Vec3>&x0 = wd.x0, &v0 = wd.v0, &f0 = wd.f0;
  x0 = ps.position;
  v0 = ps.velocity;
  f0 = ps.force;
  auto restore = [&] {
    ps.position = x0;
    ps.velocity = v0;
    ps.force = f0;
  };
  std::vector<double>& w = wd.w;
  w.resize(n);
  for (std::size_t i = 0; i < n; ++i) w[i] = invMass(ps, i);
  // Springs of every colour in one array: colour c is packed[col_start[c] .. + col_count[c])
  // (its intact springs with ks > 0 and a free end, in its order; the rest of its slots unused).
  std::vector<PackedSpring>& packed = wd.packed;
  std::vector<double>& gammas = wd.gammas;
  std::vector<std::size_t>& col_start = wd.col_start;
  std::vector<std::size_t>& col_count = wd.col_count;
  col_start.clear();
  col_count.clear();
  bool damped = false;
  if (model.springs) {
    const auto& sp = model.springs->springs();
    std::vector<std::vector<std::size_t>> own;
    if (!model.spring_colours) own = colourSprings(*model.springs, n);
    const auto& colours = model.spring_colours ? *model.spring_colours : own;
    const std::size_t nc = colours.size();
    col_start.assign(nc + 1, 0);
    col_count.assign(nc, 0);
    for (std::size_t c = 0; c < nc; ++c) col_start[c + 1] = col_start[c] + colours[c].size();
    const std::size_t total = col_start[nc];
    packed.resize(total);
    gammas.resize(total);
    auto pack = [&](const Spring& s, std::size_t at) {
      if (!(s.ks > 0.0) || w[s.i] + w[s.j] == 0.0) return false;
      const double alpha = 1.0 / (s.ks * h * h), gamma = s.kd / (s.ks * h);
      const double inv = 1.0 / ((1.0 + gamma) * (w[s.i] + w[s.j]) + alpha);
      packed[at] = {s.i, s.j, s.rest_length, w[s.i] * inv, w[s.j] * inv};
      gammas[at] = gamma;
      damped = damped || gamma != 0.0;
      return true;
    };
    // The colour of every spring (-1: none), and whether every colour lists its springs in
    // ascending order (colourSprings does).
    std::vector<std::int32_t>& colour_of = wd.colour_of;
    colour_of.assign(sp.size(), -1);
    bool ascending = true;
    for (std::size_t c = 0; c < nc; ++c) {
      const std::vector<std::size_t>& col = colours[c];
      for (std::size_t m = 0; m < col.size(); ++m) {
        if (m > 0 && !(col[m] > col[m - 1])) ascending = false;
        if (col[m] < sp.size()) colour_of[col[m]] = static_cast<std::int32_t>(c);
      }
    }
    if (ascending) {
      // One pass over the springs in index order, each appended to its colour (a sequential
      // read of the springs instead of a strided pass per colour).
      for (std::size_t k = 0; k < sp.size(); ++k) {
        const std::int32_t c = colour_of[k];
        if (c < 0) continue;
        const std::size_t cc = static_cast<std::size_t>(c);
        if (pack(sp[k], col_start[cc] + col_count[cc])) ++col_count[cc];
      }
    } else {
      for (std::size_t c = 0; c < nc; ++c)
        for (std::size_t k : colours[c])
          if (pack(sp[k], col_start[c] + col_count[c])) ++col_count[c];
    }
  }
  std::vector<Vec3>& prev = wd.prev;
  std::vector<Vec3>& grad = wd.grad;
  prev.resize(n);
  grad.assign(model.volumes.empty() ? 0 : n, Vec3::Zero());
  std::vector<VolumeWork>& vwork = wd.vwork;
  vwork.resize(model.volumes.size());
  const int nt = pool ? pool->threads() : 1;
  for (std::size_t k = 0; k < model.volumes.size(); ++k) {
    std::vector<Index>& bound = vwork[k].bound;
    // The bound particles ascending, once each (marked, then collected: no sort).
    std::vector<std::uint8_t>& mark = wd.mark;
    mark.assign(n, 0);
    for (Index p : model.volumes[k].binding->particles()) mark[static_cast<std::size_t>(p)] = 1;
    bound.clear();
    for (std::size_t i = 0; i < n; ++i)
      if (mark[i]) bound.push_back(static_cast<Index>(i));
    vwork[k].parallel = false;
    if (nt > 1 && model.volumes[k].triangles->size() >= kParallelMinTriangles) {
      wd.slot.resize(n, -1);
      prepareParallelVolume(model.volumes[k], &vwork[k], &wd.slot);
    }
  }
  std::vector<std::uint8_t>& contact = wd.contact;
  contact.assign(n, 0);
  std::vector<Vec3>&cn = wd.cn, &cv = wd.cv, &vstart = wd.vstart;
  cn.resize(n);
  cv.resize(n);
  vstart.resize(n);
  std::vector<double>&crest = wd.crest, &vn_before = wd.vn_before;
  crest.assign(n, 0.0);
  vn_before.assign(n, 0.0);
  double r_max = 0.0, r_min = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    r_max = std::max(r_max, ps.radius[i]);
    r_min = std::min(r_min, ps.radius[i]);
  }
  // Inflated a little more than the largest radius: a contact at distance R exactly still counts.
  const double r_box = r_max * (1.0 + 1e-9);
  std::vector<Aabb>& boxes = wd.boxes;
  const bool pairs = model.neighbors != nullptr && n > 0;
  const double max_corr = options.max_depenetration_speed * h;
  // The longest pair constraint; the contact list is complete within the neighbour list's cutoff.
  double scale_max = 1.0;
  for (double sc : model.self_contact_scale) scale_max = std::max(scale_max, sc);
  const double lmax = 2.0 * r_max * scale_max;
  const double skin =
      pairs
          ? std::max(0.0, std::min(kContactSkin * r_min, model.neighbors->options().cutoff - lmax))
          : 0.0;
  const double reach = lmax + skin;
  const double half_skin2 = 0.25 * skin * skin;
  ContactList& contacts = wd.contacts;
  contacts.pairs.clear();
  contacts.level_off.assign(1, 0);
  if (pairs) contacts.particle_level.assign(n, 0);
  std::vector<std::uint8_t> flag(static_cast<std::size_t>(nt), 0);
  auto anyFlag = [&] {
    bool any = false;
    for (std::uint8_t f : flag) any = any || f;
    return any;
  };
  const bool gravity = model.gravity.squaredNorm() > 0.0;
  const double inv_h = 1.0 / h;
  // The external force on particle i in this sub-step [N].
  auto force = [&](std::size_t i) {
    Vec3 f = forces ? ps.force[i] : Vec3::Zero();
    if (gravity) f += ps.mass[i] * model.gravity;
    return f;
  };
  std::vector<double>& damp = wd.damp;
  std::vector<Vec3>& dv = wd.dv;
  damp.resize(n);
  dv.resize(forces ? 0 : n);
  forEach(pool, n, [&](std::size_t i) {
    const double hw = h * w[i];
    const double c = model.drag ? (*model.drag)[i] : 0.0;
    damp[i] = 1.0 / (1.0 + hw * c);
    if (!forces) dv[i] = hw * force(i);
  });
  // A speed above max_speed has a squared norm above this (a prefilter before the exact test).
  const double max_speed2 = options.max_speed * options.max_speed * (1.0 - 1e-12);
  // A pair constraint (contact between organs, anti-overlap in spring organs).
  auto projectPair = [&](const ContactPair& p, Vec3* x) {
    const double wi = w[p.i], wj = w[p.j];
    const double lmin = p.lmin;
    const Vec3 d = x[p.j] - x[p.i];
    const double r2 = d.squaredNorm();
    if (!(r2 < lmin * lmin) || !(r2 > 0.0)) return;
    const double r = std::sqrt(r2);
    const Vec3 u = d / r;
    const double dl = std::min(lmin - r, max_corr) / (wi + wj);
    subScaled(x[p.i], wi * dl, u);
    addScaled(x[p.j], wj * dl, u);
  };
  try {
    clock.lap(&XpbdPhaseTimes::setup);
    if (pairs) {
      filterPairs(model, ps, w, skin, reach, pool, &contacts, clock.times());
      clock.lap(&XpbdPhaseTimes::pair_filter);
    }
    for (int s = 0; s < N; ++s) {
      const double ts = t + s * h;
      if (clock.times()) ++clock.times()->substeps;
      if (forces) {
        std::fill(ps.force.begin(), ps.force.end(), Vec3::Zero());
        res.potential_energy = forces(ps, ts);
        clock.lap(&XpbdPhaseTimes::forces);
      }
      if (gravity && s == N - 1) {
        // -sum m g . x at the start of the last sub-step (in particle order, as applyGravity).
        double e = 0.0;
        for (std::size_t i = 0; i < n; ++i) e -= ps.mass[i] * model.gravity.dot(ps.position[i]);
        res.potential_energy += e;
      }
      if (move_obstacles) move_obstacles(ts + h);
      // Prediction (gravity added, drag implicit), with the factors computed once per step.
      forEach(pool, n, [&](std::size_t i) {
        prev[i] = ps.position[i];
        vstart[i] = ps.velocity[i];
        if (ps.isFixed(i)) return;
        const Vec3 dvi = forces ? Vec3((h * w[i]) * force(i)) : dv[i];
        ps.velocity[i] = (ps.velocity[i] + dvi) * damp[i];
        addScaled(ps.position[i], h, ps.velocity[i]);
      });
      clock.lap(&XpbdPhaseTimes::prediction);
      // Springs, colour by colour.
      Vec3* x = ps.position.data();
      const Vec3* xp = prev.data();
      for (std::size_t c = 0; c < col_count.size(); ++c) {
        const PackedSpring* col = packed.data() + col_start[c];
        const double* gam = gammas.data() + col_start[c];
        const std::size_t m = col_count[c];
        if (m == 0) continue;
        if (damped)
          forEach(
              pool, m, [&](std::size_t k) { projectSpring<true>(col[k], gam[k], xp, x); },
              kParallelMinSprings);
        else
          forEach(
              pool, m, [&](std::size_t k) { projectSpring<false>(col[k], 0.0, xp, x); },
              kParallelMinSprings);
      }
      clock.lap(&XpbdPhaseTimes::springs);
      // Pairs: Gauss-Seidel in the neighbour list's order, run level by level (levelPairs: the
      // same bits), the large levels in parallel. (A Jacobi pass over the full list splits the
      // filling scenario's organ: an inserted particle's summed corrections push its neighbours
      // out of contact.)
      if (pairs) {
        std::fill(flag.begin(), flag.end(), 0);
        parallelChunks(pool, n, kParallelMin, [&](std::size_t b, std::size_t e, int th) {
          for (std::size_t i = b; i < e; ++i)
            if ((ps.position[i] - contacts.ref[i]).squaredNorm() > half_skin2) {
              flag[static_cast<std::size_t>(th)] = 1;
              break;
            }
        });
        clock.lap(&XpbdPhaseTimes::pair_check);
        if (anyFlag()) {
          filterPairs(model, ps, w, skin, reach, pool, &contacts, clock.times());
          clock.lap(&XpbdPhaseTimes::pair_filter);
        }
        const ContactPair* cp = contacts.pairs.data();
        const std::vector<std::size_t>& lo = contacts.level_off;
        const std::size_t levels = lo.size() - 1;
        if (nt < 2) {
          for (std::size_t k = 0; k < lo[levels]; ++k) projectPair(cp[k], x);
        } else {
          for (std::size_t l = 0; l < levels;) {
            if (lo[l + 1] - lo[l] >= kParallelMinPairs) {
              const ContactPair* lv = cp + lo[l];
              forEach(
                  pool, lo[l + 1] - lo[l], [&](std::size_t k) { projectPair(lv[k], x); }, 0);
              ++l;
              continue;
            }
            std::size_t e = l;  // a run of small levels, in order on this thread
            while (e < levels && lo[e + 1] - lo[e] < kParallelMinPairs) ++e;
            for (std::size_t k = lo[l]; k < lo[e]; ++k) projectPair(cp[k], x);
            l = e;
          }
        }
        clock.lap(&XpbdPhaseTimes::pair_project);
      }
      // Volume of each organ (a global constraint, serial over the bound particles).
      // Particles that touched an obstacle in the last sub-step do not take part (weight 0):
      // the obstacle would undo their share, and the volume would settle below its target.
      for (std::size_t k = 0; k < model.volumes.size(); ++k) {
        const XpbdVolume& vol = model.volumes[k];
        if (vwork[k].parallel) {
          volumeParallel(vol, h, w, contact, pool, &vwork[k], &grad, &ps.position);
          continue;
        }
        const std::vector<Index>& bound = vwork[k].bound;
        const double V = boundVolumeInto(vol, ps.position, &vwork[k], &grad);
        const double c = V - vol.target_volume;
        double denom = vol.compliance / (h * h);
        for (Index i : bound)
          if (!contact[i]) denom += w[i] * grad[i].squaredNorm();
        if (!(denom > 0.0)) continue;
        const double dl = -c / denom;
        for (Index i : bound)
          if (!contact[i]) addScaled(x[i], w[i] * dl, grad[i]);
      }
      clock.lap(&XpbdPhaseTimes::volume);
      // Obstacles, per particle; then velocities, restitution and the refusal checks.
      if (model.obstacles) {
        if (model.broad_phase) model.broad_phase->prepare(*model.obstacles, n);
        boxes.resize(model.obstacles->size());
        for (std::size_t k = 0; k < boxes.size(); ++k)
          boxes[k] = (*model.obstacles)[k].worldBounds(r_box);
      }
      std::fill(flag.begin(), flag.end(), 0);
      parallelChunks(pool, n, kParallelMin, [&](std::size_t b, std::size_t e, int th) {
        bool bad = false;
        for (std::size_t i = b; i < e; ++i) {
          if (!ps.isFixed(i)) {
            const Vec3 v_pre = vstart[i];
            contact[i] = 0;
            if (model.obstacles && projectObstacles(*model.obstacles, boxes, model.broad_phase, i,
                                                    h, prev[i], ps, &cn[i], &cv[i], &crest[i])) {
              contact[i] = 1;
              vn_before[i] = (v_pre - cv[i]).dot(cn[i]);
            }
            ps.velocity[i] = (ps.position[i] - prev[i]) * inv_h;
            if (contact[i]) {
              // A penetration present at the start (a particle pressed into a wall at rest) is
              // projected out at once but leaves at most max_depenetration_speed.
              const double vn = (ps.velocity[i] - cv[i]).dot(cn[i]);
              if (vn > options.max_depenetration_speed)
                ps.velocity[i] -= (vn - options.max_depenetration_speed) * cn[i];
            }
            if (contact[i] && crest[i] > 0.0 && vn_before[i] < -2.0 * h * w[i] * force(i).norm()) {
              // Restitution (Mueller et al. 2020, "Detailed rigid body simulation with XPBD"):
              // the normal velocity after the solve becomes -r times the one at the start of the
              // sub-step; approach speeds below what the external forces add in two sub-steps
              // are left to the solve (resting contact does not bounce).
              const Vec3 rel = ps.velocity[i] - cv[i];
              const double vn = rel.dot(cn[i]);
              const double want = -crest[i] * vn_before[i];
              if (want > vn) ps.velocity[i] += (want - vn) * cn[i];
            }
          }
          if (!bad) {
            const double v2 = ps.velocity[i].squaredNorm();  // inf for a finite |v| > 1e154
            bad =
                !ps.position[i].allFinite() || !ps.velocity[i].allFinite() ||
                ((v2 > max_speed2 || std::isinf(v2)) && ps.velocity[i].norm() > options.max_speed);
          }
        }
        if (bad) flag[static_cast<std::size_t>(th)] = 1;
      });
      // Refusal: the first particle (in index order) that is non-finite or too fast.
      if (anyFlag()) {
        for (std::size_t i = 0; i < n; ++i) {
          if (!ps.position[i].allFinite() || !ps.velocity[i].allFinite()) {
            std::ostringstream os;
            os << "non-finite state of particle " << i << " at t = " << ts + h << " s";
            restore();
            res.ok = false;
            res.message = os.str();
            return res;
          }
          const double sp = ps.velocity[i].norm();
          if (sp > options.max_speed) {
            std::ostringstream os;
            os << "particle " << i << " at " << sp << " m/s exceeds max_speed " << options.max_speed
               << " m/s at t = " << ts + h << " s";
            restore();
            res.ok = false;
            res.message = os.str();
            return res;
          }
        }
      }
      clock.lap(&XpbdPhaseTimes::obstacles);
      res.substeps = s + 1;
    }
  } catch (...) {
    restore();
    throw;
  }
  std::fill(ps.force.begin(), ps.force.end(), Vec3::Zero());
  return res;
}

}  // namespace core
}  // namespace particle_organ_model
