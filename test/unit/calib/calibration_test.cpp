// Calibration (core/calib/calibration.hpp): identifiability on synthetic observations of the model
// itself, the refusals of observations the model cannot reach, and the calibrated scene
// reproducing the reported residual.
#include "particle_organ_model/core/calib/calibration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/config/scene.hpp"

namespace pom = particle_organ_model::core;

namespace {

std::string sceneText() {
  std::ifstream f(std::string(POM_SOURCE_DIR) + "/config/scenarios/calibration.yaml");
  return std::string(std::istreambuf_iterator<char>(f), {});
}

pom::SceneConfig scene() {
  return pom::parseScene(sceneText(), "calibration.yaml",
                         std::string(POM_SOURCE_DIR) + "/config/scenarios");
}

std::string problemError(const std::string& csv) {
  try {
    pom::CalibrationProblem p(scene(), pom::parseObservations(csv, "obs.csv"),
                              pom::calibrationBlockParameters(sceneText()));
  } catch (const pom::Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(Calibration, UnreachableObservationsAreRefused) {
  const std::string head = "# units: mm\nname,time,x,y,z\n";
  EXPECT_EQ(problemError(head + "in,0,0,0,15\nin,1,0,0,16\nout,0,0,0,80\nout,1,0,0,81\n"),
            "obs.csv:5: landmark 'out' at (0, 0, 80) mm is inside no organ");
  EXPECT_EQ(problemError(head + "in,0,0,0,15\nin,2.5,0,0,16\n"),
            "obs.csv:4: time 2.5 s is outside the run [0, 2] s");
  EXPECT_EQ(problemError("# units: mm\nname,phase,x,y,z\nin,0,0,0,15\nin,0.5,0,0,16\n"),
            "(no error)");  // phase 0.5 of a 2 s period is 1 s, inside the run
  try {
    pom::CalibrationProblem p(scene(), pom::parseObservations(head + "in,0,0,0,15\nin,1,0,0,16\n"),
                              pom::calibrationBlockParameters(sceneText()), {"nope"});
    FAIL();
  } catch (const pom::InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "calibration: held-out landmark 'nope' is not in <string>");
  }
  // The landmark binds to the only organ; its model position at time 0 is its observation.
  const pom::CalibrationProblem p(scene(),
                                  pom::parseObservations(head + "in,0,1,2,15\nin,1,0,0,16\n"), {});
  EXPECT_EQ(p.landmarks()[0].organ, "liver");
  const pom::LandmarkTrajectories x = p.simulate({});
  EXPECT_LT((x[0][0] - pom::Vec3(0.001, 0.002, 0.015)).norm(), 1e-12);
  EXPECT_THROW(pom::calibrate(p, pom::CalibrationOptions{}), pom::InvalidArgument);  // no parameter
}

// The identifiability check: a spring organ under a respiration-driven diaphragm, two
// stiffness zones and the driver travel, observations of the model with known parameters plus
// 0.5 mm Gaussian noise per axis (fixed seed, also on the binding observation at time 0), started
// 2x off: each parameter within 5 %, the residual RMS within 20 % of the residual of the true
// parameters (the noise level as this residual measures it), the held-out landmarks' residual
// within 1.5x of the fitted ones'; then the calibrated scene, written as YAML and read back,
// reproduces the reported residual.
TEST(Calibration, RecoversKnownParametersFromNoisyObservations) {
  const pom::SceneConfig truth = scene();
  std::vector<double> times;
  for (int i = 1; i <= 20; ++i) times.push_back(0.1 * i);
  const pom::ObservationSet obs = pom::synthesizeObservations(truth, 80, times, 0.5e-3, 7, 2e-3);
  const std::vector<pom::ParameterSpec> params = pom::calibrationBlockParameters(sceneText());
  ASSERT_EQ(params.size(), 3u);
  std::vector<std::string> held;
  for (int k = 0; k < 16; ++k) held.push_back(obs.landmarks[5 * k + 2].name);
  const pom::CalibrationProblem at_truth(truth, obs, params, held, true);
  const std::vector<double> true_values = at_truth.startValues();  // 8 N/m, 4 N/m, 15 mm
  const double truth_rms = at_truth.residuals(at_truth.simulate(true_values)).fitted.rms_mm;
  // sqrt(3 (1 - 1/21)) x 0.5 mm = 0.845 mm expected for the fitted offsets
  EXPECT_NEAR(truth_rms, 0.845, 0.1);

  pom::SceneConfig start = truth;
  pom::setParameterValue(&start, params[0].path, 2.0 * true_values[0]);
  pom::setParameterValue(&start, params[1].path, 0.5 * true_values[1]);
  pom::setParameterValue(&start, params[2].path, 0.5 * true_values[2]);
  const pom::CalibrationProblem problem(start, obs, params, held, true);
  pom::CalibrationOptions options;
  options.threads = 2;
  const pom::CalibrationResult r = pom::calibrate(problem, options);
  std::cout << "fit: " << r.evaluations << " evaluations, " << r.iterations << " iterations, "
            << r.seconds << " s (" << r.stop_reason << "); RMS " << r.before.fitted.rms_mm << " -> "
            << r.after.fitted.rms_mm << " mm (truth " << truth_rms << "), held out "
            << r.after.held_out.rms_mm << " mm\n";
  for (std::size_t i = 0; i < params.size(); ++i) {
    std::cout << "  " << params[i].path << ": " << r.values[i] << " (true " << true_values[i]
              << ", +- " << r.params[i].std_error << ", sensitivity " << r.params[i].sensitivity_mm
              << " mm)\n";
    EXPECT_NEAR(r.values[i], true_values[i], 0.05 * true_values[i]) << params[i].path;
  }
  EXPECT_NEAR(r.after.fitted.rms_mm, truth_rms, 0.2 * truth_rms);
  EXPECT_GT(r.before.fitted.rms_mm, 2.0 * truth_rms);  // the start was far
  EXPECT_LT(r.after.held_out.rms_mm, 1.5 * r.after.fitted.rms_mm);
  EXPECT_EQ(r.after.held_out.count, 16 * 21);

  // The calibrated scene reproduces the reported residual.
  const std::string yaml = pom::writeParameters(sceneText(), start, params, r.values);
  const pom::SceneConfig calibrated =
      pom::parseScene(yaml, "calibrated.yaml", std::string(POM_SOURCE_DIR) + "/config/scenarios");
  const pom::CalibrationProblem again(calibrated, obs, params, held, true);
  const pom::ResidualSummary s = again.residuals(again.simulate(again.startValues()));
  EXPECT_NEAR(s.fitted.rms_mm, r.after.fitted.rms_mm, 1e-9);
  EXPECT_NEAR(s.held_out.rms_mm, r.after.held_out.rms_mm, 1e-9);
  EXPECT_NEAR(s.fitted.max_mm, r.after.fitted.max_mm, 1e-9);
}

// An evaluation reuses the fills built once with the problem: the same trajectories as a World
// built from scratch with the same parameters.
TEST(Calibration, EvaluationMatchesAWorldBuiltFromScratch) {
  const std::string csv =
      "# units: "
      "mm\nname,time,x,y,z\nA,0,0,0,15\nA,0.5,0,0,15\nA,1,0,0,15\nB,0,20,10,30\nB,1,0,0,0\n";
  const pom::CalibrationProblem p(scene(), pom::parseObservations(csv),
                                  pom::calibrationBlockParameters(sceneText()));
  const std::vector<double> v = {11.0, 3.0, 0.012};
  const pom::LandmarkTrajectories x = p.simulate(v);
  pom::World w(p.sceneWith(v));
  w.advance(0.5);
  const pom::Vec3 a05 = w.organMetrics("liver").tracked_points.at("landmark:A");
  w.advance(0.5);
  const auto m = w.organMetrics("liver");
  EXPECT_LT((x[0][1] - a05).norm(), 1e-12);
  EXPECT_LT((x[0][2] - m.tracked_points.at("landmark:A")).norm(), 1e-12);
  EXPECT_LT((x[1][1] - m.tracked_points.at("landmark:B")).norm(), 1e-12);
  EXPECT_GT((x[0][2] - x[0][0]).norm(), 1e-3);  // it moved
}
