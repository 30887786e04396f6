// The node never runs for hours on one request and always steps (test/ros/node_reliability.test).
#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>

#include <string>

#include "node_probe.hpp"
#include "particle_organ_model/GetModelInfo.h"
#include "particle_organ_model/OrganStateArray.h"
#include "particle_organ_model/Reconstruct.h"
#include "particle_organ_model/StatusCode.h"

namespace pom = particle_organ_model;
using node_probe::call;
using node_probe::Latest;

namespace {

const std::string kNode = "/organ_model";
const std::string kBounded = "/organ_model_bounded";

std::size_t blobParticles(const std::string& node) {
  pom::GetModelInfo info;
  info.request.organ = "blob";
  info = call(node, "get_model_info", info);
  EXPECT_EQ(pom::StatusCode::OK, info.response.code) << info.response.message;
  return info.response.states.empty() ? 0 : info.response.states[0].particles;
}

pom::Reconstruct::Response reconstruct(const std::string& node, pom::Reconstruct r) {
  r.request.organ = "blob";
  return call(node, "reconstruct", r).response;
}

TEST(NodeReliability, FillFarAboveTheLimitIsRefusedWithTheEstimate) {
  // blob (a 2 cm sphere) at a precision of 0.1 um: ~1e11 particles. Before the estimate, this
  // fill started and ran for hours.
  const std::size_t before = blobParticles(kNode);
  ASSERT_GT(before, 0u);
  pom::Reconstruct r;
  r.request.precision = 1e-7;
  const ros::WallTime t0 = ros::WallTime::now();
  const auto res = reconstruct(kNode, r);
  std::cout << "refused in " << (ros::WallTime::now() - t0).toSec() << " s: " << res.message
            << "\n";
  EXPECT_EQ(pom::StatusCode::LIMIT_EXCEEDED, res.code) << res.message;
  EXPECT_NE(std::string::npos, res.message.find("an estimated ")) << res.message;
  EXPECT_NE(std::string::npos, res.message.find("above max_particles = 2000000")) << res.message;
  EXPECT_EQ(before, blobParticles(kNode));
}

TEST(NodeReliability, FillLongerThanTheBoundIsAbandoned) {
  // At 0.6 mm, blob's fill (about 8000 particles by the estimate, under ~max_particles) takes
  // seconds; organ_model_bounded abandons it after 0.3 s and keeps its model.
  const std::size_t before = blobParticles(kBounded);
  pom::Reconstruct r;
  r.request.precision = 0.0006;
  const auto res = reconstruct(kBounded, r);
  EXPECT_EQ(pom::StatusCode::LIMIT_EXCEEDED, res.code) << res.message;
  EXPECT_NE(std::string::npos, res.message.find("reconstruction of 'blob' abandoned after "))
      << res.message;
  EXPECT_NE(std::string::npos, res.message.find("above ~max_reconstruction_seconds = 0.3 s"))
      << res.message;
  EXPECT_NE(std::string::npos, res.message.find("the previous model is kept")) << res.message;
  EXPECT_EQ(before, blobParticles(kBounded));
}

TEST(NodeReliability, SurfaceFarFromTheOrganOrMostlyOpenIsRefused) {
  const std::size_t before = blobParticles(kNode);
  // A sphere of 4 mm for the 2 cm blob: 1/125 of its volume.
  pom::Reconstruct small;
  small.request.mesh = node_probe::icosphere(0.004, Eigen::Vector3d(0, 0, 0.25));
  small.request.units = "m";
  auto res = reconstruct(kNode, small);
  EXPECT_EQ(pom::StatusCode::INVALID_ARGUMENT, res.code) << res.message;
  EXPECT_NE(std::string::npos, res.message.find("times less than the configured boundary of "
                                                "'blob'"))
      << res.message;
  EXPECT_NE(std::string::npos, res.message.find("set volume_change_intended")) << res.message;
  // Said to be intended, the volume is not what refuses it (the precision does not fit).
  small.request.volume_change_intended = true;
  res = reconstruct(kNode, small);
  EXPECT_EQ(std::string::npos, res.message.find("times less than")) << res.message;
  // Three faces of a tetrahedron (the liver request of issue 18).
  pom::Reconstruct open;
  open.request.units = "m";
  open.request.volume_change_intended = true;
  for (const auto& p : {Eigen::Vector3d(0, 0, 0.24), Eigen::Vector3d(0.03, 0, 0.24),
                        Eigen::Vector3d(0, 0.03, 0.24), Eigen::Vector3d(0, 0, 0.27)}) {
    geometry_msgs::Point q;
    q.x = p.x();
    q.y = p.y();
    q.z = p.z();
    open.request.mesh.vertices.push_back(q);
  }
  for (const auto& t : {std::array<uint32_t, 3>{0, 2, 1}, std::array<uint32_t, 3>{0, 1, 3},
                        std::array<uint32_t, 3>{0, 3, 2}}) {
    shape_msgs::MeshTriangle mt;
    mt.vertex_indices = {t[0], t[1], t[2]};
    open.request.mesh.triangles.push_back(mt);
  }
  res = reconstruct(kNode, open);
  EXPECT_EQ(pom::StatusCode::MESH_DEFECT, res.code) << res.message;
  EXPECT_NE(std::string::npos, res.message.find("is mostly open: 3 of its 6 edges")) << res.message;
  EXPECT_EQ(before, blobParticles(kNode));
}

TEST(NodeReliability, OrganInsideAnotherIsRolledBackAndTimeGoesOn) {
  ros::NodeHandle nh;
  Latest<pom::OrganStateArray> state(nh, kNode + "/state");
  Latest<diagnostic_msgs::DiagnosticArray> diagnostics(nh, "/diagnostics");
  Latest<rosgraph_msgs::Log> log(nh, "/rosout");
  auto s0 = state.waitFor(ros::Time(0), 60.0);
  ASSERT_TRUE(s0);
  const std::size_t before = blobParticles(kNode);
  // blob reconstructed exactly where kidney is (same centre and size): their particles overlap.
  pom::Reconstruct inside;
  inside.request.mesh = node_probe::icosphere(0.015, Eigen::Vector3d(0.1, 0, 0.25), 3);
  inside.request.units = "m";
  const auto res = reconstruct(kNode, inside);
  ASSERT_EQ(pom::StatusCode::OK, res.code) << res.message;
  // The World refuses its steps, then recovers: blob rolled back, reported on /diagnostics as
  // ERROR and in the log, and the simulated time goes on.
  const auto error = diagnostics.waitFor(ros::Time(0), 60.0, [](const auto& d) {
    for (const auto& s : d.status) {
      if (s.level == diagnostic_msgs::DiagnosticStatus::ERROR &&
          s.message.find("POM_WORLD_RECOVERED") != std::string::npos) {
        return true;
      }
    }
    return false;
  });
  ASSERT_TRUE(error) << "no ERROR with POM_WORLD_RECOVERED on /diagnostics";
  std::string message;
  for (const auto& s : error->status) {
    if (s.level == diagnostic_msgs::DiagnosticStatus::ERROR) message = s.message;
  }
  std::cout << message << "\n";
  EXPECT_NE(std::string::npos, message.find("10 steps refused in a row")) << message;
  EXPECT_NE(std::string::npos, message.find("organ 'blob' rolled back to its previous model"))
      << message;
  EXPECT_TRUE(log.waitFor(ros::Time(0), 10.0, [](const rosgraph_msgs::Log& l) {
    return l.level == rosgraph_msgs::Log::ERROR && l.msg.rfind("POM_WORLD_RECOVERED: ", 0) == 0;
  })) << "no POM_WORLD_RECOVERED log line";
  EXPECT_EQ(before, blobParticles(kNode));
  auto a = state.waitFor(error->header.stamp, 30.0);
  ASSERT_TRUE(a);
  auto b = state.waitFor(a->header.stamp, 30.0,
                         [&](const pom::OrganStateArray& s) { return s.sim_time > a->sim_time; });
  ASSERT_TRUE(b) << "the simulated time stopped at " << a->sim_time << " s";
  auto c = state.waitFor(b->header.stamp, 30.0,
                         [&](const pom::OrganStateArray& s) { return s.sim_time > b->sim_time; });
  ASSERT_TRUE(c) << "the simulated time stopped at " << b->sim_time << " s";
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "node_reliability_test");
  ros::AsyncSpinner spinner(4);
  spinner.start();
  const int r = RUN_ALL_TESTS();
  ros::shutdown();
  return r;
}
