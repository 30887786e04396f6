// organ_tool simulate, run as a process (POM_TOOL_PATH): --surface-out and the summary line.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"
#include "particle_organ_model/core/mesh/mesh_io.hpp"
#include "tool/tool_run.hpp"

using namespace particle_organ_model::core;

namespace {

using pom_test::runTool;
using pom_test::ToolRun;

// The volume column of the CSV's last row.
double lastVolume(const std::string& csv) {
  std::ifstream in(csv);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  std::istringstream s(last);
  std::string field;
  for (int i = 0; i < 4; ++i) std::getline(s, field, ',');  // time, organ, particles, volume
  return std::stod(field);
}

// A spring sphere at rest (every spring at its rest length, no drag, no obstacle) falling freely:
// semi-implicit Euler gives every particle, and so every bound surface vertex, the displacement
// x_n - x_0 = -g dt^2 n (n + 1) / 2 after n steps.
const char* kFallScene =
    "name: fall\n"
    "duration: 0.005\n"
    "gravity: [0, 0, -9.81]\n"
    "integrator: {method: semi_implicit_euler, dt: 1.0e-4}\n"
    "output: {interval: 0.001}\n"
    "organs:\n"
    "  - name: ball\n"
    "    shape: \"sphere:r=0.02\"\n"
    "    fill: lattice\n"
    "    layers:\n"
    "      - {name: skin, radius: 0.004, density: 1000}\n"
    "    links: {mode: springs, springs: {ks: 1.0, range: 1.5}}\n";

}  // namespace

TEST(CmdSimulate, SurfaceOutIsTheDeformedSurfaceOfTheCsv) {
  pom_test::TempDir dir;
  {
    std::ofstream f(dir.file("fall.yaml"));
    f << kFallScene;
  }
  ToolRun r = runTool("simulate " + dir.file("fall.yaml") + " --duration 0 --quiet --out " +
                          dir.file("rest.csv") + " --surface-out " + dir.file("rest_"),
                      dir);
  ASSERT_EQ(r.status, 0) << r.err;
  r = runTool("simulate " + dir.file("fall.yaml") + " --quiet --out " + dir.file("fall.csv") +
                  " --surface-out " + dir.file("fall_"),
              dir);
  ASSERT_EQ(r.status, 0) << r.err;
  // The summary names the steps and their CPU time.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.err, m, std::regex(R"(, (\d+) steps in .*, cpu [0-9.e+-]+ s)")))
      << r.err;
  const int n = std::stoi(m[1]);
  EXPECT_EQ(n, 50);

  MeshReadOptions metres;
  metres.units = LengthUnit::kMetre;
  const TriangleMesh rest = readMeshFile(dir.file("rest_ball.obj"), metres);
  const TriangleMesh fall = readMeshFile(dir.file("fall_ball.obj"), metres);
  ASSERT_EQ(rest.vertices.size(), fall.vertices.size());
  ASSERT_GT(rest.vertices.size(), 100u);
  const double dz = -9.81 * 1e-8 * n * (n + 1) / 2.0;
  for (std::size_t i = 0; i < rest.vertices.size(); ++i) {
    EXPECT_NEAR(fall.vertices[i].x(), rest.vertices[i].x(), 1e-8) << i;
    EXPECT_NEAR(fall.vertices[i].y(), rest.vertices[i].y(), 1e-8) << i;
    EXPECT_NEAR(fall.vertices[i].z() - rest.vertices[i].z(), dz, 1e-8) << i;
  }
  // The written surface is the one whose volume the CSV reports (rest: the sphere's mesh).
  EXPECT_NEAR(signedVolume(rest), lastVolume(dir.file("rest.csv")), 1e-6 * signedVolume(rest));
  EXPECT_NEAR(signedVolume(fall), lastVolume(dir.file("fall.csv")), 1e-6 * signedVolume(rest));
}
