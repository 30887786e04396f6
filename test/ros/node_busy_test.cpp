// BUSY, and the other organs published during a long reconstruction (test/ros/node_busy.test).
// Deterministic without any timing: the node is started with ~test_hold_reconstructions, so a
// reconstruction, once marked busy (listed in ~state's `reconstructing`), waits until the test
// calls ~test/release_reconstructions. While it waits, it is in progress by construction.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include <algorithm>
#include <future>
#include <map>
#include <string>

#include "node_probe.hpp"
#include "particle_organ_model/GetModelInfo.h"
#include "particle_organ_model/OrganStateArray.h"
#include "particle_organ_model/Reconstruct.h"
#include "particle_organ_model/StatusCode.h"
#include "particle_organ_model/Trigger.h"

namespace pom = particle_organ_model;
using node_probe::call;
using node_probe::Latest;

namespace {

const std::string kNode = "/organ_model";

bool reconstructing(const pom::OrganStateArray& s, const std::string& organ) {
  return std::find(s.reconstructing.begin(), s.reconstructing.end(), organ) !=
         s.reconstructing.end();
}

/// Points per organ index in a published cloud.
std::map<int, std::size_t> pointsPerOrgan(const sensor_msgs::PointCloud2& c) {
  std::map<int, std::size_t> n;
  sensor_msgs::PointCloud2ConstIterator<int32_t> o(c, "organ");
  for (std::size_t i = 0; i < static_cast<std::size_t>(c.width) * c.height; ++i, ++o) ++n[*o];
  return n;
}

pom::Reconstruct::Response reconstructBlob() {
  pom::Reconstruct r;
  r.request.organ = "blob";  // its configured boundary and layers
  return call(kNode, "reconstruct", r).response;
}

std::future<pom::Reconstruct::Response> startReconstruction() {
  return std::async(std::launch::async, reconstructBlob);
}

TEST(NodeBusy, SecondReconstructIsBusyAndTheOthersArePublished) {
  ros::NodeHandle nh;
  Latest<pom::OrganStateArray> state(nh, kNode + "/state");
  Latest<sensor_msgs::PointCloud2> cloud(nh, kNode + "/particles");
  auto s0 = state.waitFor(ros::Time(0), 60.0);
  ASSERT_TRUE(s0);
  node_probe::NonFiniteWatch watch(nh, {kNode});  // the node has advertised everything by now
  ASSERT_EQ(2u, s0->organs.size());
  ASSERT_EQ("blob", s0->organs[0].name);
  ASSERT_EQ("kidney", s0->organs[1].name);
  EXPECT_TRUE(s0->reconstructing.empty());
  const std::size_t kidney_particles = s0->organs[1].particles;
  ASSERT_GT(kidney_particles, 0u);

  // 1. A reconstruction of blob starts and is held.
  auto first = startReconstruction();
  auto busy = state.waitFor(s0->header.stamp, 60.0, [](const pom::OrganStateArray& s) {
    return reconstructing(s, "blob");
  });
  ASSERT_TRUE(busy) << "~state never listed blob as being reconstructed";
  EXPECT_EQ(std::future_status::timeout, first.wait_for(std::chrono::seconds(0)))
      << "the held reconstruction answered before its release";

  // 2. A second one of the same organ answers BUSY at once, naming the organ.
  const auto second = reconstructBlob();
  EXPECT_EQ(pom::StatusCode::BUSY, second.code) << second.message;
  EXPECT_NE(std::string::npos, second.message.find("'blob' is already being reconstructed"))
      << second.message;
  // The other services answer meanwhile.
  const auto info = call<pom::GetModelInfo>(kNode, "get_model_info");
  EXPECT_EQ(pom::StatusCode::OK, info.response.code) << info.response.message;

  // 3. While it is held, the simulation goes on and every organ keeps being published: three
  // states with increasing simulated time, each taken while blob was still being reconstructed,
  // and a cloud after them with kidney's particles.
  ros::Time after = busy->header.stamp;
  double sim_time = busy->sim_time;
  for (int k = 0; k < 3; ++k) {
    auto s = state.waitFor(after, 30.0,
                           [&](const pom::OrganStateArray& m) { return m.sim_time > sim_time; });
    ASSERT_TRUE(s) << "no new state with a later simulated time while blob was held";
    EXPECT_TRUE(reconstructing(*s, "blob")) << "blob is no longer being reconstructed";
    ASSERT_EQ(2u, s->organs.size());
    EXPECT_EQ(kidney_particles, s->organs[1].particles);
    after = s->header.stamp;
    sim_time = s->sim_time;
  }
  auto c = cloud.waitFor(after, 30.0);
  ASSERT_TRUE(c) << "~particles not published while blob was held";
  EXPECT_EQ(kidney_particles, pointsPerOrgan(*c)[1]);
  EXPECT_EQ(std::future_status::timeout, first.wait_for(std::chrono::seconds(0)));

  // 4. Released: the first one answers OK; blob is no longer busy.
  const auto rel = call<pom::Trigger>(kNode, "test/release_reconstructions");
  EXPECT_EQ(pom::StatusCode::OK, rel.response.code) << rel.response.message;
  const auto done = first.get();
  EXPECT_EQ(pom::StatusCode::OK, done.code) << done.message;
  EXPECT_GT(done.report.particles, 0u);
  auto idle = state.waitFor(after, 30.0,
                            [](const pom::OrganStateArray& s) { return s.reconstructing.empty(); });
  ASSERT_TRUE(idle);
  EXPECT_EQ(done.report.particles, idle->organs[0].particles);

  // 5. A new reconstruction after the first is not BUSY (held, released, OK).
  auto third = startReconstruction();
  ASSERT_TRUE(state.waitFor(idle->header.stamp, 60.0, [](const pom::OrganStateArray& s) {
    return reconstructing(s, "blob");
  }));
  EXPECT_EQ(pom::StatusCode::OK,
            call<pom::Trigger>(kNode, "test/release_reconstructions").response.code);
  const auto again = third.get();
  EXPECT_EQ(pom::StatusCode::OK, again.code) << again.message;
  EXPECT_EQ(done.report.particles, again.report.particles);  // same config, same seed

  // Nothing published was NaN.
  ASSERT_TRUE(cloud.waitFor(ros::Time::now(), 30.0));
  for (const auto& b : watch.violations()) ADD_FAILURE() << b;
  std::size_t total = 0;
  for (const auto& [t, k] : watch.counts()) total += k;
  EXPECT_GT(total, 10u);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "node_busy_test");
  ros::AsyncSpinner spinner(4);
  spinner.start();
  const int r = RUN_ALL_TESTS();
  ros::shutdown();
  return r;
}
