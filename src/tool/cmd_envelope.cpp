// organ_tool envelope SCENE.yaml --target NAME [--cycles N | --window S] [--interval S]
//                     [--voxel L] [--warmup S] [--out ITV.stl] [--json]
// The motion envelope of a planning target (core/planning/envelope.hpp).
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>

#include "commands.hpp"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/json_writer.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/mesh/mesh_io.hpp"
#include "particle_organ_model/core/planning/envelope.hpp"
#include "particle_organ_model/core/planning/target.hpp"
#include "tool_args.hpp"

namespace particle_organ_model {
namespace tool {
namespace {

const char* kUsage =
    "usage: organ_tool envelope SCENE.yaml --target NAME [--cycles N | --window S]\n"
    "                           [--interval S] [--voxel L] [--warmup S] [--out ITV.stl] [--json]\n"
    "  Samples a planning target of the scene (its `targets` key) over breathing cycles and\n"
    "  prints its motion envelope (docs/planning.md): the ITV (union of the target's volumes,\n"
    "  voxelised and polygonised at the voxel size), the excursion per axis, the mid-ventilation\n"
    "  (time-weighted mean) position and its phase, per-axis position histograms and the\n"
    "  centroid in 10 phase bins (0 % = end-exhale). Positions are printed in mm.\n"
    "  --target NAME  the target\n"
    "  --cycles N     breathing cycles (default 1; needs a lujan/sinusoid respiration or a\n"
    "                 looping keyframed obstacle)\n"
    "  --window S     sample S seconds instead of cycles\n"
    "  --interval S   between samples [s] (default 0.05)\n"
    "  --voxel L      ITV voxel edge, metres or with a unit: 2mm, 0.2cm (default 1mm)\n"
    "  --warmup S     simulate S seconds before sampling (default 0: from rest)\n"
    "  --out FILE     write the ITV mesh, format from the extension (.stl .obj .ply .off), mm\n"
    "  --json         the figures as JSON on stdout (SI units: m, m^3, s)\n";

std::string mm(double m) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", m * 1e3);
  return buf;
}

void writeJson(const core::MotionEnvelope& env, const std::string& out) {
  core::JsonWriter w(2);
  w.beginObject();
  w.field("target", env.target).field("period_s", env.period).field("start_time_s", env.start_time);
  w.field("window_s", env.window).field("samples", static_cast<long>(env.samples));
  w.field("voxel_m", env.voxel).field("itv_volume_m3", env.itv_volume);
  w.field("itv_voxels", static_cast<long>(env.itv_voxels));
  w.field("target_volume_min_m3", env.volume_min).field("target_volume_max_m3", env.volume_max);
  w.field("itv_triangles", static_cast<long>(env.itv.triangles.size()));
  if (!out.empty()) w.field("itv_file", out);
  const char* axes[3] = {"x", "y", "z"};
  w.key("excursion_m").beginObject();
  for (int a = 0; a < 3; ++a) {
    w.key(axes[a]).beginObject();
    w.field("min", env.excursion[a].min).field("max", env.excursion[a].max);
    w.field("peak_to_peak", env.excursion[a].peak_to_peak).endObject();
  }
  w.endObject();
  w.key("mid_ventilation_m").value(env.mid_ventilation);
  w.field("mid_ventilation_phase", env.mid_ventilation_phase);
  w.field("mid_ventilation_time_s", env.mid_ventilation_time);
  w.key("phase_bins").beginArray();
  for (const core::PhaseBin& b : env.phase_bins) {
    w.beginObject().field("phase_min", b.phase_min).field("samples", static_cast<long>(b.samples));
    w.field("time_s", b.time).key("centroid_m").value(b.centroid).endObject();
  }
  w.endArray();
  w.key("histograms").beginObject();
  for (int a = 0; a < 3; ++a) {
    w.key(axes[a]).beginObject().field("lo_m", env.histograms[a].lo);
    w.field("width_m", env.histograms[a].width).key("density_per_m").beginArray();
    for (double d : env.histograms[a].density) w.value(d);
    w.endArray().endObject();
  }
  w.endObject();
  w.endObject();
  std::cout << w.str() << "\n";
}

void writeText(const core::MotionEnvelope& env, const std::string& out) {
  std::cout << "target " << env.target << ": " << env.samples << " samples over " << env.window
            << " s from t = " << env.start_time << " s";
  if (env.period > 0) std::cout << " (period " << env.period << " s)";
  std::cout << "\n";
  if (!env.itv.triangles.empty()) {
    std::cout << "ITV: " << env.itv_volume * 1e6 << " cm^3 (" << env.itv_voxels << " voxels of "
              << mm(env.voxel) << " mm, " << env.itv.triangles.size() << " triangles)";
    if (!out.empty()) std::cout << " -> " << out << " (mm)";
    std::cout << "\n";
    std::cout << "target volume: " << env.volume_min * 1e6 << " .. " << env.volume_max * 1e6
              << " cm^3\n";
  } else {
    std::cout << "ITV: none (a point target)\n";
  }
  const char* axes[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a)
    std::cout << "excursion " << axes[a] << ": " << mm(env.excursion[a].min) << " .. "
              << mm(env.excursion[a].max) << " mm, peak-to-peak "
              << mm(env.excursion[a].peak_to_peak) << " mm\n";
  std::cout << "mid-ventilation: (" << mm(env.mid_ventilation.x()) << ", "
            << mm(env.mid_ventilation.y()) << ", " << mm(env.mid_ventilation.z()) << ") mm, phase "
            << env.mid_ventilation_phase << " (t = " << env.mid_ventilation_time << " s)\n";
  std::cout << "phase bins (centroid, mm):\n";
  for (const core::PhaseBin& b : env.phase_bins) {
    char buf[48];
    std::snprintf(buf, sizeof(buf), "  %3.0f %%  ", 100.0 * b.phase_min);
    std::cout << buf;
    if (b.samples == 0) {
      std::cout << "(no sample)\n";
      continue;
    }
    std::cout << "(" << mm(b.centroid.x()) << ", " << mm(b.centroid.y()) << ", "
              << mm(b.centroid.z()) << ")  " << b.samples << " samples\n";
  }
  for (int a = 0; a < 3; ++a) {
    const core::PositionHistogram& h = env.histograms[a];
    std::cout << "histogram " << axes[a] << " from " << mm(h.lo) << " mm, bins of " << mm(h.width)
              << " mm, density [1/mm]:";
    for (double d : h.density) std::cout << " " << d * 1e-3;
    std::cout << "\n";
  }
}

}  // namespace

int runEnvelope(const Args& args) {
  std::string scene_path, target, out;
  bool json = false, have_cycles = false;
  double warmup = 0.0;
  core::EnvelopeOptions o;
  OptionReader opts(args, "envelope", kUsage);
  while (opts.next()) {
    const std::string a = opts.arg();
    if (opts.isHelp()) return opts.help();
    if (a == "--target") {
      target = opts.value();
    } else if (a == "--cycles") {
      const double c = parseNumber(a, opts.value());
      if (c < 1 || c > 1000 || c != std::floor(c))
        throw core::InvalidArgument("--cycles must be an integer in [1, 1000]");
      o.cycles = static_cast<int>(c);
      have_cycles = true;
    } else if (a == "--window") {
      o.window = parseNumber(a, opts.value());
      if (!(o.window > 0)) throw core::InvalidArgument("--window must be > 0 s");
    } else if (a == "--interval") {
      o.sample_interval = parseNumber(a, opts.value());
    } else if (a == "--voxel") {
      o.voxel = parseLength(a, opts.value(), BareLength::kMetres);
    } else if (a == "--warmup") {
      warmup = parseNumber(a, opts.value());
      if (!(warmup >= 0)) throw core::InvalidArgument("--warmup must be >= 0 s");
    } else if (a == "--out") {
      out = opts.value();
    } else if (a == "--json") {
      json = true;
    } else if (opts.isOption()) {
      return opts.unknown();
    } else if (scene_path.empty()) {
      scene_path = a;
    } else {
      std::cerr << "organ_tool envelope: more than one scene\n" << kUsage;
      return 2;
    }
  }
  if (scene_path.empty() || target.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  if (have_cycles && o.window > 0) {
    std::cerr << "organ_tool envelope: give --cycles or --window, not both\n";
    return 2;
  }
  o.validate();
  if (!out.empty()) core::meshFileFormatFromPath(out);  // a bad extension before the run
  core::World world(core::loadScene(scene_path));
  core::TargetTracker tracker(world);
  tracker.index(target);
  if (warmup > 0) {
    const core::StepReport r = world.advance(warmup);
    if (!r.ok) throw core::NumericalError("warm-up: " + r.message);
  }
  const core::MotionEnvelope env = core::computeMotionEnvelope(&world, &tracker, target, o);
  if (!out.empty() && !env.itv.triangles.empty()) core::writeMeshFile(out, env.itv);
  if (json) {
    writeJson(env, out);
  } else {
    writeText(env, out);
  }
  return 0;
}

}  // namespace tool
}  // namespace particle_organ_model
