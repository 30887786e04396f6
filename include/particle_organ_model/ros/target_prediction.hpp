/// @file target_prediction.hpp
/// ~targets_predicted: the node's TargetArray `horizon` seconds ahead. One core::TargetPredictor
/// (core/planning/prediction.hpp) per target name is fed every current TargetArray (sim_time,
/// respiration_amplitude, centroid) and answers the same targets at sim_time + horizon.
#pragma once

#include <map>
#include <string>

#include "particle_organ_model/TargetArray.h"
#include "particle_organ_model/core/planning/prediction.hpp"

namespace particle_organ_model_ros {

namespace core = ::particle_organ_model::core;

class TargetPrediction {
 public:
  /// @throw core::InvalidArgument when the options are invalid (PredictionOptions::validate()).
  explicit TargetPrediction(const core::PredictionOptions& options);

  /// Feeds `current` (the ~targets message) and returns it `horizon` seconds ahead:
  /// header.stamp and each stamp + horizon, sim_time + horizon, horizon = options.horizon;
  /// centroid predicted; velocity the predicted centroid's (central difference over 50 ms around
  /// the horizon, or the current velocity while the predictor is not ready); respiration amplitude
  /// predicted and phase advanced by horizon / period; the surface translated rigidly with the
  /// centroid (the deformation ahead is not predicted); volume kept. A target whose sim_time does
  /// not advance (a paused simulation) is answered from the samples so far.
  /// @throw core::InvalidArgument for NaN/Inf in a target.
  particle_organ_model::TargetArray predict(const particle_organ_model::TargetArray& current);

  /// Drops every target's history (after ~reset or a new model).
  void reset() { predictors_.clear(); }
  double horizon() const { return options_.horizon; }

 private:
  core::PredictionOptions options_;
  std::map<std::string, core::TargetPredictor> predictors_;
};

}  // namespace particle_organ_model_ros
