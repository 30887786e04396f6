// Obstacle shapes (distance and normal against closed forms, display meshes closed and outward),
// placements, and the MODEL.md contact laws.
#include "particle_organ_model/core/anim/obstacle.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

using namespace particle_organ_model::core;

namespace {

double meshVolume(const TriangleMesh& m) {
  double v = 0;
  for (const auto& t : m.triangles)
    v += m.vertices[t[0]].dot(m.vertices[t[1]].cross(m.vertices[t[2]])) / 6.0;
  return v;
}

// Finite-difference gradient of the distance equals the returned normal (away from edges).
void checkGradient(const ObstacleShape& s, const Vec3& x) {
  Vec3 n;
  s.distance(x, &n);
  Vec3 g;
  const double h = 1e-7;
  for (int k = 0; k < 3; ++k) {
    Vec3 a = x, b = x, dummy;
    a[k] += h;
    b[k] -= h;
    g[k] = (s.distance(a, &dummy) - s.distance(b, &dummy)) / (2 * h);
  }
  EXPECT_NEAR((g - n).norm(), 0.0, 1e-6) << s.type() << " at " << x.transpose();
}

}  // namespace

TEST(ObstacleShape, DistancesAgainstClosedForms) {
  Vec3 n;
  PlaneShape plane(Vec3(0, 0, 2), 1.0);
  EXPECT_DOUBLE_EQ(plane.distance(Vec3(1, 2, 0.3), &n), 0.3);
  EXPECT_DOUBLE_EQ(n.z(), 1.0);
  SphereShape sphere(0.1);
  EXPECT_NEAR(sphere.distance(Vec3(0, 0.3, 0), &n), 0.2, 1e-15);
  EXPECT_NEAR(sphere.distance(Vec3(0, 0.05, 0), &n), -0.05, 1e-15);
  CapsuleShape cap(0.1, 0.4);
  EXPECT_NEAR(cap.distance(Vec3(0.3, 0, 0.1), &n), 0.2, 1e-15);
  EXPECT_NEAR(cap.distance(Vec3(0, 0, 0.5), &n), 0.2, 1e-15);
  EXPECT_NEAR(n.z(), 1.0, 1e-15);
  BoxShape box(Vec3(0.1, 0.2, 0.3));
  EXPECT_NEAR(box.distance(Vec3(0.2, 0, 0), &n), 0.1, 1e-15);
  EXPECT_NEAR(box.distance(Vec3(0.2, 0.3, 0), &n), std::sqrt(0.02), 1e-15);
  EXPECT_NEAR(box.distance(Vec3(0.05, 0, 0.01), &n), -0.05, 1e-15);
  EXPECT_NEAR(n.x(), 1.0, 1e-15);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  for (int i = 0; i < 200; ++i) {
    const Vec3 x(u(rng), u(rng), u(rng));
    checkGradient(sphere, x);
    checkGradient(cap, x);
    checkGradient(box, x);
  }
}

TEST(ObstacleShape, DisplayMeshesAreClosedAndOutward) {
  const double pi = 3.14159265358979323846;
  EXPECT_NEAR(meshVolume(BoxShape(Vec3(0.1, 0.2, 0.3)).mesh()), 0.048, 1e-15);
  EXPECT_NEAR(meshVolume(SphereShape(0.1).mesh()), 4.0 / 3 * pi * 1e-3, 0.05 * 4.0 / 3 * pi * 1e-3);
  const double vc = pi * 0.01 * 0.4 + 4.0 / 3 * pi * 1e-3;
  EXPECT_NEAR(meshVolume(CapsuleShape(0.1, 0.4).mesh()), vc, 0.05 * vc);
}

TEST(Obstacle, PlacementMovesAndScalesTheShape) {
  ObstacleConfig c;
  c.name = "dome";
  c.type = ObstacleConfig::Type::kSphere;
  c.pose = makePose(Vec3(0, 0, -0.1), Vec3::Zero());
  c.motion.type = MotionConfig::Type::kRespiration;
  c.motion.direction = Vec3(0, 0, 1);
  c.motion.travel = 0.02;
  c.motion.expansion = 0.5;
  Obstacle o(c, std::make_shared<SphereShape>(0.1));
  Vec3 n;
  EXPECT_NEAR(o.distance(Vec3(0, 0, 0.1), &n), 0.1, 1e-15);
  // a = 1: pose at z = -0.08, scaled 1.5 about the base origin z = -0.1: centre at -0.07,
  // radius 0.15, top at 0.08.
  o.update(0.1, 1.0);
  EXPECT_NEAR(o.distance(Vec3(0, 0, 0.1), &n), 0.17 - 0.15, 1e-15);
  EXPECT_NEAR(n.z(), 1.0, 1e-15);
  // Surface point velocity: the top moved from z = 0 to 0.08 in 0.1 s.
  EXPECT_NEAR(o.velocityAt(Vec3(0, 0, 0.08)).z(), 0.8, 1e-12);
  const ObstacleView v = o.view();
  EXPECT_NEAR(v.scale.x(), 1.5, 1e-15);
  EXPECT_NEAR(v.pose.translation().z(), -0.07, 1e-15);
  double zmax = -1;
  for (const auto& p : v.mesh.vertices) zmax = std::max(zmax, p.z());
  EXPECT_NEAR(zmax, 0.08, 1e-12);
  o.setExternalPose(makePose(Vec3(1, 0, 0), Vec3::Zero()));
  EXPECT_NEAR(o.distance(Vec3(1, 0, 0.3), &n), 0.2, 1e-15);
}

TEST(Contact, ForceSlidesAndFrictionOpposesSliding) {
  const Vec3 n(0, 0, 1);
  Vec3 f(1.0, 0.0, -2.0);
  const double load = applyContactForce(n, Vec3(0.5, 0, 0), 0.3, &f);
  EXPECT_DOUBLE_EQ(load, 2.0);
  EXPECT_NEAR(f.z(), 0.0, 1e-15);                    // f + f_c tangent
  EXPECT_NEAR(f.x(), 1.0 - 0.3 * 2.0 * 0.5, 1e-15);  // f_f = -k (-f.n) v_t
  Vec3 g(0, 0, 1.0);                                 // pulling away: nothing
  EXPECT_EQ(applyContactForce(n, Vec3(1, 0, 0), 0.3, &g), 0.0);
  EXPECT_EQ(g, Vec3(0, 0, 1.0));
  Vec3 h(0, 0, -100.0);  // friction capped
  applyContactForce(n, Vec3(1, 0, 0), 10.0, &h, 0.5);
  EXPECT_NEAR(h.x(), -0.5, 1e-15);
}

TEST(Contact, Restitution) {
  const Vec3 n(0, 0, 1);
  Vec3 v(1.0, 0.0, -2.0);
  applyRestitution(n, Vec3::Zero(), 0.5, &v);
  EXPECT_NEAR(v.z(), 1.0, 1e-15);
  EXPECT_NEAR(v.x(), 1.0, 1e-15);
  Vec3 w(0, 0, 1.0);
  applyRestitution(n, Vec3(0, 0, 2.0), 0.0, &w);  // obstacle faster: relative approach
  EXPECT_NEAR(w.z(), 2.0, 1e-15);
}

// The cull grid of a mesh obstacle: within the limit the answer is the exact one (distance and
// normal, bit for bit), beyond it a lower bound above the limit, at most twice the grid's stated
// error below the exact distance where the grid answered; most far points never reach the mesh.
TEST(BoundaryShape, CullGridIsExactNearTheSurfaceAndALowerBoundFarFromIt) {
  auto mesh = std::make_shared<MeshBoundary>(makeIcosphere(0.03, 3), "ball");
  const BoundaryShape exact(mesh, "mesh", 0.0);
  const BoundaryShape culled(mesh, "mesh", 0.0, 0.002);
  ASSERT_EQ(exact.cullGrid(), nullptr);
  ASSERT_NE(culled.cullGrid(), nullptr);
  const double e = culled.cullGrid()->errorBound();
  EXPECT_NEAR(e, 0.002 * std::sqrt(3.0) / 2.0, 1e-15);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.06, 0.06);
  int near = 0, culled_by_grid = 0;
  for (int k = 0; k < 4000; ++k) {
    const Vec3 x(u(rng), u(rng), u(rng));
    for (double limit : {0.0025, 0.006}) {
      Vec3 n_exact, n_cull(0, 0, 0);
      const double d = exact.distance(x, &n_exact);
      const double dc = culled.distanceWithin(x, limit, &n_cull);
      if (d <= limit) {
        ++near;
        EXPECT_EQ(dc, d) << "at " << x.transpose();
        EXPECT_EQ(n_cull, n_exact);
      } else {
        EXPECT_GT(dc, limit);
        EXPECT_LE(dc, d + 1e-15);
        if (dc != d) {
          ++culled_by_grid;
          double v;
          if (culled.cullGrid()->gridValue(x, &v)) {  // the grid answered: within 2 e below
            EXPECT_GE(dc, std::min(d, culled.cullGrid()->band()) - 2.0 * e - 1e-12);
          }
        }
      }
    }
  }
  EXPECT_GT(near, 500);
  EXPECT_GT(culled_by_grid, 4000);
}

// ---------------------------------------------------------------------------------------------
// Per-axis scale (the `expansion: [ex, ey, ez]` of a respiration driver): the world distance
// d_l / |g|, g = S^-1 R n_l, against brute-force nearest points.
namespace {

ObstacleConfig anisotropicConfig(const Vec3& position, const Vec3& rpy, const Vec3& expansion,
                                 const Vec3& center) {
  ObstacleConfig c;
  c.name = "aniso";
  c.pose = makePose(position, rpy);
  c.motion.type = MotionConfig::Type::kRespiration;
  c.motion.travel = 0.0;
  c.motion.expansion_axes = expansion;
  c.motion.center = center;
  return c;
}

// The nearest point of the ellipsoid m + (a .* u), |u| = 1, to x: a grid over (theta, phi)
// refined by shrinking pattern search. Returns the distance (unsigned) and the foot.
double ellipsoidNearest(const Vec3& m, const Vec3& a, const Vec3& x, Vec3* foot) {
  auto at = [&](double th, double ph) {
    return Vec3(m + a.cwiseProduct(Vec3(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph),
                                        std::cos(th))));
  };
  double best = std::numeric_limits<double>::infinity(), bt = 0, bp = 0;
  for (int i = 0; i <= 90; ++i)
    for (int j = 0; j < 180; ++j) {
      const double th = M_PI * i / 90.0, ph = 2 * M_PI * j / 180.0;
      const double d = (at(th, ph) - x).norm();
      if (d < best) best = d, bt = th, bp = ph;
    }
  for (double h = 0.05; h > 1e-12; h *= 0.5) {
    bool moved = true;
    while (moved) {
      moved = false;
      for (const auto& st : {std::pair<double, double>{h, 0}, {-h, 0}, {0, h}, {0, -h}}) {
        const double d = (at(bt + st.first, bp + st.second) - x).norm();
        if (d < best) best = d, bt += st.first, bp += st.second, moved = true;
      }
    }
  }
  *foot = at(bt, bp);
  return best;
}

// The exact distance from x to the boundary of the parallelepiped {o + A u, u in [0, 1]^3}:
// the nearest point of each face (a parallelogram: the interior stationary point or the nearest
// point of one of its edges).
double parallelepipedDistance(const Vec3& o, const Mat3& A, const Vec3& x) {
  auto segment = [&](const Vec3& p, const Vec3& e) {
    const double t = std::clamp((x - p).dot(e) / e.squaredNorm(), 0.0, 1.0);
    return (p + t * e - x).norm();
  };
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    const Vec3 e1 = A.col((k + 1) % 3), e2 = A.col((k + 2) % 3);
    for (int side = 0; side < 2; ++side) {
      const Vec3 p = o + side * A.col(k);
      Eigen::Matrix2d G;
      G << e1.dot(e1), e1.dot(e2), e1.dot(e2), e2.dot(e2);
      const Eigen::Vector2d uv = G.inverse() * Eigen::Vector2d(e1.dot(x - p), e2.dot(x - p));
      if (uv.minCoeff() >= 0.0 && uv.maxCoeff() <= 1.0)
        best = std::min(best, (p + uv.x() * e1 + uv.y() * e2 - x).norm());
      best = std::min(
          {best, segment(p, e1), segment(p, e2), segment(p + e1, e2), segment(p + e2, e1)});
    }
  }
  return best;
}

}  // namespace

TEST(Obstacle, PerAxisScaleOfAPlaneIsExact) {
  // A tilted plane through the base pose, scaled (1.3, 0.8, 1.6) about a centre off the plane:
  // the image is a plane; its signed distance from three mapped points of the local plane.
  const Obstacle o(anisotropicConfig(Vec3(0.01, -0.02, 0.03), Vec3(0.4, -0.3, 0.2),
                                     Vec3(0.3, -0.2, 0.6), Vec3(0.05, 0.02, -0.04)),
                   std::make_shared<PlaneShape>(Vec3(0.2, -0.5, 1.0), 0.2));
  Obstacle moved = o;
  moved.update(0.1, 1.0);
  const ObstaclePlacement& p = moved.placement();
  ASSERT_FALSE(p.uniform());
  const Vec3 nl = Vec3(0.2, -0.5, 1.0).normalized();
  const Vec3 a = nl.unitOrthogonal(), b = nl.cross(a);
  const Vec3 q0 = p.apply(Vec3::Zero()), q1 = p.apply(a), q2 = p.apply(b);
  Vec3 nw = (q1 - q0).cross(q2 - q0).normalized();
  if (nw.dot(p.apply(nl) - q0) < 0.0) nw = -nw;  // towards the mapped free side
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  for (int i = 0; i < 200; ++i) {
    const Vec3 x(u(rng), u(rng), u(rng));
    Vec3 n;
    const double d = moved.distance(x, &n);
    ASSERT_NEAR(d, nw.dot(x - q0), 1e-14) << x.transpose();
    ASSERT_NEAR((n - nw).norm(), 0.0, 1e-14);
  }
}

TEST(Obstacle, PerAxisScaleOfASphereIsAnEllipsoidToFirstOrder) {
  // A sphere of radius 0.05 scaled (1.2, 0.85, 1.1) at a = 1 about `center`: the ellipsoid with
  // semi-axes 0.05 s_i centred at c + S (t - c) (the pose's rotation does not matter for a
  // sphere). Within 5 mm of its surface the first-order distance is within 1 % of the
  // brute-force distance plus 1 um (measured: 0.62 %), with the exact sign; the normal within
  // 0.05 rad of the ellipsoid's at the nearest point (measured: 0.038 rad; it is the normal at
  // the image of the local foot point).
  const Vec3 t(0.01, -0.02, 0.03), c(0.03, 0.0, -0.02), e(0.2, -0.15, 0.1);
  Obstacle o(anisotropicConfig(t, Vec3(0.3, 0.1, -0.2), e, c), std::make_shared<SphereShape>(0.05));
  o.update(0.1, 1.0);
  const Vec3 s = Vec3::Ones() + e;
  const Vec3 m = c + s.cwiseProduct(t - c), semi = 0.05 * s;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0), off(-0.005, 0.005);
  double worst = 0.0, worst_angle = 0.0;
  for (int i = 0; i < 300; ++i) {
    Vec3 dir(u(rng), u(rng), u(rng));
    if (dir.norm() < 1e-3) continue;
    dir.normalize();
    const Vec3 x = m + semi.cwiseProduct(dir) + off(rng) * dir;
    Vec3 foot;
    const double dist = ellipsoidNearest(m, semi, x, &foot);
    const bool inside = (x - m).cwiseQuotient(semi).squaredNorm() < 1.0;
    const double truth = inside ? -dist : dist;
    Vec3 n;
    const double d = o.distance(x, &n);
    ASSERT_EQ(d < 0.0, inside) << x.transpose();
    ASSERT_LE(std::abs(d - truth), 0.01 * std::abs(truth) + 1e-6) << x.transpose();
    worst = std::max(worst, std::abs(d - truth) / std::max(std::abs(truth), 1e-4));
    const Vec3 nf = (foot - m).cwiseQuotient(semi.cwiseProduct(semi)).normalized();
    const double ang = std::acos(std::clamp(n.dot(nf), -1.0, 1.0));
    worst_angle = std::max(worst_angle, ang);
    ASSERT_LT(ang, 0.05) << x.transpose();
    // distanceWithin agrees with distance() within the limit, and says "farther" beyond it.
    for (double limit : {0.001, 0.003, 0.01}) {
      Vec3 nw;
      const double dw = o.distanceWithin(x, limit, &nw);
      if (d <= limit) {
        ASSERT_EQ(dw, d);
      } else {
        ASSERT_GT(dw, limit);
      }
    }
  }
  // The check sees the first-order error (the form is not the exact ellipsoid distance).
  EXPECT_GT(worst, 1e-3);
  EXPECT_GT(worst_angle, 1e-2);
}

TEST(Obstacle, PerAxisLowerBoundNeverExceedsTheDistance) {
  // Random points around a sphere, a box and a grid-answered shape under per-axis scales: the
  // lower bound is at most the first-order distance and the true (brute-force) one.
  const Vec3 e(0.25, -0.2, 0.4), c(0.02, -0.01, 0.03);
  std::vector<std::pair<std::shared_ptr<const ObstacleShape>, std::string>> shapes;
  shapes.emplace_back(std::make_shared<SphereShape>(0.04), "sphere");
  shapes.emplace_back(std::make_shared<BoxShape>(Vec3(0.03, 0.02, 0.04)), "box");
  shapes.emplace_back(std::make_shared<BoundaryShape>(parseShape("ellipsoid:a=0.04,b=0.03,c=0.05"),
                                                      "shape", 0.0, 0.004),
                      "ellipsoid shape with a cull grid");
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.15, 0.15);
  for (const auto& [shape, what] : shapes) {
    Obstacle o(anisotropicConfig(Vec3(0.01, 0.0, -0.01), Vec3(0.5, -0.4, 0.3), e, c), shape);
    o.update(0.1, 1.0);
    const ObstaclePlacement& p = o.placement();
    int positive = 0;
    for (int i = 0; i < 3000; ++i) {
      const Vec3 x(u(rng), u(rng), u(rng));
      Vec3 n;
      const double d = o.distance(x, &n);
      const double lb = o.distanceLowerBound(x);
      if (!(lb > 0.0)) continue;
      ++positive;
      ASSERT_LE(lb, d + 1e-15) << what << " at " << x.transpose();
      if (what == "box") {
        // The true distance to the mapped box, exact.
        const Vec3 h(0.03, 0.02, 0.04);
        const Vec3 o0 = p.apply(-h);
        Mat3 A;
        for (int k = 0; k < 3; ++k) {
          Vec3 corner = -h;
          corner[k] = h[k];
          A.col(k) = p.apply(corner) - o0;
        }
        ASSERT_LE(lb, parallelepipedDistance(o0, A, x) + 1e-15) << x.transpose();
      }
      if (what == "sphere") {
        const Vec3 s = Vec3::Ones() + e;
        Vec3 foot;
        ASSERT_LE(lb, ellipsoidNearest(c + s.cwiseProduct(Vec3(0.01, 0.0, -0.01) - c), 0.04 * s, x,
                                       &foot) +
                          1e-9)
            << x.transpose();
      }
    }
    EXPECT_GT(positive, 1000) << what;
  }
}

TEST(Obstacle, FlatteningDomeCrestDescendsMoreThanItsRim) {
  // A dome (sphere of radius H on its base plane z = zb) driven down by travel T and scaled
  // 1 + ez a along z about a centre on the base plane: at amplitude a the crest moves by
  // -(1 + ez a) T a + ez a H and the rim (on the base plane) by -(1 + ez a) T a: the crest
  // descends ez a H more (ez < 0).
  const double H = 0.1, zb = -0.1, T = 0.01, ez = -0.08, a = 0.75;
  ObstacleConfig c;
  c.name = "dome";
  c.pose = makePose(Vec3(-0.05, 0.0, zb), Vec3::Zero());
  c.motion.type = MotionConfig::Type::kRespiration;
  c.motion.direction = Vec3(0, 0, -1);
  c.motion.travel = T;
  c.motion.expansion_axes = Vec3(0, 0, ez);
  c.motion.center = Vec3(0.0, 0.0, zb);
  Obstacle o(c, std::make_shared<SphereShape>(H));
  const Vec3 crest0(-0.05, 0.0, zb + H), rim0(-0.05 + H, 0.0, zb);
  o.update(0.5, a);
  const ObstaclePlacement& p = o.placement();
  const Vec3 crest_w = p.apply(Vec3(0, 0, H));  // the local crest and rim points
  const Vec3 rim = p.apply(Vec3(H, 0, 0));
  EXPECT_NEAR(crest_w.z() - crest0.z(), -(1 + ez * a) * T * a + ez * a * H, 1e-15);
  EXPECT_NEAR(rim.z() - rim0.z(), -(1 + ez * a) * T * a, 1e-15);
  EXPECT_NEAR((crest_w.z() - crest0.z()) - (rim.z() - rim0.z()), ez * a * H, 1e-15);
  EXPECT_NEAR(rim.x(), rim0.x(), 1e-15);  // no LR scale: the rim stays where it is in x
  // The obstacle's surface is there: distance 0 at the mapped crest and rim.
  Vec3 n;
  EXPECT_NEAR(o.distance(crest_w, &n), 0.0, 1e-15);
  EXPECT_NEAR(n.z(), 1.0, 1e-12);
  EXPECT_NEAR(o.distance(rim, &n), 0.0, 1e-15);
  // The view's pose and scale give the same points: scale .* (R x_l) + translation.
  const ObstacleView v = o.view();
  EXPECT_NEAR(
      (v.scale.cwiseProduct(v.pose.linear() * Vec3(0, 0, H)) + v.pose.translation() - crest_w)
          .norm(),
      0.0, 1e-15);
}
