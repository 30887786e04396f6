// The paper's scenarios, shipped as config/scenarios/*.yaml, each run (shortened where said) and
// checked against its expected outcome.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/config/scene.hpp"

using namespace particle_organ_model::core;

namespace {

SceneConfig scenario(const std::string& name) {
  return loadScene(std::string(POM_SOURCE_DIR) + "/config/scenarios/" + name + ".yaml");
}

}  // namespace

// press.yaml: a plate presses the LJ ball by a quarter of its diameter; the volume of the
// deformed surface stays within 3 % at every output step.
TEST(Scenarios, PressKeepsVolume) {
  SceneConfig s = scenario("press");
  World w(s);
  double lo = 1.0, hi = 1.0, disp = 0.0;
  const double end = 0.35;  // the plate stops at 0.3 s
  while (w.time() < end - 1e-9) {
    const StepReport r = w.advance(0.01);
    ASSERT_TRUE(r.ok) << r.message;
    const OrganMetrics m = w.metrics()[0];
    lo = std::min(lo, m.volume_ratio);
    hi = std::max(hi, m.volume_ratio);
    disp = std::max(disp, m.max_displacement);
  }
  EXPECT_GT(disp, 0.01) << "the plate must really deform the ball";
  EXPECT_GT(lo, 0.97);
  EXPECT_LT(hi, 1.03);
  EXPECT_EQ(w.metrics()[0].components, 1);
}

// fall_break.yaml: weak cohesion, the block breaks on the wedge into several parts.
TEST(Scenarios, FallBreakWeakBreaks) {
  World w(scenario("fall_break"));
  const StepReport r = w.advance(w.scene().duration);
  ASSERT_TRUE(r.ok) << r.message;
  const OrganMetrics m = w.metrics()[0];
  EXPECT_GE(m.components, 3);
  // The implicit surface (for organs whose topology changes) follows the fragments.
  const auto s = w.implicitSurfaces();
  ASSERT_EQ(s.size(), 1u);
  EXPECT_FALSE(s[0].mesh.triangles.empty());
}

// fall_break_strong.yaml: the same fall with 20 times the cohesion: one piece.
TEST(Scenarios, FallBreakStrongStaysWhole) {
  World w(scenario("fall_break_strong"));
  const StepReport r = w.advance(w.scene().duration);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(w.metrics()[0].components, 1);
  EXPECT_LT(w.metrics()[0].centroid.z(), 0.06) << "it did fall";
}

// fill.yaml: N particles added in the middle grow the volume by about N times the volume per
// particle of the packing (rest volume / particle count); removing them shrinks it again.
TEST(Scenarios, FillGrowsVolume) {
  SceneConfig s = scenario("fill");
  ASSERT_EQ(s.events.size(), 2u);
  World w(s);
  const OrganMetrics m0 = w.metrics()[0];
  const int added = s.events[0].count;
  const double expected = added * m0.rest_volume / static_cast<double>(m0.particles);
  ASSERT_TRUE(w.advance(0.3).ok);
  const OrganMetrics m1 = w.metrics()[0];
  EXPECT_EQ(m1.particles, m0.particles + added);
  const double grown = m1.volume - m0.volume;
  EXPECT_NEAR(grown, expected, 0.3 * expected) << "grew " << grown << " m^3";
  EXPECT_EQ(m1.components, 1) << "the skin stays closed";
  ASSERT_TRUE(w.advance(0.2).ok);  // removal at 0.35 s
  const OrganMetrics m2 = w.metrics()[0];
  EXPECT_EQ(m2.particles, m0.particles);
  EXPECT_LT(m2.volume, m1.volume - 0.2 * grown) << "emptying shrinks it";
}

// anisotropic.yaml: the soft zone (ks 8 times lower) compresses clearly more than the stiff one
// under its own weight.
TEST(Scenarios, AnisotropicZonesDeformDifferently) {
  World w(scenario("anisotropic"));
  const OrganMetrics m0 = w.metrics()[0];
  ASSERT_TRUE(w.advance(w.scene().duration).ok);
  const OrganMetrics m = w.metrics()[0];
  auto height = [](const OrganMetrics& x, const std::string& zone) {
    return x.tracked_points.at(zone + "_top").z() - x.tracked_points.at(zone + "_bottom").z();
  };
  const double soft = height(m0, "soft") - height(m, "soft");
  const double stiff = height(m0, "stiff") - height(m, "stiff");
  EXPECT_GT(stiff, 0.0);
  EXPECT_GT(soft, 3.0 * stiff) << "soft " << soft << " m, stiff " << stiff << " m";
}

// breathing.yaml (period shortened from 4 s to 1 s, dt doubled, quasi-static either way): after
// the first cycle the tracked tumour repeats its trajectory cycle to cycle within 0.2 mm, and it
// moves less than the diaphragm.
TEST(Scenarios, BreathingIsPeriodicAndAttenuated) {
  SceneConfig s = scenario("breathing");
  ASSERT_EQ(s.respiration.model, RespirationConfig::Model::kLujan);
  const double travel = s.obstacles[0].motion.travel;
  s.respiration.period = 1.0;
  s.integrator.dt *= 2.0;
  World w(s);
  const int samples = 20;
  std::vector<std::vector<double>> z(3);
  for (int cycle = 0; cycle < 3; ++cycle)
    for (int k = 0; k < samples; ++k) {
      ASSERT_TRUE(w.advance(s.respiration.period / samples).ok);
      z[cycle].push_back(w.metrics()[0].tracked_points.at("tumour").z());
    }
  double diff = 0.0;
  for (int k = 0; k < samples; ++k) diff = std::max(diff, std::abs(z[2][k] - z[1][k]));
  EXPECT_LT(diff, 2e-4) << "cycle-to-cycle difference of the tumour [m]";
  const auto [lo, hi] = std::minmax_element(z[2].begin(), z[2].end());
  const double amplitude = *hi - *lo;
  EXPECT_GT(amplitude, 0.2 * travel) << "the tumour moves";
  EXPECT_LT(amplitude, 0.95 * travel) << "less than the diaphragm";
}
