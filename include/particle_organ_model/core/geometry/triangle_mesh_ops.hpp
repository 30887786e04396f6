/// @file triangle_mesh_ops.hpp
/// Small functions on triangle meshes (libigl style: one job each, outputs last).
/// Meshes are in metres; triangles counter-clockwise seen from outside.
#pragma once

#include <cstddef>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

/// Twice the area vector of triangle (a, b, c): (b - a) x (c - a); its norm is 2 * area and it
/// points outwards for a counter-clockwise triangle.
inline Vec3 triangleAreaVector2(const Vec3& a, const Vec3& b, const Vec3& c) {
  return (b - a).cross(c - a);
}

/// Sum of triangle areas [m^2].
double surfaceArea(const TriangleMesh& mesh);

/// Enclosed volume by the divergence theorem [m^3]: V = 1/6 sum_t a . (b x c). Positive for a
/// closed, outward oriented mesh, negative when inside-out; for an open mesh it depends on the
/// origin (use `reference` near the mesh to keep it meaningful).
double signedVolume(const TriangleMesh& mesh, const Vec3& reference = Vec3::Zero());

/// Bounding box of the vertices (all of them, referenced or not).
Aabb boundingBox(const TriangleMesh& mesh);

/// True when every vertex coordinate is finite; otherwise *first_bad is the first bad vertex.
bool allFinite(const TriangleMesh& mesh, std::size_t* first_bad = nullptr);

/// Merges vertices closer than `tolerance` [m] (greedy, grid hashed, O(V)). Triangles are
/// re-indexed; merged vertices are removed. A tolerance of 0 merges only identical positions.
/// @return the number of vertices removed
std::size_t weldVertices(TriangleMesh* mesh, double tolerance);

/// Removes vertices no triangle uses. @return the number removed.
std::size_t removeUnreferencedVertices(TriangleMesh* mesh);

/// Reverses the orientation of every triangle (or of those with selected[t] true).
void flipTriangles(TriangleMesh* mesh, const std::vector<bool>* selected = nullptr);

/// p <- transform * (scale * p) for every vertex. A negative-determinant transform is refused by
/// callers (it would turn the mesh inside out); this function applies what it is given.
void transformVertices(TriangleMesh* mesh, const Isometry3& transform, double scale = 1.0);

/// One undirected edge of a mesh and the triangles that use it.
struct MeshEdge {
  Index v0 = 0, v1 = 0;  ///< v0 < v1
  Index first_face = 0;  ///< index into EdgeTopology::edge_faces
  Index face_count = 0;  ///< 1: boundary edge, 2: manifold edge, > 2: non-manifold edge
};

/// Edges of a mesh: for edge e, its faces are edge_faces[first_face .. first_face + face_count),
/// each with `edge_forward` true when the face runs v0 -> v1.
struct EdgeTopology {
  std::vector<MeshEdge> edges;
  std::vector<Index> edge_faces;
  std::vector<bool> edge_forward;
  std::size_t boundaryEdgeCount() const;
  std::size_t nonManifoldEdgeCount() const;
};

/// Builds the edge topology (sort-based, O(F log F)). Triangles must not repeat an index.
EdgeTopology buildEdgeTopology(const TriangleMesh& mesh);

/// Connected components of triangles through shared edges (any edge with >= 2 faces).
/// @param component  output: #F component ids in 0 .. count-1, numbered by first triangle
/// @return the number of components
std::size_t triangleComponents(const TriangleMesh& mesh, const EdgeTopology& topology,
                               std::vector<Index>* component);

/// Generalized winding number of a closed point set's triangles around p (Jacobson et al. 2013):
/// w(p) = 1/(4 pi) sum_t Omega_t(p), with Omega_t the signed solid angle of triangle t seen from p
/// (Van Oosterom and Strackee 1983). 1 inside a closed outward mesh, 0 outside; exact sum, O(F).
double windingNumberBruteForce(const TriangleMesh& mesh, const Vec3& p);

/// Signed solid angle [sr] of triangle (a, b, c) seen from p: positive when p is on the inner side
/// (behind the counter-clockwise face). Van Oosterom and Strackee (1983):
/// tan(Omega/2) = a.(b x c) / (|a||b||c| + (a.b)|c| + (b.c)|a| + (c.a)|b|), with a, b, c relative
/// to p.
double triangleSolidAngle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace core
}  // namespace particle_organ_model
