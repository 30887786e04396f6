// Motion envelope: a sphere carried rigidly along a keyframed path (the ITV is the swept volume,
// a closed form), the same on a World drifting at constant velocity (sampled on a copy), and
// the refused requests (checked before any step).
#include "particle_organ_model/core/planning/envelope.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "particle_organ_model/core/anim/motion.hpp"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/geometry/marching_cubes.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/planning/target.hpp"
#include "planning_scenes.hpp"

using namespace particle_organ_model::core;
using planning_test::ballScene;
using planning_test::kTumourTarget;

namespace {

/// Volume [m^3] and area [m^2] of a capsule: a sphere of radius r swept along a segment of
/// length l.
double capsuleVolume(double r, double l) { return 4.0 / 3.0 * kPi * r * r * r + kPi * r * r * l; }
double capsuleArea(double r, double l) { return 4.0 * kPi * r * r + 2.0 * kPi * r * l; }

/// A looped keyframe path: (0,0,0) at t = 0, (L,0,0) at t = T/2, back at t = T.
MotionConfig trianglePath(double length, double period) {
  MotionConfig m;
  m.type = MotionConfig::Type::kKeyframes;
  m.loop = true;
  KeyframeConfig k;
  m.keyframes.push_back(k);
  k.time = 0.5 * period;
  k.pose.translation() = Vec3(length, 0.0, 0.0);
  m.keyframes.push_back(k);
  k.time = period;
  k.pose.translation() = Vec3::Zero();
  m.keyframes.push_back(k);
  return m;
}

}  // namespace

TEST(Envelope, SphereOnAKeyframedPathGivesTheSweptVolume) {
  const double r = 0.01, length = 0.02, period = 2.0, interval = 0.02;
  const TriangleMesh sphere = makeIcosphere(r, 5);
  const MotionDriver driver(trianglePath(length, period), Isometry3::Identity());
  std::vector<EnvelopeSample> samples;
  for (int k = 0; k <= 100; ++k) {
    const double t = k * interval;
    const ObstaclePlacement p = driver.evaluate(t, 0.0);
    EnvelopeSample s;
    s.time = t;
    s.phase = std::fmod(t / period, 1.0);
    for (const Vec3& v : sphere.vertices) s.vertices.push_back(p.apply(v));
    TriangleMesh moved = sphere;
    moved.vertices = s.vertices;
    s.centroid = meshMoments(moved).centroid;
    samples.push_back(s);
  }
  EnvelopeOptions o;
  o.voxel = 0.001;
  const MotionEnvelope env = envelopeFromSamples(samples, sphere.triangles, o);
  EXPECT_EQ(env.samples, 101u);
  // The samples carry no volume here (0): the range is 0.
  EXPECT_EQ(env.volume_min, 0.0);
  EXPECT_EQ(env.volume_max, 0.0);
  EXPECT_NEAR(env.window, 2.0, 1e-12);
  // ITV = capsule of radius r and length L, within one voxel layer (area x voxel); it comes
  // within 0.02 of a layer (0.5 %), so a tenth of a layer is asserted.
  const double v = capsuleVolume(r, length);
  EXPECT_NEAR(env.itv_volume, v, 0.1 * capsuleArea(r, length) * o.voxel);
  EXPECT_NEAR(env.itv_voxels * std::pow(o.voxel, 3), v, capsuleArea(r, length) * o.voxel);
  // The ITV is closed: its volume from two reference points agrees.
  EXPECT_NEAR(polygonisedVolume(env.itv), env.itv_volume, 1e-15);
  // Excursion and mid-ventilation: the path's, within 0.1 mm.
  EXPECT_NEAR(env.excursion[0].min, 0.0, 1e-4);
  EXPECT_NEAR(env.excursion[0].max, length, 1e-4);
  EXPECT_NEAR(env.excursion[0].peak_to_peak, length, 1e-4);
  EXPECT_NEAR(env.excursion[1].peak_to_peak, 0.0, 1e-12);
  EXPECT_NEAR(env.excursion[2].peak_to_peak, 0.0, 1e-12);
  EXPECT_NEAR(env.mid_ventilation.x(), 0.5 * length, 1e-4);
  EXPECT_NEAR(env.mid_ventilation.y(), 0.0, 1e-4);
  // The path passes x = L/2 at t = T/4 (phase 0.25) and 3T/4 (phase 0.75).
  EXPECT_TRUE(std::abs(env.mid_ventilation_phase - 0.25) < 0.011 ||
              std::abs(env.mid_ventilation_phase - 0.75) < 0.011)
      << env.mid_ventilation_phase;
  // Phase bins in order: out in bins 0-4, back in 5-9; each near the path's mean over the bin
  // (its samples are the bin's start and interior, a bias of half a sample interval).
  for (int b = 0; b < 10; ++b) {
    const PhaseBin& pb = env.phase_bins[b];
    EXPECT_EQ(pb.phase_min, b / 10.0);
    EXPECT_EQ(pb.samples, b == 0 ? 11u : 10u) << b;
    const double tm = (b + 0.5) * 0.1 * period;
    const double x =
        tm < 0.5 * period ? length * tm / (0.5 * period) : length * (period - tm) / (0.5 * period);
    EXPECT_NEAR(pb.centroid.x(), x, 0.5e-3) << b;
    if (b > 0 && b < 5) {
      EXPECT_GT(pb.centroid.x(), env.phase_bins[b - 1].centroid.x()) << b;
    }
    if (b > 5) {
      EXPECT_LT(pb.centroid.x(), env.phase_bins[b - 1].centroid.x()) << b;
    }
  }
  // Histograms: a uniform speed gives a uniform density 1 / L on x (bins of L / 20).
  const PositionHistogram& hx = env.histograms[0];
  ASSERT_EQ(hx.density.size(), 20u);
  double sum = 0.0;
  for (double d : hx.density) sum += d * hx.width;
  EXPECT_NEAR(sum, 1.0, 1e-12);
  for (std::size_t b = 1; b + 1 < hx.density.size(); ++b)
    EXPECT_NEAR(hx.density[b], 1.0 / length, 0.25 / length) << b;
}

TEST(Envelope, DriftingWorldSampledOnACopy) {
  // The ball drifts at v: the tumour sweeps a capsule of length |v| window.
  const Vec3 v(0.05, 0.0, 0.0);
  const World live(parseScene(ballScene(kTumourTarget, "[0.05, 0, 0]"), "t.yaml"));
  World copy(live);
  TargetTrackerOptions to;
  to.resolution = 0.001;
  TargetTracker tr(copy, to);
  const double v0 = tr.state(copy, 0).volume;
  EnvelopeOptions o;
  o.window = 0.2;
  o.sample_interval = 0.01;
  o.voxel = 0.001;
  const MotionEnvelope env = computeMotionEnvelope(&copy, &tr, "GTV", o);
  EXPECT_EQ(live.time(), 0.0);  // the live World is untouched
  EXPECT_NEAR(copy.time(), 0.2, 1e-9);
  EXPECT_EQ(env.target, "GTV");
  EXPECT_EQ(env.samples, 21u);
  EXPECT_EQ(env.period, 0.0);
  const double r = 0.008, length = v.x() * env.window;
  // The tumour surface is the 1 mm polygonisation (volume v0): its sweep is close to a capsule of
  // that volume's radius.
  const double r_eff = std::cbrt(v0 / (4.0 / 3.0 * kPi));
  EXPECT_NEAR(env.itv_volume, capsuleVolume(r_eff, length), capsuleArea(r, length) * o.voxel);
  EXPECT_NEAR(env.excursion[0].peak_to_peak, length, 1e-4);
  EXPECT_NEAR(env.excursion[0].min, 0.0, 1e-4);
  EXPECT_NEAR(env.mid_ventilation.x(), 0.5 * length, 1e-4);
  EXPECT_NEAR(env.volume_min, v0, 1e-12 * v0);  // rigid: the volume of every sample is v0
  EXPECT_NEAR(env.volume_max, v0, 1e-12 * v0);
  // Without a periodic driver the phase is the fraction of the window: bins in time order.
  for (int b = 1; b < 10; ++b)
    EXPECT_GT(env.phase_bins[b].centroid.x(), env.phase_bins[b - 1].centroid.x()) << b;
  // A point target: no ITV, the same excursion.
  World copy2(live);
  TargetTracker tr2(copy2);
  const MotionEnvelope pts = computeMotionEnvelope(&copy2, &tr2, "marks", o);
  EXPECT_TRUE(pts.itv.triangles.empty());
  EXPECT_NEAR(pts.excursion[0].peak_to_peak, length, 1e-9);
}

TEST(Envelope, BadRequestsAreRefusedBeforeAnyStep) {
  World w(parseScene(ballScene(kTumourTarget), "t.yaml"));
  TargetTracker tr(w);
  auto error = [&](const std::string& target, const EnvelopeOptions& o) -> std::string {
    try {
      computeMotionEnvelope(&w, &tr, target, o);
    } catch (const Error& e) {
      return std::string(errorCodeName(e.code())) + ": " + e.what();
    }
    return "no error";
  };
  EnvelopeOptions o;
  o.window = 0.1;
  EXPECT_EQ(error("CTV", o), "NOT_FOUND: unknown target 'CTV' (targets: GTV, marks)");
  EnvelopeOptions bad = o;
  bad.voxel = 0.0;
  EXPECT_EQ(error("GTV", bad),
            "INVALID_ARGUMENT: EnvelopeOptions.voxel: must be >= 0.0001 m and finite (got 0 m)");
  bad = o;
  bad.voxel = -0.001;
  EXPECT_NE(error("GTV", bad).find("EnvelopeOptions.voxel"), std::string::npos);
  bad = o;
  bad.window = 0.0;  // cycles without a periodic driver
  EXPECT_NE(error("GTV", bad).find("INVALID_ARGUMENT: envelope: cycles need a periodic motion"),
            std::string::npos);
  bad = o;
  bad.window = 601.0;
  EXPECT_EQ(error("GTV", bad), "LIMIT_EXCEEDED: envelope: window 601 s is longer than 600 s");
  bad = o;
  bad.sample_interval = 1e-6;
  EXPECT_NE(error("GTV", bad).find("LIMIT_EXCEEDED: envelope: 100001 samples"), std::string::npos);
  bad = o;
  bad.voxel = 1e-4;
  bad.max_voxels = 100000;
  EXPECT_NE(error("GTV", bad).find("LIMIT_EXCEEDED: envelope: the ITV grid would have at least"),
            std::string::npos);
  bad = o;
  bad.cycles = 0;
  EXPECT_NE(error("GTV", bad).find("EnvelopeOptions.cycles"), std::string::npos);
  EXPECT_EQ(w.time(), 0.0);
  EXPECT_EQ(w.stepCount(), 0u);
}

TEST(Envelope, CyclesOfALujanDriverSpanThePeriod) {
  World w(parseScene(
      ballScene(kTumourTarget, "[0, 0, 0]", "respiration: {model: lujan, period: 0.5}\n"),
      "t.yaml"));
  TargetTracker tr(w);
  EnvelopeOptions o;
  o.cycles = 2;
  o.sample_interval = 0.05;
  o.voxel = 0.002;
  const MotionEnvelope env = computeMotionEnvelope(&w, &tr, "GTV", o);
  EXPECT_EQ(env.period, 0.5);
  EXPECT_NEAR(env.window, 1.0, 1e-9);
  EXPECT_EQ(env.samples, 21u);
  std::size_t n = 0;
  for (const PhaseBin& b : env.phase_bins) n += b.samples;
  EXPECT_EQ(n, 21u);
}

TEST(EnvelopeFromSamples, RefusesInconsistentSamples) {
  EnvelopeOptions o;
  std::vector<EnvelopeSample> s(2);
  s[1].time = 0.0;
  EXPECT_THROW(envelopeFromSamples(s, {}, o), InvalidArgument);
  s[1].time = 1.0;
  s[1].vertices.push_back(Vec3::Zero());
  EXPECT_THROW(envelopeFromSamples(s, {}, o), InvalidArgument);
  s.resize(1);
  EXPECT_THROW(envelopeFromSamples(s, {}, o), InvalidArgument);
}
