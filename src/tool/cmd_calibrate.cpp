// organ_tool calibrate SCENE.yaml --observations FILE [--params SPEC] [--start PATH=V] [--threads
// T]
//                      [--holdout K|NAMES] [--max-evaluations N] [--out calibrated.yaml] [--json]
// organ_tool calibrate SCENE.yaml --observations FILE --evaluate [--json]
// organ_tool calibrate SCENE.yaml --synthesize N --times T1,T2,.. [--noise MM] [--seed S]
//                      [--margin MM] [--organs NAMES] [--out obs.csv]
// Fits scene parameters to observed landmark trajectories (core/calib, docs/calibration.md).
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "commands.hpp"
#include "particle_organ_model/core/calib/calibration.hpp"
#include "particle_organ_model/core/common/bounded_read.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/common/json_writer.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "tool_args.hpp"

namespace particle_organ_model {
namespace tool {
namespace {

const char* kUsage =
    "usage: organ_tool calibrate SCENE.yaml --observations FILE [--params SPEC] [--start PATH=V]\n"
    "                            [--threads T] [--holdout K|NAMES] [--max-evaluations N]\n"
    "                            [--fit-offsets] [--simulate-only ORGANS]\n"
    "                            [--out calibrated.yaml] [--json] [--quiet]\n"
    "       organ_tool calibrate SCENE.yaml --observations FILE --evaluate [--fit-offsets]\n"
    "       organ_tool calibrate SCENE.yaml --synthesize N --times T1,T2,...|--phases P1,...\n"
    "                            [--noise MM]\n"
    "                            [--seed S] [--margin MM] [--organs NAMES] [--out obs.csv]\n"
    "  Fits scene parameters to observed landmark trajectories (docs/calibration.md) by a bounded\n"
    "  Levenberg-Marquardt with finite-difference Jacobians, then prints the fitted values with\n"
    "  their bounds, sensitivities and uncertainties, and the residual per landmark (mean, RMS,\n"
    "  max in mm) before and after.\n"
    "  --observations FILE  CSV: '# units: mm|m', then name,time,x,y,z (or name,phase,x,y,z)\n"
    "  --params SPEC    path=[lower,upper] items (';' or ',' between them; repeatable), e.g.\n"
    "                   organs.liver.stiffness=[5,50]; default: the scene's calibration block\n"
    "  --start PATH=V   start the fit from V instead of the scene's value (repeatable)\n"
    "  --threads T      model evaluations at once (default 1)\n"
    "  --holdout K|NAMES  leave K evenly spaced landmarks (or the named ones, comma-separated)\n"
    "                   out of the fit and report their error apart\n"
    "  --max-evaluations N  model evaluations of the whole fit (default 120)\n"
    "  --fd-step H      finite-difference step in scaled units, bounds span 1 (default 0.002)\n"
    "  --out FILE       write the scene with the fitted values (calibrate) or the observations\n"
    "                   (--synthesize; default stdout)\n"
    "  --fit-offsets    also fit a constant offset per landmark (the error of its binding\n"
    "                   observation); the residual then counts time 0 too\n"
    "  --simulate-only A,B  simulate only these organs in the evaluations (checked at the\n"
    "                   start values: the landmarks must move as in the whole scene)\n"
    "  --evaluate       no fit: report the residual of the scene as it is\n"
    "  --synthesize N   observations of N landmarks drawn inside the organs, simulated by the\n"
    "                   scene at time 0 and --times [s] (or --phases of the respiration\n"
    "                   period, written as a phase file), plus --noise MM Gaussian noise per axis\n"
    "                   (default 0) with --seed S (default 1), at least --margin MM (default 2)\n"
    "                   inside an organ; --organs A,B: only inside those organs, equally\n"
    "                   many per organ\n"
    "  --json           the report as JSON on stdout\n"
    "  Progress goes to stderr.\n";

std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream is(s);
  while (std::getline(is, cur, ','))
    if (!cur.empty()) out.push_back(cur);
  return out;
}

std::string mmText(double v) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(3) << v;
  return os.str();
}

void printResiduals(std::ostream& os, const core::ResidualSummary& before,
                    const core::ResidualSummary& after, bool fitted) {
  os << "residual per landmark [mm]" << (fitted ? " (before -> after)" : "") << ":\n";
  os << "  landmark        n    mean            rms             max\n";
  auto row = [&](const core::LandmarkResidual& b, const core::LandmarkResidual& a,
                 const std::string& name) {
    os << "  " << std::left << std::setw(14) << name << std::right << std::setw(3) << a.count;
    for (auto [x, y] :
         {std::pair{b.mean_mm, a.mean_mm}, {b.rms_mm, a.rms_mm}, {b.max_mm, a.max_mm}}) {
      std::string cell = fitted ? mmText(x) + " -> " + mmText(y) : mmText(y);
      os << "  " << std::left << std::setw(14) << cell << std::right;
    }
    os << "\n";
  };
  for (std::size_t k = 0; k < after.landmarks.size(); ++k)
    row(before.landmarks[k], after.landmarks[k],
        after.landmarks[k].name + (after.landmarks[k].held_out ? " (h)" : ""));
  row(before.fitted, after.fitted, "all fitted");
  if (after.held_out.count > 0) row(before.held_out, after.held_out, "all held out");
}

void jsonResidual(core::JsonWriter& w, const core::LandmarkResidual& r) {
  w.beginObject()
      .key("name")
      .value(r.name)
      .key("held_out")
      .value(r.held_out)
      .key("count")
      .value(r.count)
      .key("mean_mm")
      .value(r.mean_mm)
      .key("rms_mm")
      .value(r.rms_mm)
      .key("max_mm")
      .value(r.max_mm)
      .endObject();
}

void jsonSummary(core::JsonWriter& w, const core::ResidualSummary& s) {
  w.beginObject().key("fitted");
  jsonResidual(w, s.fitted);
  w.key("held_out");
  jsonResidual(w, s.held_out);
  w.key("landmarks").beginArray();
  for (const auto& r : s.landmarks) jsonResidual(w, r);
  w.endArray().endObject();
}

int synthesize(const core::SceneConfig& scene, int count, std::vector<double> times,
               const std::vector<double>& phases, double noise_mm, std::uint64_t seed,
               double margin_mm, const std::vector<std::string>& organs, const std::string& out) {
  if (!phases.empty()) {
    if (!times.empty()) throw core::InvalidArgument("--synthesize: --times or --phases, not both");
    if (scene.respiration.model != core::RespirationConfig::Model::kLujan &&
        scene.respiration.model != core::RespirationConfig::Model::kSinusoid)
      throw core::InvalidArgument(
          "--phases needs a periodic respiration model (lujan or sinusoid)");
    for (double p : phases) {
      if (!(p > 0.0 && p < 1.0)) throw core::InvalidArgument("--phases: each must be in (0, 1)");
      times.push_back(p * scene.respiration.period);
    }
  }
  if (times.empty())
    throw core::InvalidArgument("--synthesize needs --times T1,... or --phases P1,...");
  core::ObservationSet set = core::synthesizeObservations(scene, count, times, noise_mm * 1e-3,
                                                          seed, margin_mm * 1e-3, organs);
  if (!phases.empty()) {
    set.by_phase = true;
    for (auto& l : set.landmarks)
      for (std::size_t j = 1; j < l.observations.size(); ++j)
        l.observations[j].time = phases[j - 1];
  }
  std::string text = "# synthetic: organ_tool calibrate " + scene.source + " --synthesize " +
                     std::to_string(count) + ", noise " + core::formatNumber(noise_mm) +
                     " mm per axis, seed " + std::to_string(seed) + "\n";
  text += core::formatObservations(set, core::LengthUnit::kMillimetre);
  if (out.empty()) {
    std::cout << text;
  } else {
    core::writeFileAtomically(out, text, "observation file");
    std::cerr << "wrote " << set.landmarks.size() << " landmarks x " << (times.size() + 1)
              << " observations to " << out << "\n";
  }
  return 0;
}

}  // namespace

int runCalibrate(const Args& args) {
  std::string scene_path, obs_path, out_path, holdout;
  std::vector<std::string> param_specs, starts, organs, simulated;
  std::vector<double> times, phases;
  int threads = 1, synth = 0, max_evals = 120;
  double noise = 0.0, margin = 2.0, fd_step = core::CalibrationOptions().fd_step;
  std::uint64_t seed = 1;
  bool json = false, quiet = false, evaluate = false, fit_offsets = false;
  OptionReader opts(args, "calibrate", kUsage);
  while (opts.next()) {
    const std::string a = opts.arg();
    if (opts.isHelp()) return opts.help();
    if (a == "--observations") {
      obs_path = opts.value();
    } else if (a == "--params") {
      param_specs.push_back(opts.value());
    } else if (a == "--start") {
      starts.push_back(opts.value());
    } else if (a == "--threads") {
      threads = static_cast<int>(parseNumber(a, opts.value()));
      if (threads < 1 || threads > 256)
        throw core::InvalidArgument("--threads must be in [1, 256]");
    } else if (a == "--holdout") {
      holdout = opts.value();
    } else if (a == "--fd-step") {
      fd_step = parseNumber(a, opts.value());
    } else if (a == "--max-evaluations") {
      max_evals = static_cast<int>(parseNumber(a, opts.value()));
    } else if (a == "--out") {
      out_path = opts.value();
    } else if (a == "--json") {
      json = true;
    } else if (a == "--quiet") {
      quiet = true;
    } else if (a == "--fit-offsets") {
      fit_offsets = true;
    } else if (a == "--evaluate") {
      evaluate = true;
    } else if (a == "--synthesize") {
      synth = static_cast<int>(parseNumber(a, opts.value()));
      if (synth < 1) throw core::InvalidArgument("--synthesize must be >= 1");
    } else if (a == "--times") {
      for (const auto& t : splitList(opts.value())) times.push_back(parseNumber(a, t));
    } else if (a == "--phases") {
      for (const auto& t : splitList(opts.value())) phases.push_back(parseNumber(a, t));
    } else if (a == "--noise") {
      noise = parseNumber(a, opts.value());
    } else if (a == "--seed") {
      seed = static_cast<std::uint64_t>(parseNumber(a, opts.value()));
    } else if (a == "--margin") {
      margin = parseNumber(a, opts.value());
    } else if (a == "--organs") {
      organs = splitList(opts.value());
    } else if (a == "--simulate-only") {
      simulated = splitList(opts.value());
    } else if (opts.isOption()) {
      return opts.unknown();
    } else if (scene_path.empty()) {
      scene_path = a;
    } else {
      std::cerr << "organ_tool calibrate: unexpected argument '" << a << "'\n" << kUsage;
      return 2;
    }
  }
  if (scene_path.empty()) {
    std::cerr << "organ_tool calibrate: missing SCENE.yaml\n" << kUsage;
    return 2;
  }
  core::SceneConfig scene = core::loadScene(scene_path);
  if (synth > 0) {
    return synthesize(scene, synth, times, phases, noise, seed, margin, organs, out_path);
  }
  if (obs_path.empty()) {
    std::cerr << "organ_tool calibrate: missing --observations FILE\n" << kUsage;
    return 2;
  }
  const auto scene_text = core::readRegularFile(scene_path, core::kMaxTextFileBytes, "scene file");
  if (!scene_text)
    throw core::Error(core::ErrorCode::kFileNotFound, "scene file '" + scene_path + "' not found");
  for (const auto& s : starts) {
    const auto eq = s.find('=');
    if (eq == std::string::npos)
      throw core::InvalidArgument("--start '" + s + "': expected PATH=VALUE");
    core::setParameterValue(&scene, s.substr(0, eq), parseNumber("--start", s.substr(eq + 1)));
  }
  std::vector<core::ParameterSpec> params;
  for (const auto& s : param_specs) {
    for (auto& p : core::parseParameterSpecs(s)) {
      for (const auto& q : params)
        if (q.path == p.path)
          throw core::InvalidArgument("--params: '" + p.path + "' is given twice");
      params.push_back(p);
    }
  }
  if (param_specs.empty()) params = core::calibrationBlockParameters(*scene_text, scene_path);
  if (evaluate) params.clear();
  const core::ObservationSet obs = core::loadObservations(obs_path);
  std::vector<std::string> held;
  if (!holdout.empty()) {
    char* end = nullptr;
    const long k = std::strtol(holdout.c_str(), &end, 10);
    if (*end == '\0') {
      const std::size_t n = obs.landmarks.size();
      if (k < 1 || static_cast<std::size_t>(k) >= n)
        throw core::InvalidArgument("--holdout " + holdout + ": must be in [1, " +
                                    std::to_string(n - 1) + "] (" + std::to_string(n) +
                                    " landmarks)");
      for (long i = 0; i < k; ++i)
        held.push_back(obs.landmarks[static_cast<std::size_t>((i + 0.5) * n / k)].name);
    } else {
      held = splitList(holdout);
    }
  }
  const core::CalibrationProblem problem(scene, obs, params, held, fit_offsets, simulated);
  if (!quiet)
    std::cerr << "calibrate: " << obs.landmarks.size() << " landmarks (" << held.size()
              << " held out), " << obs.fittedObservationCount() << " observations after t = 0, "
              << params.size() << " parameters, " << threads << " threads\n";
  if (evaluate) {
    const core::ResidualSummary s = problem.residuals(problem.simulate({}));
    if (json) {
      core::JsonWriter w(2);
      w.beginObject().key("residual");
      jsonSummary(w, s);
      w.endObject();
      std::cout << w.str() << "\n";
    } else {
      printResiduals(std::cout, s, s, false);
    }
    return 0;
  }
  core::CalibrationOptions options;
  options.threads = threads;
  options.max_evaluations = max_evals;
  options.fd_step = fd_step;
  core::CalibrationProgress progress;
  if (!quiet) {
    progress = [&](int it, int evals, double rms, const std::vector<double>& v) {
      std::cerr << "  iteration " << it << ": " << evals << " evaluations, fitted RMS "
                << mmText(rms) << " mm,";
      for (std::size_t i = 0; i < v.size(); ++i)
        std::cerr << " " << params[i].path << " = " << core::formatNumber(v[i]);
      std::cerr << "\n";
    };
  }
  const core::CalibrationResult r = core::calibrate(problem, options, progress);
  if (!out_path.empty()) {
    const std::string text = core::writeParameters(*scene_text, core::loadScene(scene_path),
                                                   problem.parameters(), r.values);
    core::writeFileAtomically(out_path, text, "calibrated scene");
    if (!quiet) std::cerr << "wrote the calibrated scene to " << out_path << "\n";
  }
  if (json) {
    core::JsonWriter w(2);
    w.beginObject().key("parameters").beginArray();
    for (const auto& p : r.params) {
      w.beginObject()
          .key("path")
          .value(p.spec.path)
          .key("lower")
          .value(p.spec.lower)
          .key("upper")
          .value(p.spec.upper)
          .key("log_scale")
          .value(p.spec.log_scale)
          .key("start")
          .value(p.start)
          .key("value")
          .value(p.value)
          .key("std_error")
          .value(p.std_error)
          .key("sensitivity_mm")
          .value(p.sensitivity_mm)
          .key("at_bound")
          .value(p.at_bound)
          .endObject();
    }
    w.endArray().key("before");
    jsonSummary(w, r.before);
    w.key("after");
    jsonSummary(w, r.after);
    w.key("evaluations")
        .value(r.evaluations)
        .key("iterations")
        .value(r.iterations)
        .key("seconds")
        .value(r.seconds)
        .key("threads")
        .value(threads)
        .key("stop_reason")
        .value(r.stop_reason)
        .endObject();
    std::cout << w.str() << "\n";
    return 0;
  }
  std::cout << "fitted parameters (" << r.iterations << " iterations, " << r.evaluations
            << " evaluations, " << std::setprecision(3) << r.seconds << " s on " << threads
            << " threads; " << r.stop_reason << "):\n";
  for (const auto& p : r.params) {
    std::cout << "  " << p.spec.path << " = " << core::formatNumber(p.value) << " +- "
              << core::formatNumber(p.std_error) << "  (start " << core::formatNumber(p.start)
              << ", bounds [" << core::formatNumber(p.spec.lower) << ", "
              << core::formatNumber(p.spec.upper) << "], " << (p.spec.log_scale ? "log" : "linear")
              << "; sensitivity " << mmText(p.sensitivity_mm) << " mm per unit ln p"
              << (p.at_bound ? "; AT A BOUND" : "") << ")\n";
  }
  printResiduals(std::cout, r.before, r.after, true);
  return 0;
}

}  // namespace tool
}  // namespace particle_organ_model
