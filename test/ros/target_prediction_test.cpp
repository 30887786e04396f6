// ~targets_predicted's conversion (ros/target_prediction.hpp), without a ROS master: stamps and
// horizon, the centroid, velocity and surface of a sinusoidally moving target against the closed
// form at t + h, NaN refused, a restart of the simulated time.
#include "particle_organ_model/ros/target_prediction.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model_ros {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kPeriod = 4.0;    // [s]
constexpr double kTravel = 0.012;  // [m] along z

double amplitude(double t) { return 0.5 * (1.0 - std::cos(2.0 * kPi * t / kPeriod)); }

particle_organ_model::TargetArray stateAt(double t) {
  particle_organ_model::TargetArray a;
  a.header.stamp = ::ros::Time(1000.0 + t);
  a.header.frame_id = "patient";
  particle_organ_model::TargetState s;
  s.name = "gtv";
  s.organ = "liver";
  s.stamp = a.header.stamp;
  s.sim_time = t;
  s.centroid.x = 0.01;
  s.centroid.z = 0.05 + kTravel * amplitude(t);
  s.velocity.z = kTravel * 0.5 * (2.0 * kPi / kPeriod) * std::sin(2.0 * kPi * t / kPeriod);
  s.respiration_amplitude = amplitude(t);
  s.respiration_phase = t / kPeriod - std::floor(t / kPeriod);
  s.has_surface = true;
  geometry_msgs::Point v;
  v.x = 0.02;
  v.z = s.centroid.z + 0.01;
  s.surface.vertices.push_back(v);
  a.targets.push_back(s);
  return a;
}

TEST(TargetPrediction, PredictsTheSinusoidAtTheHorizon) {
  core::PredictionOptions o;
  o.horizon = 0.3;
  TargetPrediction p(o);
  particle_organ_model::TargetArray out;
  double t = 0.0;
  for (int i = 0; i <= 30 * 20; ++i) {
    t = i / 30.0;
    out = p.predict(stateAt(t));
  }
  const particle_organ_model::TargetArray truth = stateAt(t + 0.3);
  EXPECT_DOUBLE_EQ(out.horizon, 0.3);
  EXPECT_NEAR((out.header.stamp - stateAt(t).header.stamp).toSec(), 0.3, 1e-6);
  ASSERT_EQ(out.targets.size(), 1u);
  const auto& s = out.targets[0];
  EXPECT_EQ(s.name, "gtv");
  EXPECT_NEAR(s.sim_time, t + 0.3, 1e-9);
  EXPECT_NEAR((s.stamp - stateAt(t).targets[0].stamp).toSec(), 0.3, 1e-6);
  EXPECT_NEAR(s.centroid.z, truth.targets[0].centroid.z, 1e-7);
  EXPECT_NEAR(s.centroid.x, 0.01, 1e-9);
  // Central difference over 50 ms of a sinusoid: relative error ~ (omega dt)^2 / 24.
  EXPECT_NEAR(s.velocity.z, truth.targets[0].velocity.z, 5e-6);  // [m/s]
  EXPECT_NEAR(s.surface.vertices[0].z, truth.targets[0].surface.vertices[0].z, 1e-7);
  EXPECT_NEAR(s.respiration_amplitude, amplitude(t + 0.3), 1e-6);
  EXPECT_NEAR(std::remainder(s.respiration_phase - truth.targets[0].respiration_phase, 1.0), 0.0,
              1e-5);
}

TEST(TargetPrediction, RefusesNanAndRestartsWhenTimeGoesBack) {
  TargetPrediction p(core::PredictionOptions{});
  for (int i = 0; i <= 30 * 12; ++i) p.predict(stateAt(i / 30.0));
  auto bad = stateAt(13.0);
  bad.targets[0].centroid.y = std::nan("");
  EXPECT_THROW(p.predict(bad), core::InvalidArgument);
  // After a reset of the simulation (time 0 again) the new history starts: the position is held.
  const auto restart = p.predict(stateAt(0.5));
  EXPECT_DOUBLE_EQ(restart.targets[0].centroid.z, stateAt(0.5).targets[0].centroid.z);
}

TEST(TargetPrediction, RefusesABadHorizon) {
  core::PredictionOptions o;
  o.horizon = 2.5;
  EXPECT_THROW(TargetPrediction{o}, core::InvalidArgument);
}

}  // namespace
}  // namespace particle_organ_model_ros
