#include "particle_organ_model/core/reconstruction.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "recon_test_shapes.hpp"

namespace particle_organ_model {
namespace core {
namespace {

using test::TestSphere;
using test::TestTorus;

ReconstructionOptions coarse(double precision) {
  ReconstructionOptions o;
  o.precision = precision;
  o.seed = 7;
  return o;
}

TEST(Reconstruction, SphereFillsInsideWithOrderedLayersAndCoverage) {
  auto sphere = std::make_shared<TestSphere>(Vec3(0.01, -0.02, 0.03), 0.05);
  const ReconstructionOptions o = coarse(0.004);
  const OrganReconstruction rec = reconstruct(sphere, o);
  const QualityReport& q = rec.report;
  std::cout << q.toText();
  ASSERT_EQ(rec.layers.size(), 3u);
  EXPECT_EQ(q.outside, 0u);
  EXPECT_EQ(q.protruding, 0u);
  EXPECT_LE(q.coverage_max, o.precision * 1.0001);
  // Every particle inside, its sphere too.
  for (std::size_t i = 0; i < rec.particles.size(); ++i) {
    EXPECT_LE(sphere->signedDistance(rec.particles.position[i]), -0.99 * rec.particles.radius[i]);
  }
  // Layers ordered by depth: every nucleus particle deeper than every skin particle, and per
  // adjacent pair of layers.
  std::vector<double> dmin(3, 1e9), dmax(3, -1e9);
  for (std::size_t i = 0; i < rec.particles.size(); ++i) {
    const double d = -sphere->signedDistance(rec.particles.position[i]);
    const int l = rec.particles.layer[i];
    dmin[l] = std::min(dmin[l], d);
    dmax[l] = std::max(dmax[l], d);
  }
  EXPECT_GT(dmin[0], dmax[2]);
  EXPECT_GT(dmin[0], dmax[1]);
  EXPECT_GT(dmin[1], dmax[2]);
  EXPECT_GT(q.min_pair_ratio, 0.7);
}

}  // namespace
}  // namespace core
}  // namespace particle_organ_model
