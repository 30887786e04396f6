// organ_tool reconstruct --fill (src/tool/cmd_reconstruct.cpp), run as a process (POM_TOOL_PATH):
// the layered reconstruction and the lattice fill print the same report, as text and as JSON,
// the lattice's with the figures a lattice has (no iterations, a particle per accepted node);
// a bad --fill is named.
#include <gtest/gtest.h>

#include <regex>
#include <string>
#include <vector>

#include "mesh_test_util.hpp"
#include "tool/tool_run.hpp"

namespace {

using pom_test::runTool;
using pom_test::ToolRun;

/// The keys of a JSON text, in order (the report's keys are plain words), without those of the
/// worst_gaps entries (one per gap above the tolerance).
std::vector<std::string> jsonKeys(const std::string& json) {
  std::vector<std::string> keys;
  const std::regex key("\"([a-z_0-9]+)\":");
  for (auto it = std::sregex_iterator(json.begin(), json.end(), key); it != std::sregex_iterator();
       ++it)
    if ((*it)[1] != "position_m" && (*it)[1] != "gap_m") keys.push_back((*it)[1]);
  return keys;
}

/// Each line of a text report up to its first digit, without the line of uncovered samples (only
/// printed when the precision is not met).
std::vector<std::string> textLabels(const std::string& text) {
  std::vector<std::string> out;
  std::size_t at = 0;
  while (at < text.size()) {
    const std::size_t end = text.find('\n', at);
    const std::string line = text.substr(at, end - at);
    if (line.find("samples above the tolerance") == std::string::npos &&
        line.rfind("fill: ", 0) != 0)
      out.push_back(line.substr(0, line.find_first_of("0123456789")));
    at = end == std::string::npos ? text.size() : end + 1;
  }
  return out;
}

/// The integer after "key": in a JSON text (-1 when absent).
long long jsonInteger(const std::string& json, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"" + key + "\":(-?[0-9]+)"))) return -1;
  return std::stoll(m[1]);
}

TEST(CmdReconstruct, BothFillsPrintTheSameReport) {
  pom_test::TempDir dir;
  const std::string input = "reconstruct sphere:r=0.02 --precision 0.003 --quiet";
  const ToolRun rj = runTool(input + " --json", dir);
  const ToolRun lj = runTool(input + " --json --fill lattice", dir);
  ASSERT_EQ(rj.status, 0) << rj.err;
  ASSERT_EQ(lj.status, 0) << lj.err;
  EXPECT_NE(rj.out.find("\"fill\":\"reconstruct\""), std::string::npos) << rj.out;
  EXPECT_NE(lj.out.find("\"fill\":\"lattice\""), std::string::npos) << lj.out;
  const std::vector<std::string> keys = jsonKeys(rj.out);
  EXPECT_GT(keys.size(), 30u);
  EXPECT_EQ(keys, jsonKeys(lj.out));
  // A lattice fill: no integrator step, one particle per accepted lattice node, more nodes tested.
  EXPECT_EQ(jsonInteger(lj.out, "iterations"), 0);
  EXPECT_GT(jsonInteger(rj.out, "iterations"), 0);
  EXPECT_EQ(jsonInteger(lj.out, "accepted"), jsonInteger(lj.out, "particles"));
  EXPECT_GT(jsonInteger(lj.out, "candidates"), jsonInteger(lj.out, "accepted"));
  EXPECT_EQ(jsonInteger(lj.out, "coverage_samples"), jsonInteger(rj.out, "coverage_samples"));

  const ToolRun rt = runTool(input, dir);
  const ToolRun lt = runTool(input + " --fill lattice", dir);
  ASSERT_EQ(rt.status, 0) << rt.err;
  ASSERT_EQ(lt.status, 0) << lt.err;
  EXPECT_NE(rt.out.find("\nfill: reconstruct\n"), std::string::npos) << rt.out;
  EXPECT_NE(lt.out.find("\nfill: lattice\n"), std::string::npos) << lt.out;
  // The sphere's deepest inner point, 20 mm, in both.
  EXPECT_NE(rt.out.find("deepest inner point: 20 mm\n"), std::string::npos) << rt.out;
  EXPECT_NE(lt.out.find("deepest inner point: 20 mm\n"), std::string::npos) << lt.out;
  const std::vector<std::string> labels = textLabels(rt.out);
  EXPECT_GT(labels.size(), 10u);
  EXPECT_EQ(labels, textLabels(lt.out));
}

TEST(CmdReconstruct, ABadFillIsNamed) {
  pom_test::TempDir dir;
  const ToolRun r = runTool("reconstruct sphere:r=0.02 --fill fcc", dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "organ_tool reconstruct: --fill must be reconstruct or lattice (got 'fcc')\n");
  EXPECT_EQ(r.out, "");
}

}  // namespace
