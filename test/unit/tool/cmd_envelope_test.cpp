// organ_tool envelope run as a process (POM_TOOL_PATH) on a scene whose target moves rigidly
// along a known path: a spring-linked ball (no gravity, no obstacle, springs at rest length)
// drifting at v = 10 mm/s along x, so every particle and the tumour zone (a sphere of 8 mm) move
// by exactly v t. Over a window W the ITV is the capsule swept by the target, the excursion in x
// is [x0, x0 + v W] (none in y and z), the mid-ventilation position x0 + v W / 2; the ITV mesh
// written to --out (mm) encloses the printed volume. Bad arguments answer exact messages and exit
// codes (1: refused by the core, 2: the command line), and write no file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <string>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"
#include "particle_organ_model/core/mesh/mesh_io.hpp"
#include "tool/tool_run.hpp"

using namespace particle_organ_model::core;

namespace {

using pom_test::runTool;
using pom_test::ToolRun;

constexpr double kSpeed = 0.01;    // [m/s] along x
constexpr double kRadius = 0.008;  // [m] the tumour zone

const char* kScene =
    "name: drift\n"
    "integrator: {method: semi_implicit_euler, dt: 1.0e-3}\n"
    "organs:\n"
    "  - name: ball\n"
    "    shape: \"sphere:r=0.02\"\n"
    "    layers:\n"
    "      - {name: skin, radius: 0.004, density: 1060}\n"
    "    links: {mode: springs, springs: {ks: 5.0}}\n"
    "    velocity: [0.01, 0, 0]\n"
    "    surface: {resolution: 0.0005}\n"
    "    zones:\n"
    "      - {name: tumour, shape: \"sphere:r=0.008\"}\n"
    "    tracked_points:\n"
    "      - {name: p1, position: [0.004, 0, 0]}\n"
    "targets:\n"
    "  - {name: GTV, organ: ball, zone: tumour}\n"
    "  - {name: marks, organ: ball, tracked_points: [p1]}\n";

/// The number after `"key": ` at the first occurrence after `after` (empty: from the start).
double jsonNumber(const std::string& json, const std::string& key, const std::string& after = "") {
  std::size_t from = 0;
  if (!after.empty()) {
    from = json.find("\"" + after + "\"");
    if (from == std::string::npos) throw std::runtime_error("no " + after + " in " + json);
  }
  const std::size_t k = json.find("\"" + key + "\": ", from);
  if (k == std::string::npos) throw std::runtime_error("no " + key + " in " + json);
  return std::stod(json.substr(k + key.size() + 4));
}

double capsuleVolume(double r, double l) { return 4.0 / 3.0 * kPi * r * r * r + kPi * r * r * l; }
double capsuleArea(double r, double l) { return 4.0 * kPi * r * r + 2.0 * kPi * r * l; }

class CmdEnvelope : public ::testing::Test {
 protected:
  void SetUp() override {
    std::ofstream f(dir_.file("drift.yaml"));
    f << kScene;
  }
  ToolRun run(const std::string& args) {
    return runTool("envelope " + dir_.file("drift.yaml") + " " + args, dir_);
  }
  pom_test::TempDir dir_;
};

}  // namespace

TEST_F(CmdEnvelope, RigidDriftGivesTheSweptCapsuleAndThePathsExcursion) {
  const std::string stl = dir_.file("itv.stl");
  const ToolRun r =
      run("--target GTV --window 1 --interval 0.02 --voxel 0.5mm --out " + stl + " --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string& j = r.out;
  EXPECT_NE(j.find("\"target\": \"GTV\""), std::string::npos) << j;
  EXPECT_EQ(jsonNumber(j, "samples"), 51);
  EXPECT_NEAR(jsonNumber(j, "window_s"), 1.0, 1e-9);
  EXPECT_EQ(jsonNumber(j, "period_s"), 0.0);  // a window, no periodic driver
  EXPECT_EQ(jsonNumber(j, "voxel_m"), 0.0005);
  const double length = kSpeed * 1.0;
  // Rigid: the target's volume is the same at every sample.
  const double v0 = jsonNumber(j, "target_volume_min_m3");
  EXPECT_NEAR(jsonNumber(j, "target_volume_max_m3"), v0, 1e-12 * v0);
  const double sphere = 4.0 / 3.0 * kPi * std::pow(kRadius, 3);
  EXPECT_NEAR(v0, sphere, 0.03 * sphere);  // the polygonised sphere, inscribed
  // The path: x from x0 to x0 + v W, y and z fixed.
  const double x0 = jsonNumber(j, "min", "excursion_m");
  EXPECT_NEAR(x0, 0.0, 1e-4);
  EXPECT_NEAR(jsonNumber(j, "max", "excursion_m"), x0 + length, 1e-9);
  EXPECT_NEAR(jsonNumber(j, "peak_to_peak", "excursion_m"), length, 1e-9);
  const std::size_t y = j.find("\"y\": {", j.find("excursion_m"));
  const std::size_t z = j.find("\"z\": {", j.find("excursion_m"));
  EXPECT_NEAR(jsonNumber(j.substr(y), "peak_to_peak"), 0.0, 1e-12);
  EXPECT_NEAR(jsonNumber(j.substr(z), "peak_to_peak"), 0.0, 1e-12);
  // Mid-ventilation: the time-weighted mean of a linear path is its middle, at mid-window.
  const std::size_t mv = j.find("\"mid_ventilation_m\": [");
  ASSERT_NE(mv, std::string::npos) << j;
  EXPECT_NEAR(std::stod(j.substr(mv + 22)), x0 + 0.5 * length, 1e-9);
  EXPECT_NEAR(jsonNumber(j, "mid_ventilation_time_s"), 0.5, 1e-9);
  // ITV: the capsule swept by a sphere of the target's volume, within a tenth of a voxel layer.
  const double r_eff = std::cbrt(v0 / (4.0 / 3.0 * kPi));
  const double itv = jsonNumber(j, "itv_volume_m3");
  const double expected = capsuleVolume(r_eff, length);
  EXPECT_NEAR(itv, expected, 0.1 * capsuleArea(r_eff, length) * 0.0005);
  std::printf("ITV %.6g m^3, capsule %.6g m^3 (%.3f %%)\n", itv, expected,
              100.0 * (itv / expected - 1.0));
  // The file: mm (read back with the default unit, mm), the same closed surface.
  EXPECT_NE(j.find("\"itv_file\": \"" + stl + "\""), std::string::npos);
  const TriangleMesh mesh = readMeshFile(stl);
  EXPECT_EQ(static_cast<double>(mesh.triangles.size()), jsonNumber(j, "itv_triangles"));
  EXPECT_NEAR(signedVolume(mesh), itv, 1e-5 * itv);
}

TEST_F(CmdEnvelope, TheTextReportPrintsThePathInMillimetres) {
  const ToolRun r = run("--target GTV --window 1 --interval 0.02 --voxel 1mm");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("target GTV: 51 samples over 1 s from t = 0 s\n"), std::string::npos)
      << r.out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      r.out, m, std::regex("excursion x: (-?[0-9.]+) \\.\\. ([0-9.]+) mm, peak-to-peak 10.000 mm")))
      << r.out;
  EXPECT_NEAR(std::stod(m[2]) - std::stod(m[1]), 10.0, 0.0011);
  EXPECT_NE(r.out.find("peak-to-peak 0.000 mm\nexcursion z"), std::string::npos) << r.out;
  // A point target: no ITV, the same path.
  const ToolRun p = run("--target marks --window 1 --interval 0.02");
  ASSERT_EQ(p.status, 0) << p.err;
  EXPECT_NE(p.out.find("ITV: none (a point target)\n"), std::string::npos) << p.out;
  EXPECT_NE(p.out.find("peak-to-peak 10.000 mm"), std::string::npos) << p.out;
}

TEST_F(CmdEnvelope, BadArgumentsAnswerExactMessagesAndWriteNothing) {
  const std::string stl = dir_.file("bad.stl");
  struct Case {
    std::string args;
    int status;
    std::string message;  // the whole of stderr's first line
  };
  const Case cases[] = {
      {"--target CTV --window 1 --out " + stl, 1,
       "organ_tool envelope: NOT_FOUND: unknown target 'CTV' (targets: GTV, marks)"},
      {"--target GTV --window 1 --voxel 0 --out " + stl, 1,
       "organ_tool envelope: INVALID_ARGUMENT: EnvelopeOptions.voxel: must be >= 0.0001 m and "
       "finite (got 0 m)"},
      {"--target GTV --cycles 1 --out " + stl, 1,
       "organ_tool envelope: INVALID_ARGUMENT: envelope: cycles need a periodic motion (a lujan "
       "or sinusoid respiration, or a looping keyframed obstacle); give a window [s]"},
      {"--target GTV --window 601 --out " + stl, 1,
       "organ_tool envelope: LIMIT_EXCEEDED: envelope: window 601 s is longer than 600 s"},
      {"--target GTV --window 0", 1,
       "organ_tool envelope: INVALID_ARGUMENT: --window must be > 0 s"},
      {"--target GTV --cycles 1.5", 1,
       "organ_tool envelope: INVALID_ARGUMENT: --cycles must be an integer in [1, 1000]"},
      {"--target GTV --window 1 --out " + dir_.file("bad.xyz"), 1,
       "organ_tool envelope: INVALID_ARGUMENT: cannot write mesh file '" + dir_.file("bad.xyz") +
           "': unknown extension (expected .stl, .obj, .ply or .off)"},
      {"--target GTV --cycles 2 --window 1", 2,
       "organ_tool envelope: give --cycles or --window, not both"},
      {"--target GTV --window 1 --frobnicate", 2,
       "organ_tool envelope: unknown option '--frobnicate'"},
      {"--window 1", 2,
       "usage: organ_tool envelope SCENE.yaml --target NAME [--cycles N | --window S]"},
  };
  for (const Case& c : cases) {
    const ToolRun r = run(c.args);
    EXPECT_EQ(r.status, c.status) << c.args << "\n" << r.err;
    EXPECT_EQ(r.err.substr(0, r.err.find('\n')), c.message) << c.args;
    EXPECT_TRUE(r.out.empty()) << c.args << ": " << r.out;
  }
  EXPECT_FALSE(std::ifstream(stl).good());
}
