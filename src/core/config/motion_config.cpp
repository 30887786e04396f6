// The `motion` of an obstacle and the scene's `respiration` driver.
#include "scene_sections.hpp"

namespace particle_organ_model {
namespace core {
namespace config_yaml {

MotionConfig readMotion(Reader r, const std::string& base_dir) {
  (void)base_dir;
  MotionConfig m;
  r.expectMap();
  const std::string type = r.choice("type", "static", {"static", "keyframes", "respiration"});
  if (type == "static") {
    m.type = MotionConfig::Type::kStatic;
  } else if (type == "keyframes") {
    m.type = MotionConfig::Type::kKeyframes;
    Reader ks = r.required("keyframes");
    if (!ks.node().IsSequence() || ks.size() < 1) ks.fail("must be a non-empty list");
    for (std::size_t i = 0; i < ks.size(); ++i) {
      Reader k = ks.at(i);
      k.expectMap();
      KeyframeConfig kf;
      kf.time = k.required("time").asDouble();
      if (!std::isfinite(kf.time)) k.failKey("time", "must be finite");
      const Vec3 p = k.vec3("position", Vec3::Zero());
      const Vec3 rpy = k.vec3("rpy", Vec3::Zero());
      kf.pose = makePose(p, rpy);
      k.finish();
      if (!m.keyframes.empty() && !(kf.time > m.keyframes.back().time))
        k.failKey("time", "keyframe times must increase strictly");
      m.keyframes.push_back(kf);
    }
    const std::string interp = r.choice("interpolation", "linear", {"linear", "cubic"});
    m.interpolation = interp == "cubic" ? Interpolation::kCubic : Interpolation::kLinear;
    m.loop = r.boolean("loop", false);
    if (m.loop && !(m.keyframes.back().time > 0.0))
      r.failKey("loop", "a looping trajectory needs a last keyframe time > 0");
  } else {
    m.type = MotionConfig::Type::kRespiration;
    Vec3 d = r.vec3("direction", Vec3(0, 0, -1));
    if (!(d.norm() > 1e-12)) r.failKey("direction", "must be a non-zero vector");
    m.direction = d.normalized();
    m.travel = r.number("travel", 0.0, -1.0, 1.0);
    // expansion: a number (uniform scaling) or [ex, ey, ez] (per axis of the patient frame),
    // each in [-0.5, 1]; SceneConfig::validate checks the scales over the signal's range.
    if (r.has("expansion") && r.child("expansion").node().IsSequence()) {
      const Reader e = r.child("expansion");
      if (e.size() != 3)
        e.fail("must be a number (uniform) or a list of 3 numbers [ex, ey, ez] (per axis)");
      const Vec3 v = e.asVec3();
      for (int i = 0; i < 3; ++i) {
        if (v[i] < -0.5 || v[i] > 1.0) {
          std::ostringstream os;
          os << "out of range: " << v[i] << " not in [-0.5, 1]";
          e.at(i).fail(os.str());
        }
      }
      m.expansion_axes = v;
    } else {
      m.expansion = r.number("expansion", 0.0, -0.5, 1.0);
    }
    if (r.has("center")) m.center = r.child("center").asVec3();
    m.lag = r.number("lag", 0.0, 0.0, 10.0);
  }
  r.finish();
  return m;
}

RespirationConfig readRespiration(Reader r, const std::string& base_dir) {
  RespirationConfig c;
  r.expectMap();
  const std::string model =
      r.choice("model", "none", {"none", "lujan", "sinusoid", "trace", "live"});
  if (model == "none") c.model = RespirationConfig::Model::kNone;
  if (model == "lujan") c.model = RespirationConfig::Model::kLujan;
  if (model == "sinusoid") c.model = RespirationConfig::Model::kSinusoid;
  if (model == "trace") c.model = RespirationConfig::Model::kTrace;
  if (model == "live") c.model = RespirationConfig::Model::kLive;
  const bool periodic = model == "lujan" || model == "sinusoid";
  if (periodic) {
    c.period = r.number("period", 4.0, 0.0, 600.0, true);
    c.amplitude = r.number("amplitude", 1.0, 0.0, 1e3);
  } else if (model == "trace") {
    c.amplitude = r.number("amplitude", 1.0, 0.0, 1e3);
  }
  if (model == "lujan") {
    c.n = r.integer("n", 2, 1, 6);
    c.phi = r.number("phi", 0.0, -1e3, 1e3);
  }
  if (model == "sinusoid") c.phase = r.number("phase", 0.0, -1e3, 1e3);
  if (model != "none") c.baseline = r.number("baseline", 0.0, -1e3, 1e3);
  if (model == "trace") {
    c.trace_file = resolvePath(base_dir, r.required("file").asString());
    c.loop = r.boolean("loop", true);
    c.normalize = r.boolean("normalize", false);
  }
  r.finish();
  return c;
}

}  // namespace config_yaml

MotionConfig parseMotion(const std::string& yaml_text, const std::string& base_dir) {
  YAML::Node root = config_yaml::parseYaml(yaml_text, "motion");
  return config_yaml::readMotion(config_yaml::Reader(root, "motion", "<motion>"), base_dir);
}

RespirationConfig parseRespiration(const std::string& yaml_text, const std::string& base_dir) {
  YAML::Node root = config_yaml::parseYaml(yaml_text, "respiration");
  return config_yaml::readRespiration(config_yaml::Reader(root, "respiration", "<respiration>"),
                                      base_dir);
}

}  // namespace core
}  // namespace particle_organ_model
