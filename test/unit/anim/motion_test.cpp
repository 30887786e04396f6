// Respiration signals (closed forms) and motion drivers (keyframes, respiration mapping).
#include "particle_organ_model/core/anim/motion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

using namespace particle_organ_model::core;

namespace {}

TEST(Respiration, LujanClosedForm) {
  RespirationConfig c;
  c.model = RespirationConfig::Model::kLujan;
  c.period = 4.0;
  c.amplitude = 0.02;
  c.n = 3;
  c.phi = 0.3;
  const RespirationSignal s(c);
  for (double t = 0.0; t < 9.0; t += 0.37) {
    const double z = 0.0 - c.amplitude * std::pow(std::cos(kPi * t / c.period - c.phi), 2 * c.n);
    EXPECT_NEAR(-s.amplitude(t), z, 1e-15) << t;                    // a(t) = z0 - z(t)
    EXPECT_NEAR(s.amplitude(t), s.amplitude(t + c.period), 1e-12);  // period tau
  }
  // Peak inhale at t = tau phi / pi: amplitude b, phase 0.5.
  const double tp = c.period * c.phi / kPi;
  EXPECT_NEAR(s.amplitude(tp), c.amplitude, 1e-15);
  EXPECT_NEAR(s.phase(tp), 0.5, 1e-12);
  // End-exhale (cos = 0) half a period later: amplitude 0, phase 0.
  EXPECT_NEAR(s.amplitude(tp + 0.5 * c.period), 0.0, 1e-15);
  EXPECT_NEAR(std::fmod(s.phase(tp + 0.5 * c.period) + 0.5, 1.0), 0.5, 1e-9);
  // Long exhale plateau: a < 20% of b for more than half of the cycle with n = 3
  // (|cos| < 0.2^(1/6) on 55.5 % of it), against 30 % for a sinusoid.
  int low = 0;
  for (int i = 0; i < 1000; ++i) low += s.amplitude(i * c.period / 1000) < 0.2 * c.amplitude;
  EXPECT_NEAR(low, 555, 3);
}

TEST(Respiration, SinusoidAndPhase) {
  RespirationConfig c;
  c.model = RespirationConfig::Model::kSinusoid;
  c.period = 5.0;
  c.amplitude = 2.0;
  c.phase = 0.1;
  const RespirationSignal s(c);
  EXPECT_NEAR(s.amplitude(0.5), 0.0, 1e-14);        // t/tau - phase = 0: exhale
  EXPECT_NEAR(s.amplitude(0.5 + 2.5), 2.0, 1e-14);  // half a period later: inhale
  EXPECT_NEAR(s.phase(0.5 + 1.25), 0.25, 1e-12);
  EXPECT_GE(s.phase(100.3), 0.0);
  EXPECT_LT(s.phase(100.3), 1.0);
}

TEST(Respiration, TraceFileInterpolatesAndLoops) {
  const std::string path = ::testing::TempDir() + "/trace.csv";
  {
    std::ofstream f(path);
    f << "time,amplitude\n0,0\n1,2\n2,0\n";
  }
  RespirationConfig c;
  c.model = RespirationConfig::Model::kTrace;
  c.trace_file = path;
  c.normalize = true;
  const RespirationSignal s(c);
  ASSERT_EQ(s.trace().size(), 3u);
  EXPECT_NEAR(s.amplitude(0.5), 0.5, 1e-15);
  EXPECT_NEAR(s.amplitude(1.0), 1.0, 1e-15);
  EXPECT_NEAR(s.amplitude(2.5), 0.5, 1e-12);  // looped
  {
    std::ofstream f(path);
    f << "0,0\n1,x\n";
  }
  EXPECT_THROW(RespirationSignal{c}, ConfigError);
  c.trace_file = "/nonexistent.csv";
  EXPECT_THROW(RespirationSignal{c}, ConfigError);
  std::remove(path.c_str());
}

TEST(Respiration, LiveSamplesInterpolateHoldAndEstimatePhase) {
  RespirationConfig c;
  c.model = RespirationConfig::Model::kLive;
  RespirationSignal s(c);
  EXPECT_EQ(s.amplitude(1.0), 0.0);
  // Sinusoid sampled at 20 Hz, period 4 s.
  for (int i = 0; i <= 400; ++i) {
    const double t = i * 0.05;
    s.pushSample(t, 0.5 * (1 - std::cos(2 * kPi * t / 4.0)));
  }
  EXPECT_NEAR(s.amplitude(10.025), 0.5 * (1 - std::cos(2 * kPi * 10.025 / 4.0)), 1e-3);
  EXPECT_NEAR(s.amplitude(30.0), s.amplitude(20.0), 1e-15);  // held
  // Estimated phase: 0.25 at the upward mid crossing (t = 1 + 4k).
  EXPECT_NEAR(s.phase(17.0 + 1.0), 0.5, 0.02);
  EXPECT_THROW(s.pushSample(21.0, std::nan("")), InvalidArgument);
  s.pushSample(21.0, 0.3, 0.75);
  EXPECT_NEAR(s.phase(21.0), 0.75, 1e-12);
  EXPECT_NEAR(s.phase(22.0), 0.0, 0.02);  // advanced by 1 s of a 4 s period
}

TEST(Motion, StaticAndRespiration) {
  Isometry3 base = makePose(Vec3(0, 0, 0.1), Vec3::Zero());
  MotionConfig m;
  MotionDriver st(m, base);
  EXPECT_TRUE(st.evaluate(3.0, 0.7).pose.isApprox(base));
  m.type = MotionConfig::Type::kRespiration;
  m.direction = Vec3(0, 0, -1);
  m.travel = 0.02;
  m.expansion = 0.1;
  m.center = Vec3(0, 0, 0);
  MotionDriver d(m, base);
  const ObstaclePlacement p = d.evaluate(1.0, 0.5);
  EXPECT_NEAR(p.pose.translation().z(), 0.1 - 0.01, 1e-15);
  EXPECT_NEAR(p.scale.x(), 1.05, 1e-15);
  EXPECT_TRUE(p.uniform());
  // x_world = c + s (pose x - c); inverse round-trips.
  const Vec3 x(0.01, 0.02, 0.03);
  EXPECT_NEAR((p.inverse(p.apply(x)) - x).norm(), 0.0, 1e-15);
  EXPECT_NEAR(p.apply(Vec3::Zero()).z(), 1.05 * 0.09, 1e-15);
}

TEST(Motion, KeyframesLinearCubicLoop) {
  MotionConfig m;
  m.type = MotionConfig::Type::kKeyframes;
  for (int i = 0; i <= 4; ++i) {
    KeyframeConfig k;
    k.time = i;
    k.pose = makePose(Vec3(i * i * 0.01, 0, 0), Vec3(0, 0, 0.1 * i));
    m.keyframes.push_back(k);
  }
  MotionDriver lin(m, Isometry3::Identity());
  EXPECT_NEAR(lin.evaluate(1.5, 0).pose.translation().x(), 0.5 * (0.01 + 0.04), 1e-15);
  EXPECT_NEAR(Eigen::AngleAxisd(lin.evaluate(1.5, 0).pose.linear()).angle(), 0.15, 1e-12);
  EXPECT_NEAR(lin.evaluate(-1, 0).pose.translation().x(), 0.0, 1e-15);  // clamped
  EXPECT_NEAR(lin.evaluate(9, 0).pose.translation().x(), 0.16, 1e-15);  // clamped
  m.interpolation = Interpolation::kCubic;
  MotionDriver cub(m, Isometry3::Identity());
  // Passes through the keyframes; Catmull-Rom reproduces a quadratic in the interior exactly
  // for uniform times: x = 0.01 t^2 at t = 2.5 (tangents (x_{i+1} - x_{i-1}) / 2 are exact).
  EXPECT_NEAR(cub.evaluate(2.0, 0).pose.translation().x(), 0.04, 1e-15);
  EXPECT_NEAR(cub.evaluate(2.5, 0).pose.translation().x(), 0.01 * 6.25, 1e-12);
  m.loop = true;
  MotionDriver loop(m, Isometry3::Identity());
  EXPECT_NEAR(loop.evaluate(4.0 + 1.5, 0).pose.translation().x(),
              loop.evaluate(1.5, 0).pose.translation().x(), 1e-12);
}
