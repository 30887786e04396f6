// Planning targets: the `targets` config and its refusals, the tracker's centroid, velocity and
// volume against closed forms (a sphere zone; a rigid translation), and the mesh moments'
// rates against finite differences.
#include "particle_organ_model/core/planning/target.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"
#include "planning_scenes.hpp"

using namespace particle_organ_model::core;
using planning_test::ballScene;
using planning_test::kTumourTarget;

namespace {

// The ConfigError message of a scene with this `targets` block.
std::string targetError(const std::string& targets) {
  try {
    parseScene(ballScene(targets), "t.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(TargetConfig, ParsesZoneAndPointTargets) {
  const SceneConfig s = parseScene(ballScene(kTumourTarget), "t.yaml");
  ASSERT_EQ(s.targets.size(), 2u);
  EXPECT_EQ(s.targets[0].name, "GTV");
  EXPECT_EQ(s.targets[0].organ, "ball");
  EXPECT_EQ(s.targets[0].zone, "tumour");
  EXPECT_TRUE(s.targets[0].tracked_points.empty());
  EXPECT_EQ(s.targets[1].tracked_points, (std::vector<std::string>{"p1", "p2"}));
}

TEST(TargetConfig, RefusesBadTargetsNamingTheKey) {
  EXPECT_EQ(targetError("targets:\n  - {name: T, organ: liver, zone: tumour}\n"),
            "t.yaml: targets[0].organ: unknown organ 'liver'");
  EXPECT_EQ(targetError("targets:\n  - {name: T, organ: ball, zone: tumor}\n"),
            "t.yaml: targets[0].zone: organ 'ball' has no zone 'tumor'");
  EXPECT_EQ(targetError("targets:\n  - {name: T, organ: ball, zone: rim}\n"),
            "t.yaml: targets[0].zone: zone 'rim' is a layer zone without a surface (give it a "
            "shape or surface)");
  EXPECT_EQ(targetError("targets:\n  - {name: T, organ: ball, tracked_points: [p1, p9]}\n"),
            "t.yaml: targets[0].tracked_points[1]: unknown tracked point 'p9' (not in organ "
            "'ball' nor in the scene's tracked_points)");
  EXPECT_EQ(targetError("targets:\n  - {name: T, organ: ball, tracked_points: [p1, p1]}\n"),
            "t.yaml: targets[0].tracked_points[1]: duplicate point 'p1'");
  EXPECT_EQ(targetError("targets:\n  - {name: T, organ: ball, zone: tumour}\n"
                        "  - {name: T, organ: ball, tracked_points: [p1]}\n"),
            "t.yaml: targets[1].name: duplicate name 'T'");
  EXPECT_NE(targetError("targets:\n  - {name: T, organ: ball}\n")
                .find("targets[0]: needs exactly one of: zone, tracked_points"),
            std::string::npos);
  EXPECT_NE(
      targetError("targets:\n  - {name: T, organ: ball, zone: tumour, tracked_points: [p1]}\n")
          .find("targets[0]: needs exactly one of: zone, tracked_points"),
      std::string::npos);
  EXPECT_NE(targetError("targets:\n  - {name: T, organ: ball, zone: tumour, colour: red}\n")
                .find("targets[0]: unknown key 'colour'"),
            std::string::npos);
}

TEST(MeshMoments, SphereVolumeCentroidAndRatesOfARigidMotionPlusScaling) {
  const Vec3 c0(0.01, -0.02, 0.03);
  const TriangleMesh m = makeIcosphere(0.02, 4, c0);
  const MeshMoments mm = meshMoments(m);
  EXPECT_NEAR(mm.volume, 4.0 / 3.0 * kPi * 8e-6, 0.01 * 4.0 / 3.0 * kPi * 8e-6);
  EXPECT_LT((mm.centroid - c0).norm(), 1e-9);
  // x(t) = c0 + v t + (1 + s t) R(w t) (x0 - c0) + an off-centre shear: compare the rates with a
  // central difference.
  const Vec3 v(0.1, 0.2, -0.3), w(0.5, -1.0, 2.0);
  const double s = 0.7, shear = 0.4;
  auto at = [&](double t, std::vector<Vec3>* vel) {
    TriangleMesh out = m;
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      const Vec3 d = m.vertices[i] - c0;
      const Eigen::AngleAxisd rot(w.norm() * t, w.normalized());
      const Vec3 sh(shear * t * d.z(), 0.0, 0.0);
      out.vertices[i] = c0 + v * t + (1.0 + s * t) * (rot * d) + sh;
      if (vel) {
        const Vec3 rd = rot * d;
        (*vel)[i] = v + s * rd + (1.0 + s * t) * w.cross(rd) + Vec3(shear * d.z(), 0.0, 0.0);
      }
    }
    return out;
  };
  const double t = 0.3, h = 1e-6;
  std::vector<Vec3> vel(m.vertices.size());
  const MeshMoments now = meshMoments(at(t, &vel), vel);
  const MeshMoments plus = meshMoments(at(t + h, nullptr)), minus = meshMoments(at(t - h, nullptr));
  EXPECT_NEAR(now.volume_rate, (plus.volume - minus.volume) / (2 * h),
              1e-6 * std::abs(now.volume_rate));
  EXPECT_LT((now.centroid_rate - (plus.centroid - minus.centroid) / (2 * h)).norm(), 1e-7);
  EXPECT_THROW(meshMoments(m, std::vector<Vec3>(3)), InvalidArgument);
}

TEST(TargetTracker, SphereZoneVolumeAndCentroidMatchTheClosedForm) {
  World w(parseScene(ballScene(kTumourTarget), "t.yaml"));
  TargetTrackerOptions o;
  o.resolution = 0.001;
  const TargetTracker tr(w, o);
  ASSERT_EQ(tr.size(), 2u);
  const TargetState s = tr.state(w, tr.index("GTV"));
  EXPECT_EQ(s.name, "GTV");
  EXPECT_EQ(s.organ, "ball");
  EXPECT_TRUE(s.has_surface);
  const double v = 4.0 / 3.0 * kPi * std::pow(0.008, 3);
  // Marching tetrahedra at 1 mm on an 8 mm sphere: the inscribed surface loses < 3 % volume.
  EXPECT_NEAR(s.volume, v, 0.03 * v);
  EXPECT_LT(s.volume, v);
  EXPECT_LT(s.centroid.norm(), 1e-4);
  EXPECT_EQ(s.velocity, Vec3::Zero());
  EXPECT_EQ(s.surface.triangles.size(), tr.restSurface(0).triangles.size());
  // At rest the deformed surface is the rest surface bitwise.
  EXPECT_EQ(s.surface.vertices, tr.restSurface(0).vertices);
  const TargetState p = tr.state(w, tr.index("marks"));
  EXPECT_FALSE(p.has_surface);
  EXPECT_EQ(p.volume, 0.0);
  EXPECT_LT(p.centroid.norm(), 1e-15);  // mean of (+4, 0, 0) mm and (-4, 0, 0) mm
  try {
    tr.index("CTV");
    FAIL() << "no throw";
  } catch (const NotFound& e) {
    EXPECT_STREQ(e.what(), "unknown target 'CTV' (targets: GTV, marks)");
  }
}

TEST(TargetTracker, RigidTranslationMovesTheCentroidExactlyAndKeepsTheVolume) {
  const Vec3 v(0.02, -0.01, 0.005);
  World w(parseScene(ballScene(kTumourTarget, "[0.02, -0.01, 0.005]"), "t.yaml"));
  const TargetTracker tr(w);
  const TargetState a = tr.state(w, 0), pa = tr.state(w, 1);
  w.advance(0.2);
  const TargetState b = tr.state(w, 0), pb = tr.state(w, 1);
  const double t = b.sim_time - a.sim_time;
  EXPECT_NEAR(t, 0.2, 1e-9);
  EXPECT_LT((b.centroid - a.centroid - v * t).norm(), 1e-12);
  EXPECT_NEAR(b.volume, a.volume, 1e-12 * a.volume);
  EXPECT_LT((b.velocity - v).norm(), 1e-12);
  EXPECT_LT((a.velocity - v).norm(), 1e-12);
  EXPECT_LT((pb.centroid - pa.centroid - v * t).norm(), 1e-12);
  EXPECT_LT((pb.velocity - v).norm(), 1e-12);
  EXPECT_TRUE(b.finite());
}

TEST(TargetTracker, RebindsAfterParticlesChange) {
  World w(parseScene(ballScene(kTumourTarget), "t.yaml"));
  TargetTracker tr(w);
  const double v0 = tr.state(w, 0).volume;
  ASSERT_GT(w.addParticles("ball", Vec3(0.0, 0.0, 0.0), 0.01, 3), 0);
  EXPECT_THROW(tr.state(w, 0), InvalidArgument);
  EXPECT_TRUE(tr.sync(w));
  EXPECT_FALSE(tr.sync(w));
  EXPECT_NEAR(tr.state(w, 0).volume, v0, 1e-3 * v0);
  // An organ replaced by a model of as many particles, shifted by 1 mm: rebound too.
  OrganReconstruction rec = w.organReconstruction("ball");
  for (Vec3& p : rec.particles.position) p += Vec3(0.001, 0.0, 0.0);
  w.replaceOrgan("ball", rec);
  EXPECT_TRUE(tr.sync(w));
  EXPECT_FALSE(tr.sync(w));
}

TEST(TargetTrackerOptions, RefusesANegativeResolution) {
  TargetTrackerOptions o;
  o.resolution = -1.0;
  try {
    o.validate();
    FAIL() << "no throw";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("TargetTrackerOptions.resolution"), std::string::npos);
  }
}
