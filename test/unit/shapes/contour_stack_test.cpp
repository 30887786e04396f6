// Contour stacks: the volume of a sphere's stack within the discretisation error, a continuous
// inside test between slices (shape-based interpolation reproduces linearly varying circles),
// branches, holes by both rules, the distance cache against exact evaluation, self-intersecting
// and crossing contours refused, bad input.
#include "particle_organ_model/core/shapes/contour_stack.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "mesh_checks.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/geometry/marching_cubes.hpp"
#include "particle_organ_model/core/shapes/implicit_shapes.hpp"

namespace pom = particle_organ_model;
using namespace pom::core;

namespace {

std::vector<Vec3> circle(const Vec3& c, double r, int n, bool ccw = true) {
  std::vector<Vec3> p;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * kPi * i / n * (ccw ? 1 : -1);
    p.push_back(c + Vec3(r * std::cos(a), r * std::sin(a), 0));
  }
  return p;
}

// A sphere of radius R cut by slices at the centres of slabs of thickness s (CT convention),
// each an n-gon inscribed in the circle of the section.
std::vector<std::vector<Vec3>> sphereContours(double R, double s, int n) {
  std::vector<std::vector<Vec3>> out;
  const int slices = static_cast<int>(std::lround(2 * R / s));
  for (int k = 0; k < slices; ++k) {
    const double z = -R + (k + 0.5) * s;
    out.push_back(circle(Vec3(0, 0, z), std::sqrt(R * R - z * z), n));
  }
  return out;
}

std::string defectOf(const std::vector<std::vector<Vec3>>& polys) {
  try {
    ContourStack::fromPolygons(polys);
  } catch (const MeshDefect& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ContourStack, SphereVolumeWithinTheDiscretisationError) {
  const double R = 0.05, s = 0.005;
  const int n = 64;
  const ContourStack stack = ContourStack::fromPolygons(sphereContours(R, s, n));
  ASSERT_EQ(stack.slices().size(), 20u);
  EXPECT_NEAR(stack.sliceSpacing(), s, 1e-12);
  EXPECT_NEAR(stack.capBelow(), -R, 1e-12);
  EXPECT_NEAR(stack.capAbove(), R, 1e-12);
  // The interpolated solid between two similar concentric regular n-gons is a polygonal frustum
  // (their distances inside are max_i(n_i . x) - inradius, interpolated exactly), and the end
  // slabs are prisms: its volume in closed form.
  const double poly = n / (2 * kPi) * std::sin(2 * kPi / n);  // n-gon area / circle area
  double expected = 0.0;
  const auto& sl = stack.slices();
  auto r = [&](std::size_t k) { return std::sqrt(R * R - sl[k].w * sl[k].w); };
  for (std::size_t k = 0; k + 1 < sl.size(); ++k) {
    const double h = sl[k + 1].w - sl[k].w, a = r(k), b = r(k + 1);
    expected += poly * kPi * h / 3 * (a * a + a * b + b * b);
  }
  expected += poly * kPi * s / 2 * (r(0) * r(0) + r(sl.size() - 1) * r(sl.size() - 1));
  const ContourBoundary boundary(stack);
  const double sphere = 4.0 / 3.0 * kPi * R * R * R;
  std::printf(
      "sphere stack R=%g s=%g n=%d: interpolated %.6g (closed form %.6g), polygonised %.6g,"
      " planimetric %.6g, sphere %.6g\n",
      R, s, n, expected, expected, boundary.volume(), stack.planimetricVolume(), sphere);
  // Polygonisation at 100 cells: second-order error, 1 % is generous.
  EXPECT_NEAR(boundary.volume(), expected, 0.01 * expected);
  // The stack itself differs from the sphere by the chord error of the profile (linear
  // interpolation between slices, ~ s^2 / (8 R) radially) and the end prisms: a few %.
  EXPECT_NEAR(expected, sphere, 0.03 * sphere);
  EXPECT_NEAR(boundary.volume(), sphere, 0.04 * sphere);
  // Planimetric volume: sum of the n-gon areas times s (midpoint rule), exactly.
  double plan = 0.0;
  for (std::size_t k = 0; k < sl.size(); ++k) plan += poly * kPi * r(k) * r(k) * s;
  EXPECT_NEAR(stack.planimetricVolume(), plan, 1e-12 * plan);
  const TriangleMesh m = boundary.toMesh(0.002);
  EXPECT_EQ(pom::test::orientedClosedDefect(m), "");
  EXPECT_EQ(pom::test::eulerCharacteristic(m), 2);
  EXPECT_NEAR(polygonisedVolume(m), expected, 0.02 * expected);
}

TEST(ContourStack, InterpolationIsContinuousAndLinearForCircles) {
  // Two circles of radii 0.02 and 0.04 at z = 0 and z = 0.01: in between, the section is the
  // circle of radius 0.02 + 0.02 t (up to the polygon's chord error).
  const int n = 720;
  const ContourStack stack = ContourStack::fromPolygons(
      {circle(Vec3(0, 0, 0), 0.02, n), circle(Vec3(0, 0, 0.01), 0.04, n)});
  ContourBoundaryOptions exact;
  exact.cache_cells = 0;  // the cache is checked elsewhere; here the exact interpolation
  const ContourBoundary b(stack, exact);
  const double chord = 0.04 * (1 - std::cos(kPi / n));
  for (double t : {0.0, 0.1, 0.37, 0.5, 0.81, 1.0}) {
    const double z = 0.01 * t, r = 0.02 + 0.02 * t;
    for (double ang : {0.1, 1.3, 2.9, 4.4}) {
      const Vec3 dir(std::cos(ang), std::sin(ang), 0);
      EXPECT_TRUE(b.inside(Vec3(0, 0, z) + (r - chord - 1e-6) * dir))
          << t << " " << ang << " sd "
          << b.signedDistance(Vec3(0, 0, z) + (r - chord - 1e-6) * dir);
      EXPECT_FALSE(b.inside(Vec3(0, 0, z) + (r + 1e-6) * dir)) << t;
      EXPECT_NEAR(b.interpolatedDistance(Vec3(0, 0, z) + 0.01 * dir), 0.01 - r, chord + 1e-12);
    }
  }
  // Continuity: along a vertical line the distance changes by at most |grad| dz everywhere,
  // across the slice planes included (no jump as with stacked prisms).
  const Vec3 base(0.025, 0.003, 0);
  double prev = b.signedDistance(base + Vec3(0, 0, -0.006));
  for (int i = 1; i <= 2200; ++i) {
    const double z = -0.006 + i * 1e-5;
    const double cur = b.signedDistance(base + Vec3(0, 0, z));
    EXPECT_LE(std::abs(cur - prev), 3.0 * 1e-5) << "z = " << z;
    prev = cur;
  }
  // Half-spacing caps: the solid ends 0.005 below the first and above the last slice.
  EXPECT_TRUE(b.inside(Vec3(0, 0, -0.0049)));
  EXPECT_FALSE(b.inside(Vec3(0, 0, -0.0051)));
  EXPECT_TRUE(b.inside(Vec3(0.035, 0, 0.0149)));
  EXPECT_FALSE(b.inside(Vec3(0, 0, 0.0151)));
  EXPECT_NEAR(b.signedDistance(Vec3(0, 0, -0.008)), 0.003, 1e-9);
  ContourStackOptions at_end;
  at_end.caps = CapMode::kAtEndSlices;
  const ContourBoundary e(ContourStack::fromPolygons(
      {circle(Vec3(0, 0, 0), 0.02, n), circle(Vec3(0, 0, 0.01), 0.04, n)}, at_end));
  EXPECT_FALSE(e.inside(Vec3(0, 0, -0.0001)));
  EXPECT_TRUE(e.inside(Vec3(0, 0, 0.0001)));
}

TEST(ContourStack, BranchesSplitBetweenSlices) {
  // One blob at z = 0 splitting into two at z = 0.01 and z = 0.02.
  std::vector<std::vector<Vec3>> p = {
      circle(Vec3(0, 0, 0), 0.03, 90), circle(Vec3(-0.02, 0, 0.01), 0.012, 90),
      circle(Vec3(0.02, 0, 0.01), 0.012, 90), circle(Vec3(-0.02, 0, 0.02), 0.01, 90),
      circle(Vec3(0.02, 0, 0.02), 0.01, 90)};
  const ContourStack stack = ContourStack::fromPolygons(p);
  ASSERT_EQ(stack.slices().size(), 3u);
  EXPECT_EQ(stack.slices()[1].polygons.size(), 2u);
  const ContourBoundary b(stack);
  EXPECT_TRUE(b.inside(Vec3(0, 0, 0)));
  EXPECT_TRUE(b.inside(Vec3(-0.02, 0, 0.015)));
  EXPECT_TRUE(b.inside(Vec3(0.02, 0, 0.015)));
  EXPECT_FALSE(b.inside(Vec3(0, 0, 0.01)));  // between the branches
  EXPECT_FALSE(b.inside(Vec3(0, 0, 0.015)));
  EXPECT_TRUE(b.inside(Vec3(0, 0, 0.002)));  // still one piece just above the first slice
  const TriangleMesh m = b.toMesh(0.001);
  EXPECT_EQ(pom::test::orientedClosedDefect(m), "");
  EXPECT_EQ(pom::test::eulerCharacteristic(m), 2);  // one connected, genus-0 surface
  EXPECT_GT(b.volume(), 0.0);
  EXPECT_NEAR(b.volume(), polygonisedVolume(m), 0.03 * b.volume());
}

TEST(ContourStack, HolesByEvenOddAndByOrientation) {
  std::vector<std::vector<Vec3>> same_orientation, opposite;
  for (int k = 0; k < 5; ++k) {
    const Vec3 c(0, 0, 0.004 * k);
    same_orientation.push_back(circle(c, 0.03, 120));
    same_orientation.push_back(circle(c, 0.015, 120));
    opposite.push_back(circle(c, 0.03, 120));
    opposite.push_back(circle(c, 0.015, 120, /*ccw=*/false));
  }
  const double ring =
      120 / (2 * kPi) * std::sin(2 * kPi / 120) * kPi * (0.03 * 0.03 - 0.015 * 0.015);
  const double disk = 120 / (2 * kPi) * std::sin(2 * kPi / 120) * kPi * 0.03 * 0.03;
  {
    const ContourBoundary b(ContourStack::fromPolygons(same_orientation));  // even-odd default
    EXPECT_FALSE(b.inside(Vec3(0, 0, 0.008)));
    EXPECT_TRUE(b.inside(Vec3(0.022, 0, 0.008)));
    EXPECT_NEAR(b.stack().sliceArea(2), ring, 1e-12);
    EXPECT_NEAR(b.stack().planimetricVolume(), ring * 0.02, 1e-12);
    const TriangleMesh m = b.toMesh(0.001);
    EXPECT_EQ(pom::test::orientedClosedDefect(m), "");
    EXPECT_EQ(pom::test::eulerCharacteristic(m), 0);  // a thick tube: genus 1
    EXPECT_NEAR(b.volume(), ring * 0.02, 0.02 * ring * 0.02);
  }
  ContourStackOptions winding;
  winding.hole_rule = HoleRule::kNonzeroWinding;
  {
    const ContourBoundary b(ContourStack::fromPolygons(same_orientation, winding));
    EXPECT_TRUE(b.inside(Vec3(0, 0, 0.008)));  // winding 2: no hole
    const ContourBoundary h(ContourStack::fromPolygons(opposite, winding));
    EXPECT_FALSE(h.inside(Vec3(0, 0, 0.008)));  // clockwise inner contour: a hole
    EXPECT_TRUE(h.inside(Vec3(0.022, 0, 0.008)));
    EXPECT_NEAR(h.stack().sliceArea(0), ring, 1e-12);
    EXPECT_NEAR(b.stack().sliceArea(0), disk + (disk - ring), 1e-12);
  }
}

TEST(ContourStack, CacheAgreesWithExactEvaluation) {
  const auto polys = sphereContours(0.05, 0.005, 48);
  ContourBoundaryOptions exact_opts;
  exact_opts.cache_cells = 0;
  const ContourBoundary cached(ContourStack::fromPolygons(polys));
  const ContourBoundary exact(ContourStack::fromPolygons(polys), exact_opts);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.07, 0.07);
  const double cell = 0.1 / 96;
  for (int i = 0; i < 3000; ++i) {
    const Vec3 p(u(rng), u(rng), u(rng));
    const double a = cached.signedDistance(p), e = exact.signedDistance(p);
    // The sign (inside test, zero set) never depends on the cache; values within sqrt(2) cells.
    EXPECT_EQ(cached.inside(p), exact.inside(p)) << p.transpose();
    EXPECT_EQ(a < 0, e < 0) << p.transpose();
    EXPECT_NEAR(a, e, 1.5 * cell) << p.transpose();
  }
}

TEST(ContourStack, ClosestPointAndNormal) {
  const ContourBoundary b(ContourStack::fromPolygons(sphereContours(0.05, 0.005, 64)));
  // Reference: brute force over the vertices of a fine polygonisation (vertices within
  // ~0.1 mm of the surface, spaced <= 1 mm).
  const TriangleMesh m = b.toMesh(0.001);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.06, 0.06);
  int nearest = 0, near_surface = 0;
  for (int i = 0; i < 200; ++i) {
    const Vec3 p(u(rng), u(rng), u(rng));
    Vec3 c, n;
    b.closestPoint(p, &c, &n);
    EXPECT_NEAR(b.signedDistance(c), 0.0, 1e-9);
    EXPECT_NEAR(n.norm(), 1.0, 1e-9);
    double bf = 1e300;
    for (const Vec3& v : m.vertices) bf = std::min(bf, (v - p).norm());
    EXPECT_GT((p - c).norm(), bf - 1e-3) << p.transpose();  // never nearer than the surface
    // The foot search is local: it can stop at a crease (the rim of a cap) that is not the
    // nearest point; count how often.
    if ((p - c).norm() < bf + 1e-3) ++nearest;
    // The distance is first-order accurate near the surface.
    const double sd = b.signedDistance(p);
    if (std::abs(sd) < 0.003) {
      ++near_surface;
      // Never above the distance (beyond the reference's error); below it by up to half where
      // the cross-section changes fast between slices (the poles of this stack).
      EXPECT_LE(std::abs(sd), bf + 1e-3) << p.transpose();
      EXPECT_GE(std::abs(sd), 0.45 * bf - 1e-3) << p.transpose();
    }
  }
  std::printf("closest point is the nearest for %d / 200 random points; %d near the surface\n",
              nearest, near_surface);
  EXPECT_GE(nearest, 180);
  EXPECT_GT(near_surface, 10);
}

TEST(ContourStack, ArbitraryAxisAndSliceOrder) {
  // The sphere stack along x gives the same volume as along z; slices in any order.
  auto polys = sphereContours(0.05, 0.005, 48);
  std::vector<std::vector<Vec3>> along_x;
  for (auto it = polys.rbegin(); it != polys.rend(); ++it) {
    std::vector<Vec3> q;
    for (const Vec3& p : *it) q.emplace_back(p.z(), p.x(), p.y());
    along_x.push_back(q);
  }
  ContourStackOptions ox;
  ox.axis = Vec3::UnitX();
  const ContourStack sx = ContourStack::fromPolygons(along_x, ox);
  const ContourStack sz = ContourStack::fromPolygons(polys);
  EXPECT_NEAR(sx.planimetricVolume(), sz.planimetricVolume(), 1e-15);
  const ContourBoundary bx(sx);
  EXPECT_TRUE(bx.inside(Vec3(0.047, 0, 0)));
  EXPECT_FALSE(bx.inside(Vec3(0, 0.047, 0.03)));
  EXPECT_THROW(ContourStack::fromPolygons(along_x), InvalidArgument);  // not perpendicular to z
}

TEST(ContourStack, SelfIntersectingAndCrossingContoursAreRefused) {
  // A bow tie.
  const std::string bow =
      defectOf({{Vec3(0, 0, 0), Vec3(0.02, 0.01, 0), Vec3(0.02, 0, 0), Vec3(0, 0.004, 0)},
                circle(Vec3(0, 0, 0.003), 0.01, 16)});
  EXPECT_NE(bow.find("slice 0"), std::string::npos) << bow;
  EXPECT_NE(bow.find("segment"), std::string::npos) << bow;
  EXPECT_NE(bow.find("crosses itself"), std::string::npos) << bow;
  // Two overlapping circles on one slice.
  const std::string cross =
      defectOf({circle(Vec3(0, 0, 0), 0.01, 32), circle(Vec3(0.015, 0, 0), 0.01, 32),
                circle(Vec3(0, 0, 0.003), 0.01, 16)});
  EXPECT_NE(cross.find("crosses contour"), std::string::npos) << cross;
  // A spike folding back on itself.
  const std::string spike =
      defectOf({{Vec3(0, 0, 0), Vec3(0.02, 0, 0), Vec3(0.01, 0, 0), Vec3(0.01, 0.01, 0)},
                circle(Vec3(0, 0, 0.003), 0.01, 16)});
  EXPECT_FALSE(spike.empty());
  // A clean square is fine.
  EXPECT_EQ(defectOf({{Vec3(0, 0, 0), Vec3(0.01, 0, 0), Vec3(0.01, 0.01, 0), Vec3(0, 0.01, 0)},
                      circle(Vec3(0, 0, 0.003), 0.01, 16)}),
            "");
}

TEST(ContourStack, BadInputIsRefused) {
  const auto c = circle(Vec3(0, 0, 0), 0.01, 16);
  auto nan = c;
  nan[3].x() = std::nan("");
  EXPECT_THROW(ContourStack::fromPolygons({nan, circle(Vec3(0, 0, 1e-3), 0.01, 16)}),
               InvalidArgument);
  EXPECT_THROW(ContourStack::fromPolygons({{Vec3(0, 0, 0), Vec3(1e-3, 0, 0), Vec3(0, 0, 0)}}),
               InvalidArgument);  // 2 distinct points
  EXPECT_THROW(ContourStack::fromPolygons({{Vec3(0, 0, 0), Vec3(1e-3, 0, 0), Vec3(2e-3, 0, 0)}}),
               InvalidArgument);  // zero area
  auto tilted = c;
  tilted[5].z() = 1e-3;
  EXPECT_THROW(ContourStack::fromPolygons({tilted}), InvalidArgument);  // not planar
  EXPECT_THROW(ContourStack::fromPolygons({}), InvalidArgument);
  EXPECT_THROW(ContourStack::fromPolygons({c}), InvalidArgument);  // one slice, no thickness
  ContourStackOptions thick;
  thick.single_slice_thickness = 0.004;
  const ContourStack one = ContourStack::fromPolygons({c}, thick);
  EXPECT_NEAR(one.planimetricVolume(), one.sliceArea(0) * 0.004, 1e-15);
  const ContourBoundary b(one);
  EXPECT_TRUE(b.inside(Vec3(0, 0, 0.0019)));
  EXPECT_FALSE(b.inside(Vec3(0, 0, 0.0021)));
  ContourStackOptions bad;
  bad.axis = Vec3::Zero();
  EXPECT_THROW(ContourStack::fromPolygons({c}, bad), InvalidArgument);
  ContourStackOptions few;
  few.max_points = 10;
  EXPECT_THROW(ContourStack::fromPolygons({c}, few), LimitExceeded);
  ContourBoundaryOptions bo;
  bo.volume_cells = 2;
  EXPECT_THROW(ContourBoundary(one, bo), InvalidArgument);
  EXPECT_THROW(b.toMesh(-1.0), InvalidArgument);
}

TEST(ContourStack, SlicingABoundaryGivesClosedNonCrossingContours) {
  const ImplicitSphere sphere(0.05, Isometry3(Eigen::Translation3d(0.01, 0.02, 0.1)));
  std::vector<double> w;
  for (int k = 0; k < 20; ++k) w.push_back(0.1 - 0.05 + (k + 0.5) * 0.005);
  const double cell = 0.001;
  const auto polys = sliceBoundary(sphere, w, cell);
  ASSERT_EQ(polys.size(), 20u);
  const ContourStack stack = ContourStack::fromPolygons(polys);  // would throw on crossings
  ASSERT_EQ(stack.slices().size(), 20u);
  for (std::size_t k = 0; k < 20; ++k) {
    const double z = w[k] - 0.1, r2 = 0.05 * 0.05 - z * z;
    // In the plane the field is sqrt(rho^2 + z^2) - R: f' = r / R, f'' <= 1 / R; linear
    // interpolation on an edge of length <= sqrt(2) cell puts the crossing within
    // f'' L^2 / (8 f') = cell^2 / (4 r) of the circle. The polygon's area is below the disk by
    // O(cell^2): 2 % is generous at r >= 0.0156 m.
    EXPECT_NEAR(stack.sliceArea(k), kPi * r2, 0.02 * kPi * r2) << k;
    EXPECT_NEAR(stack.slices()[k].w, w[k], 1e-12);
    for (const Vec2& p : stack.slices()[k].polygons[0]) {
      EXPECT_NEAR((p - Vec2(0.01, 0.02)).norm(), std::sqrt(r2),
                  cell * cell / (4 * std::sqrt(r2)) * 1.05);
    }
  }
  // A torus section through its axis plane has a hole: outer CCW, inner CW.
  const ImplicitTorus torus(0.06, 0.02);
  const auto rings = sliceBoundary(torus, {0.0}, 0.001);
  ASSERT_EQ(rings.size(), 2u);
  ContourStackOptions thick;
  thick.single_slice_thickness = 0.001;
  const ContourStack s0 = ContourStack::fromPolygons(rings, thick);
  const double ring = kPi * (0.08 * 0.08 - 0.04 * 0.04);
  EXPECT_NEAR(s0.sliceArea(0), ring, 0.01 * ring);
  thick.hole_rule = HoleRule::kNonzeroWinding;
  EXPECT_NEAR(ContourStack::fromPolygons(rings, thick).sliceArea(0), ring, 0.01 * ring);
  // Planes missing the object give nothing; bad cells are refused.
  EXPECT_TRUE(sliceBoundary(torus, {0.5}, 0.001).empty());
  EXPECT_THROW(sliceBoundary(torus, {0.0}, 0.0), InvalidArgument);
  EXPECT_THROW(sliceBoundary(torus, {0.0}, 1e-7), LimitExceeded);
}

TEST(ContourStack, AcceleratedSliceDistanceEqualsBruteForce) {
  // Branches, nested holes (an island inside a hole), both rules, concave outlines.
  std::vector<std::vector<Vec3>> polys = {
      circle(Vec3(0, 0, 0), 0.03, 200), circle(Vec3(0, 0, 0), 0.02, 150, false),
      circle(Vec3(0, 0, 0), 0.008, 60), circle(Vec3(0.05, 0.01, 0), 0.01, 7)};
  std::vector<Vec3> star;
  for (int i = 0; i < 40; ++i) {
    const double a = 2 * kPi * i / 40, r = (i % 2 ? 0.012 : 0.025);
    star.push_back(Vec3(r * std::cos(a), r * std::sin(a), 0.004));
  }
  polys.push_back(star);
  for (HoleRule rule : {HoleRule::kEvenOdd, HoleRule::kNonzeroWinding}) {
    ContourStackOptions o;
    o.hole_rule = rule;
    const ContourStack stack = ContourStack::fromPolygons(polys, o);
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-0.08, 0.08);
    for (std::size_t k = 0; k < stack.slices().size(); ++k) {
      for (int i = 0; i < 4000; ++i) {
        // Half the points near the contours, where the side logic matters.
        Vec2 p(u(rng), u(rng));
        if (i % 2) {
          const auto& poly = stack.slices()[k].polygons[i % stack.slices()[k].polygons.size()];
          p = poly[i % poly.size()] + 1e-3 * Vec2(u(rng), u(rng));
        }
        EXPECT_NEAR(stack.sliceSignedDistance(k, p), stack.sliceSignedDistanceBruteForce(k, p),
                    1e-15)
            << "slice " << k << " at " << p.transpose();
      }
    }
  }
}

namespace {

/// A keyhole contour as planning systems write a region with holes: the outer boundary, and at
/// each attachment index a zero-width cut to the hole's first point, the hole (its points in
/// the given order, back to its first point) and the cut back to the outer boundary.
std::vector<Vec3> keyhole(const std::vector<Vec3>& outer,
                          const std::vector<std::pair<int, std::vector<Vec3>>>& holes,
                          double cut_noise = 0.0) {
  std::vector<Vec3> out;
  for (int i = 0; i < static_cast<int>(outer.size()); ++i) {
    out.push_back(outer[i]);
    for (const auto& [at, hole] : holes) {
      if (at != i) continue;
      out.insert(out.end(), hole.begin(), hole.end());
      out.push_back(hole.front() + Vec3(cut_noise, -cut_noise, 0));
      out.push_back(outer[i] + Vec3(-cut_noise, cut_noise, 0));
    }
  }
  return out;
}

std::vector<Vec3> square(double x0, double y0, double side, double z, bool ccw = true) {
  std::vector<Vec3> p = {
      {x0, y0, z}, {x0 + side, y0, z}, {x0 + side, y0 + side, z}, {x0, y0 + side, z}};
  if (!ccw) std::reverse(p.begin(), p.end());
  return p;
}

/// The accelerated slice distance equals the brute force one at random points of every slice.
void expectFastDistanceIsExact(const ContourStack& stack) {
  std::mt19937 rng(7);
  const Aabb box = stack.stackBounds();
  std::uniform_real_distribution<double> u(box.min.x() - 0.005, box.max.x() + 0.005);
  std::uniform_real_distribution<double> v(box.min.y() - 0.005, box.max.y() + 0.005);
  for (std::size_t k = 0; k < stack.slices().size(); ++k) {
    for (int i = 0; i < 400; ++i) {
      const Vec2 q(u(rng), v(rng));
      EXPECT_NEAR(stack.sliceSignedDistance(k, q), stack.sliceSignedDistanceBruteForce(k, q), 1e-12)
          << "slice " << k << " at " << q.transpose();
    }
  }
}

}  // namespace

TEST(ContourStack, KeyholeRingEqualsTwoContourRing) {
  std::vector<std::vector<Vec3>> two, key, noisy;
  for (int k = 0; k < 5; ++k) {
    const Vec3 c(0, 0, 0.004 * k);
    const auto outer = circle(c, 0.03, 120), inner = circle(c, 0.015, 120, /*ccw=*/false);
    two.push_back(outer);
    two.push_back(inner);
    key.push_back(keyhole(outer, {{7 * k, inner}}));
    noisy.push_back(keyhole(outer, {{7 * k, inner}}, 3e-6));  // 3 um apart, within 0.02 mm
  }
  const ContourBoundary b2(ContourStack::fromPolygons(two));
  const TriangleMesh m2 = b2.toMesh(0.0015);
  EXPECT_EQ(pom::test::eulerCharacteristic(m2), 0);
  for (const auto* polys : {&key, &noisy}) {
    for (const HoleRule rule : {HoleRule::kEvenOdd, HoleRule::kNonzeroWinding}) {
      ContourStackOptions o;
      o.hole_rule = rule;
      const ContourBoundary bk(ContourStack::fromPolygons(*polys, o));
      ASSERT_EQ(bk.stack().slices().size(), 5u);
      for (std::size_t k = 0; k < 5; ++k) {
        EXPECT_EQ(bk.stack().slices()[k].polygons.size(), 2u);  // outer boundary + hole
        // Exact for the exact cut; the noisy cut keeps its shifted ends (3 um off the circle).
        EXPECT_NEAR(bk.stack().sliceArea(k), b2.stack().sliceArea(k),
                    (polys == &key ? 1e-12 : 1e-5) * b2.stack().sliceArea(k));
      }
      EXPECT_FALSE(bk.inside(Vec3(0, 0, 0.008)));
      EXPECT_TRUE(bk.inside(Vec3(0.022, 0, 0.008)));
      if (polys != &key) continue;  // the surface of the exact keyhole form
      const TriangleMesh mk = bk.toMesh(0.0015);
      EXPECT_EQ(pom::test::orientedClosedDefect(mk), "");
      EXPECT_EQ(pom::test::eulerCharacteristic(mk), 0);  // genus 1, as the two-contour form
      EXPECT_NEAR(polygonisedVolume(mk), polygonisedVolume(m2), 0.005 * polygonisedVolume(m2));
    }
  }
  // The cut tolerance off: the keyhole is refused, the cut named as a self-contact.
  ContourStackOptions off;
  off.cut_tolerance = 0.0;
  EXPECT_THROW(ContourStack::fromPolygons(key, off), MeshDefect);
}

TEST(ContourStack, KeyholeWithTwoHoles) {
  std::vector<std::vector<Vec3>> two, key;
  const double R = 0.04, r = 0.01;
  for (int k = 0; k < 4; ++k) {
    const double z = 0.003 * k;
    const auto outer = circle(Vec3(0, 0, z), R, 160);
    // Holes started at their point nearest to the attachment (angle 0 and pi of the outer).
    auto right = circle(Vec3(0.02, 0, z), r, 60, false),
         left = circle(Vec3(-0.02, 0, z), r, 60, false);
    std::rotate(left.begin(), left.begin() + 30, left.end());
    key.push_back(keyhole(outer, {{0, right}, {80, left}}));
    two.push_back(outer);
    two.push_back(right);
    two.push_back(left);
  }
  const ContourStack sk = ContourStack::fromPolygons(key), s3 = ContourStack::fromPolygons(two);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(sk.slices()[k].polygons.size(), 3u);
    EXPECT_NEAR(sk.sliceArea(k), s3.sliceArea(k), 1e-6 * s3.sliceArea(k));
  }
  const ContourBoundary b(sk);
  EXPECT_FALSE(b.inside(Vec3(0.02, 0, 0.004)));
  EXPECT_FALSE(b.inside(Vec3(-0.02, 0, 0.004)));
  EXPECT_TRUE(b.inside(Vec3(0, 0, 0.004)));
  const TriangleMesh m = b.toMesh(0.001);
  EXPECT_EQ(pom::test::orientedClosedDefect(m), "");
  EXPECT_EQ(pom::test::eulerCharacteristic(m), -2);  // genus 2
  expectFastDistanceIsExact(sk);
}

TEST(ContourStack, CutsWithSeveralPointsAndSpikesCancel) {
  const double s = 0.02;
  std::vector<std::vector<Vec3>> two, drawn;
  for (int k = 0; k < 3; ++k) {
    const double z = 0.002 * k;
    const auto outer = square(0, 0, s, z);
    const std::vector<Vec3> hole = {{0.25 * s, 0.25 * s, z},
                                    {0.25 * s, 0.75 * s, z},
                                    {0.75 * s, 0.75 * s, z},
                                    {0.75 * s, 0.25 * s, z}};  // cw
    two.push_back(outer);
    two.push_back(hole);
    // The cut from (0, 0) to the hole's corner (0.25 s, 0.25 s) through a midpoint, and a spike
    // out of the outer boundary's top side.
    const Vec3 mid(0.125 * s, 0.125 * s, z);
    std::vector<Vec3> p = {outer[0], mid};
    p.insert(p.end(), hole.begin(), hole.end());
    p.insert(p.end(), {hole[0], mid, outer[0], outer[1], outer[2], Vec3(0.5 * s, s, z),
                       Vec3(0.5 * s, 1.5 * s, z), Vec3(0.5 * s, s, z), outer[3]});
    drawn.push_back(p);
  }
  const ContourStack a = ContourStack::fromPolygons(two), b = ContourStack::fromPolygons(drawn);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(b.slices()[k].polygons.size(), 2u);
    EXPECT_NEAR(b.sliceArea(k), a.sliceArea(k), 1e-15);
  }
  expectFastDistanceIsExact(b);
}

TEST(ContourStack, FigureEightIsRefusedWithItsPlace) {
  // Lemniscate of Gerono x = a sin t, y = a sin t cos t: one contour crossing itself at (0, 0).
  // With an odd number of points the crossing lies inside two segments; with an even number it
  // is a vertex visited twice, the two passes crossing there.
  for (const int n : {63, 64}) {
    std::vector<std::vector<Vec3>> polys;
    for (int k = 0; k < 3; ++k) {
      std::vector<Vec3> p;
      for (int i = 0; i < n; ++i) {
        const double t = 2 * kPi * (i + (n % 2 ? 0.25 : 0.0)) / n;
        p.emplace_back(0.1 + 0.03 * std::sin(t), 0.2 + 0.03 * std::sin(t) * std::cos(t),
                       0.01 + 0.003 * k);
      }
      polys.push_back(p);
    }
    const std::string what = defectOf(polys);
    ASSERT_NE(what.find("crosses itself"), std::string::npos) << what;
    EXPECT_NE(what.find("slice 0 (w = 0.01 m)"), std::string::npos) << what;
    const auto at = what.find("near (");
    ASSERT_NE(at, std::string::npos) << what;
    double x = 0, y = 0, z = 0;
    ASSERT_EQ(std::sscanf(what.c_str() + at, "near (%lf, %lf, %lf)", &x, &y, &z), 3) << what;
    EXPECT_NEAR(x, 0.1, 1e-4) << what;  // the chords pass within O(h^3) of the crossing
    EXPECT_NEAR(y, 0.2, 1e-4) << what;
    EXPECT_NEAR(z, 0.01, 1e-12) << what;
  }
}

TEST(ContourStack, TouchingContoursByTheRule) {
  const double s = 0.01;
  // Two lobes sharing a corner point: kept apart, the region is their union.
  std::vector<std::vector<Vec3>> corner, tee, edge, edge_cw;
  for (int k = 0; k < 3; ++k) {
    const double z = 0.002 * k;
    corner.push_back(square(0, 0, s, z));
    corner.push_back(square(s, s, s, z));
    // A vertex of one on the side of the other.
    tee.push_back(square(0, 0, s, z));
    tee.push_back({{s, 0.5 * s, z}, {2 * s, 0, z}, {2 * s, s, z}});
    // Sharing a side: merged into one contour.
    edge.push_back(square(0, 0, s, z));
    edge.push_back(square(s, 0, s, z));
    edge_cw.push_back(square(0, 0, s, z));
    edge_cw.push_back(square(s, 0, s, z, /*ccw=*/false));
  }
  {
    const ContourStack st = ContourStack::fromPolygons(corner);
    EXPECT_EQ(st.slices()[0].polygons.size(), 2u);
    EXPECT_NEAR(st.sliceArea(1), 2 * s * s, 1e-15);
    const ContourBoundary b(st);
    EXPECT_TRUE(b.inside(Vec3(0.5 * s, 0.5 * s, 0.002)));
    EXPECT_TRUE(b.inside(Vec3(1.5 * s, 1.5 * s, 0.002)));
    EXPECT_FALSE(b.inside(Vec3(1.5 * s, 0.5 * s, 0.002)));
    EXPECT_NEAR(b.stack().planimetricVolume(), 2 * s * s * 0.006, 1e-15);
    expectFastDistanceIsExact(st);
  }
  {
    const ContourStack st = ContourStack::fromPolygons(tee);
    EXPECT_NEAR(st.sliceArea(0), s * s + 0.5 * s * s, 1e-15);
    expectFastDistanceIsExact(st);
  }
  for (const auto* polys : {&edge, &edge_cw}) {
    const ContourStack st = ContourStack::fromPolygons(*polys);
    ASSERT_EQ(st.slices()[0].polygons.size(), 1u);
    EXPECT_EQ(st.slices()[0].polygons[0].size(), 6u);  // the shared side gone, its ends kept
    EXPECT_NEAR(st.sliceArea(0), 2 * s * s, 1e-15);
    const ContourBoundary b(st);
    // No wall along the shared side: the distance there is the distance to the outer boundary.
    EXPECT_NEAR(b.stack().sliceSignedDistance(1, Vec2(s, 0.5 * s)), -0.5 * s, 1e-12);
    expectFastDistanceIsExact(st);
  }
  // With the orientation rule a side shared in the same direction is not a cut: refused.
  ContourStackOptions winding;
  winding.hole_rule = HoleRule::kNonzeroWinding;
  EXPECT_NO_THROW(ContourStack::fromPolygons(edge, winding));
  EXPECT_THROW(ContourStack::fromPolygons(edge_cw, winding), MeshDefect);
  // Lobes that overlap are still refused.
  std::vector<std::vector<Vec3>> overlap = {square(0, 0, s, 0), square(0.9 * s, 0.2 * s, s, 0),
                                            square(0, 0, s, 0.002)};
  EXPECT_NE(defectOf(overlap).find("crosses contour"), std::string::npos);
}
