// One recipe from an organ config to its model: the World's start-up (buildOrganModel) and the
// ~reconstruct service's off-lock work (runReconstruction) give the same model bitwise, for both
// fill modes and thread counts 1 and 2; a lattice fill's quality report is measured.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/mesh/mesh_io.hpp"
#include "particle_organ_model/core/recon/organ_builder.hpp"
#include "particle_organ_model/core/recon/reconstruct_request.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

namespace particle_organ_model {
namespace core {
namespace {

// A sphere of 2 cm radius; `organ_body` adds fill, layers or precision.
SceneConfig sceneOf(const std::string& organ_body, int threads) {
  const std::string yaml =
      "name: recipe\nintegrator: {dt: 1.0e-4, threads: " + std::to_string(threads) +
      "}\norgans:\n  - name: blob\n    shape: \"sphere:r=0.02\"\n    seed: 3\n" + organ_body;
  return parseScene(yaml, "recipe.yaml");
}

const char* kLatticeLayers =
    "    fill: lattice\n"
    "    layers:\n"
    "      - {name: core, radius: 0.004, band_min: 0.008}\n"
    "      - {name: skin, radius: 0.002}\n";
const char* kReconstructLayers =
    "    fill: reconstruct\n"
    "    layers:\n"
    "      - {name: core, radius: 0.004, band_min: 0.008}\n"
    "      - {name: skin, radius: 0.003}\n";

// Every field of the particles, the layers and what the model records, compared exactly.
void expectSameModel(const OrganReconstruction& a, const OrganReconstruction& b,
                     const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(a.particles.size(), b.particles.size());
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    ASSERT_EQ(a.particles.position[i], b.particles.position[i]) << "particle " << i;
    ASSERT_EQ(a.particles.radius[i], b.particles.radius[i]) << "particle " << i;
    ASSERT_EQ(a.particles.mass[i], b.particles.mass[i]) << "particle " << i;
    ASSERT_EQ(a.particles.layer[i], b.particles.layer[i]) << "particle " << i;
    ASSERT_EQ(a.particles.flags[i], b.particles.flags[i]) << "particle " << i;
    ASSERT_EQ(a.particles.velocity[i], b.particles.velocity[i]) << "particle " << i;
  }
  ASSERT_EQ(a.layers.size(), b.layers.size());
  for (std::size_t k = 0; k < a.layers.size(); ++k) {
    EXPECT_EQ(a.layers[k].name, b.layers[k].name);
    EXPECT_EQ(a.layers[k].radius, b.layers[k].radius);
    EXPECT_EQ(a.layers[k].band_min, b.layers[k].band_min);
    EXPECT_EQ(a.layers[k].band_max, b.layers[k].band_max);
    EXPECT_EQ(a.layers[k].density, b.layers[k].density);
    EXPECT_EQ(a.layers[k].lj_e, b.layers[k].lj_e);
  }
  EXPECT_EQ(a.units, b.units);
  EXPECT_EQ(a.source, b.source);
  EXPECT_EQ(a.options.seed, b.options.seed);
  EXPECT_EQ(a.options.precision, b.options.precision);
  EXPECT_EQ(a.report.coverage_samples, b.report.coverage_samples);
  EXPECT_EQ(a.report.coverage_max, b.report.coverage_max);
  EXPECT_EQ(a.report.precision_met, b.report.precision_met);
  EXPECT_EQ(a.report.iterations, b.report.iterations);
}

TEST(OrganRecipe, ServiceAndStartUpBuildTheSameModelBitwise) {
  for (const char* body : {kLatticeLayers, kReconstructLayers}) {
    OrganReconstruction first;
    for (int threads : {1, 2}) {
      const SceneConfig scene = sceneOf(body, threads);
      const World world(scene);
      const OrganReconstruction& start = world.organReconstruction("blob");
      ReconstructRequest r;
      r.organ = "blob";
      r.threads = threads;
      const OrganReconstruction service = runReconstruction(r, scene.organs[0]);
      const std::string what =
          std::string(fillModeName(scene.organs[0].fill)) + ", threads " + std::to_string(threads);
      expectSameModel(start, service, what);
      EXPECT_GT(start.particles.size(), 20u) << what;
      if (threads == 1) {
        first = start;
      } else {
        expectSameModel(first, start, what + " vs threads 1");
      }
    }
  }
}

TEST(OrganRecipe, ARequestPrecisionIsTheConfiguredPrecisionsRecipe) {
  // An organ configured with layers, asked for precision p, gets the model of the same organ
  // configured with precision p (the organ's fill mode, seed and density; the default layers).
  for (const std::string fill : {"lattice", "reconstruct"}) {
    const SceneConfig with_layers =
        sceneOf(fill == "lattice" ? kLatticeLayers : kReconstructLayers, 2);
    const SceneConfig with_precision =
        sceneOf("    fill: " + fill + "\n    density: 1000\n    precision: 0.002\n", 2);
    OrganConfig layered = with_layers.organs[0];
    layered.density = 1000.0;
    ReconstructRequest r;
    r.organ = "blob";
    r.precision = 0.002;
    r.threads = 2;
    const OrganReconstruction service = runReconstruction(r, layered);
    const World world(with_precision);
    expectSameModel(world.organReconstruction("blob"), service, fill);
    ASSERT_EQ(service.layers.size(), 3u) << fill;
    EXPECT_EQ(service.layers.back().radius, 0.002) << fill;
    EXPECT_EQ(service.layers.back().density, 1000.0) << fill;
    EXPECT_EQ(fill == "lattice", service.report.iterations == 0u) << fill;
  }
}

TEST(OrganRecipe, ARequestFileWithoutUnitsIsReadInTheOrgansUnits) {
  // A 4 cm cube written in cm; the organ configures it in cm; the request names the same file
  // without units: read in cm (as at start-up), not in mm.
  char dir_template[] = "/tmp/pom_recipe_XXXXXX";
  ASSERT_NE(nullptr, mkdtemp(dir_template));
  const std::string file = std::string(dir_template) + "/cube_cm.stl";
  writeMeshFile(file, makeBox(Vec3(-0.02, -0.02, -0.02), Vec3(0.02, 0.02, 0.02)),
                LengthUnit::kCentimetre);
  const SceneConfig scene = parseScene(
      "name: recipe\norgans:\n  - name: cube\n    mesh: " + file +
          "\n    units: cm\n    fill: lattice\n    layers: [{name: skin, radius: 0.004}]\n",
      "recipe.yaml");
  const World world(scene);
  ReconstructRequest r;
  r.organ = "cube";
  r.file = file;
  const OrganReconstruction service = runReconstruction(r, scene.organs[0]);
  expectSameModel(world.organReconstruction("cube"), service, "file in cm");
  EXPECT_EQ(service.units, LengthUnit::kCentimetre);
  // Explicit units win; a mesh message without units is in metres.
  r.units = LengthUnit::kMillimetre;
  EXPECT_THROW(runReconstruction(r, scene.organs[0]), InvalidArgument);  // no 4 mm particle fits
  ReconstructRequest m;
  m.organ = "cube";
  m.has_mesh = true;
  m.mesh = makeBox(Vec3(-0.02, -0.02, -0.02), Vec3(0.02, 0.02, 0.02));
  EXPECT_EQ(runReconstruction(m, scene.organs[0]).units, LengthUnit::kMetre);
  std::remove(file.c_str());
  rmdir(dir_template);
}

TEST(OrganRecipe, AModelOrganRefusesALayerOverrideWithoutABoundary) {
  const SceneConfig built = sceneOf(kLatticeLayers, 1);
  OrganConfig model_organ = built.organs[0];
  model_organ.shape.clear();
  model_organ.layers.clear();
  model_organ.model_file = "/nonexistent/blob.pom";
  ReconstructRequest r;
  r.organ = "blob";
  r.precision = 0.003;
  try {
    runReconstruction(r, model_organ);
    FAIL() << "no throw";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("give a boundary"), std::string::npos) << e.what();
  }
}

TEST(OrganRecipe, OneLayerRuleForThePatientConfigAndALayerFile) {
  // The same entries, name and band_min omitted, in an organ's `layers` and in a layer file.
  const std::string entries =
      "      - {radius: 0.004, band_min: 0.008, lj: {m: 10, n: 5}}\n"
      "      - {radius: 0.002, mass: 1.0e-5}\n";
  const SceneConfig scene = sceneOf("    layers:\n" + entries, 1);
  const std::vector<Layer> from_scene =
      organLayers(scene.organs[0], *makeOrganBoundary(scene.organs[0]));
  const std::vector<Layer> from_file = parseLayersYaml("layers:\n" + entries, "file.yaml");
  ASSERT_EQ(from_scene.size(), 2u);
  ASSERT_EQ(from_file.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(from_scene[k].name, "layer" + std::to_string(k));
    EXPECT_EQ(from_file[k].name, from_scene[k].name);
    EXPECT_EQ(from_file[k].radius, from_scene[k].radius);
    EXPECT_EQ(from_file[k].density, from_scene[k].density);  // the organ's 1060 = the file's
    EXPECT_EQ(from_file[k].mass, from_scene[k].mass);
    EXPECT_EQ(from_file[k].band_min, from_scene[k].band_min);
    EXPECT_EQ(from_file[k].band_max, from_scene[k].band_max);
    EXPECT_EQ(from_file[k].lj_m, from_scene[k].lj_m);
    EXPECT_EQ(from_file[k].lj_e, from_scene[k].lj_e);
  }
  EXPECT_EQ(from_file[1].band_min, 0.002);  // default: the radius
  EXPECT_EQ(from_file[1].band_max, 0.008);  // default: the inner layer's band_min
  EXPECT_EQ(from_file[0].band_max, std::numeric_limits<double>::infinity());
  EXPECT_DOUBLE_EQ(from_file[0].lj_e, 5.0e3 * std::pow(0.008, 3) / 50.0);  // E (2R)^3 / (m n)
  // The same messages from both readers.
  const std::string bad = "      - {radius: 0.004, lj: {m: 6, n: 6}}\n";
  std::string scene_msg, file_msg;
  try {
    sceneOf("    layers:\n" + bad, 1);
  } catch (const ConfigError& e) {
    scene_msg = e.what();
  }
  try {
    parseLayersYaml("layers:\n" + bad, "file.yaml");
  } catch (const ConfigError& e) {
    file_msg = e.what();
  }
  EXPECT_NE(scene_msg.find("organs[0].layers[0].lj.m: must be greater than lj.n"),
            std::string::npos)
      << scene_msg;
  EXPECT_NE(file_msg.find("file.yaml: layers[0].lj.m: must be greater than lj.n"),
            std::string::npos)
      << file_msg;
}

TEST(OrganRecipe, LatticeReportIsMeasuredAgainstABruteForceGap) {
  const BoundaryPtr sphere = parseShape("sphere:r=0.02");
  std::vector<Layer> layers(1);
  layers[0].name = "skin";
  layers[0].radius = 0.003;
  layers[0].band_min = 0.003;
  layers[0].lj_e = 1e-6;
  const OrganReconstruction rec = latticeFill(sphere, layers, 5);
  const QualityReport& q = rec.report;
  ASSERT_GE(q.coverage_samples, 2000u);
  EXPECT_EQ(q.coverage_tolerance, 0.003);
  EXPECT_EQ(q.iterations, 0u);
  // The largest gap from the same boundary samples to the nearest particle surface, by brute
  // force over every particle.
  const std::vector<Vec3> pts = sphere->sampleSurface(q.coverage_samples, 5);
  ASSERT_EQ(pts.size(), q.coverage_samples);
  double worst = 0.0;
  for (const Vec3& x : pts) {
    double best = 1e9;
    for (std::size_t j = 0; j < rec.particles.size(); ++j) {
      best = std::min(best, (rec.particles.position[j] - x).norm() - rec.particles.radius[j]);
    }
    worst = std::max(worst, std::max(0.0, best));
  }
  EXPECT_NEAR(q.coverage_max, worst, 1e-12);
  EXPECT_GT(q.coverage_max, 0.0);  // a lattice does not touch a curved boundary everywhere
  EXPECT_EQ(q.precision_met, q.coverage_max <= q.coverage_tolerance * (1.0 + 1e-9));
  EXPECT_EQ(q.outside, 0u);
  EXPECT_EQ(q.particles, rec.particles.size());
  EXPECT_GT(q.min_pair_ratio, 0.99);  // fcc: nearest neighbours at 2R
}

}  // namespace
}  // namespace core
}  // namespace particle_organ_model
