// The 4D export's pieces: axial slicing of closed meshes (closed forms), the Shepard pull field
// (exact for a translation, zero out of reach), the MetaImage round trip, the grid refusal, and
// the phase sampling of a World (bins in order, at their phases, after the warm-up, with the
// targets' surfaces), and the ITV over the phases (a union of spheres, a closed form).
#include "particle_organ_model/core/planning/export.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/geometry/marching_cubes.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/geometry/triangle_mesh_ops.hpp"
#include "particle_organ_model/core/planning/meta_image.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

using namespace particle_organ_model::core;

namespace {

/// An axis-aligned box [0,a] x [0,b] x [0,c] as 12 outward triangles (8 shared vertices).
TriangleMesh box(double a, double b, double c) {
  TriangleMesh m;
  for (int k = 0; k < 8; ++k)
    m.vertices.emplace_back(k & 1 ? a : 0.0, k & 2 ? b : 0.0, k & 4 ? c : 0.0);
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& t : f) m.triangles.push_back({t[0], t[1], t[2]});
  return m;
}

double area(const std::vector<Vec3>& p) {
  double s = 0.0;
  for (std::size_t q = 0; q < p.size(); ++q)
    s += p[q].x() * p[(q + 1) % p.size()].y() - p[(q + 1) % p.size()].x() * p[q].y();
  return 0.5 * s;
}

}  // namespace

TEST(SliceMeshAxial, BoxSlicesAreItsCrossSectionAtMultiplesOfTheSpacing) {
  const TriangleMesh m = box(0.03, 0.02, 0.0101);
  ASSERT_GT(signedVolume(m), 0.0);
  std::size_t dropped = 99;
  const auto polys = sliceMeshAxial(m, 0.001, &dropped);
  EXPECT_EQ(dropped, 0u);
  // z = 0.001 to 0.010: 10 slices (a vertex on the plane counts as above it, so the plane of
  // the bottom face z = 0 crosses nothing).
  ASSERT_EQ(polys.size(), 10u);
  for (std::size_t k = 0; k < polys.size(); ++k) {
    EXPECT_NEAR(polys[k][0].z(), 0.001 * (k + 1), 1e-12);
    for (const Vec3& p : polys[k]) EXPECT_EQ(p.z(), polys[k][0].z());
    EXPECT_NEAR(area(polys[k]), 0.03 * 0.02, 1e-12);  // counter-clockwise: positive
  }
  EXPECT_NEAR(planimetricVolume(polys, 0.001), 10 * 0.001 * 0.03 * 0.02, 1e-15);
}

TEST(SliceMeshAxial, TorusHasOuterLoopsCounterClockwiseAndHolesClockwise) {
  const TriangleMesh m = parseShape("torus:R=0.03,r=0.01")->toMesh(0.0015);
  const double spacing = 0.002;
  std::size_t dropped = 0;
  const auto polys = sliceMeshAxial(m, spacing, &dropped);
  EXPECT_EQ(dropped, 0u);
  int outer = 0, holes = 0;
  for (const auto& p : polys) (area(p) > 0 ? outer : holes)++;
  EXPECT_EQ(outer, holes);  // every slice of a torus about z is a ring
  EXPECT_GT(outer, 5);
  // Each slice of the torus is a ring of area 4 pi R sqrt(r^2 - z^2): the planimetric volume is
  // that sum over the slices z = k * spacing (closed form), within the mesh's discretisation.
  double rings = 0.0;
  for (int k = -5; k <= 5; ++k) {
    const double z = k * spacing;
    rings += 4.0 * M_PI * 0.03 * std::sqrt(std::max(0.0, 0.01 * 0.01 - z * z)) * spacing;
  }
  EXPECT_NEAR(planimetricVolume(polys, spacing), rings, 0.01 * rings);
}

TEST(SliceMeshAxial, UnweldedVerticesAndRefusals) {
  // A box whose triangles each have their own vertices: welding restores the closed loops.
  const TriangleMesh b = box(0.01, 0.01, 0.01);
  TriangleMesh soup;
  for (const Triangle& t : b.triangles) {
    const Index n = static_cast<Index>(soup.vertices.size());
    for (int q = 0; q < 3; ++q) soup.vertices.push_back(b.vertices[t[q]]);
    soup.triangles.push_back({n, n + 1, n + 2});
  }
  std::size_t dropped = 0;
  EXPECT_EQ(sliceMeshAxial(soup, 0.0025, &dropped).size(), 4u);  // z = 2.5, 5, 7.5, 10 mm
  EXPECT_EQ(dropped, 0u);
  // An open mesh (one face removed): its chains do not close and are dropped, not invented.
  TriangleMesh open = b;
  open.triangles.erase(open.triangles.begin() + 4, open.triangles.begin() + 6);
  const auto polys = sliceMeshAxial(open, 0.0025, &dropped);
  EXPECT_TRUE(polys.empty());
  EXPECT_GT(dropped, 0u);
  EXPECT_THROW(sliceMeshAxial(b, 0.0), InvalidArgument);
}

TEST(ShepardField, ExactForATranslationAndZeroOutOfReach) {
  VoxelGrid g;
  g.origin = Vec3(-0.0205, -0.0205, -0.0205);  // nodes off the particles
  g.spacing = Vec3::Constant(0.002);
  g.dims = {{21, 21, 21}};
  std::vector<Vec3> pos;
  std::vector<double> radii;
  for (int i = -2; i <= 2; ++i)
    for (int j = -2; j <= 2; ++j)
      for (int k = -2; k <= 2; ++k) {
        pos.emplace_back(0.002 * i, 0.002 * j, 0.002 * k);
        radii.push_back(0.001);
      }
  const Vec3 t(0.003, -0.001, 0.0125);
  const std::vector<Vec3> values(pos.size(), t);
  const std::vector<float> f = shepardField(g, pos, radii, values, 2.0);
  ASSERT_EQ(f.size(), 3 * g.count());
  int inside = 0, outside = 0;
  for (int k = 0; k < 21; ++k)
    for (int j = 0; j < 21; ++j)
      for (int i = 0; i < 21; ++i) {
        const Vec3 y = g.centre(i, j, k);
        double dmin = 1e9;
        for (const Vec3& p : pos) dmin = std::min(dmin, (p - y).norm());
        const std::size_t q = g.index(i, j, k);
        const Vec3 v(f[3 * q], f[3 * q + 1], f[3 * q + 2]);
        if (dmin < 0.002 - 1e-9) {
          EXPECT_NEAR((v - t).norm(), 0.0, 1e-8) << y.transpose();
          ++inside;
        } else {
          EXPECT_EQ(v.norm(), 0.0) << y.transpose();
          ++outside;
        }
      }
  EXPECT_GT(inside, 125);
  EXPECT_GT(outside, 1000);
  // The same kernel deforms points: a translation moves them by exactly t.
  std::vector<Vec3> moved;
  for (const Vec3& p : pos) moved.push_back(p + t);
  const auto out =
      displacePoints({Vec3(0.001, 0.0, 0.0), Vec3(0.05, 0, 0)}, pos, moved, radii, 2.0);
  EXPECT_NEAR((out[0] - Vec3(0.001, 0, 0) - t).norm(), 0.0, 1e-12);
  EXPECT_EQ(out[1], Vec3(0.05, 0, 0));  // out of reach: kept
}

TEST(MetaImage, RoundTripAndHeader) {
  pom_test::TempDir dir;
  MetaImage img;
  img.grid.origin = Vec3(-12.5, 3.0, 100.25);
  img.grid.spacing = Vec3(3.0, 3.0, 2.5);
  img.grid.dims = {{4, 3, 2}};
  img.channels = 3;
  for (std::size_t i = 0; i < 3 * img.grid.count(); ++i) img.data.push_back(0.5f * i - 7.0f);
  const std::string path = dir.file("v.mha");
  writeMetaImage(path, img);
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string text = ss.str();
  for (const char* key :
       {"NDims = 3\n", "Offset = -12.5 3 100.25\n", "ElementSpacing = 3 3 2.5\n",
        "DimSize = 4 3 2\n", "ElementNumberOfChannels = 3\n", "ElementType = MET_FLOAT\n",
        "ElementDataFile = LOCAL\n", "TransformMatrix = 1 0 0 0 1 0 0 0 1\n"})
    EXPECT_NE(text.find(key), std::string::npos) << key;
  const MetaImage back = readMetaImage(path);
  EXPECT_EQ(back.channels, 3);
  EXPECT_EQ(back.grid.dims, img.grid.dims);
  EXPECT_EQ(back.grid.origin, img.grid.origin);
  EXPECT_EQ(back.grid.spacing, img.grid.spacing);
  EXPECT_EQ(back.data, img.data);
  img.data.pop_back();
  EXPECT_THROW(writeMetaImage(dir.file("bad.mha"), img), InvalidArgument);
  std::ofstream(dir.file("trunc.mha")) << text.substr(0, text.size() - 5);
  try {
    readMetaImage(dir.file("trunc.mha"));
    FAIL() << "a truncated file was read";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
}

TEST(DvfGrid, CoversTheBoundsAndRefusesTooManyVoxelsWithTheEstimate) {
  ExportOptions o;
  o.dvf_voxel = 0.003;
  o.margin = 0.0;
  Aabb b;
  b.extend(Vec3(-0.0301, 0.0, 0.001));
  b.extend(Vec3(0.03, 0.02, 0.0299));
  const VoxelGrid g = dvfGrid(b, o);
  EXPECT_NEAR(g.origin.x(), -0.033, 1e-12);  // a multiple of the voxel at or below the bound
  EXPECT_NEAR(g.origin.z(), 0.0, 1e-12);
  for (int a = 0; a < 3; ++a)
    EXPECT_GE(g.origin[a] + (g.dims[a] - 1) * g.spacing[a], b.max[a] - 1e-12);
  EXPECT_EQ(g.dims[0], 22);
  o.max_voxels = 1000;
  try {
    dvfGrid(b, o);
    FAIL() << "no refusal";
  } catch (const LimitExceeded& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("would have 1936 voxels"), std::string::npos) << m;
    EXPECT_NE(m.find("the limit is 1000"), std::string::npos) << m;
    EXPECT_NE(m.find("use a voxel of at least"), std::string::npos) << m;
  }
  o.dvf_voxel = -1.0;
  EXPECT_THROW(o.validate(), InvalidArgument);
}

namespace {

const char* kBreathingBall =
    "name: export_ball\n"
    "integrator: {method: semi_implicit_euler, dt: 5.0e-4}\n"
    "respiration: {model: sinusoid, period: 0.5}\n"
    "organs:\n"
    "  - name: ball\n"
    "    shape: \"sphere:r=0.015\"\n"
    "    fill: lattice\n"
    "    layers:\n"
    "      - {name: skin, radius: 0.004, density: 1000}\n"
    "    links: {mode: springs, drag: 0.01, springs: {ks: 5.0, range: 1.5}}\n"
    "    zones:\n"
    "      - {name: core, shape: \"sphere:r=0.006\"}\n";

const char* kBallTargets =
    "targets:\n"
    "  - {name: T, organ: ball, zone: core}\n";

}  // namespace

TEST(SamplePhases, BinsInOrderAtTheirPhasesAfterTheWarmUp) {
  World w(parseScene(std::string(kBreathingBall) + kBallTargets), true);
  ExportOptions o;
  o.warmup_cycles = 1;
  const std::vector<PhaseSample> s = samplePhases(&w, o);
  ASSERT_EQ(s.size(), 10u);
  // sinusoid phase = t / 0.5 mod 1: crossings of 0 at 0.5 s (first, a warm-up cycle begins) and
  // 1.0 s (the sampled cycle); bin k at the first step at or past 1.0 + 0.05 k s.
  for (int k = 0; k < 10; ++k) {
    EXPECT_EQ(s[k].bin, k);
    EXPECT_GE(s[k].time, 1.0 + 0.05 * k - 1e-9);
    EXPECT_LT(s[k].time, 1.0 + 0.05 * k + 5.0e-4 + 1e-9);
    EXPECT_NEAR(s[k].phase, 0.1 * k, 1e-3 + 1e-9);
    // organ, zone, then the target with a surface
    ASSERT_EQ(s[k].surfaces.size(), 3u);
    EXPECT_EQ(s[k].kinds[0], "organ");
    EXPECT_EQ(s[k].surfaces[1].name, "core");
    EXPECT_EQ(s[k].kinds[1], "zone");
    EXPECT_EQ(s[k].surfaces[2].name, "T");
    EXPECT_EQ(s[k].kinds[2], "target");
  }
  // The zone's and the target's surfaces are the rest sphere (no obstacle, no gravity: the ball
  // stays at rest).
  const double v = 4.0 / 3.0 * M_PI * std::pow(0.006, 3);
  EXPECT_NEAR(signedVolume(s[5].surfaces[1].mesh), v, 0.03 * v);
  EXPECT_NEAR(signedVolume(s[5].surfaces[2].mesh), v, 0.03 * v);
  // Its ITV over the phases of a target at rest is the target itself, within a voxel layer.
  const std::vector<ExportItv> itv = phaseItvs(s, o);
  ASSERT_EQ(itv.size(), 1u);
  EXPECT_EQ(itv[0].roi, "ITV_T");
  EXPECT_NEAR(itv[0].volume, v, 4.0 * M_PI * 0.006 * 0.006 * o.itv_voxel);
}

TEST(Export4d, RefusesAnItvGridTooLargeBeforeSimulating) {
  World w(parseScene(std::string(kBreathingBall) + kBallTargets), true);
  pom_test::TempDir dir;
  ExportOptions o;
  o.write_dvf = false;
  o.itv_voxel = 0.001;
  o.max_itv_voxels = 100;  // the 12 mm sphere at 1 mm needs (12 + 4)^3 voxels
  try {
    export4d(&w, dir.file("out"), o);
    FAIL() << "no refusal";
  } catch (const LimitExceeded& e) {
    EXPECT_EQ(std::string(e.what()),
              "export: the ITV grid of target 'T' would have at least 4096 voxels at 1 mm, more "
              "than 100 (use a larger --itv-voxel)");
  }
  EXPECT_EQ(w.time(), 0.0);
  EXPECT_EQ(w.stepCount(), 0u);
  o.max_itv_voxels = 0;
  EXPECT_THROW(o.validate(), InvalidArgument);
}

TEST(PhaseItvs, TheUnionOfASphereAtEveryPhaseIsTheClosedForm) {
  // A sphere (r = 8 mm) moved by d = 2 mm along x from phase to phase (10 phases): the union of
  // 10 spheres whose neighbours overlap in lenses of volume pi (4 r + d) (2 r - d)^2 / 12.
  const double r = 0.008, d = 0.002;
  const TriangleMesh sphere = makeIcosphere(r, 5);
  std::vector<PhaseSample> samples;
  for (int k = 0; k < 10; ++k) {
    PhaseSample p;
    p.bin = k;
    p.phase = 0.1 * k;
    p.time = 0.1 * k;
    NamedMesh organ{"organ", box(0.01, 0.01, 0.01)};  // not a target: no ITV
    p.surfaces.push_back(organ);
    p.kinds.push_back("organ");
    NamedMesh t{"GTV", sphere};
    for (Vec3& q : t.mesh.vertices) q.x() += k * d;
    p.surfaces.push_back(t);
    p.kinds.push_back("target");
    samples.push_back(p);
  }
  ExportOptions o;
  o.itv_voxel = 0.0005;
  const std::vector<ExportItv> itv = phaseItvs(samples, o);
  ASSERT_EQ(itv.size(), 1u);
  EXPECT_EQ(itv[0].target, "GTV");
  EXPECT_EQ(itv[0].roi, "ITV_GTV");
  const double ball = signedVolume(sphere);  // the icosphere, within 0.1 % of 4/3 pi r^3
  const double lens = M_PI * (4 * r + d) * (2 * r - d) * (2 * r - d) / 12.0;
  const double expected = 10 * ball - 9 * lens;
  // Within a tenth of a voxel layer over the union's area (about a capsule's).
  const double layer = (4 * M_PI * r * r + 2 * M_PI * r * 9 * d) * o.itv_voxel;
  EXPECT_NEAR(itv[0].volume, expected, 0.1 * layer);
  EXPECT_NEAR(polygonisedVolume(itv[0].mesh), itv[0].volume, 1e-15);
  EXPECT_NEAR(itv[0].target_volume_max, ball, 1e-12 * ball);
  std::printf("ITV %.6g m^3, closed form %.6g m^3 (%.3f %%)\n", itv[0].volume, expected,
              100.0 * (itv[0].volume / expected - 1.0));
}

TEST(SamplePhases, RefusesASceneWithoutBreathing) {
  std::string yaml = kBreathingBall;
  yaml.replace(yaml.find("respiration: {model: sinusoid, period: 0.5}"),
               std::string("respiration: {model: sinusoid, period: 0.5}").size(),
               "respiration: {model: none}");
  World w(parseScene(yaml), true);
  try {
    samplePhases(&w, ExportOptions());
    FAIL() << "no refusal";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("no breathing phase to bin"), std::string::npos)
        << e.what();
  }
}
