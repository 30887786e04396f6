/// @file calibration.hpp
/// Calibration (MODEL.md "Calibration"; docs/calibration.md): find the scene parameters theta
/// (parameters.hpp) that minimise sum_k,t |x_k(t; theta) - y_k(t)|^2 between the model positions
/// x_k of landmarks k and their observations y_k (observations.hpp), within bounds.
///
/// Each landmark is bound to the model at its time-0 (phase-0) observation like a tracked point:
/// to the innermost organ (smallest rest volume) whose rest boundary contains it, by inverse-
/// distance weights to its nearest particles (anim/surface_binding.hpp), so x_k(0) = y_k(0) and
/// the time-0 observations do not enter the residual. A model evaluation copies the scene, sets
/// theta, builds a World, runs it to each observation time (the nearest integrator step) and reads
/// the bound landmarks. The organs' fills (recon) do not depend on the parameters: they are built
/// once, with the problem, and handed to each evaluation's World (World::replaceOrgan).
///
/// The optimiser is a bounded Levenberg-Marquardt (Levenberg 1944, Marquardt 1963; as in
/// Nocedal & Wright, "Numerical Optimization", 2nd ed., 10.3) on scaled parameters
/// u in [0, 1] (log-scaled for positive material constants, parameters.hpp), steps projected
/// onto the bounds; the Jacobian comes from forward differences, its P evaluations (and the
/// trial steps of several damping values) run in parallel on independent Worlds. Each World runs
/// on one thread and the batches do not depend on the thread count: the fit is bitwise the same
/// for any number of threads.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "particle_organ_model/core/calib/observations.hpp"
#include "particle_organ_model/core/calib/parameters.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/config/scene.hpp"

namespace particle_organ_model {
namespace core {

struct OrganReconstruction;

struct CalibrationOptions {
  int threads = 1;  ///< model evaluations run at once (1..256)
  /// Damping values tried at once per trial batch of a Levenberg-Marquardt iteration (lambda,
  /// 4 lambda, ...; 1..16). It does not depend on `threads`, so the fit (every value, the RMS,
  /// the evaluation count) is the same bitwise for any thread count.
  int trials = 2;
  int max_evaluations = 120;  ///< model evaluations of the whole fit (>= 2)
  double ftol = 1e-4;  ///< stop when an accepted step lowers the cost by less than this (relative)
  double xtol = 1e-4;  ///< stop when a step moves every scaled parameter by less than this
  double fd_step = 2e-3;  ///< forward-difference step in scaled units (bounds span 1)
  /// @throw InvalidArgument naming the field.
  void validate() const;
};

/// A landmark as bound to the model.
struct LandmarkBinding {
  std::string name;
  std::string organ;         ///< the organ it is bound to
  Vec3 rest = Vec3::Zero();  ///< [m] its time-0 observation
  bool held_out = false;     ///< not fitted (reported apart)
};

/// Distances |x_k(t) - y_k(t)| over a landmark's observations after time 0 [mm].
struct LandmarkResidual {
  std::string name;
  bool held_out = false;
  int count = 0;
  double mean_mm = 0.0, rms_mm = 0.0, max_mm = 0.0;
};

struct ResidualSummary {
  std::vector<LandmarkResidual> landmarks;  ///< in the order of the observation file
  LandmarkResidual fitted, held_out;        ///< pooled over the fitted / held-out landmarks
};

/// Model positions of every landmark at each of its observations (same order as the
/// ObservationSet; index 0 is the binding observation) [m].
using LandmarkTrajectories = std::vector<std::vector<Vec3>>;

class CalibrationProblem {
 public:
  /// Binds the landmarks (builds the scene's World once) and checks the observations against
  /// the run. `holdout`: landmark names left out of the fit.
  /// @throw InvalidArgument for a phase file with a non-periodic respiration model, an unknown
  ///        hold-out name, no landmark left to fit; ParseError naming the line of
  ///        an observation outside the run or a landmark inside no organ; what resolveParameters()
  ///        and World() throw.
  /// `fit_offsets`: also fit a constant offset per landmark (its binding error, see residuals()).
  /// `simulated_organs` (optional): the evaluations simulate only these organs (the others, their
  /// targets and events are left out: they cost time and, when kinematic obstacles separate
  /// them from these, do not change the landmarks). Checked here at the start values: the
  /// landmarks' trajectories must be within 1e-9 m of those of the whole scene.
  /// @throw InvalidArgument also for an unknown organ in `simulated_organs`, a landmark in an
  ///        organ left out, and trajectories that the left-out organs change (naming by how much).
  CalibrationProblem(const SceneConfig& scene, ObservationSet observations,
                     std::vector<ParameterSpec> params,
                     const std::vector<std::string>& holdout = {}, bool fit_offsets = false,
                     const std::vector<std::string>& simulated_organs = {});

  const SceneConfig& scene() const { return scene_; }
  const ObservationSet& observations() const { return obs_; }
  const std::vector<ParameterSpec>& parameters() const { return params_; }
  const std::vector<LandmarkBinding>& landmarks() const { return bindings_; }
  /// [s] the simulated time of observation j of landmark k.
  double observationTime(std::size_t k, std::size_t j) const;
  /// The scene's values of the parameters.
  std::vector<double> startValues() const;
  /// The scene with `values` set and the landmarks added as tracked points ("landmark:<name>").
  SceneConfig sceneWith(const std::vector<double>& values) const;
  /// One model evaluation (of the simulated organs only, when the problem names them).
  /// @throw NumericalError when a step is refused for good.
  LandmarkTrajectories simulate(const std::vector<double>& values) const;
  /// The organs the evaluations simulate (empty: all).
  const std::vector<std::string>& simulatedOrgans() const { return simulated_; }
  /// The residual per landmark. Without fit_offsets: |x_k(t) - y_k(t)| over the observations
  /// after time 0 (x_k(0) = y_k(0) by the binding). With fit_offsets, over every observation
  /// including time 0: |x_k(t) + b_k - y_k(t)| with b_k = mean_t (y_k(t) - x_k(t)), the least-
  /// squares offset of landmark k: noise on the binding observation shifts the whole modelled
  /// trajectory, and the offset takes it out to first order (it is exact for a binding error
  /// that moves rigidly with the tissue; the strain times the error is left).
  ResidualSummary residuals(const LandmarkTrajectories& model) const;
  /// The residual components (x, y, z) [mm] of the fitted landmarks, as residuals() defines them.
  std::vector<double> residualVector(const LandmarkTrajectories& model) const;
  bool fitOffsets() const { return fit_offsets_; }

 private:
  SceneConfig scene_;
  ObservationSet obs_;
  std::vector<ParameterSpec> params_;
  std::vector<LandmarkBinding> bindings_;
  bool fit_offsets_ = false;
  std::vector<std::string> simulated_;
  std::vector<std::shared_ptr<const OrganReconstruction>> fills_;  ///< per organ, built once
  LandmarkTrajectories run(const std::vector<double>& values, bool all_organs) const;
  /// Residual vectors x + b - y [mm] of landmark k at each counted observation.
  std::vector<Vec3> landmarkResiduals(const LandmarkTrajectories& model, std::size_t k) const;
};

struct FittedParameter {
  ParameterSpec spec;
  double start = 0.0, value = 0.0;
  bool at_bound = false;  ///< within 1e-6 (scaled) of a bound
  /// RMS over the fitted residual components of d residual / d ln p [mm] (for a linearly scaled
  /// parameter, p d residual / d p): what a 1 % change moves the landmarks, x 100.
  double sensitivity_mm = 0.0;
  /// Linearised standard uncertainty (1 sigma) of the value from s^2 (J^T J)^-1, s^2 the residual
  /// variance; +inf when J^T J is singular (the data cannot tell the parameter apart).
  double std_error = 0.0;
};

struct CalibrationResult {
  std::vector<FittedParameter> params;
  std::vector<double> values;  ///< the fitted values (same order as the problem's parameters)
  ResidualSummary before, after;
  int evaluations = 0, iterations = 0;
  double seconds = 0.0;     ///< wall time of the fit
  std::string stop_reason;  ///< "cost decrease below ftol", "step below xtol", ...
};

/// Progress after each iteration: iteration, evaluations so far, fitted RMS [mm], values.
using CalibrationProgress = std::function<void(int, int, double, const std::vector<double>&)>;

/// Fit the problem's parameters from the scene's values.
/// @throw InvalidArgument (options, no parameter, a fitted landmark bound to an organ linked by
///        Lennard-Jones forces: its particles rearrange, so the point does not move smoothly with
///        the parameters; such landmarks can be held out), NumericalError when the start point
///        cannot be simulated.
CalibrationResult calibrate(const CalibrationProblem& problem, const CalibrationOptions& options,
                            const CalibrationProgress& progress = {});

/// Synthetic observations of a scene (for the identifiability check and the worked example):
/// `count` landmarks drawn uniformly inside the organs (at least `margin` [m] inside an organ's
/// rest boundary), observed at time 0 and at `times` [s], plus Gaussian noise of `noise` [m] per
/// axis on every observation (also time 0), fixed `seed`. Landmarks are named L1, L2, ...
/// `organs` (optional): draw them only inside these organs (innermost), equally many per organ,
/// landmark k inside organs[k % size].
/// @throw InvalidArgument (count < 1, a time outside (0, duration], noise < 0, an unknown organ
///        or one without a boundary).
ObservationSet synthesizeObservations(const SceneConfig& scene, int count,
                                      const std::vector<double>& times, double noise,
                                      std::uint64_t seed, double margin = 0.0,
                                      const std::vector<std::string>& organs = {});

}  // namespace core
}  // namespace particle_organ_model
