// organ_tool reconstruct: fill a closed boundary with layered particles and report the quality.
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/json_writer.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"
#include "particle_organ_model/core/mesh/mesh_io.hpp"
#include "particle_organ_model/core/recon/layers.hpp"
#include "particle_organ_model/core/recon/model_io.hpp"
#include "particle_organ_model/core/recon/organ_builder.hpp"
#include "particle_organ_model/core/recon/plausibility.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"
#include "particle_organ_model/core/shapes/rtstruct.hpp"
#include "tool_args.hpp"

namespace particle_organ_model {
namespace tool {

namespace {

namespace core = particle_organ_model::core;

const char* kUsage =
    "usage: organ_tool reconstruct INPUT [--units mm|cm|m] [--roi NAME] [--layers FILE.yaml]\n"
    "                              [--precision METRES] [--seed N] [--threads T] [--out FILE]\n"
    "                              [--fill reconstruct|lattice] [--edge-radius-ratio F]\n"
    "                              [--surface-out FILE] [--json] [--quiet]\n"
    "\n"
    "Fills the closed boundary INPUT with layered particles (nucleus, derm, skin; Jaillet et al.,\n"
    "section 2) and prints the quality report.\n"
    "\n"
    "INPUT is one of:\n"
    "  a mesh file (.stl .obj .ply .off ...), in --units (the mesh loader's default otherwise);\n"
    "  a DICOM RTSTRUCT file with --roi NAME (contours in mm);\n"
    "  an implicit shape spec in metres, e.g. 'sphere:r=0.05' or 'ellipsoid:a=0.1,b=0.07,c=0.05'\n"
    "  (see the shapes documentation for every shape and its keys).\n"
    "\n"
    "options:\n"
    "  --units U        units of a mesh file: mm, cm or m\n"
    "  --roi NAME       ROI of an RTSTRUCT to reconstruct\n"
    "  --layers FILE    layer file (YAML, metres; see docs/recon.md); default: three layers\n"
    "                   derived from --precision (skin R = p, derm 2p, nucleus up to 4p)\n"
    "  --precision P    skin radius and boundary tolerance [m] (default 0.003)\n"
    "  --edge-radius-ratio F\n"
    "                   smallest edge particle, as a fraction of the skin radius (default 0.25):\n"
    "                   where no skin sphere inside the boundary comes within the precision of\n"
    "                   it (sharp edges, thin parts), smaller skin particles (0.8^k x the skin\n"
    "                   radius) cover it; above 0.8 none; not with --fill lattice\n"
    "  --seed N         random seed (default 1); the same seed gives the same model\n"
    "  --threads T      worker threads (default 1); the result does not depend on T\n"
    "  --fill F         reconstruct (default: the layered reconstruction) or lattice (the fcc\n"
    "                   lattice fill of `fill: lattice`); both print the same report\n"
    "  --out FILE       write the model: .pom (native, reloadable), .ply or .csv (particles)\n"
    "  --surface-out F  also write the boundary surface mesh (.stl .obj .ply .off) in --units\n"
    "                   (default mm), e.g. to mesh the same surface with tetgen\n"
    "  --json           print the report as one JSON object on stdout\n"
    "  --quiet          no progress on stderr\n";

}  // namespace

/// Opens INPUT as a boundary: an existing file is a mesh (or, with --roi, an RTSTRUCT); anything
/// else that looks like a shape spec (has ':' or '(') is an implicit shape in metres.
core::BoundaryPtr openBoundary(const std::string& input,
                               const std::optional<core::LengthUnit>& units, const std::string& roi,
                               core::LengthUnit* source_units) {
  struct stat st;
  const bool is_file = ::stat(input.c_str(), &st) == 0;
  if (is_file) {
    if (!S_ISREG(st.st_mode)) {
      throw core::Error(core::ErrorCode::kFileNotFound, "INPUT " + input + " is not a file");
    }
    if (!roi.empty() || core::looksLikeDicom(input)) {
      if (roi.empty()) {
        std::string names;
        for (const auto& info : core::listRtStructRois(input)) {
          names += (names.empty() ? "" : ", ") + info.name;
        }
        throw core::InvalidArgument("INPUT " + input +
                                    " is DICOM: give --roi NAME (ROIs: " + names + ")");
      }
      const core::RtStructRoi r = core::readRtStructRoi(input, roi);
      core::ContourBoundaryOptions options;
      options.name = roi;
      *source_units = core::LengthUnit::kMillimetre;  // DICOM patient coordinates
      return std::make_shared<core::ContourBoundary>(core::contourStackFromRoi(r), options);
    }
    core::MeshLoadOptions options;
    if (units) options.read.units = *units;
    *source_units = options.read.units;
    return core::MeshBoundary::load(input, options);
  }
  if (input.find(':') != std::string::npos || input.find('(') != std::string::npos) {
    if (units && *units != core::LengthUnit::kMetre) {
      throw core::InvalidArgument(std::string("--units ") + core::lengthUnitName(*units) +
                                  ": implicit shape specs are in metres (--units is for files)");
    }
    *source_units = core::LengthUnit::kMetre;
    return core::parseShape(input);
  }
  throw core::Error(core::ErrorCode::kFileNotFound,
                    "INPUT " + input +
                        ": no such file (and not a shape spec such as "
                        "'sphere:r=0.05')");
}

int runReconstruct(const Args& args) {
  std::string input, roi, layers_file, out, surface_out;
  std::optional<core::LengthUnit> units;
  bool json = false, quiet = false, lattice = false;
  core::ReconstructionOptions options;
  OptionReader r(args, "reconstruct", kUsage);
  while (r.next()) {
    if (r.isHelp()) return r.help();
    if (r.is("--units")) {
      const std::string u = r.value();
      if (u != "mm" && u != "cm" && u != "m") {
        std::cerr << "organ_tool reconstruct: --units must be mm, cm or m (got '" << u << "')\n";
        return 2;
      }
      units = core::parseLengthUnit(u);
    } else if (r.is("--roi")) {
      roi = r.value();
    } else if (r.is("--layers")) {
      layers_file = r.value();
    } else if (r.is("--precision")) {
      options.precision = r.number();
    } else if (r.is("--edge-radius-ratio")) {
      options.edge_radius_ratio = r.number();
    } else if (r.is("--seed")) {
      options.seed = static_cast<std::uint64_t>(parseInteger("--seed", r.value(), 0, (1LL << 62)));
    } else if (r.is("--threads")) {
      options.threads = static_cast<int>(parseInteger("--threads", r.value(), 1, 256));
    } else if (r.is("--fill")) {
      const std::string f = r.value();
      if (f != "reconstruct" && f != "lattice") {
        std::cerr << "organ_tool reconstruct: --fill must be reconstruct or lattice (got '" << f
                  << "')\n";
        return 2;
      }
      lattice = f == "lattice";
    } else if (r.is("--out")) {
      out = r.value();
    } else if (r.is("--surface-out")) {
      surface_out = r.value();
    } else if (r.is("--json")) {
      json = true;
    } else if (r.is("--quiet")) {
      quiet = true;
    } else if (r.isOption()) {
      return r.unknown();
    } else if (input.empty()) {
      input = r.arg();
    } else {
      std::cerr << "organ_tool reconstruct: more than one INPUT ('" << input << "', '" << r.arg()
                << "')\n";
      return 2;
    }
  }
  if (input.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  if (!layers_file.empty()) options.layers = core::loadLayersYaml(layers_file);
  options.validate();

  core::LengthUnit source_units = core::LengthUnit::kMetre;
  const core::BoundaryPtr boundary = openBoundary(input, units, roi, &source_units);

  const bool tty = isatty(STDERR_FILENO) != 0;
  auto last = std::chrono::steady_clock::now() - std::chrono::seconds(10);
  std::string last_phase;
  auto progress = [&](const core::ReconstructionProgress& p) {
    if (quiet) return;
    const auto now = std::chrono::steady_clock::now();
    const bool phase_changed = p.layer_name + p.phase != last_phase;
    const double since = std::chrono::duration<double>(now - last).count();
    if (!(tty ? since > 0.1 || p.phase == "finish" : phase_changed || since > 2.0)) return;
    last = now;
    last_phase = p.layer_name + p.phase;
    const int width = 24;
    const int filled = static_cast<int>(std::lround(p.fraction * width));
    std::ostringstream line;
    line << "[" << std::string(filled, '#') << std::string(width - filled, '.') << "] "
         << "layer " << p.layer_name << " (" << p.phase << "), " << p.particles
         << " particles, residual " << std::setprecision(3) << p.residual << " R/T, step "
         << p.iteration;
    if (tty) {
      std::cerr << "\r" << line.str() << "\033[K" << (p.phase == "finish" ? "\n" : "")
                << std::flush;
    } else {
      std::cerr << line.str() << "\n";
    }
  };
  core::OrganReconstruction rec;
  if (lattice) {
    // The checks reconstruct() makes before filling, then the fill of `fill: lattice`.
    if (options.check_plausible_size)
      core::requirePlausibleOrganSize(*boundary, boundary->describe());
    rec = core::latticeFill(boundary, core::resolveLayers(*boundary, options), options.seed,
                            core::kLatticeMaxParticles, options.threads);
  } else {
    rec = core::reconstruct(boundary, options, progress);
  }
  rec.source = input + " (" + boundary->describe() + ")";
  rec.units = source_units;
  if (!out.empty()) core::writeModelFile(rec, out);
  if (!surface_out.empty()) {
    core::writeMeshFile(surface_out, rec.surface, units.value_or(core::LengthUnit::kMillimetre));
  }

  const core::QualityReport& q = rec.report;
  if (json) {
    core::JsonWriter j;
    j.beginObject();
    j.field("input", input);
    j.field("source", rec.source);
    j.field("units", core::lengthUnitName(rec.units));
    j.field("fill", lattice ? "lattice" : "reconstruct");
    j.key("layers").beginArray();
    for (std::size_t l = 0; l < q.layers.size(); ++l) {
      j.beginObject();
      j.field("name", q.layers[l].name);
      j.field("count", static_cast<unsigned long long>(q.layers[l].count));
      j.field("radius_m", q.layers[l].radius);
      j.field("band_min_m", rec.layers[l].band_min);
      j.field("band_max_m", rec.layers[l].band_max);
      j.field("mass_kg", rec.layers[l].particleMass());
      j.endObject();
    }
    j.endArray();
    auto count = [&](const char* k, std::size_t v) {
      j.field(k, static_cast<unsigned long long>(v));
    };
    count("particles", q.particles);
    j.field("enclosed_volume_m3", q.enclosed_volume);
    j.field("particle_volume_m3", q.particle_volume);
    j.field("filled_fraction", q.filled_fraction);
    count("coverage_samples", q.coverage_samples);
    j.field("coverage_max_m", q.coverage_max);
    j.field("coverage_p95_m", q.coverage_p95);
    j.field("coverage_mean_m", q.coverage_mean);
    j.field("coverage_tolerance_m", q.coverage_tolerance);
    j.field("precision_met", q.precision_met);
    count("uncovered_samples", q.uncovered_samples);
    j.key("worst_gaps").beginArray();
    for (const core::CoverageGap& g : q.worst_gaps) {
      j.beginObject();
      j.key("position_m").value(g.position);
      j.field("gap_m", g.gap);
      j.endObject();
    }
    j.endArray();
    count("outside", q.outside);
    count("protruding", q.protruding);
    count("projected", q.projected);
    count("discarded", q.discarded);
    j.field("min_pair_ratio", q.min_pair_ratio);
    j.field("max_depth_m", q.max_depth);
    count("iterations", q.iterations);
    count("candidates", q.candidates);
    count("accepted", q.accepted);
    j.field("refinement_passes", q.refinement_passes);
    count("edge_particles", q.edge_particles);
    j.field("seconds", q.seconds);
    j.field("threads", q.threads);
    j.field("seed", static_cast<unsigned long long>(options.seed));
    if (out.empty()) {
      j.key("out").null();
    } else {
      j.field("out", out);
    }
    j.endObject();
    std::cout << j.str() << "\n";
  } else {
    std::cout << "source: " << rec.source << "\n"
              << "fill: " << (lattice ? "lattice" : "reconstruct") << "\n"
              << q.toText();
    if (!out.empty()) std::cout << "written: " << out << "\n";
  }
  return 0;
}

}  // namespace tool
}  // namespace particle_organ_model
