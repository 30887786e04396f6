// Parameters addressed by scene paths (core/calib/parameters.hpp): the spec, the refusals naming
// the path, and the calibrated YAML reading back the values.
#include "particle_organ_model/core/calib/parameters.hpp"

#include <gtest/gtest.h>

#include <string>

#include "particle_organ_model/core/config/scene.hpp"

namespace pom = particle_organ_model::core;

namespace {

const char* kScene = R"(
name: p
respiration: {model: lujan, period: 4.0, amplitude: 1.0, n: 2, phi: 0.0}
organs:
  - name: liver
    shape: "sphere:r=0.03"
    layers: [{name: skin, radius: 0.005}]
    links: {mode: springs, drag: 0.01, springs: {ks: 20.0}}
    zones:
      - {name: upper, shape: "box:x=0.1,y=0.1,z=0.05,center=0;0;0.025", ks: 60.0}
  - name: lung
    shape: "sphere:r=0.03"
    pose: {position: [0.1, 0, 0]}
    layers: [{name: skin, radius: 0.005}]
obstacles:
  - {name: diaphragm, type: plane, motion: {type: respiration, travel: 0.015}}
  - {name: wall, type: plane}
calibration:
  params:
    organs.liver.stiffness: [5, 50]
    obstacles.diaphragm.travel: [0.005, 0.03]
)";

std::string error(const std::string& path) {
  pom::SceneConfig s = pom::parseScene(kScene);
  try {
    pom::parameterValue(s, path);
  } catch (const pom::InvalidArgument& e) {
    return e.what();
  }
  return "(no error)";
}

std::string specError(const std::string& spec) {
  try {
    pom::parseParameterSpecs(spec);
  } catch (const pom::InvalidArgument& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(Parameters, SpecsAndBlock) {
  const auto p = pom::parseParameterSpecs(
      "organs.liver.stiffness=[5,50], obstacles.diaphragm.travel=[0.005, "
      "0.03];respiration.phi=[-1,1]");
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p[0].path, "organs.liver.stiffness");
  EXPECT_DOUBLE_EQ(p[1].upper, 0.03);
  EXPECT_DOUBLE_EQ(p[2].lower, -1.0);
  const auto b = pom::calibrationBlockParameters(kScene, "scene.yaml");
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b[1].path, "obstacles.diaphragm.travel");
  EXPECT_DOUBLE_EQ(b[0].upper, 50.0);
  EXPECT_EQ(
      specError("organs.liver.stiffness=[50,5]"),
      "--params 'organs.liver.stiffness': bounds inverted [50, 5] (lower must be below upper)");
  EXPECT_EQ(specError("organs.liver.stiffness"),
            "--params 'organs.liver.stiffness': expected path=[lower,upper]");
  EXPECT_EQ(specError("a=[1,2],a=[1,3]"), "--params: 'a' is given twice");
  try {
    pom::calibrationBlockParameters("calibration: {params: {organs.liver.stiffness: [9, 1]}}",
                                    "s.yaml");
    FAIL();
  } catch (const pom::ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "s.yaml: calibration.params.organs.liver.stiffness: bounds inverted [9, 1] "
                 "(lower must be below upper)");
  }
}

TEST(Parameters, UnknownNamesAreRefusedNamingThem) {
  EXPECT_EQ(error("organs.lvier.stiffness"),
            "parameter 'organs.lvier.stiffness': no organ 'lvier' (organs: liver, lung)");
  EXPECT_EQ(error("organs.liver.stifness"),
            "parameter 'organs.liver.stifness': unknown organ parameter 'stifness' (stiffness, kd, "
            "drag, lj_e, bulk_modulus)");
  EXPECT_EQ(error("organs.liver.zones.lower.stiffness"),
            "parameter 'organs.liver.zones.lower.stiffness': organ 'liver' has no zone 'lower' "
            "(zones: upper)");
  EXPECT_EQ(error("organs.lung.stiffness"),
            "parameter 'organs.lung.stiffness': organ 'lung' is not spring-linked (links.mode: lj; "
            "fit lj_e instead)");
  EXPECT_EQ(error("obstacles.wall.travel"),
            "parameter 'obstacles.wall.travel': obstacle 'wall' has no respiration driver "
            "(motion.type: respiration)");
  {
    // A per-axis expansion is not a calibration parameter (only the uniform number is).
    pom::SceneConfig s = pom::parseScene(kScene);
    s.obstacles[0].motion.expansion_axes = pom::Vec3(0.0, 0.0, -0.1);
    try {
      pom::parameterValue(s, "obstacles.diaphragm.expansion");
      ADD_FAILURE() << "a per-axis expansion was taken as a parameter";
    } catch (const pom::InvalidArgument& e) {
      EXPECT_STREQ(e.what(),
                   "parameter 'obstacles.diaphragm.expansion': obstacle 'diaphragm' has a "
                   "per-axis expansion [ex, ey, ez]; only the uniform (scalar) expansion is a "
                   "calibration parameter");
    }
  }
  EXPECT_EQ(error("respiration.phase"),
            "parameter 'respiration.phase': the scene's respiration model has no 'phase' (period: "
            "lujan or sinusoid, phi: lujan, phase: sinusoid)");
  EXPECT_EQ(error("gravity"),
            "parameter 'gravity': unknown parameter (organs.<organ>.<field>, "
            "organs.<organ>.zones.<zone>.<field>, obstacles.<obstacle>.<field>, "
            "respiration.<field>, contact.e)");
  pom::SceneConfig s = pom::parseScene(kScene);
  std::vector<pom::ParameterSpec> p = pom::parseParameterSpecs("organs.liver.stiffness=[30,50]");
  try {
    pom::resolveParameters(s, &p);
    FAIL();
  } catch (const pom::InvalidArgument& e) {
    EXPECT_STREQ(e.what(),
                 "parameter 'organs.liver.stiffness': the scene's value 20 is outside its bounds "
                 "[30, 50]");
  }
}

TEST(Parameters, SetGetAndWrittenYamlReadsBack) {
  pom::SceneConfig s = pom::parseScene(kScene);
  std::vector<pom::ParameterSpec> p = pom::parseParameterSpecs(
      "organs.liver.stiffness=[5,50];organs.liver.zones.upper.stiffness=[5,500];"
      "obstacles.diaphragm.travel=[0.005,0.03];respiration.phi=[-1,1];organs.lung.bulk_modulus=[0,"
      "1e6]");
  pom::resolveParameters(s, &p);
  EXPECT_TRUE(p[0].log_scale);
  EXPECT_FALSE(p[2].log_scale);  // travel: linear
  EXPECT_FALSE(p[4].log_scale);  // lower bound 0: linear
  EXPECT_DOUBLE_EQ(pom::parameterValue(s, "organs.liver.zones.upper.stiffness"), 60.0);
  pom::setParameterValue(&s, "organs.liver.stiffness", 12.5);
  EXPECT_DOUBLE_EQ(*s.organs[0].links.ks, 12.5);
  const std::vector<double> v = {12.345678901, 77.5, 0.0123, 0.25, 5e5};
  const std::string yaml = pom::writeParameters(kScene, pom::parseScene(kScene), p, v);
  const pom::SceneConfig back = pom::parseScene(yaml);
  for (std::size_t i = 0; i < p.size(); ++i)
    EXPECT_NEAR(pom::parameterValue(back, p[i].path), v[i], 1e-9 * std::abs(v[i])) << p[i].path;
  // Everything else unchanged.
  EXPECT_DOUBLE_EQ(back.organs[0].links.drag, 0.01);
  EXPECT_EQ(back.obstacles.size(), 2u);
  EXPECT_EQ(pom::calibrationBlockParameters(yaml).size(), 2u);
}
