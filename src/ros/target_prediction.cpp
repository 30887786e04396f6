#include "particle_organ_model/ros/target_prediction.hpp"

#include <algorithm>
#include <cmath>

namespace particle_organ_model_ros {

TargetPrediction::TargetPrediction(const core::PredictionOptions& options) : options_(options) {
  options_.validate();
}

particle_organ_model::TargetArray TargetPrediction::predict(
    const particle_organ_model::TargetArray& current) {
  const double h = options_.horizon;
  const ::ros::Duration dh(h);
  particle_organ_model::TargetArray out = current;
  out.header.stamp = current.header.stamp + dh;
  out.horizon = h;
  for (auto& t : out.targets) {
    const core::Vec3 c(t.centroid.x, t.centroid.y, t.centroid.z);
    auto it = predictors_.find(t.name);
    if (it == predictors_.end()) it = predictors_.emplace(t.name, options_).first;
    core::TargetPredictor& p = it->second;
    // The simulated time went back (~reset, a new model): start this target's history again.
    if (t.sim_time < p.newestTimeOr(t.sim_time)) p.reset();
    p.push(t.sim_time, t.respiration_amplitude, c);
    const core::Vec3 ahead = p.predict(h);
    if (p.ready()) {
      // Central difference over 50 ms (or h) around the horizon, within the predictor's 2 s.
      const double dt = std::min(0.05, h), hi = std::min(h + 0.5 * dt, 2.0);
      const core::Vec3 v = (p.predict(hi) - p.predict(hi - dt)) / dt;
      t.velocity.x = v.x();
      t.velocity.y = v.y();
      t.velocity.z = v.z();
      t.respiration_amplitude = p.predictAmplitude(h);
      const double phase = t.respiration_phase + h / p.period();
      t.respiration_phase = phase - std::floor(phase);
      if (!(t.respiration_phase < 1.0)) t.respiration_phase = 0.0;
    }
    const core::Vec3 shift = ahead - c;
    t.centroid.x = ahead.x();
    t.centroid.y = ahead.y();
    t.centroid.z = ahead.z();
    for (auto& v : t.surface.vertices) {
      v.x += shift.x();
      v.y += shift.y();
      v.z += shift.z();
    }
    t.stamp = t.stamp + dh;
    t.sim_time += h;
  }
  return out;
}

}  // namespace particle_organ_model_ros
