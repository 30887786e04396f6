/// @file lj_fast.hpp
/// A specialised, fast path for the classic 12-6 Lennard-Jones fluid in a periodic box with
/// velocity Verlet (NVE): the system of LAMMPS' bench/in.lj, used by `organ_tool bench lj` and as
/// a performance reference for the general engine (lennard_jones.hpp + neighbor_search.hpp +
/// integrators.hpp compute the same physics, slower and for any m, n, radii and zones).
///
/// Physics: E = 4 eps [(sigma/r)^12 - (sigma/r)^6] for r < r_c, plain truncation (LAMMPS
/// pair lj/cut; no shift), i.e. the generalized LJ of lennard_jones.hpp with m = 12, n = 6,
/// e = eps, r0 = 2^(1/6) sigma. F/r = 48 eps (sigma/r)^6 [(sigma/r)^6 - 1/2] / r^2.
///
/// Method (what makes it fast):
///  - structure of arrays, float64; atoms re-sorted by cell at each list rebuild (cache locality);
///  - periodic images as ghost atoms (copies within r_c + skin of the box faces, LAMMPS-style), so
///    the force loop has no minimum-image arithmetic;
///  - full Verlet lists (each pair stored for both atoms): a row is reduced by one thread with no
///    scattered writes, so forces do not depend on the thread count at all (bitwise);
///  - rows padded to a multiple of 8 with a far-away dummy atom and evaluated 8 lanes at a time,
///    branch-free (mask at r_c), using squared distances only (no sqrt, no pow); compiled for
///    AVX-512 / AVX2 / baseline and chosen at run time (target_clones);
///  - lists rebuilt only when some atom moved more than skin / 2 since the last build.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "particle_organ_model/core/common/parallel.hpp"
#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

struct FastLjOptions {
  double epsilon = 1.0;            ///< well depth [energy], > 0
  double sigma = 1.0;              ///< [length], > 0
  double cutoff = 2.5;             ///< r_c [length], > 0 (absolute, e.g. 2.5 sigma)
  double skin = 0.3;               ///< Verlet skin [length], >= 0
  double mass = 1.0;               ///< mass of every atom, > 0
  double dt = 0.005;               ///< time step, > 0
  Vec3 box = Vec3::Constant(1.0);  ///< periodic box [0, box) edge lengths, each >= 2 (r_c + skin)
  int threads = 1;                 ///< >= 1
  /// Use the portable kernels (compiler-vectorised, any x86-64/other CPU) even where the AVX-512
  /// ones are available (tests compare the two).
  bool portable_kernels = false;
  /// @throw InvalidArgument naming the field.
  void validate() const;
};

class FastLjSystem {
 public:
  /// @param positions,velocities one per atom (same size >= 2, finite).
  /// @throw InvalidArgument for bad options or input.
  FastLjSystem(const FastLjOptions& options, const std::vector<Vec3>& positions,
               const std::vector<Vec3>& velocities);
  ~FastLjSystem();

  /// Advance `steps` velocity Verlet steps. The potential energy is evaluated on the last one.
  /// @throw NumericalError when the state became non-finite (the run is not usable).
  void run(int steps);

  std::size_t size() const { return n_; }
  double potentialEnergy() const { return pe_; }  ///< at the current positions
  double kineticEnergy() const;
  /// 2 KE / (3N - 3) (k_B = 1): momentum-free degrees of freedom, as LAMMPS' `temp`.
  double temperature() const;
  Vec3 totalMomentum() const;
  /// Current state, in the order of the constructor's input (positions wrapped into the box at
  /// the last rebuild, then moved).
  std::vector<Vec3> positions() const;
  std::vector<Vec3> velocities() const;
  std::vector<Vec3> forces() const;
  std::size_t rebuilds() const { return rebuilds_; }
  /// CPU time [s] of the calling thread in the force loop and in the list builds of run() (with
  /// one thread: the whole cost of each), and the neighbour-list entries the force loop has
  /// evaluated (each pair twice: full lists), summed over the steps of run().
  double forceCpuSeconds() const { return force_cpu_; }
  double rebuildCpuSeconds() const { return rebuild_cpu_; }
  double forceEntries() const { return force_entries_; }
  std::size_t steps() const { return steps_; }
  /// Mean full-list neighbours per atom (within r_c + skin, without padding) at the last build.
  double neighborsPerAtom() const;
  /// Which compiled kernel runs on this CPU ("avx512", "avx2" or "baseline").
  static const char* kernelName();
  /// The kernels this instance runs ("avx512" or "portable").
  const char* kernels() const;

 private:
  void rebuild();
  void updateGhosts(std::size_t begin, std::size_t end);
  double computeForces(bool energy);
  bool needsRebuild();

  FastLjOptions o_;
  std::size_t n_ = 0;
  std::unique_ptr<ThreadPool> pool_;
  // Owned atoms (sorted by cell at each rebuild); id_[i] = input index.
  std::vector<double> x_, y_, z_, vx_, vy_, vz_, fx_, fy_, fz_, x0_, y0_, z0_;
  std::vector<std::int32_t> id_;
  // Extended atoms (owned + ghost images, sorted by cell) + 1 dummy far away.
  std::vector<double> ex_, ey_, ez_, exyz_, sx_, sy_, sz_;
  std::vector<std::int32_t> src_;
  // Full lists: thread t owns rows of its chunk in lists_[t]; row i starts at offsets_[i] there
  // and ends at offsets_[i + 1] (or row_end_[t] for the chunk's last row).
  std::vector<std::int32_t> offsets_, row_end_;
  std::vector<std::vector<std::int32_t>> lists_;
  struct Scratch {  // rebuild buffers kept between builds
    std::vector<std::int32_t> cell, start, order, fill, ids, esrc, ecell, estart, self;
    std::vector<std::int8_t> eshift;
    std::vector<double> tmp;
  } scratch_;
  std::size_t raw_pairs_ = 0;
  std::vector<double> atom_energy_;
  std::vector<double> thread_disp_;
  double pe_ = 0.0;
  std::size_t rebuilds_ = 0, steps_ = 0;
  double force_cpu_ = 0.0, rebuild_cpu_ = 0.0, force_entries_ = 0.0;
};

}  // namespace core
}  // namespace particle_organ_model
