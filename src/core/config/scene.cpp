// A scene / patient config: parseScene composes the section readers (scene_sections.hpp, one
// file each) with the strict YAML reader (yaml_reader.hpp); this file reads the scene-level keys
// (duration, gravity, integrator, contact, output, events) and validates the whole.
#include "particle_organ_model/core/config/scene.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "particle_organ_model/core/common/bounded_read.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "scene_sections.hpp"

namespace particle_organ_model {
namespace core {

using config_yaml::baseName;
using config_yaml::dirOf;
using config_yaml::parseYaml;
using config_yaml::Reader;
using config_yaml::resolvePath;

Isometry3 makePose(const Vec3& position, const Vec3& rpy) {
  Isometry3 t = Isometry3::Identity();
  t.linear() =
      (Eigen::AngleAxisd(rpy.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(rpy.y(), Vec3::UnitY()) *
       Eigen::AngleAxisd(rpy.x(), Vec3::UnitX()))
          .toRotationMatrix();
  t.translation() = position;
  return t;
}

const char* integratorMethodName(IntegratorMethod method) {
  switch (method) {
    case IntegratorMethod::kExplicitEuler:
      return "explicit_euler";
    case IntegratorMethod::kSemiImplicitEuler:
      return "semi_implicit_euler";
    case IntegratorMethod::kVelocityVerlet:
      return "velocity_verlet";
    case IntegratorMethod::kRk4:
      return "rk4";
    case IntegratorMethod::kXpbd:
      return "xpbd";
  }
  return "?";
}

IntegratorMethod integratorMethodFromName(const std::string& name) {
  for (IntegratorMethod m :
       {IntegratorMethod::kExplicitEuler, IntegratorMethod::kSemiImplicitEuler,
        IntegratorMethod::kVelocityVerlet, IntegratorMethod::kRk4, IntegratorMethod::kXpbd})
    if (name == integratorMethodName(m)) return m;
  throw ConfigError("integrator.method: unknown method '" + name +
                    "' (explicit_euler, semi_implicit_euler, velocity_verlet, rk4, xpbd)");
}

void AttachConfig::validate(const std::string& what) const {
  auto bad = [&](const char* field, const std::string& why) {
    throw ConfigError(what + ".attach." + field + ": " + why);
  };
  if (!obstacles.empty() && !(stiffness > 0.0 && std::isfinite(stiffness)))
    bad("stiffness", "must be > 0 and finite");
  if (!(damping >= 0.0 && std::isfinite(damping))) bad("damping", "must be >= 0 and finite");
  if (!(band >= 0.0 && std::isfinite(band))) bad("band", "must be >= 0 and finite");
}

std::pair<double, double> RespirationConfig::amplitudeRange() const {
  if (model == Model::kNone) return {0.0, 0.0};
  if (model == Model::kLive) return {baseline, baseline + 1.0};
  return {baseline + std::min(0.0, amplitude), baseline + std::max(0.0, amplitude)};
}

double MotionConfig::smallestScale(const std::pair<double, double>& range) const {
  if (type != Type::kRespiration) return 1.0;
  const Vec3 e = expansion_axes ? *expansion_axes : Vec3::Constant(expansion);
  double s = 1.0;
  for (int k = 0; k < 3; ++k)
    for (double a : {range.first, range.second}) s = std::min(s, 1.0 + e[k] * a);
  return s;
}

void SceneConfig::validate() const {
  auto fail = [&](const std::string& path, const std::string& what) {
    throw ConfigError(source + ": " + path + ": " + what);
  };
  if (!(duration >= 0.0) || !std::isfinite(duration)) fail("duration", "must be >= 0 and finite");
  if (!(integrator.dt > 0.0) || !(integrator.dt <= 0.1))
    fail("integrator.dt", "must be in (0, 0.1] s");
  if (integrator.max_substeps < 1) fail("integrator.max_substeps", "must be >= 1");
  if (integrator.threads < 1) fail("integrator.threads", "must be >= 1");
  if (integrator.substeps < 1) fail("integrator.substeps", "must be >= 1");
  if (max_particles < 1) fail("max_particles", "must be >= 1");
  for (std::size_t i = 0; i < events.size(); ++i) {
    if (events[i].type == EventConfig::Type::kAddParticles &&
        static_cast<std::size_t>(std::max(events[i].count, 0)) > max_particles)
      fail("events[" + std::to_string(i) + "].count",
           std::to_string(events[i].count) +
               " particles is more than max_particles = " + std::to_string(max_particles));
  }
  if (!(output.interval > 0.0)) fail("output.interval", "must be > 0");
  if (!gravity.allFinite()) fail("gravity", "must be finite");
  std::set<std::string> names;
  for (std::size_t i = 0; i < organs.size(); ++i) {
    const std::string p = "organs[" + std::to_string(i) + "]";
    if (!names.insert(organs[i].name).second)
      fail(p + ".name", "duplicate name '" + organs[i].name + "'");
    for (std::size_t l = 0; l < organs[i].layers.size(); ++l)
      if (!(organs[i].layers[l].radius > 0.0))
        fail(p + ".layers[" + std::to_string(l) + "].radius", "must be > 0");
    std::set<std::string> tp;
    for (const auto& t : organs[i].tracked_points)
      if (!tp.insert(t.name).second) fail(p + ".tracked_points", "duplicate name '" + t.name + "'");
  }
  std::set<std::string> tp;
  for (std::size_t i = 0; i < tracked_points.size(); ++i) {
    const std::string& n = tracked_points[i].name;
    bool taken = !tp.insert(n).second;
    for (const auto& o : organs)
      for (const auto& t : o.tracked_points) taken = taken || t.name == n;
    if (taken) fail("tracked_points[" + std::to_string(i) + "].name", "duplicate name '" + n + "'");
  }
  std::set<std::string> target_names;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const TargetConfig& t = targets[i];
    const std::string p = "targets[" + std::to_string(i) + "]";
    if (!target_names.insert(t.name).second) fail(p + ".name", "duplicate name '" + t.name + "'");
    const OrganConfig* organ = nullptr;
    for (const auto& o : organs)
      if (o.name == t.organ) organ = &o;
    if (!organ) fail(p + ".organ", "unknown organ '" + t.organ + "'");
    if (t.zone.empty() == t.tracked_points.empty())
      fail(p, "needs exactly one of: zone, tracked_points");
    if (!t.zone.empty()) {
      const ZoneConfig* zone = nullptr;
      for (const auto& z : organ->zones)
        if (z.name == t.zone) zone = &z;
      if (!zone) fail(p + ".zone", "organ '" + t.organ + "' has no zone '" + t.zone + "'");
      if (zone->kind == ZoneConfig::Kind::kLayer)
        fail(p + ".zone", "zone '" + t.zone +
                              "' is a layer zone without a surface (give it a shape or surface)");
    }
    std::set<std::string> seen;
    for (std::size_t k = 0; k < t.tracked_points.size(); ++k) {
      const std::string& n = t.tracked_points[k];
      const std::string pk = p + ".tracked_points[" + std::to_string(k) + "]";
      if (!seen.insert(n).second) fail(pk, "duplicate point '" + n + "'");
      bool known = false;
      for (const auto& tp : organ->tracked_points) known = known || tp.name == n;
      for (const auto& tp : tracked_points) known = known || tp.name == n;
      if (!known)
        fail(pk, "unknown tracked point '" + n + "' (not in organ '" + t.organ +
                     "' nor in the scene's tracked_points)");
    }
  }
  std::set<std::string> onames;
  for (std::size_t i = 0; i < obstacles.size(); ++i)
    if (!onames.insert(obstacles[i].name).second)
      fail("obstacles[" + std::to_string(i) + "].name",
           "duplicate name '" + obstacles[i].name + "'");
  // A respiration driver's scale 1 + e a must stay > 0 (per axis) over the signal's range: the
  // obstacle's placement is inverted at every query.
  const std::pair<double, double> range = respiration.amplitudeRange();
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    const MotionConfig& m = obstacles[i].motion;
    if (m.type != MotionConfig::Type::kRespiration) continue;
    const Vec3 e = m.expansion_axes ? *m.expansion_axes : Vec3::Constant(m.expansion);
    if (!e.allFinite())
      fail("obstacles[" + std::to_string(i) + "].motion.expansion",
           "obstacle '" + obstacles[i].name + "': must be finite");
    for (int k = 0; k < (m.expansion_axes ? 3 : 1); ++k) {
      for (double a : {range.first, range.second}) {
        const double s = 1.0 + e[k] * a;
        if (s > 0.0) continue;
        const std::string k_ = m.expansion_axes ? std::string("_") + "xyz"[k] : "";
        fail("obstacles[" + std::to_string(i) + "].motion.expansion",
             "obstacle '" + obstacles[i].name + "': scale" + k_ + " = 1 + e" + k_ + " a is " +
                 formatNumber(s) + " at a = " + formatNumber(a) + " (e" + k_ + " = " +
                 formatNumber(e[k]) + "); it must stay > 0 over the respiration amplitude range [" +
                 formatNumber(range.first) + ", " + formatNumber(range.second) + "]");
      }
    }
  }
  for (std::size_t i = 0; i < organs.size(); ++i) {
    organs[i].attach.validate(source + ": organs[" + std::to_string(i) + "]");
    const std::vector<std::string>& att = organs[i].attach.obstacles;
    for (std::size_t k = 0; k < att.size(); ++k) {
      const std::string p =
          "organs[" + std::to_string(i) + "].attach.obstacles[" + std::to_string(k) + "]";
      if (!onames.count(att[k])) {
        std::string known;
        for (const auto& o : obstacles) known += (known.empty() ? "" : ", ") + o.name;
        fail(p, "unknown obstacle '" + att[k] +
                    "' (obstacles: " + (known.empty() ? "none" : known) + ")");
      }
      if (std::count(att.begin(), att.begin() + k, att[k]))
        fail(p, "duplicate obstacle '" + att[k] + "'");
    }
  }
}

SceneConfig parseScene(const std::string& yaml_text, const std::string& source,
                       const std::string& base_dir) {
  YAML::Node root = parseYaml(yaml_text, source);
  Reader r(root, "", source);
  if (!root.IsMap()) r.fail("a scene must be a YAML map");
  SceneConfig s;
  s.source = source;
  s.base_dir = base_dir;
  s.name = r.string("name", "");
  r.has("calibration");  // read by core/calib (calib/parameters.hpp), not by the scene
  s.duration = r.number("duration", 1.0, 0.0, 1e6);
  s.gravity = r.vec3("gravity", Vec3::Zero());
  s.max_particles = static_cast<std::size_t>(
      r.integer("max_particles", static_cast<int>(s.max_particles), 1, 100000000));
  if (r.has("integrator")) {
    Reader i = r.child("integrator");
    i.expectMap();
    s.integrator.method = integratorMethodFromName(
        i.choice("method", integratorMethodName(s.integrator.method),
                 {"explicit_euler", "semi_implicit_euler", "velocity_verlet", "rk4", "xpbd"}));
    s.integrator.substeps = i.integer("substeps", s.integrator.substeps, 1, 1000);
    s.integrator.dt = i.number("dt", s.integrator.dt, 0.0, 0.1, true);
    s.integrator.max_substeps = i.integer("max_substeps", s.integrator.max_substeps, 1, 1024);
    s.integrator.max_speed = i.number("max_speed", s.integrator.max_speed, 0.0, 1e4, true);
    s.integrator.threads = i.integer("threads", 1, 1, 256);
    i.finish();
  }
  if (r.has("respiration"))
    s.respiration = config_yaml::readRespiration(r.child("respiration"), base_dir);
  if (r.has("contact")) {
    Reader c = r.child("contact");
    c.expectMap();
    s.contact.e = c.number("e", s.contact.e, 0.0, 1e3);
    s.contact.m = c.number("m", s.contact.m, 0.0, 64.0, true);
    s.contact.n = c.number("n", s.contact.n, 0.0, 64.0, true);
    s.contact.broad_phase = c.boolean("broad_phase", true);
    s.contact.project_rest = c.boolean("project_rest", false);
    c.finish();
    if (!(s.contact.m > s.contact.n)) c.fail("m must be greater than n");
  }
  if (r.has("output")) {
    Reader o = r.child("output");
    o.expectMap();
    s.output.interval = o.number("interval", s.output.interval, 0.0, 1e6, true);
    if (o.has("csv")) s.output.csv = resolvePath(base_dir, o.child("csv").asString());
    o.finish();
  }
  if (r.has("organs")) {
    Reader os = r.child("organs");
    if (!os.node().IsSequence()) os.fail("must be a list of organs");
    for (std::size_t i = 0; i < os.size(); ++i)
      s.organs.push_back(config_yaml::readOrgan(os.at(i), base_dir));
  }
  if (r.has("tracked_points"))
    s.tracked_points = config_yaml::readTrackedPoints(r.child("tracked_points"), base_dir);
  if (r.has("targets")) s.targets = config_yaml::readTargets(r.child("targets"));
  if (r.has("obstacles")) {
    Reader os = r.child("obstacles");
    if (!os.node().IsSequence()) os.fail("must be a list of obstacles");
    for (std::size_t i = 0; i < os.size(); ++i)
      s.obstacles.push_back(config_yaml::readObstacle(os.at(i), base_dir));
  }
  if (r.has("events")) {
    Reader es = r.child("events");
    if (!es.node().IsSequence()) es.fail("must be a list of events");
    for (std::size_t i = 0; i < es.size(); ++i) {
      Reader e = es.at(i);
      e.expectMap();
      EventConfig ev;
      if (!e.has("type")) e.fail("missing required key 'type'");
      const std::string type = e.choice("type", "", {"add_particles", "remove_particles"});
      ev.type = type == "add_particles" ? EventConfig::Type::kAddParticles
                                        : EventConfig::Type::kRemoveParticles;
      ev.time = e.required("time").asDouble();
      if (!(ev.time >= 0.0) || !std::isfinite(ev.time))
        e.failKey("time", "must be >= 0 and finite");
      ev.organ = e.required("organ").asString();
      ev.where = e.required("where").asVec3();
      ev.region_radius = e.number("region_radius", ev.region_radius, 0.0, 10.0, true);
      ev.count = e.integer("count", 1, 1, 10000000);
      e.finish();
      bool known = false;
      for (const auto& o : s.organs) known = known || o.name == ev.organ;
      if (!known) e.failKey("organ", "unknown organ '" + ev.organ + "'");
      s.events.push_back(ev);
    }
    std::stable_sort(s.events.begin(), s.events.end(),
                     [](const EventConfig& a, const EventConfig& b) { return a.time < b.time; });
  }
  r.finish();
  s.validate();
  return s;
}

SceneConfig loadScene(const std::string& path) {
  const auto text = readRegularFile(path, kMaxTextFileBytes, "scene file");
  if (!text) throw Error(ErrorCode::kFileNotFound, path + ": cannot open scene file");
  return parseScene(*text, baseName(path), dirOf(path));
}

void scaleSceneResolution(SceneConfig* scene, double factor) {
  if (!(factor > 0.0) || !std::isfinite(factor))
    throw InvalidArgument("scale factor must be > 0 and finite");
  const double c = std::cbrt(factor);
  for (auto& o : scene->organs) {
    for (auto& l : o.layers) {
      l.radius /= c;
      l.mass /= factor;
      if (l.band_min > 0.0) l.band_min /= c;
      if (l.band_max_set) l.band_max /= c;
      if (l.lj_e) *l.lj_e /= factor;
    }
    if (o.links.ks) *o.links.ks /= c;
    o.links.kd /= c * c;
    if (o.links.lj_e) *o.links.lj_e /= factor;
    if (o.precision > 0.0) o.precision /= c;
    o.links.drag /= factor;
    for (auto& z : o.zones) {
      auto& p = z.params;
      if (p.radius) *p.radius /= c;
      if (p.mass) *p.mass /= factor;
      if (p.ks) *p.ks /= c;
      if (p.kd) *p.kd /= c * c;
      if (p.lj_e) *p.lj_e /= factor;
      if (p.drag) *p.drag /= factor;
    }
    if (o.surface.implicit_cell > 0.0) o.surface.implicit_cell /= c;
    // Attachment: a stiffness per unit area, so per particle with the area a particle covers.
    o.attach.stiffness /= c * c;
    o.attach.damping /= c * c;
    o.attach.band /= c;
  }
  scene->contact.e /= factor;
  scene->integrator.dt /= c;
}

}  // namespace core
}  // namespace particle_organ_model
