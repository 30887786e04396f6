// organ_model_node: the ROS node of the particle organ model (see docs/node.md).
#include "particle_organ_model/ros/organ_model_node.hpp"

#include <ros/ros.h>

#include <csignal>

namespace {

/// SIGTERM (what `kill`, systemd and roslaunch's escalation send) shuts the node down the way
/// SIGINT does: running fills stop at their next progress report and the node exits cleanly.
/// ros::requestShutdown only sets a flag, which is what roscpp's own SIGINT handler does.
void onTerminate(int) { ros::requestShutdown(); }

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "organ_model");
  std::signal(SIGTERM, onTerminate);
  // Outlives the node object: the last NodeHandle going away shuts ROS (and its logging) down,
  // and the refusal below must still be printed.
  ros::NodeHandle nh;
  try {
    particle_organ_model_ros::OrganModelNode node(nh, ros::NodeHandle("~"));
    ros::AsyncSpinner spinner(4);  // a long ~reconstruct must not stop the other callbacks
    spinner.start();
    ros::waitForShutdown();
    node.requestStop();  // running fills end at their next progress report, before the spinner
                         // (destroyed first) joins the threads that run them
  } catch (const particle_organ_model::core::Error& e) {
    ROS_FATAL("POM_START_REFUSED: %s: %s", particle_organ_model::core::errorCodeName(e.code()),
              e.what());
    return 1;
  } catch (const std::exception& e) {
    ROS_FATAL("POM_START_REFUSED: INTERNAL: %s", e.what());
    return 1;
  }
  return 0;
}
