// Test-only closed boundaries with closed-form distances (a sphere and a torus), so that the
// reconstruction tests do not depend on core/shapes.
#pragma once

#include <cmath>
#include <string>

#include "particle_organ_model/core/geometry/boundary.hpp"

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

}  // namespace test
}  // namespace particle_organ_model
