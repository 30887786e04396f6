#include "particle_organ_model/core/engine/lennard_jones.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {

namespace {

bool isInteger(double v) { return v == std::floor(v) && std::fabs(v) < 64.0; }

[[noreturn]] void bad(const std::string& where, const char* field, double v, const char* want) {
  std::ostringstream s;
  s << where << "." << field << " must be " << want << ", got " << v;
  throw InvalidArgument(s.str());
}

}  // namespace

LjCutoffMode ljCutoffModeFromName(const std::string& name) {
  if (name == "truncate") return LjCutoffMode::kTruncate;
  if (name == "shift_energy") return LjCutoffMode::kShiftEnergy;
  if (name == "shift_force") return LjCutoffMode::kShiftForce;
  throw InvalidArgument("unknown LJ cutoff mode '" + name +
                        "' (expected truncate, shift_energy or shift_force)");
}

const char* ljCutoffModeName(LjCutoffMode mode) {
  switch (mode) {
    case LjCutoffMode::kTruncate:
      return "truncate";
    case LjCutoffMode::kShiftEnergy:
      return "shift_energy";
    case LjCutoffMode::kShiftForce:
      return "shift_force";
  }
  return "?";
}

void LjPairParams::validate(const std::string& where) const {
  if (!std::isfinite(n) || n <= 0.0) bad(where, "n", n, "finite and > 0");
  if (!std::isfinite(m) || m <= n) bad(where, "m", m, "finite and > n");
  if (!std::isfinite(epsilon) || epsilon <= 0.0) bad(where, "epsilon", epsilon, "finite and > 0");
  if (!std::isfinite(r0) || r0 < 0.0) bad(where, "r0", r0, "finite and >= 0 (0 = R_i + R_j)");
  if (!std::isfinite(r0_scale) || r0_scale <= 0.0) {
    bad(where, "r0_scale", r0_scale, "finite and > 0");
  }
  if (!std::isfinite(cutoff_factor) || cutoff_factor <= 1.0) {
    bad(where, "cutoff_factor", cutoff_factor, "finite and > 1");
  }
}

// ---------------------------------------------------------------------------------------------
LjPairKernel::LjPairKernel(const LjPairParams& params, LjCutoffMode mode)
    : params_(params), mode_(mode) {
  params_.validate();
  m_int_ = isInteger(params_.m);
  n_int_ = isInteger(params_.n);
  mi_ = m_int_ ? static_cast<int>(params_.m) : 0;
  ni_ = n_int_ ? static_cast<int>(params_.n) : 0;
  inv_mn_ = 1.0 / (params_.m - params_.n);
  mn_mn_ = params_.m * params_.n * inv_mn_;
  const double m = params_.m, n = params_.n, x = params_.cutoff_factor;
  const double sm = powNeg(1.0 / x, m, m_int_), sn = powNeg(1.0 / x, n, n_int_);
  g_c_ = (n * sm - m * sn) / (m - n);
  h_c_ = m * n / (m - n) * (sm - sn) / x;
}

double LjPairKernel::powNeg(double s, double e, bool integer) const {
  return integer ? ipow(s, static_cast<int>(e)) : std::pow(s, e);
}

double LjPairKernel::energy(double r, double r0) const {
  double en, f;
  evaluate(r, r0, &en, &f);
  return en;
}

double LjPairKernel::force(double r, double r0) const {
  double en, f;
  evaluate(r, r0, &en, &f);
  return f * r;
}

double LjPairKernel::stiffness(double r, double r0) const {
  const double m = params_.m, n = params_.n, x = r / r0;
  const double s = 1.0 / x;
  const double g2 =
      m * n / (m - n) *
      ((m + 1.0) * powNeg(s, m + 2.0, m_int_) - (n + 1.0) * powNeg(s, n + 2.0, n_int_));
  return params_.epsilon * g2 / (r0 * r0);
}

// ---------------------------------------------------------------------------------------------
void LennardJonesOptions::validate() const {
  defaults.validate("lj.defaults");
  for (std::size_t k = 0; k < zone_pairs.size(); ++k) {
    const auto& zp = zone_pairs[k];
    std::ostringstream where;
    where << "lj.zone_pairs[" << k << "]";
    if (zp.zone_a < 0 || zp.zone_b < 0 || zp.zone_a > 4096 || zp.zone_b > 4096) {
      throw InvalidArgument(where.str() + ": zones must be in [0, 4096]");
    }
    zp.params.validate(where.str());
  }
}

LennardJones::LennardJones(const LennardJonesOptions& options)
    : options_(options), default_kernel_(options.defaults, options.cutoff_mode) {
  options_.validate();
  for (const auto& zp : options_.zone_pairs)
    zones_ = std::max({zones_, zp.zone_a + 1, zp.zone_b + 1});
  table_.assign(static_cast<std::size_t>(zones_) * zones_, default_kernel_);
  for (const auto& zp : options_.zone_pairs) {
    const LjPairKernel k(zp.params, options_.cutoff_mode);
    table_[static_cast<std::size_t>(zp.zone_a) * zones_ + zp.zone_b] = k;
    table_[static_cast<std::size_t>(zp.zone_b) * zones_ + zp.zone_a] = k;
  }
}

double LennardJones::maxCutoff(const ParticleSet& ps) const {
  // Largest radius per zone (zones beyond the table share the default law).
  std::vector<double> rmax(static_cast<std::size_t>(zones_) + 1, 0.0);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const int z = (ps.zone[i] >= 0 && ps.zone[i] < zones_) ? ps.zone[i] : zones_;
    rmax[z] = std::max(rmax[z], ps.radius[i]);
  }
  double best = 0.0;
  for (int a = 0; a <= zones_; ++a) {
    for (int b = a; b <= zones_; ++b) {
      if (rmax[a] <= 0.0 || rmax[b] <= 0.0) continue;
      const LjPairKernel& k = kernel(a == zones_ ? -1 : a, b == zones_ ? -1 : b);
      best = std::max(best, k.params().cutoff_factor * k.r0(rmax[a], rmax[b]));
    }
  }
  return best;
}

double LennardJones::compute(ParticleSet& ps, const NeighborSearch& ns, ThreadPool* pool) const {
  const std::size_t n = ps.size();
  if (ns.size() != n) {
    throw InvalidArgument("LennardJones: neighbour list has " + std::to_string(ns.size()) +
                          " particles, the set has " + std::to_string(n) + " (call update())");
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (ps.zone[i] < 0) {
      throw InvalidArgument("LennardJones: particle " + std::to_string(i) + " has negative zone");
    }
  }
  const int threads = pool ? pool->threads() : 1;
  const auto& off = ns.offsets();
  const auto& nb = ns.neighbors();
  const bool filtered = static_cast<bool>(options_.filter);
  particle_energy_.resize(n);
  // Thread t owns the particles [lo, hi) and walks the rows up to hi in ascending order: its own
  // rows whole, an earlier row only for its pairs that reach into [lo, hi) (a pair across two
  // ranges is evaluated by both threads, with the same bits). Each particle therefore receives
  // the serial loop's additions in the serial order (-f_ij from the earlier rows that list it,
  // then its own row's sum), for any thread count. Row energies are summed in row order.
  auto rows = [&](int t) {
    std::size_t lo, hi;
    ThreadPool::chunk(n, threads, t, &lo, &hi);
    std::vector<Vec3>& f = ps.force;
    const Index first = static_cast<Index>(lo), last = static_cast<Index>(hi);
    for (std::size_t i = 0; i < hi; ++i) {
      const bool own_i = i >= lo;
      // Not owned and none of its (ascending) neighbours in [lo, hi): nothing to add here.
      if (!own_i && (off[i] == off[i + 1] || nb[off[i + 1] - 1] < first)) continue;
      const Vec3 pi = ps.position[i];
      const double ri = ps.radius[i];
      const std::int32_t zi = ps.zone[i];
      Vec3 fi = Vec3::Zero();
      double energy = 0.0;
      for (Index k = off[i]; k < off[i + 1]; ++k) {
        const Index j = nb[k];
        const bool own_j = j >= first && j < last;
        if (!own_i && !own_j) continue;
        const Vec3 d = -ns.displacement(pi, ps.position[j]);  // p_i - p_j
        const LjPairKernel& law = kernel(zi, ps.zone[j]);
        const double r0 = law.r0(ri, ps.radius[j]);
        const double rc = law.params().cutoff_factor * r0;
        const double r2 = d.squaredNorm();
        if (r2 >= rc * rc) continue;
        if (filtered && !options_.filter(ps, static_cast<Index>(i), j)) continue;
        double en, f_over_r;
        law.evaluateSquared(r2, r0, &en, &f_over_r);
        const Vec3 fij = f_over_r * d;
        fi += fij;
        if (own_j) f[j] -= fij;
        energy += en;
      }
      if (own_i) {
        f[i] += fi;
        particle_energy_[i] = energy;
      }
    }
  };
  if (pool && threads > 1) {
    pool->run(rows);
  } else {
    rows(0);
  }
  double total = 0.0;
  for (std::size_t i = 0; i < n; ++i) total += particle_energy_[i];
  return total;
}

double LennardJones::computeSymmetric(ParticleSet& ps, const NeighborSearch& ns,
                                      const SymmetricNeighbors& full, ThreadPool* pool) const {
  const std::size_t n = ps.size();
  if (ns.size() != n || full.size() != n) {
    throw InvalidArgument("LennardJones: neighbour lists have " + std::to_string(ns.size()) +
                          " and " + std::to_string(full.size()) + " particles, the set has " +
                          std::to_string(n) + " (call update())");
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (ps.zone[i] < 0) {
      throw InvalidArgument("LennardJones: particle " + std::to_string(i) + " has negative zone");
    }
  }
  const auto& off = full.offsets();
  const auto& nb = full.neighbors();
  const bool filtered = static_cast<bool>(options_.filter);
  particle_energy_.resize(n);
  parallelChunks(pool, n, 1024, [&](std::size_t b, std::size_t e, int) {
    for (std::size_t i = b; i < e; ++i) {
      const Vec3 pi = ps.position[i];
      const double ri = ps.radius[i];
      const std::int32_t zi = ps.zone[i];
      Vec3 fi = Vec3::Zero();
      double energy = 0.0;
      for (Index k = off[i]; k < off[i + 1]; ++k) {
        const Index j = nb[k];
        const Vec3 d = -ns.displacement(pi, ps.position[j]);  // p_i - p_j
        const LjPairKernel& law = kernel(zi, ps.zone[j]);
        const double r0 = law.r0(ri, ps.radius[j]);
        const double rc = law.params().cutoff_factor * r0;
        const double r2 = d.squaredNorm();
        if (r2 >= rc * rc) continue;
        const Index lo = std::min(static_cast<Index>(i), j),
                    hi = std::max(static_cast<Index>(i), j);
        if (filtered && !options_.filter(ps, lo, hi)) continue;
        double en, f_over_r;
        law.evaluateSquared(r2, r0, &en, &f_over_r);
        fi += f_over_r * d;
        energy += en;
      }
      ps.force[i] += fi;
      particle_energy_[i] = energy;
    }
  });
  double total = 0.0;
  for (std::size_t i = 0; i < n; ++i) total += particle_energy_[i];
  return 0.5 * total;
}

double LennardJones::computeBruteForce(ParticleSet& ps, bool periodic, const Aabb& box) const {
  const Vec3 len = periodic ? box.size() : Vec3::Zero();
  double energy = 0.0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    for (std::size_t j = i + 1; j < ps.size(); ++j) {
      Vec3 d = ps.position[i] - ps.position[j];
      if (periodic) {
        for (int k = 0; k < 3; ++k) d[k] -= len[k] * std::nearbyint(d[k] / len[k]);
      }
      if (options_.filter && !options_.filter(ps, static_cast<Index>(i), static_cast<Index>(j))) {
        continue;
      }
      const LjPairKernel& law = kernel(ps.zone[i], ps.zone[j]);
      const double r0 = law.r0(ps.radius[i], ps.radius[j]);
      double en, f_over_r;
      law.evaluate(d.norm(), r0, &en, &f_over_r);
      ps.force[i] += f_over_r * d;
      ps.force[j] -= f_over_r * d;
      energy += en;
    }
  }
  return energy;
}

void LennardJones::addStiffness(const ParticleSet& ps, const NeighborSearch& ns,
                                std::vector<double>* diag, std::vector<double>* offdiag) const {
  const std::size_t n = ps.size();
  diag->resize(n, 0.0);
  offdiag->resize(n, 0.0);
  const auto& off = ns.offsets();
  const auto& nb = ns.neighbors();
  for (std::size_t i = 0; i < std::min(n, ns.size()); ++i) {
    for (Index k = off[i]; k < off[i + 1]; ++k) {
      const Index j = nb[k];
      const LjPairKernel& law = kernel(ps.zone[i], ps.zone[j]);
      const double r0 = law.r0(ps.radius[i], ps.radius[j]);
      const double r = ns.displacement(ps.position[i], ps.position[j]).norm();
      if (r >= law.params().cutoff_factor * r0) continue;
      // Stiffness at equilibrium, or larger when compressed (the law stiffens for r < r0).
      const double kij = std::max(law.stiffness(r0, r0), r > 0.0 ? law.stiffness(r, r0) : 0.0);
      (*diag)[i] += kij;
      (*diag)[j] += kij;
      if (!ps.isFixed(j)) (*offdiag)[i] += kij;
      if (!ps.isFixed(i)) (*offdiag)[j] += kij;
    }
  }
}

}  // namespace core
}  // namespace particle_organ_model
