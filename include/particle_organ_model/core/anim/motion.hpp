/// @file motion.hpp
/// Respiration signals and obstacle motion drivers.
///
/// A respiration signal a(t) is a dimensionless breathing surrogate, 0 at end-exhale:
///  - Lujan et al. (1999), "A method for incorporating organ motion due to breathing into 3D dose
///    calculations", Med. Phys. 26(5): z(t) = z0 - b cos^(2n)(pi t / tau - phi). Here
///    a(t) = baseline + b cos^(2n)(pi t / tau - phi), so that the displacement of a driven
///    obstacle, direction * travel * a(t), is Lujan's z(t) - z0 for direction = -z, travel = 1 m.
///    cos^(2n) has period tau; it peaks (inhale) at t = tau (phi / pi + k) and stays long near 0
///    (the exhale plateau) for n = 2, 3.
///  - sinusoid: a(t) = baseline + b (1 - cos(2 pi (t / tau - phase))) / 2.
///  - trace: a recorded (time, amplitude) CSV, linearly interpolated, optionally looped and
///    normalised to [0, 1], times b.
///  - live: samples pushed through pushSample() (the node feeds them from a topic), linearly
///    interpolated, the last one held.
/// The phase is in cycles [0, 1): 0 at end-exhale, 0.5 at peak inhale (Lujan: phase =
/// frac(t / tau - phi / pi + 0.5); sinusoid: frac(t / tau - phase)). For a trace or live samples
/// without a given phase it is estimated from upward crossings of the mid level (phase 0.25 there)
/// and the last measured period.
///
/// A motion driver gives an obstacle's pose and scale at time t: static; keyframes (linear, or
/// cubic Catmull-Rom on positions, slerp on rotations); respiration (translation
/// direction * travel * a(t) from the base pose, scale 1 + expansion * a(t) about a centre,
/// uniform or per axis of the patient frame: scale_i = 1 + e_i a(t)).
#pragma once

#include <deque>
#include <optional>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/config/scene.hpp"

namespace particle_organ_model {
namespace core {

class RespirationSignal {
 public:
  /// @throw ConfigError when a trace file cannot be read or is malformed (names file and line).
  explicit RespirationSignal(const RespirationConfig& config = RespirationConfig());

  /// a(t) [-]; 0 for model none.
  double amplitude(double t) const;
  /// Phase [cycles, 0..1) at time t.
  double phase(double t) const;
  /// Live: append a sample (times must not decrease; an older sample is ignored).
  /// @throw InvalidArgument for NaN/Inf.
  void pushSample(double t, double a, std::optional<double> phase = std::nullopt);

  const RespirationConfig& config() const { return config_; }
  /// Trace samples after loading (time, amplitude), for tests.
  const std::vector<std::pair<double, double>>& trace() const { return trace_; }

 private:
  double traceValue(double t) const;
  double liveValue(double t) const;
  double estimatedPhase(double t) const;
  RespirationConfig config_;
  std::vector<std::pair<double, double>> trace_;
  std::deque<std::pair<double, double>> live_;           // recent samples
  std::optional<std::pair<double, double>> live_phase_;  // (time, phase) last pushed
  std::vector<double> up_crossings_;                     // times of upward mid-level crossings
  double live_min_ = 0.0, live_max_ = 0.0;
};

/// Placement of an obstacle: x_world = center + S (pose * x_local - center), S = diag(scale),
/// a scaling along the patient frame's axes after the pose (uniform when the three are equal).
struct ObstaclePlacement {
  Isometry3 pose = Isometry3::Identity();
  Vec3 scale = Vec3::Ones();  ///< [-] per axis of the patient frame, each > 0
  Vec3 center = Vec3::Zero();
  Vec3 apply(const Vec3& x_local) const {
    return center + scale.cwiseProduct(pose * x_local - center);
  }
  Vec3 inverse(const Vec3& x_world) const {
    return pose.inverse() * ((x_world - center).cwiseQuotient(scale) + center);
  }
  /// The three scales are equal (a similarity: distances scale by scale.x()).
  bool uniform() const { return scale.x() == scale.y() && scale.y() == scale.z(); }
};

class MotionDriver {
 public:
  /// @param base_pose the obstacle's configured pose (static pose; origin of respiration motion)
  /// @throw ConfigError for an empty keyframe list.
  MotionDriver(const MotionConfig& config, const Isometry3& base_pose);
  /// Placement at time t [s] for a respiration amplitude a [-].
  ObstaclePlacement evaluate(double t, double a) const;
  const MotionConfig& config() const { return config_; }
  const Isometry3& basePose() const { return base_; }

 private:
  Isometry3 keyframePose(double t) const;
  MotionConfig config_;
  Isometry3 base_;
};

}  // namespace core
}  // namespace particle_organ_model
