// From an organ's scene entry to its rest model: the boundary (shape or mesh file, units, pose),
// the layers resolved from the scene, and the fcc lattice fill (closed-form particle count,
// nearest-neighbour distance 2R, every centre in its layer's band), the reconstruct fill and a
// saved model through buildOrganModel, and the exact error messages.
#include "particle_organ_model/core/recon/organ_builder.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/mesh/mesh_io.hpp"
#include "particle_organ_model/core/recon/model_io.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

using namespace particle_organ_model::core;

namespace {

const double kInf = std::numeric_limits<double>::infinity();

/// The first organ of a scene whose `organs:` list is `organ_yaml` (one entry).
OrganConfig organ(const std::string& organ_yaml, const std::string& base_dir = ".") {
  const std::string text =
      "name: t\nduration: 0.1\ngravity: [0, 0, 0]\n"
      "integrator: {method: semi_implicit_euler, dt: 1.0e-4}\norgans:\n" +
      organ_yaml;
  return parseScene(text, base_dir + "/scene.yaml").organs.at(0);
}

/// A file in the system temporary directory, removed at the end of the scope.
struct TempFile {
  explicit TempFile(const std::string& name)
      : path("/tmp/pom_organ_builder_test_" + std::to_string(::getpid()) + "_" + name) {}
  ~TempFile() { std::remove(path.c_str()); }
  std::string path;
};

double minPairDistance(const ParticleSet& ps, std::int32_t layer_a, std::int32_t layer_b) {
  double d2 = kInf;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (ps.layer[i] != layer_a) continue;
    for (std::size_t j = 0; j < ps.size(); ++j) {
      if (j == i || ps.layer[j] != layer_b) continue;
      d2 = std::min(d2, (ps.position[i] - ps.position[j]).squaredNorm());
    }
  }
  return std::sqrt(d2);
}

template <class E, class F>
std::string messageOf(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("other exception: ") + e.what();
  }
  return "no exception";
}

TEST(OrganBuilder, LayersFromTheSceneAreResolved) {
  const OrganConfig o = organ(R"(
  - name: ball
    shape: "sphere:r=0.03"
    density: 1000
    layers:
      - {name: nucleus, radius: 0.004, band_min: 0.012}
      - {name: derm, radius: 0.003, band_min: 0.006, mass: 2.0e-4, lj: {m: 4, n: 2, e: 3.0e-4}}
      - {name: skin, radius: 0.002, density: 900}
)");
  const std::vector<Layer> l = organLayers(o, *makeOrganBoundary(o));
  ASSERT_EQ(3u, l.size());
  EXPECT_EQ("nucleus", l[0].name);
  EXPECT_EQ(0.012, l[0].band_min);
  EXPECT_EQ(kInf, l[0].band_max);  // the innermost band is unbounded
  EXPECT_EQ(0.006, l[1].band_min);
  EXPECT_EQ(0.012, l[1].band_max);  // down to the next inner layer's band_min
  EXPECT_EQ(0.002, l[2].band_min);  // the radius: the sphere touches the boundary
  EXPECT_EQ(0.006, l[2].band_max);
  EXPECT_EQ(1000.0, l[0].density);  // the organ's
  EXPECT_EQ(900.0, l[2].density);
  EXPECT_EQ(2.0e-4, l[1].particleMass());
  EXPECT_DOUBLE_EQ(900.0 * 4.0 / 3.0 * M_PI * 8e-9, l[2].particleMass());
  // LJ: the layer's own, else m = 12, n = 6 and e = E r0^3 / (m n) with E = 5 kPa, r0 = 2R.
  EXPECT_EQ(4.0, l[1].lj_m);
  EXPECT_EQ(2.0, l[1].lj_n);
  EXPECT_EQ(3.0e-4, l[1].lj_e);
  EXPECT_EQ(12.0, l[0].lj_m);
  EXPECT_EQ(6.0, l[0].lj_n);
  EXPECT_DOUBLE_EQ(5.0e3 * std::pow(0.008, 3) / 72.0, l[0].lj_e);
  // band_max given explicitly wins over the chaining.
  const OrganConfig gap = organ(R"(
  - name: ball
    shape: "sphere:r=0.03"
    layers:
      - {name: nucleus, radius: 0.004, band_min: 0.012}
      - {name: skin, radius: 0.002, band_max: 0.008}
)");
  EXPECT_EQ(0.008, organLayers(gap, *makeOrganBoundary(gap))[1].band_max);
}

TEST(OrganBuilder, DefaultLayersComeFromThePrecision) {
  const OrganConfig o = organ(R"(
  - name: ball
    shape: "sphere:r=0.03"
    precision: 0.002
)");
  const std::vector<Layer> l = organLayers(o, *makeOrganBoundary(o));
  ASSERT_EQ(3u, l.size());
  EXPECT_EQ("skin", l.back().name);
  EXPECT_DOUBLE_EQ(0.002, l.back().radius);  // skin radius = precision
  EXPECT_EQ(1060.0, l.back().density);       // the organ's default density
  EXPECT_NO_THROW(validateLayers(l));
}

TEST(OrganBuilder, BadLayersNameTheOrganAndTheKey) {
  OrganConfig o = organ(R"(
  - name: ball
    shape: "sphere:r=0.03"
    layers:
      - {name: nucleus, radius: 0.004, band_min: 0.012}
      - {name: skin, radius: 0.002}
)");
  o.layers[1].band_max = 0.02;  // overlaps the nucleus band
  o.layers[1].band_max_set = true;
  EXPECT_EQ(
      "organ 'ball': layers[1].band_max: bands must be disjoint and ordered from the inside out: "
      "0.02 > layers[0].band_min 0.012",
      messageOf<ConfigError>([&] { organLayers(o, *makeOrganBoundary(o)); }));
  o.layers[1].band_max_set = false;
  o.layers[0].band_min = 0.003;  // less than the nucleus radius
  EXPECT_EQ(
      "organ 'ball': layers[0].band_min: must be >= the radius 0.004 m so that the particles lie "
      "inside the boundary (got 0.003)",
      messageOf<ConfigError>([&] { organLayers(o, *makeOrganBoundary(o)); }));
  OrganConfig none;
  none.name = "ghost";
  EXPECT_EQ("organ 'ghost': no shape, mesh or rtstruct boundary",
            messageOf<ConfigError>([&] { makeOrganBoundary(none); }));
}

TEST(OrganBuilder, ShapeBoundaryIsPlacedByThePose) {
  const OrganConfig o = organ(R"(
  - name: box
    shape: "box:x=0.04,y=0.02,z=0.06"
    pose: {position: [0.1, -0.05, 0.2], rpy: [0, 0, 1.5707963267948966]}
    layers: [{name: skin, radius: 0.002}]
)");
  const BoundaryPtr b = makeOrganBoundary(o);
  // Rotated by 90 degrees about z: x and y extents swap; centred at the position.
  EXPECT_LT((b->bounds().min - Vec3(0.09, -0.07, 0.17)).norm(), 1e-12);
  EXPECT_LT((b->bounds().max - Vec3(0.11, -0.03, 0.23)).norm(), 1e-12);
  EXPECT_NEAR(-0.01, b->signedDistance(Vec3(0.1, -0.05, 0.2)), 1e-12);
  EXPECT_NEAR(0.005, b->signedDistance(Vec3(0.115, -0.05, 0.2)), 1e-12);
  EXPECT_NEAR(0.04 * 0.02 * 0.06, b->volume(), 1e-15);
  // Without a pose the shape itself.
  const OrganConfig plain = organ(R"(
  - name: box
    shape: "box:x=0.04,y=0.02,z=0.06"
    layers: [{name: skin, radius: 0.002}]
)");
  EXPECT_NEAR(-0.01, makeOrganBoundary(plain)->signedDistance(Vec3::Zero()), 1e-15);
}

TEST(OrganBuilder, MeshBoundaryIsReadInItsUnitsAndPlaced) {
  TempFile file("box.stl");
  // A 40 x 20 x 60 mm box written in millimetres.
  writeMeshFile(file.path, makeBox(Vec3(-0.02, -0.01, -0.03), Vec3(0.02, 0.01, 0.03)),
                LengthUnit::kMillimetre);
  const OrganConfig o = organ("  - name: box\n    mesh: " + file.path +
                              "\n    units: mm\n    pose: {position: [0, 0, 0.1]}\n"
                              "    layers: [{name: skin, radius: 0.002}]\n");
  const BoundaryPtr b = makeOrganBoundary(o);
  EXPECT_LT((b->bounds().min - Vec3(-0.02, -0.01, 0.07)).norm(), 1e-9);
  EXPECT_LT((b->bounds().max - Vec3(0.02, 0.01, 0.13)).norm(), 1e-9);
  EXPECT_NEAR(4.8e-5, b->volume(), 1e-12);
  // The same file read as centimetres: ten times bigger.
  const OrganConfig cm = organ("  - name: box\n    mesh: " + file.path +
                               "\n    units: cm\n    layers: [{name: skin, radius: 0.002}]\n");
  EXPECT_NEAR(0.4, makeOrganBoundary(cm)->bounds().size().x(), 1e-9);
}

// fcc: 4 particles per cubic cell of edge a = 2 sqrt(2) R, nearest neighbours at 2R. The centres
// of a single skin layer (band_min = R) fill the sphere of radius r - R.
TEST(OrganBuilder, LatticeFillOfASphereHasTheFccCountAndSpacing) {
  const double r = 0.03, radius = 0.002;
  const BoundaryPtr ball = parseShape("sphere:r=0.03");
  Layer skin;
  skin.name = "skin";
  skin.radius = radius;
  skin.band_min = radius;
  skin.lj_e = 1e-4;
  const OrganReconstruction rec = latticeFill(ball, {skin}, 5);
  const ParticleSet& ps = rec.particles;
  const double a = 2.0 * std::sqrt(2.0) * radius;
  const double expected = 4.0 / 3.0 * M_PI * std::pow(r - radius, 3) / (a * a * a / 4.0);  // 2032
  EXPECT_NEAR(expected, static_cast<double>(ps.size()), 0.05 * expected);
  EXPECT_NEAR(2.0 * radius, minPairDistance(ps, 0, 0), 1e-12);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    EXPECT_GE(r - ps.position[i].norm(), radius - 1e-15) << "particle " << i << " sticks out";
    EXPECT_EQ(radius, ps.radius[i]);
    EXPECT_EQ(0, ps.layer[i]);
    EXPECT_EQ(kFlagBoundary, ps.flags[i]);  // the outermost layer is the skin
    EXPECT_DOUBLE_EQ(skin.particleMass(), ps.mass[i]);
  }
  ASSERT_EQ(1u, rec.report.layers.size());
  EXPECT_EQ(ps.size(), rec.report.particles);
  EXPECT_EQ(ps.size(), rec.report.layers[0].count);
  EXPECT_EQ(rec.source, ball->describe());
  EXPECT_FALSE(rec.surface.triangles.empty());
  // Deterministic for a seed; another seed moves the lattice (the origin is jittered).
  const OrganReconstruction again = latticeFill(ball, {skin}, 5);
  EXPECT_EQ(ps.position, again.particles.position);
  const OrganReconstruction other = latticeFill(ball, {skin}, 6);
  EXPECT_NE(ps.position, other.particles.position);
  EXPECT_NEAR(expected, static_cast<double>(other.particles.size()), 0.05 * expected);
}

TEST(OrganBuilder, LatticeFillPutsEveryLayerInItsBand) {
  const double r = 0.03;
  const OrganConfig o = organ(R"(
  - name: ball
    shape: "sphere:r=0.03"
    layers:
      - {name: nucleus, radius: 0.004, band_min: 0.012}
      - {name: skin, radius: 0.002}
)");
  const BoundaryPtr b = makeOrganBoundary(o);
  const std::vector<Layer> layers = organLayers(o, *b);
  const OrganReconstruction rec = latticeFill(b, layers, 1);
  const ParticleSet& ps = rec.particles;
  std::size_t count[2] = {0, 0};
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const int l = ps.layer[i];
    ASSERT_TRUE(l == 0 || l == 1);
    ++count[l];
    const double depth = r - ps.position[i].norm();
    EXPECT_GE(depth, layers[l].band_min - 1e-15) << i;
    EXPECT_LT(depth, layers[l].band_max + 1e-15) << i;
    EXPECT_EQ(layers[l].radius, ps.radius[i]);
    EXPECT_EQ(l, ps.zone[i]);
    EXPECT_EQ(l == 1 ? kFlagBoundary : kFlagNone, ps.flags[i]);
  }
  // fcc counts of the two bands: nucleus centres within r - 0.012, skin centres in the shell
  // [r - 0.012, r - 0.002] minus what the overlap rule removes next to the nucleus.
  const double a0 = 2.0 * std::sqrt(2.0) * 0.004, a1 = 2.0 * std::sqrt(2.0) * 0.002;
  const double n0 = 4.0 / 3.0 * M_PI * std::pow(r - 0.012, 3) / (a0 * a0 * a0 / 4.0);
  EXPECT_NEAR(n0, static_cast<double>(count[0]), 0.1 * n0);
  const double n1_max =
      4.0 / 3.0 * M_PI * (std::pow(r - 0.002, 3) - std::pow(r - 0.012, 3)) / (a1 * a1 * a1 / 4.0);
  EXPECT_LT(static_cast<double>(count[1]), 1.05 * n1_max);
  EXPECT_GT(static_cast<double>(count[1]), 0.7 * n1_max);
  ASSERT_EQ(2u, rec.report.layers.size());
  EXPECT_EQ(count[0], rec.report.layers[0].count);
  EXPECT_EQ(count[1], rec.report.layers[1].count);
  // Same-layer neighbours at 2R; across layers no overlap beyond 10 % of r0 = R0 + R1.
  EXPECT_NEAR(0.008, minPairDistance(ps, 0, 0), 1e-12);
  EXPECT_NEAR(0.004, minPairDistance(ps, 1, 1), 1e-12);
  EXPECT_GE(minPairDistance(ps, 1, 0), 0.9 * 0.006);
}

TEST(OrganBuilder, LatticeFillErrors) {
  Layer skin;
  skin.name = "skin";
  skin.radius = 0.002;
  skin.band_min = 0.002;
  skin.lj_e = 1e-4;
  EXPECT_EQ("lattice fill: null boundary",
            messageOf<InvalidArgument>([&] { latticeFill(nullptr, {skin}, 1); }));
  const BoundaryPtr ball = parseShape("sphere:r=0.03");
  EXPECT_EQ("lattice fill: more than max_particles = 100 particles",
            messageOf<LimitExceeded>([&] { latticeFill(ball, {skin}, 1, 100); }));
  // A grid far beyond the limit is refused before it is scanned.
  const BoundaryPtr huge = parseShape("sphere:r=0.3");
  Layer fine = skin;
  fine.radius = fine.band_min = 0.0002;
  EXPECT_EQ("lattice fill: layer 'skin' would need more than max_particles = 100 particles",
            messageOf<LimitExceeded>([&] { latticeFill(huge, {fine}, 1, 100); }));
  // A sphere barely bigger than a particle: no lattice node lies within 0.1 mm of its centre.
  const BoundaryPtr tiny = parseShape("sphere:r=0.0021");
  EXPECT_EQ("lattice fill: no particle fits in " + tiny->describe(),
            messageOf<InvalidArgument>([&] { latticeFill(tiny, {skin}, 1); }));
  Layer bad = skin;
  bad.band_min = 0.001;
  EXPECT_EQ(
      "layers[0].band_min: must be >= the radius 0.002 m so that the particles lie inside the "
      "boundary (got 0.001)",
      messageOf<ConfigError>([&] { latticeFill(ball, {bad}, 1); }));
}

TEST(OrganBuilder, BuildOrganModelWithALatticeFillIsTheLatticeOfTheResolvedOrgan) {
  const OrganConfig o = organ(R"(
  - name: ball
    shape: "sphere:r=0.02,center=0;0;0.1"
    fill: lattice
    seed: 9
    layers:
      - {name: nucleus, radius: 0.004, band_min: 0.008}
      - {name: skin, radius: 0.002}
)");
  const OrganReconstruction built = buildOrganModel(o, 1);
  const BoundaryPtr b = makeOrganBoundary(o);
  const OrganReconstruction direct = latticeFill(b, organLayers(o, *b), 9);
  EXPECT_EQ(direct.particles.position, built.particles.position);
  EXPECT_EQ(direct.particles.radius, built.particles.radius);
  EXPECT_EQ(direct.particles.layer, built.particles.layer);
  EXPECT_EQ(direct.particles.mass, built.particles.mass);
  EXPECT_EQ(LengthUnit::kMetre, built.units);
  for (const Vec3& p : built.particles.position) EXPECT_LE((p - Vec3(0, 0, 0.1)).norm(), 0.018);
  // The thread count does not change a lattice.
  EXPECT_EQ(built.particles.position, buildOrganModel(o, 2).particles.position);
}

TEST(OrganBuilder, BuildOrganModelReportsTheMeshUnits) {
  TempFile file("ball.obj");
  writeMeshFile(file.path, makeIcosphere(0.02, 3), LengthUnit::kCentimetre);
  const OrganConfig o = organ("  - name: ball\n    mesh: " + file.path +
                              "\n    units: cm\n    fill: lattice\n"
                              "    layers: [{name: skin, radius: 0.003}]\n");
  const OrganReconstruction rec = buildOrganModel(o, 1);
  EXPECT_EQ(LengthUnit::kCentimetre, rec.units);
  EXPECT_GT(rec.particles.size(), 50u);
  for (const Vec3& p : rec.particles.position) EXPECT_LE(p.norm(), 0.017 + 1e-12);
}

TEST(OrganBuilder, BuildOrganModelWithTheReconstructFillStaysInside) {
  const OrganConfig o = organ(R"(
  - name: ball
    shape: "sphere:r=0.015"
    fill: reconstruct
    seed: 3
    layers:
      - {name: skin, radius: 0.003}
)");
  const OrganReconstruction rec = buildOrganModel(o, 1);
  ASSERT_GT(rec.particles.size(), 10u);
  EXPECT_EQ(rec.particles.size(), rec.report.particles);
  std::size_t edge = 0;
  for (std::size_t i = 0; i < rec.particles.size(); ++i) {
    // The paper's algorithm keeps every sphere inside the boundary (relaxation tolerance 2 %).
    EXPECT_LE(rec.particles.position[i].norm() + rec.particles.radius[i], 0.015 * 1.02) << i;
    // The skin radius, or an edge particle's: smaller, down to edge_radius_ratio of it.
    EXPECT_LE(rec.particles.radius[i], 0.003) << i;
    EXPECT_GE(rec.particles.radius[i], o.edge_radius_ratio * 0.003 * (1.0 - 1e-9)) << i;
    if (rec.particles.radius[i] != 0.003) ++edge;
  }
  EXPECT_EQ(edge, rec.report.edge_particles);
}

// `fill` defaults to the layered reconstruction; a lattice fill of the same organ gets the same
// report: the measured figures against the same tolerance and samples, the deepest inner point of
// the reconstruction's own search (a sphere's is its radius), the candidates it tested and the
// particles it placed, the threads; and the same text lines.
TEST(OrganBuilder, LatticeAndReconstructFillsHaveTheSameReport) {
  const std::string ball = R"(
  - name: ball
    shape: "sphere:r=0.02"
    seed: 4
    layers:
      - {name: nucleus, radius: 0.004, band_min: 0.008}
      - {name: skin, radius: 0.002}
)";
  const OrganConfig recon = organ(ball);
  EXPECT_EQ(FillMode::kReconstruct, recon.fill);
  const OrganConfig lattice = organ(ball + "    fill: lattice\n");
  ASSERT_EQ(FillMode::kLattice, lattice.fill);
  const QualityReport r = buildOrganModel(recon, 2).report;
  const QualityReport l = buildOrganModel(lattice, 2).report;
  for (const QualityReport* q : {&r, &l}) {
    ASSERT_EQ(2u, q->layers.size());
    EXPECT_EQ(q->particles, q->layers[0].count + q->layers[1].count);
    EXPECT_GT(q->layers[0].count, 0u);
    EXPECT_EQ(0.002, q->coverage_tolerance);  // the skin radius
    EXPECT_EQ(q->precision_met, q->coverage_max <= q->coverage_tolerance * (1 + 1e-9));
    EXPECT_LE(q->coverage_p95, q->coverage_max);
    EXPECT_EQ(0u, q->outside);
    EXPECT_GT(q->min_pair_ratio, 0.5);
    EXPECT_NEAR(0.02, q->max_depth, 0.02 * 0.02);
    EXPECT_GE(q->candidates, q->accepted);
    EXPECT_GT(q->accepted, 0u);
    EXPECT_EQ(2, q->threads);
    EXPECT_GT(q->seconds, 0.0);
  }
  EXPECT_EQ(r.coverage_samples, l.coverage_samples);
  EXPECT_EQ(r.max_depth, l.max_depth);
  EXPECT_EQ(l.particles, l.accepted);
  EXPECT_EQ(0u, l.iterations);
  EXPECT_GT(r.iterations, 0u);
  // Every line of the text report, figures aside, is in both.
  auto labels = [](const std::string& text) {
    std::vector<std::string> out;
    std::size_t at = 0;
    while (at < text.size()) {
      const std::size_t end = text.find('\n', at);
      const std::string line = text.substr(at, end - at);
      if (line.find("samples above the tolerance") == std::string::npos)
        out.push_back(line.substr(0, line.find_first_of("0123456789")));
      at = end == std::string::npos ? text.size() : end + 1;
    }
    return out;
  };
  EXPECT_EQ(labels(r.toText()), labels(l.toText()));
}

TEST(OrganBuilder, BuildOrganModelLoadsASavedModel) {
  const OrganConfig o = organ(R"(
  - name: ball
    shape: "sphere:r=0.02"
    layers: [{name: skin, radius: 0.003}]
)");
  const OrganReconstruction saved = buildOrganModel(o, 1);
  TempFile file("ball.pom");
  saveModel(saved, file.path);
  const OrganConfig from_file = organ("  - name: ball\n    model: " + file.path + "\n");
  const OrganReconstruction loaded = buildOrganModel(from_file, 1);
  EXPECT_EQ(saved.particles.position, loaded.particles.position);
  EXPECT_EQ(saved.particles.layer, loaded.particles.layer);
  ASSERT_EQ(saved.layers.size(), loaded.layers.size());
  EXPECT_EQ(saved.layers[0].radius, loaded.layers[0].radius);
}

}  // namespace
