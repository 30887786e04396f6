// rostest of launch/phantom.launch (test/ros/phantom_launch.test): the node comes up with the
// phantom's patient config (config/patients/phantom.yaml) and publishes, for every organ of it,
// finite particles, a surface and a state; the model info lists the config's obstacles; and the
// phantom breathes (the right hemidiaphragm descends with the respiration amplitude).
// Waiting is for a condition, bounded by a timeout; the .test file has a time limit on top.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <visualization_msgs/MarkerArray.h>

#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "node_probe.hpp"
#include "particle_organ_model/GetModelInfo.h"
#include "particle_organ_model/OrganStateArray.h"
#include "particle_organ_model/OrganSurfaceArray.h"
#include "particle_organ_model/ReconstructionReport.h"
#include "particle_organ_model/StatusCode.h"

namespace pom = particle_organ_model;
using node_probe::Latest;

namespace {

const std::string kNode = "/organ_model";
// config/patients/phantom.yaml, in its order.
const std::vector<std::string> kOrgans = {"right_lung", "left_lung", "liver", "body"};
const std::vector<std::string> kObstacles = {
    "chest_wall",         "diaphragm_right", "diaphragm_left", "abdomen", "stomach",
    "abdominal_contents", "heart",           "mediastinum",    "spine",   "couch"};
// [m] diaphragm_right's pose at end-exhale: a shape obstacle posed at the centre of its bounds
// (organ_tool phantom --print); its respiration driver moves it by -travel x a(t) along z.
const double kDiaphragmRestZ = -0.052;
const double kDiaphragmTravel = 0.015;  // [m] inferior travel at amplitude 1

/// z of the label of obstacle `name` (its pose's translation; phantom_launch.test sets
/// ~marker_obstacle_labels), NaN when not drawn.
double obstacleZ(const visualization_msgs::MarkerArray& a, const std::string& name) {
  for (const auto& m : a.markers) {
    if (m.ns == "obstacles" && m.type == visualization_msgs::Marker::TEXT_VIEW_FACING &&
        m.text == name) {
      return m.pose.position.z;
    }
  }
  return std::nan("");
}

}  // namespace

TEST(PhantomLaunch, TheNodeComesUpWithThePhantomAndPublishesEveryOrgan) {
  ros::NodeHandle nh;
  // The start reconstructs the four organs (fill: reconstruct) before the services come up.
  ASSERT_TRUE(ros::service::waitForService(kNode + "/get_model_info", ros::Duration(600.0)));
  node_probe::NonFiniteWatch watch(nh, {kNode});
  Latest<pom::OrganStateArray> state(nh, kNode + "/state");
  Latest<pom::OrganSurfaceArray> surfaces(nh, kNode + "/surfaces");
  Latest<sensor_msgs::PointCloud2> cloud(nh, kNode + "/particles");
  Latest<visualization_msgs::MarkerArray> markers(nh, kNode + "/markers");
  Latest<pom::ReconstructionReport> reports(nh, kNode + "/reconstruction_reports");

  const auto info = node_probe::call<pom::GetModelInfo>(kNode, "get_model_info");
  ASSERT_EQ(pom::StatusCode::OK, info.response.code) << info.response.message;
  EXPECT_EQ(kObstacles, info.response.obstacles);
  EXPECT_DOUBLE_EQ(4.0e-3, info.response.dt);  // integrator.dt of phantom.yaml
  ASSERT_EQ(kOrgans.size(), info.response.states.size());
  ASSERT_EQ(kOrgans.size(), info.response.reports.size());

  auto s = state.waitFor(ros::Time(0), 60.0);
  ASSERT_TRUE(s);
  EXPECT_EQ("patient", s->header.frame_id);
  ASSERT_EQ(kOrgans.size(), s->organs.size());
  std::map<std::string, std::size_t> particles;  // constant: the phantom has no filling events
  for (std::size_t i = 0; i < kOrgans.size(); ++i) {
    const auto& o = s->organs[i];
    EXPECT_EQ(kOrgans[i], o.name);
    EXPECT_GT(o.particles, 50u) << o.name;
    EXPECT_GT(o.volume, 0.0) << o.name;
    EXPECT_GT(o.rest_volume, 0.0) << o.name;
    particles[o.name] = o.particles;
  }

  // The cloud: x y z radius organ layer zone, `organ` indexing the state's organs.
  auto c = cloud.waitFor(s->header.stamp, 30.0);
  ASSERT_TRUE(c);
  std::map<int, std::size_t> per_organ;
  sensor_msgs::PointCloud2ConstIterator<float> x(*c, "x"), r(*c, "radius");
  sensor_msgs::PointCloud2ConstIterator<int32_t> organ(*c, "organ");
  for (std::size_t i = 0; i < c->width * c->height; ++i, ++x, ++r, ++organ) {
    ++per_organ[*organ];
    EXPECT_GT(*r, 0.0f);
  }
  ASSERT_EQ(kOrgans.size(), per_organ.size());
  for (std::size_t i = 0; i < kOrgans.size(); ++i) {
    EXPECT_EQ(particles[kOrgans[i]], per_organ[static_cast<int>(i)]) << kOrgans[i];
  }

  // A closed surface per organ with its volume.
  auto surf = surfaces.waitFor(ros::Time(0), 30.0);
  ASSERT_TRUE(surf);
  ASSERT_EQ(kOrgans.size(), surf->surfaces.size());
  for (std::size_t i = 0; i < kOrgans.size(); ++i) {
    const auto& m = surf->surfaces[i];
    EXPECT_EQ(kOrgans[i], m.name);
    EXPECT_GT(m.mesh.triangles.size(), 20u) << m.name;
    EXPECT_GT(m.volume, 0.0) << m.name;
  }

  // The markers draw every organ and the obstacles.
  auto mk = markers.waitFor(ros::Time(0), 30.0);
  ASSERT_TRUE(mk);
  std::set<std::string> ns;
  for (const auto& m : mk->markers) ns.insert(m.ns);
  for (const auto& o : kOrgans) EXPECT_TRUE(ns.count("organ/" + o)) << o;
  EXPECT_TRUE(ns.count("obstacles"));

  // Every organ's report of the start's reconstruction through ~get_model_info; the latched topic
  // gives a late subscriber the latest one (roscpp latches one message): the last organ's.
  for (std::size_t i = 0; i < kOrgans.size(); ++i) {
    EXPECT_EQ(kOrgans[i], info.response.reports[i].organ);
    EXPECT_GT(info.response.reports[i].particles, 50u) << kOrgans[i];
    EXPECT_EQ(particles[kOrgans[i]], info.response.reports[i].particles) << kOrgans[i];
  }
  const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(30.0);
  while (reports.received() == 0 && ros::WallTime::now() < until) ros::WallDuration(0.01).sleep();
  ASSERT_TRUE(reports.get());
  EXPECT_EQ(kOrgans.back(), reports.get()->organ);

  // It breathes: at an amplitude above 0.5 the right hemidiaphragm is at least 7.5 mm below its
  // rest pose (the config's travel times the amplitude), and the state follows the Lujan signal.
  auto inhale = state.waitFor(ros::Time(0), 120.0, [](const pom::OrganStateArray& a) {
    return a.respiration_amplitude > 0.5;
  });
  ASSERT_TRUE(inhale) << "the phantom did not reach an amplitude of 0.5";
  EXPECT_LE(inhale->respiration_amplitude, 1.0 + 1e-9);
  auto low = markers.waitFor(ros::Time(0), 60.0, [](const visualization_msgs::MarkerArray& a) {
    return obstacleZ(a, "diaphragm_right") < kDiaphragmRestZ - 0.5 * kDiaphragmTravel;
  });
  EXPECT_TRUE(low) << "the right hemidiaphragm did not descend by 7.5 mm";
  if (low) {
    EXPECT_GE(obstacleZ(*low, "diaphragm_right"), kDiaphragmRestZ - kDiaphragmTravel - 1e-9);
  }

  // Every float of every message received was finite, on every topic of the node.
  for (const char* topic : {"state", "surfaces", "particles", "markers"}) {
    EXPECT_GT(watch.counts()[kNode + "/" + topic], 0u) << topic;
  }
  const auto bad = watch.violations();
  EXPECT_TRUE(bad.empty()) << bad.size() << " non-finite values, first: " << bad.front();
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "phantom_launch_test");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int r = RUN_ALL_TESTS();
  ros::shutdown();
  return r;
}
