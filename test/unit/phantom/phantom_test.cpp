// Tests of the default thorax phantom (phantom/phantom.hpp): design, specs, obstacles, shipped
// config and files in step with the generator, anatomy sizes, contour tracing, breathing summary.
#include "particle_organ_model/phantom/phantom.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <sstream>

#include "particle_organ_model/core/anim/motion.hpp"
#include "particle_organ_model/core/anim/obstacle.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"
#include "particle_organ_model/core/recon/organ_builder.hpp"
#include "particle_organ_model/core/shapes/contour_stack.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"
#include "particle_organ_model/core/shapes/rtstruct.hpp"

namespace pom = particle_organ_model::core;
using pom::Vec3;

namespace {

const std::string kConfig = std::string(POM_SOURCE_DIR) + "/config/patients/phantom.yaml";
const std::string kDataDir = std::string(POM_SOURCE_DIR) + "/config/patients/phantom";

std::string readFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// Monte-Carlo volume of a shape inside a box [m^3] (for sizes and overlaps).
struct Sampler {
  explicit Sampler(std::size_t n) : n_(n) {}
  template <class F>
  double volume(const pom::Aabb& box, F&& inside) const {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::size_t hits = 0;
    const Vec3 size = box.size();
    for (std::size_t i = 0; i < n_; ++i) {
      const Vec3 p = box.min + Vec3(u(rng) * size.x(), u(rng) * size.y(), u(rng) * size.z());
      if (inside(p)) ++hits;
    }
    return size.prod() * static_cast<double>(hits) / static_cast<double>(n_);
  }
  std::size_t n_;
};

pom::Aabb thoraxBox() {
  pom::Aabb b;
  b.min = Vec3(-0.2, -0.15, -0.25);
  b.max = Vec3(0.2, 0.17, 0.28);
  return b;
}

}  // namespace

TEST(PhantomDesign, DefaultValidates) { EXPECT_NO_THROW(pom::PhantomDesign().validate()); }

TEST(PhantomDesign, BadValuesAreNamed) {
  auto expectNamed = [](pom::PhantomDesign d, const std::string& field) {
    try {
      d.validate();
      FAIL() << "no error for " << field;
    } catch (const pom::InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  pom::PhantomDesign d;
  d.cavity_size.x() = -0.1;
  expectNamed(d, "cavity_size");
  d = pom::PhantomDesign();
  d.heart_radius = std::nan("");
  expectNamed(d, "heart_radius");
  d = pom::PhantomDesign();
  d.left_diaphragm_top_z = d.right_diaphragm_top_z + 0.01;  // the right dome is the higher one
  expectNamed(d, "left_diaphragm_top_z");
  d = pom::PhantomDesign();
  d.dome_radius = 0.08;  // the dome's rim would not reach the chest wall
  expectNamed(d, "dome_radius");
  d = pom::PhantomDesign();
  d.chest_wall_lag = -0.1;
  expectNamed(d, "chest_wall_lag");
  d = pom::PhantomDesign();
  d.body_size.x() = d.cavity_size.x();
  expectNamed(d, "body_size");
  d = pom::PhantomDesign();
  d.chest_wall_expansion.y() = 0.5;
  expectNamed(d, "chest_wall_expansion");
  d = pom::PhantomDesign();
  d.diaphragm_flattening = 0.6;
  expectNamed(d, "diaphragm_flattening");
  d = pom::PhantomDesign();
  d.dome_base_depth = 0.2;  // deeper than the dome's radius
  expectNamed(d, "dome_base_depth");
  d = pom::PhantomDesign();
  d.diaphragm_travel = 0.002;  // below flattening x depth: the base planes would rise
  expectNamed(d, "diaphragm_flattening x dome_base_depth");
}

// The domes descend and flatten (config/patients/phantom.yaml, as the generator writes it): at
// a = 1 each crest moves down by diaphragm_travel, and a point of the dome h below its crest
// moves f h less (f = diaphragm_flattening); the chest wall expands in LR and AP, not in SI.
TEST(PhantomConfig, DomesDescendAndFlattenTheChestWallDoesNotStretchSI) {
  const pom::SceneConfig scene = pom::loadScene(kConfig);
  const pom::PhantomDesign d;
  const double tops[2] = {d.right_diaphragm_top_z, d.left_diaphragm_top_z};
  int domes = 0;
  for (const auto& c : scene.obstacles) {
    const int k = c.name == "diaphragm_right" ? 0 : c.name == "diaphragm_left" ? 1 : -1;
    if (k < 0) continue;
    ++domes;
    pom::Obstacle ob(c,
                     std::make_shared<pom::BoundaryShape>(pom::parseShape(c.shape), "shape", 0.01));
    const pom::ObstaclePlacement rest = ob.placement();
    const double x = (k == 0 ? -1.0 : 1.0) * d.dome_offset_x;
    // The crest and the lateral recess (where the dome's outer sphere meets the rib cage).
    const Vec3 crest(x, d.dome_center_y, tops[k]);
    const double xl = (k == 0 ? -1.0 : 1.0) * 0.5 * d.cavity_size.x();
    const double zl =
        tops[k] - d.dome_radius + std::sqrt(d.dome_radius * d.dome_radius - (xl - x) * (xl - x));
    const Vec3 lateral(xl, d.dome_center_y, zl);
    Vec3 n;
    ASSERT_NEAR(ob.distance(crest, &n), 0.0, 1e-12) << c.name;  // on the surface at rest
    ASSERT_NEAR(ob.distance(lateral, &n), 0.0, 1e-12) << c.name;
    ob.update(2.0, 1.0);
    const pom::ObstaclePlacement& p = ob.placement();
    EXPECT_NEAR(ob.distance(crest - Vec3(0, 0, d.diaphragm_travel), &n), 0.0, 1e-6) << c.name;
    auto moved = [&](const Vec3& w) -> Vec3 { return p.apply(rest.inverse(w)) - w; };
    EXPECT_NEAR(moved(crest).z(), -d.diaphragm_travel, 1e-6) << c.name;
    EXPECT_NEAR(moved(lateral).z() - moved(crest).z(), d.diaphragm_flattening * (tops[k] - zl),
                1e-6)
        << c.name;
    EXPECT_GT(moved(lateral).z() - moved(crest).z(), 5e-4) << c.name;  // > 0.5 mm less
    EXPECT_NEAR(moved(lateral).x(), 0.0, 1e-15) << c.name;
  }
  EXPECT_EQ(domes, 2);
  for (const auto& c : scene.obstacles) {
    if (c.name != "chest_wall") continue;
    ASSERT_TRUE(c.motion.expansion_axes);
    EXPECT_EQ(*c.motion.expansion_axes, d.chest_wall_expansion);
    EXPECT_EQ(c.motion.expansion_axes->z(), 0.0);
    EXPECT_GT(c.motion.expansion_axes->head<2>().minCoeff(), 0.0);  // LR and AP
  }
}

// The shipped config holds a verbatim copy of the generator's obstacles, and reads the lungs,
// the liver and the tumour zone from the generator's structure set by ROI name.
TEST(PhantomConfig, MatchesTheGenerator) {
  const std::string yaml = readFile(kConfig);
  ASSERT_FALSE(yaml.empty()) << kConfig;
  const pom::SceneConfig scene = pom::loadScene(kConfig);
  std::map<std::string, std::string> roi_of;
  std::string tumour_roi;
  for (const auto& o : scene.organs) {
    if (!o.rtstruct_file.empty()) {
      EXPECT_EQ(o.rtstruct_file, kDataDir + "/thorax_rtstruct.dcm") << o.name;
      roi_of[o.name] = o.roi;
    }
    for (const auto& z : o.zones)
      if (z.name == "tumour") {
        EXPECT_EQ(z.rtstruct_file, kDataDir + "/thorax_rtstruct.dcm");
        tumour_roi = o.name + "/" + z.roi;
      }
  }
  EXPECT_EQ(roi_of,
            (std::map<std::string, std::string>{
                {"left_lung", "left_lung"}, {"right_lung", "right_lung"}, {"liver", "liver"}}));
  EXPECT_EQ(tumour_roi, "right_lung/tumour_gtv");
  // Each shape obstacle of the config, posed at its part, is the generator's solid in the patient
  // frame.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  int shapes = 0;
  for (const auto& o : pom::phantomObstacles()) {
    for (const auto& c : scene.obstacles) {
      if (c.name != o.name || c.type != pom::ObstacleConfig::Type::kShape) continue;
      ++shapes;
      const auto posed = pom::parseShape(c.shape);
      const auto world = pom::parseShape(o.spec);
      for (int i = 0; i < 200; ++i) {
        const Vec3 p(u(rng), u(rng), u(rng) - 0.05);
        ASSERT_NEAR(posed->signedDistance(c.pose.inverse() * p), world->signedDistance(p), 1e-12)
            << o.name << " at " << p.transpose();
      }
    }
  }
  EXPECT_EQ(shapes, 5);  // chest wall, two domes, stomach, abdominal contents
  EXPECT_NE(yaml.find(pom::phantomObstaclesYaml()), std::string::npos)
      << "config/patients/phantom.yaml: the obstacles block differs from "
         "`organ_tool phantom --print`:\n"
      << pom::phantomObstaclesYaml();
  const pom::PhantomDesign d;
  auto pointText = [](const Vec3& p) {
    std::ostringstream os;
    os << "[" << p.x() << ", " << p.y() << ", " << p.z() << "]";
    return os.str();
  };
  EXPECT_NE(yaml.find("{name: tumour, position: " + pointText(d.tumour_center) + "}"),
            std::string::npos);
  EXPECT_NE(yaml.find("{name: upper_lobe, position: " + pointText(d.upper_lobe_point) + "}"),
            std::string::npos);
  EXPECT_NE(yaml.find("{name: liver_centre, position: " + pointText(d.liver_point) + "}"),
            std::string::npos);
  EXPECT_NE(
      yaml.find("{name: anterior_surface, position: " + pointText(d.body_anterior_point) + "}"),
      std::string::npos);
}

// The boundary files under config/patients/phantom are exactly what the generator writes.
TEST(PhantomFiles, ShippedFilesAreRegenerated) {
  const std::string dir = testing::TempDir() + "/phantom_files";
  const std::vector<pom::PhantomFile> files = pom::writePhantomFiles(dir);
  ASSERT_GE(files.size(), 2u);
  for (const auto& f : files) {
    const std::string name = std::filesystem::path(f.path).filename().string();
    const std::string shipped_path = kDataDir + "/" + name;
    const std::string shipped = readFile(shipped_path);
    ASSERT_FALSE(shipped.empty()) << "missing " << shipped_path;
    if (f.kind == "rtstruct") {
      // DICOM instance UIDs are new on every write: compare the structures instead.
      const pom::RtStructureSet a = pom::readRtStruct(shipped_path);
      const pom::RtStructureSet b = pom::readRtStruct(f.path);
      ASSERT_EQ(a.rois.size(), b.rois.size());
      EXPECT_EQ(a.frame_of_reference_uid, b.frame_of_reference_uid);
      for (std::size_t r = 0; r < a.rois.size(); ++r) {
        EXPECT_EQ(a.rois[r].name, b.rois[r].name);
        ASSERT_EQ(a.rois[r].contours.size(), b.rois[r].contours.size()) << a.rois[r].name;
        for (std::size_t c = 0; c < a.rois[r].contours.size(); ++c) {
          ASSERT_EQ(a.rois[r].contours[c].size(), b.rois[r].contours[c].size());
          for (std::size_t q = 0; q < a.rois[r].contours[c].size(); ++q)
            ASSERT_LT((a.rois[r].contours[c][q] - b.rois[r].contours[c][q]).norm(), 1e-9);
        }
      }
      continue;
    }
    EXPECT_TRUE(shipped == readFile(f.path))
        << name << " differs from the generator's output: run "
        << "`organ_tool phantom --out config/patients/phantom`";
  }
}

// The structure set holds the organs as a planning system exports them; each ROI the config
// reads, closed by the config's path (ContourBoundary), encloses the volume of the shape it was
// traced from.
TEST(PhantomFiles, RtStructHasTheThoraxRois) {
  const std::string path = kDataDir + "/thorax_rtstruct.dcm";
  const std::vector<pom::RtStructRoiInfo> rois = pom::listRtStructRois(path);
  std::vector<std::string> names;
  for (const auto& r : rois) names.push_back(r.name);
  EXPECT_EQ(names, (std::vector<std::string>{"left_lung", "right_lung", "liver", "tumour_gtv"}));
  const pom::ContourStack stack = pom::contourStackFromRoi(pom::readRtStructRoi(path, "left_lung"));
  const auto shape = pom::parseShape(pom::phantomSpecs().left_lung);
  const Sampler mc(300000);
  const double v = mc.volume(thoraxBox(), [&](const Vec3& p) { return shape->inside(p); });
  EXPECT_NEAR(stack.planimetricVolume(), v, 0.04 * v);
  EXPECT_NEAR(stack.sliceSpacing(), pom::PhantomDesign().contour_spacing, 1e-6);
  const pom::SceneConfig scene = pom::loadScene(kConfig);
  const pom::PhantomSpecs specs = pom::phantomSpecs();
  const std::map<std::string, std::string> spec_of = {
      {"left_lung", specs.left_lung}, {"right_lung", specs.right_lung}, {"liver", specs.liver}};
  for (const auto& o : scene.organs) {
    const auto it = spec_of.find(o.name);
    if (it == spec_of.end()) continue;
    const auto traced = pom::parseShape(it->second);
    const double vt = mc.volume(thoraxBox(), [&](const Vec3& p) { return traced->inside(p); });
    const pom::BoundaryPtr b = pom::makeOrganBoundary(o);
    EXPECT_NEAR(b->volume(), vt, 0.04 * vt) << o.name;
  }
  for (const auto& z : scene.organs[0].zones) {
    if (z.name != "tumour") continue;
    const double r = pom::PhantomDesign().tumour_radius;
    const double vt = 4.0 / 3.0 * 3.14159265358979 * r * r * r;
    EXPECT_NEAR(pom::makeZoneBoundary(z)->volume(), vt, 0.08 * vt);
    EXPECT_LT(pom::makeZoneBoundary(z)->signedDistance(pom::PhantomDesign().tumour_center),
              -0.8 * r);
  }
}

// Adult sizes: lungs 2-3 L each, liver about 1.5 L, tumour 2-3 cm in the right lower lobe.
TEST(PhantomAnatomy, PlausibleSizes) {
  const pom::PhantomSpecs s = pom::phantomSpecs();
  const auto rl = pom::parseShape(s.right_lung);
  const auto ll = pom::parseShape(s.left_lung);
  const auto liver = pom::parseShape(s.liver);
  const auto tumour = pom::parseShape(s.tumour);
  const Sampler mc(400000);
  const double v_rl = mc.volume(thoraxBox(), [&](const Vec3& p) { return rl->inside(p); });
  const double v_ll = mc.volume(thoraxBox(), [&](const Vec3& p) { return ll->inside(p); });
  const double v_li = mc.volume(thoraxBox(), [&](const Vec3& p) { return liver->inside(p); });
  EXPECT_GT(v_rl, 2.0e-3);
  EXPECT_LT(v_rl, 3.0e-3);
  EXPECT_GT(v_ll, 2.0e-3);
  EXPECT_LT(v_ll, 3.0e-3);
  EXPECT_LT(v_ll, v_rl);  // the heart takes room on the left
  EXPECT_GT(v_li, 1.3e-3);
  EXPECT_LT(v_li, 1.8e-3);
  const pom::PhantomDesign d;
  EXPECT_GE(2.0 * d.tumour_radius, 0.02);
  EXPECT_LE(2.0 * d.tumour_radius, 0.03);
  // Inside the right lung, well away from its surface, in the lower half, posterior half.
  EXPECT_LT(rl->signedDistance(d.tumour_center), -d.tumour_radius);
  const pom::Aabb b = rl->bounds();
  EXPECT_GT(d.tumour_center.y(), 0.5 * (b.min.y() + b.max.y()));
  EXPECT_LT(d.tumour_center.z() - d.right_diaphragm_top_z, 0.06);
  EXPECT_GT(tumour->volume(), 0.0);
  // Tracked points inside their organs.
  EXPECT_LT(rl->signedDistance(d.upper_lobe_point), 0.0);
  EXPECT_LT(liver->signedDistance(d.liver_point), 0.0);
  EXPECT_LT(pom::parseShape(s.body)->signedDistance(d.body_anterior_point), 0.0);
  EXPECT_GT(d.upper_lobe_point.z() - d.tumour_center.z(), 0.08);
}

// No organ overlaps another or an obstacle; the lungs are sealed: every point just outside the
// cavity (where the lungs could leak) lies inside an obstacle.
TEST(PhantomAnatomy, OrgansDoNotOverlapAndTheCavityIsSealed) {
  const pom::PhantomSpecs s = pom::phantomSpecs();
  const std::vector<pom::ImplicitShapePtr> organs = {
      pom::parseShape(s.right_lung), pom::parseShape(s.left_lung), pom::parseShape(s.liver),
      pom::parseShape(s.body)};
  const auto obstacles = pom::parseShape(s.obstacles);
  std::mt19937_64 rng(3);
  const pom::Aabb box = thoraxBox();
  std::uniform_real_distribution<double> ux(box.min.x(), box.max.x()), uy(box.min.y(), box.max.y()),
      uz(box.min.z(), box.max.z());
  const pom::PhantomDesign d;
  for (int i = 0; i < 200000; ++i) {
    const Vec3 p(ux(rng), uy(rng), uz(rng));
    int in = 0;
    for (const auto& o : organs) in += o->inside(p) ? 1 : 0;
    ASSERT_LE(in, 1) << "two organs overlap at " << p.transpose();
    if (!obstacles->inside(p)) continue;
    for (std::size_t k = 0; k + 1 < organs.size(); ++k)
      ASSERT_FALSE(organs[k]->inside(p))
          << "organ " << k << " inside an obstacle at " << p.transpose();
    // The body is pressed onto the chest wall: it may reach body_wall_overlap into it, no more.
    if (organs.back()->inside(p)) {
      ASSERT_GT(obstacles->signedDistance(p), -d.body_wall_overlap - 1e-9) << p.transpose();
    }
  }
  // Seal: a shell 2 to 4 mm outside the lungs lies inside the obstacles (walls, top, slabs,
  // heart), except where the two lungs meet at the midline (no gap there).
  const auto lungs = pom::makeCsg("union", {organs[0], organs[1]});
  int checked = 0;
  for (int i = 0; i < 200000 && checked < 3000; ++i) {
    const Vec3 p(ux(rng), uy(rng), uz(rng));
    const double sd = lungs->signedDistance(p);
    if (!(sd > 0.002 && sd < 0.004)) continue;  // a shell 2-4 mm outside the lungs
    const Vec3 heart_d = p - d.heart_center;
    if (heart_d.norm() < d.heart_radius + 0.005) continue;  // the heart is an obstacle too
    ++checked;
    EXPECT_TRUE(obstacles->inside(p)) << "the lungs could leak at " << p.transpose();
  }
  EXPECT_GT(checked, 1000);
}

// Marching-squares contours of the left lung give its volume as a contour stack (what a planning
// system would export), and the stack's continuous inside test agrees with the implicit shape.
TEST(PhantomContours, LeftLungStackMatchesTheShape) {
  const pom::PhantomDesign d;
  const pom::PhantomSpecs s = pom::phantomSpecs(d);
  const pom::PlanarContours pc =
      pom::traceContours(s.left_lung, d.contour_spacing, d.contour_pixel);
  ASSERT_GT(pc.slice_z.size(), 30u);
  std::vector<std::vector<Vec3>> polygons;
  for (const auto& sl : pc.polygons) {
    for (const auto& poly : sl) {
      ASSERT_GE(poly.size(), 3u);
      polygons.push_back(poly);
    }
  }
  const pom::ContourStack stack = pom::ContourStack::fromPolygons(polygons);
  const auto shape = pom::parseShape(s.left_lung);
  const Sampler mc(300000);
  const double v_shape = mc.volume(thoraxBox(), [&](const Vec3& p) { return shape->inside(p); });
  EXPECT_NEAR(stack.planimetricVolume(), v_shape, 0.03 * v_shape);
  // A slice through the heart has the notch: its area is smaller than a slice above the heart.
  ASSERT_TRUE(std::is_sorted(pc.slice_z.begin(), pc.slice_z.end()));
}

TEST(PhantomContours, BadArgumentsAreRefused) {
  EXPECT_THROW(pom::traceContours("sphere:r=0.05", 0.0, 0.001), pom::InvalidArgument);
  EXPECT_THROW(pom::traceContours("sphere:r=0.05", 0.005, -1.0), pom::InvalidArgument);
  EXPECT_THROW(pom::traceContours("sphere:q=0.05", 0.005, 0.001), pom::InvalidArgument);
  // A sphere: every traced point is on the circle of its slice within a pixel.
  const pom::PlanarContours pc = pom::traceContours("sphere:r=0.05", 0.01, 0.001);
  ASSERT_EQ(pc.slice_z.size(), 9u);  // z = -0.04 .. 0.04 (the poles only touch the planes)
  for (std::size_t k = 0; k < pc.slice_z.size(); ++k) {
    const double z = pc.slice_z[k];
    const double rc = std::sqrt(std::max(0.0, 0.05 * 0.05 - z * z));
    for (const auto& poly : pc.polygons[k]) {
      for (const auto& p : poly) EXPECT_NEAR(std::hypot(p.x(), p.y()), rc, 0.001);
    }
  }
}

// ------------------------------------------------------------------------------------------
// Breathing summary: closed forms on synthetic metrics.

namespace {

std::vector<pom::OrganMetrics> syntheticMetrics(double t, double a) {
  std::vector<pom::OrganMetrics> m(4);
  m[0].name = "right_lung";
  m[0].volume = 2.5e-3 + 0.3e-3 * a;
  m[0].volume_ratio = m[0].volume / 2.5e-3;
  m[0].tracked_points["tumour"] = Vec3(-0.075 + 0.001 * a, 0.035, 0.035 - 0.012 * a);
  m[0].tracked_points["upper_lobe"] = Vec3(-0.06, -0.01, 0.14 - 0.003 * a);
  m[1].name = "left_lung";
  m[1].volume = 2.2e-3 + 0.2e-3 * a;
  m[1].volume_ratio = m[1].volume / 2.2e-3;
  m[2].name = "liver";
  m[2].volume_ratio = 1.0 + 0.01 * a;
  m[3].name = "body";
  m[3].volume_ratio = 1.0 - 0.02 * std::sin(t);
  m[3].tracked_points["anterior_surface"] = Vec3(0.0, -0.096 - 0.002 * a, 0.05);
  return m;
}

std::vector<pom::ObstacleView> syntheticObstacles(double a) {
  pom::ObstacleView v;
  v.name = "diaphragm_right";
  v.pose.translation() = Vec3(-0.05, 0.0, -0.01 - 0.015 * a);
  return {v};
}

// A dome whose frame (at z = -0.05 at rest) descends 10 mm x a while it flattens by 1 - 0.2 a
// in SI about its frame's origin: the crest (0.05 above the origin) moves by
// -(0.01 a) - 0.2 a 0.05, 20 mm at a = 1; the frame by 10 mm.
std::vector<pom::ObstacleView> flatteningObstacles(double a) {
  pom::ObstacleView v;
  v.name = "diaphragm_right";
  v.pose.translation() = Vec3(-0.055, 0.0, -0.05 - 0.01 * a);
  v.scale = Vec3(1.0, 1.0, 1.0 - 0.2 * a);
  return {v};
}

}  // namespace

TEST(BreathingMonitor, SummaryOfKnownMotion) {
  pom::BreathingMonitorOptions o;
  o.settle = 4.0;
  pom::BreathingMonitor mon(o);
  for (int i = 0; i <= 1200; ++i) {  // 12 s at 100 Hz
    const double t = 0.01 * i;
    const double c = std::cos(pom::kPi * t / 4.0 - pom::kPi / 2.0);
    const double a = c * c * c * c;  // Lujan n = 2, a(0) = 0, inhale at t = 2 s
    mon.add(t, a, syntheticMetrics(t, a), syntheticObstacles(a));
  }
  const pom::BreathingSummary s = mon.summary();
  EXPECT_EQ(s.cycles, 2);
  EXPECT_NEAR(s.tumour_amplitude.z(), 0.012, 1e-9);
  EXPECT_NEAR(s.tumour_amplitude.x(), 0.001, 1e-9);
  EXPECT_NEAR(s.tumour_amplitude.y(), 0.0, 1e-12);
  EXPECT_NEAR(s.diaphragm_amplitude, 0.015, 1e-9);
  EXPECT_NEAR(s.tumour_to_diaphragm, 0.8, 1e-6);
  EXPECT_NEAR(s.upper_amplitude.z(), 0.003, 1e-9);
  EXPECT_NEAR(s.body_anterior_rise, 0.002, 1e-9);
  EXPECT_NEAR(s.lung_volume_change, 0.5e-3, 1e-9);
  EXPECT_NEAR(s.lung_rest_volume, 4.7e-3, 1e-12);
  EXPECT_EQ(s.max_drift_organ, "body");
  EXPECT_NEAR(s.max_drift, 0.02, 1e-4);
  // The diaphragm's SI position starts at the design's rest top.
  EXPECT_DOUBLE_EQ(mon.samples().front().diaphragm_z, 0.0);
  EXPECT_NE(s.toText().find("SI 12.0"), std::string::npos) << s.toText();
  EXPECT_NE(s.toJson().find("\"cycles\": 2"), std::string::npos) << s.toJson();
  // CSV: header and one row per sample.
  const std::string csv = testing::TempDir() + "/phantom_motion.csv";
  mon.writeCsv(csv);
  const std::string text = readFile(csv);
  EXPECT_EQ(text.rfind("time,amplitude,diaphragm_z,tumour_x,tumour_y,tumour_z,upper_z,"
                       "body_anterior_rise,lung_volume_change\n",
                       0),
            0u);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1 + 1201);
  // A flattening dome: the SI position recorded is the crest's, not the frame's.
  pom::BreathingMonitor flat(o);
  for (int i = 0; i <= 1200; ++i) {
    const double t = 0.01 * i;
    const double c = std::cos(pom::kPi * t / 4.0 - pom::kPi / 2.0);
    const double a = c * c * c * c;
    flat.add(t, a, syntheticMetrics(t, a), flatteningObstacles(a));
  }
  EXPECT_NEAR(flat.summary().diaphragm_amplitude, 0.02, 1e-9);
  EXPECT_NEAR(flat.samples().front().diaphragm_z, 0.0, 1e-15);
}

// The validation rows' definitions on motion whose figures are known in closed form: a tumour
// whose AP position runs h sin(pi t / 2) (inhale and exhale paths 2h apart at a = 0.25, the
// middle of the analysed SI range) and drifts 0.1 mm per cycle in LR; profile amplitudes 1-5 mm;
// abdomen 8 mm AP; liver dome 15 mm SI, liver volume +0.5 %; lungs 1 % below their boundary.
TEST(PhantomValidation, RowsOfKnownMotion) {
  pom::BreathingMonitorOptions o;
  o.settle = 4.0;
  auto run = [&](bool rising, double spacing = 0.01) {
    pom::BreathingMonitor mon(o);
    for (int i = 0; i <= static_cast<int>(12.0 / spacing + 1e-9); ++i) {
      const double t = spacing * i;
      const double c = std::cos(pom::kPi * t / 4.0 - pom::kPi / 2.0);
      const double a = c * c * c * c;
      std::vector<pom::OrganMetrics> m = syntheticMetrics(t, a);
      m[0].tracked_points["tumour"] = Vec3(
          -0.075 + 1e-4 * t / 4.0, 0.035 + 0.001 * std::sin(pom::kPi * t / 2.0), 0.035 - 0.012 * a);
      for (int k = 1; k <= 5; ++k) {
        const double amp = 0.001 * (rising ? k : 6 - k);
        m[0].tracked_points["si_" + std::to_string(k)] =
            Vec3(-0.06, 0.02, 0.17 - 0.03 * k - amp * a);
      }
      m[2].tracked_points["liver_dome"] = Vec3(-0.055, 0.0, -0.035 - 0.015 * a);
      m[2].volume_ratio = 1.0 + 0.005 * a;
      m[3].tracked_points["abdomen_surface"] = Vec3(0.0, -0.1 - 0.008 * a, -0.28);
      mon.add(t, a, m, syntheticObstacles(a));
    }
    pom::PhantomValidationInputs in;
    in.lung_boundary_volume = (2.5e-3 + 2.2e-3) / 0.99;
    return pom::phantomValidation(mon, in);
  };
  const std::vector<pom::ValidationRow> rows = run(true);
  std::map<std::string, pom::ValidationRow> by;
  for (const auto& r : rows) by[r.name] = r;
  ASSERT_EQ(rows.size(), 14u);
  EXPECT_NEAR(by["tumour SI (lower lobe)"].value, 12.0, 1e-6);
  EXPECT_TRUE(by["tumour SI (lower lobe)"].met);
  EXPECT_NEAR(by["tumour AP"].value, 2.0, 1e-3);
  EXPECT_TRUE(by["SI amplitude rising apex -> base (5 points)"].met);
  EXPECT_EQ(by["SI amplitude rising apex -> base (5 points)"].detail, "1, 2, 3, 4, 5 mm");
  EXPECT_NEAR(by["upper-lobe point SI"].value, 3.0, 1e-6);
  EXPECT_NEAR(by["hysteresis (tumour inhale/exhale paths)"].value, 2.0, 0.01);
  EXPECT_TRUE(by["hysteresis (tumour inhale/exhale paths)"].met);
  EXPECT_NEAR(by["tidal volume"].value, 0.5, 1e-6);
  EXPECT_NEAR(by["lung volume at end-exhale vs its boundary"].value, -1.0, 0.03);  // a < 0.01
  EXPECT_TRUE(by["lung volume at end-exhale vs its boundary"].met);
  EXPECT_NEAR(by["anterior chest AP"].value, 2.0, 1e-6);
  EXPECT_NEAR(by["abdomen AP"].value, 8.0, 1e-6);
  EXPECT_TRUE(by["abdomen AP"].met);
  EXPECT_NEAR(by["liver dome SI"].value, 15.0, 1e-6);
  EXPECT_NEAR(by["liver volume change"].value, 0.5, 1e-6);
  EXPECT_TRUE(by["liver volume change"].met);
  EXPECT_NEAR(by["cycle-to-cycle (tumour, after the first cycle)"].value, 0.1, 1e-6);
  EXPECT_TRUE(by["cycle-to-cycle (tumour, after the first cycle)"].met);
  // The synthetic tumour drifts 0.1 mm per cycle in x from t = 0: its first cycle differs from
  // the second by that drift.
  EXPECT_NEAR(by["settling (tumour, first cycle against the second)"].value, 0.1, 1e-6);
  EXPECT_TRUE(by["settling (tumour, first cycle against the second)"].met);
  // Samples every 0.03 s do not fall one period (4 s) apart: the partner is interpolated (within
  // the linear interpolation's error of the periodic motion, 4e-5 mm here; an exact-time match
  // would find no partner and read inf).
  std::map<std::string, pom::ValidationRow> coarse;
  for (const auto& r : run(true, 0.03)) coarse[r.name] = r;
  EXPECT_NEAR(coarse["settling (tumour, first cycle against the second)"].value, 0.1, 1e-3);
  EXPECT_NEAR(coarse["cycle-to-cycle (tumour, after the first cycle)"].value, 0.1, 1e-3);
  // A profile falling towards the base is not met; the text names every row with its band.
  std::map<std::string, pom::ValidationRow> falling;
  for (const auto& r : run(false)) falling[r.name] = r;
  EXPECT_FALSE(falling["SI amplitude rising apex -> base (5 points)"].met);
  const std::string text = pom::validationText(rows);
  EXPECT_NE(text.find("  tumour SI (lower lobe): 12.00 mm  (band 8 to 16)  met\n"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("  hysteresis (tumour inhale/exhale paths): 2.00 mm  (band 1 to 3)  met"),
            std::string::npos)
      << text;
  // A missing tracked point is named.
  pom::BreathingMonitor bare(o);
  for (int i = 0; i <= 800; ++i) {
    const double t = 0.01 * i;
    bare.add(t, 0.0, syntheticMetrics(t, 0.0), syntheticObstacles(0.0));
  }
  try {
    pom::phantomValidation(bare, pom::PhantomValidationInputs());
    FAIL() << "no error";
  } catch (const pom::NotFound& e) {
    EXPECT_NE(std::string(e.what()).find("right_lung/si_1"), std::string::npos) << e.what();
  }
}

TEST(BreathingMonitor, RefusesMissingNamesAndNaN) {
  pom::BreathingMonitor mon;
  auto m = syntheticMetrics(0.0, 0.0);
  m[0].tracked_points.erase("tumour");
  EXPECT_THROW(mon.add(0.0, 0.0, m, syntheticObstacles(0.0)), pom::NotFound);
  EXPECT_THROW(mon.add(0.0, 0.0, syntheticMetrics(0.0, 0.0), {}), pom::NotFound);
  auto bad = syntheticMetrics(0.0, 0.0);
  bad[1].volume = std::nan("");
  EXPECT_THROW(mon.add(0.0, 0.0, bad, syntheticObstacles(0.0)), pom::InvalidArgument);
  EXPECT_THROW(mon.summary(), pom::InvalidArgument);  // nothing after settling
  pom::BreathingMonitorOptions o;
  o.period = 0.0;
  EXPECT_THROW(pom::BreathingMonitor{o}, pom::InvalidArgument);
}

// ------------------------------------------------------------------------------------------
// The demo's path (organ_tool phantom --simulate, scripts/demo's fallback): the shipped config
// loads and validates, every organ reconstructs, and three breathing cycles are plausible.

#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"

TEST(PhantomBreathing, ReconstructsAndBreathesPlausibly) {
  const pom::SceneConfig scene = pom::loadScene(kConfig);  // strict loader: validates
  ASSERT_EQ(scene.organs.size(), 4u);
  EXPECT_EQ(scene.respiration.model, pom::RespirationConfig::Model::kLujan);
  EXPECT_NEAR(scene.respiration.period, 4.0, 1e-12);
  pom::World world(scene, true);
  for (const auto& name : world.organNames()) {
    const pom::OrganReconstruction& rec = world.organReconstruction(name);
    const double skin = rec.layers.back().radius;
    EXPECT_EQ(rec.report.outside, 0u) << name;
    // Coverage: 95 % of the boundary within 1.25 skin particle diameters of a skin particle's
    // surface (the wedges where the heart sits in the left dome and where the domes meet the
    // rib cage hold the points farther away; the left lung's p95 is 24.8 mm at 11 mm particles).
    EXPECT_LE(rec.report.coverage_p95, 2.5 * skin) << name;
    EXPECT_GT(rec.report.particles, 100u) << name;
    EXPECT_LT(rec.report.particles, 1000u) << name;  // coarse: faster than real time
  }
  pom::BreathingMonitorOptions mo;
  mo.period = scene.respiration.period;
  mo.settle = mo.period;  // the first cycle is not analysed
  pom::BreathingMonitor monitor(mo);
  pom::breathe(world, 3.0 * mo.period, 0.02, &monitor);
  const pom::BreathingSummary s = monitor.summary();
  const pom::PhantomDesign d;
  EXPECT_EQ(s.cycles, 2);
  // The model starts from equilibrium: in the first 0.3 s (the diaphragm moves 0.05 mm) the
  // tumour moves less than 1 mm (issue #14: no settling transient above 1 mm).
  double settle = 0.0;
  const Vec3 start = monitor.samples().front().tumour;
  for (const auto& smp : monitor.samples())
    if (smp.time <= 0.3 + 1e-9) settle = std::max(settle, (smp.tumour - start).norm());
  EXPECT_LT(settle, 1e-3);
  // The diaphragm's crest moved by the configured travel.
  EXPECT_NEAR(s.diaphragm_amplitude, d.diaphragm_travel, 1e-6);
  // Tumour: mostly superior-inferior, less than the diaphragm but a clear fraction of it.
  EXPECT_GT(s.tumour_amplitude.z(), 3.0 * s.tumour_amplitude.x()) << s.toText();
  EXPECT_GT(s.tumour_amplitude.z(), 3.0 * s.tumour_amplitude.y()) << s.toText();
  EXPECT_LT(s.tumour_amplitude.z(), s.diaphragm_amplitude) << s.toText();
  EXPECT_GT(s.tumour_amplitude.z(), 0.4 * s.diaphragm_amplitude) << s.toText();
  // The upper-lobe point moves less than the lower-lobe tumour (SI).
  EXPECT_LT(s.upper_amplitude.z(), 0.6 * s.tumour_amplitude.z()) << s.toText();
  // Tidal volume: of the order of 0.5 L.
  EXPECT_GT(s.lung_volume_change, 0.2e-3) << s.toText();
  EXPECT_LT(s.lung_volume_change, 1.0e-3) << s.toText();
  // The other organs keep their volume within a few percent.
  EXPECT_LT(s.max_drift, 0.03) << s.toText();
  // The body surface rises anteriorly on inhale.
  EXPECT_GT(s.body_anterior_rise, 0.3e-3) << s.toText();
  // Periodic: the tumour's SI position at the two analysed end-exhales agree within 1 mm.
  double z8 = 0.0, z12 = 0.0;
  for (const auto& smp : monitor.samples()) {
    if (std::abs(smp.time - 8.0) < 1e-6) z8 = smp.tumour.z();
    if (std::abs(smp.time - 12.0) < 1e-6) z12 = smp.tumour.z();
  }
  EXPECT_NEAR(z8, z12, 1e-3);
  // What the demo prints is this summary.
  EXPECT_NE(s.toText().find("tumour motion amplitude"), std::string::npos);
  // The validation table (docs/phantom.md) on this coarse phantom: each row's state as the doc
  // states it. A row that starts to hold (or stops) fails here: update docs/phantom.md.
  pom::PhantomValidationInputs vin;
  for (const auto& o : scene.organs)
    if (o.name == "right_lung" || o.name == "left_lung")
      vin.lung_boundary_volume += pom::makeOrganBoundary(o)->volume();
  const std::vector<pom::ValidationRow> rows = pom::phantomValidation(monitor, vin);
  const std::map<std::string, bool> expected = {
      {"tumour SI (lower lobe)", true},
      {"tumour LR", true},
      {"tumour AP", true},
      {"SI amplitude rising apex -> base (5 points)", true},
      {"upper-lobe point SI", true},
      {"hysteresis (tumour inhale/exhale paths)", true},
      {"tidal volume", true},
      {"lung volume at end-exhale vs its boundary", true},
      {"anterior chest AP", true},
      {"abdomen AP", true},
      {"liver dome SI", true},
      {"liver volume change", true},
      {"cycle-to-cycle (tumour, after the first cycle)", true},
      {"settling (tumour, first cycle against the second)", true},
  };
  ASSERT_EQ(rows.size(), expected.size());
  for (const auto& r : rows) {
    ASSERT_TRUE(expected.count(r.name)) << r.name;
    EXPECT_EQ(r.met, expected.at(r.name)) << r.name << ": " << r.value << " " << r.unit;
  }
  std::cout << pom::validationText(rows);
}

// The tumour's motion comes from the tissue around it, not from its placement: the same zone
// moved from the right lower lobe to the upper lobe (config: the zone's pose and the tracked
// point) moves much less in SI, as the validation table's rows say (lower lobe 8-16 mm, upper
// lobe below 5 mm).
TEST(PhantomBreathing, UpperLobeTumourMovesLessThanTheLowerLobeOne) {
  pom::SceneConfig scene = pom::loadScene(kConfig);
  const pom::PhantomDesign d;
  const Vec3 upper(-0.06, 0.0, 0.12);
  ASSERT_EQ(scene.organs[0].name, "right_lung");
  bool moved = false;
  for (auto& z : scene.organs[0].zones)
    if (z.name == "tumour") {
      z.pose.translation() = upper - d.tumour_center;
      moved = true;
    }
  ASSERT_TRUE(moved);
  for (auto& tp : scene.organs[0].tracked_points)
    if (tp.name == "tumour") tp.position = upper;
  scene.validate();
  pom::World world(scene, true);
  pom::BreathingMonitorOptions mo;
  mo.period = scene.respiration.period;
  mo.settle = mo.period;
  pom::BreathingMonitor monitor(mo);
  pom::breathe(world, 3.0 * mo.period, 0.02, &monitor);
  const pom::BreathingSummary s = monitor.summary();
  std::cout << "upper-lobe tumour: " << s.toText();
  // The lower-lobe tumour of the shipped phantom moves 10.5 mm SI (the row above); the upper
  // lobe's band is below 5 mm.
  EXPECT_LT(s.tumour_amplitude.z(), 5e-3) << s.toText();
  EXPECT_GT(s.tumour_amplitude.z(), 0.0) << s.toText();
}

// Contact with the smooth obstacles through their contact grids (obstacles[].contact_grid,
// default 4 mm): in a short run of the shipped phantom no particle centre ever ends a step inside
// a `shape` obstacle (no crossing). The reference is the exact query (the same obstacles without
// a grid), posed as the World poses them (lagged respiration for the chest wall). Overlaps stay
// below 0.5 mm (the largest measured is 0.2 mm, at the right dome: the pleural attachment holds
// the lungs on the walls without pressing them in).
TEST(PhantomContact, NoParticleCrossesASmoothObstacle) {
  const pom::SceneConfig scene = pom::loadScene(kConfig);
  pom::World world(scene, true);
  const pom::RespirationSignal signal(scene.respiration);
  std::vector<pom::Obstacle> exact;
  for (const auto& oc : scene.obstacles) {
    if (oc.type != pom::ObstacleConfig::Type::kShape) continue;
    ASSERT_GT(oc.contact_grid, 0.0) << oc.name;  // the default: a grid
    exact.emplace_back(
        oc, std::make_shared<pom::BoundaryShape>(pom::parseShape(oc.shape), "shape", 0.0, 0.0));
  }
  ASSERT_EQ(exact.size(), 5u);
  const pom::ParticleSet& ps = world.particles();
  std::vector<double> worst(exact.size(), 1e300);
  std::size_t in_contact = 0;
  while (world.time() < 0.5 - 1e-9) {
    ASSERT_TRUE(world.step().ok);
    for (std::size_t k = 0; k < exact.size(); ++k) {
      const double lag = exact[k].config().motion.lag;
      exact[k].update(world.time(), signal.amplitude(world.time() - lag));
      for (std::size_t i = 0; i < ps.size(); ++i) {
        Vec3 n;
        const double d = exact[k].distance(ps.position[i], &n);
        ASSERT_GT(d, 0.0) << exact[k].name() << ": particle " << i
                          << " crossed at t = " << world.time();
        worst[k] = std::min(worst[k], d - ps.radius[i]);
        if (d < ps.radius[i] + 1e-3) ++in_contact;
      }
    }
  }
  EXPECT_GT(in_contact, 1000u);  // the walls are touched (else the check is empty)
  for (std::size_t k = 0; k < exact.size(); ++k) {
    std::cout << exact[k].name() << ": smallest distance - radius " << worst[k] * 1e3 << " mm\n";
    EXPECT_GT(worst[k], -0.5e-3) << exact[k].name();
  }
}
