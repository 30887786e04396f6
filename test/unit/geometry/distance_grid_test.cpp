#include "particle_organ_model/core/geometry/distance_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"

using namespace particle_organ_model::core;

namespace {

// An exact analytic boundary (test-only) so the bound is checked against the true distance.
class Ball : public Boundary {
 public:
  Ball(Vec3 c, double r) : c_(c), r_(r) {}
  double signedDistance(const Vec3& p) const override { return (p - c_).norm() - r_; }
  void closestPoint(const Vec3& p, Vec3* q, Vec3* n) const override {
    const Vec3 u = (p - c_).normalized();
    *q = c_ + r_ * u;
    *n = u;
  }
  Aabb bounds() const override {
    Aabb b;
    b.extend(c_ - Vec3::Constant(r_));
    b.extend(c_ + Vec3::Constant(r_));
    return b;
  }
  double volume() const override { return 4.0 / 3.0 * M_PI * r_ * r_ * r_; }
  double area() const override { return 4.0 * M_PI * r_ * r_; }
  TriangleMesh toMesh(double) const override { return makeIcosphere(r_, 3, c_); }
  std::string describe() const override { return "ball"; }

 private:
  Vec3 c_;
  double r_;
};

TEST(DistanceGrid, ErrorWithinTheProvedBound) {
  auto ball = std::make_shared<Ball>(Vec3(0.01, 0.02, -0.01), 0.05);
  DistanceGridOptions o;
  o.spacing = 0.004;
  const DistanceGridBoundary g(ball, o);
  EXPECT_NEAR(g.errorBound(), 0.004 * std::sqrt(3.0) / 2.0, 1e-15);
  std::mt19937_64 rng(2);
  const Aabb box = g.gridBox();
  double max_err = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const Vec3 p = pom_test::randomPoint(rng, box.min, box.max);
    const double exact = ball->signedDistance(p);
    const double err = std::abs(g.signedDistance(p) - exact);
    max_err = std::max(max_err, err);
    ASSERT_LE(err, g.errorBound() + 1e-15) << p.transpose();
    ASSERT_EQ(g.inside(p), exact < 0.0) << p.transpose();
  }
  EXPECT_GT(max_err, 0.0);
  // A distance to a point (a ball of radius 0) is the worst case: the error reaches about half
  // the bound at a cell centre next to the point.
  auto dot = std::make_shared<Ball>(Vec3(0.0, 0.0, 0.0), 1e-9);
  o.spacing = 0.01;
  o.padding = 0.05;
  const DistanceGridBoundary gp(dot, o);
  double worst = 0.0;
  for (int i = 0; i < 50000; ++i) {
    const Vec3 p = pom_test::randomPoint(rng, Vec3::Constant(-0.04), Vec3::Constant(0.04));
    const double err = std::abs(gp.signedDistance(p) - dot->signedDistance(p));
    ASSERT_LE(err, gp.errorBound() + 1e-15);
    worst = std::max(worst, err);
  }
  EXPECT_GT(worst, 0.25 * gp.errorBound());
}

TEST(DistanceGrid, OutsideTheGridTheBaseAnswersExactly) {
  auto ball = std::make_shared<Ball>(Vec3::Zero(), 1.0);
  DistanceGridOptions o;
  o.spacing = 0.1;
  o.padding = 0.2;
  const DistanceGridBoundary g(ball, o);
  EXPECT_DOUBLE_EQ(g.signedDistance(Vec3(5, 0, 0)), 4.0);
  EXPECT_FALSE(g.inside(Vec3(5, 0, 0)));
  EXPECT_NEAR(g.volume(), ball->volume(), 1e-15);
  EXPECT_NE(g.describe().find("ball"), std::string::npos);
}

TEST(DistanceGrid, MeshWithBandMatchesTheMesh) {
  auto mesh = std::make_shared<MeshBoundary>(makeTorus(0.08, 0.03, 96, 32), "torus");
  DistanceGridOptions o;
  o.spacing = 0.004;
  o.band = 0.012;
  const DistanceGridBoundary g(mesh, o);
  std::mt19937_64 rng(8);
  const Aabb box = g.gridBox();
  for (int i = 0; i < 20000; ++i) {
    const Vec3 p = pom_test::randomPoint(rng, box.min, box.max);
    const double exact = mesh->signedDistance(p);
    ASSERT_LE(std::abs(g.signedDistance(p) - exact), g.errorBound() + 1e-12) << p.transpose();
    if (exact != 0.0) {
      ASSERT_EQ(g.inside(p), mesh->inside(p)) << p.transpose();
    }
  }
}

TEST(DistanceGrid, ClampedMeshDistance) {
  MeshBoundary b(makeIcosphere(1.0, 4), "s");
  EXPECT_DOUBLE_EQ(b.clampedSignedDistance(Vec3::Zero(), 0.1), -0.1);
  EXPECT_DOUBLE_EQ(b.clampedSignedDistance(Vec3(3, 0, 0), 0.1), 0.1);
  EXPECT_NEAR(b.clampedSignedDistance(Vec3(1.05, 0, 0), 0.1), b.signedDistance(Vec3(1.05, 0, 0)),
              1e-15);
}

TEST(DistanceGrid, BadOptionsAndLimits) {
  auto ball = std::make_shared<Ball>(Vec3::Zero(), 1.0);
  DistanceGridOptions o;
  EXPECT_THROW(DistanceGridBoundary(ball, o), InvalidArgument);  // spacing 0
  o.spacing = 0.1;
  EXPECT_THROW(DistanceGridBoundary(nullptr, o), InvalidArgument);
  o.spacing = 1e-4;
  EXPECT_THROW(DistanceGridBoundary(ball, o), LimitExceeded);
  o.spacing = 0.1;
  o.band = 0.0;
  EXPECT_THROW(DistanceGridBoundary(ball, o), InvalidArgument);
  o.band = 1.0;
  const DistanceGridBoundary g(ball, o);
  EXPECT_THROW(g.signedDistance(Vec3(NAN, 0, 0)), InvalidArgument);
}

}  // namespace
