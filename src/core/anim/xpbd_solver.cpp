// XPBD with small steps for the World (see xpbd_solver.hpp for the formulas and sources).
#include "particle_organ_model/core/anim/xpbd_solver.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "particle_organ_model/core/anim/obstacle.hpp"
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
  xi -= (s.ai * num) * u;
  xj += (s.aj * num) * u;
}

/// A candidate pair constraint: |x_j - x_i| >= lmin (w_i + w_j > 0).
struct ContactPair {
  Index i, j;
  double lmin;  // [m]
};

/// The contact list: every neighbour-list pair (in its order) that has a pair constraint and is
/// closer than lmin + skin at `x`; `ref` = x. The neighbour list is rebuilt only when it may miss
/// a pair closer than `reach` (>= every lmin + skin). Parallel over particles, chunks
/// concatenated in order: the same list for any thread count.
void filterPairs(const XpbdModel& model, const ParticleSet& ps, const std::vector<double>& w,
                 double skin, double reach, ThreadPool* pool,
                 std::vector<std::vector<ContactPair>>* parts, std::vector<ContactPair>* out,
                 std::vector<Vec3>* ref) {
  NeighborSearch& ns = *model.neighbors;
  if (!ns.holdsPairsWithin(ps.position, reach)) ns.build(ps.position);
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
  *ref = ps.position;
}

/// Scratch of the volume term, kept across the sub-steps of a step (no allocation per sub-step).
struct VolumeWork {
  std::vector<Vec3> q, gq;
  std::vector<Index> bound;  // the particles bound to the mesh, ascending, once each
};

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

/// Obstacle contact of one particle: projection to distance R with Coulomb friction on the
/// tangential motion of the sub-step relative to the obstacle. @return true when in contact
/// (n, vobs: the last contact's normal and obstacle velocity).
/// Broad phase: `boxes` holds every obstacle's world bounding box inflated by the largest
/// particle radius (at the sub-step's placement), so that a particle outside a box cannot touch
/// that obstacle; the others answer distanceWithin(x, R), exact within R and cheap beyond.
bool projectObstacles(const std::vector<Obstacle>& obstacles, const std::vector<Aabb>& boxes,
                      std::size_t i, double h, const Vec3& prev, ParticleSet& ps, Vec3* n_out,
                      Vec3* vobs_out, double* restitution) {
  bool touched = false;
  Vec3& x = ps.position[i];
  const double R = ps.radius[i];
  for (int pass = 0; pass < 2; ++pass) {
    bool moved = false;
    for (std::size_t k = 0; k < obstacles.size(); ++k) {
      const Aabb& box = boxes[k];
      if ((x.array() < box.min.array()).any() || (x.array() > box.max.array()).any()) continue;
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
  std::vector<std::size_t> col_off;
  std::vector<Vec3> prev, grad, vstart, cn, cv;
  std::vector<VolumeWork> vwork;
  std::vector<std::uint8_t> contact;
  std::vector<double> crest, vn_before;
  std::vector<Aabb> boxes;
  std::vector<ContactPair> contacts;
  std::vector<std::vector<ContactPair>> contact_parts;
  std::vector<Vec3> contact_ref;
};

XpbdWorkspace::XpbdWorkspace() : d_(std::make_unique<Data>()) {}
XpbdWorkspace::~XpbdWorkspace() = default;
XpbdWorkspace::XpbdWorkspace(const XpbdWorkspace&) : d_(std::make_unique<Data>()) {}
XpbdWorkspace& XpbdWorkspace::operator=(const XpbdWorkspace&) {
  d_ = std::make_unique<Data>();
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
  XpbdWorkspace own_work;
  XpbdWorkspace::Data& wd = (work ? work : &own_work)->data();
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
  // Springs of every colour in one array; colour c is packed[col_off[c] .. col_off[c + 1]).
  std::vector<PackedSpring>& packed = wd.packed;
  std::vector<double>& gammas = wd.gammas;
  std::vector<std::size_t>& col_off = wd.col_off;
  packed.clear();
  gammas.clear();
  col_off.assign(1, 0);
  bool damped = false;
  if (model.springs) {
    const auto& sp = model.springs->springs();
    std::vector<std::vector<std::size_t>> own;
    if (!model.spring_colours) own = colourSprings(*model.springs, n);
    for (const auto& col : model.spring_colours ? *model.spring_colours : own) {
      for (std::size_t k : col) {
        const Spring& s = sp[k];
        if (!(s.ks > 0.0) || w[s.i] + w[s.j] == 0.0) continue;
        const double alpha = 1.0 / (s.ks * h * h), gamma = s.kd / (s.ks * h);
        const double inv = 1.0 / ((1.0 + gamma) * (w[s.i] + w[s.j]) + alpha);
        packed.push_back({s.i, s.j, s.rest_length, w[s.i] * inv, w[s.j] * inv});
        gammas.push_back(gamma);
        damped = damped || gamma != 0.0;
      }
      if (packed.size() > col_off.back()) col_off.push_back(packed.size());
    }
  }
  std::vector<Vec3>& prev = wd.prev;
  std::vector<Vec3>& grad = wd.grad;
  prev.resize(n);
  grad.assign(model.volumes.empty() ? 0 : n, Vec3::Zero());
  std::vector<VolumeWork>& vwork = wd.vwork;
  vwork.resize(model.volumes.size());
  for (std::size_t k = 0; k < model.volumes.size(); ++k) {
    std::vector<Index>& bound = vwork[k].bound;
    bound = model.volumes[k].binding->particles();
    std::sort(bound.begin(), bound.end());
    bound.erase(std::unique(bound.begin(), bound.end()), bound.end());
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
  std::vector<ContactPair>& contacts = wd.contacts;
  std::vector<std::vector<ContactPair>>& contact_parts = wd.contact_parts;
  std::vector<Vec3>& contact_ref = wd.contact_ref;
  contacts.clear();
  const int nt = pool ? pool->threads() : 1;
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
  try {
    if (pairs)
      filterPairs(model, ps, w, skin, reach, pool, &contact_parts, &contacts, &contact_ref);
    for (int s = 0; s < N; ++s) {
      const double ts = t + s * h;
      if (forces) {
        std::fill(ps.force.begin(), ps.force.end(), Vec3::Zero());
        res.potential_energy = forces(ps, ts);
      }
      if (gravity && s == N - 1) {
        // -sum m g . x at the start of the last sub-step (in particle order, as applyGravity).
        double e = 0.0;
        for (std::size_t i = 0; i < n; ++i) e -= ps.mass[i] * model.gravity.dot(ps.position[i]);
        res.potential_energy += e;
      }
      if (move_obstacles) move_obstacles(ts + h);
      // Prediction (gravity added, drag implicit), with the factors computed once per step.
      if (forces)
        forEach(pool, n, [&](std::size_t i) {
          prev[i] = ps.position[i];
          vstart[i] = ps.velocity[i];
          if (ps.isFixed(i)) return;
          ps.velocity[i] = (ps.velocity[i] + (h * w[i]) * force(i)) * damp[i];
          ps.position[i] += h * ps.velocity[i];
        });
      else
        forEach(pool, n, [&](std::size_t i) {
          prev[i] = ps.position[i];
          vstart[i] = ps.velocity[i];
          if (ps.isFixed(i)) return;
          ps.velocity[i] = (ps.velocity[i] + dv[i]) * damp[i];
          ps.position[i] += h * ps.velocity[i];
        });
      // Springs, colour by colour.
      Vec3* x = ps.position.data();
      const Vec3* xp = prev.data();
      for (std::size_t c = 0; c + 1 < col_off.size(); ++c) {
        const PackedSpring* col = packed.data() + col_off[c];
        const double* gam = gammas.data() + col_off[c];
        const std::size_t m = col_off[c + 1] - col_off[c];
        if (damped)
          forEach(
              pool, m, [&](std::size_t k) { projectSpring<true>(col[k], gam[k], xp, x); },
              kParallelMinSprings);
        else
          forEach(
              pool, m, [&](std::size_t k) { projectSpring<false>(col[k], 0.0, xp, x); },
              kParallelMinSprings);
      }
      // Pairs (contact between organs, anti-overlap in spring organs), serial in the neighbour
      // list's order: Gauss-Seidel. (A Jacobi pass over the full list, parallel, splits the
      // filling scenario's organ: an inserted particle's summed corrections push its neighbours
      // out of contact.)
      if (pairs) {
        std::fill(flag.begin(), flag.end(), 0);
        parallelChunks(pool, n, kParallelMin, [&](std::size_t b, std::size_t e, int th) {
          for (std::size_t i = b; i < e; ++i)
            if ((ps.position[i] - contact_ref[i]).squaredNorm() > half_skin2) {
              flag[static_cast<std::size_t>(th)] = 1;
              break;
            }
        });
        if (anyFlag())
          filterPairs(model, ps, w, skin, reach, pool, &contact_parts, &contacts, &contact_ref);
        for (const ContactPair& p : contacts) {
          const double wi = w[p.i], wj = w[p.j];
          const double lmin = p.lmin;
          const Vec3 d = x[p.j] - x[p.i];
          const double r2 = d.squaredNorm();
          if (!(r2 < lmin * lmin) || !(r2 > 0.0)) continue;
          const double r = std::sqrt(r2);
          const Vec3 u = d / r;
          const double dl = std::min(lmin - r, max_corr) / (wi + wj);
          x[p.i] -= wi * dl * u;
          x[p.j] += wj * dl * u;
        }
      }
      // Volume of each organ (a global constraint, serial over the bound particles).
      // Particles that touched an obstacle in the last sub-step do not take part (weight 0):
      // the obstacle would undo their share, and the volume would settle below its target.
      for (std::size_t k = 0; k < model.volumes.size(); ++k) {
        const XpbdVolume& vol = model.volumes[k];
        const std::vector<Index>& bound = vwork[k].bound;
        const double V = boundVolumeInto(vol, ps.position, &vwork[k], &grad);
        const double c = V - vol.target_volume;
        double denom = vol.compliance / (h * h);
        for (Index i : bound)
          if (!contact[i]) denom += w[i] * grad[i].squaredNorm();
        if (!(denom > 0.0)) continue;
        const double dl = -c / denom;
        for (Index i : bound)
          if (!contact[i]) x[i] += w[i] * dl * grad[i];
      }
      // Obstacles, per particle; then velocities, restitution and the refusal checks.
      if (model.obstacles) {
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
            if (model.obstacles && projectObstacles(*model.obstacles, boxes, i, h, prev[i], ps,
                                                    &cn[i], &cv[i], &crest[i])) {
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
            bad = !ps.position[i].allFinite() || !ps.velocity[i].allFinite() ||
                  ((v2 > max_speed2 || std::isinf(v2)) &&
                   ps.velocity[i].norm() > options.max_speed);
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
