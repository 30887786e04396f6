// organ_tool inspect, run as a process (POM_TOOL_PATH).
#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <sys/wait.h>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/mesh_generators.hpp"
#include "particle_organ_model/core/mesh_io.hpp"
#include "particle_organ_model/core/triangle_mesh_ops.hpp"

using namespace particle_organ_model::core;

namespace {

struct ToolRun {
  int status;
  std::string out, err;
};

ToolRun runTool(const std::string& args, const pom_test::TempDir& dir) {
  const std::string err_file = dir.file("stderr.txt");
  const std::string cmd = std::string(POM_TOOL_PATH) + " " + args + " 2>" + err_file;
  ToolRun r;
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof(buf), p)) > 0) r.out.append(buf, n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::ifstream f(err_file);
  r.err.assign(std::istreambuf_iterator<char>(f), {});
  return r;
}

TEST(CmdInspect, JsonOfAClosedTorus) {
  pom_test::TempDir dir;
  const TriangleMesh torus = makeTorus(0.05, 0.02, 40, 20);
  writeMeshFile(dir.file("torus.stl"), torus);  // written in mm
  const ToolRun r = runTool("inspect " + dir.file("torus.stl") + " --json", dir);
  EXPECT_EQ(r.status, 0) << r.err;
  for (const char* k : {"\"vertices\": 800", "\"triangles\": 1600", "\"closed\": true",
                        "\"boundary_edges\": 0", "\"nonmanifold_edges\": 0", "\"degenerate_faces\": 0",
                        "\"flipped\": false", "\"genus\": 1", "\"volume_m3\": ", "\"area_m2\": ",
                        "\"bbox_min_m\": [", "\"bbox_max_m\": [", "\"usable\": true"}) {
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

}  // namespace
