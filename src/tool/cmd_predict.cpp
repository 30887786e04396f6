// organ_tool predict SCENE.yaml --trace FILE [--horizon S] [--duration S] [--rate HZ]
//                    [--warmup S] [--target ORGAN.POINT] [--csv OUT.csv] [--json] [--quiet]
// Runs the scene driven by a respiration trace, samples a target (a tracked point) at the node's
// publish rate, and scores the prediction of core/planning/prediction.hpp against holding the
// last position: RMS and 95th percentile of |predicted - reached| at t + h (docs/prediction.md).
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/planning/prediction.hpp"
#include "tool_args.hpp"

namespace particle_organ_model {
namespace tool {
namespace {

const char* kUsage =
    "usage: organ_tool predict SCENE.yaml --trace FILE [--horizon S] [--duration S] [--rate HZ]\n"
    "                          [--warmup S] [--target ORGAN.POINT] [--csv OUT.csv] [--json]\n"
    "                          [--quiet]\n"
    "  Replaces the scene's respiration by the trace (CSV 'time, amplitude', looped), runs it,\n"
    "  samples the target at --rate and, sample by sample, predicts its position --horizon\n"
    "  seconds ahead (core/planning/prediction.hpp) from the samples so far. Prints the RMS and\n"
    "  95th percentile [mm] of the error against the position reached, next to holding the last\n"
    "  position (no prediction), over the samples after --warmup.\n"
    "  --horizon S   prediction horizon [s] (default 0.2; 0 < S <= 2)\n"
    "  --duration S  simulated time [s] (default 60)\n"
    "  --rate HZ     sampling rate of the target [Hz] (default 30, the node's publish rate)\n"
    "  --warmup S    samples before this time are not scored (default 12)\n"
    "  --target O.P  organ and tracked point (default: the first tracked point)\n"
    "  --csv FILE    per sample: time, amplitude, reached x y z, predicted x y z [m] (for t + h)\n"
    "  --json        one JSON object on stdout instead of the text summary\n";

struct Score {
  double rms = 0.0, p95 = 0.0, max = 0.0;
};

Score score(std::vector<double> e) {
  Score s;
  if (e.empty()) return s;
  double sum = 0.0;
  for (double x : e) sum += x * x;
  s.rms = std::sqrt(sum / e.size());
  std::sort(e.begin(), e.end());
  // Nearest-rank 95th percentile.
  const std::size_t k = static_cast<std::size_t>(std::ceil(0.95 * e.size())) - 1;
  s.p95 = e[std::min(k, e.size() - 1)];
  s.max = e.back();
  return s;
}

}  // namespace

int runPredict(const Args& args) {
  std::string scene_path, trace, target, csv_path;
  double horizon = 0.2, duration = 60.0, rate = 30.0, warmup = 12.0;
  bool json = false;
  OptionReader r(args, "predict", kUsage);
  while (r.next()) {
    if (r.isHelp()) return r.help();
    if (r.is("--trace")) {
      trace = r.value();
    } else if (r.is("--horizon")) {
      horizon = r.number();
    } else if (r.is("--duration")) {
      duration = r.number();
      if (!(duration > 0)) throw core::InvalidArgument("--duration must be > 0");
    } else if (r.is("--rate")) {
      rate = r.number();
      if (!(rate >= 1 && rate <= 1000)) throw core::InvalidArgument("--rate must be in [1, 1000]");
    } else if (r.is("--warmup")) {
      warmup = r.number();
      if (warmup < 0) throw core::InvalidArgument("--warmup must be >= 0");
    } else if (r.is("--target")) {
      target = r.value();
    } else if (r.is("--csv")) {
      csv_path = r.value();
    } else if (r.is("--json")) {
      json = true;
    } else if (r.is("--quiet")) {
    } else if (r.isOption()) {
      return r.unknown();
    } else if (scene_path.empty()) {
      scene_path = r.arg();
    } else {
      std::cerr << "organ_tool predict: one scene file only\n" << kUsage;
      return 2;
    }
  }
  if (scene_path.empty() || trace.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  core::PredictionOptions options;
  options.horizon = horizon;
  options.validate();

  core::SceneConfig scene = core::loadScene(scene_path);
  scene.respiration = core::RespirationConfig();
  scene.respiration.model = core::RespirationConfig::Model::kTrace;
  scene.respiration.trace_file = trace;
  scene.respiration.loop = true;
  scene.duration = duration;

  // The target: ORGAN.POINT, or the first tracked point of the first organ that has one.
  std::string organ, point;
  if (!target.empty()) {
    const auto dot = target.find('.');
    if (dot == std::string::npos)
      throw core::InvalidArgument("--target must be ORGAN.POINT, got '" + target + "'");
    organ = target.substr(0, dot);
    point = target.substr(dot + 1);
  } else {
    for (const auto& o : scene.organs)
      if (!o.tracked_points.empty()) {
        organ = o.name;
        point = o.tracked_points.front().name;
        break;
      }
    if (organ.empty())
      throw core::InvalidArgument(scene_path + ": no tracked point to use as the target");
  }
  core::World world(scene);
  auto position = [&]() {
    const auto m = world.organMetrics(organ);
    const auto it = m.tracked_points.find(point);
    if (it == m.tracked_points.end())
      throw core::Error(core::ErrorCode::kNotFound,
                        "no tracked point '" + point + "' in organ '" + organ + "'");
    return it->second;
  };

  // Sample the run.
  std::vector<double> times, amps;
  std::vector<core::Vec3> pos;
  for (int k = 0; k / rate <= duration + 1e-9; ++k) {
    const double t = k / rate;
    while (world.time() < t - 1e-12) {
      const core::StepReport r = world.step();
      if (!r.ok) throw core::Error(core::ErrorCode::kNumericalError, "step refused: " + r.message);
    }
    times.push_back(world.time());
    amps.push_back(world.respirationAmplitude());
    pos.push_back(position());
  }
  // Score causally: at sample k only samples 0..k are known.
  auto reachedAt = [&](double t) {
    const auto it = std::lower_bound(times.begin(), times.end(), t);
    const std::size_t j = static_cast<std::size_t>(it - times.begin());
    if (j == 0) return pos.front();
    const double w = (t - times[j - 1]) / (times[j] - times[j - 1]);
    return core::Vec3(pos[j - 1] + w * (pos[j] - pos[j - 1]));
  };
  core::TargetPredictor predictor(options);
  std::vector<double> err_pred, err_hold;
  std::unique_ptr<std::ofstream> csv;
  if (!csv_path.empty()) {
    csv = std::make_unique<std::ofstream>(csv_path);
    if (!*csv) throw core::Error(core::ErrorCode::kFileNotFound, csv_path + ": cannot write");
    *csv << "time,amplitude,reached_x,reached_y,reached_z,predicted_x,predicted_y,predicted_z\n"
         << std::setprecision(9);
  }
  for (std::size_t k = 0; k < times.size(); ++k) {
    predictor.push(times[k], amps[k], pos[k]);
    if (times[k] + horizon > times.back()) break;
    const core::Vec3 reached = reachedAt(times[k] + horizon);
    const core::Vec3 predicted = predictor.predict();
    if (csv)
      *csv << times[k] + horizon << "," << amps[k] << "," << reached.x() << "," << reached.y()
           << "," << reached.z() << "," << predicted.x() << "," << predicted.y() << ","
           << predicted.z() << "\n";
    if (times[k] < warmup) continue;
    err_pred.push_back((predicted - reached).norm());
    err_hold.push_back((pos[k] - reached).norm());
  }
  const Score p = score(err_pred), h = score(err_hold);
  const core::RespirationEstimate e = predictor.estimate();
  const double ratio_rms = p.rms > 0 ? h.rms / p.rms : 0.0;
  const double ratio_p95 = p.p95 > 0 ? h.p95 / p.p95 : 0.0;
  if (json) {
    std::cout << std::setprecision(6) << "{\"target\": \"" << organ << "." << point
              << "\", \"horizon\": " << horizon << ", \"samples\": " << err_pred.size()
              << ", \"prediction_rms_mm\": " << 1e3 * p.rms
              << ", \"prediction_p95_mm\": " << 1e3 * p.p95
              << ", \"prediction_max_mm\": " << 1e3 * p.max << ", \"hold_rms_mm\": " << 1e3 * h.rms
              << ", \"hold_p95_mm\": " << 1e3 * h.p95 << ", \"hold_max_mm\": " << 1e3 * h.max
              << ", \"ratio_rms\": " << ratio_rms << ", \"ratio_p95\": " << ratio_p95
              << ", \"period_s\": " << e.period << ", \"cycles\": " << e.cycles << "}\n";
  } else {
    std::cout << std::setprecision(4) << "predict: target " << organ << "." << point << ", horizon "
              << horizon << " s, " << err_pred.size() << " samples after " << warmup << " s\n"
              << "  prediction: RMS " << 1e3 * p.rms << " mm, p95 " << 1e3 * p.p95 << " mm, max "
              << 1e3 * p.max << " mm\n"
              << "  hold:       RMS " << 1e3 * h.rms << " mm, p95 " << 1e3 * h.p95 << " mm, max "
              << 1e3 * h.max << " mm\n"
              << "  hold / prediction: RMS " << ratio_rms << "x, p95 " << ratio_p95 << "x\n";
  }
  return 0;
}

}  // namespace tool
}  // namespace particle_organ_model
