// The strict YAML reader of scene and patient configs (private to src/core/config/): every key
// is read through a Reader that records it, and a key never read is an error (a typo in a patient
// config must not be silently ignored). Each section of a config has its reader in its own file
// (scene_sections.hpp); parseScene (scene.cpp) composes them.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <limits>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {
namespace config_yaml {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// "base.key" ("key" when base is empty).
std::string joinPath(const std::string& base, const std::string& key);
/// p resolved against base_dir unless p is empty or absolute (or base_dir is "" or ".").
std::string resolvePath(const std::string& base_dir, const std::string& p);
/// Levenshtein distance (for "did you mean" on a misspelt required key).
std::size_t editDistance(const std::string& a, const std::string& b);
/// The directory of a path ("." for a bare name), and its last component.
std::string dirOf(const std::string& path);
std::string baseName(const std::string& path);
/// @throw ParseError "SOURCE: not valid YAML: ..."
YAML::Node parseYaml(const std::string& text, const std::string& source);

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

/// `pose: {position, rpy | quaternion}` (metres, radians).
Isometry3 readPose(Reader r);
/// `units: m | cm | mm` -> metres per unit (def when absent).
double readUnits(Reader& r, const std::string& key, double def);

}  // namespace config_yaml

}  // namespace core
}  // namespace particle_organ_model
