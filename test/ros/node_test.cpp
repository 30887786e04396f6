// rostest of organ_model_node (test/ros/node.test starts the node on test/ros/sphere_demo.yaml).
// Waiting is always for a condition (a message with a later stamp, a value reached), bounded by a
// timeout; the .test file has a time limit on top.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <set>

#include "node_probe.hpp"
#include "particle_organ_model/AddParticles.h"
#include "particle_organ_model/GetModelInfo.h"
#include "particle_organ_model/LoadModel.h"
#include "particle_organ_model/OrganStateArray.h"
#include "particle_organ_model/OrganSurfaceArray.h"
#include "particle_organ_model/Reconstruct.h"
#include "particle_organ_model/Reset.h"
#include "particle_organ_model/RespirationSample.h"
#include "particle_organ_model/SaveModel.h"
#include "particle_organ_model/SetObstacleMotion.h"
#include "particle_organ_model/SetRespiration.h"
#include "particle_organ_model/StatusCode.h"
#include "particle_organ_model/Trigger.h"

namespace pom = particle_organ_model;

namespace {

const std::string kNodeName = "/organ_model";
const std::string kNode = kNodeName + "/";
const double kSphereRadius = 0.03;  // [m] the sphere sent to ~reconstruct
const double kSphereZ = 0.25;       // [m] its centre, away from everything else

using node_probe::icosphere;

// The recent messages of a topic, with condition-based waiting (node_probe.hpp: it unsubscribes
// before its members go, so that no callback outlives them).
using node_probe::Latest;

// A service of the node under test (node_probe.hpp: a persistent connection per caller).
template <typename S>
S call(const std::string& name, S srv = S()) {
  return node_probe::call(kNodeName, name, srv);
}

struct CloudStats {
  std::size_t n = 0;
  double max_dist = 0.0;  // from the sphere centre, points of `organ`
  std::size_t organ_points = 0;
};

CloudStats cloudStats(const sensor_msgs::PointCloud2& cloud, int organ, const Eigen::Vector3d& c) {
  CloudStats s;
  s.n = cloud.width * cloud.height;
  sensor_msgs::PointCloud2ConstIterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z");
  sensor_msgs::PointCloud2ConstIterator<int32_t> o(cloud, "organ");
  for (std::size_t i = 0; i < s.n; ++i, ++x, ++y, ++z, ++o) {
    if (*o != organ) continue;
    ++s.organ_points;
    s.max_dist = std::max(s.max_dist, (Eigen::Vector3d(*x, *y, *z) - c).norm());
  }
  return s;
}

int organIndex(const std::string& name) {
  auto info = call<pom::GetModelInfo>("get_model_info");
  for (std::size_t i = 0; i < info.response.states.size(); ++i) {
    if (info.response.states[i].name == name) return static_cast<int>(i);
  }
  ADD_FAILURE() << "no organ " << name;
  return -1;
}

double surfaceMinZ(const pom::OrganSurfaceArray& a, const std::string& organ) {
  for (const auto& s : a.surfaces) {
    if (s.name != organ) continue;
    double z = 1e9;
    for (const auto& v : s.mesh.vertices) z = std::min(z, v.z);
    return z;
  }
  return std::nan("");
}

class NodeTest : public ::testing::Test {
 protected:
  ros::NodeHandle nh_;
};

}  // namespace

TEST_F(NodeTest, StartsWithTheConfigAndPublishes) {
  Latest<pom::OrganStateArray> state(nh_, kNode + "state");
  Latest<sensor_msgs::PointCloud2> cloud(nh_, kNode + "particles");
  Latest<visualization_msgs::MarkerArray> markers(nh_, kNode + "markers");
  auto s = state.waitFor(ros::Time(0), 60.0);
  ASSERT_TRUE(s);
  EXPECT_EQ("patient", s->header.frame_id);
  ASSERT_EQ(2u, s->organs.size());
  for (const auto& o : s->organs) {
    EXPECT_GT(o.particles, 10u) << o.name;
    EXPECT_GT(o.volume, 0.0) << o.name;
  }
  auto c = cloud.waitFor(ros::Time(0), 30.0);
  ASSERT_TRUE(c);
  std::vector<std::string> fields;
  for (const auto& f : c->fields) fields.push_back(f.name);
  EXPECT_EQ((std::vector<std::string>{"x", "y", "z", "radius", "organ", "layer", "zone"}), fields);
  auto m = markers.waitFor(ros::Time(0), 30.0);
  ASSERT_TRUE(m);
  std::set<std::string> ns;
  for (const auto& mk : m->markers) ns.insert(mk.ns);
  EXPECT_TRUE(ns.count("organ/blob"));
  EXPECT_TRUE(ns.count("organ/liver"));
  EXPECT_TRUE(ns.count("obstacles"));
}

TEST_F(NodeTest, ReconstructASphereMeshAnswersCountsAndTheCloudLiesInside) {
  Latest<sensor_msgs::PointCloud2> cloud(nh_, kNode + "particles");
  const Eigen::Vector3d centre(0.0, 0.0, kSphereZ);
  EXPECT_EQ(pom::StatusCode::OK, call<pom::Trigger>("pause").response.code);
  pom::Reconstruct r;
  r.request.organ = "blob";
  r.request.mesh = icosphere(kSphereRadius, centre);
  r.request.units = "m";
  r.request.precision = 0.004;
  r = call("reconstruct", r);
  ASSERT_EQ(pom::StatusCode::OK, r.response.code) << r.response.message;
  const auto& rep = r.response.report;
  EXPECT_EQ("blob", rep.organ);
  EXPECT_GT(rep.particles, 50u);
  ASSERT_FALSE(rep.layers.empty());
  std::size_t sum = 0;
  for (const auto& l : rep.layers) sum += l.count;
  EXPECT_EQ(rep.particles, sum);
  EXPECT_EQ(0u, rep.outside);
  EXPECT_GT(rep.filled_fraction, 0.2);
  EXPECT_LE(rep.filled_fraction, 1.0);
  const ros::Time after = ros::Time::now();
  const int blob = organIndex("blob");
  auto c = cloud.waitFor(after, 30.0);
  ASSERT_TRUE(c);
  const CloudStats st = cloudStats(*c, blob, centre);
  EXPECT_EQ(rep.particles, st.organ_points);
  // Every particle centre inside the sphere (float32 coordinates: 1e-6 m slack).
  EXPECT_LE(st.max_dist, kSphereRadius + 1e-6);
  EXPECT_EQ(pom::StatusCode::OK, call<pom::Trigger>("resume").response.code);
}

TEST_F(NodeTest, BadReconstructionsAnswerAnErrorAndKeepThePreviousModel) {
  Latest<sensor_msgs::PointCloud2> cloud(nh_, kNode + "particles");
  EXPECT_EQ(pom::StatusCode::OK, call<pom::Trigger>("pause").response.code);
  const Eigen::Vector3d centre(0.0, 0.0, kSphereZ);
  pom::Reconstruct good;
  good.request.organ = "blob";
  good.request.mesh = icosphere(kSphereRadius, centre);
  good.request.precision = 0.004;
  good = call("reconstruct", good);
  ASSERT_EQ(pom::StatusCode::OK, good.response.code) << good.response.message;
  const int blob = organIndex("blob");

  // NaN vertex.
  pom::Reconstruct nan_mesh;
  nan_mesh.request.organ = "blob";
  nan_mesh.request.mesh = icosphere(kSphereRadius, centre);
  nan_mesh.request.mesh.vertices[7].y = std::nan("");
  nan_mesh = call("reconstruct", nan_mesh);
  EXPECT_EQ(pom::StatusCode::INVALID_ARGUMENT, nan_mesh.response.code);
  EXPECT_NE(std::string::npos, nan_mesh.response.message.find("vertices[7]"))
      << nan_mesh.response.message;
  // A flat (zero volume) mesh.
  pom::Reconstruct flat;
  flat.request.organ = "blob";
  flat.request.mesh = icosphere(kSphereRadius, centre);
  for (auto& v : flat.request.mesh.vertices) v.z = kSphereZ;
  flat = call("reconstruct", flat);
  EXPECT_NE(pom::StatusCode::OK, flat.response.code);
  EXPECT_FALSE(flat.response.message.empty());
  // A triangle index out of range.
  pom::Reconstruct bad_index;
  bad_index.request.organ = "blob";
  bad_index.request.mesh = icosphere(kSphereRadius, centre);
  bad_index.request.mesh.triangles[3].vertex_indices[2] = 100000;
  bad_index = call("reconstruct", bad_index);
  EXPECT_EQ(pom::StatusCode::INVALID_ARGUMENT, bad_index.response.code);
  // A file outside the allowed directories, one that does not exist, and an unknown organ.
  pom::Reconstruct outside;
  outside.request.organ = "blob";
  outside.request.mesh_uri = "/etc/passwd";
  outside = call("reconstruct", outside);
  EXPECT_EQ(pom::StatusCode::ACCESS_DENIED, outside.response.code) << outside.response.message;
  pom::Reconstruct not_a_mesh;
  not_a_mesh.request.organ = "blob";
  not_a_mesh.request.mesh_uri = "package://particle_organ_model/test/ros/not_a_mesh.stl";
  not_a_mesh = call("reconstruct", not_a_mesh);
  EXPECT_NE(pom::StatusCode::OK, not_a_mesh.response.code);
  EXPECT_NE(std::string::npos, not_a_mesh.response.message.find("not_a_mesh"))
      << not_a_mesh.response.message;
  pom::Reconstruct unknown;
  unknown.request.organ = "spleen";
  unknown.request.mesh = icosphere(kSphereRadius, centre);
  unknown = call("reconstruct", unknown);
  EXPECT_EQ(pom::StatusCode::NOT_FOUND, unknown.response.code);
  EXPECT_NE(std::string::npos, unknown.response.message.find("spleen"));

  // The previous model is still the one published.
  auto c = cloud.waitFor(ros::Time::now(), 30.0);
  ASSERT_TRUE(c);
  const CloudStats st = cloudStats(*c, blob, centre);
  EXPECT_EQ(good.response.report.particles, st.organ_points);
  EXPECT_LE(st.max_dist, kSphereRadius + 1e-6);
  EXPECT_EQ(pom::StatusCode::OK, call<pom::Trigger>("resume").response.code);
}

TEST_F(NodeTest, RespirationMovesTheObstacleAndTheSurfaceFollows) {
  Latest<pom::OrganSurfaceArray> surfaces(nh_, kNode + "surfaces");
  Latest<pom::OrganStateArray> state(nh_, kNode + "state");
  ros::Publisher pub = nh_.advertise<pom::RespirationSample>(kNode + "respiration_signal", 10);
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(10.0);
  while (pub.getNumSubscribers() == 0 && ros::WallTime::now() < deadline) {
    ros::WallDuration(0.01).sleep();
  }
  ASSERT_GT(pub.getNumSubscribers(), 0u);
  auto send = [&](double a) {
    pom::RespirationSample s;
    s.header.stamp = ros::Time::now();
    s.amplitude = a;
    pub.publish(s);
    return s.header.stamp;
  };
  // Exhale, settled: the state reflects the sample.
  ros::Time stamp = send(0.0);
  ASSERT_TRUE(state.waitFor(stamp, 30.0, [&](const pom::OrganStateArray& s) {
    return s.respiration_stamp >= stamp && std::abs(s.respiration_amplitude) < 1e-9;
  }));
  auto before = surfaces.waitFor(ros::Time::now(), 30.0);
  ASSERT_TRUE(before);
  const double z0 = surfaceMinZ(*before, "liver");
  ASSERT_TRUE(std::isfinite(z0));
  // Inhale, as a breathing surrogate does it: a smooth ramp from 0 to 1 in 2 s (20 samples/s).
  // The plate under the liver rises by `travel` (10 mm); the liver's lowest point follows.
  for (int k = 1; k <= 40; ++k) {
    const double u = k / 40.0;
    stamp = send(0.5 - 0.5 * std::cos(M_PI * u));
    ros::WallDuration(0.05).sleep();  // the sample rate of the surrogate, not a wait for a result
  }
  auto after = surfaces.waitFor(stamp, 40.0, [&](const pom::OrganSurfaceArray& a) {
    return surfaceMinZ(a, "liver") > z0 + 0.005;
  });
  ASSERT_TRUE(after) << "the liver's surface did not rise by 5 mm (from z = " << z0 << ")";
  // ... and the obstacle moved with it.
  auto s = state.waitFor(
      stamp, 10.0, [&](const pom::OrganStateArray& m) { return m.respiration_amplitude > 0.99; });
  ASSERT_TRUE(s);
}

TEST_F(NodeTest, ServicesAnswerACodeAndAMessage) {
  auto info = call<pom::GetModelInfo>("get_model_info");
  EXPECT_EQ(pom::StatusCode::OK, info.response.code);
  EXPECT_EQ(2u, info.response.states.size());
  EXPECT_EQ(2u, info.response.reports.size());
  EXPECT_EQ((std::vector<std::string>{"plate"}), info.response.obstacles);
  EXPECT_GT(info.response.dt, 0.0);
  pom::GetModelInfo one;
  one.request.organ = "liver";
  one = call("get_model_info", one);
  ASSERT_EQ(1u, one.response.states.size());
  EXPECT_EQ("liver", one.response.states[0].name);
  one.request.organ = "spleen";
  EXPECT_EQ(pom::StatusCode::NOT_FOUND, call("get_model_info", one).response.code);

  pom::SetRespiration resp;
  resp.request.driver_yaml = "{model: lujan, period: 4.0, n: 9}";  // n out of range
  resp = call("set_respiration", resp);
  EXPECT_EQ(pom::StatusCode::CONFIG_ERROR, resp.response.code) << resp.response.message;
  EXPECT_NE(std::string::npos, resp.response.message.find("n")) << resp.response.message;
  resp.request.driver_yaml = "{model: live}";
  EXPECT_EQ(pom::StatusCode::OK, call("set_respiration", resp).response.code);

  pom::SetObstacleMotion motion;
  motion.request.obstacle = "no_such_obstacle";
  motion.request.motion_yaml = "{type: static}";
  motion = call("set_obstacle_motion", motion);
  EXPECT_EQ(pom::StatusCode::NOT_FOUND, motion.response.code) << motion.response.message;
  motion.request.obstacle = "plate";
  motion.request.motion_yaml =
      "{type: respiration, direction: [0, 0, 1], travel: 0.01, colour: red}";
  motion = call("set_obstacle_motion", motion);
  EXPECT_EQ(pom::StatusCode::CONFIG_ERROR, motion.response.code) << motion.response.message;
  EXPECT_NE(std::string::npos, motion.response.message.find("colour")) << motion.response.message;
  motion.request.motion_yaml = "{type: respiration, direction: [0, 0, 1], travel: 0.01}";
  EXPECT_EQ(pom::StatusCode::OK, call("set_obstacle_motion", motion).response.code);

  pom::AddParticles add;
  add.request.organ = "liver";
  add.request.where.x = std::nan("");
  add.request.region_radius = 0.01;
  add.request.count = 5;
  add = call("add_particles", add);
  EXPECT_EQ(pom::StatusCode::INVALID_ARGUMENT, add.response.code);
  EXPECT_NE(std::string::npos, add.response.message.find("where")) << add.response.message;
  add.request.where.x = 0.0;
  add.request.count = 0;
  EXPECT_EQ(pom::StatusCode::INVALID_ARGUMENT, call("add_particles", add).response.code);

  pom::SaveModel save;
  save.request.path = "/tmp/organ_model_node_test.pom";  // no allowed model directory configured
  save = call("save_model", save);
  EXPECT_EQ(pom::StatusCode::ACCESS_DENIED, save.response.code) << save.response.message;
  pom::LoadModel load;
  load.request.path = "package://particle_organ_model/test/ros/not_a_mesh.stl";
  load = call("load_model", load);
  EXPECT_NE(pom::StatusCode::OK, load.response.code);
  EXPECT_FALSE(load.response.message.empty());

  Latest<visualization_msgs::MarkerArray> markers(nh_, kNode + "markers");
  ASSERT_TRUE(markers.waitFor(ros::Time(0), 30.0));  // connected
  const ros::Time before_reset = ros::Time::now();
  const auto reset = call<pom::Reset>("reset");
  EXPECT_EQ(pom::StatusCode::OK, reset.response.code) << reset.response.message;
  // The first markers after a reset start with DELETEALL.
  auto m = markers.waitFor(before_reset, 30.0, [](const visualization_msgs::MarkerArray& a) {
    return !a.markers.empty() && a.markers.front().action == visualization_msgs::Marker::DELETEALL;
  });
  EXPECT_TRUE(m);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "organ_model_node_test");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int r = RUN_ALL_TESTS();
  ros::shutdown();
  return r;
}
