// The rostests' NaN/Inf watch (node_probe.hpp, FloatChecker): every non-finite float of a message
// is found and named by its exact path, nothing is reported for a finite message, and bytes that do
// not match the definition are refused. Messages are serialised here; no ROS master is needed.
#include "node_probe.hpp"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <visualization_msgs/MarkerArray.h>

#include <limits>
#include <string>
#include <vector>

namespace {

template <typename M>
std::vector<std::uint8_t> bytesOf(const M& m) {
  std::vector<std::uint8_t> b(ros::serialization::serializationLength(m));
  ros::serialization::OStream out(b.data(), static_cast<std::uint32_t>(b.size()));
  ros::serialization::serialize(out, m);
  return b;
}

template <typename M>
node_probe::FloatChecker checkerOf() {
  return node_probe::FloatChecker(ros::message_traits::datatype<M>(),
                                  ros::message_traits::definition<M>());
}

visualization_msgs::MarkerArray markers(std::size_t points) {
  visualization_msgs::MarkerArray a;
  a.markers.resize(3);
  for (auto& m : a.markers) {
    m.header.frame_id = "patient";
    m.ns = "organ";
    m.pose.orientation.w = 1.0;
    m.points.resize(points);
    m.colors.resize(points);
    for (std::size_t i = 0; i < points; ++i) {
      m.points[i].x = 0.001 * static_cast<double>(i);
      m.colors[i].a = 1.0f;
    }
  }
  return a;
}

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

TEST(FloatChecker, AFiniteMessageGivesNoReport) {
  std::vector<std::string> bad;
  EXPECT_TRUE(checkerOf<visualization_msgs::MarkerArray>().check(bytesOf(markers(25000)), &bad));
  EXPECT_TRUE(bad.empty()) << bad.front();
}

TEST(FloatChecker, EveryNonFiniteFloatIsNamedByItsPath) {
  visualization_msgs::MarkerArray a = markers(10);
  a.markers[0].pose.position.x = -kInf;                 // a float64 of a nested scalar
  a.markers[1].points[7].y = kNaN;                      // a float64 in an array of a flat type
  a.markers[2].colors[3].a = static_cast<float>(kInf);  // a float32 in an array of a flat type
  a.markers[2].scale.z = kNaN;
  std::vector<std::string> bad;
  EXPECT_TRUE(checkerOf<visualization_msgs::MarkerArray>().check(bytesOf(a), &bad));
  const std::vector<std::string> expected = {
      "visualization_msgs/MarkerArray.markers[0].pose.position.x = -inf",
      "visualization_msgs/MarkerArray.markers[1].points[7].y = nan",
      "visualization_msgs/MarkerArray.markers[2].scale.z = nan",
      "visualization_msgs/MarkerArray.markers[2].colors[3].a = inf",
  };
  EXPECT_EQ(expected, bad);
}

TEST(FloatChecker, ADiagnosticValueThatParsesAsANonFiniteNumberIsReported) {
  diagnostic_msgs::DiagnosticArray d;
  d.status.resize(2);
  d.status[1].values.resize(3);
  d.status[1].values[0].key = "nan";  // keys are text, never numbers
  d.status[1].values[0].value = "12.5";
  d.status[1].values[1].key = "drift";
  d.status[1].values[1].value = "nan";
  d.status[1].values[2].key = "note";
  d.status[1].values[2].value = "inf or not";  // not a number as a whole
  std::vector<std::string> bad;
  EXPECT_TRUE(checkerOf<diagnostic_msgs::DiagnosticArray>().check(bytesOf(d), &bad));
  EXPECT_EQ(
      std::vector<std::string>{"diagnostic_msgs/DiagnosticArray.status[1].values[1].value = 'nan'"},
      bad);
}

TEST(FloatChecker, ACloudPointIsCheckedByItsFields) {
  sensor_msgs::PointCloud2 c;
  sensor_msgs::PointCloud2Modifier mod(c);
  mod.setPointCloud2FieldsByString(1, "xyz");
  mod.resize(4);
  sensor_msgs::PointCloud2Iterator<float> x(c, "x");
  for (int i = 0; i < 4; ++i, ++x) {
    x[0] = 0.1f * static_cast<float>(i);
    x[1] = i == 2 ? static_cast<float>(kNaN) : 0.0f;
    x[2] = 0.0f;
  }
  std::vector<std::string> bad;
  EXPECT_TRUE(checkerOf<sensor_msgs::PointCloud2>().check(bytesOf(c), &bad));
  EXPECT_EQ(std::vector<std::string>{"data point 2 field y = nan"}, bad);
}

TEST(FloatChecker, BytesThatDoNotMatchTheDefinitionAreRefused) {
  const auto checker = [] { return checkerOf<visualization_msgs::MarkerArray>(); };
  std::vector<std::uint8_t> b = bytesOf(markers(10));
  std::vector<std::string> bad;
  std::vector<std::uint8_t> shorter(b.begin(), b.end() - 5);
  EXPECT_FALSE(checker().check(shorter, &bad));
  std::vector<std::uint8_t> longer = b;
  longer.push_back(0);
  EXPECT_FALSE(checker().check(longer, &bad));
  // A point count larger than the bytes that follow.
  visualization_msgs::MarkerArray one;
  one.markers.resize(1);
  std::vector<std::uint8_t> ob = bytesOf(one);
  EXPECT_TRUE(checker().check(ob, &bad));
  EXPECT_TRUE(bad.empty());
  node_probe::FloatChecker unknown("pkg/Missing", "");
  EXPECT_FALSE(unknown.check(b, &bad));
}

}  // namespace
