/// @file lennard_jones.hpp
/// Generalized Lennard-Jones interaction between particles (the paper's cohesion / volume force).
///
/// For particles i, j at distance r with exponents m > n > 0, depth e > 0 and equilibrium
/// distance r0 (default r0 = R_i + R_j, spheres just touching), with x = r / r0:
///
///     E(r)  = e g(x),          g(x) = [ n x^-m - m x^-n ] / (m - n),   E(r0) = -e (the minimum)
///     F(r)  = -dE/dr = e h(x) / r0,   h(x) = m n / (m - n) [ x^-(m+1) - x^-(n+1) ]
///     f_i   = F(r) (p_i - p_j) / r,   f_j = -f_i  (Newton's third law, applied exactly)
///
/// Source: Jaillet, Shariat, Vandorpe, "Volume object modeling and animation with particle-based
/// system" (LIGIM Lyon), eq. of the generalized LJ; clean form in shared/MODEL.md. m = 12, n = 6
/// is the classic LJ: E = e [(r0/r)^12 - 2 (r0/r)^6] = 4 e [(s/r)^12 - (s/r)^6], s = r0 / 2^(1/6).
///
/// Cutoff at r_c = cutoff_factor * r0 (Allen & Tildesley 2017, sec. 2.8 and 5.2.3):
///  - truncate:     E = E(r), F = F(r) for r < r_c, 0 beyond (LAMMPS pair lj/cut, no shift);
///  - shift_energy: E = E(r) - E(r_c), F = F(r) (LAMMPS pair_modify shift yes);
///  - shift_force:  E = E(r) - E(r_c) + (r - r_c) F(r_c), F = F(r) - F(r_c) (continuous force and
///    energy at r_c; LAMMPS lj/sf-like). The default: MODEL.md asks for a force continuous at r_c.
#pragma once

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/parallel.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/engine/neighbor_search.hpp"
#include "particle_organ_model/core/engine/particle_set.hpp"

namespace particle_organ_model {
namespace core {

enum class LjCutoffMode { kTruncate, kShiftEnergy, kShiftForce };

/// "truncate", "shift_energy", "shift_force". @throw InvalidArgument for any other name.
LjCutoffMode ljCutoffModeFromName(const std::string& name);
const char* ljCutoffModeName(LjCutoffMode mode);

/// Parameters of one (zone, zone) pair.
struct LjPairParams {
  double m = 12.0;             ///< repulsive exponent [-], > n
  double n = 6.0;              ///< attractive exponent [-], > 0
  double epsilon = 1.0;        ///< well depth e [J], > 0
  double r0 = 0.0;             ///< equilibrium distance [m]; 0 = r0_scale * (R_i + R_j)
  double r0_scale = 1.0;       ///< [-] factor on R_i + R_j when r0 == 0, > 0
  double cutoff_factor = 2.0;  ///< [-] r_c = cutoff_factor * r0, > 1
  /// @throw InvalidArgument naming `where`.field when out of range or not finite.
  void validate(const std::string& where = "lj") const;
};

/// Parameters for the pair of zones (zone_a, zone_b), symmetric.
struct LjZonePair {
  std::int32_t zone_a = 0;
  std::int32_t zone_b = 0;
  LjPairParams params;
};

/// One pair law with its cutoff constants precomputed (stateless evaluation).
class LjPairKernel {
 public:
  LjPairKernel() : LjPairKernel(LjPairParams(), LjCutoffMode::kShiftForce) {}
  LjPairKernel(const LjPairParams& params, LjCutoffMode mode);

  /// Equilibrium distance for radii ri, rj [m].
  double r0(double ri, double rj) const {
    return params_.r0 > 0.0 ? params_.r0 : params_.r0_scale * (ri + rj);
  }
  /// Energy [J] and F(r)/r [N/m] (so that f_i = f_over_r (p_i - p_j)) at distance r for
  /// equilibrium distance r0, with the cutoff applied. Both 0 for r >= r_c.
  void evaluate(double r, double r0, double* energy, double* f_over_r) const {
    evaluateSquared(r * r, r0, energy, f_over_r);
  }
  /// The same from the squared distance r2 [m^2] (the force loops' form).
  inline void evaluateSquared(double r2, double r0, double* energy, double* f_over_r) const;
  double energy(double r, double r0) const;
  /// -dE/dr [N] with the cutoff applied.
  double force(double r, double r0) const;
  /// d^2E/dr^2 of the uncut law [N/m] (stiffness, for time step bounds).
  double stiffness(double r, double r0) const;
  const LjPairParams& params() const { return params_; }
  LjCutoffMode mode() const { return mode_; }

 private:
  friend class LennardJones;  // reads the precomputed constants for its vector loop
  double powNeg(double s, double e, bool integer) const;  // s^e with s = r0 / r
  static double ipow(double s, int e) {
    double r = 1.0;
    for (; e > 0; e >>= 1, s *= s) {
      if (e & 1) r *= s;
    }
    return r;
  }
  LjPairParams params_;
  LjCutoffMode mode_;
  bool m_int_ = true, n_int_ = true;
  int mi_ = 12, ni_ = 6;
  double inv_mn_ = 1.0 / 6.0;  // 1 / (m - n)
  double mn_mn_ = 12.0;        // m n / (m - n)
  double g_c_ = 0.0;           // g(cutoff_factor)
  double h_c_ = 0.0;           // h(cutoff_factor)
};

struct LennardJonesOptions {
  LjPairParams defaults;               ///< for every zone pair not listed
  std::vector<LjZonePair> zone_pairs;  ///< per-pair-of-zones overrides
  LjCutoffMode cutoff_mode = LjCutoffMode::kShiftForce;
  /// Optional pair filter: interact only when filter(ps, i, j) is true (e.g. same organ only).
  std::function<bool(const ParticleSet&, Index, Index)> filter;
  /// false: compute() and computeSymmetric() evaluate 8 pairs at a time (AVX-512) when the CPU
  /// has it, every law has integer exponents and no filter is set, with the same bits as the
  /// per-pair loop; true: always the per-pair loop (the reference the vector loop is tested
  /// against).
  bool scalar_kernel = false;
  /// @throw InvalidArgument naming the bad entry.
  void validate() const;
};

/// One law's constants as the vector pair loop reads them (internal to LennardJones).
struct LjLawConstants {
  double r0fix, r0scale, cf, cf2, eps, inv_mn, mn_mn, m, n, g_c, h_c;
  double rc2_list, rc2_law;  // with r0fix > 0: (cf r0)^2 and cf^2 r0 r0, the two cutoff tests
  double e_n, e_m, e_mn, e_gc, e_hc;  // eps n / (m - n), eps m / (m - n), eps m n / (m - n),
                                      // eps g(cf), eps h(cf)
  int mi, ni;
};

/// The generalized LJ force over a NeighborSearch half list.
class LennardJones {
 public:
  /// @throw InvalidArgument from options.validate().
  explicit LennardJones(const LennardJonesOptions& options);

  /// Law for a pair of zones (negative zones are rejected by compute()).
  const LjPairKernel& kernel(std::int32_t zone_a, std::int32_t zone_b) const {
    if (zone_a < zones_ && zone_b < zones_ && zone_a >= 0 && zone_b >= 0) {
      return table_[static_cast<std::size_t>(zone_a) * zones_ + zone_b];
    }
    return default_kernel_;
  }
  /// The largest cutoff distance [m] of any pair of particles of `ps` (build the NeighborSearch
  /// with at least this cutoff).
  double maxCutoff(const ParticleSet& ps) const;

  /// Adds the LJ forces of every listed pair to ps.force. @return the potential energy [J].
  /// The list must be valid for ps.position (NeighborSearch::update called) and built with a
  /// cutoff >= maxCutoff(ps). Each particle receives its pair forces in the serial loop's order
  /// (-f_ij from the earlier rows that list it, then its own row's sum) and the energy is summed
  /// per row, the rows in order: with a pool of T threads, thread t owns a contiguous range of
  /// particles and evaluates the pairs that touch it (a pair across two ranges twice), so the
  /// result is bitwise the same for any thread count.
  /// @throw InvalidArgument when the list does not match ps or a zone is negative.
  double compute(ParticleSet& ps, const NeighborSearch& ns, ThreadPool* pool = nullptr) const;
  /// The same forces and energy as compute() over the full list `full` of ns (updated by the
  /// caller): each particle sums only its own interactions, in ascending neighbour order, and the
  /// energy is summed per particle in index order, so the result is bitwise the same for any
  /// thread count (each pair is evaluated twice).
  /// @throw InvalidArgument when the lists do not match ps or a zone is negative.
  double computeSymmetric(ParticleSet& ps, const NeighborSearch& ns, const SymmetricNeighbors& full,
                          ThreadPool* pool = nullptr) const;
  /// O(N^2) reference over all pairs (minimum image when periodic box given). For tests.
  double computeBruteForce(ParticleSet& ps, bool periodic = false, const Aabb& box = Aabb()) const;

  /// Adds, per particle, the sum of the stiffnesses [N/m] of its interactions within the cutoff
  /// to diag, and of those with non-fixed partners to offdiag (see stableTimeStep()).
  void addStiffness(const ParticleSet& ps, const NeighborSearch& ns, std::vector<double>* diag,
                    std::vector<double>* offdiag) const;

  const LennardJonesOptions& options() const { return options_; }
  /// True when compute() and computeSymmetric() take the vector loop (see
  /// LennardJonesOptions::scalar_kernel).
  bool vectorKernel() const { return vector_; }

 private:
  double computeScalar(ParticleSet& ps, const NeighborSearch& ns, ThreadPool* pool) const;
  double computeSymmetricScalar(ParticleSet& ps, const NeighborSearch& ns,
                                const SymmetricNeighbors& full, ThreadPool* pool) const;
  void packParticles(const ParticleSet& ps, ThreadPool* pool) const;
  LennardJonesOptions options_;
  int zones_ = 0;                    // table covers zones [0, zones_)
  std::vector<LjPairKernel> table_;  // zones_ x zones_
  LjPairKernel default_kernel_;
  mutable std::vector<double> particle_energy_;  // per particle (compute: per row)
  bool vector_ = false;                          // the vector loop applies
  bool uniform_ = true;                          // every pair has the same law
  bool table_uniform_ = false;                   // the table's entries are one law
  std::vector<LjLawConstants> laws_;             // the table's laws, then the default one
  mutable std::vector<double> packed_;           // (x, y, z, radius) per particle (vector loop)
};

inline void LjPairKernel::evaluateSquared(double r2, double r0, double* energy,
                                          double* f_over_r) const {
  const double cf = params_.cutoff_factor;
  if (!(r2 < cf * cf * r0 * r0)) {
    *energy = 0.0;
    *f_over_r = 0.0;
    return;
  }
  const double inv_r0 = 1.0 / r0;  // independent of r: overlaps with the sqrt
  const double r = std::sqrt(r2);
  const double rinv = 1.0 / r;
  const double s = r0 * rinv;  // 1 / x, x = r / r0
  const double sm = m_int_ ? ipow(s, mi_) : std::pow(s, params_.m);
  const double sn = n_int_ ? ipow(s, ni_) : std::pow(s, params_.n);
  double g = (params_.n * sm - params_.m * sn) * inv_mn_;
  double h = mn_mn_ * (sm - sn) * s;  // h(x) = mn/(m-n) (x^-(m+1) - x^-(n+1))
  switch (mode_) {
    case LjCutoffMode::kTruncate:
      break;
    case LjCutoffMode::kShiftEnergy:
      g -= g_c_;
      break;
    case LjCutoffMode::kShiftForce:
      g += -g_c_ + (r * inv_r0 - cf) * h_c_;
      h -= h_c_;
      break;
  }
  *energy = params_.epsilon * g;
  *f_over_r = (params_.epsilon * inv_r0) * (h * rinv);
}

}  // namespace core
}  // namespace particle_organ_model
