// Precision on organ-like surfaces (issue: coverage max <= the requested precision): the liver-like
// mesh of the bench, a Y-shaped vessel, a torus and a contour stack with a concave slice, each
// at two precisions; the report's coverage against an independent brute-force measurement.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "particle_organ_model/core/recon/reconstruction.hpp"
#include "recon_test_shapes.hpp"

namespace particle_organ_model {
namespace core {
namespace {

struct Case {
  std::string name;
  BoundaryPtr boundary;
  double precision;
  /// Whether the precision is met; when not (sharp creases a skin sphere cannot reach), the
  /// report must say where and by how much, and the largest gap stays below max_gap.
  bool met = true;
  double max_gap = 0.0;  ///< [m]
  /// Largest difference between the report's maximum and the maximum on twice as many other
  /// samples, as a fraction of the precision (a gap narrower than the samples' spacing is seen
  /// by one sampling only).
  double other_max_slack = 0.15;
  /// ReconstructionOptions::edge_radius_ratio (1 = no edge particles).
  double edge_radius_ratio = ReconstructionOptions().edge_radius_ratio;
};

/// Brute force: for points sampled on the boundary (a seed the report does not use), the
/// gap to the nearest skin particle's surface, over every skin particle.
struct Brute {
  double max = 0.0, p95 = 0.0, mean = 0.0;
};
double bruteGap(const std::vector<Vec3>& centres, const std::vector<double>& radii, const Vec3& q) {
  double best = 1e9;
  for (std::size_t j = 0; j < centres.size(); ++j) {
    best = std::min(best, (centres[j] - q).norm() - radii[j]);
  }
  return std::max(0.0, best);
}

Brute bruteCoverage(const OrganReconstruction& rec, const std::vector<Vec3>& points) {
  const int skin = static_cast<int>(rec.layers.size()) - 1;
  std::vector<Vec3> centres;
  std::vector<double> radii;
  for (std::size_t i = 0; i < rec.particles.size(); ++i) {
    if (rec.particles.layer[i] != skin) continue;
    centres.push_back(rec.particles.position[i]);
    radii.push_back(rec.particles.radius[i]);
  }
  std::vector<double> gaps;
  for (const Vec3& q : points) gaps.push_back(bruteGap(centres, radii, q));
  std::sort(gaps.begin(), gaps.end());
  Brute b;
  b.max = gaps.back();
  b.p95 = gaps[static_cast<std::size_t>(0.95 * (gaps.size() - 1))];
  for (double g : gaps) b.mean += g / gaps.size();
  return b;
}

void checkCase(const Case& c) {
  SCOPED_TRACE(c.name + " at " + std::to_string(c.precision * 1e3) + " mm");
  ReconstructionOptions o;
  o.precision = c.precision;
  o.seed = 3;
  o.edge_radius_ratio = c.edge_radius_ratio;
  const OrganReconstruction rec = reconstruct(c.boundary, o);
  const QualityReport& q = rec.report;
  std::cout << c.name << " " << c.precision * 1e3 << " mm:\n" << q.toText();
  // The report's figures against a brute force over every skin particle, on the report's own
  // sample points (sampleSurface with the fill's seed): equal within 5 %.
  const Brute same = bruteCoverage(rec, c.boundary->sampleSurface(q.coverage_samples, o.seed));
  EXPECT_NEAR(q.coverage_max, same.max, 0.05 * q.coverage_max + 1e-12);
  EXPECT_NEAR(q.coverage_p95, same.p95, 0.05 * q.coverage_p95 + 1e-12);
  EXPECT_NEAR(q.coverage_mean, same.mean, 0.05 * q.coverage_mean + 1e-12);
  // ... and on other points, twice as many: the distribution agrees within 5 % of the
  // tolerance (the maximum of a sample is noisier: within 15 %).
  const Brute other = bruteCoverage(rec, c.boundary->sampleSurface(2 * q.coverage_samples, 98765));
  EXPECT_NEAR(q.coverage_p95, other.p95, 0.05 * c.precision);
  EXPECT_NEAR(q.coverage_mean, other.mean, 0.05 * c.precision);
  EXPECT_NEAR(q.coverage_max, other.max, c.other_max_slack * c.precision);
  if (c.met) {
    // The precision: the largest gap, not only the 95th percentile.
    EXPECT_TRUE(q.precision_met);
    EXPECT_LE(q.coverage_max, c.precision * (1.0 + 1e-9));
    EXPECT_EQ(q.uncovered_samples, 0u);
    EXPECT_TRUE(q.worst_gaps.empty());
    EXPECT_LE(other.max, c.precision * (1.0 + c.other_max_slack));
  } else {
    // Not met: the report says where and by how much.
    EXPECT_FALSE(q.precision_met);
    EXPECT_GT(q.uncovered_samples, 0u);
    ASSERT_FALSE(q.worst_gaps.empty());
    EXPECT_EQ(q.worst_gaps.front().gap, q.coverage_max);
    std::vector<Vec3> centres;
    std::vector<double> radii;
    for (std::size_t i = 0; i < rec.particles.size(); ++i) {
      if (rec.particles.layer[i] + 1 != static_cast<int>(rec.layers.size())) continue;
      centres.push_back(rec.particles.position[i]);
      radii.push_back(rec.particles.radius[i]);
    }
    for (const CoverageGap& g : q.worst_gaps) {
      EXPECT_GT(g.gap, c.precision);
      EXPECT_NEAR(std::abs(c.boundary->signedDistance(g.position)), 0.0, 1e-3 * c.precision);
      EXPECT_NEAR(bruteGap(centres, radii, g.position), g.gap, 1e-9);
    }
    EXPECT_LE(q.coverage_max, c.max_gap);
    EXPECT_LE(other.max, c.max_gap);
  }
  // Edge particles: skin particles of radius in [edge_radius_ratio R, R), the layer's density.
  const int skin = static_cast<int>(rec.layers.size()) - 1;
  const Layer& sl = rec.layers[skin];
  std::size_t small = 0;
  for (std::size_t i = 0; i < rec.particles.size(); ++i) {
    const double r = rec.particles.radius[i];
    if (rec.particles.layer[i] != skin || r == sl.radius) continue;
    ++small;
    EXPECT_LT(r, sl.radius) << i;
    EXPECT_GE(r, c.edge_radius_ratio * sl.radius * (1.0 - 1e-9)) << i;
    EXPECT_NEAR(rec.particles.mass[i], sl.particleMass() * std::pow(r / sl.radius, 3),
                1e-12 * sl.particleMass())
        << i;
  }
  EXPECT_EQ(small, q.edge_particles);
  if (c.edge_radius_ratio >= 1.0) EXPECT_EQ(q.edge_particles, 0u);
  // No particle outside; every sphere inside; layers ordered by depth.
  EXPECT_EQ(q.outside, 0u);
  const int nl = static_cast<int>(rec.layers.size());
  std::vector<double> dmin(nl, 1e9), dmax(nl, -1e9);
  for (std::size_t i = 0; i < rec.particles.size(); ++i) {
    const double d = -c.boundary->signedDistance(rec.particles.position[i]);
    EXPECT_GE(d, 0.99 * rec.particles.radius[i]) << i;
    const int l = rec.particles.layer[i];
    dmin[l] = std::min(dmin[l], d);
    dmax[l] = std::max(dmax[l], d);
  }
  for (int l = 0; l + 1 < nl; ++l) {
    if (q.layers[l].count > 0 && q.layers[l + 1].count > 0) {
      EXPECT_GT(dmin[l], dmax[l + 1]) << rec.layers[l].name << " vs " << rec.layers[l + 1].name;
    }
  }
}

TEST(ReconstructionCoverage, LiverLikeMesh) {
  const BoundaryPtr liver = test::liverLikeMesh();
  checkCase({"liver-like mesh", liver, 0.006});
  checkCase({"liver-like mesh", liver, 0.004});
}

TEST(ReconstructionCoverage, WithoutEdgeParticlesTheSharpCreasesStayUncovered) {
  // The sharp creases of the 12 mm polygonisation (where the cutting plane meets the box) are
  // not reached by skin spheres of the full radius: gaps up to ~0.8 mm above the tolerance
  // there, which the report locates. The edge particles are what covers them (above).
  const BoundaryPtr liver = test::liverLikeMesh();
  checkCase({"liver-like mesh, no edge particles", liver, 0.006, false, 0.0075, 0.15, 1.0});
  checkCase({"liver-like mesh, no edge particles", liver, 0.004, false, 0.0055, 0.15, 1.0});
  // The rims of the contour stack's flat end caps (a right-angled edge, thin end slices).
  const BoundaryPtr kidney = test::concaveContourStack();
  checkCase({"concave contour stack, no edge particles", kidney, 0.005, false, 0.0075, 0.15, 1.0});
}

TEST(ReconstructionCoverage, YShapedVessel) {
  const BoundaryPtr vessel = test::yVessel();
  checkCase({"Y vessel", vessel, 0.003});
  // At 2 mm twice as many other samples than the report's find a narrow gap at the concave
  // crease where the branches meet (2.28 mm without the edge particles).
  checkCase({"Y vessel", vessel, 0.002, true, 0.0, 0.25});
}

TEST(ReconstructionCoverage, Torus) {
  const BoundaryPtr torus = std::make_shared<test::TestTorus>(0.04, 0.015);
  for (double p : {0.004, 0.003}) checkCase({"torus", torus, p});
}

TEST(ReconstructionCoverage, ContourStackWithAConcaveSlice) {
  const BoundaryPtr kidney = test::concaveContourStack();
  // The concave side, and the rims of the flat end caps (by edge particles).
  checkCase({"concave contour stack", kidney, 0.005});
  checkCase({"concave contour stack", kidney, 0.004, true, 0.0, 0.25});
}

TEST(ReconstructionCoverage, ThreadCountDoesNotChangeTheModelOnAnOrganLikeMesh) {
  ReconstructionOptions o;
  o.precision = 0.006;
  o.seed = 5;
  const BoundaryPtr liver = test::liverLikeMesh();
  const OrganReconstruction a = reconstruct(liver, o);
  o.threads = 2;
  const OrganReconstruction b = reconstruct(liver, o);
  ASSERT_EQ(a.particles.size(), b.particles.size());
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    ASSERT_EQ(a.particles.position[i], b.particles.position[i]) << i;
    ASSERT_EQ(a.particles.layer[i], b.particles.layer[i]) << i;
    ASSERT_EQ(a.particles.radius[i], b.particles.radius[i]) << i;
    ASSERT_EQ(a.particles.mass[i], b.particles.mass[i]) << i;
  }
  EXPECT_GT(a.report.edge_particles, 0u);
  EXPECT_EQ(a.report.edge_particles, b.report.edge_particles);
  EXPECT_EQ(a.report.coverage_max, b.report.coverage_max);
  EXPECT_EQ(a.report.coverage_p95, b.report.coverage_p95);
}

}  // namespace
}  // namespace core
}  // namespace particle_organ_model
