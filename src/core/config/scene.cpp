// Strict scene loader: every key is read through a Reader that records it; a key never read is an
// error (a typo in a patient config must not be silently ignored).
#include "particle_organ_model/core/config/scene.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "particle_organ_model/core/common/bounded_read.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/shapes/rtstruct.hpp"

namespace particle_organ_model {
namespace core {
namespace {

std::string joinPath(const std::string& base, const std::string& key) {
  if (base.empty()) return key;
  return base + "." + key;
}

bool isAbsolute(const std::string& p) { return !p.empty() && p[0] == '/'; }

std::string resolvePath(const std::string& base_dir, const std::string& p) {
  if (p.empty() || isAbsolute(p) || base_dir.empty() || base_dir == ".") return p;
  return base_dir + "/" + p;
}

std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

/// A YAML map (or scalar/sequence) with its key path; records the keys read.
class Reader {
 public:
  Reader(YAML::Node node, std::string path, std::string source)
      : node_(std::move(node)), path_(std::move(path)), source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& what) const {
    std::ostringstream os;
    os << source_ << ": " << (path_.empty() ? std::string("<root>") : path_) << ": " << what;
    if (node_.Mark().line >= 0) os << " (line " << node_.Mark().line + 1 << ")";
    throw ConfigError(os.str());
  }
  [[noreturn]] void failKey(const std::string& key, const std::string& what) const {
    child(key, false).fail(what);
  }

  const std::string& path() const { return path_; }
  const std::string& source() const { return source_; }
  const YAML::Node& node() const { return node_; }

  void expectMap() const {
    if (!node_.IsMap()) fail("must be a map of keys");
  }
  bool has(const std::string& key) {
    expectMap();
    used_.insert(key);
    return static_cast<bool>(node_[key]) && !node_[key].IsNull();
  }
  Reader child(const std::string& key, bool mark = true) const {
    if (mark) used_.insert(key);
    YAML::Node c = node_.IsMap() ? node_[key] : YAML::Node();
    return Reader(c, joinPath(path_, key), source_);
  }
  std::size_t size() const { return node_.IsSequence() ? node_.size() : 0; }
  Reader at(std::size_t i) const {
    return Reader(node_[i], path_ + "[" + std::to_string(i) + "]", source_);
  }
  Reader required(const std::string& key) {
    if (!has(key)) {
      // A typo of a required key is reported as the unknown key it is.
      for (auto it = node_.begin(); it != node_.end(); ++it) {
        const std::string k = it->first.Scalar();
        if (!used_.count(k) && editDistance(k, key) <= 2) {
          std::ostringstream os;
          os << source_ << ": " << (path_.empty() ? std::string("<root>") : path_)
             << ": unknown key '" << k << "' (did you mean '" << key << "'?)";
          if (it->first.Mark().line >= 0) os << " (line " << it->first.Mark().line + 1 << ")";
          throw ConfigError(os.str());
        }
      }
      fail("missing required key '" + key + "'");
    }
    return child(key);
  }

  // --- scalars ---
  double asDouble() const {
    if (!node_.IsScalar()) fail("must be a number");
    double v;
    try {
      const std::string s = node_.Scalar();
      if (s == ".inf" || s == "inf" || s == "+.inf") return std::numeric_limits<double>::infinity();
      v = node_.as<double>();
    } catch (const YAML::Exception&) {
      fail("must be a number (got '" + node_.Scalar() + "')");
    }
    if (std::isnan(v)) fail("must not be NaN");
    return v;
  }
  int asInt() const {
    if (!node_.IsScalar()) fail("must be an integer");
    try {
      return node_.as<int>();
    } catch (const YAML::Exception&) {
      fail("must be an integer (got '" + node_.Scalar() + "')");
    }
  }
  bool asBool() const {
    if (!node_.IsScalar()) fail("must be true or false");
    try {
      return node_.as<bool>();
    } catch (const YAML::Exception&) {
      fail("must be true or false (got '" + node_.Scalar() + "')");
    }
  }
  std::string asString() const {
    if (!node_.IsScalar()) fail("must be a string");
    return node_.Scalar();
  }
  Vec3 asVec3() const {
    if (!node_.IsSequence() || node_.size() != 3) fail("must be a list of 3 numbers [x, y, z]");
    Vec3 v;
    for (int i = 0; i < 3; ++i) {
      v[i] = at(i).asDouble();
      if (!std::isfinite(v[i])) at(i).fail("must be finite");
    }
    return v;
  }

  // --- keyed helpers ---
  double number(const std::string& key, double def) {
    return has(key) ? child(key).asDouble() : def;
  }
  /// A number that must lie in [lo, hi] (finite unless hi is infinite).
  double number(const std::string& key, double def, double lo, double hi, bool lo_open = false) {
    if (!has(key)) return def;
    Reader c = child(key);
    const double v = c.asDouble();
    if (v < lo || v > hi || (lo_open && v == lo) || (std::isinf(v) && !std::isinf(hi))) {
      std::ostringstream os;
      os << "out of range: " << v << " not in " << (lo_open ? "(" : "[") << lo << ", " << hi << "]";
      c.fail(os.str());
    }
    return v;
  }
  std::optional<double> optNumber(const std::string& key, double lo, double hi,
                                  bool lo_open = false) {
    if (!has(key)) return std::nullopt;
    return number(key, 0.0, lo, hi, lo_open);
  }
  int integer(const std::string& key, int def, int lo, int hi) {
    if (!has(key)) return def;
    Reader c = child(key);
    const int v = c.asInt();
    if (v < lo || v > hi) {
      c.fail("out of range: " + std::to_string(v) + " not in [" + std::to_string(lo) + ", " +
             std::to_string(hi) + "]");
    }
    return v;
  }
  bool boolean(const std::string& key, bool def) { return has(key) ? child(key).asBool() : def; }
  std::string string(const std::string& key, const std::string& def) {
    return has(key) ? child(key).asString() : def;
  }
  std::string choice(const std::string& key, const std::string& def,
                     const std::vector<std::string>& allowed) {
    if (!has(key)) return def;
    Reader c = child(key);
    const std::string v = c.asString();
    for (const auto& a : allowed)
      if (a == v) return v;
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    c.fail("unknown value '" + v + "' (expected one of: " + list + ")");
  }
  Vec3 vec3(const std::string& key, const Vec3& def) {
    return has(key) ? child(key).asVec3() : def;
  }

  /// Every key present must have been read.
  void finish() const {
    if (!node_.IsMap()) return;
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      const std::string k = it->first.Scalar();
      if (!used_.count(k)) {
        std::ostringstream os;
        os << source_ << ": " << (path_.empty() ? std::string("<root>") : path_)
           << ": unknown key '" << k << "'";
        if (it->first.Mark().line >= 0) os << " (line " << it->first.Mark().line + 1 << ")";
        throw ConfigError(os.str());
      }
    }
  }

 private:
  YAML::Node node_;
  std::string path_;
  std::string source_;
  mutable std::set<std::string> used_;
};

constexpr double kInf = std::numeric_limits<double>::infinity();

Isometry3 readPose(Reader r) {
  r.expectMap();
  const Vec3 p = r.vec3("position", Vec3::Zero());
  const Vec3 rpy = r.vec3("rpy", Vec3::Zero());
  Isometry3 pose = makePose(p, rpy);
  if (r.has("quaternion")) {
    if (r.has("rpy")) r.failKey("quaternion", "give either rpy or quaternion, not both");
    Reader q = r.child("quaternion");
    if (!q.node().IsSequence() || q.size() != 4) q.fail("must be [x, y, z, w]");
    Eigen::Quaterniond quat(q.at(3).asDouble(), q.at(0).asDouble(), q.at(1).asDouble(),
                            q.at(2).asDouble());
    if (!(quat.norm() > 1e-9) || !std::isfinite(quat.norm())) q.fail("must have a non-zero norm");
    pose.linear() = quat.normalized().toRotationMatrix();
  }
  r.finish();
  return pose;
}

double readUnits(Reader& r, const std::string& key, double def) {
  if (!r.has(key)) return def;
  Reader c = r.child(key);
  const std::string u = c.asString();
  if (u == "m") return 1.0;
  if (u == "cm") return 0.01;
  if (u == "mm") return 0.001;
  c.fail("unknown units '" + u + "' (expected m, cm or mm)");
}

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
    m.expansion = r.number("expansion", 0.0, -0.5, 1.0);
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

ZoneParams readZoneParams(Reader& r) {
  ZoneParams p;
  p.mass = r.optNumber("mass", 0.0, 1e3, true);
  p.radius = r.optNumber("radius", 0.0, 1.0, true);
  p.ks = r.optNumber("ks", 0.0, 1e9);
  p.kd = r.optNumber("kd", 0.0, 1e6);
  p.cohesion = r.optNumber("cohesion", 0.0, kInf, true);
  p.drag = r.optNumber("drag", 0.0, 1e6);
  if (r.has("lj")) {
    Reader lj = r.child("lj");
    lj.expectMap();
    p.lj_m = lj.optNumber("m", 0.0, 64.0, true);
    p.lj_n = lj.optNumber("n", 0.0, 64.0, true);
    p.lj_e = lj.optNumber("e", 0.0, 1e3);
    lj.finish();
  }
  return p;
}

LinkConfig readLinks(Reader r) {
  LinkConfig l;
  r.expectMap();
  const std::string mode = r.choice("mode", "lj", {"springs", "lj"});
  l.mode = mode == "springs" ? LinkMode::kSprings : LinkMode::kLennardJones;
  l.drag = r.number("drag", 0.0, 0.0, 1e6);
  if (r.has("springs")) {
    Reader s = r.child("springs");
    s.expectMap();
    l.ks = s.optNumber("ks", 0.0, 1e9);
    l.kd = s.number("kd", l.kd, 0.0, 1e6);
    l.cohesion = s.number("cohesion", l.cohesion, 0.0, kInf, true);
    l.link_range = s.number("range", l.link_range, 1.0, 3.0);
    s.finish();
  }
  if (r.has("lj")) {
    Reader s = r.child("lj");
    s.expectMap();
    l.lj_m = s.optNumber("m", 0.0, 64.0, true);
    l.lj_n = s.optNumber("n", 0.0, 64.0, true);
    l.lj_e = s.optNumber("e", 0.0, 1e3, true);
    l.cutoff = s.number("cutoff", l.cutoff, 1.0, 3.0, true);
    s.finish();
    if (l.lj_m && l.lj_n && !(*l.lj_m > *l.lj_n)) s.fail("m must be greater than n");
  }
  r.finish();
  return l;
}

/// `tracked_points`: a list of `{name, position: [x, y, z]}` or `{rtstruct: FILE, roi: NAME}`
/// (the ROI's point marker, read now; `name` defaults to the ROI name).
std::vector<TrackedPointConfig> readTrackedPoints(Reader ts, const std::string& base_dir) {
  if (!ts.node().IsSequence()) ts.fail("must be a list");
  std::vector<TrackedPointConfig> out;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    Reader t = ts.at(i);
    t.expectMap();
    TrackedPointConfig tc;
    if (t.has("rtstruct")) {
      if (t.has("position")) t.failKey("position", "give position or rtstruct, not both");
      tc.rtstruct_file = resolvePath(base_dir, t.child("rtstruct").asString());
      tc.roi = t.required("roi").asString();
      tc.name = t.string("name", tc.roi);
      try {
        tc.position = readRtStructMarker(tc.rtstruct_file, tc.roi);
      } catch (const Error& e) {
        // A file that is missing or not an RTSTRUCT is named under `rtstruct`, the rest under
        // `roi`.
        const bool file =
            e.code() == ErrorCode::kFileNotFound || e.code() == ErrorCode::kParseError;
        t.failKey(file ? "rtstruct" : "roi", e.what());
      }
    } else {
      tc.name = t.required("name").asString();
      tc.position = t.required("position").asVec3();
    }
    t.finish();
    out.push_back(tc);
  }
  return out;
}

/// `targets`: a list of `{name, organ, zone}` or `{name, organ, tracked_points: [names]}`; the
/// names are checked against the organs in SceneConfig::validate().
std::vector<TargetConfig> readTargets(Reader ts) {
  if (!ts.node().IsSequence()) ts.fail("must be a list of targets");
  std::vector<TargetConfig> out;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    Reader t = ts.at(i);
    t.expectMap();
    TargetConfig tc;
    tc.name = t.required("name").asString();
    if (tc.name.empty()) t.failKey("name", "must not be empty");
    tc.organ = t.required("organ").asString();
    const bool zone = t.has("zone"), points = t.has("tracked_points");
    if (zone == points) t.fail("needs exactly one of: zone, tracked_points");
    if (zone) tc.zone = t.child("zone").asString();
    if (points) {
      Reader ps = t.child("tracked_points");
      if (!ps.node().IsSequence() || ps.size() < 1)
        ps.fail("must be a non-empty list of tracked point names");
      for (std::size_t k = 0; k < ps.size(); ++k) tc.tracked_points.push_back(ps.at(k).asString());
    }
    t.finish();
    out.push_back(tc);
  }
  return out;
}

/// An organ's `layers` or a layer file's: the one layer reader (LayerConfig's rule).
std::vector<LayerConfig> readLayers(Reader ls) {
  if (!ls.node().IsSequence() || ls.size() < 1) ls.fail("must be a non-empty list of layers");
  std::vector<LayerConfig> layers;
  for (std::size_t i = 0; i < ls.size(); ++i) {
    Reader l = ls.at(i);
    l.expectMap();
    LayerConfig lc;
    lc.name = l.string("name", "layer" + std::to_string(i));
    if (lc.name.empty()) l.failKey("name", "must not be empty");
    lc.radius = l.required("radius").asDouble();
    if (!(lc.radius > 0.0 && lc.radius < 1.0)) l.failKey("radius", "must be in (0, 1) m");
    lc.density = l.number("density", 0.0, 0.0, 1e5, true);
    lc.mass = l.number("mass", 0.0, 0.0, 1e3, true);
    if (l.has("density") && l.has("mass")) l.failKey("mass", "give density or mass, not both");
    lc.band_min = l.number("band_min", -1.0, 0.0, 10.0);
    if (l.has("band_max")) {
      lc.band_max = l.number("band_max", kInf, 0.0, kInf, true);
      lc.band_max_set = true;
    }
    if (l.has("lj")) {
      Reader lj = l.child("lj");
      lj.expectMap();
      lc.lj_m = lj.optNumber("m", 0.0, 64.0, true);
      lc.lj_n = lj.optNumber("n", 0.0, 64.0, true);
      lc.lj_e = lj.optNumber("e", 0.0, 1e3, true);
      lj.finish();
      if (lc.lj_m && lc.lj_n && !(*lc.lj_m > *lc.lj_n)) {
        lj.failKey("m", "must be greater than lj.n (m " + formatNumber(*lc.lj_m) + ", n " +
                            formatNumber(*lc.lj_n) + ")");
      }
    }
    l.finish();
    layers.push_back(lc);
  }
  return layers;
}

OrganConfig readOrgan(Reader r, const std::string& base_dir) {
  OrganConfig o;
  r.expectMap();
  o.name = r.required("name").asString();
  if (o.name.empty()) r.failKey("name", "must not be empty");
  int sources = 0;
  if (r.has("shape")) {
    o.shape = r.child("shape").asString();
    ++sources;
  }
  if (r.has("mesh")) {
    o.mesh_file = resolvePath(base_dir, r.child("mesh").asString());
    ++sources;
  }
  if (r.has("model")) {
    o.model_file = resolvePath(base_dir, r.child("model").asString());
    ++sources;
  }
  if (sources != 1) r.fail("needs exactly one boundary source: shape, mesh or model");
  o.mesh_units = readUnits(r, "units", 0.001);
  if (r.has("pose")) o.pose = readPose(r.child("pose"));
  o.fill = r.choice("fill", "lattice", {"lattice", "reconstruct"}) == "lattice"
               ? FillMode::kLattice
               : FillMode::kReconstruct;
  o.density = r.number("density", o.density, 0.0, 1e5, true);
  o.seed = static_cast<std::uint64_t>(r.integer("seed", 1, 0, 1 << 30));
  o.initial_velocity = r.vec3("velocity", Vec3::Zero());
  o.relax_steps = r.integer("relax_steps", 0, 0, 1000000);
  o.fill_grow_time = r.number("fill_grow_time", o.fill_grow_time, 0.0, 100.0, true);
  o.bulk_modulus = r.number("bulk_modulus", 0.0, 0.0, 1e12);
  if (o.model_file.empty()) {
    o.precision = r.number("precision", 0.0, 0.0, 1.0, true);
    if (!r.has("layers") && !(o.precision > 0.0))
      r.fail("needs 'layers' or 'precision' (the skin radius of the default layers)");
  }
  if (o.model_file.empty() && r.has("layers")) {
    o.layers = readLayers(r.child("layers"));
  } else if (r.has("layers")) {
    r.failKey("layers", "not allowed with 'model' (the saved model has its layers)");
  }
  if (r.has("links")) o.links = readLinks(r.child("links"));
  if (r.has("zones")) {
    Reader zs = r.child("zones");
    if (!zs.node().IsSequence()) zs.fail("must be a list of zones");
    for (std::size_t i = 0; i < zs.size(); ++i) {
      Reader z = zs.at(i);
      z.expectMap();
      ZoneConfig zc;
      zc.name = z.required("name").asString();
      int kinds = 0;
      if (z.has("layer")) {
        zc.kind = ZoneConfig::Kind::kLayer;
        zc.layer = z.child("layer").asString();
        ++kinds;
      }
      if (z.has("shape")) {
        zc.kind = ZoneConfig::Kind::kShape;
        zc.shape = z.child("shape").asString();
        ++kinds;
      }
      if (z.has("surface")) {
        zc.kind = ZoneConfig::Kind::kSurface;
        zc.surface_file = resolvePath(base_dir, z.child("surface").asString());
        ++kinds;
      }
      if (kinds != 1) z.fail("needs exactly one of: layer, shape, surface");
      zc.surface_units = readUnits(z, "units", 0.001);
      if (z.has("pose")) zc.pose = readPose(z.child("pose"));
      zc.params = readZoneParams(z);
      z.finish();
      o.zones.push_back(zc);
    }
  }
  if (r.has("tracked_points"))
    o.tracked_points = readTrackedPoints(r.child("tracked_points"), base_dir);
  if (r.has("surface")) {
    Reader s = r.child("surface");
    s.expectMap();
    o.surface.k = s.integer("k", o.surface.k, 1, 32);
    o.surface.power = s.number("power", o.surface.power, 0.0, 8.0);
    o.surface.resolution = s.number("resolution", 0.0, 0.0, 1.0);
    o.surface.implicit = s.boolean("implicit", false);
    o.surface.implicit_cell = s.number("implicit_cell", 0.0, 0.0, 1.0);
    if (s.has("color")) {
      const Vec3 c = s.child("color").asVec3();
      if (!(c.minCoeff() >= 0.0 && c.maxCoeff() <= 1.0))
        s.child("color").fail("RGB components must be in [0, 1]");
      o.surface.color = c;
    }
    o.surface.alpha = s.number("alpha", -1.0, 0.0, 1.0);
    o.surface.particle_markers = s.boolean("particle_markers", true);
    s.finish();
  }
  r.finish();
  return o;
}

ObstacleConfig readObstacle(Reader r, const std::string& base_dir) {
  ObstacleConfig c;
  r.expectMap();
  c.name = r.required("name").asString();
  if (c.name.empty()) r.failKey("name", "must not be empty");
  if (!r.has("type")) r.fail("missing required key 'type'");
  const std::string type =
      r.choice("type", "", {"plane", "sphere", "capsule", "box", "mesh", "shape"});
  for (auto t :
       {ObstacleConfig::Type::kPlane, ObstacleConfig::Type::kSphere, ObstacleConfig::Type::kCapsule,
        ObstacleConfig::Type::kBox, ObstacleConfig::Type::kMesh, ObstacleConfig::Type::kShape}) {
    if (type == obstacleTypeName(t)) c.type = t;
  }
  if (r.has("pose")) c.pose = readPose(r.child("pose"));
  c.restitution = r.number("restitution", 0.0, 0.0, 1.0);
  c.friction = r.number("friction", 0.0, 0.0, 1e3);
  if (c.type == ObstacleConfig::Type::kPlane) {
    Vec3 n = r.vec3("normal", Vec3::UnitZ());
    if (!(n.norm() > 1e-12)) r.failKey("normal", "must be a non-zero vector");
    c.normal = n.normalized();
    c.size = r.number("size", c.size, 0.0, 100.0, true);
  } else if (c.type == ObstacleConfig::Type::kSphere) {
    c.radius = r.required("radius").asDouble();
    if (!(c.radius > 0.0 && c.radius < 100.0)) r.failKey("radius", "must be in (0, 100) m");
  } else if (c.type == ObstacleConfig::Type::kCapsule) {
    c.radius = r.required("radius").asDouble();
    if (!(c.radius > 0.0 && c.radius < 100.0)) r.failKey("radius", "must be in (0, 100) m");
    c.length = r.number("length", 0.0, 0.0, 100.0);
  } else if (c.type == ObstacleConfig::Type::kBox) {
    c.half_extents = r.required("half_extents").asVec3();
    if ((c.half_extents.array() <= 0.0).any())
      r.failKey("half_extents", "every half extent must be > 0");
  } else if (c.type == ObstacleConfig::Type::kMesh) {
    c.mesh_file = resolvePath(base_dir, r.required("file").asString());
    c.mesh_units = readUnits(r, "units", 0.001);
  } else if (c.type == ObstacleConfig::Type::kShape) {
    c.shape = r.required("shape").asString();
  }
  if (r.has("motion")) c.motion = readMotion(r.child("motion"), base_dir);
  r.finish();
  return c;
}

std::string dirOf(const std::string& path) {
  const auto p = path.find_last_of('/');
  if (p == std::string::npos) return ".";
  if (p == 0) return "/";
  return path.substr(0, p);
}

std::string baseName(const std::string& path) {
  const auto p = path.find_last_of('/');
  return p == std::string::npos ? path : path.substr(p + 1);
}

YAML::Node parseYaml(const std::string& text, const std::string& source) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ParseError(source + ": not valid YAML: " + e.what());
  }
}

}  // namespace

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
}

const char* obstacleTypeName(ObstacleConfig::Type type) {
  switch (type) {
    case ObstacleConfig::Type::kPlane:
      return "plane";
    case ObstacleConfig::Type::kSphere:
      return "sphere";
    case ObstacleConfig::Type::kCapsule:
      return "capsule";
    case ObstacleConfig::Type::kBox:
      return "box";
    case ObstacleConfig::Type::kMesh:
      return "mesh";
    case ObstacleConfig::Type::kShape:
      return "shape";
  }
  return "?";
}

const char* fillModeName(FillMode fill) {
  return fill == FillMode::kLattice ? "lattice" : "reconstruct";
}

std::vector<LayerConfig> parseLayerConfigs(const std::string& yaml_text,
                                           const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ParseError(source + ": malformed YAML: " + e.what());
  }
  Reader r(root, "", source);
  if (!root.IsMap()) r.fail("the top level must be a map with key 'layers'");
  const bool has_layers = r.has("layers");
  r.finish();  // an unknown top-level key first: it may be the misspelt 'layers'
  if (!has_layers) r.fail("missing required key 'layers' (a list, innermost first)");
  return readLayers(r.child("layers"));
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
  if (r.has("respiration")) s.respiration = readRespiration(r.child("respiration"), base_dir);
  if (r.has("contact")) {
    Reader c = r.child("contact");
    c.expectMap();
    s.contact.e = c.number("e", s.contact.e, 0.0, 1e3);
    s.contact.m = c.number("m", s.contact.m, 0.0, 64.0, true);
    s.contact.n = c.number("n", s.contact.n, 0.0, 64.0, true);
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
    for (std::size_t i = 0; i < os.size(); ++i) s.organs.push_back(readOrgan(os.at(i), base_dir));
  }
  if (r.has("tracked_points"))
    s.tracked_points = readTrackedPoints(r.child("tracked_points"), base_dir);
  if (r.has("targets")) s.targets = readTargets(r.child("targets"));
  if (r.has("obstacles")) {
    Reader os = r.child("obstacles");
    if (!os.node().IsSequence()) os.fail("must be a list of obstacles");
    for (std::size_t i = 0; i < os.size(); ++i)
      s.obstacles.push_back(readObstacle(os.at(i), base_dir));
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

MotionConfig parseMotion(const std::string& yaml_text, const std::string& base_dir) {
  YAML::Node root = parseYaml(yaml_text, "motion");
  return readMotion(Reader(root, "motion", "<motion>"), base_dir);
}

RespirationConfig parseRespiration(const std::string& yaml_text, const std::string& base_dir) {
  YAML::Node root = parseYaml(yaml_text, "respiration");
  return readRespiration(Reader(root, "respiration", "<respiration>"), base_dir);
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
  }
  scene->contact.e /= factor;
  scene->integrator.dt /= c;
}

}  // namespace core
}  // namespace particle_organ_model
