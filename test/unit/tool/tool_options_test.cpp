// organ_tool's one option loop (src/tool/tool_args.hpp OptionReader), run as a process
// (POM_TOOL_PATH): --help, an unknown option, a missing value and the integer rule give the same
// answer in every subcommand that uses it, with the exact text and exit status.
#include <gtest/gtest.h>

#include <string>
#include <utility>

#include "mesh_test_util.hpp"
#include "tool/tool_run.hpp"

namespace {

using pom_test::runTool;
using pom_test::ToolRun;

const char* const kCommands[] = {"simulate", "predict", "reconstruct", "inspect",
                                 "phantom",  "export",  "envelope",    "calibrate"};

TEST(ToolOptions, HelpPrintsTheUsageOnStdoutAndExitsZero) {
  pom_test::TempDir dir;
  for (const char* c : kCommands) {
    for (const char* h : {"--help", "-h"}) {
      const ToolRun r = runTool(std::string(c) + " " + h, dir);
      EXPECT_EQ(r.status, 0) << c << " " << h;
      EXPECT_EQ(r.out.rfind(std::string("usage: organ_tool ") + c, 0), 0u) << c << ": " << r.out;
      EXPECT_EQ(r.err, "") << c;
    }
  }
}

TEST(ToolOptions, AnUnknownOptionIsNamedAndExitsTwo) {
  pom_test::TempDir dir;
  for (const char* c : kCommands) {
    const ToolRun r = runTool(std::string(c) + " --bogus", dir);
    EXPECT_EQ(r.status, 2) << c;
    const std::string first = std::string("organ_tool ") + c + ": unknown option '--bogus'\n";
    EXPECT_EQ(r.err.rfind(first, 0), 0u) << c << ": " << r.err;
    // The usage follows.
    EXPECT_NE(r.err.find(std::string("usage: organ_tool ") + c, first.size()), std::string::npos)
        << c << ": " << r.err;
  }
}

TEST(ToolOptions, AnOptionWithoutItsValueIsNamed) {
  pom_test::TempDir dir;
  // The error reaches organ_tool's main: INVALID_ARGUMENT, exit 1.
  const std::pair<const char*, const char*> kValued[] = {
      {"simulate", "--out"}, {"predict", "--csv"},  {"reconstruct", "--out"}, {"phantom", "--out"},
      {"export", "--out"},   {"envelope", "--out"}, {"calibrate", "--out"}};
  for (const auto& [c, opt] : kValued) {
    const ToolRun r = runTool(std::string(c) + " " + opt, dir);
    EXPECT_EQ(r.status, 1) << c;
    EXPECT_EQ(r.err,
              std::string("organ_tool ") + c + ": INVALID_ARGUMENT: " + opt + ": missing value\n")
        << c;
  }
  // inspect answers its own option errors as bad usage (exit 2, with the usage).
  const ToolRun r = runTool("inspect --surface-out", dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err.rfind("organ_tool inspect: --surface-out: missing value\n", 0), 0u) << r.err;
}

TEST(ToolOptions, NumbersAndIntegersAreCheckedWhole) {
  pom_test::TempDir dir;
  ToolRun r = runTool("reconstruct sphere:r=0.02 --threads 0", dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err,
            "organ_tool reconstruct: INVALID_ARGUMENT: --threads: expected an integer in [1, "
            "256], got '0'\n");
  r = runTool("reconstruct sphere:r=0.02 --threads 2x", dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("--threads: expected an integer in [1, 256], got '2x'"), std::string::npos)
      << r.err;
  r = runTool("simulate scene.yaml --duration 1s", dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err, "organ_tool simulate: INVALID_ARGUMENT: --duration: not a number: '1s'\n");
  r = runTool("bench lj --box 2", dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err.rfind("organ_tool bench: INVALID_ARGUMENT: --box: expected an integer in [4, "
                        "400], got '2'\n",
                        0),
            0u)
      << r.err;
  r = runTool("phantom --cycles 0.5", dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "organ_tool phantom: --cycles must be in [1, 100]\n");
}

}  // namespace
