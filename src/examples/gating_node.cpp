// gating_node: an amplitude-gating example for a planning or delivery developer to copy.
//
// It subscribes to the organ model's planning targets (`targets`, particle_organ_model/TargetArray;
// remap it to /organ_model/targets), follows one target, and switches a beam on while that
// target's centroid lies within `~window` millimetres of its end-exhale position, as respiratory
// gating does (the beam is on in a quiet part of the cycle). It publishes
//   ~beam_on     std_msgs/Bool     at every TargetArray received
//   ~duty_cycle  std_msgs/Float64  beam-on time / total time over the completed breathing cycles
// and logs, once per cycle, the duty cycle and the residual motion within the window (RMS and
// largest distance of the centroid from the end-exhale position while the beam is on).
//
// Parameters:
//   ~target      name of the target to follow (default: the first in the message)
//   ~window      [mm] half-width of the gating window around end-exhale (default 3)
//   ~end_exhale  [x, y, z] in metres, patient frame; when not given it is learned from the first
//                full breathing cycle: the centroid at the lowest respiration amplitude seen.
// Timing uses the states' own simulated times (TargetState.sim_time), not the arrival times, so
// a delayed message does not change the duty cycle. A cycle is complete when the respiration
// phase wraps from near 1 back to near 0 (0 = end-exhale, TargetState.respiration_phase).
#include <ros/ros.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Float64.h>

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "particle_organ_model/TargetArray.h"

namespace {

struct Vec {
  double x = 0, y = 0, z = 0;
};

double distance(const Vec& a, const Vec& b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                   (a.z - b.z) * (a.z - b.z));
}

class GatingNode {
 public:
  GatingNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
    pnh.param<std::string>("target", target_, "");
    pnh.param("window", window_mm_, 3.0);
    if (!(std::isfinite(window_mm_) && window_mm_ > 0.0))
      throw std::runtime_error("parameter '~window' must be a finite number of mm > 0");
    std::vector<double> ee;
    if (pnh.getParam("end_exhale", ee)) {
      if (ee.size() != 3) throw std::runtime_error("parameter '~end_exhale' must be [x, y, z] (m)");
      end_exhale_ = Vec{ee[0], ee[1], ee[2]};
    }
    beam_pub_ = pnh.advertise<std_msgs::Bool>("beam_on", 10);
    duty_pub_ = pnh.advertise<std_msgs::Float64>("duty_cycle", 10, /*latch=*/true);
    sub_ = nh.subscribe("targets", 10, &GatingNode::onTargets, this);
  }

 private:
  void onTargets(const particle_organ_model::TargetArray& msg) {
    // 1. Find the target.
    const particle_organ_model::TargetState* s = nullptr;
    for (const auto& t : msg.targets)
      if (target_.empty() || t.name == target_) {
        s = &t;
        break;
      }
    if (!s) {
      ROS_WARN_STREAM_THROTTLE(5.0, "GATING_NO_TARGET: no target '" << target_ << "' in targets");
      return;
    }
    const Vec c{s->centroid.x, s->centroid.y, s->centroid.z};
    const double t = s->sim_time, phase = s->respiration_phase;
    // A new cycle starts when the phase wraps around (end-exhale).
    const bool wrapped = last_phase_ && *last_phase_ > 0.75 && phase < 0.25;
    last_phase_ = phase;

    // 2. Learn the end-exhale position over the first full cycle unless it was given.
    if (!end_exhale_) {
      if (wrapped) ++learning_wraps_;
      if (learning_wraps_ == 1 && (!lowest_ || s->respiration_amplitude < lowest_amplitude_)) {
        lowest_ = c;
        lowest_amplitude_ = s->respiration_amplitude;
      }
      if (learning_wraps_ < 2) return;
      end_exhale_ = lowest_;
      ROS_INFO_STREAM("gating: end-exhale position learned: [" << lowest_->x << ", " << lowest_->y
                                                               << ", " << lowest_->z << "] m");
    }

    // 3. Gate: the beam is on while the centroid is within the window.
    const double d = distance(c, *end_exhale_);
    const bool on = d <= 1e-3 * window_mm_;
    std_msgs::Bool beam;
    beam.data = on;
    beam_pub_.publish(beam);

    // 4. Duty cycle over completed cycles: the state's beam status holds until the next state.
    if (last_time_ && t > *last_time_) {
      const double dt = t - *last_time_;
      cycle_total_ += dt;
      if (last_on_) {
        cycle_on_ += dt;
        residual_sq_ += dt * last_distance_ * last_distance_;
        residual_max_ = std::max(residual_max_, last_distance_);
      }
    }
    if (wrapped && counting_) {
      total_ += cycle_total_;
      on_ += cycle_on_;
      residual_sq_total_ += residual_sq_;
      std_msgs::Float64 duty;
      duty.data = total_ > 0 ? on_ / total_ : 0.0;
      duty_pub_.publish(duty);
      ROS_INFO(
          "gating: cycle of %.2f s, duty cycle %.1f %% (%.1f %% over all cycles), residual "
          "motion in the window RMS %.2f mm, max %.2f mm",
          cycle_total_, cycle_total_ > 0 ? 100.0 * cycle_on_ / cycle_total_ : 0.0,
          100.0 * duty.data, on_ > 0 ? 1e3 * std::sqrt(residual_sq_total_ / on_) : 0.0,
          1e3 * residual_max_);
    }
    if (wrapped) {
      counting_ = true;  // cycles are counted from the first wrap after learning
      cycle_total_ = cycle_on_ = residual_sq_ = 0.0;
    }
    last_time_ = t;
    last_on_ = on;
    last_distance_ = d;
  }

  std::string target_;
  double window_mm_ = 3.0;
  std::optional<Vec> end_exhale_, lowest_;
  double lowest_amplitude_ = 0.0;
  int learning_wraps_ = 0;
  std::optional<double> last_phase_, last_time_;
  bool last_on_ = false, counting_ = false;
  double last_distance_ = 0.0;
  double cycle_total_ = 0.0, cycle_on_ = 0.0, residual_sq_ = 0.0;
  double total_ = 0.0, on_ = 0.0, residual_sq_total_ = 0.0, residual_max_ = 0.0;
  ros::Publisher beam_pub_, duty_pub_;
  ros::Subscriber sub_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "gating_node");
  ros::NodeHandle nh, pnh("~");
  try {
    GatingNode node(nh, pnh);
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL_STREAM("GATING_BAD_PARAMETER: " << e.what());
    return 1;
  }
  return 0;
}
