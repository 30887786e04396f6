// The World's live respiration input (feedRespiration): the newest sample of a step wins, a rate
// limit bounds the amplitude's change per step, reset and a new driver forget the input; a
// relative trace path given later resolves against the scene's directory.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/config/scene.hpp"

namespace particle_organ_model {
namespace core {
namespace {

const char* kScene =
    "name: live\n"
    "integrator: {dt: 1.0e-3}\n"
    "respiration: {model: live}\n"
    "organs:\n"
    "  - name: blob\n"
    "    shape: \"sphere:r=0.02\"\n"
    "    layers: [{name: skin, radius: 0.006}]\n"
    "    links: {mode: springs, drag: 0.02}\n";

TEST(RespirationInput, TheNewestSampleOfAStepWins) {
  World w(parseScene(kScene));
  w.feedRespiration(0.2);
  w.feedRespiration(0.9);
  w.feedRespiration(0.5);
  ASSERT_TRUE(w.step().ok);
  EXPECT_DOUBLE_EQ(w.respirationAmplitude(), 0.5);
  EXPECT_TRUE(w.respirationInputSettled());
  EXPECT_THROW(w.feedRespiration(std::nan("")), InvalidArgument);
}

TEST(RespirationInput, ARateLimitBoundsTheChangePerStep) {
  World w(parseScene(kScene));
  const double rate = 50.0;  // [1/s]: 0.05 per step of 1 ms
  w.setRespirationRateLimit(rate);
  w.feedRespiration(1.0);
  for (int k = 1; k <= 20; ++k) {
    EXPECT_FALSE(w.respirationInputSettled()) << "step " << k;
    ASSERT_TRUE(w.step().ok);
    EXPECT_NEAR(w.respirationAmplitude(), std::min(1.0, rate * 1e-3 * k), 1e-12) << "step " << k;
  }
  EXPECT_TRUE(w.respirationInputSettled());
  // Back down: the same bound, and the newest target counts.
  w.feedRespiration(0.0);
  w.feedRespiration(0.9);
  ASSERT_TRUE(w.step().ok);
  EXPECT_NEAR(w.respirationAmplitude(), 0.95, 1e-12);
  ASSERT_TRUE(w.step().ok);
  EXPECT_NEAR(w.respirationAmplitude(), 0.9, 1e-12);
  EXPECT_TRUE(w.respirationInputSettled());
  EXPECT_THROW(w.setRespirationRateLimit(-1.0), InvalidArgument);
}

TEST(RespirationInput, ResetAndANewDriverForgetTheInput) {
  World w(parseScene(kScene));
  w.setRespirationRateLimit(10.0);
  w.feedRespiration(1.0);
  w.advance(0.01);
  EXPECT_GT(w.respirationAmplitude(), 0.05);
  EXPECT_FALSE(w.respirationInputSettled());
  w.reset();
  EXPECT_TRUE(w.respirationInputSettled());
  EXPECT_EQ(w.time(), 0.0);
  EXPECT_DOUBLE_EQ(w.respirationAmplitude(), 0.0);  // the baseline: no sample from before
  // Samples at the new (earlier) times are taken again.
  w.setRespirationRateLimit(0.0);
  w.feedRespiration(0.3);
  ASSERT_TRUE(w.step().ok);
  EXPECT_DOUBLE_EQ(w.respirationAmplitude(), 0.3);
  w.setRespiration("{model: live, baseline: 0.1}");
  EXPECT_DOUBLE_EQ(w.respirationAmplitude(), 0.1);
}

TEST(RespirationInput, ARelativeTracePathResolvesAgainstTheScenesDirectory) {
  char dir_template[] = "/tmp/pom_trace_XXXXXX";
  ASSERT_NE(nullptr, mkdtemp(dir_template));
  const std::string dir = dir_template;
  {
    std::ofstream(dir + "/breath.csv") << "0, 0\n1, 1\n2, 0\n";
    std::ofstream(dir + "/scene.yaml") << kScene;
  }
  World w(loadScene(dir + "/scene.yaml"));
  EXPECT_EQ(w.scene().base_dir, dir);
  w.setRespiration("{model: trace, file: breath.csv, loop: false}");
  w.advance(0.5);
  EXPECT_NEAR(w.respirationAmplitude(), 0.5, 1e-9);
  // The same text from a scene without a directory looks in the working directory.
  World here(parseScene(kScene));
  EXPECT_THROW(here.setRespiration("{model: trace, file: breath.csv}"), ConfigError);
  std::remove((dir + "/breath.csv").c_str());
  std::remove((dir + "/scene.yaml").c_str());
  rmdir(dir.c_str());
}

}  // namespace
}  // namespace core
}  // namespace particle_organ_model
