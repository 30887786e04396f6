/// @file boundary.hpp
/// The closed-boundary interface every reconstruction and contact query uses. Implemented by
/// triangle meshes (BVH-accelerated), implicit shapes and planar contour stacks.
#pragma once

#include <algorithm>
#include <memory>
#include <string>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

/// A closed surface in the patient frame [m]. Sign convention: negative inside, positive outside.
class Boundary {
 public:
  virtual ~Boundary() = default;

  /// Signed distance [m] from p to the surface: < 0 inside, > 0 outside. Implicit shapes whose
  /// exact distance has no closed form return a bound that is exact on the surface (documented
  /// per shape), so |value| never overestimates by more than stated.
  virtual double signedDistance(const Vec3& p) const = 0;

  /// clamp(signedDistance(p), -band, band) [m] for band > 0 (what a distance grid caches); a
  /// boundary may answer it faster than signedDistance far from its surface (MeshBoundary does).
  virtual double clampedSignedDistance(const Vec3& p, double band) const {
    return std::max(-band, std::min(band, signedDistance(p)));
  }

  /// Closest point on the surface to p [m], and the outward unit normal there.
  virtual void closestPoint(const Vec3& p, Vec3* closest, Vec3* outward_normal) const = 0;

  /// True when p is inside the closed surface (robust: for meshes, a generalized winding number
  /// so that small holes do not change the answer).
  virtual bool inside(const Vec3& p) const { return signedDistance(p) < 0.0; }

  /// Bounding box of the enclosed volume [m].
  virtual Aabb bounds() const = 0;

  /// Enclosed volume [m^3] (exact for meshes; closed form or numerical estimate for others).
  virtual double volume() const = 0;

  /// Surface area [m^2].
  virtual double area() const = 0;

  /// A closed triangle mesh of the surface for display; `resolution` [m] is the target edge length
  /// for shapes that must be polygonised (meshes return themselves).
  virtual TriangleMesh toMesh(double resolution) const = 0;

  /// Uniformly distributed sample points on the surface (deterministic for a seed), used for
  /// coverage measurements.
  virtual std::vector<Vec3> sampleSurface(std::size_t count, std::uint64_t seed) const;

  /// A short description for reports ("mesh liver.stl (12034 triangles)", "sphere r=0.05").
  virtual std::string describe() const = 0;
};

using BoundaryPtr = std::shared_ptr<const Boundary>;

}  // namespace core
}  // namespace particle_organ_model
