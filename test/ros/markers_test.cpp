// Marker building (no ROS master needed).
#include "particle_organ_model/ros/markers.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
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
  // The lung (x in [0, 0.2]) lies right of the centre of all (x 0.1): its label is in the +x
  // column beside the box of everything labelled (x <= 0.2), at the height of its most lateral
  // vertex (0.2, 0, 0.3), in front (y = min y = 0).
  EXPECT_GT(label->pose.position.x, 0.2);
  EXPECT_NEAR(0.3, label->pose.position.z, 1e-12);
  EXPECT_NEAR(0.0, label->pose.position.y, 1e-12);
  // Obstacles in their own namespace: a mesh; "diaphragm" is a wall, not an organ: no label by
  // default, drawn faintly.
  const Marker* ob = find(a, "obstacles", 0);
  ASSERT_NE(nullptr, ob);
  EXPECT_EQ(Marker::TRIANGLE_LIST, ob->type);
  EXPECT_LT(ob->color.a, 0.1f);
  EXPECT_EQ(nullptr, find(a, "obstacles", 1));
  // The leader lines: one LINE_LIST, a segment per label.
  const Marker* leaders = find(a, "labels", 0);
  ASSERT_NE(nullptr, leaders);
  EXPECT_EQ(Marker::LINE_LIST, leaders->type);
  EXPECT_EQ(4u, leaders->points.size());
  // Surface, 2 layer groups and label for liver; surface, 1 group, label for lung; 1 obstacle;
  // the leaders.
  EXPECT_EQ(4u + 3u + 1u + 1u, a.markers.size());
}

namespace {

/// The text markers of `a`.
std::vector<const Marker*> labels(const visualization_msgs::MarkerArray& a) {
  std::vector<const Marker*> out;
  for (const auto& m : a.markers) {
    if (m.type == Marker::TEXT_VIEW_FACING) out.push_back(&m);
  }
  return out;
}

}  // namespace

TEST(Markers, OneLabelPerOrganAndNoTwoOverlap) {
  // A thorax in miniature whose organs all have their tops and sides at the same heights (the
  // old placement, at the top of each bounding box, put labels on top of each other): two lungs,
  // a liver, a body round them, a tumour zone target; obstacles: the heart and the stomach
  // (organs), two domes, the chest wall and a couch (walls).
  Scene s;
  s.surfaces = {{"right_lung", tetra(0.1, core::Vec3(-0.12, 0, 0))},
                {"left_lung", tetra(0.1, core::Vec3(0.02, 0, 0))},
                {"liver", tetra(0.1, core::Vec3(-0.11, 0, -0.01))},
                {"body", tetra(0.4, core::Vec3(-0.2, -0.1, -0.2))}};
  for (const char* name :
       {"heart", "stomach", "diaphragm_right", "diaphragm_left", "chest_wall", "couch"}) {
    core::ObstacleView o;
    o.name = name;
    o.type = "mesh";
    o.mesh = tetra(0.05, core::Vec3(0.0, 0, 0.0));
    s.obstacles.push_back(o);
  }
  std::vector<core::TargetState> targets(2);
  targets[0].name = "GTV";
  targets[0].has_surface = true;
  targets[0].surface = tetra(0.02, core::Vec3(-0.09, 0.01, 0.01));
  targets[1].name = "GTV_centre";  // a point target: not drawn
  pom_ros::MarkerInput in = s.input();
  in.organ_names = {"right_lung", "left_lung", "liver", "body"};
  in.targets = &targets;
  pom_ros::MarkerOptions o;
  const auto a = pom_ros::buildMarkers(in, std_msgs::Header(), o, false);

  // Exactly one label per organ, per organ-named obstacle and per zone target.
  std::multiset<std::string> texts;
  for (const Marker* m : labels(a)) texts.insert(m->text);
  EXPECT_EQ((std::multiset<std::string>{"right_lung", "left_lung", "liver", "body", "heart",
                                        "stomach", "GTV"}),
            texts);
  // No two labels overlap: their text boxes in the frontal plane (x, z), as wide as the layout
  // assumes, are disjoint.
  const double h = o.label_height;
  const auto ls = labels(a);
  for (std::size_t i = 0; i < ls.size(); ++i) {
    for (std::size_t j = i + 1; j < ls.size(); ++j) {
      const double wi = pom_ros::kLabelCharWidth * h * ls[i]->text.size();
      const double wj = pom_ros::kLabelCharWidth * h * ls[j]->text.size();
      const double dx = std::abs(ls[i]->pose.position.x - ls[j]->pose.position.x);
      const double dz = std::abs(ls[i]->pose.position.z - ls[j]->pose.position.z);
      EXPECT_TRUE(dx >= 0.5 * (wi + wj) || dz >= h)
          << ls[i]->text << " and " << ls[j]->text << " overlap";
    }
  }
  // Every label lies outside the box of all that is labelled (x in [-0.2, 0.2]), in front of it.
  for (const Marker* m : ls) {
    EXPECT_GT(std::abs(m->pose.position.x), 0.2) << m->text;
    EXPECT_NEAR(-0.1, m->pose.position.y, 1e-12) << m->text;
  }
  // One leader per label, from beside its text to a vertex of what it labels.
  const Marker* leaders = find(a, "labels", 0);
  ASSERT_NE(nullptr, leaders);
  EXPECT_EQ(2 * ls.size(), leaders->points.size());

  // Conventional colours: lungs pink, liver dark red-brown, heart red, the tumour bright yellow.
  const Marker* lung = find(a, "organ/right_lung", pom_ros::kSurfaceMarkerId);
  ASSERT_NE(nullptr, lung);
  EXPECT_GT(lung->color.r, 0.9f);
  EXPECT_GT(lung->color.g, 0.5f);
  EXPECT_GT(lung->color.b, lung->color.g);
  const Marker* liver = find(a, "organ/liver", pom_ros::kSurfaceMarkerId);
  ASSERT_NE(nullptr, liver);
  EXPECT_LT(liver->color.r, 0.6f);
  EXPECT_GT(liver->color.r, 2.0f * liver->color.g);
  const Marker* gtv = find(a, "targets/GTV", pom_ros::kSurfaceMarkerId);
  ASSERT_NE(nullptr, gtv);
  EXPECT_EQ(12u, gtv->points.size());
  EXPECT_GT(gtv->color.g, 0.9f);
  EXPECT_LT(gtv->color.b, 0.3f);
  EXPECT_FLOAT_EQ(static_cast<float>(o.target_alpha), gtv->color.a);
  EXPECT_EQ(nullptr, find(a, "targets/GTV_centre", pom_ros::kSurfaceMarkerId));
  // Obstacles (k: mesh 2k, label 2k + 1): the heart (k = 0) drawn as an organ, red, opaque,
  // labelled; the walls (k = 2..5) faint (below 0.1) and unlabelled.
  const Marker* heart = find(a, "obstacles", 0);
  ASSERT_NE(nullptr, heart);
  EXPECT_GT(heart->color.r, 0.7f);
  EXPECT_LT(heart->color.g, 0.2f);
  EXPECT_FLOAT_EQ(1.0f, heart->color.a);  // opaque by default
  EXPECT_FLOAT_EQ(static_cast<float>(o.organ_obstacle_alpha), heart->color.a);
  ASSERT_NE(nullptr, find(a, "obstacles", 1));
  EXPECT_EQ("heart", find(a, "obstacles", 1)->text);
  for (int k = 2; k < 6; ++k) {
    const Marker* wall = find(a, "obstacles", 2 * k);
    ASSERT_NE(nullptr, wall) << k;
    EXPECT_LT(wall->color.a, 0.1f) << wall->id;
    EXPECT_EQ(nullptr, find(a, "obstacles", 2 * k + 1)) << k;
  }

  // ~marker_obstacle_labels: the walls get their labels too, at their poses; ~marker_targets
  // false: no target surface, no target label; ~marker_obstacles false: no obstacle at all.
  o.obstacle_labels = true;
  o.targets = false;
  const auto b = pom_ros::buildMarkers(in, std_msgs::Header(), o, false);
  for (int k = 0; k < 6; ++k) {
    const Marker* l = find(b, "obstacles", 2 * k + 1);
    ASSERT_NE(nullptr, l) << k;
    EXPECT_EQ(s.obstacles[static_cast<std::size_t>(k)].name, l->text);
  }
  EXPECT_DOUBLE_EQ(0.0, find(b, "obstacles", 2 * 2 + 1)->pose.position.x);  // the pose
  EXPECT_EQ(nullptr, find(b, "targets/GTV", pom_ros::kSurfaceMarkerId));
  EXPECT_EQ(nullptr, find(b, "targets/GTV", pom_ros::kLabelMarkerId));
  EXPECT_EQ(10u, labels(b).size());  // 4 organs + 6 obstacles + no target
  o.obstacles = false;
  const auto c = pom_ros::buildMarkers(in, std_msgs::Header(), o, false);
  for (const auto& m : c.markers) EXPECT_NE("obstacles", m.ns);
  EXPECT_EQ(4u, labels(c).size());
}

TEST(Markers, ALabelNearTheMiddleKeepsItsColumn) {
  // Two lungs either side, a spine on the midline moved by +-4 mm (less than a label height)
  // about the centre: its label stays in the same column, the one with fewer labels; the lungs'
  // labels stay on their sides.
  for (double shift : {-0.004, 0.004}) {
    Scene s;
    s.surfaces = {{"right_lung", tetra(0.1, core::Vec3(-0.2, 0, 0))},
                  {"left_lung", tetra(0.1, core::Vec3(0.1, 0, 0))},
                  {"liver", tetra(0.05, core::Vec3(-0.2, 0, -0.2))}};
    core::ObstacleView spine;
    spine.name = "spine";
    spine.type = "mesh";
    spine.mesh = tetra(0.02, core::Vec3(-0.005 + shift, 0.05, -0.1));  // centre x 0.005 - 0.005
    s.obstacles = {spine};
    pom_ros::MarkerInput in = s.input();
    in.organ_names = {"right_lung", "left_lung", "liver"};
    const auto a = pom_ros::buildMarkers(in, std_msgs::Header(), pom_ros::MarkerOptions(), false);
    const Marker* l = find(a, "obstacles", 1);
    ASSERT_NE(nullptr, l) << shift;
    EXPECT_EQ("spine", l->text);
    EXPECT_GT(l->pose.position.x, 0.2) << shift;  // right_lung, liver left; left_lung, spine right
    EXPECT_LT(find(a, "organ/right_lung", pom_ros::kLabelMarkerId)->pose.position.x, -0.2);
    EXPECT_GT(find(a, "organ/left_lung", pom_ros::kLabelMarkerId)->pose.position.x, 0.2);
  }
}

TEST(Markers, AnatomyStylesByWordOfTheName) {
  ASSERT_TRUE(pom_ros::anatomyStyle("Right_Lung"));
  EXPECT_TRUE(pom_ros::anatomyStyle("Right_Lung")->organ);
  EXPECT_TRUE(pom_ros::anatomyStyle("tumour_gtv"));
  EXPECT_FLOAT_EQ(pom_ros::targetColor().g, pom_ros::anatomyStyle("GTV")->color.g);
  ASSERT_TRUE(pom_ros::anatomyStyle("diaphragm_left"));
  EXPECT_FALSE(pom_ros::anatomyStyle("diaphragm_left")->organ);
  ASSERT_TRUE(pom_ros::anatomyStyle("chest_wall"));
  EXPECT_FALSE(pom_ros::anatomyStyle("chest_wall")->organ);
  // Whole words only: "heartbeat", "plunger" are not organs; unknown names have no style.
  EXPECT_FALSE(pom_ros::anatomyStyle("heartbeat"));
  EXPECT_FALSE(pom_ros::anatomyStyle("plunger"));
  EXPECT_FALSE(pom_ros::anatomyStyle("couch"));
  EXPECT_FALSE(pom_ros::anatomyStyle(""));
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
  // The liver's colour and opacity are configured; the lung keeps its conventional colour and
  // the default opacity.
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
  EXPECT_FLOAT_EQ(pom_ros::anatomyStyle("lung")->color.r, lung->color.r);
  EXPECT_FLOAT_EQ(pom_ros::anatomyStyle("lung")->color.g, lung->color.g);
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
  o = pom_ros::MarkerOptions();
  o.target_alpha = -0.1;
  try {
    o.validate();
    ADD_FAILURE() << "target_alpha -0.1 accepted";
  } catch (const core::ConfigError& e) {
    EXPECT_STREQ("marker option 'target_alpha' must be in [0, 1]", e.what());
  }
}

// ---------------------------------------------------------------------------------------------
// Display copies by vertex clustering.

namespace {

constexpr double kPi = 3.14159265358979323846;

/// A UV sphere of radius r about c: `rings` latitude bands, `slices` longitudes, outward winding.
core::TriangleMesh uvSphere(double r, const core::Vec3& c, int rings, int slices) {
  core::TriangleMesh m;
  m.vertices.push_back(c + core::Vec3(0, 0, -r));
  for (int i = 1; i < rings; ++i) {
    const double th = kPi * (1.0 - static_cast<double>(i) / rings);
    for (int j = 0; j < slices; ++j) {
      const double ph = 2.0 * kPi * j / slices;
      m.vertices.push_back(c + r * core::Vec3(std::sin(th) * std::cos(ph),
                                              std::sin(th) * std::sin(ph), std::cos(th)));
    }
  }
  m.vertices.push_back(c + core::Vec3(0, 0, r));
  const auto top = static_cast<core::Index>(m.vertices.size() - 1);
  auto v = [&](int i, int j) {
    return static_cast<core::Index>(1 + (i - 1) * slices + j % slices);
  };
  for (int j = 0; j < slices; ++j) m.triangles.push_back({0, v(1, j + 1), v(1, j)});
  for (int i = 1; i < rings - 1; ++i)
    for (int j = 0; j < slices; ++j) {
      m.triangles.push_back({v(i, j), v(i, j + 1), v(i + 1, j + 1)});
      m.triangles.push_back({v(i, j), v(i + 1, j + 1), v(i + 1, j)});
    }
  for (int j = 0; j < slices; ++j)
    m.triangles.push_back({v(rings - 1, j), v(rings - 1, j + 1), top});
  return m;
}

/// A shape obstacle (a fine sphere of 0.2 m): drawn clustered by default.
core::ObstacleView sphereWall() {
  core::ObstacleView wall;
  wall.name = "wall";
  wall.type = "shape";
  wall.mesh = uvSphere(0.2, core::Vec3::Zero(), 80, 160);
  return wall;
}

/// Area and signed volume of the triangles `t` over `vertices`.
std::pair<double, double> areaVolume(const std::vector<core::Vec3>& x,
                                     const std::vector<core::Triangle>& t) {
  double area = 0.0, volume = 0.0;
  for (const auto& f : t) {
    area += 0.5 * (x[f[1]] - x[f[0]]).cross(x[f[2]] - x[f[0]]).norm();
    volume += x[f[0]].dot(x[f[1]].cross(x[f[2]])) / 6.0;
  }
  return {area, volume};
}

/// Points of a TRIANGLE_LIST marker.
std::vector<core::Vec3> points(const Marker& m) {
  std::vector<core::Vec3> p;
  for (const auto& q : m.points) p.emplace_back(q.x, q.y, q.z);
  return p;
}

}  // namespace

TEST(DisplayMesh, ClusteredSphereKeepsItsShapeWithinTheCell) {
  const double r = 0.1, cell = 0.02;
  const core::Vec3 c(0.3, -0.2, 0.1);
  const core::TriangleMesh fine = uvSphere(r, c, 120, 240);  // 57 360 triangles
  const pom_ros::ClusteredMesh copy = pom_ros::clusterMesh(fine, cell);
  EXPECT_EQ(fine.vertices.size(), copy.vertex_count);
  EXPECT_EQ(fine.triangles.size(), copy.triangle_count);
  EXPECT_EQ(cell, copy.cell);
  // Far fewer triangles: about 2 per cell of the surface (4 pi r^2 / cell^2 = 314 cells).
  EXPECT_LT(copy.triangles.size(), 2000u);
  EXPECT_GT(copy.triangles.size(), 300u);
  std::set<std::array<core::Index, 3>> seen;
  for (const auto& t : copy.triangles) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_GE(t[k], 0);
      ASSERT_LT(static_cast<std::size_t>(t[k]), fine.vertices.size());
      // Every vertex of the copy is a vertex of the sphere.
      EXPECT_NEAR(r, (fine.vertices[t[k]] - c).norm(), 1e-12);
    }
    EXPECT_TRUE(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
    std::array<core::Index, 3> s = t;
    std::sort(s.begin(), s.end());
    EXPECT_TRUE(seen.insert(s).second) << "a triangle twice";
    // Every point of the copy within cell * sqrt(3) of the surface (barycentric samples).
    for (double a : {0.0, 0.25, 1.0 / 3.0, 0.5})
      for (double b : {0.0, 0.25, 1.0 / 3.0, 0.5}) {
        const core::Vec3 p =
            (1 - a - b) * fine.vertices[t[0]] + a * fine.vertices[t[1]] + b * fine.vertices[t[2]];
        EXPECT_LE(std::abs((p - c).norm() - r), cell * std::sqrt(3.0));
      }
  }
  // The shape is kept: area and enclosed volume within 4 % of the sphere's, with the outward
  // winding (the signed volume about the origin, outside the sphere, is the enclosed one only
  // when the copy is closed and wound outwards).
  const auto [area, volume] = areaVolume(fine.vertices, copy.triangles);
  EXPECT_NEAR(4.0 * kPi * r * r, area, 0.04 * 4.0 * kPi * r * r);
  EXPECT_NEAR(4.0 / 3.0 * kPi * r * r * r, volume, 0.04 * 4.0 / 3.0 * kPi * r * r * r);
}

TEST(DisplayMesh, TriangleLimitCoarsensByTheStatedFactor) {
  const core::TriangleMesh fine = uvSphere(0.1, core::Vec3::Zero(), 120, 240);
  const std::size_t limit = 400;
  const pom_ros::ClusteredMesh copy = pom_ros::clusterMesh(fine, 0.005, limit);
  EXPECT_LE(copy.triangles.size(), limit);
  EXPECT_EQ(0.005, copy.requested_cell);
  EXPECT_EQ(limit, copy.max_triangles);
  // cell = 0.005 * 1.25^k, and the next finer one has more than the limit.
  const double k = std::log(copy.cell / 0.005) / std::log(1.25);
  EXPECT_NEAR(std::round(k), k, 1e-9);
  EXPECT_GE(k, 1.0);
  EXPECT_GT(pom_ros::clusterMesh(fine, copy.cell / 1.25).triangles.size(), limit);
  EXPECT_EQ(copy.triangles, pom_ros::clusterMesh(fine, copy.cell).triangles);
  // No limit: the cell asked for.
  EXPECT_EQ(0.005, pom_ros::clusterMesh(fine, 0.005, 0).cell);
}

TEST(DisplayMesh, ClusteringRefusesBadInput) {
  const core::TriangleMesh fine = uvSphere(0.1, core::Vec3::Zero(), 8, 16);
  for (double bad : {0.0, -0.01, std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::infinity(), 1e-9}) {
    EXPECT_THROW(pom_ros::clusterMesh(fine, bad), core::InvalidArgument) << bad;
  }
  core::TriangleMesh broken = fine;
  broken.triangles[3][1] = static_cast<core::Index>(fine.vertices.size());
  EXPECT_THROW(pom_ros::clusterMesh(broken, 0.01), core::InvalidArgument);
  broken = fine;
  broken.vertices[5].y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(pom_ros::clusterMesh(broken, 0.01), core::NumericalError);
  EXPECT_TRUE(pom_ros::clusterMesh(core::TriangleMesh(), 0.01).triangles.empty());
}

TEST(DisplayMesh, MarkersDrawLargeMeshesClusteredAndSmallOnesWhole) {
  Scene s = makeScene();
  const core::TriangleMesh big = uvSphere(0.1, core::Vec3(0, 0, 0.5), 60, 120);  // 14 160
  s.surfaces[1].mesh = big;                                                      // the lung
  core::ObstacleView sphere;  // 768 triangles: drawn whole
  sphere.name = "heart";
  sphere.type = "sphere";
  sphere.mesh = uvSphere(0.05, core::Vec3(0.2, 0, 0), 17, 24);
  ASSERT_LE(sphere.mesh.triangles.size(), pom_ros::kMinTrianglesToCluster);
  core::ObstacleView wall = sphereWall();
  s.obstacles = {sphere, wall};
  pom_ros::MarkerOptions o;
  o.surface_resolution = 0.01;
  o.obstacle_resolution = 0.03;
  o.max_triangles = 0;
  const auto a = pom_ros::buildMarkers(s.input(), std_msgs::Header(), o, false);
  const Marker* lung = find(a, "organ/lung", pom_ros::kSurfaceMarkerId);
  ASSERT_NE(nullptr, lung);
  const auto lung_copy = pom_ros::clusterMesh(big, 0.01);
  EXPECT_EQ(3 * lung_copy.triangles.size(), lung->points.size());
  EXPECT_EQ(12u, find(a, "organ/liver", pom_ros::kSurfaceMarkerId)->points.size());  // 4 triangles
  EXPECT_EQ(3 * sphere.mesh.triangles.size(), find(a, "obstacles", 0)->points.size());
  const Marker* w = find(a, "obstacles", 2);
  ASSERT_NE(nullptr, w);
  EXPECT_EQ(3 * pom_ros::clusterMesh(wall.mesh, 0.03).triangles.size(), w->points.size());
  EXPECT_LT(w->points.size(), 3 * wall.mesh.triangles.size() / 5);
  // The drawn points are the mesh's vertices, in the copy's order.
  const auto p = points(*lung);
  for (std::size_t i = 0; i < lung_copy.triangles.size(); ++i)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(big.vertices[lung_copy.triangles[i][k]], p[3 * i + k]);
  // The label's leader ends on the full surface (not the copy drawn): of its vertices within
  // half a label height of the farthest out towards the label's column, the nearest the
  // surface's mid-height (the lung's segment is the second: organs come first, in order).
  const Marker* leaders = find(a, "labels", 0);
  ASSERT_NE(nullptr, leaders);
  ASSERT_GE(leaders->points.size(), 4u);
  const core::Vec3 anchor(leaders->points[3].x, leaders->points[3].y, leaders->points[3].z);
  const double side = leaders->points[2].x > anchor.x() ? 1.0 : -1.0;
  double extreme = -INFINITY, z_min = INFINITY, z_max = -INFINITY;
  for (const auto& v : big.vertices) {
    extreme = std::max(extreme, side * v.x());
    z_min = std::min(z_min, v.z());
    z_max = std::max(z_max, v.z());
  }
  double best_dz = INFINITY;
  for (const auto& v : big.vertices) {
    if (side * v.x() >= extreme - 0.5 * o.label_height)
      best_dz = std::min(best_dz, std::abs(v.z() - 0.5 * (z_min + z_max)));
  }
  EXPECT_GE(side * anchor.x(), extreme - 0.5 * o.label_height);
  EXPECT_DOUBLE_EQ(best_dz, std::abs(anchor.z() - 0.5 * (z_min + z_max)));
  EXPECT_NE(big.vertices.end(), std::find(big.vertices.begin(), big.vertices.end(), anchor));
  // Resolution 0: the full meshes.
  o.surface_resolution = 0.0;
  o.obstacle_resolution = 0.0;
  const auto full = pom_ros::buildMarkers(s.input(), std_msgs::Header(), o, false);
  EXPECT_EQ(3 * big.triangles.size(), find(full, "organ/lung", 0)->points.size());
  EXPECT_EQ(3 * wall.mesh.triangles.size(), find(full, "obstacles", 2)->points.size());
  // The default limit holds for every clustered marker.
  const auto d =
      pom_ros::buildMarkers(s.input(), std_msgs::Header(), pom_ros::MarkerOptions(), false);
  for (const auto& m : d.markers) {
    if (m.type == Marker::TRIANGLE_LIST) {
      EXPECT_LE(m.points.size(),
                3u * static_cast<std::size_t>(pom_ros::MarkerOptions().max_triangles));
    }
  }
}

TEST(DisplayMesh, CacheClustersOnceAndDrawsTheCurrentPositions) {
  Scene s = makeScene();
  core::ObstacleView wall = sphereWall();
  s.obstacles = {wall};
  pom_ros::DisplayMeshCache cache;
  pom_ros::MarkerOptions o;
  const auto a = pom_ros::buildMarkers(s.input(), std_msgs::Header(), o, false, &cache);
  EXPECT_EQ(1u, cache.builds());
  // The obstacle moved (same triangles): not clustered again, drawn where it is now.
  const core::Vec3 shift(0.01, -0.02, 0.015);
  for (auto& v : s.obstacles[0].mesh.vertices) v += shift;
  const auto b = pom_ros::buildMarkers(s.input(), std_msgs::Header(), o, false, &cache);
  EXPECT_EQ(1u, cache.builds());
  const auto pa = points(*find(a, "obstacles", 0));
  const auto pb = points(*find(b, "obstacles", 0));
  ASSERT_EQ(pa.size(), pb.size());
  for (std::size_t i = 0; i < pa.size(); ++i) EXPECT_LT((pb[i] - pa[i] - shift).norm(), 1e-12);
  // One triangle's winding flipped (same counts), another mesh, another resolution or another
  // limit: clustered again.
  std::swap(s.obstacles[0].mesh.triangles[100][1], s.obstacles[0].mesh.triangles[100][2]);
  pom_ros::buildMarkers(s.input(), std_msgs::Header(), o, false, &cache);
  EXPECT_EQ(2u, cache.builds());
  s.obstacles[0].mesh = uvSphere(0.2, core::Vec3::Zero(), 81, 160);
  pom_ros::buildMarkers(s.input(), std_msgs::Header(), o, false, &cache);
  EXPECT_EQ(3u, cache.builds());
  o.obstacle_resolution = 0.02;
  pom_ros::buildMarkers(s.input(), std_msgs::Header(), o, false, &cache);
  EXPECT_EQ(4u, cache.builds());
  o.max_triangles = 100;
  const auto c = pom_ros::buildMarkers(s.input(), std_msgs::Header(), o, false, &cache);
  EXPECT_EQ(5u, cache.builds());
  EXPECT_LE(find(c, "obstacles", 0)->points.size(), 300u);
  pom_ros::buildMarkers(s.input(), std_msgs::Header(), o, false, &cache);
  EXPECT_EQ(5u, cache.builds());
  EXPECT_EQ(1u, cache.size());
  cache.clear();
  EXPECT_EQ(0u, cache.size());
}

TEST(DisplayMesh, OptionsValidateWithExactMessages) {
  auto error = [](const pom_ros::MarkerOptions& o) -> std::string {
    try {
      o.validate();
    } catch (const core::ConfigError& e) {
      return e.what();
    }
    return "";
  };
  pom_ros::MarkerOptions o;
  EXPECT_EQ("", error(o));
  o.surface_resolution = 0.0;
  o.obstacle_resolution = 0.0;
  o.max_triangles = 0;
  EXPECT_EQ("", error(o));
  for (double bad : {-0.001, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    o = pom_ros::MarkerOptions();
    o.surface_resolution = bad;
    EXPECT_EQ(
        "marker option 'surface_resolution' (~marker_surface_resolution) must be in [0, 1] m "
        "(0: the full surfaces)",
        error(o));
    o = pom_ros::MarkerOptions();
    o.obstacle_resolution = bad;
    EXPECT_EQ(
        "marker option 'obstacle_resolution' (~marker_obstacle_resolution) must be in "
        "[0, 1] m (0: the full meshes)",
        error(o));
  }
  o = pom_ros::MarkerOptions();
  o.max_triangles = -1;
  EXPECT_EQ(
      "marker option 'max_triangles' (~marker_max_triangles) must be in [0, 100000000] "
      "(0: no limit), got -1",
      error(o));
}

TEST(DisplayMesh, CacheReportsEachClusteringOnce) {
  Scene s = makeScene();
  core::ObstacleView wall = sphereWall();
  s.obstacles = {wall};
  pom_ros::DisplayMeshCache cache;
  pom_ros::MarkerOptions o;
  o.max_triangles = 500;
  const auto a = pom_ros::buildMarkers(s.input(), std_msgs::Header(), o, false, &cache);
  const auto built = cache.takeBuilds();
  ASSERT_EQ(1u, built.size());  // the tetrahedra are drawn whole
  EXPECT_EQ("obstacles#0", built[0].key);
  EXPECT_EQ(wall.mesh.triangles.size(), built[0].triangles_in);
  EXPECT_EQ(find(a, "obstacles", 0)->points.size(), 3 * built[0].triangles_out);
  EXPECT_LE(built[0].triangles_out, 500u);
  EXPECT_EQ(pom_ros::clusterMesh(wall.mesh, o.obstacle_resolution, 500).cell, built[0].cell);
  EXPECT_GE(built[0].seconds, 0.0);
  pom_ros::buildMarkers(s.input(), std_msgs::Header(), o, false, &cache);
  EXPECT_TRUE(cache.takeBuilds().empty());
}
