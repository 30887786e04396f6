// Strict scene loader: required / unknown / out-of-range keys are refused with the key path.
#include "particle_organ_model/core/config/scene.hpp"

#include <dirent.h>
#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <utility>

using namespace particle_organ_model::core;

namespace {

const char* kMinimal = R"(
name: t
duration: 0.5
gravity: [0, 0, -9.81]
integrator: {method: semi_implicit_euler, dt: 1.0e-4}
organs:
  - name: ball
    shape: "sphere:r=0.02"
    layers:
      - {name: skin, radius: 0.003}
obstacles:
  - {name: floor, type: plane, normal: [0, 0, 1], restitution: 0.1, friction: 0.2}
)";

std::string errorOf(const std::string& text) {
  try {
    parseScene(text, "scene.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("other: ") + e.what();
  }
  return "no error";
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

}  // namespace

TEST(Scene, MinimalSceneParses) {
  const SceneConfig s = parseScene(kMinimal, "scene.yaml");
  EXPECT_EQ(s.name, "t");
  EXPECT_DOUBLE_EQ(s.duration, 0.5);
  EXPECT_DOUBLE_EQ(s.gravity.z(), -9.81);
  ASSERT_EQ(s.organs.size(), 1u);
  EXPECT_EQ(s.organs[0].shape, "sphere:r=0.02");
  ASSERT_EQ(s.organs[0].layers.size(), 1u);
  EXPECT_DOUBLE_EQ(s.organs[0].layers[0].radius, 0.003);
  EXPECT_EQ(s.organs[0].links.mode, LinkMode::kLennardJones);
  ASSERT_EQ(s.obstacles.size(), 1u);
  EXPECT_EQ(s.obstacles[0].type, ObstacleConfig::Type::kPlane);
  EXPECT_DOUBLE_EQ(s.obstacles[0].friction, 0.2);
}

TEST(Scene, UnknownKeyIsNamedWithItsPath) {
  const std::string e = errorOf(replaced(kMinimal, "radius: 0.003", "radus: 0.003"));
  EXPECT_NE(e.find("scene.yaml: organs[0].layers[0]: unknown key 'radus'"), std::string::npos) << e;
  const std::string e2 = errorOf(std::string(kMinimal) + "extra_key: 1\n");
  EXPECT_NE(e2.find("scene.yaml: <root>: unknown key 'extra_key'"), std::string::npos) << e2;
  const std::string e3 = errorOf(replaced(kMinimal, "dt: 1.0e-4", "dt: 1.0e-4, sub_steps: 3"));
  EXPECT_NE(e3.find("integrator: unknown key 'sub_steps'"), std::string::npos) << e3;
}

TEST(Scene, MissingRequiredKeyIsNamed) {
  const std::string e = errorOf(replaced(kMinimal, "{name: skin, radius: 0.003}", "{name: skin}"));
  EXPECT_NE(e.find("organs[0].layers[0]: missing required key 'radius'"), std::string::npos) << e;
  const std::string e2 = errorOf(replaced(kMinimal, "name: ball", "label: ball"));
  EXPECT_NE(e2.find("organs[0]: missing required key 'name'"), std::string::npos) << e2;
  const std::string e3 = errorOf(replaced(kMinimal, "type: plane, ", ""));
  EXPECT_NE(e3.find("obstacles[0]: missing required key 'type'"), std::string::npos) << e3;
}

TEST(Scene, OutOfRangeValuesAreNamed) {
  EXPECT_NE(errorOf(replaced(kMinimal, "dt: 1.0e-4", "dt: -1")).find("integrator.dt: out of range"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(kMinimal, "restitution: 0.1", "restitution: 1.5"))
                .find("obstacles[0].restitution: out of range"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(kMinimal, "radius: 0.003", "radius: -0.003"))
                .find("organs[0].layers[0].radius"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(kMinimal, "type: plane", "type: cylinder"))
                .find("obstacles[0].type: unknown value 'cylinder'"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(kMinimal, "[0, 0, -9.81]", "[0, -9.81]"))
                .find("gravity: must be a list of 3"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(kMinimal, "duration: 0.5", "duration: nan")).find("duration"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(kMinimal, "duration: 0.5", "duration: abc"))
                .find("duration: must be a number"),
            std::string::npos);
}

TEST(Scene, ExactlyOneBoundarySource) {
  EXPECT_NE(errorOf(replaced(kMinimal, "shape: \"sphere:r=0.02\"", ""))
                .find("exactly one boundary source"),
            std::string::npos);
  EXPECT_NE(errorOf(replaced(kMinimal, "shape: \"sphere:r=0.02\"", "shape: a\n    mesh: b.stl"))
                .find("exactly one boundary source"),
            std::string::npos);
}

TEST(Scene, DuplicateNamesRefused) {
  std::string t = std::string(kMinimal) + "  - {name: floor, type: sphere, radius: 0.1}\n";
  EXPECT_NE(errorOf(t).find("duplicate name 'floor'"), std::string::npos) << errorOf(t);
}

TEST(Scene, NotYamlIsParseError) {
  EXPECT_THROW(parseScene("organs: [ {", "x.yaml"), ParseError);
  try {
    loadScene("/nonexistent/scene.yaml");
    ADD_FAILURE() << "a missing scene file was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kFileNotFound) << e.what();
    EXPECT_NE(std::string(e.what()).find("/nonexistent/scene.yaml"), std::string::npos);
  }
}

TEST(Scene, SurfaceDisplayColourAndAlpha) {
  const std::string base(kMinimal);
  const auto with = [&](const std::string& surface) {
    std::string t = base;
    t.insert(t.find("    layers:"), "    surface: " + surface + "\n");
    return t;
  };
  const SceneConfig d = parseScene(kMinimal, "x.yaml");
  EXPECT_FALSE(d.organs[0].surface.color.has_value());
  EXPECT_LT(d.organs[0].surface.alpha, 0.0);
  EXPECT_TRUE(d.organs[0].surface.particle_markers);
  const SceneConfig s =
      parseScene(with("{color: [0.2, 0.4, 1.0], alpha: 0.15, particle_markers: false}"), "x.yaml");
  EXPECT_FALSE(s.organs[0].surface.particle_markers);
  ASSERT_TRUE(s.organs[0].surface.color.has_value());
  EXPECT_EQ(*s.organs[0].surface.color, Vec3(0.2, 0.4, 1.0));
  EXPECT_EQ(s.organs[0].surface.alpha, 0.15);
  EXPECT_NE(errorOf(with("{color: [0.2, 0.4, 255]}"))
                .find("organs[0].surface.color: RGB "
                      "components must be in [0, 1]"),
            std::string::npos)
      << errorOf(with("{color: [0.2, 0.4, 255]}"));
  EXPECT_NE(errorOf(with("{alpha: 1.5}")).find("organs[0].surface.alpha: out of range"),
            std::string::npos)
      << errorOf(with("{alpha: 1.5}"));
}

TEST(Scene, ParticleLimitAndRk4) {
  EXPECT_EQ(parseScene(kMinimal, "x.yaml").max_particles, 2000000u);
  EXPECT_EQ(parseScene(std::string("max_particles: 500\n") + kMinimal, "x.yaml").max_particles,
            500u);
  EXPECT_NE(
      errorOf(std::string("max_particles: 0\n") + kMinimal).find("max_particles: out of range"),
      std::string::npos)
      << errorOf(std::string("max_particles: 0\n") + kMinimal);
  EXPECT_EQ(
      parseScene(std::string("integrator: {method: rk4}\n") + kMinimal, "x.yaml").integrator.method,
      IntegratorMethod::kRk4);
  EXPECT_EQ(
      parseScene(std::string("integrator: {method: xpbd, substeps: 7}\n") + kMinimal, "x.yaml")
          .integrator.substeps,
      7);
  EXPECT_NE(errorOf(std::string("integrator: {method: rk5}\n") + kMinimal).find("rk5"),
            std::string::npos);
}

TEST(Scene, MotionAndRespiration) {
  const MotionConfig m = parseMotion(R"(
type: keyframes
interpolation: cubic
loop: true
keyframes:
  - {time: 0, position: [0, 0, 0]}
  - {time: 1, position: [0, 0, 0.01], rpy: [0, 0, 0.1]}
  - {time: 2, position: [0, 0, 0]}
)");
  EXPECT_EQ(m.type, MotionConfig::Type::kKeyframes);
  EXPECT_EQ(m.keyframes.size(), 3u);
  EXPECT_EQ(m.interpolation, Interpolation::kCubic);
  EXPECT_THROW(parseMotion("type: keyframes\nkeyframes: [{time: 1}, {time: 0.5}]"), ConfigError);
  const MotionConfig r =
      parseMotion("{type: respiration, direction: [0, 0, -2], travel: 0.02, expansion: 0.05}");
  EXPECT_NEAR(r.direction.z(), -1.0, 1e-15);
  EXPECT_DOUBLE_EQ(r.travel, 0.02);
  EXPECT_DOUBLE_EQ(r.lag, 0.0);
  EXPECT_DOUBLE_EQ(parseMotion("{type: respiration, travel: 0.01, lag: 0.25}").lag, 0.25);
  EXPECT_FALSE(r.expansion_axes);
  // expansion per axis: [ex, ey, ez], `expansion` itself then 0.
  const MotionConfig ax = parseMotion("{type: respiration, expansion: [0.03, 0.02, -0.1]}");
  ASSERT_TRUE(ax.expansion_axes);
  EXPECT_EQ(*ax.expansion_axes, Vec3(0.03, 0.02, -0.1));
  EXPECT_EQ(ax.expansion, 0.0);
  try {
    parseMotion("{type: respiration, travel: 0.01, lag: -0.1}");
    ADD_FAILURE() << "a negative lag was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("lag"), std::string::npos) << e.what();
  }
  const RespirationConfig c = parseRespiration("{model: lujan, period: 4, amplitude: 1, n: 3}");
  EXPECT_EQ(c.model, RespirationConfig::Model::kLujan);
  EXPECT_EQ(c.n, 3);
  EXPECT_THROW(parseRespiration("{model: lujan, n: 9}"), ConfigError);
  EXPECT_THROW(parseRespiration("{model: sinusoid, n: 2}"), ConfigError);  // n is Lujan's
  EXPECT_THROW(parseRespiration("{model: trace}"), ConfigError);           // file required
}

// The config errors of the per-axis expansion, word for word.
TEST(SceneConfig, PerAxisExpansionErrors) {
  auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message([] { parseMotion("{type: respiration, expansion: [0.1, 0.2]}"); }),
            "<motion>: motion.expansion: must be a number (uniform) or a list of 3 numbers "
            "[ex, ey, ez] (per axis) (line 1)");
  EXPECT_EQ(message([] { parseMotion("{type: respiration, expansion: [0, 2, 0]}"); }),
            "<motion>: motion.expansion[1]: out of range: 2 not in [-0.5, 1] (line 1)");
  EXPECT_EQ(message([] { parseMotion("{type: respiration, expansion: [0, .nan, 0]}"); }),
            "<motion>: motion.expansion[1]: must not be NaN (line 1)");
  // Each scale must stay > 0 over the signal's range (here a up to 3).
  const std::string scene = R"yaml(
respiration: {model: sinusoid, period: 4, amplitude: 3}
obstacles:
  - {name: floor, type: plane}
  - name: dome
    type: sphere
    radius: 0.1
    motion: {type: respiration, expansion: EXPANSION}
)yaml";
  auto with = [&](const std::string& e) {
    std::string y = scene;
    y.replace(y.find("EXPANSION"), 9, e);
    return y;
  };
  EXPECT_EQ(message([&] { parseScene(with("[0.1, 0, -0.4]"), "d.yaml"); }),
            "d.yaml: obstacles[1].motion.expansion: obstacle 'dome': scale_z = 1 + e_z a is -0.2 "
            "at a = 3 (e_z = -0.4); it must stay > 0 over the respiration amplitude range [0, 3]");
  EXPECT_EQ(message([&] { parseScene(with("-0.5"), "d.yaml"); }),
            "d.yaml: obstacles[1].motion.expansion: obstacle 'dome': scale = 1 + e a is -0.5 at "
            "a = 3 (e = -0.5); it must stay > 0 over the respiration amplitude range [0, 3]");
  EXPECT_EQ(message([&] { parseScene(with("[0.1, 0, -0.3]"), "d.yaml"); }), "no error");
  // A live signal: the nominal range [0, 1] (plus the baseline).
  RespirationConfig live;
  live.model = RespirationConfig::Model::kLive;
  live.baseline = 0.5;
  EXPECT_EQ(live.amplitudeRange(), std::make_pair(0.5, 1.5));
}

TEST(Scene, ScaleResolution) {
  SceneConfig s = parseScene(kMinimal, "scene.yaml");
  scaleSceneResolution(&s, 8.0);
  EXPECT_NEAR(s.organs[0].layers[0].radius, 0.0015, 1e-15);
  EXPECT_NEAR(s.integrator.dt, 0.5e-4, 1e-18);
  EXPECT_THROW(scaleSceneResolution(&s, -1.0), InvalidArgument);
}

// Every shipped scene loads.
TEST(Scene, EveryShippedSceneLoads) {
  const std::string dir = std::string(POM_SOURCE_DIR) + "/config/scenarios";
  DIR* d = opendir(dir.c_str());
  ASSERT_NE(d, nullptr) << dir;
  int n = 0;
  while (dirent* e = readdir(d)) {
    const std::string f = e->d_name;
    if (f.size() < 6 || f.substr(f.size() - 5) != ".yaml") continue;
    SCOPED_TRACE(f);
    EXPECT_NO_THROW(loadScene(dir + "/" + f));
    ++n;
  }
  closedir(d);
  EXPECT_GE(n, 5);
}

TEST(Scene, TypoOfRequiredKeyIsReportedAsUnknown) {
  const std::string e = errorOf(replaced(kMinimal, "name: ball", "nme: ball"));
  EXPECT_NE(e.find("organs[0]: unknown key 'nme' (did you mean 'name'?)"), std::string::npos) << e;
}

// obstacles[].contact_grid / contact_tolerance (mesh and shape obstacles): defaults, ranges, and
// errors that name the key; other types refuse the keys.
TEST(Scene, ObstacleContactGridKeys) {
  const std::string shape = "{name: wall, type: shape, shape: \"sphere:r=0.05\"";
  auto scene = [&](const std::string& extra) {
    return replaced(
        kMinimal, "{name: floor, type: plane, normal: [0, 0, 1], restitution: 0.1, friction: 0.2}",
        shape + extra + "}");
  };
  const SceneConfig d = parseScene(scene(""), "x.yaml");
  EXPECT_DOUBLE_EQ(d.obstacles[0].contact_grid, 0.004);
  EXPECT_DOUBLE_EQ(d.obstacles[0].contact_tolerance, 1e-4);
  const SceneConfig g =
      parseScene(scene(", contact_grid: 0.002, contact_tolerance: 5.0e-5"), "x.yaml");
  EXPECT_DOUBLE_EQ(g.obstacles[0].contact_grid, 0.002);
  EXPECT_DOUBLE_EQ(g.obstacles[0].contact_tolerance, 5e-5);
  EXPECT_DOUBLE_EQ(parseScene(scene(", contact_grid: 0"), "x.yaml").obstacles[0].contact_grid, 0.0);
  const std::string e1 = errorOf(scene(", contact_grid: 0.0001"));
  EXPECT_NE(e1.find("obstacles[0].contact_grid"), std::string::npos) << e1;
  EXPECT_NE(e1.find("[0.0005, 0.05]"), std::string::npos) << e1;
  const std::string e2 = errorOf(scene(", contact_grid: 0.2"));
  EXPECT_NE(e2.find("obstacles[0].contact_grid: out of range"), std::string::npos) << e2;
  const std::string e3 = errorOf(scene(", contact_tolerance: 0"));
  EXPECT_NE(e3.find("obstacles[0].contact_tolerance: out of range"), std::string::npos) << e3;
  const std::string e4 =
      errorOf(replaced(kMinimal, "friction: 0.2}", "friction: 0.2, contact_grid: 0.004}"));
  EXPECT_NE(e4.find("contact_grid"), std::string::npos) << e4;  // a plane has no contact grid
}
