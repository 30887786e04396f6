/// @file integrators.hpp
/// Time integration of a ParticleSet under a force callback, chosen by name, with step refusal.
///
/// Schemes (h = dt, a = f / m; Hairer, Lubich, Wanner, "Geometric Numerical Integration", 2006):
///  - "explicit_euler" (the paper's):   v' = v + a(p, v) h;   p' = p + v h
///    (energy of an undamped oscillator grows by (1 + w^2 h^2) per step: needs damping)
///  - "semi_implicit_euler" (symplectic): v' = v + a(p, v) h;   p' = p + v' h
///  - "velocity_verlet":  v+ = v + a(p) h/2;  p' = p + v+ h;  v' = v+ + a(p', v+) h/2
///  - "rk4": classical 4th-order Runge-Kutta on (p, v)
/// Fixed particles (kFlagFixed) are never moved and keep their velocity.
///
/// Forces are evaluated once per step (4 times for RK4): the forces at the end of a step are kept
/// and reused at the start of the next one as long as positions and velocities were not changed
/// in between (checked bitwise) and invalidateForces() was not called. A caller that changes the
/// state between steps anyway (and so invalidates every step) can set end_forces = false: the
/// evaluation at the end, which only the checks, the reported energy and the cache would use, is
/// then not made, and every step evaluates its forces once, at its start.
///
/// Refusal: after a step, if any position, velocity or force is NaN/Inf, the potential energy is
/// not finite, some speed exceeds max_speed, or the total energy grew by more than
/// max_energy_growth * (KE + |PE|) of the start state, the step is refused: positions, velocities
/// and forces are restored bitwise to what they were before it, and the result says why. Without
/// end forces the checks are those on positions, velocities and speeds.
#pragma once

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/engine/particle_set.hpp"

namespace particle_organ_model {
namespace core {

class ThreadPool;

enum class IntegratorKind { kExplicitEuler, kSemiImplicitEuler, kVelocityVerlet, kRk4 };

/// "explicit_euler", "semi_implicit_euler", "velocity_verlet", "rk4".
/// @throw InvalidArgument for any other name (the message lists the valid ones).
IntegratorKind integratorFromName(const std::string& name);
const char* integratorName(IntegratorKind kind);

/// Force callback: on entry ps.force is all zero; add every force for the current ps.position and
/// ps.velocity at time t [s]; return the potential energy [J] of the conservative forces (0 if
/// none). It may throw; the integrator then restores the state and rethrows.
using ForceFunction = std::function<double(ParticleSet& ps, double t)>;

struct IntegratorOptions {
  std::string method = "velocity_verlet";                      ///< see integratorFromName()
  double dt = 1.0e-3;                                          ///< time step [s], > 0
  double max_speed = std::numeric_limits<double>::infinity();  ///< [m/s], > 0; inf = no limit
  /// [-] refuse a step whose total energy grows by more than this times (KE + |PE|) of the start
  /// state; inf disables. External work not reported as potential energy counts as growth.
  double max_energy_growth = 1.0;
  /// Evaluate the forces at the end of every step. false: not for "velocity_verlet" (its
  /// velocity update needs them) and only with max_energy_growth = inf; the step's
  /// potential_energy and kinetic_energy are then NaN (not evaluated) and ps.force holds the
  /// last evaluation's forces (the start's for the Euler schemes).
  bool end_forces = true;
  /// @throw InvalidArgument naming the field.
  void validate() const;
};

enum class StepStatus { kOk, kNonFinite, kSpeedLimit, kEnergyBlowUp };
const char* stepStatusName(StepStatus s);

struct StepResult {
  StepStatus status = StepStatus::kOk;
  std::string message;  ///< why a step was refused (names the particle when known)
  /// [J] after the step (before it, when refused); NaN when not evaluated (end_forces false)
  double potential_energy = 0.0;
  double kinetic_energy = 0.0;  ///< [J] idem
  int force_evaluations = 0;
  bool ok() const { return status == StepStatus::kOk; }
};

class Integrator {
 public:
  /// @throw InvalidArgument from options.validate().
  explicit Integrator(const IntegratorOptions& options);

  /// Advance ps by one step dt from time t() with forces from `forces`. On refusal the state is
  /// unchanged (bitwise) and time does not advance. @throw whatever `forces` throws (state
  /// restored first).
  /// @param pool threads for the per-particle passes of the Euler schemes (the roll-back copies,
  ///        the update, the finiteness and speed checks; from 2 048 particles): the same bits
  ///        for any thread count. Null: the calling thread. Used during this call only.
  StepResult step(ParticleSet& ps, const ForceFunction& forces, ThreadPool* pool = nullptr);
  /// step(), but a refused step throws NumericalError (the state is restored first).
  StepResult stepOrThrow(ParticleSet& ps, const ForceFunction& forces);

  /// Forget the cached forces (call when the force law changed between steps, e.g. a moved
  /// obstacle; changes of positions or velocities are detected automatically).
  void invalidateForces() { cache_valid_ = false; }

  IntegratorKind kind() const { return kind_; }
  double dt() const { return options_.dt; }
  /// @throw InvalidArgument when dt is not finite or <= 0.
  void setDt(double dt);
  double time() const { return time_; }
  void setTime(double t) { time_ = t; }
  std::size_t refusedSteps() const { return refused_; }
  const IntegratorOptions& options() const { return options_; }

 private:
  double evaluate(ParticleSet& ps, const ForceFunction& forces, double t, int* count);
  void stepExplicitEuler(ParticleSet& ps);
  void stepSemiImplicitEuler(ParticleSet& ps);
  void stepRk4(ParticleSet& ps, const ForceFunction& forces, int* count);
  StepResult check(const ParticleSet& ps, double pe_before, double ke_before,
                   double pe_after) const;

  IntegratorOptions options_;
  IntegratorKind kind_;
  ThreadPool* pool_ = nullptr;  // during step() only
  double time_ = 0.0;
  std::size_t refused_ = 0;
  // Force cache: forces (in ps.force) and PE valid for exactly these positions/velocities.
  bool cache_valid_ = false;
  double cached_pe_ = 0.0;
  std::vector<Vec3> cached_p_, cached_v_, cached_f_;
  // Rollback copies and RK4 scratch.
  std::vector<Vec3> save_p_, save_v_, save_f_;
  std::vector<Vec3> k_p_[4], k_v_[4];
};

/// Time step bound from per-particle stiffness sums (Gershgorin's theorem on M^-1 K):
/// w_max^2 <= max over free particles i of (diag_i + offdiag_i) / m_i, and dt_limit = 2 / w_max,
/// the stability limit of velocity Verlet / symplectic Euler for a linear system (for one mass
/// on a spring to a fixed anchor: 2 sqrt(m / ks); for two free equal masses 2 sqrt(m / (2 ks))).
/// diag/offdiag come from SpringNetwork::addStiffness and LennardJones::addStiffness.
/// @param stiffest if not null, set to the particle attaining the bound (unchanged when none)
/// @return +inf when nothing is stiff.
double stableTimeStep(const ParticleSet& ps, const std::vector<double>& diag,
                      const std::vector<double>& offdiag, std::size_t* stiffest = nullptr);

/// The same bound with 3x3 blocks (block Gershgorin on M^-1 K, K_ij = -ks e e^T):
/// w_max^2 <= max over free i of (lambda_max(K_ii) + sum_j ||K_ij||) / m_i. Never larger than the
/// scalar bound (lambda_max(K_ii) <= trace = sum ks), and up to 1.5 times smaller in w^2 for an
/// isotropic lattice (fcc: K_ii = 4 ks I against 12 ks). Exact for a particle held by springs
/// along the three axes to fixed anchors: 2 sqrt(m / (2 ks)).
/// diag/offdiag from SpringNetwork::addBlockStiffness.
double stableTimeStepBlocks(const ParticleSet& ps, const std::vector<Mat3>& diag,
                            const std::vector<double>& offdiag, std::size_t* stiffest = nullptr);

/// The product y = K u of a stiffness matrix K (3N x 3N, symmetric positive semi-definite) with a
/// displacement u, both one Vec3 per particle; y is sized and zeroed by the caller.
using StiffnessProduct = std::function<void(const std::vector<Vec3>& u, std::vector<Vec3>* y)>;

/// The largest eigenvalue w_max^2 [1/s^2] of M^-1 K over the free particles, estimated by
/// `iterations` steps of power iteration on the symmetric M^-1/2 K M^-1/2 (Golub & Van Loan,
/// Matrix Computations, sec. 8.2.1) from a fixed pseudo-random start (so the same for every run);
/// the Rayleigh quotient of the last iterate, which converges to w_max^2 from below. Unlike the
/// Gershgorin bounds above it counts couplings of any shape (a rank-one volume term, attachments),
/// and it is not an upper bound: use it with a safety factor. Fixed particles and particles of
/// zero mass do not move. @return 0 when nothing is stiff.
double largestModeSquared(const ParticleSet& ps, const StiffnessProduct& stiffness,
                          int iterations = 60);

/// @throw InvalidArgument "dt = ... exceeds the stability limit ... (what)" when
/// dt >= safety * dt_limit (safety in (0, 1]).
void checkTimeStep(double dt, double dt_limit, const std::string& what, double safety = 1.0);

}  // namespace core
}  // namespace particle_organ_model
