// The strict YAML reader's helpers (yaml_reader.hpp).
#include "yaml_reader.hpp"

#include <algorithm>

#include "particle_organ_model/core/config/scene.hpp"

namespace particle_organ_model {
namespace core {
namespace config_yaml {

namespace {

bool isAbsolute(const std::string& p) { return !p.empty() && p[0] == '/'; }

}  // namespace

std::string joinPath(const std::string& base, const std::string& key) {
  if (base.empty()) return key;
  return base + "." + key;
}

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

}  // namespace config_yaml

}  // namespace core
}  // namespace particle_organ_model
