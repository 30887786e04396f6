// rostest of the planning outputs (test/ros/node_targets.test): ~targets and
// ~compute_motion_envelope on a ball drifting at v = (10, 0, 0) mm/s from the origin
// (node_targets.yaml), so that every figure has a closed form: the tumour's centroid is v t at
// simulated time t, its velocity v, its volume that of the 1 mm polygonisation of an 8 mm sphere;
// the envelope of a window W is a capsule of length |v| W. Bad requests answer their codes and
// leave the simulation going.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <cmath>
#include <string>

#include "node_probe.hpp"
#include "particle_organ_model/ComputeMotionEnvelope.h"
#include "particle_organ_model/StatusCode.h"
#include "particle_organ_model/TargetArray.h"

namespace pom = particle_organ_model;
using node_probe::Latest;

namespace {

const std::string kNode = "/organ_model";
const double kV = 0.01;   // [m/s] drift along x
const double kR = 0.008;  // [m] tumour radius

pom::ComputeMotionEnvelope envelope(const std::string& target, int cycles, double window,
                                    double voxel) {
  pom::ComputeMotionEnvelope srv;
  srv.request.target = target;
  srv.request.cycles = cycles;
  srv.request.window = window;
  srv.request.voxel = voxel;
  srv.request.sample_interval = 0.02;
  return node_probe::call(kNode, "compute_motion_envelope", srv);
}

}  // namespace

TEST(NodeTargets, TargetsFollowTheDriftExactly) {
  ros::NodeHandle nh;
  Latest<pom::TargetArray> targets(nh, kNode + "/targets");
  const auto m = targets.waitFor(ros::Time(0), 60.0, [](const pom::TargetArray& a) {
    return a.targets.size() == 2 && a.targets[0].sim_time > 0.1;
  });
  ASSERT_TRUE(m) << "no ~targets message";
  EXPECT_EQ(m->horizon, 0.0);
  EXPECT_EQ(m->header.frame_id, "patient");
  const pom::TargetState& gtv = m->targets[0];
  const pom::TargetState& marks = m->targets[1];
  EXPECT_EQ(gtv.name, "GTV");
  EXPECT_EQ(gtv.organ, "ball");
  EXPECT_EQ(marks.name, "marks");
  EXPECT_EQ(marks.organ, "ball");
  EXPECT_EQ(gtv.stamp, m->header.stamp);
  const double t = gtv.sim_time;
  EXPECT_NEAR(gtv.centroid.x, kV * t, 1e-4);  // the polygonised sphere's centroid, within 0.1 mm
  EXPECT_NEAR(gtv.centroid.y, 0.0, 1e-4);
  EXPECT_NEAR(gtv.centroid.z, 0.0, 1e-4);
  EXPECT_NEAR(gtv.velocity.x, kV, 1e-9);
  EXPECT_NEAR(gtv.velocity.y, 0.0, 1e-9);
  EXPECT_NEAR(gtv.velocity.z, 0.0, 1e-9);
  const double v = 4.0 / 3.0 * M_PI * kR * kR * kR;
  EXPECT_LT(gtv.volume, v);  // inscribed polygonisation
  EXPECT_GT(gtv.volume, 0.97 * v);
  EXPECT_TRUE(gtv.has_surface);
  EXPECT_GT(gtv.surface.triangles.size(), 100u);
  // Point target: the mean of (4, 0, 0) mm and (-4, 2, 0) mm, moved by v t, no volume.
  EXPECT_FALSE(marks.has_surface);
  EXPECT_EQ(marks.volume, 0.0);
  EXPECT_NEAR(marks.centroid.x, kV * marks.sim_time, 1e-9);
  EXPECT_NEAR(marks.centroid.y, 0.001, 1e-9);
  EXPECT_NEAR(marks.velocity.x, kV, 1e-9);
  // A later message: the centroid has moved by v dt.
  const auto later = targets.waitFor(m->header.stamp, 30.0, [&](const pom::TargetArray& a) {
    return a.targets.size() == 2 && a.targets[1].sim_time > marks.sim_time + 0.2;
  });
  ASSERT_TRUE(later);
  EXPECT_NEAR(later->targets[1].centroid.x - marks.centroid.x,
              kV * (later->targets[1].sim_time - marks.sim_time), 1e-9);
}

TEST(NodeTargets, EnvelopeOfTheDriftIsACapsule) {
  ros::NodeHandle nh;
  Latest<pom::TargetArray> targets(nh, kNode + "/targets");
  ASSERT_TRUE(targets.waitFor(ros::Time(0), 60.0));
  const double window = 0.4, length = kV * window;
  const pom::ComputeMotionEnvelope e = envelope("GTV", 0, window, 0.001);
  ASSERT_EQ(e.response.code, pom::StatusCode::OK) << e.response.message;
  EXPECT_NEAR(e.response.window, window, 1e-9);
  EXPECT_EQ(e.response.samples, 21u);
  EXPECT_NEAR(e.response.peak_to_peak.x, length, 1e-4);
  EXPECT_NEAR(e.response.peak_to_peak.y, 0.0, 1e-9);
  EXPECT_NEAR(e.response.excursion_min.x, kV * e.response.start_time, 1e-4);
  EXPECT_NEAR(e.response.mid_ventilation.x, kV * e.response.start_time + 0.5 * length, 1e-4);
  // A capsule of the 8 mm sphere and the drift's length, within one voxel layer.
  const double cap = 4.0 / 3.0 * M_PI * std::pow(kR, 3) + M_PI * kR * kR * length;
  const double layer = (4.0 * M_PI * kR * kR + 2.0 * M_PI * kR * length) * 0.001;
  EXPECT_NEAR(e.response.itv_volume, cap, layer);
  EXPECT_GT(e.response.itv.triangles.size(), 100u);
  ASSERT_EQ(e.response.phase_bin_centroids.size(), 10u);
  ASSERT_EQ(e.response.phase_bin_samples.size(), 10u);
  for (int b = 1; b < 10; ++b)  // no periodic driver: the bins are in time order
    EXPECT_GT(e.response.phase_bin_centroids[b].x, e.response.phase_bin_centroids[b - 1].x);
  EXPECT_EQ(e.response.histogram_x.size(), 20u);
}

TEST(NodeTargets, BadEnvelopeRequestsAnswerTheirCodesAndTheSimulationGoesOn) {
  ros::NodeHandle nh;
  Latest<pom::TargetArray> targets(nh, kNode + "/targets");
  const auto before = targets.waitFor(ros::Time(0), 60.0);
  ASSERT_TRUE(before);
  auto e = envelope("CTV", 0, 0.2, 0.001);
  EXPECT_EQ(e.response.code, pom::StatusCode::NOT_FOUND);
  EXPECT_EQ(e.response.message, "NOT_FOUND: unknown target 'CTV' (targets: GTV, marks)");
  e = envelope("GTV", 0, 0.2, 0.0);
  EXPECT_EQ(e.response.code, pom::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(e.response.message.rfind("INVALID_ARGUMENT: voxel must be > 0", 0), 0u)
      << e.response.message;
  e = envelope("GTV", 0, 0.2, -0.001);
  EXPECT_EQ(e.response.code, pom::StatusCode::INVALID_ARGUMENT);
  e = envelope("GTV", 0, 0.2, 1e-5);
  EXPECT_EQ(e.response.code, pom::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(e.response.message.find("EnvelopeOptions.voxel"), std::string::npos);
  e = envelope("GTV", 0, 601.0, 0.001);
  EXPECT_EQ(e.response.code, pom::StatusCode::LIMIT_EXCEEDED);
  EXPECT_EQ(e.response.message, "LIMIT_EXCEEDED: envelope: window 601 s is longer than 600 s");
  e = envelope("GTV", 2, 0.0, 0.001);  // cycles without a periodic driver
  EXPECT_EQ(e.response.code, pom::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(e.response.message.find("cycles need a periodic motion"), std::string::npos);
  // The simulation went on, untouched: the drift is still exact.
  const auto after = targets.waitFor(before->header.stamp, 30.0, [&](const pom::TargetArray& a) {
    return a.targets.size() == 2 && a.targets[1].sim_time > before->targets[1].sim_time;
  });
  ASSERT_TRUE(after);
  EXPECT_NEAR(after->targets[1].centroid.x, kV * after->targets[1].sim_time, 1e-9);
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "organ_model_node_targets_test");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int r = RUN_ALL_TESTS();
  ros::shutdown();
  return r;
}
