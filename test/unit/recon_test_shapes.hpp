// Test-only closed boundaries: with closed-form distances (a sphere and a torus), and the
// organ-like surfaces of the reconstruction's precision tests (a liver-like mesh, a Y-shaped
// vessel, a contour stack with a concave slice), built with core/shapes and core/mesh.
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "particle_organ_model/core/geometry/boundary.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"
#include "particle_organ_model/core/shapes/contour_stack.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

namespace particle_organ_model {
namespace test {

using core::Aabb;
using core::TriangleMesh;
using core::Vec3;

constexpr double kTestPi = 3.14159265358979323846;

class TestSphere : public core::Boundary {
 public:
  TestSphere(const Vec3& c, double r) : c_(c), r_(r) {}
  double signedDistance(const Vec3& p) const override { return (p - c_).norm() - r_; }
  void closestPoint(const Vec3& p, Vec3* closest, Vec3* n) const override {
    Vec3 d = p - c_;
    const double l = d.norm();
    d = l > 1e-15 ? Vec3(d / l) : Vec3(0, 0, 1);
    *closest = c_ + r_ * d;
    *n = d;
  }
  Aabb bounds() const override {
    Aabb b;
    b.extend(c_ - Vec3::Constant(r_));
    b.extend(c_ + Vec3::Constant(r_));
    return b;
  }
  double volume() const override { return 4.0 / 3.0 * kTestPi * r_ * r_ * r_; }
  double area() const override { return 4.0 * kTestPi * r_ * r_; }
  TriangleMesh toMesh(double res) const override {
    const int nv = std::max(8, static_cast<int>(kTestPi * r_ / res));
    const int nu = 2 * nv;
    TriangleMesh m;
    m.vertices.push_back(c_ + Vec3(0, 0, -r_));
    for (int i = 1; i < nv; ++i) {
      const double th = kTestPi * i / nv;
      for (int j = 0; j < nu; ++j) {
        const double ph = 2.0 * kTestPi * j / nu;
        m.vertices.push_back(c_ + r_ * Vec3(std::sin(th) * std::cos(ph),
                                            std::sin(th) * std::sin(ph), -std::cos(th)));
      }
    }
    m.vertices.push_back(c_ + Vec3(0, 0, r_));
    auto id = [&](int i, int j) { return 1 + (i - 1) * nu + (j % nu); };
    for (int j = 0; j < nu; ++j) m.triangles.push_back({0, id(1, j + 1), id(1, j)});
    for (int i = 1; i < nv - 1; ++i) {
      for (int j = 0; j < nu; ++j) {
        m.triangles.push_back({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
        m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
      }
    }
    const int top = static_cast<int>(m.vertices.size()) - 1;
    for (int j = 0; j < nu; ++j) m.triangles.push_back({top, id(nv - 1, j), id(nv - 1, j + 1)});
    return m;
  }
  std::string describe() const override { return "test sphere r=" + std::to_string(r_); }

 private:
  Vec3 c_;
  double r_;
};

/// Torus around the z axis: major radius R, minor radius r.
class TestTorus : public core::Boundary {
 public:
  TestTorus(double big, double small) : R_(big), r_(small) {}
  double signedDistance(const Vec3& p) const override {
    const double q = std::hypot(p.x(), p.y()) - R_;
    return std::hypot(q, p.z()) - r_;
  }
  void closestPoint(const Vec3& p, Vec3* closest, Vec3* n) const override {
    const double rho = std::hypot(p.x(), p.y());
    const Vec3 radial = rho > 1e-15 ? Vec3(p.x() / rho, p.y() / rho, 0) : Vec3(1, 0, 0);
    const Vec3 centre = R_ * radial;
    Vec3 d = p - centre;
    const double l = d.norm();
    d = l > 1e-15 ? Vec3(d / l) : radial;
    *closest = centre + r_ * d;
    *n = d;
  }
  Aabb bounds() const override {
    Aabb b;
    b.extend(Vec3(-R_ - r_, -R_ - r_, -r_));
    b.extend(Vec3(R_ + r_, R_ + r_, r_));
    return b;
  }
  double volume() const override { return 2.0 * kTestPi * kTestPi * R_ * r_ * r_; }
  double area() const override { return 4.0 * kTestPi * kTestPi * R_ * r_; }
  TriangleMesh toMesh(double res) const override {
    const int nu = std::max(12, static_cast<int>(2.0 * kTestPi * (R_ + r_) / res));
    const int nv = std::max(8, static_cast<int>(2.0 * kTestPi * r_ / res));
    TriangleMesh m;
    for (int i = 0; i < nu; ++i) {
      const double u = 2.0 * kTestPi * i / nu;
      for (int j = 0; j < nv; ++j) {
        const double v = 2.0 * kTestPi * j / nv;
        m.vertices.push_back(Vec3((R_ + r_ * std::cos(v)) * std::cos(u),
                                  (R_ + r_ * std::cos(v)) * std::sin(u), r_ * std::sin(v)));
      }
    }
    auto id = [&](int i, int j) { return (i % nu) * nv + (j % nv); };
    for (int i = 0; i < nu; ++i) {
      for (int j = 0; j < nv; ++j) {
        m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
        m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
      }
    }
    return m;
  }
  std::string describe() const override { return "test torus"; }

 private:
  double R_, r_;
};

/// The liver-like surface of ./scripts/bench's recon section (LIVER_SPEC there: a rounded box
/// cut by a tilted plane, 1.6 l, concave-free but with sharp creases), polygonised at `res` [m].
inline core::BoundaryPtr liverLikeMesh(double res = 0.012) {
  const std::string spec =
      "intersection(box:x=0.092,y=0.138,z=0.255,round=0.02,center=-0.058;0.01;-0.0275 | "
      "box:x=1,y=1,z=1,center=-0.053;-0.0802971;-0.5121,axis=1;0;0,angle_deg=-10)";
  return std::make_shared<core::MeshBoundary>(core::parseShape(spec)->toMesh(res), "liver-like");
}

/// A trunk along z and two branches at +-35 degrees from its top (CSG union of capsules): thin
/// parts and concave creases where they meet.
inline core::BoundaryPtr yVessel() {
  return core::parseShape(
      "union(capsule:r=0.012,length=0.06,center=0;0;-0.03"
      " | capsule:r=0.009,length=0.05,axis=0;1;0,angle_deg=35,center=0.0143;0;0.0205"
      " | capsule:r=0.009,length=0.05,axis=0;1;0,angle_deg=-35,center=-0.0143;0;0.0205)");
}

/// Kidney-like contours (CT slices every 4 mm, z in [-38, 38] mm): ellipses of semi-axes
/// 45 x 30 mm scaled by sqrt(1 - (z / 46 mm)^2), with a notch on the +y side, deepest (12 mm)
/// in the middle slice.
inline core::BoundaryPtr concaveContourStack() {
  const double h = 0.046;  // the end slices (z = +-38 mm) keep half the middle's size
  std::vector<std::vector<Vec3>> polygons;
  for (double z = -0.038; z < 0.039; z += 0.004) {
    const double s = std::sqrt(1.0 - (z / h) * (z / h));
    const double notch = 0.012 * s;
    std::vector<Vec3> poly;
    for (int k = 0; k < 72; ++k) {
      const double a = 2.0 * kTestPi * k / 72;
      const double x = 0.045 * s * std::cos(a);
      double y = 0.03 * s * std::sin(a);
      // Concave side: the +y half is pushed in by a smooth bump around a = pi/2.
      const double da = (a - 0.5 * kTestPi) / 0.6;
      if (y > 0.0) y -= notch * std::exp(-da * da);
      poly.emplace_back(x, y, z);
    }
    polygons.push_back(poly);
  }
  return std::make_shared<core::ContourBoundary>(core::ContourStack::fromPolygons(polygons));
}

}  // namespace test
}  // namespace particle_organ_model
