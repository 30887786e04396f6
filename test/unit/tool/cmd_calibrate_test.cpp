// organ_tool calibrate, run as a process (POM_TOOL_PATH): synthetic observations, a short fit
// whose calibrated scene reproduces the reported residual, and refusals.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <string>

#include "mesh_test_util.hpp"
#include "tool/tool_run.hpp"

namespace {

using pom_test::runTool;
using pom_test::ToolRun;

const std::string kScene = std::string(POM_SOURCE_DIR) + "/config/scenarios/calibration.yaml";

/// The number after `"key": ` inside the JSON object that follows `"section": {`.
double jsonNumber(const std::string& json, const std::string& section, const std::string& key) {
  const auto s = json.find("\"" + section + "\": {");
  EXPECT_NE(s, std::string::npos) << section;
  const std::regex re("\"" + key + "\": ([-0-9.eE+]+)");
  std::smatch m;
  const std::string rest = json.substr(s);
  EXPECT_TRUE(std::regex_search(rest, m, re)) << key;
  return std::stod(m[1]);
}

}  // namespace

TEST(CmdCalibrate, FitWritesASceneThatReproducesItsResidual) {
  pom_test::TempDir dir;
  const std::string obs = dir.file("obs.csv"), out = dir.file("calibrated.yaml");
  ToolRun r = runTool(
      "calibrate " + kScene + " --synthesize 6 --times 0.5,1,1.5,2 --noise 0.3 --out " + obs, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("wrote 6 landmarks x 5 observations"), std::string::npos) << r.err;
  // Fit two parameters for a few evaluations, starting off.
  r = runTool(
      "calibrate " + kScene + " --observations " + obs +
          " --params 'organs.liver.stiffness=[1,100];obstacles.diaphragm.travel=[0.002,0.04]'"
          " --start obstacles.diaphragm.travel=0.01 --threads 2 --max-evaluations 10"
          " --holdout 2 --json --out " +
          out,
      dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("iteration 1:"), std::string::npos) << r.err;  // progress on stderr
  const double before = jsonNumber(r.out, "before", "rms_mm");
  const double after = jsonNumber(r.out, "after", "rms_mm");
  EXPECT_LT(after, 0.5 * before) << r.out;
  // The written scene, evaluated as it is, gives the reported residual (fitted and held out).
  const ToolRun e = runTool(
      "calibrate " + out + " --observations " + obs + " --holdout 2 --evaluate --json", dir);
  ASSERT_EQ(e.status, 0) << e.err;
  EXPECT_NEAR(jsonNumber(e.out, "residual", "rms_mm"), after, 1e-9 * (1 + after)) << e.out;
  const auto held = [](const std::string& j) { return j.substr(j.find("\"held_out\": {")); };
  EXPECT_EQ(jsonNumber(held(e.out), "held_out", "rms_mm"),
            jsonNumber(held(r.out.substr(r.out.find("\"after\""))), "held_out", "rms_mm"));
}

TEST(CmdCalibrate, RefusesUnusableInput) {
  pom_test::TempDir dir;
  const std::string obs = dir.file("obs.csv");
  std::ofstream(obs) << "# units: mm\nname,time,x,y,z\nL1,0,0,0,15\nL1,1,0,0,inf\n";
  ToolRun r = runTool("calibrate " + kScene + " --observations " + obs, dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err, "organ_tool calibrate: PARSE_ERROR: " + obs + ":4: z is inf (must be finite)\n");
  std::ofstream(obs) << "# units: mm\nname,time,x,y,z\nL1,0,0,0,15\nL1,1,0,0,16\n";
  r = runTool(
      "calibrate " + kScene + " --observations " + obs + " --params 'organs.liver.ks=[1,2]'", dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err,
            "organ_tool calibrate: INVALID_ARGUMENT: parameter 'organs.liver.ks': unknown organ "
            "parameter 'ks' (stiffness, kd, drag, lj_e, bulk_modulus)\n");
  r = runTool(
      "calibrate " + kScene + " --observations " + obs + " --params 'organs.liver.stiffness=[9,2]'",
      dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err,
            "organ_tool calibrate: INVALID_ARGUMENT: --params 'organs.liver.stiffness': bounds "
            "inverted [9, 2] (lower must be below upper)\n");
  r = runTool("calibrate " + kScene + " --synthesize 2 --times 1 --organs liver,lung", dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err,
            "organ_tool calibrate: INVALID_ARGUMENT: synthesize: no organ 'lung' (organs: "
            "liver)\n");
  r = runTool("calibrate " + kScene, dir);
  EXPECT_EQ(r.status, 2);
}
