// The gating example's duty cycle on a Lujan-driven target. The test publishes
// /organ_model/targets (TargetArray) itself, from Lujan's closed form, a target moving rigidly by
// travel * cos^(2n)(pi t / tau - phi) along z (0 at end-exhale), sampled every 10 ms of simulated
// time. The beam is on while travel * cos^(2n) <= w, i.e. |cos| <= (w / travel)^(1 / 2n): a
// fraction 1 - 2 arccos((w / travel)^(1 / 2n)) / pi of the cycle. The gating node's ~duty_cycle
// must match it within 2 % once a few cycles are complete.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Float64.h>

#include <atomic>
#include <cmath>

#include "particle_organ_model/TargetArray.h"

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTau = 2.0;       // [s] period
constexpr double kTravel = 0.015;  // [m]
constexpr int kN = 2;              // cos^(2n)
constexpr double kPhi = 0.3;       // [rad]
constexpr double kWindow = 3.0;    // [mm], as in gating.test

double lujan(double t) { return std::pow(std::cos(kPi * t / kTau - kPhi), 2 * kN); }

TEST(GatingNode, DutyCycleMatchesTheLujanClosedForm) {
  ros::NodeHandle nh;
  ros::Publisher pub = nh.advertise<particle_organ_model::TargetArray>("/organ_model/targets", 100);
  std::atomic<int> duties{0}, beams{0};
  std::atomic<double> duty{-1.0};
  ros::Subscriber duty_sub = nh.subscribe<std_msgs::Float64>(
      "/gating/duty_cycle", 10, [&](const std_msgs::Float64::ConstPtr& m) {
        duty = m->data;
        ++duties;
      });
  ros::Subscriber beam_sub = nh.subscribe<std_msgs::Bool>(
      "/gating/beam_on", 100, [&](const std_msgs::Bool::ConstPtr&) { ++beams; });
  ros::AsyncSpinner spinner(1);
  spinner.start();
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(20.0);
  while (pub.getNumSubscribers() == 0 && ros::WallTime::now() < deadline)
    ros::WallDuration(0.05).sleep();
  ASSERT_GT(pub.getNumSubscribers(), 0u) << "gating_node did not subscribe";

  // 1 learning cycle + 6 counted cycles (+ the part before the first end-exhale).
  const double dt = 0.01;
  for (int i = 0; i * dt < 8.5 * kTau; ++i) {
    const double t = i * dt;
    particle_organ_model::TargetArray a;
    a.header.stamp = ros::Time(100.0 + t);
    a.header.frame_id = "patient";
    particle_organ_model::TargetState s;
    s.name = "gtv";
    s.organ = "liver";
    s.stamp = a.header.stamp;
    s.sim_time = t;
    s.centroid.x = 0.01;
    s.centroid.z = 0.02 + kTravel * lujan(t);
    s.respiration_amplitude = lujan(t);
    const double phase = t / kTau - kPhi / kPi + 0.5;  // motion.hpp: 0 = end-exhale
    s.respiration_phase = phase - std::floor(phase);
    a.targets.push_back(s);
    pub.publish(a);
    ros::WallDuration(0.004).sleep();
  }
  const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(5.0);
  while (duties < 6 && ros::WallTime::now() < until) ros::WallDuration(0.05).sleep();
  ASSERT_GE(duties, 5) << "duty cycle published after " << duties << " cycles";
  EXPECT_GT(beams, 1000);
  const double expected =
      1.0 - 2.0 * std::acos(std::pow(1e-3 * kWindow / kTravel, 1.0 / (2 * kN))) / kPi;
  EXPECT_NEAR(duty, expected, 0.02) << "closed form " << expected;
  std::printf("duty cycle %.4f, closed form %.4f\n", duty.load(), expected);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "gating_test");
  return RUN_ALL_TESTS();
}
