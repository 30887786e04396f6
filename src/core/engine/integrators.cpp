#include "particle_organ_model/core/engine/integrators.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/parallel.hpp"
#include "particle_organ_model/core/engine/particle_ops.hpp"

namespace particle_organ_model {
namespace core {

namespace {

/// The potential energy of a step without end forces.
constexpr double kNotEvaluated = std::numeric_limits<double>::quiet_NaN();

/// Below this many particles the per-particle loops run on the calling thread.
constexpr std::size_t kParallelParticles = 2048;

/// f(i) for every particle i, on the pool's fixed chunks (each i's result does not depend on
/// the chunking).
template <class F>
void forParticles(ThreadPool* pool, std::size_t n, F&& f) {
  parallelChunks(pool, n, kParallelParticles, [&](std::size_t b, std::size_t e, int) {
    for (std::size_t i = b; i < e; ++i) f(i);
  });
}

void copyInto(ThreadPool* pool, const std::vector<Vec3>& from, std::vector<Vec3>* to) {
  to->resize(from.size());
  parallelChunks(pool, from.size(), kParallelParticles, [&](std::size_t b, std::size_t e, int) {
    std::copy(from.begin() + b, from.begin() + e, to->begin() + b);
  });
}

bool sameBits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0);
}

}  // namespace

IntegratorKind integratorFromName(const std::string& name) {
  if (name == "explicit_euler") return IntegratorKind::kExplicitEuler;
  if (name == "semi_implicit_euler") return IntegratorKind::kSemiImplicitEuler;
  if (name == "velocity_verlet") return IntegratorKind::kVelocityVerlet;
  if (name == "rk4") return IntegratorKind::kRk4;
  throw InvalidArgument("unknown integrator '" + name +
                        "' (expected explicit_euler, semi_implicit_euler, velocity_verlet or rk4)");
}

const char* integratorName(IntegratorKind kind) {
  switch (kind) {
    case IntegratorKind::kExplicitEuler:
      return "explicit_euler";
    case IntegratorKind::kSemiImplicitEuler:
      return "semi_implicit_euler";
    case IntegratorKind::kVelocityVerlet:
      return "velocity_verlet";
    case IntegratorKind::kRk4:
      return "rk4";
  }
  return "?";
}

const char* stepStatusName(StepStatus s) {
  switch (s) {
    case StepStatus::kOk:
      return "ok";
    case StepStatus::kNonFinite:
      return "non_finite";
    case StepStatus::kSpeedLimit:
      return "speed_limit";
    case StepStatus::kEnergyBlowUp:
      return "energy_blow_up";
  }
  return "?";
}

void IntegratorOptions::validate() const {
  integratorFromName(method);
  if (!std::isfinite(dt) || dt <= 0.0) {
    throw InvalidArgument("integrator.dt must be finite and > 0, got " + std::to_string(dt));
  }
  if (std::isnan(max_speed) || max_speed <= 0.0) {
    throw InvalidArgument("integrator.max_speed must be > 0 (inf = no limit)");
  }
  if (std::isnan(max_energy_growth) || max_energy_growth <= 0.0) {
    throw InvalidArgument("integrator.max_energy_growth must be > 0 (inf = no check)");
  }
  if (!end_forces && integratorFromName(method) == IntegratorKind::kVelocityVerlet) {
    throw InvalidArgument("integrator: velocity_verlet needs the forces at the end of a step");
  }
  if (!end_forces && std::isfinite(max_energy_growth)) {
    throw InvalidArgument(
        "integrator: the energy check (max_energy_growth) needs the forces at the end of a step");
  }
}

Integrator::Integrator(const IntegratorOptions& options)
    : options_(options), kind_(integratorFromName(options.method)) {
  options_.validate();
}

void Integrator::setDt(double dt) {
  if (!std::isfinite(dt) || dt <= 0.0) {
    throw InvalidArgument("integrator.dt must be finite and > 0, got " + std::to_string(dt));
  }
  options_.dt = dt;
}

double Integrator::evaluate(ParticleSet& ps, const ForceFunction& forces, double t, int* count) {
  forParticles(pool_, ps.size(), [&](std::size_t i) { ps.force[i].setZero(); });
  ++*count;
  return forces(ps, t);
}

void Integrator::stepExplicitEuler(ParticleSet& ps) {
  const double h = options_.dt;
  forParticles(pool_, ps.size(), [&](std::size_t i) {
    if (ps.isFixed(i)) return;
    const Vec3 v = ps.velocity[i];
    ps.velocity[i] += (h / ps.mass[i]) * ps.force[i];
    ps.position[i] += h * v;
  });
}

void Integrator::stepSemiImplicitEuler(ParticleSet& ps) {
  const double h = options_.dt;
  forParticles(pool_, ps.size(), [&](std::size_t i) {
    if (ps.isFixed(i)) return;
    ps.velocity[i] += (h / ps.mass[i]) * ps.force[i];
    ps.position[i] += h * ps.velocity[i];
  });
}

void Integrator::stepRk4(ParticleSet& ps, const ForceFunction& forces, int* count) {
  const double h = options_.dt;
  const std::size_t n = ps.size();
  // y = (p, v); k = (dp/dt, dv/dt) = (v, f/m). save_p_/save_v_ hold y0; ps.force holds f(y0).
  for (int s = 0; s < 4; ++s) {
    k_p_[s].resize(n);
    k_v_[s].resize(n);
  }
  const double c[3] = {0.5 * h, 0.5 * h, h};
  const double tc[3] = {0.5 * h, 0.5 * h, h};
  for (int s = 0; s < 4; ++s) {
    for (std::size_t i = 0; i < n; ++i) {
      const bool fixed = ps.isFixed(i);
      k_p_[s][i] = fixed ? Vec3::Zero() : ps.velocity[i];
      k_v_[s][i] = fixed ? Vec3::Zero() : Vec3(ps.force[i] / ps.mass[i]);
    }
    if (s == 3) break;
    for (std::size_t i = 0; i < n; ++i) {
      if (ps.isFixed(i)) continue;
      ps.position[i] = save_p_[i] + c[s] * k_p_[s][i];
      ps.velocity[i] = save_v_[i] + c[s] * k_v_[s][i];
    }
    evaluate(ps, forces, time_ + tc[s], count);
  }
  const double w = h / 6.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (ps.isFixed(i)) {
      ps.position[i] = save_p_[i];
      ps.velocity[i] = save_v_[i];
      continue;
    }
    ps.position[i] =
        save_p_[i] + w * (k_p_[0][i] + 2.0 * k_p_[1][i] + 2.0 * k_p_[2][i] + k_p_[3][i]);
    ps.velocity[i] =
        save_v_[i] + w * (k_v_[0][i] + 2.0 * k_v_[1][i] + 2.0 * k_v_[2][i] + k_v_[3][i]);
  }
}

StepResult Integrator::check(const ParticleSet& ps, double pe_before, double ke_before,
                             double pe_after) const {
  StepResult r;
  r.potential_energy = pe_after;
  r.kinetic_energy = options_.end_forces ? kineticEnergy(ps) : kNotEvaluated;
  std::ostringstream msg;
  const Index bad = firstNonFinite(ps, pool_);
  if (bad >= 0) {
    const char* what = !ps.position[bad].allFinite()   ? "position"
                       : !ps.velocity[bad].allFinite() ? "velocity"
                                                       : "force";
    msg << "step refused at t = " << time_ << " s: " << what << " of particle " << bad
        << " is not finite";
    r.status = StepStatus::kNonFinite;
  } else if (options_.end_forces && !std::isfinite(pe_after)) {
    msg << "step refused at t = " << time_ << " s: potential energy is not finite";
    r.status = StepStatus::kNonFinite;
  } else if (std::isfinite(options_.max_speed)) {
    const double v = maxSpeed(ps, pool_);
    if (v > options_.max_speed) {
      msg << "step refused at t = " << time_ << " s: speed " << v << " m/s exceeds max_speed "
          << options_.max_speed << " m/s";
      r.status = StepStatus::kSpeedLimit;
    }
  }
  if (r.ok() && std::isfinite(options_.max_energy_growth)) {
    const double scale = ke_before + std::fabs(pe_before);
    const double growth = (r.kinetic_energy + pe_after) - (ke_before + pe_before);
    if (scale > 0.0 && growth > options_.max_energy_growth * scale) {
      msg << "step refused at t = " << time_ << " s: energy blow-up (grew by " << growth
          << " J from KE + |PE| = " << scale << " J)";
      r.status = StepStatus::kEnergyBlowUp;
    }
  }
  r.message = msg.str();
  return r;
}

StepResult Integrator::step(ParticleSet& ps, const ForceFunction& forces, ThreadPool* pool) {
  const std::size_t n = ps.size();
  if (ps.velocity.size() != n || ps.force.size() != n || ps.mass.size() != n ||
      ps.flags.size() != n) {
    throw InvalidArgument("Integrator: the particle arrays have different sizes");
  }
  // The pool is used during this call only (a copied Integrator never holds another's pool).
  struct PoolScope {
    ThreadPool*& slot;
    ~PoolScope() { slot = nullptr; }
  } scope{pool_};
  pool_ = pool;
  copyInto(pool_, ps.position, &save_p_);
  copyInto(pool_, ps.velocity, &save_v_);
  copyInto(pool_, ps.force, &save_f_);
  const bool use_cache = cache_valid_ && sameBits(ps.position, cached_p_) &&
                         sameBits(ps.velocity, cached_v_) && sameBits(ps.force, cached_f_);
  int count = 0;
  double pe0 = 0.0;
  double pe1 = 0.0;
  try {
    pe0 = use_cache ? cached_pe_ : evaluate(ps, forces, time_, &count);
    // Without end forces the energies are not reported and the energy check is off.
    const double ke0 = options_.end_forces ? kineticEnergy(ps) : kNotEvaluated;
    const double h = options_.dt;
    switch (kind_) {
      case IntegratorKind::kExplicitEuler:
        stepExplicitEuler(ps);
        pe1 = options_.end_forces ? evaluate(ps, forces, time_ + h, &count) : kNotEvaluated;
        break;
      case IntegratorKind::kSemiImplicitEuler:
        stepSemiImplicitEuler(ps);
        pe1 = options_.end_forces ? evaluate(ps, forces, time_ + h, &count) : kNotEvaluated;
        break;
      case IntegratorKind::kVelocityVerlet:
        for (std::size_t i = 0; i < n; ++i) {
          if (ps.isFixed(i)) continue;
          ps.velocity[i] += (0.5 * h / ps.mass[i]) * ps.force[i];
          ps.position[i] += h * ps.velocity[i];
        }
        pe1 = evaluate(ps, forces, time_ + h, &count);
        for (std::size_t i = 0; i < n; ++i) {
          if (ps.isFixed(i)) continue;
          ps.velocity[i] += (0.5 * h / ps.mass[i]) * ps.force[i];
        }
        break;
      case IntegratorKind::kRk4:
        stepRk4(ps, forces, &count);
        pe1 = options_.end_forces ? evaluate(ps, forces, time_ + h, &count) : kNotEvaluated;
        break;
    }
    StepResult r = check(ps, pe0, ke0, pe1);
    r.force_evaluations = count;
    if (!r.ok()) {
      ps.position = save_p_;
      ps.velocity = save_v_;
      ps.force = save_f_;
      cache_valid_ = use_cache;  // restored forces are the cached ones only if they were used
      ++refused_;
      r.potential_energy = pe0;
      r.kinetic_energy = ke0;
      return r;
    }
    if (options_.end_forces) {
      cached_p_ = ps.position;
      cached_v_ = ps.velocity;
      cached_f_ = ps.force;
      cached_pe_ = pe1;
    }
    cache_valid_ = options_.end_forces;
    time_ += h;
    return r;
  } catch (...) {
    ps.position = save_p_;
    ps.velocity = save_v_;
    ps.force = save_f_;
    cache_valid_ = false;
    throw;
  }
}

StepResult Integrator::stepOrThrow(ParticleSet& ps, const ForceFunction& forces) {
  StepResult r = step(ps, forces);
  if (!r.ok()) throw NumericalError(r.message);
  return r;
}

double stableTimeStep(const ParticleSet& ps, const std::vector<double>& diag,
                      const std::vector<double>& offdiag, std::size_t* stiffest) {
  double w2 = 0.0;
  for (std::size_t i = 0; i < ps.size() && i < diag.size(); ++i) {
    if (ps.isFixed(i)) continue;
    const double k = (diag[i] + (i < offdiag.size() ? offdiag[i] : 0.0)) / ps.mass[i];
    if (k > w2) {
      w2 = k;
      if (stiffest) *stiffest = i;
    }
  }
  return w2 > 0.0 ? 2.0 / std::sqrt(w2) : std::numeric_limits<double>::infinity();
}

double stableTimeStepBlocks(const ParticleSet& ps, const std::vector<Mat3>& diag,
                            const std::vector<double>& offdiag, std::size_t* stiffest) {
  double w2 = 0.0;
  for (std::size_t i = 0; i < ps.size() && i < diag.size(); ++i) {
    if (ps.isFixed(i)) continue;
    const double off = i < offdiag.size() ? offdiag[i] : 0.0;
    if (diag[i].isZero(0.0) && off == 0.0) continue;
    Eigen::SelfAdjointEigenSolver<Mat3> eig;
    eig.computeDirect(diag[i], Eigen::EigenvaluesOnly);
    const double k = (eig.eigenvalues().maxCoeff() + off) / ps.mass[i];
    if (k > w2) {
      w2 = k;
      if (stiffest) *stiffest = i;
    }
  }
  return w2 > 0.0 ? 2.0 / std::sqrt(w2) : std::numeric_limits<double>::infinity();
}

double largestModeSquared(const ParticleSet& ps, const StiffnessProduct& stiffness,
                          int iterations) {
  const std::size_t n = ps.size();
  std::vector<double> inv_sqrt_m(n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    if (!ps.isFixed(i) && ps.mass[i] > 0.0) inv_sqrt_m[i] = 1.0 / std::sqrt(ps.mass[i]);
  // A start with every component of the same size and a hashed sign, so that no mode is missed.
  std::vector<Vec3> u(n), x(n), y(n);
  std::uint64_t h = 0x9e3779b97f4a7c15ull;
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      h ^= h >> 33;
      h *= 0xff51afd7ed558ccdull;
      h ^= h >> 29;
      u[i][k] = inv_sqrt_m[i] > 0.0 ? ((h >> 17) & 1 ? 1.0 : -1.0) : 0.0;
    }
  double lambda = 0.0;
  for (int it = 0; it < iterations; ++it) {
    double uu = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      uu += u[i].squaredNorm();
      x[i] = inv_sqrt_m[i] * u[i];
      y[i].setZero();
    }
    if (!(uu > 0.0)) return 0.0;
    stiffness(x, &y);
    double uz = 0.0, zz = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 z = inv_sqrt_m[i] * y[i];
      uz += u[i].dot(z);
      zz += z.squaredNorm();
      u[i] = z;
    }
    lambda = uz / uu;
    if (!(zz > 0.0) || !std::isfinite(zz))
      return std::isfinite(lambda) ? std::max(lambda, 0.0) : 0.0;
    const double scale = 1.0 / std::sqrt(zz);
    for (auto& v : u) v *= scale;
  }
  return std::max(lambda, 0.0);
}

void checkTimeStep(double dt, double dt_limit, const std::string& what, double safety) {
  if (!(safety > 0.0 && safety <= 1.0))
    throw InvalidArgument("checkTimeStep: safety must be in (0, 1]");
  if (!(dt < safety * dt_limit)) {
    std::ostringstream s;
    s << "dt = " << dt << " s exceeds the stability limit " << safety * dt_limit << " s (" << what
      << ")";
    throw InvalidArgument(s.str());
  }
}

}  // namespace core
}  // namespace particle_organ_model
