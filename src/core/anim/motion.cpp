#include "particle_organ_model/core/anim/motion.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "particle_organ_model/core/common/bounded_read.hpp"

namespace particle_organ_model {
namespace core {
namespace {

double frac(double x) {
  double f = x - std::floor(x);
  if (f >= 1.0) f = 0.0;
  return f;
}

/// Linear interpolation in a sorted (time, value) sequence, clamped at the ends.
template <class Seq>
double interpolate(const Seq& s, double t) {
  if (s.empty()) return 0.0;
  if (t <= s.front().first) return s.front().second;
  if (t >= s.back().first) return s.back().second;
  auto it =
      std::upper_bound(s.begin(), s.end(), t,
                       [](double v, const std::pair<double, double>& p) { return v < p.first; });
  const auto& b = *it;
  const auto& a = *(it - 1);
  const double w = (t - a.first) / (b.first - a.first);
  return a.second + w * (b.second - a.second);
}

std::vector<std::pair<double, double>> readTrace(const std::string& path) {
  const auto text = readRegularFile(path, kMaxTextFileBytes, "respiration trace");
  if (!text) throw ConfigError(path + ": cannot open respiration trace");
  std::istringstream in(*text);
  std::vector<std::pair<double, double>> out;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    for (char& c : line)
      if (c == ',' || c == ';' || c == '\t') c = ' ';
    std::istringstream ls(line);
    std::string first;
    if (!(ls >> first)) continue;
    char* end = nullptr;
    const double t = std::strtod(first.c_str(), &end);
    if (end == first.c_str() || *end != '\0') {
      if (out.empty()) continue;  // a header line
      throw ConfigError(path + ":" + std::to_string(lineno) + ": not a number: '" + first + "'");
    }
    double a;
    if (!(ls >> a))
      throw ConfigError(path + ":" + std::to_string(lineno) + ": expected 'time, amplitude'");
    if (!std::isfinite(t) || !std::isfinite(a))
      throw ConfigError(path + ":" + std::to_string(lineno) + ": NaN/Inf value");
    if (!out.empty() && !(t > out.back().first))
      throw ConfigError(path + ":" + std::to_string(lineno) + ": times must increase strictly");
    out.emplace_back(t, a);
  }
  if (out.size() < 2) throw ConfigError(path + ": a respiration trace needs at least 2 samples");
  return out;
}

}  // namespace

RespirationSignal::RespirationSignal(const RespirationConfig& config) : config_(config) {
  if (config_.model == RespirationConfig::Model::kTrace) {
    trace_ = readTrace(config_.trace_file);
    if (config_.normalize) {
      double lo = trace_.front().second, hi = lo;
      for (const auto& s : trace_) {
        lo = std::min(lo, s.second);
        hi = std::max(hi, s.second);
      }
      if (!(hi > lo))
        throw ConfigError(config_.trace_file + ": constant trace cannot be normalised");
      for (auto& s : trace_) s.second = (s.second - lo) / (hi - lo);
    }
    // Mid-level crossings for the phase estimate.
    double lo = trace_.front().second, hi = lo;
    for (const auto& s : trace_) {
      lo = std::min(lo, s.second);
      hi = std::max(hi, s.second);
    }
    const double mid = 0.5 * (lo + hi);
    for (std::size_t i = 1; i < trace_.size(); ++i) {
      const auto& a = trace_[i - 1];
      const auto& b = trace_[i];
      if (a.second < mid && b.second >= mid)
        up_crossings_.push_back(a.first +
                                (mid - a.second) / (b.second - a.second) * (b.first - a.first));
    }
  }
}

double RespirationSignal::traceValue(double t) const {
  const double t0 = trace_.front().first, t1 = trace_.back().first;
  if (config_.loop && t > t1) t = t0 + std::fmod(t - t0, t1 - t0);
  return interpolate(trace_, t);
}

double RespirationSignal::liveValue(double t) const { return interpolate(live_, t); }

double RespirationSignal::amplitude(double t) const {
  const auto& c = config_;
  switch (c.model) {
    case RespirationConfig::Model::kNone:
      return 0.0;
    case RespirationConfig::Model::kLujan: {
      const double co = std::cos(kPi * t / c.period - c.phi);
      return c.baseline + c.amplitude * std::pow(co * co, c.n);
    }
    case RespirationConfig::Model::kSinusoid:
      return c.baseline +
             c.amplitude * 0.5 * (1.0 - std::cos(2.0 * kPi * (t / c.period - c.phase)));
    case RespirationConfig::Model::kTrace:
      return c.baseline + c.amplitude * traceValue(t);
    case RespirationConfig::Model::kLive:
      return c.baseline + liveValue(t);
  }
  return 0.0;
}

double RespirationSignal::estimatedPhase(double t) const {
  // Upward mid-level crossings: the last one before t and the period between the last two.
  if (up_crossings_.size() < 2) return 0.0;
  double tt = t;
  if (config_.model == RespirationConfig::Model::kTrace && config_.loop && !trace_.empty() &&
      t > trace_.back().first) {
    const double t0 = trace_.front().first, t1 = trace_.back().first;
    tt = t0 + std::fmod(t - t0, t1 - t0);
  }
  auto it = std::upper_bound(up_crossings_.begin(), up_crossings_.end(), tt);
  if (it == up_crossings_.begin()) {
    const double period = up_crossings_[1] - up_crossings_[0];
    return frac(0.25 + (tt - up_crossings_[0]) / period);
  }
  const std::size_t k = static_cast<std::size_t>(it - up_crossings_.begin()) - 1;
  const double period =
      k >= 1 ? up_crossings_[k] - up_crossings_[k - 1] : up_crossings_[1] - up_crossings_[0];
  return frac(0.25 + (tt - up_crossings_[k]) / period);
}

double RespirationSignal::phase(double t) const {
  const auto& c = config_;
  switch (c.model) {
    case RespirationConfig::Model::kNone:
      return 0.0;
    case RespirationConfig::Model::kLujan:
      return frac(t / c.period - c.phi / kPi + 0.5);
    case RespirationConfig::Model::kSinusoid:
      return frac(t / c.period - c.phase);
    case RespirationConfig::Model::kTrace:
      return estimatedPhase(t);
    case RespirationConfig::Model::kLive:
      if (live_phase_) {
        // Advance the last given phase by the measured period when one is known.
        if (up_crossings_.size() >= 2) {
          const double period = up_crossings_.back() - up_crossings_[up_crossings_.size() - 2];
          return frac(live_phase_->second + (t - live_phase_->first) / period);
        }
        return frac(live_phase_->second);
      }
      return estimatedPhase(t);
  }
  return 0.0;
}

void RespirationSignal::pushSample(double t, double a, std::optional<double> ph) {
  if (!std::isfinite(t) || !std::isfinite(a) || (ph && !std::isfinite(*ph)))
    throw InvalidArgument("respiration sample: NaN/Inf value");
  if (!live_.empty() && t <= live_.back().first) return;
  if (live_.empty()) {
    live_min_ = live_max_ = a;
  } else {
    // Slowly forgetting range for the mid level.
    live_min_ = std::min(live_min_, a);
    live_max_ = std::max(live_max_, a);
    const double mid = 0.5 * (live_min_ + live_max_);
    const auto& prev = live_.back();
    if (prev.second < mid && a >= mid && live_max_ > live_min_)
      up_crossings_.push_back(prev.first +
                              (mid - prev.second) / (a - prev.second) * (t - prev.first));
    if (up_crossings_.size() > 16) up_crossings_.erase(up_crossings_.begin());
  }
  live_.emplace_back(t, a);
  while (live_.size() > 4096) live_.pop_front();
  if (ph) live_phase_ = std::make_pair(t, frac(*ph));
}

MotionDriver::MotionDriver(const MotionConfig& config, const Isometry3& base_pose)
    : config_(config), base_(base_pose) {
  if (config_.type == MotionConfig::Type::kKeyframes && config_.keyframes.empty())
    throw ConfigError("motion.keyframes: must not be empty");
}

Isometry3 MotionDriver::keyframePose(double t) const {
  const auto& k = config_.keyframes;
  if (config_.loop) {
    const double period = k.back().time;
    t = std::fmod(t, period);
    if (t < 0) t += period;
  }
  if (k.size() == 1 || t <= k.front().time) return k.front().pose;
  if (t >= k.back().time) return k.back().pose;
  std::size_t i = 1;
  while (k[i].time < t) ++i;
  const auto& a = k[i - 1];
  const auto& b = k[i];
  const double w = (t - a.time) / (b.time - a.time);
  Isometry3 out = Isometry3::Identity();
  const Eigen::Quaterniond qa(a.pose.linear()), qb(b.pose.linear());
  out.linear() = qa.slerp(w, qb).toRotationMatrix();
  const Vec3 pa = a.pose.translation(), pb = b.pose.translation();
  if (config_.interpolation == Interpolation::kLinear) {
    out.translation() = pa + w * (pb - pa);
  } else {
    // Catmull-Rom (non-uniform times handled by finite-difference tangents), clamped ends:
    // cubic Hermite with m_i = (p_{i+1} - p_{i-1}) / (t_{i+1} - t_{i-1}) [m/s].
    auto tangent = [&](std::size_t j) -> Vec3 {
      if (k.size() < 3) return Vec3((pb - pa) / (b.time - a.time));
      const std::size_t lo = j == 0 ? 0 : j - 1;
      const std::size_t hi = j + 1 >= k.size() ? k.size() - 1 : j + 1;
      return (k[hi].pose.translation() - k[lo].pose.translation()) / (k[hi].time - k[lo].time);
    };
    const double h = b.time - a.time;
    const Vec3 ma = tangent(i - 1) * h, mb = tangent(i) * h;
    const double w2 = w * w, w3 = w2 * w;
    out.translation() = (2 * w3 - 3 * w2 + 1) * pa + (w3 - 2 * w2 + w) * ma +
                        (-2 * w3 + 3 * w2) * pb + (w3 - w2) * mb;
  }
  return out;
}

ObstaclePlacement MotionDriver::evaluate(double t, double a) const {
  ObstaclePlacement p;
  p.pose = base_;
  p.center = base_.translation();
  switch (config_.type) {
    case MotionConfig::Type::kStatic:
      break;
    case MotionConfig::Type::kKeyframes:
      p.pose = keyframePose(t);
      p.center = p.pose.translation();
      break;
    case MotionConfig::Type::kRespiration: {
      p.pose = base_;
      p.pose.translation() = base_.translation() + config_.direction * config_.travel * a;
      p.center = config_.center ? *config_.center : base_.translation();
      // A scale <= 0 (an amplitude beyond the range the scene was validated for: a live signal
      // or a raw trace) is held at 1e-6 so that the placement stays invertible.
      if (config_.expansion_axes) {
        for (int k = 0; k < 3; ++k) {
          p.scale[k] = 1.0 + (*config_.expansion_axes)[k] * a;
          if (!(p.scale[k] > 0.0)) p.scale[k] = 1e-6;
        }
      } else {
        double s = 1.0 + config_.expansion * a;
        if (!(s > 0.0)) s = 1e-6;
        p.scale = Vec3::Constant(s);
      }
      break;
    }
  }
  return p;
}

}  // namespace core
}  // namespace particle_organ_model
