// Conversions between core types and messages (no ROS master needed).
#include "particle_organ_model/ros/msg_conversion.hpp"

#include <gtest/gtest.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include <cmath>
#include <limits>

#include "particle_organ_model/StatusCode.h"
#include "particle_organ_model/ros/constants.hpp"

namespace pom = particle_organ_model;
namespace pom_ros = particle_organ_model_ros;
namespace core = particle_organ_model::core;
using pom_ros::fromMessage;
using pom_ros::toMessage;

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

// A unit cube [0,1]^3, outward oriented: volume 1.
core::TriangleMesh cube() {
  core::TriangleMesh m;
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                 {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

template <typename F>
core::ErrorCode codeOf(F&& f) {
  try {
    f();
  } catch (const core::Error& e) {
    return e.code();
  }
  return core::ErrorCode::kOk;
}

template <typename F>
std::string messageOf(F&& f) {
  try {
    f();
  } catch (const core::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(MsgConversion, StatusCodesEqualErrorCodes) {
  EXPECT_EQ(pom::StatusCode::OK, pom_ros::toStatusCode(core::ErrorCode::kOk));
  EXPECT_EQ(pom::StatusCode::INVALID_ARGUMENT,
            pom_ros::toStatusCode(core::ErrorCode::kInvalidArgument));
  EXPECT_EQ(pom::StatusCode::FILE_NOT_FOUND, pom_ros::toStatusCode(core::ErrorCode::kFileNotFound));
  EXPECT_EQ(pom::StatusCode::ACCESS_DENIED, pom_ros::toStatusCode(core::ErrorCode::kAccessDenied));
  EXPECT_EQ(pom::StatusCode::PARSE_ERROR, pom_ros::toStatusCode(core::ErrorCode::kParseError));
  EXPECT_EQ(pom::StatusCode::MESH_DEFECT, pom_ros::toStatusCode(core::ErrorCode::kMeshDefect));
  EXPECT_EQ(pom::StatusCode::LIMIT_EXCEEDED,
            pom_ros::toStatusCode(core::ErrorCode::kLimitExceeded));
  EXPECT_EQ(pom::StatusCode::NUMERICAL_ERROR,
            pom_ros::toStatusCode(core::ErrorCode::kNumericalError));
  EXPECT_EQ(pom::StatusCode::BUSY, pom_ros::toStatusCode(core::ErrorCode::kBusy));
  EXPECT_EQ(pom::StatusCode::CONFIG_ERROR, pom_ros::toStatusCode(core::ErrorCode::kConfigError));
  EXPECT_EQ(pom::StatusCode::NOT_FOUND, pom_ros::toStatusCode(core::ErrorCode::kNotFound));
  EXPECT_EQ(pom::StatusCode::CANCELLED, pom_ros::toStatusCode(core::ErrorCode::kCancelled));
  EXPECT_EQ(pom::StatusCode::INTERNAL, pom_ros::toStatusCode(core::ErrorCode::kInternal));
}

TEST(MsgConversion, Units) {
  EXPECT_DOUBLE_EQ(1.0, pom_ros::unitScale("m"));
  EXPECT_DOUBLE_EQ(0.01, pom_ros::unitScale("cm"));
  EXPECT_DOUBLE_EQ(0.001, pom_ros::unitScale("mm"));
  EXPECT_DOUBLE_EQ(0.001, pom_ros::unitScale("", 0.001));
  EXPECT_EQ(core::ErrorCode::kInvalidArgument, codeOf([] { pom_ros::unitScale("inch"); }));
  EXPECT_NE(std::string::npos, messageOf([] { pom_ros::unitScale("inch"); }).find("inch"));
}

TEST(MsgConversion, MeshRoundTripIsExact) {
  const core::TriangleMesh m = cube();
  const shape_msgs::Mesh msg = toMessage(m);
  ASSERT_EQ(8u, msg.vertices.size());
  ASSERT_EQ(12u, msg.triangles.size());
  const core::TriangleMesh back = fromMessage(msg);
  ASSERT_EQ(m.vertices.size(), back.vertices.size());
  for (std::size_t i = 0; i < m.vertices.size(); ++i) EXPECT_EQ(m.vertices[i], back.vertices[i]);
  EXPECT_EQ(m.triangles, back.triangles);
  EXPECT_NEAR(1.0, pom_ros::enclosedVolume(back), 1e-15);
}

TEST(MsgConversion, MeshScaleFromUnits) {
  pom::NamedMesh msg;
  msg.name = "liver";
  msg.mesh = toMessage(cube());
  msg.units = "mm";
  const core::NamedMesh m = fromMessage(msg);
  EXPECT_EQ("liver", m.name);
  EXPECT_NEAR(1e-9, pom_ros::enclosedVolume(m.mesh), 1e-24);
  EXPECT_DOUBLE_EQ(0.001, m.mesh.vertices[7].x());
  msg.name.clear();
  EXPECT_EQ(core::ErrorCode::kInvalidArgument, codeOf([&] { fromMessage(msg); }));
}

TEST(MsgConversion, MeshWithNaNOrBadIndexIsRefusedNamingTheDefect) {
  shape_msgs::Mesh msg = toMessage(cube());
  msg.vertices[5].y = kNaN;
  EXPECT_EQ(core::ErrorCode::kInvalidArgument, codeOf([&] { fromMessage(msg); }));
  EXPECT_NE(std::string::npos, messageOf([&] { fromMessage(msg); }).find("vertices[5]"));
  msg = toMessage(cube());
  msg.vertices[2].z = kInf;
  EXPECT_EQ(core::ErrorCode::kInvalidArgument, codeOf([&] { fromMessage(msg); }));
  msg = toMessage(cube());
  msg.triangles[7].vertex_indices[1] = 8;
  EXPECT_NE(std::string::npos, messageOf([&] { fromMessage(msg); }).find("triangles[7]"));
  EXPECT_EQ(core::ErrorCode::kInvalidArgument,
            codeOf([&] { fromMessage(toMessage(cube()), 0.0); }));
  EXPECT_EQ(core::ErrorCode::kInvalidArgument,
            codeOf([&] { fromMessage(toMessage(cube()), kNaN); }));
}

TEST(MsgConversion, OutputMeshWithNaNIsNeverConverted) {
  core::TriangleMesh m = cube();
  m.vertices[3].x() = kNaN;
  EXPECT_EQ(core::ErrorCode::kNumericalError, codeOf([&] { toMessage(m); }));
}

TEST(MsgConversion, PoseRoundTripAndXyzRpy) {
  const core::Isometry3 iso = pom_ros::isometryFromXyzRpy({0.1, -0.2, 0.3, 0.4, -0.5, 0.6});
  const geometry_msgs::Pose pose = pom_ros::toPose(iso);
  const core::Isometry3 back = pom_ros::toIsometry(pose);
  EXPECT_TRUE(back.isApprox(iso, 1e-12));
  // Yaw alone: +x goes to (cos, sin, 0).
  const core::Isometry3 yaw = pom_ros::isometryFromXyzRpy({0, 0, 0, 0, 0, M_PI / 2});
  EXPECT_TRUE((yaw.linear() * core::Vec3::UnitX()).isApprox(core::Vec3::UnitY(), 1e-12));
  // Roll then pitch (fixed axes): R = Ry(pitch) Rx(roll). Rx(90) maps +y to +z, then Ry(90) maps
  // +z to +x.
  const core::Isometry3 rp = pom_ros::isometryFromXyzRpy({0, 0, 0, M_PI / 2, M_PI / 2, 0});
  EXPECT_TRUE((rp.linear() * core::Vec3::UnitY()).isApprox(core::Vec3::UnitX(), 1e-12));
  EXPECT_EQ(core::ErrorCode::kInvalidArgument, codeOf([] { pom_ros::isometryFromXyzRpy({0, 0}); }));
  EXPECT_EQ(core::ErrorCode::kInvalidArgument, codeOf([] {
              pom_ros::isometryFromXyzRpy({0, 0, 0, kNaN, 0, 0});
            }));
  const geometry_msgs::TransformStamped t =
      pom_ros::toTransformStamped(iso, "world", "patient", ros::Time(12, 5));
  EXPECT_EQ("world", t.header.frame_id);
  EXPECT_EQ("patient", t.child_frame_id);
  EXPECT_DOUBLE_EQ(-0.2, t.transform.translation.y);
  EXPECT_EQ(ros::Time(12, 5), t.header.stamp);
}

TEST(MsgConversion, PoseWithBadQuaternionOrNaNIsRefused) {
  geometry_msgs::Pose p;
  p.orientation.w = 1.0;
  EXPECT_NO_THROW(pom_ros::toIsometry(p));
  p.orientation.w = 0.0;  // zero quaternion
  EXPECT_EQ(core::ErrorCode::kInvalidArgument, codeOf([&] { pom_ros::toIsometry(p); }));
  p.orientation.w = 1.0 + 5e-4;  // float round-off from a sender: normalised
  EXPECT_TRUE(pom_ros::toIsometry(p).linear().isApprox(core::Mat3::Identity(), 1e-12));
  p.orientation.w = 1.0;
  p.position.z = kNaN;
  EXPECT_NE(std::string::npos,
            messageOf([&] { pom_ros::toIsometry(p, "diaphragm"); }).find("diaphragm.position"));
  p.position.z = 0.0;
  p.orientation.x = kInf;
  EXPECT_EQ(core::ErrorCode::kInvalidArgument, codeOf([&] { pom_ros::toIsometry(p); }));
}

TEST(MsgConversion, NamedPoseArray) {
  pom::NamedPoseArray msg;
  msg.poses.resize(2);
  msg.poses[0].name = "diaphragm";
  msg.poses[0].pose.orientation.w = 1.0;
  msg.poses[0].pose.position.z = -0.01;
  msg.poses[1].name = "wall";
  msg.poses[1].pose.orientation.z = 1.0;
  const auto out = fromMessage(msg);
  ASSERT_EQ(2u, out.size());
  EXPECT_EQ("diaphragm", out[0].name);
  EXPECT_DOUBLE_EQ(-0.01, out[0].pose.translation().z());
  EXPECT_TRUE((out[1].pose.linear() * core::Vec3::UnitX()).isApprox(-core::Vec3::UnitX(), 1e-12));
  msg.poses[1].name.clear();
  EXPECT_NE(std::string::npos, messageOf([&] { fromMessage(msg); }).find("poses[1].name"));
}

TEST(MsgConversion, RespirationSample) {
  pom::RespirationSample msg;
  msg.amplitude = 0.7;
  auto in = fromMessage(msg);
  EXPECT_DOUBLE_EQ(0.7, in.amplitude);
  EXPECT_FALSE(in.phase.has_value());
  msg.has_phase = true;
  msg.phase = 0.25;
  in = fromMessage(msg);
  ASSERT_TRUE(in.phase.has_value());
  EXPECT_DOUBLE_EQ(0.25, *in.phase);
  msg.phase = 1.0;
  EXPECT_EQ(core::ErrorCode::kInvalidArgument, codeOf([&] { fromMessage(msg); }));
  msg.phase = kNaN;
  EXPECT_EQ(core::ErrorCode::kInvalidArgument, codeOf([&] { fromMessage(msg); }));
  msg.has_phase = false;  // phase ignored then
  EXPECT_NO_THROW(fromMessage(msg));
  msg.amplitude = kNaN;
  EXPECT_NE(std::string::npos, messageOf([&] { fromMessage(msg); }).find("amplitude"));
}

TEST(MsgConversion, OrganStateCarriesEveryMetric) {
  core::OrganMetrics m;
  m.name = "liver";
  m.centroid = core::Vec3(0.01, 0.02, -0.03);
  m.volume = 1.49e-3;
  m.rest_volume = 1.5e-3;
  m.volume_ratio = m.volume / m.rest_volume;
  m.kinetic_energy = 2e-6;
  m.max_displacement = 0.012;
  m.broken_springs = 3;
  m.components = 2;
  m.particles = 5000;
  m.tracked_points["tumour"] = core::Vec3(0.05, 0.0, 0.1);
  const pom::OrganState s = toMessage(m);
  EXPECT_EQ("liver", s.name);
  EXPECT_DOUBLE_EQ(-0.03, s.centroid.z);
  EXPECT_DOUBLE_EQ(1.49e-3, s.volume);
  EXPECT_DOUBLE_EQ(1.5e-3, s.rest_volume);
  EXPECT_DOUBLE_EQ(m.volume_ratio, s.volume_ratio);
  EXPECT_DOUBLE_EQ(2e-6, s.kinetic_energy);
  EXPECT_DOUBLE_EQ(0.012, s.max_displacement);
  EXPECT_EQ(3, s.broken_springs);
  EXPECT_EQ(2, s.components);
  EXPECT_EQ(5000u, s.particles);
  ASSERT_EQ(1u, s.tracked_points.size());
  EXPECT_EQ("tumour", s.tracked_points[0].name);
  EXPECT_DOUBLE_EQ(0.1, s.tracked_points[0].position.z);

  std_msgs::Header h;
  h.frame_id = "patient";
  const pom::OrganStateArray a =
      toMessage(std::vector<core::OrganMetrics>{m, m}, h, 1.5, 0.3, 0.1, true);
  EXPECT_EQ(2u, a.organs.size());
  EXPECT_EQ("patient", a.header.frame_id);
  EXPECT_DOUBLE_EQ(1.5, a.sim_time);
  EXPECT_TRUE(a.paused);

  m.tracked_points["tumour"].x() = kNaN;
  EXPECT_EQ(core::ErrorCode::kNumericalError, codeOf([&] { toMessage(m); }));
  m.tracked_points.clear();
  m.kinetic_energy = kInf;
  EXPECT_NE(std::string::npos, messageOf([&] { toMessage(m); }).find("kinetic_energy"));
}

TEST(MsgConversion, ReconstructionReportCarriesEveryFigure) {
  core::QualityReport q;
  q.layers = {{"nucleus", 20, 0.012, 1e-4}, {"skin", 300, 0.003, 2e-5}};
  q.particles = 320;
  q.filled_fraction = 0.51;
  q.coverage_samples = 2000;
  q.coverage_max = 0.0041;
  q.coverage_p95 = 0.0017;
  q.coverage_mean = 0.0008;
  q.coverage_tolerance = 0.003;
  q.precision_met = false;
  q.uncovered_samples = 7;
  q.worst_gaps = {{core::Vec3(0.01, -0.02, 0.03), 0.0041}, {core::Vec3(-0.04, 0.05, 0.06), 0.0033}};
  q.edge_particles = 12;
  q.outside = 0;
  q.protruding = 2;
  q.max_depth = 0.046;
  q.min_pair_ratio = 0.9;
  q.iterations = 1020;
  q.refinement_passes = 6;
  q.seconds = 0.35;
  const pom::ReconstructionReport m = toMessage(q, "liver", "mesh liver.stl (4240 triangles)");
  EXPECT_EQ("liver", m.organ);
  EXPECT_EQ("mesh liver.stl (4240 triangles)", m.boundary);
  ASSERT_EQ(2u, m.layers.size());
  EXPECT_EQ("skin", m.layers[1].name);
  EXPECT_EQ(300u, m.layers[1].count);
  EXPECT_DOUBLE_EQ(0.003, m.layers[1].radius);
  EXPECT_EQ(320u, m.particles);
  EXPECT_DOUBLE_EQ(0.51, m.filled_fraction);
  EXPECT_EQ(2000u, m.coverage_samples);
  EXPECT_DOUBLE_EQ(0.0041, m.coverage_max);
  EXPECT_DOUBLE_EQ(0.0017, m.coverage_p95);
  EXPECT_DOUBLE_EQ(0.0008, m.coverage_mean);
  EXPECT_DOUBLE_EQ(0.003, m.coverage_tolerance);
  EXPECT_FALSE(m.precision_met);
  EXPECT_EQ(7u, m.uncovered_samples);
  ASSERT_EQ(2u, m.worst_gap_positions.size());
  ASSERT_EQ(2u, m.worst_gaps.size());
  EXPECT_DOUBLE_EQ(-0.04, m.worst_gap_positions[1].x);
  EXPECT_DOUBLE_EQ(0.06, m.worst_gap_positions[1].z);
  EXPECT_DOUBLE_EQ(0.0041, m.worst_gaps[0]);
  EXPECT_EQ(12u, m.edge_particles);
  EXPECT_EQ(0u, m.outside);
  EXPECT_EQ(2u, m.protruding);
  EXPECT_DOUBLE_EQ(0.046, m.max_depth);
  EXPECT_DOUBLE_EQ(0.9, m.min_pair_ratio);
  EXPECT_EQ(1020u, m.iterations);
  EXPECT_EQ(6u, m.refinement_passes);
  EXPECT_DOUBLE_EQ(0.35, m.seconds);
  // A NaN figure is never published: the conversion names it.
  q.worst_gaps[1].gap = kNaN;
  EXPECT_NE(std::string::npos, messageOf([&] { toMessage(q, "liver", ""); }).find("worst_gaps"));
  q.worst_gaps.clear();
  q.coverage_mean = kInf;
  EXPECT_NE(std::string::npos, messageOf([&] { toMessage(q, "liver", ""); }).find("coverage_mean"));
}

TEST(MsgConversion, SurfacesTakeVolumesFromMetricsOrTheMesh) {
  std::vector<core::NamedMesh> surfaces = {{"a", cube()}, {"b", cube()}};
  core::OrganMetrics ma;
  ma.name = "a";
  ma.volume = 0.9;
  ma.rest_volume = 1.0;
  std_msgs::Header h;
  const pom::OrganSurfaceArray msg = toMessage(surfaces, {ma}, h, 2.0);
  ASSERT_EQ(2u, msg.surfaces.size());
  EXPECT_DOUBLE_EQ(0.9, msg.surfaces[0].volume);
  EXPECT_DOUBLE_EQ(1.0, msg.surfaces[0].rest_volume);
  EXPECT_NEAR(1.0, msg.surfaces[1].volume, 1e-15);
  EXPECT_EQ(12u, msg.surfaces[1].mesh.triangles.size());
}

TEST(MsgConversion, PointCloudHasEveryFieldAndEveryParticle) {
  core::ParticleSet p;
  for (int i = 0; i < 100; ++i) {
    p.add(core::Vec3(0.001 * i, -0.002 * i, 0.5), 0.001 * (1 + i % 3), 1e-3, i % 2, i % 3, i % 5);
  }
  std_msgs::Header h;
  h.frame_id = "patient";
  const sensor_msgs::PointCloud2 cloud = pom_ros::toPointCloud(p, h);
  EXPECT_EQ(100u, cloud.width * cloud.height);
  EXPECT_EQ("patient", cloud.header.frame_id);
  std::vector<std::string> names;
  for (const auto& f : cloud.fields) names.push_back(f.name);
  EXPECT_EQ((std::vector<std::string>{"x", "y", "z", "radius", "organ", "layer", "zone"}), names);
  sensor_msgs::PointCloud2ConstIterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z");
  sensor_msgs::PointCloud2ConstIterator<float> r(cloud, "radius");
  sensor_msgs::PointCloud2ConstIterator<std::int32_t> organ(cloud, "organ"), layer(cloud, "layer"),
      zone(cloud, "zone");
  for (int i = 0; i < 100; ++i, ++x, ++y, ++z, ++r, ++organ, ++layer, ++zone) {
    EXPECT_FLOAT_EQ(static_cast<float>(0.001 * i), *x);
    EXPECT_FLOAT_EQ(static_cast<float>(-0.002 * i), *y);
    EXPECT_FLOAT_EQ(0.5f, *z);
    EXPECT_FLOAT_EQ(static_cast<float>(0.001 * (1 + i % 3)), *r);
    EXPECT_EQ(i % 2, *organ);
    EXPECT_EQ(i % 3, *layer);
    EXPECT_EQ(i % 5, *zone);
  }
  p.position[42].z() = kNaN;
  EXPECT_NE(std::string::npos, messageOf([&] { pom_ros::toPointCloud(p, h); }).find("particle 42"));
}

// Regression (UBSan): the iterators were built over the empty data (data.front() of an empty
// vector); the ASan/UBSan build fails this test without the early return.
TEST(MsgConversion, EmptyPointCloud) {
  const sensor_msgs::PointCloud2 cloud =
      pom_ros::toPointCloud(core::ParticleSet(), std_msgs::Header());
  EXPECT_EQ(0u, cloud.width);
  EXPECT_EQ(7u, cloud.fields.size());
  EXPECT_TRUE(cloud.data.empty());
}
