#include "particle_organ_model/core/geometry/boundary.hpp"

#include <algorithm>
#include <random>

namespace particle_organ_model {
namespace core {

std::vector<Vec3> Boundary::sampleSurface(std::size_t count, std::uint64_t seed) const {
  // Area-weighted sampling of the display mesh; a resolution of 1/64 of the box diagonal keeps
  // the polygonisation error well below typical skin radii.
  const Aabb box = bounds();
  const TriangleMesh mesh = toMesh(std::max(box.size().norm() / 64.0, 1e-6));
  std::vector<double> cumulative;
  cumulative.reserve(mesh.triangles.size());
  double total = 0.0;
  for (const Triangle& t : mesh.triangles) {
    const Vec3& a = mesh.vertices[t[0]];
    total += 0.5 * (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a).norm();
    cumulative.push_back(total);
  }
  std::vector<Vec3> out;
  if (mesh.triangles.empty() || total <= 0.0) return out;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  out.reserve(count);
  for (std::size_t k = 0; k < count; ++k) {
    const double pick = u(rng) * total;
    std::size_t ti =
        std::lower_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin();
    ti = std::min(ti, mesh.triangles.size() - 1);
    const Triangle& t = mesh.triangles[ti];
    double s = u(rng), r = u(rng);
    if (s + r > 1.0) {
      s = 1.0 - s;
      r = 1.0 - r;
    }
    const Vec3& a = mesh.vertices[t[0]];
    Vec3 p = a + s * (mesh.vertices[t[1]] - a) + r * (mesh.vertices[t[2]] - a);
    // Project onto the true surface (the display mesh is only an approximation for implicit
    // shapes).
    Vec3 c, n;
    closestPoint(p, &c, &n);
    out.push_back(c);
  }
  return out;
}

}  // namespace core
}  // namespace particle_organ_model
