// Organs and zones whose boundary is an RTSTRUCT ROI (`rtstruct: FILE, roi: NAME`): the file is
// resolved against the config's directory and read through the RTSTRUCT reader and the
// contour-stack boundary; a missing file, an unknown ROI and an ROI without closed contours are
// config errors at their key.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/recon/organ_builder.hpp"
#include "particle_organ_model/core/shapes/rtstruct.hpp"

using namespace particle_organ_model::core;
using pom_test::TempDir;

namespace {

/// Circles of a sphere of radius r about c on slices 2 mm apart (64-gons), in metres.
std::vector<std::vector<Vec3>> sphereContours(const Vec3& c, double r) {
  std::vector<std::vector<Vec3>> out;
  for (double z = -r + 0.001; z < r; z += 0.002) {
    const double rr = std::sqrt(r * r - z * z);
    std::vector<Vec3> poly;
    for (int k = 0; k < 64; ++k) {
      const double a = 2.0 * kPi * k / 64;
      poly.push_back(c + Vec3(rr * std::cos(a), rr * std::sin(a), z));
    }
    out.push_back(poly);
  }
  return out;
}

/// rs.dcm in `dir`: a 40 mm ball "Ball", a 10 mm ball "Core" inside it (off centre), a marker
/// ROI and an ROI of open contours only.
void writeSet(const TempDir& dir) {
  RtStructureSet set;
  RtStructRoi ball;
  ball.number = 1;
  ball.name = "Ball";
  ball.contours = sphereContours(Vec3(0.01, -0.02, 0.03), 0.02);
  RtStructRoi core;
  core.number = 2;
  core.name = "Core";
  core.interpreted_type = "GTV";
  core.contours = sphereContours(Vec3(0.015, -0.02, 0.03), 0.008);
  RtStructRoi marker;
  marker.number = 3;
  marker.name = "Marker";
  marker.interpreted_type = "MARKER";
  marker.markers = {Vec3(0.01, -0.02, 0.03)};
  RtStructRoi open;
  open.number = 4;
  open.name = "Line";
  open.open_contours = {{Vec3(0, 0, 0), Vec3(0.01, 0, 0), Vec3(0.01, 0.01, 0)}};
  set.rois = {ball, core, marker, open};
  writeRtStruct(dir.file("rs.dcm"), set);
}

std::string scene(const std::string& organ_source, const std::string& zone = "") {
  return "name: t\nduration: 0.1\ngravity: [0, 0, 0]\n"
         "integrator: {method: semi_implicit_euler, dt: 1.0e-4}\n"
         "organs:\n"
         "  - name: ball\n" +
         organ_source +
         "    layers:\n"
         "      - {name: skin, radius: 0.003}\n" +
         zone;
}

/// The directory itself (no trailing separator), as a config's directory is given.
std::string baseOf(const TempDir& dir) {
  const std::string f = dir.file("x");
  return f.substr(0, f.size() - 2);
}

std::string errorOf(const std::string& text, const std::string& base_dir) {
  try {
    parseScene(text, "scene.yaml", base_dir);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(OrganRtStruct, OrganBoundaryIsTheRoisContourBoundary) {
  TempDir dir;
  writeSet(dir);
  const SceneConfig sc =
      parseScene(scene("    rtstruct: rs.dcm\n    roi: Ball\n"), "scene.yaml", baseOf(dir));
  ASSERT_EQ(sc.organs.size(), 1u);
  EXPECT_EQ(sc.organs[0].rtstruct_file, dir.file("rs.dcm"));  // relative to the config
  EXPECT_EQ(sc.organs[0].roi, "Ball");
  const BoundaryPtr b = makeOrganBoundary(sc.organs[0]);
  // The same field as the contour stack read directly (the path of ~reconstruct).
  const ContourBoundary direct(contourStackFromRoi(readRtStructRoi(dir.file("rs.dcm"), "Ball")));
  for (const Vec3& p : {Vec3(0.01, -0.02, 0.03), Vec3(0.025, -0.02, 0.03), Vec3(0.01, 0.0, 0.04),
                        Vec3(0.05, 0.05, 0.05)})
    EXPECT_EQ(b->signedDistance(p), direct.signedDistance(p)) << p.transpose();
  // Metres: the 20 mm ball (DICOM mm) has its centre 20 mm inside and its volume 4/3 pi r^3.
  EXPECT_NEAR(b->signedDistance(Vec3(0.01, -0.02, 0.03)), -0.02, 0.001);
  EXPECT_NEAR(b->volume(), 4.0 / 3.0 * kPi * 0.02 * 0.02 * 0.02, 0.03 * 3.35e-5);
  EXPECT_GT(b->signedDistance(Vec3(0.05, 0.05, 0.05)), 0.0);
}

TEST(OrganRtStruct, PoseMovesTheRoi) {
  TempDir dir;
  writeSet(dir);
  const SceneConfig sc =
      parseScene(scene("    rtstruct: rs.dcm\n    roi: Ball\n    pose: {position: [0.1, 0, 0]}\n"),
                 "scene.yaml", baseOf(dir));
  const BoundaryPtr b = makeOrganBoundary(sc.organs[0]);
  EXPECT_NEAR(b->signedDistance(Vec3(0.11, -0.02, 0.03)), -0.02, 0.001);
  EXPECT_GT(b->signedDistance(Vec3(0.01, -0.02, 0.03)), 0.0);
}

TEST(OrganRtStruct, ErrorsNameTheKeyAndWhatIsWrong) {
  TempDir dir;
  writeSet(dir);
  const std::string base = baseOf(dir);
  const std::string missing = errorOf(scene("    rtstruct: none.dcm\n    roi: Ball\n"), base);
  EXPECT_NE(missing.find("organs[0].rtstruct: RTSTRUCT file not found: " + dir.file("none.dcm")),
            std::string::npos)
      << missing;
  const std::string unknown = errorOf(scene("    rtstruct: rs.dcm\n    roi: Lung\n"), base);
  EXPECT_NE(unknown.find("organs[0].roi: RTSTRUCT " + dir.file("rs.dcm") +
                         ": no ROI named 'Lung' (available: 'Ball', 'Core', 'Marker', 'Line')"),
            std::string::npos)
      << unknown;
  const std::string marker = errorOf(scene("    rtstruct: rs.dcm\n    roi: Marker\n"), base);
  EXPECT_NE(marker.find("organs[0].roi: RTSTRUCT ROI 'Marker' has no closed planar contours"),
            std::string::npos)
      << marker;
  const std::string open = errorOf(scene("    rtstruct: rs.dcm\n    roi: Line\n"), base);
  EXPECT_NE(open.find("organs[0].roi: RTSTRUCT ROI 'Line' has no closed planar contours"),
            std::string::npos)
      << open;
  EXPECT_NE(errorOf(scene("    rtstruct: rs.dcm\n"), base)
                .find("organs[0].roi: required with 'rtstruct' (the ROI name)"),
            std::string::npos);
  EXPECT_NE(errorOf(scene("    rtstruct: rs.dcm\n    roi: Ball\n    units: mm\n"), base)
                .find("organs[0].units: not used with 'rtstruct'"),
            std::string::npos);
  EXPECT_NE(errorOf(scene("    shape: \"sphere:r=0.02\"\n    roi: Ball\n"), base)
                .find("organs[0].roi: only with 'rtstruct'"),
            std::string::npos);
  EXPECT_NE(
      errorOf(scene("    shape: \"sphere:r=0.02\"\n    rtstruct: rs.dcm\n    roi: Ball\n"), base)
          .find("needs exactly one boundary source: shape, mesh, rtstruct or model"),
      std::string::npos);
  // Not a DICOM file.
  const std::string not_dicom = dir.file("note.dcm");
  {
    std::FILE* f = std::fopen(not_dicom.c_str(), "w");
    ASSERT_TRUE(f);
    std::fputs("not a structure set\n", f);
    std::fclose(f);
  }
  const std::string bad = errorOf(scene("    rtstruct: note.dcm\n    roi: Ball\n"), base);
  EXPECT_NE(bad.find("organs[0].rtstruct: "), std::string::npos) << bad;
  // A zone: the same checks under its key.
  const std::string zone_unknown =
      errorOf(scene("    shape: \"sphere:r=0.02\"\n",
                    "    zones:\n      - {name: gtv, rtstruct: rs.dcm, roi: Tumour}\n"),
              base);
  EXPECT_NE(zone_unknown.find("organs[0].zones[0].roi: RTSTRUCT " + dir.file("rs.dcm") +
                              ": no ROI named 'Tumour' (available: 'Ball', 'Core', 'Marker', "
                              "'Line')"),
            std::string::npos)
      << zone_unknown;
  EXPECT_NE(errorOf(scene("    shape: \"sphere:r=0.02\"\n",
                          "    zones:\n      - {name: gtv, shape: \"sphere:r=0.01\", rtstruct: "
                          "rs.dcm, roi: Core}\n"),
                    base)
                .find("needs exactly one of: layer, shape, surface, rtstruct"),
            std::string::npos);
}

TEST(OrganRtStruct, ZoneFromRoiSetsTheParticlesInsideIt) {
  TempDir dir;
  writeSet(dir);
  // Organ and zone both from the file; the zone's particles get its radius, the others not.
  const SceneConfig sc = parseScene(
      scene("    rtstruct: rs.dcm\n    roi: Ball\n",
            "    zones:\n      - {name: core, rtstruct: rs.dcm, roi: Core, radius: 0.0025}\n"),
      "scene.yaml", baseOf(dir));
  ASSERT_EQ(sc.organs[0].zones.size(), 1u);
  EXPECT_EQ(sc.organs[0].zones[0].kind, ZoneConfig::Kind::kSurface);
  const BoundaryPtr zb = makeZoneBoundary(sc.organs[0].zones[0]);
  EXPECT_NEAR(zb->signedDistance(Vec3(0.015, -0.02, 0.03)), -0.008, 0.001);
  const World w(sc);
  const ParticleSet& ps = w.particles();
  ASSERT_GT(ps.size(), 100u);
  int in = 0, edge_in = 0;
  double zone_density = 0.0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const bool inside = zb->inside(ps.position[i]);
    in += inside;
    if (inside) {
      // The zone's radius, scaled for an edge particle of the fill by its radius / the skin's
      // (its mass by the cube): the same mass / radius^3 as every other particle of the zone.
      EXPECT_LE(ps.radius[i], 0.0025) << i;
      EXPECT_GE(ps.radius[i], sc.organs[0].edge_radius_ratio * 0.0025 * (1.0 - 1e-9)) << i;
      edge_in += ps.radius[i] < 0.0025;
      const double density = ps.mass[i] / std::pow(ps.radius[i], 3);
      if (zone_density == 0.0) zone_density = density;
      EXPECT_NEAR(density, zone_density, 1e-9 * zone_density) << i;
    } else if (ps.radius[i] != 0.003) {  // an edge particle of the fill (docs/recon.md)
      EXPECT_LT(ps.radius[i], 0.003) << i;
      EXPECT_GE(ps.radius[i], sc.organs[0].edge_radius_ratio * 0.003 * (1.0 - 1e-9)) << i;
    }
  }
  EXPECT_GT(in, 5);
  std::cout << in << " particles in the zone, " << edge_in << " of them edge particles\n";
}
