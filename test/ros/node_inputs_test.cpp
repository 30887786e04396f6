// rostest of the inputs that drive organ_model_node from outside (test/ros/node_inputs.test):
//  - ~follow_tf: the obstacle `tracked` follows the tf frame tracker/marker;
//  - ~obstacle_poses in a frame other than the patient frame (camera), transformed by tf;
//  - ~add_particles / ~remove_particles: the counts answered, the state and the published cloud.
// The expected poses are computed here from the transforms this test broadcasts and from the
// node's ~patient_pose (world -> patient), not looked up through tf: the obstacle must end where
// the chain of transforms says. Waiting is for a condition, bounded by a timeout.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "node_probe.hpp"
#include "particle_organ_model/AddParticles.h"
#include "particle_organ_model/NamedPoseArray.h"
#include "particle_organ_model/OrganStateArray.h"
#include "particle_organ_model/RemoveParticles.h"
#include "particle_organ_model/StatusCode.h"
#include "particle_organ_model/Trigger.h"

namespace pom = particle_organ_model;
using node_probe::Latest;

namespace {

const std::string kNode = "/organ_model";

/// ~patient_pose of node_inputs.test: [x, y, z, roll, pitch, yaw] = [0.1, -0.2, 0.05, 0, 0, 0.5].
Eigen::Isometry3d worldToPatient() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(0.1, -0.2, 0.05);
  t.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return t;
}

Eigen::Isometry3d pose(const Eigen::Vector3d& t, double angle, const Eigen::Vector3d& axis) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = t;
  p.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  return p;
}

geometry_msgs::TransformStamped stamped(const Eigen::Isometry3d& t, const std::string& parent,
                                        const std::string& child) {
  geometry_msgs::TransformStamped m;
  m.header.stamp = ros::Time::now();
  m.header.frame_id = parent;
  m.child_frame_id = child;
  m.transform.translation.x = t.translation().x();
  m.transform.translation.y = t.translation().y();
  m.transform.translation.z = t.translation().z();
  const Eigen::Quaterniond q(t.linear());
  m.transform.rotation.x = q.x();
  m.transform.rotation.y = q.y();
  m.transform.rotation.z = q.z();
  m.transform.rotation.w = q.w();
  return m;
}

/// The 8 corners of a box of half extents h placed by `p`.
std::vector<Eigen::Vector3d> corners(const Eigen::Isometry3d& p, const Eigen::Vector3d& h) {
  std::vector<Eigen::Vector3d> c;
  for (int i = 0; i < 8; ++i) {
    c.push_back(p * Eigen::Vector3d((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                                    (i & 4) ? h.z() : -h.z()));
  }
  return c;
}

/// Largest distance between the obstacle's drawn mesh (namespace "obstacles", the TRIANGLE_LIST
/// just before the label `name`) and the expected corners, both ways; +inf when not drawn.
double meshError(const visualization_msgs::MarkerArray& a, const std::string& name,
                 const std::vector<Eigen::Vector3d>& expected) {
  const visualization_msgs::Marker* mesh = nullptr;
  for (std::size_t i = 1; i < a.markers.size(); ++i) {
    const auto& m = a.markers[i];
    if (m.ns == "obstacles" && m.type == visualization_msgs::Marker::TEXT_VIEW_FACING &&
        m.text == name && a.markers[i - 1].ns == "obstacles" &&
        a.markers[i - 1].type == visualization_msgs::Marker::TRIANGLE_LIST) {
      mesh = &a.markers[i - 1];
    }
  }
  if (!mesh || mesh->points.empty()) return INFINITY;
  double worst = 0.0;
  std::vector<bool> hit(expected.size(), false);
  for (const auto& p : mesh->points) {
    const Eigen::Vector3d v(p.x, p.y, p.z);
    double best = INFINITY;
    std::size_t k = 0;
    for (std::size_t j = 0; j < expected.size(); ++j) {
      const double d = (v - expected[j]).norm();
      if (d < best) best = d, k = j;
    }
    hit[k] = true;
    worst = std::max(worst, best);
  }
  if (std::find(hit.begin(), hit.end(), false) != hit.end()) return INFINITY;
  return worst;
}

using Point = std::array<float, 4>;  // x, y, z, radius

std::vector<Point> organPoints(const sensor_msgs::PointCloud2& cloud, int organ) {
  std::vector<Point> out;
  sensor_msgs::PointCloud2ConstIterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z"),
      r(cloud, "radius");
  sensor_msgs::PointCloud2ConstIterator<int32_t> o(cloud, "organ");
  for (std::size_t i = 0; i < cloud.width * cloud.height; ++i, ++x, ++y, ++z, ++r, ++o) {
    if (*o == organ) out.push_back({*x, *y, *z, *r});
  }
  std::sort(out.begin(), out.end());
  return out;
}

/// The points of `a` that are not in `b` (both sorted; multiset difference).
std::vector<Point> minus(const std::vector<Point>& a, const std::vector<Point>& b) {
  std::vector<Point> d;
  std::set_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(d));
  return d;
}

double distance(const Point& p, const Eigen::Vector3d& c) {
  return (Eigen::Vector3d(p[0], p[1], p[2]) - c).norm();
}

class NodeInputsTest : public ::testing::Test {
 protected:
  ros::NodeHandle nh_;
};

}  // namespace

TEST_F(NodeInputsTest, AnObstacleFollowsItsTfFrame) {
  Latest<visualization_msgs::MarkerArray> markers(nh_, kNode + "/markers");
  const Eigen::Vector3d half(0.01, 0.02, 0.005);
  // Before the frame exists the obstacle is where the patient config puts it.
  const auto at_rest = corners(pose(Eigen::Vector3d(0.5, 0, 0), 0, Eigen::Vector3d::UnitZ()), half);
  ASSERT_TRUE(markers.waitFor(ros::Time(0), 60.0, [&](const visualization_msgs::MarkerArray& a) {
    return meshError(a, "tracked", at_rest) < 1e-9;
  }));
  tf2_ros::StaticTransformBroadcaster broadcaster;
  const Eigen::Isometry3d marker =
      pose(Eigen::Vector3d(0.3, 0.1, 0.2), 0.8, Eigen::Vector3d(1.0, 2.0, -0.5));
  broadcaster.sendTransform(stamped(marker, "world", "tracker/marker"));
  const auto expected = corners(worldToPatient().inverse() * marker, half);
  auto m = markers.waitFor(ros::Time::now(), 30.0, [&](const visualization_msgs::MarkerArray& a) {
    return meshError(a, "tracked", expected) < 1e-9;
  });
  ASSERT_TRUE(m) << "the obstacle did not reach the tf frame's pose; last error "
                 << (markers.get() ? meshError(*markers.get(), "tracked", expected) : INFINITY)
                 << " m";
  EXPECT_EQ("patient", m->markers.front().header.frame_id);
  // The frame moves: the obstacle follows.
  const Eigen::Isometry3d moved =
      pose(Eigen::Vector3d(-0.1, 0.25, 0.0), -0.3, Eigen::Vector3d(0.0, 1.0, 0.0));
  broadcaster.sendTransform(stamped(moved, "world", "tracker/marker"));
  const auto expected_moved = corners(worldToPatient().inverse() * moved, half);
  EXPECT_TRUE(
      markers.waitFor(ros::Time::now(), 30.0, [&](const visualization_msgs::MarkerArray& a) {
        return meshError(a, "tracked", expected_moved) < 1e-9;
      }));
}

TEST_F(NodeInputsTest, ObstaclePosesInAnotherFrameAreTransformedToThePatientFrame) {
  Latest<visualization_msgs::MarkerArray> markers(nh_, kNode + "/markers");
  ros::Publisher pub = nh_.advertise<pom::NamedPoseArray>(kNode + "/obstacle_poses", 10);
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(10.0);
  while (pub.getNumSubscribers() == 0 && ros::WallTime::now() < deadline) {
    ros::WallDuration(0.01).sleep();
  }
  ASSERT_GT(pub.getNumSubscribers(), 0u);
  const Eigen::Vector3d half(0.015, 0.005, 0.01);
  tf2_ros::StaticTransformBroadcaster broadcaster;
  const Eigen::Isometry3d camera =
      pose(Eigen::Vector3d(-0.2, 0.3, 0.1), 0.7, Eigen::Vector3d::UnitY());
  broadcaster.sendTransform(stamped(camera, "world", "camera"));
  const Eigen::Isometry3d in_camera =
      pose(Eigen::Vector3d(0.05, 0.02, -0.03), 0.4, Eigen::Vector3d::UnitX());
  pom::NamedPoseArray msg;
  msg.header.frame_id = "camera";
  msg.poses.resize(1);
  msg.poses[0].name = "probe";
  msg.poses[0].pose.position.x = in_camera.translation().x();
  msg.poses[0].pose.position.y = in_camera.translation().y();
  msg.poses[0].pose.position.z = in_camera.translation().z();
  const Eigen::Quaterniond q(in_camera.linear());
  msg.poses[0].pose.orientation.x = q.x();
  msg.poses[0].pose.orientation.y = q.y();
  msg.poses[0].pose.orientation.z = q.z();
  msg.poses[0].pose.orientation.w = q.w();
  const auto expected = corners(worldToPatient().inverse() * camera * in_camera, half);
  // Sent until it arrives (the node drops poses while the camera frame is not yet known to it).
  bool reached = false;
  for (int attempt = 0; attempt < 100 && !reached; ++attempt) {
    msg.header.stamp = ros::Time::now();
    pub.publish(msg);
    reached = static_cast<bool>(
        markers.waitFor(msg.header.stamp, 0.3, [&](const visualization_msgs::MarkerArray& a) {
          return meshError(a, "probe", expected) < 1e-9;
        }));
  }
  EXPECT_TRUE(reached) << "last error "
                       << (markers.get() ? meshError(*markers.get(), "probe", expected) : INFINITY)
                       << " m";
  // A pose with an empty frame is in the patient frame.
  const Eigen::Isometry3d in_patient =
      pose(Eigen::Vector3d(-0.4, 0.1, 0.05), 1.0, Eigen::Vector3d::UnitZ());
  msg.header.frame_id = "";
  msg.poses[0].pose.position.x = in_patient.translation().x();
  msg.poses[0].pose.position.y = in_patient.translation().y();
  msg.poses[0].pose.position.z = in_patient.translation().z();
  const Eigen::Quaterniond qp(in_patient.linear());
  msg.poses[0].pose.orientation.x = qp.x();
  msg.poses[0].pose.orientation.y = qp.y();
  msg.poses[0].pose.orientation.z = qp.z();
  msg.poses[0].pose.orientation.w = qp.w();
  msg.header.stamp = ros::Time::now();
  pub.publish(msg);
  const auto expected_patient = corners(in_patient, half);
  EXPECT_TRUE(
      markers.waitFor(msg.header.stamp, 30.0, [&](const visualization_msgs::MarkerArray& a) {
        return meshError(a, "probe", expected_patient) < 1e-9;
      }));
}

TEST_F(NodeInputsTest, AddAndRemoveParticlesChangeTheCountsAsAnswered) {
  Latest<sensor_msgs::PointCloud2> cloud(nh_, kNode + "/particles");
  Latest<pom::OrganStateArray> state(nh_, kNode + "/state");
  ASSERT_EQ(pom::StatusCode::OK, node_probe::call<pom::Trigger>(kNode, "pause").response.code);
  // The model no longer changes: compare clouds published after each answer.
  auto c0 = cloud.waitFor(ros::Time::now(), 30.0);
  ASSERT_TRUE(c0);
  const std::vector<Point> p0 = organPoints(*c0, 0);
  ASSERT_GT(p0.size(), 50u);
  const Eigen::Vector3d centre(0, 0, 0);

  pom::AddParticles add;
  add.request.organ = "blob";
  add.request.region_radius = 0.006;
  add.request.count = 5;
  add = node_probe::call(kNode, "add_particles", add);
  ASSERT_EQ(pom::StatusCode::OK, add.response.code) << add.response.message;
  EXPECT_EQ(5, add.response.changed);
  EXPECT_EQ("added 5 particles to 'blob'", add.response.message);
  auto c1 = cloud.waitFor(ros::Time::now(), 30.0);
  ASSERT_TRUE(c1);
  const std::vector<Point> p1 = organPoints(*c1, 0);
  EXPECT_EQ(p0.size() + 5, p1.size());
  EXPECT_TRUE(minus(p0, p1).empty()) << "a particle moved or disappeared while paused";
  const std::vector<Point> added = minus(p1, p0);
  ASSERT_EQ(5u, added.size());
  for (const Point& p : added) {
    EXPECT_LE(distance(p, centre), 0.006 + 1e-6);  // inside the requested ball
    EXPECT_GT(p[3], 0.0f);
    EXPECT_LE(p[3], 0.003f + 1e-7f);  // grows to the material of the nearest particle
  }
  auto s1 = state.waitFor(ros::Time::now(), 30.0);
  ASSERT_TRUE(s1);
  ASSERT_EQ(1u, s1->organs.size());
  EXPECT_EQ(p1.size(), s1->organs[0].particles);

  pom::RemoveParticles remove;
  remove.request.organ = "blob";
  remove.request.region_radius = 0.01;
  remove.request.count = 3;
  remove = node_probe::call(kNode, "remove_particles", remove);
  ASSERT_EQ(pom::StatusCode::OK, remove.response.code) << remove.response.message;
  EXPECT_EQ(3, remove.response.changed);
  EXPECT_EQ("removed 3 particles from 'blob'", remove.response.message);
  auto c2 = cloud.waitFor(ros::Time::now(), 30.0);
  ASSERT_TRUE(c2);
  const std::vector<Point> p2 = organPoints(*c2, 0);
  EXPECT_EQ(p1.size() - 3, p2.size());
  EXPECT_TRUE(minus(p2, p1).empty());
  const std::vector<Point> removed = minus(p1, p2);
  ASSERT_EQ(3u, removed.size());
  for (const Point& p : removed) EXPECT_LE(distance(p, centre), 0.01 + 1e-6);

  // More asked than there are: every particle of the ball that is not bound to the surface.
  remove.request.region_radius = 0.005;
  remove.request.count = 1000;
  remove = node_probe::call(kNode, "remove_particles", remove);
  ASSERT_EQ(pom::StatusCode::OK, remove.response.code) << remove.response.message;
  EXPECT_GT(remove.response.changed, 0);
  EXPECT_LT(remove.response.changed, 1000);
  auto c3 = cloud.waitFor(ros::Time::now(), 30.0);
  ASSERT_TRUE(c3);
  const std::vector<Point> p3 = organPoints(*c3, 0);
  EXPECT_EQ(p2.size() - remove.response.changed, p3.size());
  for (const Point& p : minus(p2, p3)) EXPECT_LE(distance(p, centre), 0.005 + 1e-6);
  for (const Point& p : p3) EXPECT_GT(distance(p, centre), 0.005 - 1e-6) << "left in the ball";

  // Nowhere near the organ: nothing removed, still OK.
  remove.request.where.x = 0.2;
  remove = node_probe::call(kNode, "remove_particles", remove);
  EXPECT_EQ(pom::StatusCode::OK, remove.response.code) << remove.response.message;
  EXPECT_EQ(0, remove.response.changed);
  auto s4 = state.waitFor(ros::Time::now(), 30.0);
  ASSERT_TRUE(s4);
  EXPECT_EQ(p3.size(), s4->organs[0].particles);
  EXPECT_EQ(pom::StatusCode::OK, node_probe::call<pom::Trigger>(kNode, "resume").response.code);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "organ_model_node_inputs_test");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int r = RUN_ALL_TESTS();
  ros::shutdown();
  return r;
}
