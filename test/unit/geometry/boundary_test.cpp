// The Boundary interface: its default inside() and sampleSurface(), and the contract every
// implementation keeps (signed distance, inside, closest point and normal, bounds, volume, area),
// checked on implicit shapes, a posed boundary and a mesh against closed forms and brute force
// (every triangle's closest point, the exact winding number, Monte Carlo volumes).
#include "particle_organ_model/core/geometry/boundary.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "particle_organ_model/core/geometry/bvh.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"
#include "particle_organ_model/core/recon/organ_builder.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

using namespace particle_organ_model::core;

namespace {

/// The exact sphere, displayed as a coarse icosphere (level 2, edges of about 0.3 r): the
/// default sampleSurface() samples the display mesh and projects onto the true surface.
class AnalyticSphere : public Boundary {
 public:
  AnalyticSphere(const Vec3& c, double r) : c_(c), r_(r) {}
  double signedDistance(const Vec3& p) const override { return (p - c_).norm() - r_; }
  void closestPoint(const Vec3& p, Vec3* closest, Vec3* normal) const override {
    *normal = (p - c_).normalized();
    *closest = c_ + r_ * *normal;
  }
  Aabb bounds() const override {
    Aabb b;
    b.extend(c_ - Vec3::Constant(r_));
    b.extend(c_ + Vec3::Constant(r_));
    return b;
  }
  double volume() const override { return 4.0 / 3.0 * M_PI * r_ * r_ * r_; }
  double area() const override { return 4.0 * M_PI * r_ * r_; }
  TriangleMesh toMesh(double) const override { return makeIcosphere(r_, 2, c_); }
  std::string describe() const override { return "analytic sphere"; }

 private:
  Vec3 c_;
  double r_;
};

/// The axis-aligned box [lo, hi], displayed as its 12 triangles.
class AnalyticBox : public Boundary {
 public:
  AnalyticBox(const Vec3& lo, const Vec3& hi) : lo_(lo), hi_(hi) {}
  double signedDistance(const Vec3& p) const override {
    const Vec3 h = 0.5 * (hi_ - lo_);
    const Vec3 q = (p - 0.5 * (lo_ + hi_)).cwiseAbs() - h;
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
  }
  void closestPoint(const Vec3& p, Vec3* closest, Vec3* normal) const override {
    const Vec3 clamped = p.cwiseMax(lo_).cwiseMin(hi_);
    if (clamped != p || signedDistance(p) == 0.0) {  // outside or on the surface
      *closest = clamped;
      *normal = p == clamped ? faceNormal(p) : Vec3((p - clamped).normalized());
      return;
    }
    *closest = p;  // inside: the nearest face
    int axis = 0, side = 0;
    double best = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
      if (p[a] - lo_[a] < best) best = p[a] - lo_[a], axis = a, side = 0;
      if (hi_[a] - p[a] < best) best = hi_[a] - p[a], axis = a, side = 1;
    }
    (*closest)[axis] = side ? hi_[axis] : lo_[axis];
    *normal = Vec3::Zero();
    (*normal)[axis] = side ? 1.0 : -1.0;
  }
  Aabb bounds() const override {
    Aabb b;
    b.extend(lo_);
    b.extend(hi_);
    return b;
  }
  double volume() const override { return (hi_ - lo_).prod(); }
  double area() const override {
    const Vec3 e = hi_ - lo_;
    return 2.0 * (e.x() * e.y() + e.y() * e.z() + e.z() * e.x());
  }
  TriangleMesh toMesh(double) const override { return makeBox(lo_, hi_, 1); }
  std::string describe() const override { return "analytic box"; }

 private:
  Vec3 faceNormal(const Vec3& p) const {
    for (int a = 0; a < 3; ++a) {
      if (p[a] == lo_[a]) return -Vec3::Unit(a);
      if (p[a] == hi_[a]) return Vec3::Unit(a);
    }
    return Vec3::UnitX();
  }
  Vec3 lo_, hi_;
};

/// A boundary whose display mesh is empty.
class NoMesh : public AnalyticSphere {
 public:
  NoMesh() : AnalyticSphere(Vec3::Zero(), 1.0) {}
  TriangleMesh toMesh(double) const override { return {}; }
};

TEST(Boundary, DefaultInsideIsTheSignOfTheDistance) {
  const AnalyticSphere s(Vec3(0.1, 0, 0), 0.02);
  EXPECT_TRUE(s.inside(Vec3(0.1, 0, 0)));
  EXPECT_TRUE(s.inside(Vec3(0.119, 0, 0)));
  EXPECT_FALSE(s.inside(Vec3(0.121, 0, 0)));
  EXPECT_FALSE(s.inside(Vec3(0.1, 0.02, 0)));  // on the surface: distance 0 is not inside
}

TEST(Boundary, SampleSurfaceProjectsOntoTheTrueSurfaceDeterministically) {
  const Vec3 c(0.01, -0.02, 0.2);
  const double r = 0.03;
  const AnalyticSphere s(c, r);
  const std::vector<Vec3> a = s.sampleSurface(4000, 7);
  ASSERT_EQ(4000u, a.size());
  Vec3 mean = Vec3::Zero();
  std::size_t upper = 0;
  for (const Vec3& p : a) {
    // On the sphere, not on the level-2 icosphere it was drawn from (up to 2.5 % inside it).
    EXPECT_NEAR(r, (p - c).norm(), 1e-15);
    mean += p / static_cast<double>(a.size());
    upper += p.z() > c.z();
  }
  // Uniform on the sphere: each coordinate has variance r^2 / 3 and the mean's standard error is
  // r / sqrt(3 N) = 2.7e-4 m; a hemisphere holds N / 2 +- sqrt(N) / 2 = 32.
  EXPECT_LT((mean - c).norm(), 5.0 * r / std::sqrt(3.0 * a.size()));
  EXPECT_NEAR(2000.0, static_cast<double>(upper), 5.0 * 32.0);
  EXPECT_EQ(a, s.sampleSurface(4000, 7));
  EXPECT_NE(a, s.sampleSurface(4000, 8));
  EXPECT_TRUE(s.sampleSurface(0, 7).empty());
  EXPECT_TRUE(NoMesh().sampleSurface(100, 7).empty());
}

TEST(Boundary, SampleSurfaceIsAreaWeighted) {
  // Faces of areas 6, 3 and 2 (x 2 each): the expected fractions are 6/22, 3/22 and 2/22 per
  // face, with binomial standard errors sqrt(N p (1 - p)).
  const Vec3 lo(0, 0, 0), hi(0.01, 0.02, 0.03);
  const AnalyticBox box(lo, hi);
  const std::size_t n = 22000;
  const std::vector<Vec3> pts = box.sampleSurface(n, 3);
  ASSERT_EQ(n, pts.size());
  std::array<std::size_t, 6> counts{};  // -x, +x, -y, +y, -z, +z
  for (const Vec3& p : pts) {
    int face = -1;
    for (int a = 0; a < 3; ++a) {
      if (std::abs(p[a] - lo[a]) < 1e-15) face = 2 * a;
      if (std::abs(p[a] - hi[a]) < 1e-15) face = 2 * a + 1;
    }
    ASSERT_GE(face, 0) << p.transpose() << " is not on a face";
    ++counts[face];
  }
  const double area[3] = {0.02 * 0.03, 0.01 * 0.03, 0.01 * 0.02};  // faces normal to x, y, z
  const double total = 2.0 * (area[0] + area[1] + area[2]);
  for (int f = 0; f < 6; ++f) {
    const double p = area[f / 2] / total;
    EXPECT_NEAR(n * p, static_cast<double>(counts[f]), 5.0 * std::sqrt(n * p * (1 - p)))
        << "face " << f;
  }
}

/// One implementation under test with its reference signed distance.
struct Case {
  std::string name;
  BoundaryPtr boundary;
  std::function<double(const Vec3&)> reference;  ///< brute force or closed form
  Aabb bounds;                                   ///< closed form
  double volume, area;                           ///< closed form (of the polyhedron for a mesh)
  bool smooth;  ///< p - closest = sd * normal for every p off the surface
};

double boxDistance(const Vec3& q, const Vec3& half) {
  const Vec3 d = q.cwiseAbs() - half;
  return d.cwiseMax(0.0).norm() + std::min(d.maxCoeff(), 0.0);
}

Aabb rotatedBoxBounds(const Isometry3& pose, const Vec3& half) {
  const Vec3 e = pose.linear().cwiseAbs() * half;
  Aabb b;
  b.extend(pose.translation() - e);
  b.extend(pose.translation() + e);
  return b;
}

std::vector<Case> cases() {
  std::vector<Case> out;
  {
    const Vec3 c(0.01, 0.02, -0.01);
    const double r = 0.03;
    Aabb b;
    b.extend(c - Vec3::Constant(r));
    b.extend(c + Vec3::Constant(r));
    out.push_back({"implicit sphere", parseShape("sphere:r=0.03,center=0.01;0.02;-0.01"),
                   [c, r](const Vec3& p) { return (p - c).norm() - r; }, b,
                   4.0 / 3.0 * M_PI * r * r * r, 4.0 * M_PI * r * r, true});
  }
  const Vec3 half(0.02, 0.01, 0.03);
  Isometry3 pose = Isometry3::Identity();
  pose.linear() = Eigen::AngleAxisd(30.0 * M_PI / 180.0, Vec3::UnitZ()).toRotationMatrix();
  pose.translation() = Vec3(0.05, -0.02, 0.1);
  const Isometry3 inv = pose.inverse();
  const double box_volume = 8.0 * half.prod();
  const double box_area = 8.0 * (half.x() * half.y() + half.y() * half.z() + half.z() * half.x());
  out.push_back({"implicit box, rotated",
                 parseShape("box:x=0.04,y=0.02,z=0.06,center=0.05;-0.02;0.1,"
                            "axis=0;0;1,angle_deg=30"),
                 [inv, half](const Vec3& p) { return boxDistance(inv * p, half); },
                 rotatedBoxBounds(pose, half), box_volume, box_area, false});
  out.push_back({"posed boundary",
                 std::make_shared<PosedBoundary>(parseShape("box:x=0.04,y=0.02,z=0.06"), pose),
                 [inv, half](const Vec3& p) { return boxDistance(inv * p, half); },
                 rotatedBoxBounds(pose, half), box_volume, box_area, false});
  {
    TriangleMesh m = makeIcosphere(0.03, 3, Vec3(0.01, 0.0, 0.02));
    transformVertices(&m, pose);
    const auto boundary = std::make_shared<MeshBoundary>(m, "icosphere");
    auto brute = [m](const Vec3& p) {
      double d2 = std::numeric_limits<double>::infinity();
      for (const Triangle& t : m.triangles) {
        const Vec3 q =
            closestPointOnTriangle(p, m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]);
        d2 = std::min(d2, (p - q).squaredNorm());
      }
      return (windingNumberBruteForce(m, p) > 0.5 ? -1.0 : 1.0) * std::sqrt(d2);
    };
    out.push_back({"mesh (icosphere, posed)", boundary, brute, boundingBox(m), signedVolume(m),
                   surfaceArea(m), false});
  }
  return out;
}

TEST(Boundary, EveryImplementationKeepsTheContract) {
  for (const Case& k : cases()) {
    SCOPED_TRACE(k.name);
    const Boundary& b = *k.boundary;
    // Bounds, volume and area against their closed forms.
    EXPECT_LT((b.bounds().min - k.bounds.min).norm(), 1e-12);
    EXPECT_LT((b.bounds().max - k.bounds.max).norm(), 1e-12);
    EXPECT_NEAR(k.volume, b.volume(), 1e-9 * k.volume);
    EXPECT_NEAR(k.area, b.area(), 1e-9 * k.area);
    // Signed distance, inside and the closest point at random points around the shape.
    Aabb box = k.bounds;
    const Vec3 grow = 0.3 * box.size();
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 300; ++i) {
      const Vec3 p =
          box.min - grow + (box.size() + 2.0 * grow).cwiseProduct(Vec3(u(rng), u(rng), u(rng)));
      const double ref = k.reference(p);
      const double sd = b.signedDistance(p);
      ASSERT_NEAR(ref, sd, 1e-12) << p.transpose();
      EXPECT_EQ(ref < 0.0, b.inside(p)) << p.transpose();
      Vec3 c, n;
      b.closestPoint(p, &c, &n);
      EXPECT_NEAR(std::abs(ref), (p - c).norm(), 1e-12) << p.transpose();
      EXPECT_NEAR(0.0, k.reference(c), 1e-12) << "closest point off the surface";
      EXPECT_NEAR(1.0, n.norm(), 1e-12);
      if (k.smooth || ref > 0.0) {  // outside (and anywhere for a smooth shape): the gradient
        EXPECT_LT((p - c - ref * n).norm(), 1e-9) << p.transpose();
      } else {  // inside a box or a polyhedron: the normal still points outwards from c
        EXPECT_GT((c - p).dot(n), 0.0) << p.transpose();
      }
    }
    // Monte Carlo volume (brute force over inside()): within 5 standard errors.
    const std::size_t samples = 20000;
    std::size_t in = 0;
    for (std::size_t i = 0; i < samples; ++i) {
      in += b.inside(box.min + box.size().cwiseProduct(Vec3(u(rng), u(rng), u(rng))));
    }
    const double f = k.volume / box.size().prod();
    EXPECT_NEAR(f, static_cast<double>(in) / samples, 5.0 * std::sqrt(f * (1 - f) / samples));
    // Surface samples on the surface and inside the bounds.
    for (const Vec3& s : b.sampleSurface(200, 5)) {
      EXPECT_NEAR(0.0, k.reference(s), 1e-9) << s.transpose();
      EXPECT_TRUE(((s - box.min).array() >= -1e-12).all() &&
                  ((box.max - s).array() >= -1e-12).all());
    }
  }
}

}  // namespace
