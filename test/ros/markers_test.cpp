// Marker building (no ROS master needed).
#include "particle_organ_model/ros/markers.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <set>

#include "particle_organ_model/core/common/errors.hpp"

namespace pom = particle_organ_model;
namespace pom_ros = particle_organ_model_ros;
namespace core = particle_organ_model::core;
using visualization_msgs::Marker;

namespace {

core::TriangleMesh tetra(double s, const core::Vec3& o) {
  core::TriangleMesh m;
  m.vertices = {o, o + core::Vec3(s, 0, 0), o + core::Vec3(0, s, 0), o + core::Vec3(0, 0, s)};
  m.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return m;
}

struct Scene {
  core::ParticleSet particles;
  std::vector<core::NamedMesh> surfaces;
  std::vector<core::ObstacleView> obstacles;
  std::vector<core::OrganMetrics> metrics;
  pom_ros::MarkerInput input() const {
    pom_ros::MarkerInput in;
    in.organ_names = {"liver", "lung"};
    in.particles = &particles;
    in.surfaces = &surfaces;
    in.obstacles = &obstacles;
    in.metrics = &metrics;
    return in;
  }
};

Scene makeScene() {
  Scene s;
  // liver: 5 nucleus (r 4 mm), 7 skin (r 2 mm); lung: 3 derm (r 3 mm).
  for (int i = 0; i < 5; ++i) s.particles.add(core::Vec3(0.01 * i, 0, 0), 0.004, 1e-3, 0, 0);
  for (int i = 0; i < 7; ++i) s.particles.add(core::Vec3(0, 0.01 * i, 0), 0.002, 1e-3, 0, 2);
  for (int i = 0; i < 3; ++i) s.particles.add(core::Vec3(0, 0, 0.01 * i), 0.003, 1e-3, 1, 1);
  s.surfaces = {{"liver", tetra(0.1, core::Vec3::Zero())},
                {"lung", tetra(0.2, core::Vec3(0, 0, 0.3))}};
  core::ObstacleView o;
  o.name = "diaphragm";
  o.type = "mesh";
  o.mesh = tetra(0.5, core::Vec3(0, 0, -1));
  s.obstacles = {o};
  return s;
}

const Marker* find(const visualization_msgs::MarkerArray& a, const std::string& ns, int id) {
  for (const auto& m : a.markers) {
    if (m.ns == ns && m.id == id) return &m;
  }
  return nullptr;
}

}  // namespace

TEST(Markers, OneNamespacePerOrganWithSurfaceLayersAndLabel) {
  const Scene s = makeScene();
  std_msgs::Header h;
  h.frame_id = "patient";
  const auto a = pom_ros::buildMarkers(s.input(), h, pom_ros::MarkerOptions(), false);
  std::set<std::pair<std::string, int>> keys;
  for (const auto& m : a.markers) {
    EXPECT_EQ("patient", m.header.frame_id);
    EXPECT_TRUE(keys.insert({m.ns, m.id}).second) << "duplicate marker " << m.ns << " " << m.id;
    EXPECT_EQ(Marker::ADD, m.action);
  }
  // liver: surface, label, layer 0 and layer 2 (no derm particles: no marker).
  const Marker* surf = find(a, "organ/liver", pom_ros::kSurfaceMarkerId);
  ASSERT_NE(nullptr, surf);
  EXPECT_EQ(Marker::TRIANGLE_LIST, surf->type);
  EXPECT_EQ(12u, surf->points.size());  // 4 triangles * 3
  const Marker* nucleus = find(a, "organ/liver", pom_ros::kLayerMarkerIdBase + 0);
  ASSERT_NE(nullptr, nucleus);
  EXPECT_EQ(Marker::SPHERE_LIST, nucleus->type);
  EXPECT_EQ(5u, nucleus->points.size());
  EXPECT_DOUBLE_EQ(0.008, nucleus->scale.x);
  EXPECT_FLOAT_EQ(pom_ros::layerColor(0).r, nucleus->color.r);
  const Marker* skin = find(a, "organ/liver", pom_ros::kLayerMarkerIdBase + 2);
  ASSERT_NE(nullptr, skin);
  EXPECT_EQ(7u, skin->points.size());
  EXPECT_DOUBLE_EQ(0.004, skin->scale.x);
  EXPECT_FLOAT_EQ(pom_ros::layerColor(2).b, skin->color.b);
  EXPECT_EQ(nullptr, find(a, "organ/liver", pom_ros::kLayerMarkerIdBase + 1));
  const Marker* derm = find(a, "organ/lung", pom_ros::kLayerMarkerIdBase + 1);
  ASSERT_NE(nullptr, derm);
  EXPECT_EQ(3u, derm->points.size());
  const Marker* label = find(a, "organ/lung", pom_ros::kLabelMarkerId);
  ASSERT_NE(nullptr, label);
  EXPECT_EQ("lung", label->text);
  EXPECT_GT(label->pose.position.z, 0.5);  // above the lung's surface (top at z = 0.5)
  // Obstacles in their own namespace: mesh and label.
  const Marker* ob = find(a, "obstacles", 0);
  ASSERT_NE(nullptr, ob);
  EXPECT_EQ(Marker::TRIANGLE_LIST, ob->type);
  ASSERT_NE(nullptr, find(a, "obstacles", 1));
  EXPECT_EQ("diaphragm", find(a, "obstacles", 1)->text);
  // Surface, 2 layer groups and label for liver; surface, 1 group, label for lung; 2 obstacle.
  EXPECT_EQ(4u + 3u + 2u, a.markers.size());
}

TEST(Markers, LayersAreColouredByNameWhenKnown) {
  Scene s = makeScene();
  pom_ros::MarkerInput in = s.input();
  // The liver has one layer only, named "skin" (index 0): it is drawn in the skin colour.
  in.layer_names = {{"skin"}, {}};
  for (auto& l : s.particles.layer) l = 0;
  const auto a = pom_ros::buildMarkers(in, std_msgs::Header(), pom_ros::MarkerOptions(), false);
  const Marker* liver = find(a, "organ/liver", pom_ros::kLayerMarkerIdBase + 0);
  ASSERT_NE(nullptr, liver);
  EXPECT_FLOAT_EQ(pom_ros::layerColor(2).b, liver->color.b);
  EXPECT_FLOAT_EQ(pom_ros::layerColor(2).r, liver->color.r);
  const Marker* lung = find(a, "organ/lung", pom_ros::kLayerMarkerIdBase + 0);
  ASSERT_NE(nullptr, lung);
  EXPECT_FLOAT_EQ(pom_ros::layerColor(0).r, lung->color.r);  // no names: by index
  EXPECT_FLOAT_EQ(pom_ros::layerColor(1).g, pom_ros::layerColor("derm", 7).g);
}

TEST(Markers, SurfaceColourAndAlphaFromTheScene) {
  const Scene s = makeScene();
  pom_ros::MarkerInput in = s.input();
  // The liver's colour and opacity are configured; the lung keeps the palette and the default.
  in.surface_colors = {core::Vec3(0.25, 0.5, 1.0)};
  in.surface_alphas = {0.125, -1.0};
  pom_ros::MarkerOptions o;
  o.surface_alpha = 0.5;
  const auto a = pom_ros::buildMarkers(in, std_msgs::Header(), o, false);
  const Marker* liver = find(a, "organ/liver", pom_ros::kSurfaceMarkerId);
  ASSERT_NE(nullptr, liver);
  EXPECT_FLOAT_EQ(0.25f, liver->color.r);
  EXPECT_FLOAT_EQ(0.5f, liver->color.g);
  EXPECT_FLOAT_EQ(1.0f, liver->color.b);
  EXPECT_FLOAT_EQ(0.125f, liver->color.a);
  const Marker* lung = find(a, "organ/lung", pom_ros::kSurfaceMarkerId);
  ASSERT_NE(nullptr, lung);
  EXPECT_FLOAT_EQ(pom_ros::organColor(1).r, lung->color.r);
  EXPECT_FLOAT_EQ(pom_ros::organColor(1).g, lung->color.g);
  EXPECT_FLOAT_EQ(0.5f, lung->color.a);
  // Particles hidden for the liver only: its layer markers are gone, the lung's remain.
  in.particle_markers = {false};
  const auto b = pom_ros::buildMarkers(in, std_msgs::Header(), o, false);
  EXPECT_EQ(nullptr, find(b, "organ/liver", pom_ros::kLayerMarkerIdBase + 0));
  EXPECT_EQ(nullptr, find(b, "organ/liver", pom_ros::kLayerMarkerIdBase + 2));
  ASSERT_NE(nullptr, find(b, "organ/lung", pom_ros::kLayerMarkerIdBase + 1));
  EXPECT_NE(nullptr, find(b, "organ/liver", pom_ros::kSurfaceMarkerId));
  EXPECT_EQ(a.markers.size() - 2, b.markers.size());
}

TEST(Markers, InsideOutSurfacesAreDrawnOutsideOut) {
  Scene s = makeScene();
  for (auto& t : s.surfaces[0].mesh.triangles) std::swap(t[1], t[2]);  // inside out
  const auto a =
      pom_ros::buildMarkers(s.input(), std_msgs::Header(), pom_ros::MarkerOptions(), false);
  const Marker* surf = find(a, "organ/liver", pom_ros::kSurfaceMarkerId);
  ASSERT_NE(nullptr, surf);
  // Signed volume of the drawn triangles is positive again.
  double six_v = 0.0;
  for (std::size_t i = 0; i + 2 < surf->points.size(); i += 3) {
    const auto& p = surf->points;
    const core::Vec3 a0(p[i].x, p[i].y, p[i].z), b0(p[i + 1].x, p[i + 1].y, p[i + 1].z),
        c0(p[i + 2].x, p[i + 2].y, p[i + 2].z);
    six_v += a0.dot(b0.cross(c0));
  }
  EXPECT_NEAR(0.1 * 0.1 * 0.1, six_v, 1e-12);  // tetra of edge 0.1: 6 V = s^3
}

TEST(Markers, LayerColoursAreDistinct) {
  for (int i = 0; i < 6; ++i) {
    for (int j = i + 1; j < 6; ++j) {
      const auto a = pom_ros::layerColor(i), b = pom_ros::layerColor(j);
      EXPECT_GT(std::abs(a.r - b.r) + std::abs(a.g - b.g) + std::abs(a.b - b.b), 0.3f)
          << i << " " << j;
    }
  }
}

TEST(Markers, DeleteAllFirstAndOptions) {
  const Scene s = makeScene();
  pom_ros::MarkerOptions o;
  o.particles = false;
  o.labels = false;
  o.obstacles = false;
  const auto a = pom_ros::buildMarkers(s.input(), std_msgs::Header(), o, true);
  ASSERT_EQ(3u, a.markers.size());
  EXPECT_EQ(Marker::DELETEALL, a.markers[0].action);
  EXPECT_EQ(Marker::TRIANGLE_LIST, a.markers[1].type);
  EXPECT_EQ(Marker::TRIANGLE_LIST, a.markers[2].type);
}

TEST(Markers, NaNIsNeverPublished) {
  Scene s = makeScene();
  s.particles.position[3].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(
      pom_ros::buildMarkers(s.input(), std_msgs::Header(), pom_ros::MarkerOptions(), false),
      core::NumericalError);
}

TEST(Markers, OptionsValidate) {
  pom_ros::MarkerOptions o;
  EXPECT_NO_THROW(o.validate());
  o.surface_alpha = 1.5;
  EXPECT_THROW(o.validate(), core::ConfigError);
  o = pom_ros::MarkerOptions();
  o.particle_scale = 0.0;
  EXPECT_THROW(o.validate(), core::ConfigError);
}
