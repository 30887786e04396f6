// The gating example against the real node (gating_real.test): organ_model_node runs
// gating_real.yaml, where the target gtv is carried rigidly by two Lujan-driven planes,
// z(t) = z0 + travel * cos^(2n)(pi t / tau - phi); gating_node subscribes to the node's ~targets.
// The beam is on while travel * cos^(2n) <= w, a fraction 1 - 2 arccos((w / travel)^(1 / 2n)) / pi
// of the cycle. The node publishes a state every publish period; the gating node holds each
// state's beam status until the next state, so each of the two transitions of a cycle is off by
// less than the gap dt between two states (in simulated time), and the duty cycle over whole
// cycles by less than dt_max / tau (1/30 s / 2 s = 1.7 % at the node's 30 Hz). The test asserts
// 2 %, or dt_max / tau when the states it received were further apart (a loaded machine).
// It also checks that the target moves as the closed form says (the scene is what it claims).
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <std_msgs/Float64.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>

#include "particle_organ_model/TargetArray.h"

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTau = 2.0;                 // [s] period (gating_real.yaml)
constexpr double kTravel = 0.015;            // [m]
constexpr int kN = 2;                        // cos^(2n)
constexpr double kPhi = 1.5707963267948966;  // [rad] pi / 2: the planes start at end-exhale
constexpr double kWindow = 3.0;              // [mm], as in gating_real.test

double lujan(double t) { return std::pow(std::cos(kPi * t / kTau - kPhi), 2 * kN); }

TEST(GatingRealNode, DutyCycleOnTheNodesTargetsMatchesTheLujanClosedForm) {
  ros::NodeHandle nh;
  std::mutex m;
  int states = 0;
  double last_t = -1.0, gap_max = 0.0, z0 = 0.0, off_max = 0.0, amp_off_max = 0.0;
  bool have_z0 = false;
  ros::Subscriber targets_sub = nh.subscribe<particle_organ_model::TargetArray>(
      "/organ_model/targets", 100, [&](const particle_organ_model::TargetArray::ConstPtr& a) {
        std::lock_guard<std::mutex> lock(m);
        if (a->targets.size() != 1 || a->targets[0].name != "gtv") return;
        const auto& s = a->targets[0];
        if (!have_z0) {  // z0 from the first state: z - travel * a(t)
          z0 = s.centroid.z - kTravel * lujan(s.sim_time);
          have_z0 = true;
        }
        off_max = std::max(off_max, std::abs(s.centroid.z - z0 - kTravel * lujan(s.sim_time)));
        off_max = std::max({off_max, std::abs(s.centroid.x), std::abs(s.centroid.y)});
        amp_off_max = std::max(amp_off_max, std::abs(s.respiration_amplitude - lujan(s.sim_time)));
        if (last_t >= 0.0 && s.sim_time > last_t) gap_max = std::max(gap_max, s.sim_time - last_t);
        last_t = s.sim_time;
        ++states;
      });
  std::atomic<int> duties{0};
  std::atomic<double> duty{-1.0};
  ros::Subscriber duty_sub = nh.subscribe<std_msgs::Float64>(
      "/gating/duty_cycle", 10, [&](const std_msgs::Float64::ConstPtr& d) {
        duty = d->data;
        ++duties;
      });
  ros::AsyncSpinner spinner(2);
  spinner.start();
  // 1 learning cycle, then 4 counted cycles: about 11 s of simulated time.
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(150.0);
  while (duties < 4 && ros::WallTime::now() < deadline) ros::WallDuration(0.05).sleep();
  ASSERT_GE(duties, 4) << "duty cycle published after " << duties << " cycles";
  std::lock_guard<std::mutex> lock(m);
  ASSERT_GT(states, 100);
  // The target follows the driver rigidly (the contact projection is exact to rounding).
  EXPECT_LT(off_max, 1e-6) << "the target is off Lujan's closed form by " << off_max << " m";
  EXPECT_LT(amp_off_max, 1e-9);
  const double expected =
      1.0 - 2.0 * std::acos(std::pow(1e-3 * kWindow / kTravel, 1.0 / (2 * kN))) / kPi;
  const double tol = std::max(0.02, gap_max / kTau);
  EXPECT_NEAR(duty, expected, tol)
      << "closed form " << expected << ", largest gap between states " << gap_max << " s";
  std::printf(
      "duty cycle %.4f after %d cycles, closed form %.4f (off by %.4f; tolerance %.4f); %d "
      "states, largest gap %.4f s of simulated time; target off the closed form by %.3g m\n",
      duty.load(), duties.load(), expected, duty.load() - expected, tol, states, gap_max, off_max);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "gating_real_test");
  return RUN_ALL_TESTS();
}
