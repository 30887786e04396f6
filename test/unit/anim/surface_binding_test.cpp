// Skin binding: exact at rest, follows rigid motions, renormalises after removals; union-find.
#include "particle_organ_model/core/anim/surface_binding.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

using namespace particle_organ_model::core;

namespace {
std::vector<Vec3> randomPoints(int n, double s, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-s, s);
  std::vector<Vec3> p;
  for (int i = 0; i < n; ++i) p.emplace_back(u(rng), u(rng), u(rng));
  return p;
}
}  // namespace

TEST(SurfaceBinding, AtRestEqualsInputBitwise) {
  const auto rest = randomPoints(300, 0.05, 1);
  const auto pts = randomPoints(100, 0.06, 2);
  std::vector<Index> cand(rest.size());
  for (std::size_t i = 0; i < cand.size(); ++i) cand[i] = static_cast<Index>(i);
  SurfaceBinding b;
  b.bind(pts, rest, cand, 4, 1.0);
  std::vector<Vec3> out;
  b.deform(rest, rest, &out);
  ASSERT_EQ(out.size(), pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) EXPECT_EQ(out[i], pts[i]);  // bitwise
  // Weights: k per point, positive, summing to one; nearest first.
  for (std::size_t i = 0; i < pts.size(); ++i) {
    double sum = 0;
    ASSERT_EQ(b.offsets()[i + 1] - b.offsets()[i], 4);
    for (Index e = b.offsets()[i]; e < b.offsets()[i + 1]; ++e) {
      EXPECT_GT(b.weights()[e], 0.0);
      sum += b.weights()[e];
    }
    EXPECT_NEAR(sum, 1.0, 1e-14);
  }
}

TEST(SurfaceBinding, FollowsATranslationExactly) {
  const auto rest = randomPoints(200, 0.05, 3);
  const auto pts = randomPoints(50, 0.06, 4);
  std::vector<Index> cand(rest.size());
  for (std::size_t i = 0; i < cand.size(); ++i) cand[i] = static_cast<Index>(i);
  SurfaceBinding b;
  b.bind(pts, rest, cand, 6, 2.0);
  std::vector<Vec3> moved = rest;
  const Vec3 t(0.01, -0.02, 0.03);
  for (auto& p : moved) p += t;
  std::vector<Vec3> out;
  b.deform(moved, rest, &out);
  for (std::size_t i = 0; i < pts.size(); ++i)
    EXPECT_NEAR((out[i] - pts[i] - t).norm(), 0.0, 1e-15);
}

TEST(SurfaceBinding, RemapDropsRemovedAndRebindsWithoutJump) {
  std::vector<Vec3> rest = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(5, 5, 5)};
  SurfaceBinding b;
  b.bind({Vec3(0.1, 0.1, 0)}, rest, {0, 1, 2}, 2, 1.0);
  std::vector<Vec3> pos = rest;
  pos[0] += Vec3(0, 0, 0.5);
  const Vec3 before = b.deformed(0, pos, rest);
  // Remove particle 0: the point keeps its other particle, renormalised.
  std::vector<Index> map = {-1, 0, 1, 2};
  std::vector<Vec3> pos2 = {pos[1], pos[2], pos[3]}, rest2 = {rest[1], rest[2], rest[3]};
  b.remap(map, {before}, pos2, rest2, {0, 1});
  EXPECT_EQ(b.offsets()[1] - b.offsets()[0], 1);
  EXPECT_NEAR(b.weights()[0], 1.0, 1e-15);
  // Remove everything it was bound to: rebound to the remaining candidate at its current spot.
  const Vec3 now = b.deformed(0, pos2, rest2);
  b.remap({-1, -1, 0}, {now}, {pos2[2]}, {rest2[2]}, {0});
  EXPECT_NEAR((b.deformed(0, {pos2[2]}, {rest2[2]}) - now).norm(), 0.0, 1e-15);
}

TEST(Components, UnionFind) {
  EXPECT_EQ(countComponents(5, {}), 5);
  std::vector<Index> label;
  EXPECT_EQ(countComponents(6, {{0, 1}, {1, 2}, {4, 5}}, &label), 3);
  EXPECT_EQ(label[0], label[2]);
  EXPECT_NE(label[0], label[3]);
  EXPECT_EQ(label[4], label[5]);
  EXPECT_EQ(countComponents(0, {}), 0);
}

TEST(SurfaceBinding, RefusesBadInput) {
  SurfaceBinding b;
  EXPECT_THROW(b.bind({Vec3::Zero()}, {Vec3::Zero()}, {}, 4, 1.0), InvalidArgument);
  EXPECT_THROW(b.bind({Vec3::Zero()}, {Vec3::Zero()}, {0}, 0, 1.0), InvalidArgument);
}

TEST(SurfaceBinding, GridSearchMatchesBruteForce) {
  // > 256 candidates takes the cell-grid path: the k nearest must be exactly the brute-force ones.
  const auto rest = randomPoints(3000, 0.05, 7);
  const auto pts = randomPoints(200, 0.07, 8);
  std::vector<Index> cand;
  for (std::size_t i = 0; i < rest.size(); i += 2) cand.push_back(static_cast<Index>(i));
  SurfaceBinding b;
  b.bind(pts, rest, cand, 5, 1.0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    std::vector<std::pair<double, Index>> all;
    for (Index c : cand) all.emplace_back((rest[c] - pts[i]).squaredNorm(), c);
    std::sort(all.begin(), all.end());
    ASSERT_EQ(b.offsets()[i + 1] - b.offsets()[i], 5);
    for (int e = 0; e < 5; ++e) EXPECT_EQ(b.particles()[b.offsets()[i] + e], all[e].second);
  }
}
