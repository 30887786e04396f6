#include "particle_organ_model/core/recon/layers.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace particle_organ_model {
namespace core {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string messageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Layers, DefaultsFollowThePrecision) {
  const double p = 0.003;
  const auto layers = defaultLayers(p, 0.07);
  ASSERT_EQ(layers.size(), 3u);
  EXPECT_EQ(layers[0].name, "nucleus");
  EXPECT_EQ(layers[2].name, "skin");
  EXPECT_DOUBLE_EQ(layers[2].radius, p);
  EXPECT_DOUBLE_EQ(layers[1].radius, 2 * p);
  EXPECT_DOUBLE_EQ(layers[0].radius, 4 * p);
  // Bands: skin [R_s, 4p), derm [4p, 6p + R_n), nucleus [6p + R_n, inf).
  EXPECT_DOUBLE_EQ(layers[2].band_min, p);
  EXPECT_DOUBLE_EQ(layers[2].band_max, 4 * p);
  EXPECT_DOUBLE_EQ(layers[1].band_min, 4 * p);
  EXPECT_DOUBLE_EQ(layers[1].band_max, 10 * p);
  EXPECT_DOUBLE_EQ(layers[0].band_min, 10 * p);
  EXPECT_EQ(layers[0].band_max, kInf);
  EXPECT_NO_THROW(validateLayers(layers));
  // Mass from density, e from E r0^3 / (m n) so that k = E r0.
  const Layer& s = layers[2];
  EXPECT_NEAR(s.particleMass(), 1060.0 * 4.0 / 3.0 * M_PI * p * p * p, 1e-15);
  EXPECT_NEAR(s.stiffness(), 5.0e3 * 2.0 * p, 1e-9);
}

TEST(Layers, NucleusShrinksWhenTheOrganIsThin) {
  const double p = 0.003;
  // Room for 4p needs max_depth >= 6p + 2*4p = 14p; at 12p the nucleus radius is 3p.
  const auto layers = defaultLayers(p, 12 * p);
  EXPECT_NEAR(layers[0].radius, 3 * p, 1e-12);
  EXPECT_NEAR(layers[0].band_min + layers[0].radius, 12 * p, 1e-12);
  // Never below the derm radius.
  EXPECT_NEAR(defaultLayers(p, 5 * p)[0].radius, 2 * p, 1e-12);
  EXPECT_THROW(defaultLayers(0.0, 1.0), InvalidArgument);
  EXPECT_THROW(defaultLayers(std::nan(""), 1.0), InvalidArgument);
}

TEST(Layers, ValidateNamesTheBadKey) {
  auto layers = defaultLayers(0.003, 0.07);
  auto bad = layers;
  bad[1].lj_m = 6.0;
  EXPECT_NE(messageOf([&] { validateLayers(bad); }).find("layers[1].lj.m"), std::string::npos);
  bad = layers;
  bad[2].radius = -1.0;
  EXPECT_NE(messageOf([&] { validateLayers(bad); }).find("layers[2].radius"), std::string::npos);
  bad = layers;
  bad[2].band_min = 0.5 * bad[2].radius;
  EXPECT_NE(messageOf([&] { validateLayers(bad); }).find("layers[2].band_min"), std::string::npos);
  bad = layers;
  bad[2].band_max = layers[1].band_min * 1.5;  // overlaps the derm band
  EXPECT_NE(messageOf([&] { validateLayers(bad); }).find("layers[2].band_max"), std::string::npos);
  bad = layers;
  bad[0].mass = -1.0;
  EXPECT_NE(messageOf([&] { validateLayers(bad); }).find("layers[0].mass"), std::string::npos);
  bad = layers;
  bad[1].name = "skin";
  EXPECT_NE(messageOf([&] { validateLayers(bad); }).find("duplicate"), std::string::npos);
  EXPECT_THROW(validateLayers({}), ConfigError);
}

TEST(Layers, PairParamsMixTheLayers) {
  const auto layers = defaultLayers(0.003, 0.07);
  const LjPairParams same = layerPairParams(layers[2], layers[2]);
  EXPECT_DOUBLE_EQ(same.epsilon, layers[2].lj_e);
  EXPECT_EQ(same.m, 12.0);
  const LjPairParams mixed = layerPairParams(layers[0], layers[2]);
  EXPECT_NEAR(mixed.epsilon, std::sqrt(layers[0].lj_e * layers[2].lj_e), 1e-18);
  EXPECT_NO_THROW(mixed.validate());
}

TEST(Layers, YamlParsesStrictly) {
  const std::string text = R"(
layers:
  - name: core
    radius: 0.01
    mass: 0.005
    band_min: 0.02
    lj: {m: 10, n: 5, e: 1.0e-4}
  - name: shell
    radius: 0.002
    density: 1000
    band_min: 0.002
)";
  const auto layers = parseLayersYaml(text, "test.yaml");
  ASSERT_EQ(layers.size(), 2u);
  EXPECT_EQ(layers[0].name, "core");
  EXPECT_DOUBLE_EQ(layers[0].particleMass(), 0.005);
  EXPECT_DOUBLE_EQ(layers[0].lj_m, 10.0);
  EXPECT_EQ(layers[0].band_max, kInf);
  EXPECT_DOUBLE_EQ(layers[1].band_max, 0.02);  // the inner layer's band_min
  EXPECT_GT(layers[1].lj_e, 0.0);              // derived
  auto msg = messageOf([&] {
    parseLayersYaml("layers:\n  - {name: a, radius: 0.01, band_min: 0.01, colour: red}\n",
                    "f.yaml");
  });
  EXPECT_NE(msg.find("f.yaml: layers[0]: unknown key 'colour'"), std::string::npos) << msg;
  msg = messageOf([&] { parseLayersYaml("layers:\n  - {name: a, band_min: 0.01}\n", "f.yaml"); });
  EXPECT_NE(msg.find("layers[0]: missing required key 'radius'"), std::string::npos) << msg;
  msg = messageOf(
      [&] { parseLayersYaml("layers:\n  - {name: a, radius: .nan, band_min: 0.01}\n", "f.yaml"); });
  EXPECT_NE(msg.find("radius"), std::string::npos) << msg;
  msg = messageOf([&] { parseLayersYaml("nucleus: {}\n", "f.yaml"); });
  EXPECT_NE(msg.find("unknown key 'nucleus'"), std::string::npos) << msg;
  EXPECT_THROW(parseLayersYaml("layers: [ {", "f.yaml"), ParseError);
  EXPECT_THROW(loadLayersYaml("/nonexistent.yaml"), Error);
}

}  // namespace
}  // namespace core
}  // namespace particle_organ_model
