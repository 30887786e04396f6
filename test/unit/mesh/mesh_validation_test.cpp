#include "particle_organ_model/core/mesh/mesh_validation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"

using namespace particle_organ_model::core;

namespace {

bool contains(const std::vector<std::string>& v, const std::string& what) {
  for (const auto& s : v) {
    if (s.find(what) != std::string::npos) return true;
  }
  return false;
}

TriangleMesh merged(const TriangleMesh& a, const TriangleMesh& b) {
  TriangleMesh m = a;
  const Index base = static_cast<Index>(m.vertices.size());
  for (const Vec3& v : b.vertices) m.vertices.push_back(v);
  for (Triangle t : b.triangles) m.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  return m;
}

/// The refusal of the cup of OpenMeshWhoseWindingVolumeIsFarFromItsHullIsAnError.
const char* kCupError =
    "cup.stl does not bound a solid: its winding-number volume 0.000258536 m^3 differs from its "
    "closed-hull volume 0.000192397 m^3 by 34.376 % (above the 20 % allowed): its holes or "
    "overlapping sheets leave what is inside undefined";

/// A sphere of 5 cm at `level` without the triangles whose centroid is above z = 0.
TriangleMesh bowl(int level) {
  TriangleMesh m = makeIcosphere(0.05, level);
  std::vector<Triangle> kept;
  for (const Triangle& t : m.triangles) {
    const double zc = (m.vertices[t[0]].z() + m.vertices[t[1]].z() + m.vertices[t[2]].z()) / 3.0;
    if (zc < 0.0) kept.push_back(t);
  }
  m.triangles = kept;
  return m;
}

MeshValidationOptions mm() {
  MeshValidationOptions o;
  o.display_unit = "mm";
  o.display_metres_per_unit = 1e-3;
  return o;
}

TEST(MeshValidation, CleanSphere) {
  TriangleMesh m = makeIcosphere(0.05, 3);
  const MeshReport r = validateAndRepairMesh(&m, "ball.stl");
  EXPECT_TRUE(r.usable());
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(r.manifold);
  EXPECT_TRUE(r.oriented);
  EXPECT_FALSE(r.flipped);
  EXPECT_TRUE(r.warnings.empty()) << r.text();
  EXPECT_EQ(r.components, 1u);
  EXPECT_EQ(r.euler_characteristic, 2);
  EXPECT_EQ(r.genus, 0);
  EXPECT_EQ(r.boundary_edges, 0u);
  EXPECT_GT(r.volume_m3, 0.0);
  EXPECT_NE(r.text().find("usable"), std::string::npos);
}

TEST(MeshValidation, GenusOfTorusAndDoubleTorusLikeUnion) {
  TriangleMesh t = makeTorus(0.1, 0.03, 32, 12);
  MeshReport r = validateAndRepairMesh(&t, "torus");
  EXPECT_EQ(r.euler_characteristic, 0);
  EXPECT_EQ(r.genus, 1);
  // Two disjoint tori and a sphere: 3 components, genus sums to 2, chi = 0 + 0 + 2.
  TriangleMesh m =
      merged(merged(makeTorus(0.1, 0.03, 32, 12), makeTorus(0.1, 0.03, 32, 12, Vec3(1, 0, 0))),
             makeIcosphere(0.05, 2, Vec3(0, 1, 0)));
  r = validateAndRepairMesh(&m, "three");
  EXPECT_EQ(r.components, 3u);
  EXPECT_EQ(r.closed_components, 3u);
  EXPECT_EQ(r.euler_characteristic, 2);
  EXPECT_EQ(r.genus, 2);
}

TEST(MeshValidation, MostlyOpenMeshIsAnError) {
  // 3 of the 4 faces of a tetrahedron: 3 of its 6 edges are boundary edges (50 %).
  TriangleMesh m;
  m.vertices = {Vec3(0, 0, 0), Vec3(0.06, 0, 0), Vec3(0, 0.06, 0), Vec3(0, 0, 0.06)};
  m.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}};
  TriangleMesh copy = m;
  const MeshReport r = validateAndRepairMesh(&copy, "liver.stl", mm());
  EXPECT_FALSE(r.usable());
  ASSERT_TRUE(contains(r.errors,
                       "liver.stl is mostly open: 3 of its 6 edges are boundary edges "
                       "(50 %, above the 10 % allowed)"))
      << (r.errors.empty() ? "" : r.errors.front());
  EXPECT_THROW(requireUsable(r), MeshDefect);
  // The bound is an option: at 50 % allowed the same mesh fails the next check, the
  // winding-number volume (the missing face makes it a third of the closed hull's); with that one
  // relaxed too it is only a warning.
  MeshValidationOptions o = mm();
  o.max_boundary_edge_fraction = 0.5;
  copy = m;
  MeshReport r2 = validateAndRepairMesh(&copy, "liver.stl", o);
  ASSERT_EQ(1u, r2.errors.size());
  EXPECT_NE(std::string::npos, r2.errors[0].find("liver.stl does not bound a solid"))
      << r2.errors[0];
  o.max_winding_volume_difference = 10.0;
  copy = m;
  EXPECT_TRUE(validateAndRepairMesh(&copy, "liver.stl", o).usable());
  o.max_boundary_edge_fraction = 1.5;
  EXPECT_THROW(o.validate(), InvalidArgument);
}

TEST(MeshValidation, OpenMeshWhoseWindingVolumeIsFarFromItsHullIsAnError) {
  // A sphere of 5 cm (level 4: 5120 triangles) with the cap above z = 0 cut away (a bowl): few
  // boundary edges (under the 10 % allowed), but half of the surface is missing, and where the
  // winding number is above 1/2 is far from the volume closed by cones to the box's centre.
  const TriangleMesh m = bowl(4);
  TriangleMesh copy = m;
  MeshReport r = validateAndRepairMesh(&copy, "cup.stl", mm());
  std::cout << r.text();
  EXPECT_LT(static_cast<double>(r.boundary_edges), 0.1 * static_cast<double>(r.edges));
  ASSERT_EQ(1u, r.errors.size());
  EXPECT_EQ(kCupError, r.errors[0]);
  EXPECT_THROW(requireUsable(r), MeshDefect);
  // Only that check refuses it: with the bound raised it is usable (open: a warning).
  MeshValidationOptions o = mm();
  o.max_winding_volume_difference = 10.0;
  copy = m;
  r = validateAndRepairMesh(&copy, "cup.stl", o);
  EXPECT_TRUE(r.usable()) << r.errors.front();
  EXPECT_TRUE(contains(r.warnings, "cup.stl is not closed"));
  o.max_winding_volume_difference = -0.1;
  EXPECT_THROW(o.validate(), InvalidArgument);
  o = mm();
  o.winding_volume_grid = 2;
  EXPECT_THROW(o.validate(), InvalidArgument);
}

TEST(MeshValidation, WindingVolumeMatchesABruteForceCount) {
  // The same grid (12^3 cell centres over the bounding box), counted with the exact winding
  // number: the hierarchical one (error <= 0.023, TriangleBvh) must count every cell whose exact
  // value is above 1/2 + 0.023 and none below 1/2 - 0.023.
  TriangleMesh m = bowl(3);
  MeshValidationOptions o;
  o.winding_volume_grid = 12;
  o.max_winding_volume_difference = 10.0;
  const MeshReport r = validateAndRepairMesh(&m, "bowl.stl", o);
  const Aabb box = r.bbox_m;
  const Vec3 cell = (box.max - box.min) / 12.0;
  std::size_t surely_in = 0, unsure = 0;
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j)
      for (int k = 0; k < 12; ++k) {
        const Vec3 p =
            box.min + Vec3((i + 0.5) * cell.x(), (j + 0.5) * cell.y(), (k + 0.5) * cell.z());
        const double w = windingNumberBruteForce(m, p);
        if (w > 0.5 + 0.023) {
          ++surely_in;
        } else if (w > 0.5 - 0.023) {
          ++unsure;
        }
      }
  const double cell_volume = cell.x() * cell.y() * cell.z();
  const double counted = r.winding_volume_m3 / cell_volume;
  std::cout << "cells surely inside " << surely_in << ", near 1/2 " << unsure << ", counted "
            << counted << "\n";
  EXPECT_GT(surely_in, 0u);
  EXPECT_GE(counted, static_cast<double>(surely_in) - 1e-6);
  EXPECT_LE(counted, static_cast<double>(surely_in + unsure) + 1e-6);
}

TEST(MeshValidation, WindingVolumeOfAnAlmostClosedMeshMatchesItsHull) {
  // One triangle missing of 1280: the winding volume is within the grid's error of the hull's.
  TriangleMesh m = makeIcosphere(0.05, 3);
  m.triangles.erase(m.triangles.begin() + 4);
  const MeshReport r = validateAndRepairMesh(&m, "ball.stl", mm());
  EXPECT_TRUE(r.usable());
  ASSERT_FALSE(std::isnan(r.winding_volume_m3));
  EXPECT_NEAR(r.volume_m3, r.winding_volume_m3, 0.05 * r.volume_m3);
  // A closed mesh: not measured (its inside test is the exact sign, the volumes agree).
  TriangleMesh closed = makeIcosphere(0.05, 3);
  EXPECT_TRUE(std::isnan(validateAndRepairMesh(&closed, "ball.stl").winding_volume_m3));
}

TEST(MeshValidation, OpenMeshIsReportedWithLocation) {
  TriangleMesh m = makeIcosphere(50.0e-3, 2);
  m.triangles.erase(m.triangles.begin() + 4);
  const MeshReport r = validateAndRepairMesh(&m, "liver.stl", mm());
  EXPECT_TRUE(r.usable());
  EXPECT_FALSE(r.closed);
  EXPECT_EQ(r.boundary_edges, 3u);
  EXPECT_EQ(r.boundary_loops, 1u);
  EXPECT_EQ(r.genus, 0);  // a disc: chi = 1, b = 1
  ASSERT_TRUE(contains(r.warnings, "liver.stl is not closed: 3 boundary edges"));
  EXPECT_TRUE(contains(r.warnings, " in mm)"));
  EXPECT_TRUE(contains(r.warnings, "winding number"));
}

TEST(MeshValidation, InsideOutIsFlippedWithAWarning) {
  TriangleMesh m = makeIcosphere(0.05, 2);
  const double v = signedVolume(m);
  flipTriangles(&m);
  const MeshReport r = validateAndRepairMesh(&m, "inv.stl");
  EXPECT_TRUE(r.usable());
  EXPECT_TRUE(r.flipped);
  EXPECT_EQ(r.flipped_components, 1u);
  EXPECT_EQ(r.reoriented_faces, 0u);
  EXPECT_TRUE(contains(r.warnings, "inside-out"));
  EXPECT_NEAR(r.volume_m3, v, 1e-15);
  EXPECT_NEAR(signedVolume(m), v, 1e-15);
}

TEST(MeshValidation, InsideOutWithRepairOffIsAnError) {
  TriangleMesh m = makeIcosphere(0.05, 2);
  flipTriangles(&m);
  MeshValidationOptions o;
  o.repair_orientation = false;
  const MeshReport r = validateAndRepairMesh(&m, "inv.stl", o);
  EXPECT_FALSE(r.usable());
  EXPECT_TRUE(contains(r.errors, "inside-out"));
  EXPECT_THROW(requireUsable(r), MeshDefect);
}

TEST(MeshValidation, InconsistentOrientationIsRepaired) {
  TriangleMesh m = makeTorus(0.1, 0.03, 32, 12);
  const double v = signedVolume(m);
  std::vector<bool> sel(m.triangles.size(), false);
  for (std::size_t i = 0; i < sel.size(); i += 7) sel[i] = true;
  flipTriangles(&m, &sel);
  const MeshReport r = validateAndRepairMesh(&m, "mixed.obj");
  EXPECT_TRUE(r.usable());
  EXPECT_TRUE(r.oriented);
  EXPECT_EQ(r.reoriented_faces, (sel.size() + 6) / 7);
  EXPECT_TRUE(contains(r.warnings, "inconsistent orientation"));
  EXPECT_NEAR(r.volume_m3, v, 1e-12);
  const EdgeTopology topo = buildEdgeTopology(m);
  for (const MeshEdge& e : topo.edges) {
    ASSERT_EQ(e.face_count, 2);
    EXPECT_NE(topo.edge_forward[e.first_face], topo.edge_forward[e.first_face + 1]);
  }
}

TEST(MeshValidation, DuplicatedVerticesAreMerged) {
  TriangleMesh m = makeIcosphere(0.05, 2);
  const std::size_t nv = m.vertices.size();
  // Duplicate every vertex, with a 1e-12 m jitter, and point half the triangles to the copies.
  for (std::size_t i = 0; i < nv; ++i) m.vertices.push_back(m.vertices[i] + Vec3(1e-12, 0, 0));
  for (std::size_t f = 0; f < m.triangles.size(); f += 2) {
    for (Index& v : m.triangles[f]) v += static_cast<Index>(nv);
  }
  const MeshReport r = validateAndRepairMesh(&m, "dup.stl");
  EXPECT_TRUE(r.usable());
  EXPECT_EQ(r.merged_vertices, nv);
  EXPECT_EQ(r.vertices, nv);
  EXPECT_TRUE(r.closed);
  EXPECT_EQ(r.genus, 0);
  // Without merging the same mesh falls apart into an open soup.
  TriangleMesh m2 = makeIcosphere(0.05, 2);
  for (std::size_t i = 0; i < nv; ++i) m2.vertices.push_back(m2.vertices[i] + Vec3(1e-12, 0, 0));
  for (std::size_t f = 0; f < m2.triangles.size(); f += 2) {
    for (Index& v : m2.triangles[f]) v += static_cast<Index>(nv);
  }
  MeshValidationOptions o;
  o.merge_vertices = false;
  EXPECT_FALSE(validateAndRepairMesh(&m2, "dup.stl", o).closed);
}

TEST(MeshValidation, NanIsRefusedNamingTheVertex) {
  TriangleMesh m = makeIcosphere(0.05, 1);
  m.vertices[17].z() = std::numeric_limits<double>::infinity();
  const MeshReport r = validateAndRepairMesh(&m, "bad.ply");
  EXPECT_FALSE(r.usable());
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_NE(r.errors[0].find("bad.ply"), std::string::npos);
  EXPECT_NE(r.errors[0].find("vertex 17"), std::string::npos);
  EXPECT_NE(r.errors[0].find("inf"), std::string::npos);
}

TEST(MeshValidation, EmptyAndOutOfRangeAreRefused) {
  TriangleMesh m;
  EXPECT_TRUE(contains(validateAndRepairMesh(&m, "e.stl").errors, "empty"));
  m.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  m.triangles = {{0, 1, 3}};
  EXPECT_TRUE(contains(validateAndRepairMesh(&m, "e.stl").errors, "refers to vertex 3"));
}

TEST(MeshValidation, ZeroVolumeIsRefused) {
  TriangleMesh m = makeBox(Vec3(0, 0, 0), Vec3(1, 1, 1), 2);
  // Keep only the bottom face (z = 0): a flat sheet.
  std::vector<Triangle> keep;
  for (const Triangle& t : m.triangles) {
    if (m.vertices[t[0]].z() == 0 && m.vertices[t[1]].z() == 0 && m.vertices[t[2]].z() == 0)
      keep.push_back(t);
  }
  m.triangles = keep;
  const MeshReport r = validateAndRepairMesh(&m, "sheet.stl");
  EXPECT_FALSE(r.usable());
  EXPECT_TRUE(contains(r.errors, "zero volume"));
}

TEST(MeshValidation, DegenerateAndDuplicateFacesAreRemoved) {
  TriangleMesh m = makeIcosphere(0.05, 2);
  const std::size_t nf = m.triangles.size();
  m.triangles.push_back(m.triangles[3]);                                             // duplicate
  m.triangles.push_back({m.triangles[5][1], m.triangles[5][0], m.triangles[5][2]});  // reversed dup
  m.triangles.push_back({0, 0, 1});                                          // repeated index
  m.vertices.push_back(0.5 * (m.vertices[0] + m.vertices[1]));               // collinear
  m.triangles.push_back({0, 1, static_cast<Index>(m.vertices.size() - 1)});  // zero area
  const MeshReport r = validateAndRepairMesh(&m, "d.stl");
  EXPECT_EQ(r.duplicate_faces, 2u);
  EXPECT_EQ(r.degenerate_faces, 2u);
  EXPECT_EQ(r.triangles, nf);
  EXPECT_EQ(r.unreferenced_vertices, 1u);
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(r.usable());
  EXPECT_TRUE(contains(r.warnings, "degenerate"));
  EXPECT_TRUE(contains(r.warnings, "duplicate"));
}

TEST(MeshValidation, NonManifoldEdgeIsReported) {
  // Two cubes sharing one edge: that edge has four triangles.
  TriangleMesh m =
      merged(makeBox(Vec3(0, 0, 0), Vec3(1, 1, 1)), makeBox(Vec3(1, 1, 0), Vec3(2, 2, 1)));
  const MeshReport r = validateAndRepairMesh(&m, "nm.stl");
  EXPECT_TRUE(r.usable());
  EXPECT_FALSE(r.manifold);
  EXPECT_EQ(r.nonmanifold_edges, 1u);
  EXPECT_TRUE(contains(r.warnings, "not manifold"));
  EXPECT_NEAR(r.volume_m3, 2.0, 1e-12);
}

TEST(MeshValidation, MoebiusStripCannotBeOriented) {
  TriangleMesh m;
  const int n = 24;
  for (int i = 0; i < n; ++i) {
    const double u = 2 * M_PI * i / n;
    for (double s : {-0.2, 0.2}) {
      m.vertices.emplace_back((1 + s * std::cos(u / 2)) * std::cos(u),
                              (1 + s * std::cos(u / 2)) * std::sin(u), s * std::sin(u / 2));
    }
  }
  for (int i = 0; i < n; ++i) {
    const Index a = 2 * i, b = 2 * i + 1;
    Index c = 2 * ((i + 1) % n), d = c + 1;
    if (i == n - 1) std::swap(c, d);  // the half twist
    m.triangles.push_back({a, c, d});
    m.triangles.push_back({a, d, b});
  }
  const MeshReport r = validateAndRepairMesh(&m, "moebius.obj");
  EXPECT_FALSE(r.usable());
  EXPECT_FALSE(r.oriented);
  EXPECT_GT(r.orientation_conflicts, 0u);
  EXPECT_TRUE(contains(r.errors, "cannot be oriented"));
}

TEST(MeshValidation, NestedInsideOutComponentIsFlippedButCavityKept) {
  // Outer sphere inside-out, inner sphere (the cavity) correctly inward.
  TriangleMesh outer = makeIcosphere(1.0, 2);
  TriangleMesh inner = makeIcosphere(0.5, 2);
  flipTriangles(&outer);
  flipTriangles(&inner);
  TriangleMesh m = merged(outer, inner);
  const MeshReport r = validateAndRepairMesh(&m, "shell.stl");
  EXPECT_TRUE(r.usable());
  EXPECT_EQ(r.flipped_components, 1u);
  ASSERT_EQ(r.component_list.size(), 2u);
  EXPECT_TRUE(r.component_list[0].flipped);
  EXPECT_FALSE(r.component_list[1].flipped);
  EXPECT_EQ(r.component_list[1].nesting_depth, 1);
  EXPECT_GT(r.volume_m3, 0.0);
  EXPECT_LT(r.component_list[1].volume_m3, 0.0);
}

TEST(MeshValidation, HugeCoordinatesAreRefused) {
  TriangleMesh m = makeIcosphere(1e12, 1);
  const MeshReport r = validateAndRepairMesh(&m, "huge.stl");
  EXPECT_FALSE(r.usable());
  EXPECT_TRUE(contains(r.errors, "too large"));
}

TEST(MeshValidation, JsonHasTheDocumentedKeys) {
  TriangleMesh m = makeTorus(0.1, 0.03, 16, 8);
  const std::string j = meshReportJson(validateAndRepairMesh(&m, "t\"q"));
  for (const char* k :
       {"\"name\":\"t\\\"q\"", "\"vertices\":128", "\"triangles\":256", "\"closed\":true",
        "\"boundary_edges\":0", "\"nonmanifold_edges\":0", "\"degenerate_faces\":0",
        "\"flipped\":false", "\"genus\":1", "\"volume_m3\":", "\"area_m2\":", "\"bbox_min_m\":[",
        "\"bbox_max_m\":[", "\"warnings\":[]", "\"errors\":[]"}) {
    EXPECT_NE(j.find(k), std::string::npos) << k << " in " << j;
  }
}

TEST(MeshValidation, BadOptionsAreRefused) {
  TriangleMesh m = makeIcosphere(1.0, 1);
  MeshValidationOptions o;
  o.merge_tolerance_rel = -1;
  EXPECT_THROW(validateAndRepairMesh(&m, "x", o), InvalidArgument);
  o = MeshValidationOptions{};
  o.display_metres_per_unit = 0;
  EXPECT_THROW(validateAndRepairMesh(&m, "x", o), InvalidArgument);
}

}  // namespace
