// Calibration (core/calib/calibration.hpp): identifiability on synthetic observations of the model
// itself, the refusals of observations the model cannot reach, the calibrated scene reproducing
// the reported residual, landmarks in Lennard-Jones organs not fitted, and the same fit for 1 and
// 2 threads.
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

/// Two small balls side by side on a Lujan-driven plate under gravity: "soft" spring-linked,
/// "foam" linked by Lennard-Jones forces (the phantom's lungs' law, m = 4, n = 2, cut at r0).
/// `stacked`: the foam rests on the soft ball instead of beside it.
pom::SceneConfig twoBalls(bool stacked = false) {
  std::string text = R"(name: two_balls
duration: 1.0
gravity: [0, 0, -9.81]
integrator: {method: xpbd, dt: 0.0166666666666667, substeps: 10}
respiration: {model: lujan, period: 1.0, amplitude: 1.0, n: 2, phi: 0.0}
organs:
  - name: soft
    shape: "sphere:r=0.015,center=-0.025;0;0.0155"
    fill: lattice
    layers: [{name: skin, radius: 0.005, density: 1060}]
    links: {mode: springs, drag: 2.0e-2, springs: {ks: 8.0, kd: 0.0, range: 1.5}}
  - name: foam
    shape: "sphere:r=0.015,center=0.025;0;0.0155"
    fill: lattice
    layers: [{name: skin, radius: 0.005, density: 600}]
    links: {mode: lj, drag: 2.0e-2, lj: {m: 4, n: 2, e: 3.0e-4, cutoff: 1.0001}}
obstacles:
  - name: plate
    type: plane
    normal: [0, 0, 1]
    pose: {position: [0, 0, 0.0]}
    motion: {type: respiration, direction: [0, 0, -1], travel: 0.01}
)";
  if (stacked) text.replace(text.find("center=0.025;0;0.0155"), 21, "center=-0.025;0;0.0465");
  return pom::parseScene(text, "two_balls.yaml");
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

// The issue's identifiability check: a spring organ under a respiration-driven diaphragm, two
// stiffness zones and the driver travel, observations of the model with known parameters plus
// 0.5 mm Gaussian noise per axis (fixed seed, also on the binding observation at time 0), started
// 2x off: each parameter within 5 %, the residual RMS within 20 % of the residual of the true
// parameters (the noise level as this residual measures it), the held-out landmarks' residual
// within 1.5x of the fitted ones'; then the calibrated scene, written as YAML and read back,
// reproduces the reported residual. With and without the landmarks' offsets (docs/calibration.md,
// "With or without offsets": 320 landmarks make 5 % about 3 standard deviations of the least
// seen parameter in either mode; with 80 it was about one).
TEST(Calibration, RecoversKnownParametersFromNoisyObservations) {
  const pom::SceneConfig truth = scene();
  std::vector<double> times;
  for (int i = 1; i <= 20; ++i) times.push_back(0.1 * i);
  const pom::ObservationSet obs = pom::synthesizeObservations(truth, 320, times, 0.5e-3, 7, 2e-3);
  const std::vector<pom::ParameterSpec> params = pom::calibrationBlockParameters(sceneText());
  ASSERT_EQ(params.size(), 3u);
  std::vector<std::string> held;
  for (int k = 0; k < 64; ++k) held.push_back(obs.landmarks[5 * k + 2].name);
  for (const bool offsets : {true, false}) {
    SCOPED_TRACE(offsets ? "with offsets" : "without offsets");
    const pom::CalibrationProblem at_truth(truth, obs, params, held, offsets);
    const std::vector<double> true_values = at_truth.startValues();  // 8 N/m, 4 N/m, 15 mm
    const double truth_rms = at_truth.residuals(at_truth.simulate(true_values)).fitted.rms_mm;
    // Expected: sqrt(3 (1 - 1/21)) x 0.5 mm = 0.845 mm with the fitted offsets; without them the
    // binding noise adds to every later observation: sqrt(2) x sqrt(3) x 0.5 mm = 1.22 mm.
    EXPECT_NEAR(truth_rms, offsets ? 0.845 : 1.22, 0.1);

    pom::SceneConfig start = truth;
    pom::setParameterValue(&start, params[0].path, 2.0 * true_values[0]);
    pom::setParameterValue(&start, params[1].path, 0.5 * true_values[1]);
    pom::setParameterValue(&start, params[2].path, 0.5 * true_values[2]);
    const pom::CalibrationProblem problem(start, obs, params, held, offsets);
    pom::CalibrationOptions options;
    options.threads = 2;
    const pom::CalibrationResult r = pom::calibrate(problem, options);
    std::cout << (offsets ? "with" : "without") << " offsets: " << r.evaluations << " evaluations, "
              << r.iterations << " iterations, " << r.seconds << " s (" << r.stop_reason
              << "); RMS " << r.before.fitted.rms_mm << " -> " << r.after.fitted.rms_mm
              << " mm (truth " << truth_rms << "), held out " << r.after.held_out.rms_mm << " mm\n";
    for (std::size_t i = 0; i < params.size(); ++i) {
      std::cout << "  " << params[i].path << ": " << r.values[i] << " (true " << true_values[i]
                << ", +- " << r.params[i].std_error << ", sensitivity "
                << r.params[i].sensitivity_mm << " mm)\n";
      EXPECT_NEAR(r.values[i], true_values[i], 0.05 * true_values[i]) << params[i].path;
    }
    EXPECT_NEAR(r.after.fitted.rms_mm, truth_rms, 0.2 * truth_rms);
    EXPECT_GT(r.before.fitted.rms_mm, 2.0 * truth_rms);  // the start was far
    EXPECT_LT(r.after.held_out.rms_mm, 1.5 * r.after.fitted.rms_mm);
    EXPECT_EQ(r.after.held_out.count, 64 * (offsets ? 21 : 20));

    // The calibrated scene reproduces the reported residual.
    const std::string yaml = pom::writeParameters(sceneText(), start, params, r.values);
    const pom::SceneConfig calibrated =
        pom::parseScene(yaml, "calibrated.yaml", std::string(POM_SOURCE_DIR) + "/config/scenarios");
    const pom::CalibrationProblem again(calibrated, obs, params, held, offsets);
    const pom::ResidualSummary s = again.residuals(again.simulate(again.startValues()));
    EXPECT_NEAR(s.fitted.rms_mm, r.after.fitted.rms_mm, 1e-9);
    EXPECT_NEAR(s.held_out.rms_mm, r.after.held_out.rms_mm, 1e-9);
    EXPECT_NEAR(s.fitted.max_mm, r.after.fitted.max_mm, 1e-9);
  }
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

// Landmarks drawn per organ; a landmark in a Lennard-Jones organ is refused by the fit (its
// particles rearrange: the phantom's stall, docs/calibration.md) unless it is held out, and then
// it is simulated and reported apart.
TEST(Calibration, LandmarksInLennardJonesOrgansAreNotFitted) {
  const pom::SceneConfig scene = twoBalls();
  const pom::ObservationSet obs =
      pom::synthesizeObservations(scene, 4, {0.5, 1.0}, 0.0, 1, 2e-3, {"soft", "foam"});
  ASSERT_EQ(obs.landmarks.size(), 4u);
  std::vector<pom::ParameterSpec> params =
      pom::parseParameterSpecs("obstacles.plate.travel=[0.002,0.04]");
  const pom::CalibrationProblem all(scene, obs, params);
  for (std::size_t k = 0; k < 4; ++k)
    EXPECT_EQ(all.landmarks()[k].organ, k % 2 == 0 ? "soft" : "foam") << k;
  pom::CalibrationOptions options;
  options.max_evaluations = 4;
  try {
    pom::calibrate(all, options);
    FAIL() << "fitted landmarks in an LJ organ";
  } catch (const pom::InvalidArgument& e) {
    EXPECT_STREQ(e.what(),
                 "calibration: landmarks in Lennard-Jones organs cannot be fitted: L2 (foam), L4 "
                 "(foam); the particles of such an organ rearrange, so a point bound to them does "
                 "not move smoothly with the parameters and the finite differences are noise "
                 "(docs/calibration.md); hold them out to report their error");
  }
  const pom::CalibrationProblem held(scene, obs, params, {"L2", "L4"});
  const pom::CalibrationResult r = pom::calibrate(held, options);
  EXPECT_EQ(r.after.held_out.count, 4);
  EXPECT_EQ(r.after.fitted.count, 4);
  try {
    pom::synthesizeObservations(scene, 2, {0.5}, 0.0, 1, 0.0, {"soft", "lung"});
    FAIL() << "unknown organ";
  } catch (const pom::InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "synthesize: no organ 'lung' (organs: soft, foam)");
  }
}

// The fit does not depend on the thread count: each evaluation is a World of its own on one
// thread, and the batches (the Jacobian's columns, CalibrationOptions::trials damping values) are
// the same for any count, so 1 and 2 threads give the same values, residual and evaluations
// bitwise. A short fit of the three parameters of the calibration scene from 2x off.
TEST(Calibration, SameResultOnOneAndTwoThreads) {
  pom::SceneConfig start = scene();
  const pom::ObservationSet obs =
      pom::synthesizeObservations(start, 12, {0.5, 1.0, 1.5, 2.0}, 0.5e-3, 5, 2e-3);
  const std::vector<pom::ParameterSpec> params = pom::calibrationBlockParameters(sceneText());
  pom::setParameterValue(&start, params[0].path, 16.0);
  pom::setParameterValue(&start, params[1].path, 2.0);
  pom::setParameterValue(&start, params[2].path, 0.0075);
  const pom::CalibrationProblem problem(start, obs, params, {"L3", "L9"}, true);
  pom::CalibrationOptions options;
  options.max_evaluations = 14;
  pom::CalibrationResult r[2];
  for (int t = 1; t <= 2; ++t) {
    options.threads = t;
    r[t - 1] = pom::calibrate(problem, options);
  }
  std::cout << r[0].evaluations << " evaluations, " << r[0].iterations << " iterations, RMS "
            << r[0].before.fitted.rms_mm << " -> " << r[0].after.fitted.rms_mm << " mm\n";
  EXPECT_LT(r[0].after.fitted.rms_mm, 0.5 * r[0].before.fitted.rms_mm);  // it did fit
  EXPECT_EQ(r[0].evaluations, r[1].evaluations);
  EXPECT_EQ(r[0].iterations, r[1].iterations);
  EXPECT_EQ(r[0].stop_reason, r[1].stop_reason);
  for (std::size_t i = 0; i < params.size(); ++i) {
    EXPECT_EQ(r[0].values[i], r[1].values[i]) << params[i].path;
    EXPECT_EQ(r[0].params[i].std_error, r[1].params[i].std_error) << params[i].path;
    EXPECT_EQ(r[0].params[i].sensitivity_mm, r[1].params[i].sensitivity_mm) << params[i].path;
  }
  EXPECT_EQ(r[0].after.fitted.rms_mm, r[1].after.fitted.rms_mm);
  EXPECT_EQ(r[0].after.held_out.rms_mm, r[1].after.held_out.rms_mm);
  EXPECT_EQ(r[0].after.fitted.max_mm, r[1].after.fitted.max_mm);
}

// Evaluations of only some organs: the same landmark trajectories as the whole scene when the
// left-out organ does not touch them (the balls side by side); refused, naming by how much, when
// it does (the foam resting on the soft ball), and for a landmark in a left-out organ.
TEST(Calibration, SimulatingOnlySomeOrgansIsChecked) {
  const std::string csv = "# units: mm\nname,time,x,y,z\nA,0,-25,0,15\nA,0.5,-25,0,10\n";
  const pom::ObservationSet obs = pom::parseObservations(csv, "obs.csv");
  const auto params = pom::parseParameterSpecs("obstacles.plate.travel=[0.002,0.04]");
  const pom::CalibrationProblem whole(twoBalls(), obs, params);
  const pom::CalibrationProblem part(twoBalls(), obs, params, {}, false, {"soft"});
  const std::vector<double> v = {0.02};  // not the start value
  const pom::LandmarkTrajectories a = whole.simulate(v), b = part.simulate(v);
  EXPECT_EQ(a[0][1], b[0][1]);
  EXPECT_GT((a[0][1] - a[0][0]).norm(), 1e-3);  // it moved
  try {
    pom::CalibrationProblem p(twoBalls(true), obs, params, {}, false, {"soft"});
    FAIL() << "the foam rests on the soft ball";
  } catch (const pom::InvalidArgument& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("calibration: leaving out foam changes the landmarks' trajectories at the "
                      "start values by up to ",
                      0),
              0u)
        << m;
    EXPECT_NE(m.find(" mm (they touch the simulated organs); simulate every organ"),
              std::string::npos)
        << m;
  }
  const std::string in_foam = csv + "B,0,25,0,15\nB,0.5,25,0,10\n";
  try {
    pom::CalibrationProblem p(twoBalls(), pom::parseObservations(in_foam), params, {"B"}, false,
                              {"soft"});
    FAIL() << "a landmark in a left-out organ";
  } catch (const pom::InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "calibration: landmark 'B' is in organ 'foam', which is not simulated");
  }
  try {
    pom::CalibrationProblem p(twoBalls(), obs, params, {}, false, {"soft", "lung"});
    FAIL() << "an unknown organ";
  } catch (const pom::InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "calibration: simulated organ 'lung' is not in the scene (soft, foam)");
  }
}
