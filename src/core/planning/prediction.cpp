#include "particle_organ_model/core/planning/prediction.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {
namespace {

constexpr double kMaxHorizon = 2.0;      // [s]
constexpr double kWindowMemories = 4.0;  // the fit uses samples up to 4 memory times back

void requireRange(const char* field, double v, double lo, double hi, bool open_lo) {
  if (!std::isfinite(v) || (open_lo ? !(v > lo) : !(v >= lo)) || !(v <= hi))
    throw InvalidArgument(std::string("prediction: ") + field + " must be finite and in " +
                          (open_lo ? "(" : "[") + std::to_string(lo) + ", " + std::to_string(hi) +
                          "], got " + std::to_string(v));
}

}  // namespace

void PredictionOptions::validate() const {
  requireRange("horizon", horizon, 0.0, kMaxHorizon, true);
  requireRange("initial_period", initial_period, 0.1, 60.0, true);
  requireRange("min_period", min_period, 0.0, 60.0, true);
  requireRange("max_period", max_period, 0.0, 60.0, true);
  if (!(min_period < max_period))
    throw InvalidArgument("prediction: min_period must be < max_period");
  requireRange("memory", memory, 0.0, 5.0, true);
  if (harmonics < 1 || harmonics > 4)
    throw InvalidArgument("prediction: harmonics must be in [1, 4], got " +
                          std::to_string(harmonics));
  requireRange("hysteresis", hysteresis, 0.0, 0.45, false);
  requireRange("map_memory", map_memory, 0.0, 600.0, true);
  requireRange("map_bandwidth", map_bandwidth, 0.0, 1.0, true);
}

TargetPredictor::TargetPredictor(const PredictionOptions& options)
    : options_(options), period_(options.initial_period) {
  options_.validate();
}

void TargetPredictor::reset() {
  history_.clear();
  period_ = options_.initial_period;
  last_crossing_.reset();
  crossings_ = 0;
  below_ = false;
  fitted_ = false;
}

double TargetPredictor::newestTime() const {
  if (history_.empty()) throw InvalidArgument("prediction: no state pushed yet");
  return history_.back().t;
}

bool TargetPredictor::push(double t, double amplitude, const Vec3& position) {
  if (!std::isfinite(t) || !std::isfinite(amplitude) || !position.allFinite())
    throw InvalidArgument("prediction: NaN/Inf in a pushed state (time, amplitude or position)");
  if (!history_.empty() && !(t > history_.back().t)) return false;
  const Sample s{t, amplitude, position};
  updatePeriod(s);
  history_.push_back(s);
  const double keep = std::max(2.0 * options_.max_period, 1.5 * options_.map_memory);
  while (history_.size() > 2 && t - history_.front().t > keep) history_.pop_front();
  fit();
  return true;
}

void TargetPredictor::updatePeriod(const Sample& s) {
  if (history_.empty()) return;
  // Mid level and range over the last 1.5 periods.
  double lo = s.a, hi = s.a;
  for (auto it = history_.rbegin(); it != history_.rend() && s.t - it->t <= 1.5 * period_; ++it) {
    lo = std::min(lo, it->a);
    hi = std::max(hi, it->a);
  }
  if (!(hi > lo)) return;
  const double mid = 0.5 * (lo + hi), band = options_.hysteresis * (hi - lo);
  const Sample& prev = history_.back();
  if (s.a < mid - band) below_ = true;
  if (!(below_ && prev.a < mid && s.a >= mid)) return;
  below_ = false;
  const double tc = prev.t + (mid - prev.a) / (s.a - prev.a) * (s.t - prev.t);
  if (last_crossing_) {
    const double interval = tc - *last_crossing_;
    if (interval < options_.min_period) return;  // a ripple, not a breath
    if (interval <= options_.max_period) period_ = interval;
  }
  last_crossing_ = tc;
  ++crossings_;
}

void TargetPredictor::fit() {
  fitted_ = false;
  if (crossings_ < 2) return;
  const double T = period_, omega = 2.0 * kPi / T, tau_w = options_.memory * T;
  const int K = options_.harmonics, n = 2 + 2 * K;
  const Sample& newest = history_.back();
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(n), phi(n);
  std::size_t used = 0;
  for (auto it = history_.rbegin(); it != history_.rend(); ++it) {
    const double tau = it->t - newest.t;
    if (-tau > kWindowMemories * tau_w) break;
    const double w = std::exp(tau / tau_w);
    phi(0) = 1.0;
    phi(1) = tau / T;
    for (int k = 1; k <= K; ++k) {
      phi(2 * k) = std::cos(k * omega * tau);
      phi(2 * k + 1) = std::sin(k * omega * tau);
    }
    m.noalias() += w * phi * phi.transpose();
    b.noalias() += w * (it->a - newest.a) * phi;
    ++used;
  }
  if (used < static_cast<std::size_t>(3 * n)) return;
  // A tiny ridge keeps a constant or a purely linear signal solvable.
  m.diagonal().array() += 1e-10 * m.trace() / n;
  coefficients_ = m.ldlt().solve(b);
  double lo = newest.a, hi = newest.a;
  for (const Sample& s : history_) {
    lo = std::min(lo, s.a);
    hi = std::max(hi, s.a);
  }
  lo_ = lo;
  range_ = hi - lo;
  fitted_ = coefficients_.allFinite() && range_ > 0.0;
}

double TargetPredictor::evaluate(double h) const {
  const double T = period_, omega = 2.0 * kPi / T;
  double v = coefficients_(0) + coefficients_(1) * h / T;
  for (int k = 1; k <= options_.harmonics; ++k)
    v += coefficients_(2 * k) * std::cos(k * omega * h) +
         coefficients_(2 * k + 1) * std::sin(k * omega * h);
  return v;
}

Vec3 TargetPredictor::map(double a) const {
  // Local linear kernel regression: minimise sum_i w_i |p_i - g - s (a_i - a)|^2 over g, s.
  const double width = options_.map_bandwidth * range_, t_n = history_.back().t;
  double s0 = 0.0, s1 = 0.0, s2 = 0.0;
  Vec3 q0 = Vec3::Zero(), q1 = Vec3::Zero();
  for (const Sample& s : history_) {
    const double u = (s.a - a) / width;
    const double w = std::exp(-0.5 * u * u - (t_n - s.t) / options_.map_memory);
    const double x = s.a - a;
    s0 += w;
    s1 += w * x;
    s2 += w * x * x;
    q0 += w * s.p;
    q1 += w * x * s.p;
  }
  if (!(s0 > 0.0)) return history_.back().p;
  const double det = s0 * s2 - s1 * s1;
  // Too few distinct amplitudes near a for a slope: the weighted mean (Nadaraya-Watson).
  if (!(det > 1e-12 * s0 * s0 * width * width)) return q0 / s0;
  return (s2 * q0 - s1 * q1) / det;
}

Vec3 TargetPredictor::globalSlope() const {
  const double t_n = history_.back().t;
  double s0 = 0.0, s1 = 0.0, s2 = 0.0;
  Vec3 q0 = Vec3::Zero(), q1 = Vec3::Zero();
  for (const Sample& s : history_) {
    const double w = std::exp(-(t_n - s.t) / options_.map_memory);
    s0 += w;
    s1 += w * s.a;
    s2 += w * s.a * s.a;
    q0 += w * s.p;
    q1 += w * s.a * s.p;
  }
  const double det = s0 * s2 - s1 * s1;
  if (!(det > 0.0)) return Vec3::Zero();
  return (s0 * q1 - s1 * q0) / det;
}

Vec3 TargetPredictor::predict(double h) const {
  if (history_.empty()) throw InvalidArgument("prediction: no state pushed yet");
  requireRange("horizon", h, 0.0, kMaxHorizon, false);
  const Sample& newest = history_.back();
  if (!fitted_) return newest.p;
  // Beyond the amplitudes seen, g is continued linearly from the nearest one seen with the slope
  // of a straight-line fit over the whole history (a local slope at the edge, from a few samples
  // of a breath's turning point, is unreliable).
  const double a_ahead = newest.a + evaluate(h);
  const double a_seen = std::clamp(a_ahead, lo_, lo_ + range_);
  return newest.p + map(a_seen) + (a_ahead - a_seen) * globalSlope() - map(newest.a);
}

double TargetPredictor::predictAmplitude(double h) const {
  if (history_.empty()) throw InvalidArgument("prediction: no state pushed yet");
  requireRange("horizon", h, 0.0, kMaxHorizon, false);
  const Sample& newest = history_.back();
  if (!fitted_) return newest.a;
  return newest.a + evaluate(h);
}

RespirationEstimate TargetPredictor::estimate() const {
  RespirationEstimate e;
  e.period = period_;
  e.cycles = crossings_;
  if (!fitted_) {
    if (!history_.empty()) e.baseline = history_.back().a;
    return e;
  }
  const double alpha = coefficients_(2), beta = coefficients_(3);
  const double a1 = std::hypot(alpha, beta);
  // a(tau) = c + a1 cos(omega tau - psi); its minimum (end-exhale) is phase 0.
  const double psi = std::atan2(beta, alpha);
  double phase = (kPi - psi) / (2.0 * kPi);
  phase -= std::floor(phase);
  e.phase = phase >= 1.0 ? 0.0 : phase;
  e.amplitude = 2.0 * a1;
  e.baseline = history_.back().a + coefficients_(0) - a1;
  e.drift = coefficients_(1) / period_;
  return e;
}

}  // namespace core
}  // namespace particle_organ_model
