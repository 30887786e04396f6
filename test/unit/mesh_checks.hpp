// Test helpers shared by the shapes unit tests: topological checks of a triangle mesh.
#pragma once

#include <map>
#include <set>
#include <string>
#include <utility>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace test {

/// Closed, manifold and consistently oriented: every directed edge (a, b) occurs exactly once and
/// its reverse (b, a) exactly once. Returns "" when true, else a description of the first defect.
inline std::string orientedClosedDefect(const core::TriangleMesh& m) {
  std::map<std::pair<core::Index, core::Index>, int> directed;
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const auto& tri = m.triangles[t];
    for (int k = 0; k < 3; ++k) {
      const core::Index a = tri[k], b = tri[(k + 1) % 3];
      if (a == b) return "triangle " + std::to_string(t) + " repeats a vertex";
      if (a < 0 || b < 0 || a >= static_cast<core::Index>(m.vertices.size()) ||
          b >= static_cast<core::Index>(m.vertices.size())) {
        return "triangle " + std::to_string(t) + " has an index out of range";
      }
      ++directed[{a, b}];
    }
  }
  for (const auto& kv : directed) {
    if (kv.second != 1) {
      return "directed edge " + std::to_string(kv.first.first) + "->" +
             std::to_string(kv.first.second) + " used " + std::to_string(kv.second) + " times";
    }
    if (!directed.count({kv.first.second, kv.first.first})) {
      return "edge " + std::to_string(kv.first.first) + "-" + std::to_string(kv.first.second) +
             " has no opposite (boundary edge or flipped neighbour)";
    }
  }
  return "";
}

/// Euler characteristic V - E + F (counting only vertices used by a triangle).
inline long eulerCharacteristic(const core::TriangleMesh& m) {
  std::set<core::Index> used;
  std::set<std::pair<core::Index, core::Index>> edges;
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k) {
      used.insert(t[k]);
      const core::Index a = t[k], b = t[(k + 1) % 3];
      edges.insert({std::min(a, b), std::max(a, b)});
    }
  }
  return static_cast<long>(used.size()) - static_cast<long>(edges.size()) +
         static_cast<long>(m.triangles.size());
}

/// Smallest triangle area of the mesh.
inline double minTriangleArea(const core::TriangleMesh& m) {
  double a = 1e300;
  for (const auto& t : m.triangles) {
    const core::Vec3& p = m.vertices[t[0]];
    a = std::min(a, 0.5 * (m.vertices[t[1]] - p).cross(m.vertices[t[2]] - p).norm());
  }
  return a;
}

}  // namespace test
}  // namespace particle_organ_model
