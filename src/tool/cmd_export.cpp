// organ_tool export SCENE.yaml --out DIR [--phases N] [--slice L] [--dvf-voxel L] [--cycles N]
//                   [--itv-voxel L] [--no-dvf] [--max-voxels N] [--quiet]
// The 4D export (docs/export.md): per phase bin an RTSTRUCT and a DVF that plastimatch reads.
#include <cmath>
#include <iomanip>
#include <iostream>
#include <string>

#include "commands.hpp"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/planning/export.hpp"
#include "tool_args.hpp"

namespace particle_organ_model {
namespace tool {
namespace {

const char* kUsage =
    "usage: organ_tool export SCENE.yaml --out DIR [--phases N] [--slice L] [--dvf-voxel L]\n"
    "                         [--cycles N] [--itv-voxel L] [--no-dvf] [--max-voxels N]\n"
    "                         [--quiet]\n"
    "  Simulates the scene through N warm-up breathing cycles, then samples the next cycle in\n"
    "  phase bins (0 % = end-exhale, from the respiration driver's phase) and writes per bin\n"
    "  (kk = the bin's percentage) into DIR (docs/export.md):\n"
    "    phase_kk_rtstruct.dcm  every organ's deformed surface, every zone with a surface and\n"
    "                           every target with a surface (the scene's `targets`), sliced\n"
    "                           into closed axial contours (one frame of reference UID)\n"
    "    phase_kk_dvf.mha       the displacement field from phase 0 %: 3 floats [mm], patient\n"
    "                           frame (LPS), plastimatch's pull convention: I_k(y) = I_0(y + "
    "v(y))\n"
    "    phases.csv             bin, percent, time, phase, amplitude, tracked points [mm],\n"
    "                           every ROI's surface volume [mm^3]\n"
    "    itv_rtstruct.dcm       per target with a surface, ROI ITV_<target>: the union of its\n"
    "                           surfaces over the phases (same frame of reference and study)\n"
    "    itv.csv                target, roi, itv_volume_mm3, voxels, voxel_mm,\n"
    "                           target_volume_max_mm3\n"
    "  --phases N      phase bins (default 10, 2..100)\n"
    "  --slice L       axial contour spacing, with a unit: 2.5mm (default), 0.25cm, 0.0025m\n"
    "  --dvf-voxel L   DVF voxel size, with a unit (default 3mm)\n"
    "  --cycles N      warm-up cycles before the sampled one (default 1)\n"
    "  --itv-voxel L   voxel edge of the ITVs, with a unit (default 1mm, at least 0.1mm)\n"
    "  --no-dvf        contours only\n"
    "  --max-voxels N  refuse a DVF grid of more voxels (default 8000000)\n"
    "  --quiet         no progress on stderr\n";

/// A length with its unit, > 0 [m].
double positiveLength(const std::string& opt, const std::string& v) {
  const double x = parseLength(opt, v, BareLength::kRefused);
  if (!(x > 0.0)) throw core::InvalidArgument(opt + " must be > 0");
  return x;
}

}  // namespace

int runExport(const Args& args) {
  std::string scene_path, out_dir;
  core::ExportOptions opt;
  opt.max_voxels = 8000000;
  bool quiet = false;
  OptionReader opts(args, "export", kUsage);
  while (opts.next()) {
    const std::string a = opts.arg();
    if (opts.isHelp()) return opts.help();
    if (a == "--out") {
      out_dir = opts.value();
    } else if (a == "--phases") {
      const double n = parseNumber(a, opts.value());
      if (n != std::floor(n) || n < 2 || n > 100)
        throw core::InvalidArgument("--phases must be an integer in [2, 100]");
      opt.phases = static_cast<int>(n);
    } else if (a == "--slice") {
      opt.slice = positiveLength(a, opts.value());
    } else if (a == "--dvf-voxel") {
      opt.dvf_voxel = positiveLength(a, opts.value());
    } else if (a == "--cycles") {
      const double n = parseNumber(a, opts.value());
      if (n != std::floor(n) || n < 0 || n > 1000)
        throw core::InvalidArgument("--cycles must be an integer in [0, 1000]");
      opt.warmup_cycles = static_cast<int>(n);
    } else if (a == "--itv-voxel") {
      opt.itv_voxel = positiveLength(a, opts.value());
    } else if (a == "--no-dvf") {
      opt.write_dvf = false;
    } else if (a == "--max-voxels") {
      const double n = parseNumber(a, opts.value());
      if (n != std::floor(n) || n < 1 || n > 1e9)
        throw core::InvalidArgument("--max-voxels must be an integer in [1, 1e9]");
      opt.max_voxels = static_cast<std::size_t>(n);
    } else if (a == "--quiet") {
      quiet = true;
    } else if (opts.isOption()) {
      return opts.unknown();
    } else if (scene_path.empty()) {
      scene_path = a;
    } else {
      std::cerr << "organ_tool export: one scene file only\n" << kUsage;
      return 2;
    }
  }
  if (scene_path.empty() || out_dir.empty()) {
    std::cerr << "organ_tool export: a scene and --out DIR are required\n" << kUsage;
    return 2;
  }
  opt.validate();
  const core::SceneConfig scene = core::loadScene(scene_path);
  core::World world(scene, true, [&](const std::string& organ, double f, const std::string& what) {
    if (!quiet)
      std::cerr << "\rbuilding " << organ << ": " << std::setw(3)
                << static_cast<int>(std::round(100 * f)) << "% " << what << "          "
                << std::flush;
  });
  if (!quiet) std::cerr << "\n";
  const core::ExportReport rep =
      core::export4d(&world, out_dir, opt, [&](double, const std::string& what) {
        if (!quiet) std::cerr << "export: " << what << "\n";
      });
  std::cerr << "export: " << rep.samples.size() << " phases from t = " << rep.samples.front().time
            << " s to " << rep.samples.back().time << " s, " << rep.files.size() << " files in "
            << out_dir;
  if (opt.write_dvf)
    std::cerr << ", DVF grid " << rep.dvf_grid.dims[0] << " x " << rep.dvf_grid.dims[1] << " x "
              << rep.dvf_grid.dims[2] << " at " << rep.dvf_grid.spacing.x() << " mm";
  std::cerr << ", frame of reference " << rep.frame_of_reference_uid << "\n";
  for (const core::ExportItv& itv : rep.itvs)
    std::cerr << "export: " << itv.roi << ": " << itv.volume * 1e6 << " cm^3 (" << itv.voxels
              << " voxels of " << opt.itv_voxel * 1e3 << " mm; the target at most "
              << itv.target_volume_max * 1e6 << " cm^3)\n";
  for (const std::string& f : rep.files) std::cout << f << "\n";
  return 0;
}

}  // namespace tool
}  // namespace particle_organ_model
