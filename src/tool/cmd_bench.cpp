// organ_tool bench: benchmarks of the engine.
//   bench lj --box B --steps S --threads T [--seed N] [--engine fast|general]
// The system of LAMMPS' bench/in.lj: fcc lattice at reduced density 0.8442 (4 B^3 atoms), LJ 12-6
// eps = sigma = 1, cutoff 2.5, skin 0.3, T0 = 1.44, dt = 0.005, velocity Verlet NVE, periodic,
// plain truncation. Prints LAMMPS-like thermo lines for the first and last step and, as its last
// line, "throughput: <atom-steps/s>".
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <memory>
#include <string>

#include "commands.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/parallel.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/engine/integrators.hpp"
#include "particle_organ_model/core/engine/lennard_jones.hpp"
#include "particle_organ_model/core/engine/neighbor_search.hpp"
#include "particle_organ_model/core/engine/particle_ops.hpp"
#include "particle_organ_model/lj_bench/lattice.hpp"
#include "particle_organ_model/lj_bench/lj_fast.hpp"
#include "tool_args.hpp"

namespace particle_organ_model {
namespace tool {

namespace {

const char* kBenchUsage =
    "usage: organ_tool bench lj --box B --steps S --threads T [--seed N] [--engine fast|general]\n"
    "  The LAMMPS bench/in.lj system: fcc lattice, reduced density 0.8442, 4 B^3 atoms, LJ 12-6\n"
    "  (eps = sigma = 1, cutoff 2.5, plain truncation), skin 0.3, T0 = 1.44, dt = 0.005, velocity\n"
    "  Verlet NVE in a periodic box. Prints thermo lines (step, temperature, potential energy per\n"
    "  atom, total energy per atom) for the first and last step, then the throughput.\n"
    "  --box B       fcc cells per edge (>= 4; default 20: 32000 atoms)\n"
    "  --steps S     time steps (>= 0; default 100)\n"
    "  --threads T   threads (>= 1; default 1)\n"
    "  --seed N      seed of the initial velocities (default 87287, LAMMPS' in.lj seed)\n"
    "  --engine E    fast (default: the specialised 12-6 path) or general (ParticleSet +\n"
    "                NeighborSearch + LennardJones + velocity_verlet Integrator)\n";

struct BenchArgs {
  int box = 20;
  int steps = 100;
  int threads = 1;
  std::uint64_t seed = 87287;
  std::string engine = "fast";
};

void thermoHeader() { std::printf("%8s %12s %12s %12s\n", "Step", "Temp", "E_pair", "TotEng"); }
void thermo(long long step, double temp, double pe_atom, double etot_atom) {
  std::printf("%8lld %12.8g %12.8g %12.8g\n", step, temp, pe_atom, etot_atom);
}

using core::Vec3;

// CPU time [s] of the process (all threads) or of the calling thread: costs on a shared machine.
double cpuSeconds(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double processCpuSeconds() { return cpuSeconds(CLOCK_PROCESS_CPUTIME_ID); }
double threadCpuSeconds() { return cpuSeconds(CLOCK_THREAD_CPUTIME_ID); }

int benchLj(const BenchArgs& a) {
  const double density = 0.8442, t0 = 1.44, cutoff = 2.5, skin = 0.3, dt = 0.005;
  const double lattice = core::fccLatticeConstant(density);
  const double edge = a.box * lattice;
  if (edge < 2.0 * (cutoff + skin)) {
    throw core::InvalidArgument("--box " + std::to_string(a.box) +
                                " is too small: the box edge must be >= 2 (cutoff + skin)");
  }
  const std::vector<Vec3> pos = core::fccLattice(a.box, a.box, a.box, lattice);
  const std::size_t n = pos.size();
  const std::vector<double> masses(n, 1.0);
  const std::vector<Vec3> vel = core::thermalVelocities(masses, t0, a.seed);
  const double dn = static_cast<double>(n);
  std::printf(
      "bench lj: %zu atoms (fcc %d^3 cells, density %.4f, box %.6f), LJ 12-6 eps = sigma = 1,\n"
      "  cutoff %.1f (plain truncation), skin %.1f, T0 %.2f, dt %.3f, velocity Verlet NVE,"
      " periodic; engine %s, %d thread(s)%s%s\n",
      n, a.box, density, edge, cutoff, skin, t0, dt, a.engine.c_str(), a.threads,
      a.engine == "fast" ? ", kernel " : "",
      a.engine == "fast" ? core::FastLjSystem::kernelName() : "");
  double seconds = 0.0, cpu_seconds = 0.0, e_first = 0.0, e_last = 0.0;
  std::size_t builds = 0;
  double neighbours = 0.0;
  // Calling thread's CPU time in the pair loop and in the list builds, and the list entries the
  // pair loop evaluated (fast: full lists, each pair twice, rows padded to 8; general: half lists).
  double force_cpu = 0.0, build_cpu = 0.0, entries = 0.0;
  thermoHeader();
  if (a.engine == "fast") {
    core::FastLjOptions o;
    o.cutoff = cutoff;
    o.skin = skin;
    o.dt = dt;
    o.box = Vec3::Constant(edge);
    o.threads = a.threads;
    core::FastLjSystem sys(o, pos, vel);
    e_first = (sys.potentialEnergy() + sys.kineticEnergy()) / dn;
    thermo(0, sys.temperature(), sys.potentialEnergy() / dn, e_first);
    const auto t_start = std::chrono::steady_clock::now();
    const double c_start = processCpuSeconds();
    sys.run(a.steps);
    cpu_seconds = processCpuSeconds() - c_start;
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    e_last = (sys.potentialEnergy() + sys.kineticEnergy()) / dn;
    if (a.steps > 0) thermo(a.steps, sys.temperature(), sys.potentialEnergy() / dn, e_last);
    builds = sys.rebuilds();
    neighbours = sys.neighborsPerAtom() / 2.0;
    force_cpu = sys.forceCpuSeconds();
    build_cpu = sys.rebuildCpuSeconds();
    entries = sys.forceEntries();
  } else {
    core::ParticleSet ps;
    ps.reserve(n);
    const double r0 = std::pow(2.0, 1.0 / 6.0);  // sigma = 1
    for (std::size_t i = 0; i < n; ++i) ps.add(pos[i], 0.5 * r0, 1.0);
    ps.velocity = vel;
    core::LennardJonesOptions lo;
    lo.defaults.m = 12;
    lo.defaults.n = 6;
    lo.defaults.epsilon = 1.0;
    lo.defaults.r0 = r0;
    lo.defaults.cutoff_factor = cutoff / r0;
    lo.cutoff_mode = core::LjCutoffMode::kTruncate;
    const core::LennardJones lj(lo);
    core::NeighborSearchOptions no;
    no.cutoff = cutoff;
    no.skin = skin;
    no.periodic = true;
    no.box.extend(Vec3::Zero());
    no.box.extend(Vec3::Constant(edge));
    core::NeighborSearch ns(no);
    core::ThreadPool pool(a.threads);
    core::IntegratorOptions io;
    io.method = "velocity_verlet";
    io.dt = dt;
    core::Integrator integ(io);
    bool timed = false;
    const core::ForceFunction forces = [&](core::ParticleSet& p, double) {
      const double c0 = timed ? threadCpuSeconds() : 0.0;
      ns.update(p.position, &pool);
      const double c1 = timed ? threadCpuSeconds() : 0.0;
      const double e = lj.compute(p, ns, &pool);
      if (timed) {
        build_cpu += c1 - c0;
        force_cpu += threadCpuSeconds() - c1;
        entries += static_cast<double>(ns.pairCount());
      }
      return e;
    };
    ns.update(ps.position);
    ps.clearForces();
    const double pe0 = lj.compute(ps, ns, &pool);
    e_first = (pe0 + core::kineticEnergy(ps)) / dn;
    thermo(0, core::temperatureOf(ps.mass, ps.velocity), pe0 / dn, e_first);
    const auto t_start = std::chrono::steady_clock::now();
    const double c_start = processCpuSeconds();
    core::StepResult r;
    timed = true;
    for (int s = 0; s < a.steps; ++s) {
      r = integ.stepOrThrow(ps, forces);
    }
    cpu_seconds = processCpuSeconds() - c_start;
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    if (a.steps > 0) {
      e_last = (r.potential_energy + r.kinetic_energy) / dn;
      thermo(a.steps, core::temperatureOf(ps.mass, ps.velocity), r.potential_energy / dn, e_last);
    }
    builds = ns.buildCount();
    neighbours = static_cast<double>(ns.pairCount()) / dn;
  }
  if (a.steps > 0) {
    std::printf("energy drift: %.3e relative (total energy per atom %.8g -> %.8g)\n",
                std::fabs(e_last - e_first) / std::fabs(e_first), e_first, e_last);
  }
  std::printf("neighbour list builds: %zu, half-list neighbours per atom (r < %.1f): %.2f\n",
              builds, cutoff + skin, neighbours);
  std::printf("loop time: %.6g s for %d steps with %zu atoms\n", seconds, a.steps, n);
  std::printf("loop cpu time: %.6g s (all threads), %.6g atom-steps per cpu second\n", cpu_seconds,
              cpu_seconds > 0.0 ? dn * a.steps / cpu_seconds : 0.0);
  if (a.steps > 0) {
    const double atom_steps = dn * a.steps;
    std::printf(
        "pair loop (calling thread's cpu): %.4g ns per atom-step, %.4g ns per list entry (%.4g "
        "entries per atom-step); list builds: %.4g ns per atom-step\n",
        1e9 * force_cpu / atom_steps, entries > 0.0 ? 1e9 * force_cpu / entries : 0.0,
        entries / atom_steps, 1e9 * build_cpu / atom_steps);
  }
  const double throughput = seconds > 0.0 ? dn * a.steps / seconds : 0.0;
  std::printf("throughput: %.6g atom-steps/s\n", throughput);
  std::fflush(stdout);
  return 0;
}

}  // namespace

int runBench(const Args& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    (args.empty() ? std::cerr : std::cout) << kBenchUsage;
    return args.empty() ? 2 : 0;
  }
  if (args[0] != "lj") {
    std::cerr << "organ_tool bench: unknown benchmark '" << args[0] << "' (known: lj)\n"
              << kBenchUsage;
    return 2;
  }
  BenchArgs a;
  try {
    for (std::size_t k = 1; k < args.size(); ++k) {
      const std::string& key = args[k];
      if (key == "--help" || key == "-h") {
        std::cout << kBenchUsage;
        return 0;
      }
      if (k + 1 >= args.size()) throw core::InvalidArgument(key + " needs a value");
      const std::string& v = args[++k];
      if (key == "--box") {
        a.box = static_cast<int>(parseInteger(key, v, 4, 400));  // 4: box edge >= 2 (cutoff + skin)
      } else if (key == "--steps") {
        a.steps = static_cast<int>(parseInteger(key, v, 0, 100000000));
      } else if (key == "--threads") {
        a.threads = static_cast<int>(parseInteger(key, v, 1, 256));
      } else if (key == "--seed") {
        a.seed = static_cast<std::uint64_t>(parseInteger(key, v, 0, 9007199254740991LL));
      } else if (key == "--engine") {
        if (v != "fast" && v != "general") {
          throw core::InvalidArgument("--engine must be fast or general, got '" + v + "'");
        }
        a.engine = v;
      } else {
        throw core::InvalidArgument("unknown option '" + key + "'");
      }
    }
  } catch (const core::InvalidArgument& e) {
    std::cerr << "organ_tool bench: INVALID_ARGUMENT: " << e.what() << "\n" << kBenchUsage;
    return 2;
  }
  return benchLj(a);
}

}  // namespace tool
}  // namespace particle_organ_model
