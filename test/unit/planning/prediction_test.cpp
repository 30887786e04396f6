// Tests of the target predictor (core/planning/prediction.hpp) against closed forms: a sinusoid
// (with and without baseline drift) is predicted to round-off once two cycles are seen; a phase
// jump and a period change are recovered from; on both shipped respiration traces the prediction
// beats holding the last position.
#include "particle_organ_model/core/planning/prediction.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <string>

#include "particle_organ_model/core/anim/motion.hpp"
#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {
namespace {

constexpr double kRate = 30.0;  // [Hz] the node's publish rate
const Vec3 kDirection = Vec3(0.2, -0.3, 1.0).normalized();
const Vec3 kOrigin(0.01, 0.02, -0.03);
constexpr double kTravel = 0.015;  // [m]

Vec3 targetAt(double a) { return kOrigin + kTravel * a * kDirection; }

struct FeedResult {
  double max_error_after = 0.0;  // [m] prediction error after t_check
  double max_error_before = 0.0;
  double max_hold_after = 0.0;  // [m] error of holding, after t_check
  RespirationEstimate last;
  double last_time = 0.0;
};

/// Feeds a(t) at 30 Hz up to `duration` and compares predict() with the position reached.
FeedResult feed(const std::function<double(double)>& a, double duration, double t_check,
                const PredictionOptions& options = PredictionOptions()) {
  TargetPredictor p(options);
  FeedResult r;
  const double h = options.horizon;
  for (int i = 0; i / kRate <= duration; ++i) {
    const double t = i / kRate;
    p.push(t, a(t), targetAt(a(t)));
    const double err = (p.predict() - targetAt(a(t + h))).norm();
    if (t >= t_check) {
      r.max_error_after = std::max(r.max_error_after, err);
      r.max_hold_after = std::max(r.max_hold_after, (targetAt(a(t)) - targetAt(a(t + h))).norm());
    } else if (p.ready()) {
      r.max_error_before = std::max(r.max_error_before, err);
    }
    r.last = p.estimate();
    r.last_time = t;
  }
  return r;
}

TEST(PredictionOptions, ValidateNamesTheField) {
  PredictionOptions o;
  EXPECT_NO_THROW(o.validate());
  for (double h : {0.0, -0.1, 2.5, std::nan("")}) {
    o.horizon = h;
    try {
      o.validate();
      FAIL() << "horizon " << h << " accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("horizon"), std::string::npos) << e.what();
    }
  }
  o = PredictionOptions();
  o.harmonics = 0;
  EXPECT_THROW(o.validate(), InvalidArgument);
  o = PredictionOptions();
  o.min_period = 20.0;
  EXPECT_THROW(o.validate(), InvalidArgument);
  o = PredictionOptions();
  o.memory = 0.0;
  EXPECT_THROW(TargetPredictor{o}, InvalidArgument);
}

TEST(TargetPredictor, RejectsNanAndIgnoresOldSamples) {
  TargetPredictor p;
  EXPECT_THROW(p.predict(), InvalidArgument);
  EXPECT_TRUE(p.push(1.0, 0.0, Vec3::Zero()));
  EXPECT_FALSE(p.push(1.0, 0.5, Vec3::Ones()));
  EXPECT_THROW(p.push(2.0, std::nan(""), Vec3::Zero()), InvalidArgument);
  EXPECT_THROW(p.push(2.0, 0.0, Vec3(0, std::nan(""), 0)), InvalidArgument);
  // Not ready: the newest position is held.
  EXPECT_FALSE(p.ready());
  EXPECT_EQ(p.predict(), Vec3::Zero());
  EXPECT_THROW(p.predict(3.0), InvalidArgument);
}

TEST(TargetPredictor, SinusoidIsPredictedExactlyAfterWarmUp) {
  const double T = 4.0;
  auto a = [&](double t) { return 0.5 * (1.0 - std::cos(2.0 * kPi * t / T)); };
  const FeedResult r = feed(a, 30.0, 10.0);
  EXPECT_LT(r.max_error_after, 1e-6);  // [m]
  EXPECT_GT(r.max_hold_after, 2e-3);   // holding is off by millimetres
  EXPECT_NEAR(r.last.period, T, 1e-5);
  EXPECT_NEAR(r.last.amplitude, 1.0, 1e-5);
  EXPECT_NEAR(r.last.baseline, 0.0, 1e-5);
  EXPECT_NEAR(r.last.drift, 0.0, 1e-6);
  double expected_phase = r.last_time / T - std::floor(r.last_time / T);
  double dphase = std::remainder(r.last.phase - expected_phase, 1.0);
  EXPECT_NEAR(dphase, 0.0, 1e-5);
  EXPECT_GE(r.last.cycles, 7);  // crossings at t = 1, 5, ..., 29 (the first rise may be missed)
}

TEST(TargetPredictor, SinusoidWithBaselineDriftAndHarmonic) {
  const double T = 3.5;
  // The second harmonic makes the cycle asymmetric; the drift is 0.02 per second.
  auto a = [&](double t) {
    const double w = 2.0 * kPi * t / T;
    return 0.5 * (1.0 - std::cos(w)) + 0.15 * std::sin(2.0 * w) + 0.02 * t;
  };
  const FeedResult r = feed(a, 30.0, 12.0);
  EXPECT_LT(r.max_error_after, 1e-6);
  EXPECT_NEAR(r.last.drift, 0.02, 1e-5);
}

TEST(TargetPredictor, RecoversFromAPhaseJump) {
  const double T = 4.0, jump_time = 12.3;
  auto a = [&](double t) {
    const double phase = t / T + (t >= jump_time ? 0.25 : 0.0);
    return 0.5 * (1.0 - std::cos(2.0 * kPi * phase));
  };
  // Just after the jump the model is wrong (large error); two crossings later it is exact again.
  const FeedResult early = feed(a, jump_time + 1.0, jump_time);
  EXPECT_GT(early.max_error_after, 1e-3);
  const FeedResult r = feed(a, 36.0, jump_time + 3.0 * T);
  EXPECT_LT(r.max_error_after, 1e-6);
  EXPECT_NEAR(r.last.period, T, 1e-5);
}

TEST(TargetPredictor, FollowsAPeriodChange) {
  const double t_change = 12.0, T0 = 4.0, T1 = 3.0;
  auto a = [&](double t) {
    const double phase = t < t_change ? t / T0 : t_change / T0 + (t - t_change) / T1;
    return 0.5 * (1.0 - std::cos(2.0 * kPi * phase));
  };
  const FeedResult r = feed(a, 33.0, t_change + 3.0 * T1);
  EXPECT_LT(r.max_error_after, 1e-6);
  EXPECT_NEAR(r.last.period, T1, 1e-5);
}

// The shipped traces (config/respiration/, scripts/make_respiration_traces) through a nonlinear,
// saturating amplitude -> target relation, sampled at 30 Hz: the prediction at 0.2 s beats
// holding the last position (RMS over the samples after 12 s). The figures on a simulated organ
// are benchmark output (./scripts/bench --only prediction), not asserted.
TEST(TargetPredictor, BeatsHoldingOnTheShippedTraces) {
  for (const char* name : {"regular", "irregular"}) {
    RespirationConfig rc;
    rc.model = RespirationConfig::Model::kTrace;
    rc.trace_file = std::string(POM_SOURCE_DIR) + "/config/respiration/" + name + ".csv";
    const RespirationSignal signal(rc);
    ASSERT_GT(signal.trace().back().first, 100.0) << name;
    auto target = [&](double t) {
      return targetAt(std::tanh(1.5 * signal.amplitude(t)) / std::tanh(1.5));
    };
    TargetPredictor p;
    double sum_pred = 0.0, sum_hold = 0.0;
    for (int i = 0; i / kRate <= 100.0; ++i) {
      const double t = i / kRate;
      p.push(t, signal.amplitude(t), target(t));
      if (t < 12.0) continue;
      const Vec3 reached = target(t + 0.2);
      sum_pred += (p.predict() - reached).squaredNorm();
      sum_hold += (target(t) - reached).squaredNorm();
    }
    EXPECT_LT(sum_pred, sum_hold) << name;
    std::printf("%s: RMS prediction / hold = %.3f\n", name, std::sqrt(sum_pred / sum_hold));
  }
}

}  // namespace
}  // namespace core
}  // namespace particle_organ_model
