/// @file mesh_generators.hpp
/// Closed, outward-oriented test meshes [m] generated in code: UV sphere, icosphere, torus, box.
/// Used by tests and benchmarks (write them with mesh_io.hpp's writers).
#pragma once

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

/// UV sphere of radius r around centre: `stacks` >= 2 latitude bands, `slices` >= 3 longitudes;
/// poles are single vertices. 2 * slices * (stacks - 1) triangles, vertices on the sphere.
/// @throw InvalidArgument for r <= 0, too few stacks/slices or a non-finite centre
TriangleMesh makeUvSphere(double r, int stacks, int slices, const Vec3& centre = Vec3::Zero());

/// Icosphere: an icosahedron subdivided `level` times (0..9), vertices projected onto the sphere;
/// 20 * 4^level triangles.
/// @throw InvalidArgument for r <= 0, a level outside 0..9 or a non-finite centre
TriangleMesh makeIcosphere(double r, int level, const Vec3& centre = Vec3::Zero());

/// Torus around the z axis: major radius R (centre of the tube), minor radius r < R,
/// `major_segments` x `minor_segments` quads split in two (genus 1), vertices on the torus.
/// @throw InvalidArgument unless 0 < minor_r < major_r, for fewer than 3 segments either way or a
/// non-finite centre
TriangleMesh makeTorus(double major_r, double minor_r, int major_segments, int minor_segments,
                       const Vec3& centre = Vec3::Zero());

/// Axis-aligned box [min, max] with each face split into n x n quads (n >= 1), 12 n^2 triangles.
TriangleMesh makeBox(const Vec3& min, const Vec3& max, int n = 1);

}  // namespace core
}  // namespace particle_organ_model
