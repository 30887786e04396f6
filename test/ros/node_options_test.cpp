// NodeOptions::validate (no ROS master needed; reading from the parameter server is covered by
// the rostests, including an unknown parameter).
#include "particle_organ_model/ros/node_options.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>

#include "particle_organ_model/core/common/errors.hpp"

namespace core = particle_organ_model::core;
using particle_organ_model_ros::NodeOptions;

namespace {

std::string errorOf(const NodeOptions& o) {
  try {
    o.validate();
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "";
}

NodeOptions valid() {
  NodeOptions o;
  o.patient_config = "/tmp/p.yaml";
  return o;
}

}  // namespace

TEST(NodeOptions, DefaultsWithAConfigAreValid) { EXPECT_EQ("", errorOf(valid())); }

TEST(NodeOptions, EachBadValueNamesItsParameter) {
  NodeOptions o = NodeOptions();
  EXPECT_NE(std::string::npos, errorOf(o).find("patient_config"));
  o = valid();
  o.publish_rate = 0.0;
  EXPECT_NE(std::string::npos, errorOf(o).find("publish_rate"));
  o = valid();
  o.dt = -1e-3;
  EXPECT_NE(std::string::npos, errorOf(o).find("'dt'"));
  o = valid();
  o.dt = 1e-4;
  EXPECT_EQ("", errorOf(o));
  o = valid();
  o.patient_frame = o.world_frame;
  EXPECT_NE(std::string::npos, errorOf(o).find("patient_frame"));
  o = valid();
  o.patient_pose = {0, 0, 0};
  EXPECT_NE(std::string::npos, errorOf(o).find("patient_pose"));
  o = valid();
  o.patient_pose[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(std::string::npos, errorOf(o).find("patient_pose"));
  o = valid();
  o.allowed_mesh_dirs = {"relative/dir"};
  EXPECT_NE(std::string::npos, errorOf(o).find("allowed_mesh_dirs"));
  o = valid();
  o.time_scale = 1000;
  EXPECT_NE(std::string::npos, errorOf(o).find("time_scale"));
  o = valid();
  o.follow_tf["diaphragm"] = "";
  EXPECT_NE(std::string::npos, errorOf(o).find("follow_tf/diaphragm"));
  o = valid();
  o.max_particles = 0;
  EXPECT_NE(std::string::npos, errorOf(o).find("max_particles"));
  o = valid();
  o.max_reconstruction_seconds = -1.0;
  EXPECT_NE(std::string::npos, errorOf(o).find("parameter 'max_reconstruction_seconds'"));
  o = valid();
  o.max_volume_change_factor = 0.5;  // a factor either way: below 1 makes no sense
  EXPECT_NE(std::string::npos,
            errorOf(o).find("parameter 'max_volume_change_factor' = 0.500000 is below 1"))
      << errorOf(o);
  o.max_volume_change_factor = 0.0;  // no check
  EXPECT_EQ("", errorOf(o));
  o = valid();
  o.recover_after_refused_steps = -1;
  EXPECT_NE(std::string::npos, errorOf(o).find("parameter 'recover_after_refused_steps'"));
  o = valid();
  o.markers.surface_resolution = -0.01;
  EXPECT_NE(std::string::npos, errorOf(o).find("~marker_surface_resolution"));
  o = valid();
  o.markers.obstacle_resolution = 2.0;
  EXPECT_NE(std::string::npos, errorOf(o).find("~marker_obstacle_resolution"));
  o = valid();
  o.markers.max_triangles = -5;
  EXPECT_NE(std::string::npos, errorOf(o).find("~marker_max_triangles"));
}

TEST(NodeOptions, MarkerDisplayMeshParametersAreKnown) {
  const auto& names = particle_organ_model_ros::knownParameterNames();
  for (const char* n :
       {"marker_surface_resolution", "marker_obstacle_resolution", "marker_max_triangles"}) {
    EXPECT_NE(names.end(), std::find(names.begin(), names.end(), std::string(n))) << n;
  }
}

TEST(NodeOptions, KnownNamesHaveNoDuplicates) {
  const auto& names = particle_organ_model_ros::knownParameterNames();
  for (std::size_t i = 0; i < names.size(); ++i) {
    for (std::size_t j = i + 1; j < names.size(); ++j) EXPECT_NE(names[i], names[j]);
  }
}
