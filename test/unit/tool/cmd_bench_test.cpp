// organ_tool bench lj: output format, energy check for a small box, bad usage.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "particle_organ_model/lj_bench/lattice.hpp"

using namespace particle_organ_model::core;

namespace {

struct ToolRun {
  int status = -1;
  std::vector<std::string> lines;
};

ToolRun runTool(const std::string& args) {
  ToolRun r;
  const std::string cmd = std::string(POM_TOOL_PATH) + " " + args + " 2>&1";
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) return r;
  char buf[4096];
  std::string out;
  while (fgets(buf, sizeof buf, f)) out += buf;
  const int st = pclose(f);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) r.lines.push_back(line);
  return r;
}

// Thermo line "step temp pe etot" for a given step, or empty.
std::vector<double> thermo(const ToolRun& r, long step) {
  for (const auto& l : r.lines) {
    std::istringstream in(l);
    long s;
    double t, pe, e;
    if ((in >> s >> t >> pe >> e) && s == step && in.eof()) return {t, pe, e};
  }
  return {};
}

}  // namespace

TEST(CmdBench, PrintsThermoAndThroughputLast) {
  for (const char* engine : {"fast", "general"}) {
    const ToolRun r =
        runTool(std::string("bench lj --box 5 --steps 20 --threads 2 --engine ") + engine);
    ASSERT_EQ(r.status, 0) << engine;
    ASSERT_FALSE(r.lines.empty());
    EXPECT_TRUE(std::regex_match(r.lines.back(),
                                 std::regex(R"(throughput: [0-9.]+(e[+-]?[0-9]+)? atom-steps/s)")))
        << r.lines.back();
    // Independent brute-force step-0 energy per atom of the B = 5 system.
    const auto p = fccLattice(5, 5, 5, fccLatticeConstant(0.8442));
    const double box = 5 * fccLatticeConstant(0.8442);
    double e = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      for (std::size_t j = i + 1; j < p.size(); ++j) {
        Vec3 d = p[j] - p[i];
        for (int k = 0; k < 3; ++k) d[k] -= box * std::round(d[k] / box);
        const double r2 = d.squaredNorm();
        if (r2 < 6.25) e += 4.0 * (std::pow(r2, -6) - std::pow(r2, -3));
      }
    }
    const auto t0 = thermo(r, 0);
    ASSERT_EQ(t0.size(), 3u) << engine;
    EXPECT_NEAR(t0[0], 1.44, 1e-7);
    EXPECT_NEAR(t0[1], e / p.size(), 1e-6);
    const auto t20 = thermo(r, 20);
    ASSERT_EQ(t20.size(), 3u) << engine;
    EXPECT_NEAR(t20[2], t0[2], 5e-3 * std::fabs(t0[2]));  // NVE: total energy kept
  }
}

TEST(CmdBench, FastAndGeneralEnginesPrintTheSameThermo) {
  const ToolRun a = runTool("bench lj --box 4 --steps 30 --threads 1 --engine fast");
  const ToolRun b = runTool("bench lj --box 4 --steps 30 --threads 1 --engine general");
  ASSERT_EQ(a.status, 0);
  ASSERT_EQ(b.status, 0);
  const auto ta = thermo(a, 30), tb = thermo(b, 30);
  ASSERT_EQ(ta.size(), 3u);
  ASSERT_EQ(tb.size(), 3u);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(ta[k], tb[k], 1e-6);
}

TEST(CmdBench, BadUsageExitsWithTwoAndSaysWhy) {
  for (const char* args : {"bench", "bench md", "bench lj --box 2", "bench lj --box x",
                           "bench lj --threads 0", "bench lj --steps -1", "bench lj --frobnicate 3",
                           "bench lj --engine gpu", "bench lj --box"}) {
    const ToolRun r = runTool(args);
    EXPECT_EQ(r.status, 2) << args;
  }
  const ToolRun r = runTool("bench lj --box 2");
  std::string all;
  for (const auto& l : r.lines) all += l + "\n";
  EXPECT_NE(all.find("--box"), std::string::npos) << all;
}
