/// @file prediction.hpp
/// Prediction of a breathing target's position `h` seconds ahead (tracking systems act 150-600 ms
/// after the signal), from the live respiration signal and the target's own recent motion.
///
/// Method, in two parts:
///  1. The respiration signal a(t) ahead: a local harmonic model fitted online by weighted least
///     squares, the batch form of the Fourier linear combiner (Vaz & Thakor 1989, IEEE Trans.
///     Biomed. Eng. 36(4); Riviere, Rader & Thakor 1998, IEEE Trans. Biomed. Eng. 45(7), who adapt
///     it to quasi-periodic physiological motion). Around the newest sample time t_n, with
///     tau = t - t_n and omega = 2 pi / T,
///
///         a(t_n + tau) ~ c + d tau + sum_{k=1..K} [ alpha_k cos(k omega tau) + beta_k sin(k omega
///         tau) ]
///
///     is fitted to the recent samples with weights exp(tau / (memory T)) (tau <= 0) and evaluated
///     at tau = h. The period T is the interval between the signal's last two upward crossings of
///     its mid level (the mean of the running minimum and maximum over the last 1.5 periods, with
///     a hysteresis band). The fit gives the estimates a planner reads: phase of the fundamental
///     (0 = its minimum = end-exhale, in cycles), peak-to-peak amplitude 2 |A_1|, baseline (the
///     fundamental's minimum) and baseline drift d.
///  2. The target from the respiration: a correlation model from the surrogate a to the target
///     position, learned online from the model's own motion, as motion-tracking radiotherapy
///     correlates an external breathing signal with the tumour (Schweikard et al. 2000, Comput.
///     Aided Surg. 5(4), the CyberKnife Synchrony model). Here the model is local linear kernel
///     regression of the position on a over the recent states (Gaussian kernel of width
///     map_bandwidth times the signal's range, exponential forgetting with map_memory), so a
///     saturating or curved relation (an organ squeezed against a wall) is followed. The prediction
///     is the newest position plus the model's increment, p(t_n) + g(a^(t_n + h)) - g(a(t_n)), so a
///     bias of g cancels; beyond the amplitudes in the history g goes on linearly (global slope).
///
/// Closed forms: a signal c + d t + K harmonics of a constant period is extrapolated exactly, and a
/// target linear in a is mapped exactly, so the prediction error of a pure sinusoid goes to
/// round-off once two crossings have been seen. A phase jump is forgotten after a few memory
/// times; a period change is followed after the next two crossings. Prediction methods for
/// respiratory motion are judged by RMS error against holding the last position (Sharp et al.
/// 2004, Phys. Med. Biol. 49:425; Ernst et al. 2013, Phys. Med. Biol. 58:3911): `organ_tool
/// predict` measures exactly that (docs/prediction.md).
#pragma once

#include <deque>
#include <optional>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

/// Options of a TargetPredictor.
struct PredictionOptions {
  double horizon = 0.2;         ///< h [s]: how far ahead predict() looks; finite, 0 < h <= 2
  double initial_period = 4.0;  ///< [s] period assumed until two upward crossings have been seen
  double min_period = 1.0;      ///< [s] shortest accepted crossing interval (shorter: noise)
  double max_period = 15.0;     ///< [s] longest; also bounds the history kept (2 max_period)
  double memory = 0.2;       ///< [periods] time constant of the respiration fit's weights, (0, 5]
  int harmonics = 3;         ///< K: harmonics of the breathing frequency in the model, 1..4
  double map_memory = 20.0;  ///< [s] forgetting time of the amplitude -> position map, (0, 600]
  double map_bandwidth = 0.03;  ///< [-] kernel width of the map, fraction of the range of a, (0, 1]
  double hysteresis = 0.1;      ///< [-] crossing band, fraction of the signal's range, [0, 0.45]
  /// Throws InvalidArgument naming the bad field (not finite, out of range, min >= max period).
  void validate() const;
};

/// What the respiration fit estimates at the newest sample.
struct RespirationEstimate {
  double period = 0.0;     ///< [s] interval between the last two upward crossings (or initial)
  double phase = 0.0;      ///< [cycles, 0..1) phase of the fundamental, 0 = end-exhale
  double amplitude = 0.0;  ///< [signal units] peak-to-peak amplitude of the fundamental
  double baseline = 0.0;   ///< [signal units] end-exhale level of the fundamental
  double drift = 0.0;      ///< [signal units / s] baseline drift (slope of the local model)
  int cycles = 0;          ///< upward crossings seen
};

/// Online predictor of one target. Feed every state (time, respiration amplitude, target
/// position) in order; predict() then answers the position `horizon` seconds after the newest
/// state. Until the model is ready (two upward crossings of the respiration signal and one memory
/// time of history) predict() holds the newest position.
class TargetPredictor {
 public:
  /// @throw InvalidArgument when the options are invalid (validate()).
  explicit TargetPredictor(const PredictionOptions& options = PredictionOptions());

  /// Adds one state: time t [s], respiration amplitude a [driver units], target position [m].
  /// A time not after the newest one is ignored (returns false).
  /// @throw InvalidArgument for NaN/Inf.
  bool push(double t, double amplitude, const Vec3& position);

  /// Position [m] predicted at (newest time + horizon); the newest position when not ready.
  /// @throw InvalidArgument when nothing has been pushed.
  Vec3 predict() const { return predict(options_.horizon); }
  /// The same for another horizon h [s] (0 <= h <= 2, finite).
  Vec3 predict(double h) const;
  /// Respiration amplitude predicted at (newest time + h); the newest one when not ready.
  double predictAmplitude(double h) const;

  bool ready() const { return fitted_; }
  RespirationEstimate estimate() const;
  double period() const { return period_; }
  double newestTime() const;
  /// newestTime(), or `fallback` when nothing has been pushed.
  double newestTimeOr(double fallback) const {
    return history_.empty() ? fallback : history_.back().t;
  }
  const PredictionOptions& options() const { return options_; }
  void reset();

 private:
  struct Sample {
    double t;
    double a;
    Vec3 p;
  };
  void updatePeriod(const Sample& s);
  void fit();
  double evaluate(double h) const;
  /// The amplitude -> position map g at amplitude a [m].
  Vec3 map(double a) const;
  /// Slope [m per unit of a] of a straight-line fit of the position on a over the history.
  Vec3 globalSlope() const;

  PredictionOptions options_;
  std::deque<Sample> history_;
  double period_;
  std::optional<double> last_crossing_;
  int crossings_ = 0;
  bool below_ = false;  // the signal was last seen below the lower hysteresis band
  bool fitted_ = false;
  Eigen::VectorXd coefficients_;   // c, d, alpha_1, beta_1, ... of the respiration fit
  double lo_ = 0.0, range_ = 0.0;  // min and max - min of a over the history
};

}  // namespace core
}  // namespace particle_organ_model
