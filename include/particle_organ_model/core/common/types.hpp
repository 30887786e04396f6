/// @file types.hpp
/// The one types header of the ROS-free core: vector, matrix and index types.
/// Everything is double precision and SI (metres, kilograms, seconds, newtons) unless a name says
/// otherwise. Positions are in the patient frame (DICOM patient coordinates: +x left,
/// +y posterior, +z superior).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace particle_organ_model {
namespace core {

using Scalar = double;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Isometry3 = Eigen::Isometry3d;
using Index = std::int32_t;
using Triangle = std::array<Index, 3>;

/// pi, for the whole package (one definition).
constexpr double kPi = 3.14159265358979323846;

/// Axis-aligned bounding box [m].
struct Aabb {
  Vec3 min = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 max = Vec3::Constant(-std::numeric_limits<double>::infinity());
  void extend(const Vec3& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  void extend(const Aabb& b) {
    min = min.cwiseMin(b.min);
    max = max.cwiseMax(b.max);
  }
  bool empty() const { return (max.array() < min.array()).any(); }
  Vec3 size() const { return empty() ? Vec3::Zero() : Vec3(max - min); }
  Vec3 center() const { return 0.5 * (min + max); }
  /// [m] Distance from p to the box (0 inside): a lower bound of the distance to what it bounds.
  double distance(const Vec3& p) const { return (min - p).cwiseMax(p - max).cwiseMax(0.0).norm(); }
};

/// A plain triangle mesh: #V vertex positions [m] and #F index triples, counter-clockwise seen
/// from outside (outward normals).
struct TriangleMesh {
  std::vector<Vec3> vertices;
  std::vector<Triangle> triangles;
};

/// A mesh with a name (an organ's surface, an obstacle).
struct NamedMesh {
  std::string name;
  TriangleMesh mesh;
};

}  // namespace core
}  // namespace particle_organ_model
