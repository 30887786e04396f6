// Implicit shapes against closed forms and brute force: inside tests on random points against
// independent analytic predicates, signed distances against the distance to dense parametric
// surface samples, gradients against finite differences, volumes against Monte Carlo, CSG against
// boolean logic, poses, polygonisation and bad input.
#include "particle_organ_model/core/shapes/implicit_shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <random>

#include "mesh_checks.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/geometry/marching_cubes.hpp"

namespace pom = particle_organ_model;
using namespace pom::core;

namespace {

std::vector<Vec3> randomPoints(const Aabb& box, int n, std::uint64_t seed, double pad) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> out;
  const Vec3 lo = box.min - Vec3::Constant(pad), size = box.size() + Vec3::Constant(2 * pad);
  for (int i = 0; i < n; ++i) out.push_back(lo + Vec3(u(rng), u(rng), u(rng)).cwiseProduct(size));
  return out;
}

double bruteDistance(const Vec3& p, const std::vector<Vec3>& samples) {
  double d = 1e300;
  for (const Vec3& s : samples) d = std::min(d, (p - s).squaredNorm());
  return std::sqrt(d);
}

// ---- Dense surface samples of each primitive (local frame), independent of the code under test.
std::vector<Vec3> ellipsoidSamples(double a, double b, double c, int n) {
  std::vector<Vec3> s;
  for (int i = 0; i <= n; ++i) {
    const double th = kPi * i / n;
    for (int j = 0; j < 2 * n; ++j) {
      const double ph = kPi * j / n;
      s.emplace_back(a * std::sin(th) * std::cos(ph), b * std::sin(th) * std::sin(ph),
                     c * std::cos(th));
    }
  }
  return s;
}
std::vector<Vec3> torusSamples(double R, double r, int n) {
  std::vector<Vec3> s;
  for (int i = 0; i < 4 * n; ++i) {
    const double u = 2 * kPi * i / (4 * n);
    for (int j = 0; j < n; ++j) {
      const double v = 2 * kPi * j / n;
      s.emplace_back((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u),
                     r * std::sin(v));
    }
  }
  return s;
}
std::vector<Vec3> capsuleSamples(double r, double L, int n) {
  std::vector<Vec3> s;
  for (int i = 0; i <= n; ++i) {
    const double z = -L / 2 + L * i / n;
    for (int j = 0; j < 2 * n; ++j) {
      const double ph = kPi * j / n;
      s.emplace_back(r * std::cos(ph), r * std::sin(ph), z);
    }
  }
  for (const Vec3& p : ellipsoidSamples(r, r, r, n))
    s.push_back(p + Vec3(0, 0, p.z() > 0 ? L / 2 : -L / 2));
  return s;
}
// Rounded box: faces of the inner box pushed out by `round`, quarter cylinders on the edges and
// sphere octants on the corners (all parts of the Minkowski sum of the inner box and a ball).
std::vector<Vec3> roundedBoxSamples(const Vec3& size, double round, int n) {
  const Vec3 h = 0.5 * size - Vec3::Constant(round);
  std::vector<Vec3> s;
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    for (double sign : {-1.0, 1.0}) {
      for (int i = 0; i <= n; ++i) {
        for (int j = 0; j <= n; ++j) {
          Vec3 p;
          p[axis] = sign * (h[axis] + round);
          p[u] = -h[u] + 2 * h[u] * i / n;
          p[v] = -h[v] + 2 * h[v] * j / n;
          s.push_back(p);
        }
      }
    }
  }
  if (round > 0) {
    for (const Vec3& d : ellipsoidSamples(1, 1, 1, n)) {
      // Every point h_clamped + round * d with the inner box's closest point: covers edges and
      // corners.
      for (int c = 0; c < 8; ++c) {
        Vec3 corner((c & 1) ? h.x() : -h.x(), (c & 2) ? h.y() : -h.y(), (c & 4) ? h.z() : -h.z());
        if (d.cwiseProduct(corner).minCoeff() < 0) continue;
        s.push_back(corner + round * d);
      }
    }
    for (int axis = 0; axis < 3; ++axis) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      for (int i = 0; i <= n; ++i) {
        for (int j = 0; j < 4 * n; ++j) {
          const double ph = 2 * kPi * j / (4 * n);
          const double cu = std::cos(ph), cv = std::sin(ph);
          Vec3 p;
          p[axis] = -h[axis] + 2 * h[axis] * i / n;
          p[u] = (cu >= 0 ? h[u] : -h[u]) + round * cu;
          p[v] = (cv >= 0 ? h[v] : -h[v]) + round * cv;
          s.push_back(p);
        }
      }
    }
  }
  return s;
}

// Finite-difference gradient of a world-frame signed distance.
Vec3 fdGradient(const ImplicitShape& s, const Vec3& p, double h) {
  Vec3 g;
  for (int a = 0; a < 3; ++a) {
    Vec3 e = Vec3::Zero();
    e[a] = h;
    g[a] = (s.signedDistance(p + e) - s.signedDistance(p - e)) / (2 * h);
  }
  return g;
}

Isometry3 somePose() {
  Isometry3 pose = Isometry3::Identity();
  pose.linear() = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  pose.translation() = Vec3(0.01, -0.02, 0.03);
  return pose;
}

struct ExactCase {
  std::string name;
  std::shared_ptr<ImplicitShape> shape;
  std::function<bool(const Vec3&)> inside_local;  // independent analytic predicate
  std::vector<Vec3> samples;                      // local surface samples
  double sample_gap;                              // max distance of a surface point to a sample
  double volume;
  double area;
};

std::vector<ExactCase> exactCases() {
  std::vector<ExactCase> c;
  const Isometry3 pose = somePose();
  c.push_back({"sphere", std::make_shared<ImplicitSphere>(0.05, pose),
               [](const Vec3& q) { return q.squaredNorm() < 0.05 * 0.05; },
               ellipsoidSamples(0.05, 0.05, 0.05, 200), 0.05 * kPi / 200, 4.0 / 3.0 * kPi * 1.25e-4,
               4 * kPi * 0.0025});
  c.push_back({"ellipsoid", std::make_shared<ImplicitEllipsoid>(0.1, 0.07, 0.04, pose),
               [](const Vec3& q) {
                 return std::pow(q.x() / 0.1, 2) + std::pow(q.y() / 0.07, 2) +
                            std::pow(q.z() / 0.04, 2) <
                        1;
               },
               ellipsoidSamples(0.1, 0.07, 0.04, 300), 0.1 * kPi / 300,
               4.0 / 3.0 * kPi * 0.1 * 0.07 * 0.04, -1});
  c.push_back({"box", std::make_shared<ImplicitRoundedBox>(Vec3(0.1, 0.05, 0.04), 0.01, pose),
               [](const Vec3& q) {
                 const Vec3 w = (q.cwiseAbs() - Vec3(0.04, 0.015, 0.01)).cwiseMax(0.0);
                 return w.norm() < 0.01;  // points within `round` of the inner box
               },
               roundedBoxSamples(Vec3(0.1, 0.05, 0.04), 0.01, 100), 0.0015, -1, -1});
  c.push_back({"sharp box", std::make_shared<ImplicitRoundedBox>(Vec3(0.1, 0.05, 0.04), 0.0, pose),
               [](const Vec3& q) {
                 return std::abs(q.x()) < 0.05 && std::abs(q.y()) < 0.025 && std::abs(q.z()) < 0.02;
               },
               roundedBoxSamples(Vec3(0.1, 0.05, 0.04), 0.0, 200), 0.0005, 0.1 * 0.05 * 0.04,
               2 * (0.1 * 0.05 + 0.05 * 0.04 + 0.04 * 0.1)});
  c.push_back({"capsule", std::make_shared<ImplicitCapsule>(0.02, 0.1, pose),
               [](const Vec3& q) {
                 const double z = std::min(std::max(q.z(), -0.05), 0.05);
                 return (q - Vec3(0, 0, z)).norm() < 0.02;
               },
               capsuleSamples(0.02, 0.1, 200), 0.0006, kPi * 4e-4 * 0.1 + 4.0 / 3.0 * kPi * 8e-6,
               2 * kPi * 0.02 * 0.1 + 4 * kPi * 4e-4});
  c.push_back({"torus", std::make_shared<ImplicitTorus>(0.06, 0.02, pose),
               [](const Vec3& q) {
                 const double rho = std::sqrt(q.x() * q.x() + q.y() * q.y());
                 return (rho - 0.06) * (rho - 0.06) + q.z() * q.z() < 0.02 * 0.02;
               },
               torusSamples(0.06, 0.02, 150), 0.0012, 2 * kPi * kPi * 0.06 * 0.0004,
               4 * kPi * kPi * 0.06 * 0.02});
  return c;
}

}  // namespace

TEST(ImplicitShapes, InsideMatchesAnalyticPredicateOnRandomPoints) {
  for (const ExactCase& c : exactCases()) {
    int disagree = 0, inside = 0;
    for (const Vec3& p : randomPoints(c.shape->bounds(), 20000, 7, 0.01)) {
      const bool expect = c.inside_local(c.shape->toLocal(p));
      inside += expect;
      if (c.shape->inside(p) != expect) ++disagree;
      if ((c.shape->signedDistance(p) < 0) != expect) ++disagree;
    }
    EXPECT_EQ(disagree, 0) << c.name;
    EXPECT_GT(inside, 500) << c.name;
  }
}

TEST(ImplicitShapes, ExactSignedDistanceEqualsBruteForceDistanceToTheSurface) {
  for (const ExactCase& c : exactCases()) {
    ASSERT_TRUE(c.shape->exactDistance()) << c.name;
    double worst = 0.0;
    for (const Vec3& p : randomPoints(c.shape->bounds(), 300, 11, 0.03)) {
      const double sd = c.shape->signedDistance(p);
      const double bf = bruteDistance(c.shape->toLocal(p), c.samples);
      // The samples lie on the surface, so bf >= |sd|; and every surface point is within
      // sample_gap of a sample, so bf <= |sd| + sample_gap.
      EXPECT_GE(bf, std::abs(sd) - 1e-12) << c.name << " at " << p.transpose();
      worst = std::max(worst, bf - std::abs(sd));
    }
    EXPECT_LE(worst, c.sample_gap) << c.name;
  }
}

TEST(ImplicitShapes, ClosestPointIsOnTheSurfaceAtTheDistance) {
  for (const ExactCase& c : exactCases()) {
    for (const Vec3& p : randomPoints(c.shape->bounds(), 500, 13, 0.03)) {
      Vec3 q, n;
      c.shape->closestPoint(p, &q, &n);
      const double sd = c.shape->signedDistance(p);
      EXPECT_NEAR(c.shape->signedDistance(q), 0.0, 1e-12) << c.name;
      EXPECT_NEAR((p - q).norm(), std::abs(sd), 1e-11) << c.name;
      EXPECT_NEAR(n.norm(), 1.0, 1e-12) << c.name;
      if (std::abs(sd) > 1e-6) {
        // p - q is along the outward normal: + outside, - inside.
        EXPECT_NEAR(n.dot(p - q), sd, 1e-10) << c.name;
      }
    }
  }
}

TEST(ImplicitShapes, GradientMatchesFiniteDifferences) {
  const double h = 1e-7;
  std::vector<std::shared_ptr<const ImplicitShape>> shapes;
  for (const ExactCase& c : exactCases()) shapes.push_back(c.shape);
  shapes.push_back(std::make_shared<ImplicitSuperquadric>(0.08, 0.06, 0.05, 0.6, 1.3, somePose()));
  shapes.push_back(std::make_shared<ImplicitSuperquadric>(0.08, 0.06, 0.05, 0.1, 0.1, somePose()));
  shapes.push_back(std::make_shared<ImplicitSuperquadric>(0.08, 0.06, 0.05, 1.5, 0.3));
  // CSG: the active child's gradient (finite differences of min / max away from the switches).
  auto s1 = std::make_shared<ImplicitSphere>(0.05, Isometry3(Eigen::Translation3d(-0.02, 0, 0)));
  auto b1 = std::make_shared<ImplicitRoundedBox>(Vec3(0.08, 0.06, 0.06), 0.005,
                                                 Isometry3(Eigen::Translation3d(0.03, 0.01, 0)));
  shapes.push_back(makeUnion({s1, b1}, somePose()));
  shapes.push_back(makeIntersection({s1, b1}));
  shapes.push_back(makeDifference(b1, s1));
  for (const auto& s : shapes) {
    int checked = 0;
    for (const Vec3& p : randomPoints(s->bounds(), 400, 17, 0.02)) {
      const Vec3 fd = fdGradient(*s, p, h);
      if (std::abs(fd.norm() - 1.0) > 1e-3) continue;  // a kink (medial axis) within h
      ++checked;
      EXPECT_LT((s->gradient(p) - fd).norm(), 1e-4) << s->describe() << " at " << p.transpose();
    }
    EXPECT_GT(checked, 300) << s->describe();
  }
}

TEST(ImplicitShapes, ClosedFormVolumesAndAreas) {
  for (const ExactCase& c : exactCases()) {
    EXPECT_TRUE(c.shape->exactVolume()) << c.name;
    if (c.volume > 0) {
      EXPECT_NEAR(c.shape->volume(), c.volume, 1e-12 * c.volume) << c.name;
    }
    if (c.area > 0) {
      EXPECT_NEAR(c.shape->area(), c.area, 1e-12 * c.area) << c.name;
    }
    // Independent check: Monte Carlo with the analytic predicate, 4 sigma.
    const Aabb b = c.shape->bounds();
    const int n = 200000;
    int hits = 0;
    for (const Vec3& p : randomPoints(b, n, 19, 0.0)) hits += c.inside_local(c.shape->toLocal(p));
    const double box_v = b.size().prod(), frac = double(hits) / n;
    const double mc = frac * box_v, sigma = box_v * std::sqrt(frac * (1 - frac) / n);
    EXPECT_NEAR(c.shape->volume(), mc, 4 * sigma) << c.name;
    // And the polygonised area converges to the closed form.
    const double res = b.size().minCoeff() / 40;
    const TriangleMesh m = c.shape->toMesh(res);
    EXPECT_NEAR(polygonisedArea(m), c.shape->area(), 0.02 * c.shape->area()) << c.name;
    EXPECT_NEAR(polygonisedVolume(m), c.shape->volume(), 0.02 * c.shape->volume()) << c.name;
    EXPECT_EQ(pom::test::orientedClosedDefect(m), "") << c.name;
  }
  // Ellipsoid area (Legendre) against special cases: prolate spheroid closed form.
  const double a = 0.1, b = 0.05;
  const double e = std::sqrt(1 - b * b / (a * a));
  const double prolate = 2 * kPi * b * b * (1 + a / (b * e) * std::asin(e));
  EXPECT_NEAR(ImplicitEllipsoid(b, a, b).area(), prolate, 1e-12 * prolate);
  const double oblate_e = e;  // oblate: a = a, c = b
  const double oblate =
      2 * kPi * a * a * (1 + (1 - oblate_e * oblate_e) / oblate_e * std::atanh(oblate_e));
  EXPECT_NEAR(ImplicitEllipsoid(a, a, b).area(), oblate, 1e-12 * oblate);
  EXPECT_NEAR(ImplicitEllipsoid(a, a, a).area(), 4 * kPi * a * a, 1e-15);
}

TEST(ImplicitShapes, SuperquadricWithUnitExponentsIsTheEllipsoid) {
  const ImplicitSuperquadric sq(0.1, 0.07, 0.04, 1.0, 1.0, somePose());
  const ImplicitEllipsoid el(0.1, 0.07, 0.04, somePose());
  EXPECT_NEAR(sq.volume(), el.volume(), 1e-12 * el.volume());
  for (const Vec3& p : randomPoints(el.bounds(), 2000, 23, 0.05)) {
    EXPECT_EQ(sq.inside(p), el.inside(p));
    EXPECT_NEAR(sq.signedDistance(p), el.signedDistance(p), 1e-8) << p.transpose();
  }
}

TEST(ImplicitShapes, SuperquadricSignSurfaceAndDistance) {
  // Round, box-like, pointed (octahedron e = 2, near-octahedron 1.9: creases of unbounded
  // curvature) and mixed exponents.
  for (const auto& ex :
       {std::make_pair(0.3, 0.5), std::make_pair(1.5, 0.8), std::make_pair(2.0, 2.0),
        std::make_pair(0.1, 0.1), std::make_pair(0.5, 1.5), std::make_pair(1.9, 1.9),
        std::make_pair(2.0, 0.05), std::make_pair(0.05, 0.05), std::make_pair(1.2, 1.7)}) {
    const double a = 0.08, b = 0.06, c = 0.05;
    const ImplicitSuperquadric sq(a, b, c, ex.first, ex.second);
    const double e1 = ex.first, e2 = ex.second;
    auto F = [&](const Vec3& q) {
      return std::pow(std::pow(std::abs(q.x() / a), 2 / e2) + std::pow(std::abs(q.y() / b), 2 / e2),
                      e2 / e1) +
             std::pow(std::abs(q.z() / c), 2 / e1);
    };
    // Surface exactness: parametric surface points have distance ~0.
    std::vector<Vec3> samples;
    const int n = 400;
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; j < 2 * n; ++j) {
        samples.push_back(sq.surfacePoint(-kPi / 2 + kPi * i / n, -kPi + kPi * j / n));
      }
    }
    for (std::size_t k = 0; k < samples.size(); k += 97) {
      EXPECT_NEAR(sq.signedDistance(samples[k]), 0.0, 1e-9) << "e1=" << e1 << " e2=" << e2;
    }
    // The parametrisation is sparse on the flat faces of box-like shapes: add the radial
    // projections (through F, homogeneous) of a fine grid on the surface of a cube.
    const int m = 120;
    for (int axis = 0; axis < 3; ++axis) {
      for (double sign : {-1.0, 1.0}) {
        for (int i = 0; i <= m; ++i) {
          for (int j = 0; j <= m; ++j) {
            Vec3 u;
            u[axis] = sign;
            u[(axis + 1) % 3] = -1.0 + 2.0 * i / m;
            u[(axis + 2) % 3] = -1.0 + 2.0 * j / m;
            u = u.cwiseProduct(Vec3(a, b, c));
            samples.push_back(u / std::pow(F(u), e1 / 2));
          }
        }
      }
    }
    // Sign exact; the distance is |p - y| for a surface point y (so >= the true distance, which
    // is <= bf), and the search must find the global foot point: |sd| <= bf on every point, inside
    // and outside; |sd| >= bf - the sampling gap on nearly all. 300 points in the padded box and
    // 200 more inside.
    std::vector<Vec3> points = randomPoints(sq.bounds(), 300, 29, 0.03);
    for (const Vec3& p : randomPoints(sq.bounds(), 20000, 37, 0.0)) {
      if (points.size() >= 500) break;
      if (F(p) < 1) points.push_back(p);
    }
    // Pointed shapes with creases of unbounded curvature (an exponent in (1.5, 2)) or an
    // octahedral exponent with a box-like one: the Newton search can fail and the robust search
    // keeps a surface point within 0.2 % of the size of the foot point; elsewhere it is found.
    const bool creased = (e1 > 1.5 && e1 < 2.0) || (e2 > 1.5 && e2 < 2.0) ||
                         (std::max(e1, e2) == 2.0 && std::min(e1, e2) < 0.2);
    const double excess_tol = creased ? 2e-3 * a : 1e-9;
    int within = 0, total = 0, inside = 0;
    double worst_excess = 0.0;
    for (const Vec3& p : points) {
      const double sd = sq.signedDistance(p);
      EXPECT_EQ(sd < 0, F(p) < 1) << p.transpose();
      inside += F(p) < 1;
      const double bf = bruteDistance(p, samples);
      ++total;
      if (std::abs(std::abs(sd) - bf) < 2e-3 * a) ++within;
      worst_excess = std::max(worst_excess, std::abs(sd) - bf);
      EXPECT_LE(std::abs(sd), bf + excess_tol)
          << "e1=" << e1 << " e2=" << e2 << " at " << p.transpose()
          << (F(p) < 1 ? " inside" : " outside");
      // The closest point is that foot point: on the surface at |sd|, unit outward normal.
      Vec3 q, nrm;
      sq.closestPoint(p, &q, &nrm);
      EXPECT_NEAR(F(q), 1.0, 1e-9) << "e1=" << e1 << " e2=" << e2;
      EXPECT_NEAR((p - q).norm(), std::abs(sd), 1e-12) << "e1=" << e1 << " e2=" << e2;
      EXPECT_NEAR(nrm.norm(), 1.0, 1e-9);
    }
    std::printf(
        "superquadric e1=%g e2=%g: %d points (%d inside), worst |sd| - brute force = %.3g m "
        "(a = %g)\n",
        e1, e2, total, inside, worst_excess, a);
    EXPECT_GE(within, total * 97 / 100) << "e1=" << e1 << " e2=" << e2;
    EXPECT_GE(inside, 200) << "e1=" << e1 << " e2=" << e2;
    // Volume (beta functions) against Monte Carlo.
    const int mcn = 200000;
    int hits = 0;
    for (const Vec3& p : randomPoints(sq.bounds(), mcn, 31, 0.0)) hits += F(p) < 1;
    const double box_v = sq.bounds().size().prod(), frac = double(hits) / mcn;
    EXPECT_NEAR(sq.volume(), frac * box_v, 4 * box_v * std::sqrt(frac * (1 - frac) / mcn));
  }
}

TEST(ImplicitShapes, CsgInsideIsTheBooleanOfTheInsides) {
  auto a = std::make_shared<ImplicitSphere>(0.05, Isometry3(Eigen::Translation3d(-0.02, 0, 0)));
  auto b = std::make_shared<ImplicitRoundedBox>(Vec3(0.08, 0.06, 0.06), 0.005,
                                                Isometry3(Eigen::Translation3d(0.03, 0.01, 0)));
  auto c = std::make_shared<ImplicitTorus>(0.04, 0.01);
  const auto u = makeUnion({a, b, c});
  const auto i = makeIntersection({a, b});
  const auto d = makeDifference(a, b);
  Aabb box = u->bounds();
  int n_in[3] = {0, 0, 0};
  for (const Vec3& p : randomPoints(box, 20000, 37, 0.01)) {
    const bool ia = a->inside(p), ib = b->inside(p), ic = c->inside(p);
    EXPECT_EQ(u->inside(p), ia || ib || ic);
    EXPECT_EQ(i->inside(p), ia && ib);
    EXPECT_EQ(d->inside(p), ia && !ib);
    EXPECT_EQ(u->signedDistance(p) < 0, ia || ib || ic);
    EXPECT_EQ(i->signedDistance(p) < 0, ia && ib);
    EXPECT_EQ(d->signedDistance(p) < 0, ia && !ib);
    n_in[0] += ia || ib || ic;
    n_in[1] += ia && ib;
    n_in[2] += ia && !ib;
  }
  for (int k = 0; k < 3; ++k) EXPECT_GT(n_in[k], 300);
}

TEST(ImplicitShapes, CsgDistanceIsALowerBoundExactOnTheSurface) {
  auto a = std::make_shared<ImplicitSphere>(0.05, Isometry3(Eigen::Translation3d(-0.02, 0, 0)));
  auto b = std::make_shared<ImplicitSphere>(0.04, Isometry3(Eigen::Translation3d(0.03, 0, 0)));
  const std::vector<Vec3> sa = ellipsoidSamples(0.05, 0.05, 0.05, 150),
                          sb = ellipsoidSamples(0.04, 0.04, 0.04, 150);
  struct Case {
    ImplicitShapePtr shape;
    std::function<bool(const Vec3&, bool)> keep;  // is a sample of a (true) / b on the CSG surface
  };
  const std::vector<Case> cases = {
      {makeUnion({a, b}),
       [&](const Vec3& p, bool from_a) { return from_a ? !b->inside(p) : !a->inside(p); }},
      {makeIntersection({a, b}),
       [&](const Vec3& p, bool from_a) { return from_a ? b->inside(p) : a->inside(p); }},
      {makeDifference(a, b),
       [&](const Vec3& p, bool from_a) { return from_a ? !b->inside(p) : a->inside(p); }},
  };
  for (const Case& c : cases) {
    std::vector<Vec3> surface;
    for (const Vec3& s : sa) {
      const Vec3 p = s + Vec3(-0.02, 0, 0);
      if (c.keep(p, true)) surface.push_back(p);
    }
    for (const Vec3& s : sb) {
      const Vec3 p = s + Vec3(0.03, 0, 0);
      if (c.keep(p, false)) surface.push_back(p);
    }
    for (std::size_t k = 0; k < surface.size(); k += 13) {
      EXPECT_NEAR(c.shape->signedDistance(surface[k]), 0.0, 1e-12) << c.shape->describe();
    }
    for (const Vec3& p : randomPoints(c.shape->bounds(), 500, 41, 0.02)) {
      EXPECT_LE(std::abs(c.shape->signedDistance(p)), bruteDistance(p, surface) + 1e-12)
          << c.shape->describe() << " at " << p.transpose();
      // Closest point: on the surface and no farther than the brute force (plus sampling gap).
      Vec3 q, n;
      c.shape->closestPoint(p, &q, &n);
      EXPECT_NEAR(c.shape->signedDistance(q), 0.0, 1e-9) << c.shape->describe();
      EXPECT_LE((p - q).norm(), bruteDistance(p, surface) + 1e-3) << c.shape->describe();
    }
  }
}

TEST(ImplicitShapes, CsgVolumeEstimatesAgainstClosedForms) {
  const double R = 0.05, d = 0.06;
  auto a = std::make_shared<ImplicitSphere>(R);
  auto b = std::make_shared<ImplicitSphere>(R, Isometry3(Eigen::Translation3d(d, 0, 0)));
  const double sphere = 4.0 / 3.0 * kPi * R * R * R;
  const double lens = kPi * (4 * R + d) * (2 * R - d) * (2 * R - d) / 12.0;
  EXPECT_NEAR(makeIntersection({a, b})->volume(), lens, 2e-3 * lens);
  EXPECT_NEAR(makeUnion({a, b})->volume(), 2 * sphere - lens, 2e-3 * sphere);
  EXPECT_NEAR(makeDifference(a, b)->volume(), sphere - lens, 2e-3 * sphere);
  // A box with a spherical cavity (the sphere strictly inside).
  auto box = std::make_shared<ImplicitRoundedBox>(Vec3(0.2, 0.2, 0.2));
  const auto hollow = makeDifference(box, a);
  EXPECT_NEAR(hollow->volume(), 0.008 - sphere, 2e-3 * 0.008);
  EXPECT_NEAR(hollow->area(), 6 * 0.04 + 4 * kPi * R * R, 5e-3 * 0.24);
  const TriangleMesh m = hollow->toMesh(0.01);
  EXPECT_EQ(pom::test::orientedClosedDefect(m), "");
  EXPECT_EQ(pom::test::eulerCharacteristic(m), 4);  // two boundary components
}

TEST(ImplicitShapes, PoseMovesTheShape) {
  const Isometry3 pose = somePose();
  const ImplicitTorus local(0.06, 0.02), placed(0.06, 0.02, pose);
  for (const Vec3& q : randomPoints(local.bounds(), 200, 43, 0.02)) {
    EXPECT_NEAR(placed.signedDistance(pose * q), local.signedDistance(q), 1e-14);
    EXPECT_LT((placed.gradient(pose * q) - pose.linear() * local.gradient(q)).norm(), 1e-12);
  }
  const Aabb b = placed.bounds();
  for (const Vec3& s : torusSamples(0.06, 0.02, 40)) {
    const Vec3 p = pose * s;
    EXPECT_TRUE((p.array() >= b.min.array() - 1e-15).all() &&
                (p.array() <= b.max.array() + 1e-15).all());
  }
  const auto moved = placed.withPose(Isometry3::Identity());
  EXPECT_NEAR(moved->signedDistance(Vec3(0.06, 0, 0)), -0.02, 1e-15);
  EXPECT_NE(placed.describe().find("center="), std::string::npos);
  EXPECT_EQ(local.describe(), "torus R=0.06 r=0.02");
}

TEST(ImplicitShapes, TorusMeshHasGenusOne) {
  const ImplicitTorus t(0.06, 0.02);
  const TriangleMesh m = t.toMesh(0.004);
  EXPECT_EQ(pom::test::orientedClosedDefect(m), "");
  EXPECT_EQ(pom::test::eulerCharacteristic(m), 0);
  const auto samples = t.sampleSurface(200, 5);
  ASSERT_EQ(samples.size(), 200u);
  for (const Vec3& s : samples) EXPECT_NEAR(t.signedDistance(s), 0.0, 1e-12);
}

TEST(ImplicitShapes, BadParametersAreRefused) {
  EXPECT_THROW(ImplicitSphere(-1.0), InvalidArgument);
  EXPECT_THROW(ImplicitSphere(0.0), InvalidArgument);
  EXPECT_THROW(ImplicitSphere(std::nan("")), InvalidArgument);
  EXPECT_THROW(ImplicitEllipsoid(0.1, -0.1, 0.1), InvalidArgument);
  EXPECT_THROW(ImplicitRoundedBox(Vec3(0.1, 0.1, 0.1), 0.06), InvalidArgument);
  EXPECT_THROW(ImplicitRoundedBox(Vec3(0.1, 0.1, 0.1), -0.01), InvalidArgument);
  EXPECT_THROW(ImplicitCapsule(0.01, -0.1), InvalidArgument);
  EXPECT_THROW(ImplicitTorus(0.02, 0.03), InvalidArgument);
  EXPECT_THROW(ImplicitSuperquadric(0.1, 0.1, 0.1, 3.0, 1.0), InvalidArgument);
  Isometry3 bad = Isometry3::Identity();
  bad.linear() *= 2.0;
  EXPECT_THROW(ImplicitSphere(0.1, bad), InvalidArgument);
  auto a = std::make_shared<ImplicitSphere>(0.01);
  auto far = std::make_shared<ImplicitSphere>(0.01, Isometry3(Eigen::Translation3d(1, 0, 0)));
  EXPECT_THROW(makeUnion({a}), InvalidArgument);
  EXPECT_THROW(makeUnion({a, nullptr}), InvalidArgument);
  EXPECT_THROW(makeIntersection({a, far}), InvalidArgument);
  EXPECT_THROW(a->toMesh(0.0), InvalidArgument);
  try {
    ImplicitSphere s(-0.5);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("'r'"), std::string::npos) << e.what();
  }
}

namespace {

// Dense surface samples of a primitive in its parent's frame (its pose applied), independent of
// the code under test: the parametric samplers above. `gap`: the largest distance of a surface
// point to its nearest sample (bounded by half the largest sample spacing).
struct SampledChild {
  std::shared_ptr<const ImplicitShape> shape;
  std::vector<Vec3> samples;  // parent frame
  double gap;
};

SampledChild sampled(std::shared_ptr<const ImplicitShape> s, std::vector<Vec3> local, double gap) {
  for (Vec3& p : local) p = s->toWorld(p);
  return {std::move(s), std::move(local), gap};
}

// The surface of a CSG node of sampled children (node frame), by the boolean rule only: a sample
// of child i is on the node's surface iff it is in the closure of every other term (union: not
// strictly inside another child; intersection: not strictly outside another; difference: a sample
// of the first not inside a subtracted one, a sample of a subtracted one inside the first and not
// inside another subtracted one). Closure tested with the children's inside() at both ends of a
// 1e-9 m step along the child's normal would need normals: a sample exactly on another child's
// surface is rare enough on random poses to be kept or dropped either way.
std::vector<Vec3> csgSurface(ImplicitCsg::Op op, const std::vector<SampledChild>& children) {
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < children.size(); ++i) {
    for (const Vec3& p : children[i].samples) {
      bool keep = true;
      for (std::size_t j = 0; j < children.size() && keep; ++j) {
        if (j == i) continue;
        const bool in = children[j].shape->inside(p);
        switch (op) {
          case ImplicitCsg::Op::kUnion:
            keep = !in;
            break;
          case ImplicitCsg::Op::kIntersection:
            keep = in;
            break;
          case ImplicitCsg::Op::kDifference:
            keep = j == 0 ? in : !in;
            break;
        }
      }
      if (keep) out.push_back(p);
    }
  }
  return out;
}

Isometry3 placed(const Vec3& t, double angle = 0.0, const Vec3& axis = Vec3::UnitZ()) {
  Isometry3 pose = Isometry3::Identity();
  pose.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  pose.translation() = t;
  return pose;
}

struct CsgCase {
  std::string name;
  ImplicitCsg::Op op;
  std::vector<SampledChild> children;
  Isometry3 pose;
};

std::vector<CsgCase> csgCases() {
  auto sphere = [](double r, const Isometry3& pose) {
    return sampled(std::make_shared<ImplicitSphere>(r, pose), ellipsoidSamples(r, r, r, 300),
                   r * kPi / 300);
  };
  auto box = [](const Vec3& size, double round, const Isometry3& pose) {
    return sampled(std::make_shared<ImplicitRoundedBox>(size, round, pose),
                   roundedBoxSamples(size, round, 150), size.maxCoeff() / 150);
  };
  std::vector<CsgCase> c;
  c.push_back({"union(sphere, rounded box)",
               ImplicitCsg::Op::kUnion,
               {sphere(0.05, placed(Vec3(-0.02, 0, 0))),
                box(Vec3(0.08, 0.06, 0.06), 0.005, placed(Vec3(0.03, 0.01, 0), 0.4))},
               Isometry3::Identity()});
  c.push_back({"union(sphere, box, torus) posed",
               ImplicitCsg::Op::kUnion,
               {sphere(0.04, placed(Vec3(-0.03, 0, 0))),
                box(Vec3(0.06, 0.05, 0.05), 0.0, placed(Vec3(0.03, 0.01, 0), 0.3, Vec3(1, 1, 0))),
                sampled(std::make_shared<ImplicitTorus>(0.05, 0.012),
                        torusSamples(0.05, 0.012, 200), 0.05 * 2 * kPi / 800)},
               somePose()});
  c.push_back({"intersection(sphere, ellipsoid)",
               ImplicitCsg::Op::kIntersection,
               {sphere(0.05, Isometry3::Identity()),
                sampled(std::make_shared<ImplicitEllipsoid>(0.08, 0.04, 0.06,
                                                            placed(Vec3(0.03, 0, 0), 0.5)),
                        ellipsoidSamples(0.08, 0.04, 0.06, 400), 0.08 * kPi / 400)},
               Isometry3::Identity()});
  c.push_back(
      {"difference(box, sphere)",
       ImplicitCsg::Op::kDifference,
       {box(Vec3(0.1, 0.1, 0.1), 0.0, Isometry3::Identity()), sphere(0.06, Isometry3::Identity())},
       Isometry3::Identity()});
  c.push_back({"difference(torus, capsule) posed",
               ImplicitCsg::Op::kDifference,
               {sampled(std::make_shared<ImplicitTorus>(0.05, 0.02), torusSamples(0.05, 0.02, 200),
                        0.07 * 2 * kPi / 800),
                sampled(std::make_shared<ImplicitCapsule>(
                            0.015, 0.1, placed(Vec3(0, 0, 0), 0.5 * kPi, Vec3::UnitY())),
                        capsuleSamples(0.015, 0.1, 200), 0.0005)},
               somePose()});
  return c;
}

}  // namespace

// closestPoint and signedDistance of CSG nodes against the brute-force distance to a dense
// sampling of the node's surface (children's samples kept by the boolean rule), on random points
// inside and outside. bf >= the true distance (the samples are on the surface) and bf - gap <= it.
TEST(ImplicitShapes, CsgClosestPointMatchesBruteForceSampling) {
  for (const CsgCase& c : csgCases()) {
    std::vector<ImplicitShapePtr> kids;
    double gap = 0.0;
    for (const auto& k : c.children) {
      kids.push_back(k.shape);
      gap = std::max(gap, k.gap);
    }
    const auto node = std::make_shared<ImplicitCsg>(c.op, kids, c.pose);
    std::vector<Vec3> surface = csgSurface(c.op, c.children);
    for (Vec3& s : surface) s = c.pose * s;
    ASSERT_GT(surface.size(), 10000u) << c.name;
    // Random points in the padded bounds, plus as many inside the node (rejection sampling).
    std::vector<Vec3> points = randomPoints(node->bounds(), 400, 47, 0.02);
    for (const Vec3& p : randomPoints(node->bounds(), 20000, 53, 0.0)) {
      if (points.size() >= 700) break;
      if (node->inside(p)) points.push_back(p);
    }
    int n_in = 0, n_out = 0, n_sd_exact = 0, n_exact_case = 0;
    double worst_excess = 0.0;
    for (const Vec3& p : points) {
      const double sd = node->signedDistance(p);
      const bool in = node->inside(p);
      (in ? n_in : n_out)++;
      const double bf = bruteDistance(p, surface);
      Vec3 q, n;
      node->closestPoint(p, &q, &n);
      // On the surface, a unit normal, and no farther than any surface sample (so within the
      // sampling gap of the true distance); never closer than the true distance.
      EXPECT_NEAR(node->signedDistance(q), 0.0, 1e-9) << c.name << " at " << p.transpose();
      EXPECT_NEAR(n.norm(), 1.0, 1e-9) << c.name;
      const double d = (p - q).norm();
      // The configurations where the closest point is one child's own (see localClosestPoint),
      // decided here from the children alone (exact by construction), counted; elsewhere the
      // search (crease points, sample starts) must find it too.
      const Vec3 pl = c.pose.inverse() * p;
      const bool uni = c.op == ImplicitCsg::Op::kUnion;
      bool inside_all_terms = true, exact_case = false;
      for (std::size_t i = 0; i < kids.size(); ++i) {
        const bool complemented = uni || (c.op == ImplicitCsg::Op::kDifference && i > 0);
        const bool outside_term = kids[i]->inside(pl) == complemented;
        if (!outside_term) continue;
        inside_all_terms = false;
        Vec3 ci, ni;
        kids[i]->closestPoint(pl, &ci, &ni);
        bool on = true;
        for (std::size_t j = 0; j < kids.size(); ++j) {
          if (j == i) continue;
          const bool cj = uni || (c.op == ImplicitCsg::Op::kDifference && j > 0);
          const double dj = kids[j]->signedDistance(ci);
          if ((cj ? -dj : dj) > 1e-12) on = false;
        }
        exact_case = exact_case || on;
      }
      exact_case = exact_case || inside_all_terms;
      n_exact_case += exact_case;
      EXPECT_LE(d, bf + 1e-9) << c.name << " at " << p.transpose() << (in ? " inside" : " outside");
      EXPECT_GE(d, bf - gap - 1e-9) << c.name << " at " << p.transpose();
      worst_excess = std::max(worst_excess, d - bf);
      // Where p - q is along the normal (not at a crease), it points outwards from outside.
      if (d > 1e-6 && std::abs(n.dot(p - q)) >= (1 - 1e-9) * d) {
        EXPECT_GT(n.dot(p - q) * (in ? -1.0 : 1.0), 0.0) << c.name;
      }
      // The signed distance: exact sign, a lower bound, and exact wherever the closest point is
      // the active child's own (then |sd| = d).
      EXPECT_LE(std::abs(sd), bf + 1e-12) << c.name;
      EXPECT_EQ(sd < 0, in) << c.name;
      if (std::abs(std::abs(sd) - d) <= 1e-9) ++n_sd_exact;
    }
    std::printf(
        "%s: %d inside, %d outside, closest point exact by construction at %d, |sd| exact "
        "at %d, worst |p - closest| - brute force %.3g m (sampling gap %.3g m)\n",
        c.name.c_str(), n_in, n_out, n_exact_case, n_sd_exact, worst_excess, gap);
    EXPECT_GT(n_in, 250) << c.name;
    EXPECT_GT(n_out, 250) << c.name;
  }
}
