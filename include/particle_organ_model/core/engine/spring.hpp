/// @file spring.hpp
/// Damped springs between particles, with fracture (organs that are "not very deformable").
///
/// For a spring between particles 1 and 2 with rest length l, stiffness ks and damping kd:
///
///     d = p_2 - p_1,  r = |d|,  u = d / r,  w = v_2 - v_1
///     f_1 = +[ ks (r - l) + kd (w . u) ] u,    f_2 = -f_1,    E = ks (r - l)^2 / 2
///
/// (a stretched spring, r > l, pulls the two particles together). Fracture: a spring whose
/// elongation (r - l) / l exceeds its threshold is removed, permanently, and counted.
/// Source: Jaillet, Shariat, Vandorpe, "Volume object modeling and animation with particle-based
/// system" (springs between the reconstruction's neighbours); clean form in shared/MODEL.md.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/engine/particle_set.hpp"

namespace particle_organ_model {
namespace core {

class ThreadPool;

struct Spring {
  Index i = 0, j = 0;        ///< particle indices, i != j
  double rest_length = 0.0;  ///< l [m], > 0
  double ks = 0.0;           ///< stiffness [N/m], >= 0
  double kd = 0.0;           ///< damping [N s/m], >= 0
  /// fracture when (r - l) / l > break_elongation [-]; +inf = never breaks
  double break_elongation = std::numeric_limits<double>::infinity();
  bool broken = false;
};

/// Scratch of SpringNetwork::compute() on a thread pool, owned by the caller and kept across
/// calls: per thread the springs that touch its contiguous range of particles, in ascending
/// index (rebuilt when the network's topology, the particle count or the thread count changes),
/// and per spring its energy. A copy starts empty (it is rebuilt on first use).
class SpringForceWorkspace {
 public:
  SpringForceWorkspace() = default;
  SpringForceWorkspace(const SpringForceWorkspace&) {}
  SpringForceWorkspace& operator=(const SpringForceWorkspace&) {
    clear();
    return *this;
  }
  void clear() {
    topology_ = 0;
    particles_ = 0;
    threads_ = 0;
  }

 private:
  friend class SpringNetwork;
  std::uint64_t topology_ = 0;  // SpringNetwork::topology_ the lists were built for (0: none)
  std::size_t particles_ = 0;
  int threads_ = 0;
  std::vector<std::vector<std::uint32_t>> touching_;  // per thread: springs, ascending
  std::vector<double> energy_;                        // per spring: ks (r - l)^2 / 2
  std::vector<double> block_energy_;                  // per block of kEnergyBlock springs
  std::vector<std::vector<std::size_t>> found_;       // applyFracture: candidates per chunk
};

/// A set of springs over one ParticleSet. Forces are evaluated without changing the network
/// (so that a refused integrator step can be rolled back); fracture is applied explicitly by
/// applyFracture() after an accepted step.
class SpringNetwork {
 public:
  /// Springs per block of the energy sum (fixed, so the sum does not depend on the threads).
  static constexpr std::size_t kEnergyBlock = 2048;

  /// Add a spring. @return its index. @throw InvalidArgument for i == j, a negative index,
  /// l <= 0, ks < 0, kd < 0, a threshold <= 0 or NaN (the message names the field).
  std::size_t add(const Spring& s);
  std::size_t add(Index i, Index j, double rest_length, double ks, double kd,
                  double break_elongation = std::numeric_limits<double>::infinity());

  /// Adds the spring forces (broken springs excluded) to ps.force, each particle's in ascending
  /// spring index. @return the elastic energy [J], summed over blocks of kEnergyBlock springs
  /// (each in index order), the blocks in order.
  /// @throw InvalidArgument when a spring refers to a particle outside ps.
  double compute(ParticleSet& ps) const;
  /// The same on a thread pool, with the same bits as compute(ps) for any thread count: thread t
  /// owns a contiguous range of particles and walks, in ascending index, the springs with an
  /// endpoint there, adding their force to those endpoints only (a spring across two ranges is
  /// evaluated by both, with the same bits), so every particle receives its forces in the serial
  /// order; the energy blocks are summed in parallel. Serial (compute(ps)) without a pool, on
  /// one thread or below 4 096 springs.
  /// @param work scratch kept by the caller across calls (not shared between threads).
  double compute(ParticleSet& ps, ThreadPool* pool, SpringForceWorkspace* work) const;

  /// Breaks every intact spring whose elongation (r - l) / l exceeds its threshold.
  /// @return the indices of the springs broken by this call.
  std::vector<std::size_t> applyFracture(const ParticleSet& ps);
  /// The same with the elongations tested on a thread pool (the result and the network are
  /// identical for any thread count; `work` as in compute()).
  std::vector<std::size_t> applyFracture(const ParticleSet& ps, ThreadPool* pool,
                                         SpringForceWorkspace* work);

  /// After ParticleSet::compact(): renumber particles with the old->new map; springs touching a
  /// removed particle (-1) are dropped (not counted as broken).
  void remap(const std::vector<Index>& old_to_new);

  /// Per particle: sum of ks of intact springs (diag) and of those to non-fixed partners
  /// (offdiag), for the time step bound (see stableTimeStep()).
  void addStiffness(const ParticleSet& ps, std::vector<double>* diag,
                    std::vector<double>* offdiag) const;
  /// The same with directions (for stableTimeStepBlocks()): per particle the 3x3 block
  /// K_ii = sum ks e e^T of its intact springs (e the unit spring direction at the current
  /// positions: the Hessian at the rest length), and the sum of ||K_ij|| = ks over the springs to
  /// non-fixed partners (offdiag). Springs of zero length add to neither.
  void addBlockStiffness(const ParticleSet& ps, std::vector<Mat3>* diag,
                         std::vector<double>* offdiag) const;

  /// Elongation (r - l) / l of spring k at the current positions.
  double elongation(const ParticleSet& ps, std::size_t k) const;

  const std::vector<Spring>& springs() const { return springs_; }
  std::size_t size() const { return springs_.size(); }
  std::size_t intactCount() const { return springs_.size() - broken_; }
  /// Springs broken since construction (or resetBrokenCount()).
  std::size_t brokenCount() const { return broken_total_; }
  void resetBrokenCount() { broken_total_ = 0; }
  void clear() {
    springs_.clear();
    broken_ = 0;
    broken_total_ = 0;
    topology_ = newTopologyId();
  }

 private:
  /// A process-wide fresh id (never 0): the endpoints changed (add, remap, clear). Copies keep
  /// the id of the springs they copied, so an id names one list of endpoints.
  static std::uint64_t newTopologyId();
  /// Builds work's per-thread spring lists for n particles when they are stale.
  /// @throw InvalidArgument when a spring refers to a particle outside [0, n)
  void prepare(std::size_t n, int threads, SpringForceWorkspace* work) const;

  std::vector<Spring> springs_;
  std::uint64_t topology_ = newTopologyId();
  std::size_t broken_ = 0;        // currently broken
  std::size_t broken_total_ = 0;  // broken since reset
};

}  // namespace core
}  // namespace particle_organ_model
