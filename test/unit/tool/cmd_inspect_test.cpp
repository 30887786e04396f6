// organ_tool inspect, run as a process (POM_TOOL_PATH).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"
#include "particle_organ_model/core/mesh/mesh_io.hpp"
#include "particle_organ_model/core/shapes/rtstruct.hpp"
#include "tool/tool_run.hpp"

using namespace particle_organ_model::core;

namespace {

using pom_test::runTool;
using pom_test::ToolRun;

TEST(CmdInspect, JsonOfAClosedTorus) {
  pom_test::TempDir dir;
  const TriangleMesh torus = makeTorus(0.05, 0.02, 40, 20);
  writeMeshFile(dir.file("torus.stl"), torus);  // written in mm
  const ToolRun r = runTool("inspect " + dir.file("torus.stl") + " --json", dir);
  EXPECT_EQ(r.status, 0) << r.err;
  for (const char* k :
       {"\"vertices\": 800", "\"triangles\": 1600", "\"closed\": true", "\"boundary_edges\": 0",
        "\"nonmanifold_edges\": 0", "\"degenerate_faces\": 0", "\"flipped\": false", "\"genus\": 1",
        "\"volume_m3\": ", "\"area_m2\": ", "\"bbox_min_m\": [", "\"bbox_max_m\": [",
        "\"usable\": true"}) {
    EXPECT_NE(r.out.find(k), std::string::npos) << k << "\n" << r.out;
  }
  // Volume in m^3 (file in mm), to float precision.
  const auto at = r.out.find("\"volume_m3\": ");
  const double v = std::stod(r.out.substr(at + 13));
  EXPECT_NEAR(v, signedVolume(torus), 1e-5 * signedVolume(torus));
}

TEST(CmdInspect, UnitsOption) {
  pom_test::TempDir dir;
  writeMeshFile(dir.file("b.obj"), makeBox(Vec3(0, 0, 0), Vec3(1, 2, 3)), LengthUnit::kMetre);
  const ToolRun r = runTool("inspect " + dir.file("b.obj") + " --units cm --json", dir);
  EXPECT_EQ(r.status, 0);
  const auto at = r.out.find("\"volume_m3\": ");
  EXPECT_NEAR(std::stod(r.out.substr(at + 13)), 6e-6, 1e-12);
}

TEST(CmdInspect, TextReportOfAnInsideOutOpenMesh) {
  pom_test::TempDir dir;
  TriangleMesh m = makeIcosphere(0.04, 2);
  flipTriangles(&m);
  m.triangles.pop_back();
  writeMeshFile(dir.file("liver.stl"), m);
  const ToolRun r = runTool("inspect " + dir.file("liver.stl"), dir);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("liver.stl is not closed: 3 boundary edges"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("in mm)"), std::string::npos);
  EXPECT_NE(r.out.find("inside-out"), std::string::npos);
}

TEST(CmdInspect, UnusableAndUnreadableFilesExitNonZero) {
  pom_test::TempDir dir;
  ToolRun r = runTool("inspect " + dir.file("missing.stl"), dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("FILE_NOT_FOUND"), std::string::npos) << r.err;
  TriangleMesh m = makeIcosphere(0.04, 1);
  m.vertices[3].x() = std::nan("");
  writeMeshFile(dir.file("nan.stl"), m);
  r = runTool("inspect " + dir.file("nan.stl") + " --json", dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("NaN"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("\"usable\": false"), std::string::npos);
  {
    std::ofstream f(dir.file("junk.ply"));
    f << "not a ply file\n";
  }
  r = runTool("inspect " + dir.file("junk.ply"), dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("junk.ply"), std::string::npos) << r.err;
  r = runTool("inspect " + dir.file("junk.ply") + " --units furlong", dir);
  EXPECT_EQ(r.status, 2);
  r = runTool("inspect", dir);
  EXPECT_EQ(r.status, 2);
  writeMeshFile(dir.file("s.stl"), makeIcosphere(0.04, 2));
  r = runTool("inspect " + dir.file("s.stl") + " --max-triangles 100", dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("LIMIT_EXCEEDED"), std::string::npos) << r.err;
}

// --- DICOM RT Structure Sets -------------------------------------------------------------------

std::vector<Vec3> circle(const Vec3& c, double r, int n) {
  return pom_test::circlePolygon(c, r, n);
}

constexpr double kR = 0.04;         // the "Liver" ROI: a sphere of radius 4 cm
constexpr double kSpacing = 0.002;  // contours every 2 mm

/// Two ROIs: a sphere of 20 slices (number 3, "Liver") and a 3-slice tumour (number 7, "GTV 1").
RtStructureSet twoRois() {
  RtStructureSet set;
  RtStructRoi liver;
  liver.number = 3;
  liver.name = "Liver";
  for (int k = 0; k < 40; ++k) {
    const double z = -kR + (k + 0.5) * kSpacing;
    liver.contours.push_back(circle(Vec3(0.01, 0.0, z), std::sqrt(kR * kR - z * z), 90));
  }
  RtStructRoi gtv;
  gtv.number = 7;
  gtv.name = "GTV 1";
  gtv.interpreted_type = "GTV";
  gtv.contours = {circle(Vec3(0, 0, -0.002), 0.01, 24), circle(Vec3(0, 0, 0), 0.012, 24),
                  circle(Vec3(0, 0, 0.002), 0.01, 24)};
  set.rois = {liver, gtv};
  return set;
}

double jsonNumber(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return std::nan("");
  return std::stod(json.substr(at + key.size() + 4));
}

TEST(CmdInspect, RtStructListsItsRois) {
  pom_test::TempDir dir;
  writeRtStruct(dir.file("rs.dcm"), twoRois());
  ToolRun r = runTool("inspect " + dir.file("rs.dcm") + " --json", dir);
  EXPECT_EQ(r.status, 0) << r.err;
  // Both ROIs, in file order, with their numbers and counts (40 contours of 90 points; 3 of 24).
  const std::string liver =
      "{\n      \"number\": 3,\n      \"name\": \"Liver\",\n      \"contours\": 40,\n"
      "      \"points\": 3600,\n";
  const std::string gtv =
      "{\n      \"number\": 7,\n      \"name\": \"GTV 1\",\n      \"contours\": 3,\n"
      "      \"points\": 72,\n";
  EXPECT_NE(r.out.find("\"format\": \"rtstruct\""), std::string::npos) << r.out;
  ASSERT_NE(r.out.find(liver), std::string::npos) << r.out;
  ASSERT_NE(r.out.find(gtv), std::string::npos) << r.out;
  EXPECT_LT(r.out.find(liver), r.out.find(gtv));
  // The text form names them too.
  r = runTool("inspect " + dir.file("rs.dcm"), dir);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("2 ROIs"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("7  'GTV 1'  3 contours  72 points"), std::string::npos) << r.out;
}

TEST(CmdInspect, RtStructPointRoiIsListedAsATrackedPoint) {
  pom_test::TempDir dir;
  RtStructureSet set = twoRois();
  RtStructRoi fiducial;
  fiducial.number = 9;
  fiducial.name = "Fiducial1";
  fiducial.interpreted_type = "MARKER";
  fiducial.markers = {Vec3(0.0123, -0.0456, 0.0987)};
  set.rois.push_back(fiducial);
  writeRtStruct(dir.file("rs.dcm"), set);
  ToolRun r = runTool("inspect " + dir.file("rs.dcm"), dir);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("9  'Fiducial1'  0 contours  0 points  1 point marker (12.3, -45.6, 98.7) mm"
                       "  [MARKER]"),
            std::string::npos)
      << r.out;
  r = runTool("inspect " + dir.file("rs.dcm") + " --roi Fiducial1", dir);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("1 point marker at (12.3, -45.6, 98.7) mm, no volume"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("tracked_points: [{rtstruct: " + dir.file("rs.dcm") + ", roi: Fiducial1}]"),
            std::string::npos)
      << r.out;
  r = runTool("inspect " + dir.file("rs.dcm") + " --roi Fiducial1 --json", dir);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("\"tracked_point\": true"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"markers_mm\": ["), std::string::npos) << r.out;
}

TEST(CmdInspect, RtStructRoiSurfaceIsAClosedSphere) {
  pom_test::TempDir dir;
  writeRtStruct(dir.file("rs.dcm"), twoRois());
  const ToolRun r = runTool("inspect " + dir.file("rs.dcm") + " --roi Liver --json", dir);
  EXPECT_EQ(r.status, 0) << r.err;
  for (const char* k :
       {"\"closed\": true", "\"boundary_edges\": 0", "\"nonmanifold_edges\": 0", "\"genus\": 0",
        "\"flipped\": false", "\"usable\": true", "\"name\": \"Liver\"", "\"slices\": 40"}) {
    EXPECT_NE(r.out.find(k), std::string::npos) << k << "\n" << r.out;
  }
  const double sphere = 4.0 / 3.0 * M_PI * kR * kR * kR;
  // Planimetric volume: the sum of the 90-gon areas times 2 mm (caps at half a spacing) is the
  // midpoint rule of the sphere's volume times the polygon/circle area ratio, within 0.5 %.
  EXPECT_NEAR(jsonNumber(r.out, "planimetric_volume_m3"), sphere, 5e-3 * sphere);
  EXPECT_NEAR(jsonNumber(r.out, "slice_spacing_m"), kSpacing, 1e-9);
  // The surface (interpolated between slices, at the default resolution = the spacing): within
  // 3 % of the sphere (first-order interpolation, marching tetrahedra at 2 mm on r = 40 mm).
  EXPECT_NEAR(jsonNumber(r.out, "volume_m3"), sphere, 0.03 * sphere) << r.out;
  EXPECT_NEAR(jsonNumber(r.out, "area_m2"), 4 * M_PI * kR * kR, 0.03 * 4 * M_PI * kR * kR);
  // Default resolution: the smaller of the spacing and 1/64 of the largest extent (2 R + caps).
  EXPECT_LE(jsonNumber(r.out, "surface_resolution_m"), 2 * kR / 64 + 1e-12);
  EXPECT_GE(jsonNumber(r.out, "surface_resolution_m"), 2 * kR / 400);
  // --surface-out writes that surface (in mm): reading it back gives the same volume.
  const ToolRun w = runTool(
      "inspect " + dir.file("rs.dcm") + " --roi Liver --surface-out " + dir.file("liver.stl"), dir);
  ASSERT_EQ(w.status, 0) << w.err;
  const TriangleMesh back = readMeshFile(dir.file("liver.stl"));
  EXPECT_NEAR(signedVolume(back), jsonNumber(r.out, "volume_m3"),
              1e-4 * jsonNumber(r.out, "volume_m3"));
  // Bounding box: x in [0.01 - R, 0.01 + R] and the caps at +-R along z (to the resolution).
  const auto at = r.out.find("\"bbox_min_m\": [");
  ASSERT_NE(at, std::string::npos);
  EXPECT_NEAR(std::stod(r.out.substr(at + 15)), 0.01 - kR, kSpacing);
}

TEST(CmdInspect, RtStructBadRoiRequests) {
  pom_test::TempDir dir;
  RtStructureSet set = twoRois();
  // A bow-tie contour with unequal lobes in the GTV: crosses itself.
  set.rois[1].contours[1] = {Vec3(0, 0, 0), Vec3(0.02, 0.01, 0), Vec3(0.02, 0, 0),
                             Vec3(0, 0.015, 0)};
  writeRtStruct(dir.file("rs.dcm"), set);
  ToolRun r = runTool("inspect " + dir.file("rs.dcm") + " --roi liver", dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("NOT_FOUND"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no ROI named 'liver' (available: 'Liver', 'GTV 1')"), std::string::npos)
      << r.err;
  r = runTool("inspect " + dir.file("rs.dcm") + " --roi 'GTV 1'", dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("MESH_DEFECT"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("crosses itself"), std::string::npos) << r.err;
  r = runTool("inspect " + dir.file("rs.dcm") + " --roi Liver --resolution -1", dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--resolution needs a length in metres"), std::string::npos) << r.err;
  r = runTool("inspect " + dir.file("rs.dcm") + " --surface-out " + dir.file("x.stl"), dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--surface-out needs --roi NAME"), std::string::npos) << r.err;
  r = runTool("inspect " + dir.file("rs.dcm") + " --roi Liver --surface-out x.vtk", dir);
  EXPECT_EQ(r.status, 2);
  // --roi on a mesh is a usage error.
  writeMeshFile(dir.file("s.stl"), makeIcosphere(0.04, 1));
  r = runTool("inspect " + dir.file("s.stl") + " --roi Liver", dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("is not DICOM"), std::string::npos) << r.err;
  // A file named .dcm that is not DICOM.
  {
    std::ofstream f(dir.file("fake.dcm"));
    f << "solid x\nendsolid x\n";
  }
  r = runTool("inspect " + dir.file("fake.dcm"), dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("PARSE_ERROR"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("fake.dcm"), std::string::npos) << r.err;
}

}  // namespace
