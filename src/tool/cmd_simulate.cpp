// organ_tool simulate SCENE.yaml [--duration S] [--threads T] [--out FILE.csv] [--scale F]
//                     [--dt S] [--surface-out PREFIX] [--quiet] [--phase-times]
// Runs a scene and writes one CSV row per organ per output step.
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/anim/xpbd_solver.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/mesh/mesh_io.hpp"
#include "tool_args.hpp"

namespace particle_organ_model {
namespace tool {
namespace {

const char* kUsage =
    "usage: organ_tool simulate SCENE.yaml [--duration S] [--threads T] [--out FILE.csv]\n"
    "                           [--scale F] [--dt S] [--surface-out PREFIX] [--quiet]\n"
    "                           [--phase-times]\n"
    "  Runs the scene (docs/anim.md) and writes one CSV row per organ per output step:\n"
    "  time, organ, particles, volume, volume_ratio, centroid_x, centroid_y, centroid_z,\n"
    "  kinetic_energy, max_displacement, broken_springs, components, respiration_amplitude,\n"
    "  respiration_phase, substeps, then <organ>.<point>_x/_y/_z for every tracked point.\n"
    "  --duration S  simulated time [s] (default: the scene's duration)\n"
    "  --threads T   worker threads for the forces (default: the scene's)\n"
    "  --out FILE    CSV file (default: the scene's output.csv, else stdout)\n"
    "  --scale F     multiply the particle count by about F (same material; benchmarks)\n"
    "  --dt S        override the integrator step [s]\n"
    "  --surface-out PREFIX  at the end, write every organ's deformed surface (the one whose\n"
    "                volume is in the CSV) to PREFIX<organ>.obj, in metres\n"
    "  --quiet       no progress bar\n"
    "  --phase-times print the wall time of each phase of the xpbd step (integrator.method\n"
    "                xpbd), in s and ns per particle-sub-step, to stderr\n"
    "  A summary (particles, steps, wall time, steps/s, real-time factor, build time, threads,\n"
    "  CPU time of the steps summed over the threads) goes to stderr.\n";

void progressBar(double fraction, double t, double rtf) {
  const int width = 40;
  const int filled = static_cast<int>(std::round(fraction * width));
  std::cerr << "\r[" << std::string(filled, '#') << std::string(width - filled, ' ') << "] "
            << std::setw(5) << std::fixed << std::setprecision(1) << 100.0 * fraction
            << "%  t = " << std::setprecision(3) << t << " s  (x" << std::setprecision(3) << rtf
            << " real time)   " << std::flush;
}

}  // namespace

int runSimulate(const Args& args) {
  std::string scene_path, out_path, surface_prefix;
  double duration = -1.0, scale = 1.0, dt = 0.0;
  int threads = 0;
  bool quiet = false;
  bool phase_times = false;
  OptionReader r(args, "simulate", kUsage);
  while (r.next()) {
    if (r.isHelp()) return r.help();
    if (r.is("--duration")) {
      duration = r.number();
      if (duration < 0) throw core::InvalidArgument("--duration must be >= 0");
    } else if (r.is("--threads")) {
      threads = static_cast<int>(r.number());
      if (threads < 1 || threads > 256)
        throw core::InvalidArgument("--threads must be in [1, 256]");
    } else if (r.is("--out")) {
      out_path = r.value();
    } else if (r.is("--scale")) {
      scale = r.number();
      if (!(scale > 0)) throw core::InvalidArgument("--scale must be > 0");
    } else if (r.is("--dt")) {
      dt = r.number();
      if (!(dt > 0)) throw core::InvalidArgument("--dt must be > 0");
    } else if (r.is("--surface-out")) {
      surface_prefix = r.value();
    } else if (r.is("--quiet")) {
      quiet = true;
    } else if (r.is("--phase-times")) {
      phase_times = true;
    } else if (r.isOption()) {
      return r.unknown();
    } else if (scene_path.empty()) {
      scene_path = r.arg();
    } else {
      std::cerr << "organ_tool simulate: one scene file only\n" << kUsage;
      return 2;
    }
  }
  if (scene_path.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  core::SceneConfig scene = core::loadScene(scene_path);
  if (scale != 1.0) core::scaleSceneResolution(&scene, scale);
  if (dt > 0) scene.integrator.dt = dt;
  if (threads > 0) scene.integrator.threads = threads;
  if (duration >= 0) scene.duration = duration;
  if (out_path.empty()) out_path = scene.output.csv;

  const auto t_build = std::chrono::steady_clock::now();
  core::World world(scene, true, [&](const std::string& organ, double f, const std::string& what) {
    if (!quiet)
      std::cerr << "\rbuilding " << organ << ": " << std::setw(3)
                << static_cast<int>(std::round(100 * f)) << "% " << what << "          "
                << std::flush;
  });
  const double build_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_build).count();
  if (!quiet) std::cerr << "\n";

  std::unique_ptr<std::ofstream> file;
  std::ostream* out = &std::cout;
  if (!out_path.empty() && out_path != "-") {
    file = std::make_unique<std::ofstream>(out_path);
    if (!*file) throw core::Error(core::ErrorCode::kFileNotFound, out_path + ": cannot write");
    out = file.get();
  }
  // Tracked point columns of every organ: its own, then the scene's bound to it.
  std::vector<std::pair<std::string, std::string>> tracked;  // organ, point
  for (const auto& o : scene.organs) {
    for (const auto& t : o.tracked_points) tracked.emplace_back(o.name, t.name);
    if (scene.tracked_points.empty()) continue;
    const auto bound = world.organMetrics(o.name).tracked_points;
    for (const auto& t : scene.tracked_points) {
      if (bound.count(t.name)) tracked.emplace_back(o.name, t.name);
    }
  }
  *out << "time,organ,particles,volume,volume_ratio,centroid_x,centroid_y,centroid_z,"
          "kinetic_energy,max_displacement,broken_springs,components,respiration_amplitude,"
          "respiration_phase,substeps";
  for (const auto& t : tracked)
    for (const char* c : {"_x", "_y", "_z"}) *out << "," << t.first << "." << t.second << c;
  *out << "\n" << std::setprecision(9);
  int max_sub = 1;
  auto writeRows = [&]() {
    for (const auto& m : world.metrics()) {
      *out << world.time() << "," << m.name << "," << m.particles << "," << m.volume << ","
           << m.volume_ratio << "," << m.centroid.x() << "," << m.centroid.y() << ","
           << m.centroid.z() << "," << m.kinetic_energy << "," << m.max_displacement << ","
           << m.broken_springs << "," << m.components << "," << world.respirationAmplitude() << ","
           << world.respirationPhase() << "," << max_sub;
      for (const auto& t : tracked) {
        if (t.first != m.name) {
          *out << ",,,";
          continue;
        }
        const auto it = m.tracked_points.find(t.second);
        const core::Vec3 p = it == m.tracked_points.end() ? core::Vec3::Zero() : it->second;
        *out << "," << p.x() << "," << p.y() << "," << p.z();
      }
      *out << "\n";
    }
  };

  writeRows();
  const double interval = scene.output.interval;
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t cpu0 = std::clock();
  double next_out = interval;
  std::size_t steps0 = world.stepCount();
  world.setTimeXpbdPhases(phase_times);
  int refused = 0;
  auto last_bar = t0;
  std::string failure;
  while (world.time() < scene.duration - 1e-12) {
    const core::StepReport r = world.step();
    max_sub = std::max(max_sub, r.substeps);
    if (!r.ok) {
      ++refused;
      failure = r.message;
      break;
    }
    if (world.time() >= next_out - 1e-12) {
      writeRows();
      max_sub = 1;
      while (next_out <= world.time() + 1e-12) next_out += interval;
    }
    const auto now = std::chrono::steady_clock::now();
    if (!quiet && std::chrono::duration<double>(now - last_bar).count() > 0.25) {
      const double wall = std::chrono::duration<double>(now - t0).count();
      progressBar(scene.duration > 0 ? world.time() / scene.duration : 1.0, world.time(),
                  wall > 0 ? world.time() / wall : 0.0);
      last_bar = now;
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
  const std::size_t steps = world.stepCount() - steps0;
  if (!quiet) {
    progressBar(scene.duration > 0 ? world.time() / scene.duration : 1.0, world.time(),
                wall > 0 ? world.time() / wall : 0.0);
    std::cerr << "\n";
  }
  std::cerr << std::setprecision(4) << "simulate: " << world.particles().size() << " particles, "
            << steps << " steps in " << wall << " s (" << (wall > 0 ? steps / wall : 0.0)
            << " steps/s, real-time factor " << (wall > 0 ? world.time() / wall : 0.0)
            << "), build " << build_s << " s, threads " << scene.integrator.threads << ", cpu "
            << cpu << " s\n";
  if (phase_times) {
    const core::XpbdPhaseTimes& pt = world.xpbdPhaseTimes();
    const double ps = static_cast<double>(world.particles().size()) * pt.substeps;
    auto row = [&](const char* name, double sec) {
      std::cerr << "  " << std::left << std::setw(14) << name << std::right << std::setw(10)
                << std::fixed << std::setprecision(4) << sec << " s " << std::setw(9)
                << std::setprecision(1) << (ps > 0 ? 1e9 * sec / ps : 0.0) << " ns " << std::setw(6)
                << (pt.total() > 0 ? 100.0 * sec / pt.total() : 0.0) << " %\n";
    };
    std::cerr << "xpbd phases (wall, " << pt.steps << " steps, " << pt.substeps
              << " sub-steps; ns per particle-sub-step):\n";
    row("setup", pt.setup);
    row("forces", pt.forces);
    row("prediction", pt.prediction);
    row("springs", pt.springs);
    row("pair_check", pt.pair_check);
    row("pair_filter", pt.pair_filter);
    row("pair_project", pt.pair_project);
    row("volume", pt.volume);
    row("obstacles", pt.obstacles);
    row("xpbd total", pt.total());
    row("outside xpbd", wall - pt.total());
    std::cerr << std::defaultfloat << std::setprecision(4) << "  contact list: " << pt.filters
              << " filterings, " << (pt.filters ? pt.contacts / pt.filters : 0) << " pairs and "
              << (pt.filters ? pt.contact_levels / pt.filters : 0)
              << " levels per filtering, largest level " << pt.largest_level << " pairs\n";
  }
  if (!surface_prefix.empty())
    for (const core::NamedMesh& s : world.surfaces())
      core::writeMeshFile(surface_prefix + s.name + ".obj", s.mesh, core::MeshFileFormat::kObj,
                          core::LengthUnit::kMetre);
  if (refused) {
    std::cerr << "simulate: " << core::errorCodeName(core::ErrorCode::kNumericalError) << ": "
              << failure << "\n";
    return 1;
  }
  return 0;
}

}  // namespace tool
}  // namespace particle_organ_model
