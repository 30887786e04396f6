#include "particle_organ_model/core/shapes/implicit_spec.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <set>
#include <sstream>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {
namespace {

struct KeySet {
  std::vector<std::string> required;
  std::map<std::string, double> optional;  // key -> default
};

const std::map<std::string, KeySet>& primitiveKeys() {
  static const std::map<std::string, KeySet> keys = {
      {"sphere", {{"r"}, {}}},
      {"ellipsoid", {{"a", "b", "c"}, {}}},
      {"box", {{"x", "y", "z"}, {{"round", 0.0}}}},
      {"capsule", {{"r", "length"}, {}}},
      {"torus", {{"R", "r"}, {}}},
      {"superquadric", {{"a", "b", "c", "e1", "e2"}, {}}},
  };
  return keys;
}

bool isCsgName(const std::string& s) {
  return s == "union" || s == "intersection" || s == "difference";
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

std::string expectedKeys(const KeySet& k) {
  std::vector<std::string> all = k.required;
  for (const auto& kv : k.optional) all.push_back(kv.first);
  all.insert(all.end(), {"center", "axis", "angle_deg"});
  return joined(all);
}

/// Recursive-descent parser over the spec with whitespace removed.
class Parser {
 public:
  explicit Parser(const std::string& spec) : original_(spec) {
    for (char c : spec) {
      if (!std::isspace(static_cast<unsigned char>(c))) text_.push_back(c);
    }
  }

  ShapeSpec parseAll() {
    if (text_.empty()) throw InvalidArgument("shape spec: empty");
    ShapeSpec s = parseShape();
    if (pos_ != text_.size()) fail("unexpected '" + text_.substr(pos_, 20) + "'");
    return s;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    // A long spec is cut in the message (the position says where the defect is).
    const std::string shown =
        original_.size() <= 160 ? original_ : original_.substr(0, 150) + "...";
    throw InvalidArgument("shape spec '" + shown + "': " + what + " (at character " +
                          std::to_string(pos_) + " ignoring spaces)");
  }

  bool peek(char c) const { return pos_ < text_.size() && text_[pos_] == c; }
  void expect(char c) {
    if (!peek(c)) {
      fail(std::string("expected '") + c + "'" +
           (pos_ < text_.size() ? ", got '" + std::string(1, text_[pos_]) + "'" : " at the end"));
    }
    ++pos_;
  }

  std::string identifier() {
    const std::size_t start = pos_;
    while (pos_ < text_.size() &&
           (std::isalnum(static_cast<unsigned char>(text_[pos_])) || text_[pos_] == '_')) {
      ++pos_;
    }
    if (pos_ == start) fail("expected a name");
    return text_.substr(start, pos_ - start);
  }

  ShapeSpec parseShape() {
    ShapeSpec s;
    s.type = identifier();
    if (isCsgName(s.type)) {
      // Bounded recursion: a hostile spec of 100000 nested unions must be refused, not overflow
      // the stack (found by the corpus; building and evaluating the tree recurse too).
      if (++depth_ > kMaxCsgDepth) {
        fail("CSG nested more than " + std::to_string(kMaxCsgDepth) + " levels deep");
      }
      expect('(');
      s.children.push_back(parseShape());
      while (peek('|')) {
        ++pos_;
        s.children.push_back(parseShape());
      }
      expect(')');
      if (s.children.size() < 2) fail(s.type + " needs at least 2 shapes separated by '|'");
      --depth_;
      if (peek(':')) {
        ++pos_;
        parseParams(&s, /*pose_only=*/true);
      }
      return s;
    }
    if (!primitiveKeys().count(s.type)) {
      fail("unknown shape type '" + s.type + "' (known: " + joined(implicitShapeTypes()) +
           ", union, intersection, difference)");
    }
    expect(':');
    parseParams(&s, false);
    return s;
  }

  std::vector<double> values(const std::string& key) {
    std::vector<double> out;
    while (true) {
      const std::size_t start = pos_;
      while (pos_ < text_.size() && text_[pos_] != ',' && text_[pos_] != ';' &&
             text_[pos_] != '|' && text_[pos_] != ')') {
        ++pos_;
      }
      const std::string tok = text_.substr(start, pos_ - start);
      if (tok.empty()) fail("missing value for '" + key + "'");
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (end != tok.c_str() + tok.size())
        fail("value '" + tok + "' of '" + key + "' is not a number");
      if (!std::isfinite(v)) fail("value '" + tok + "' of '" + key + "' is not finite");
      out.push_back(v);
      if (!peek(';')) break;
      ++pos_;
    }
    return out;
  }

  void parseParams(ShapeSpec* s, bool pose_only) {
    std::set<std::string> seen;
    Vec3 axis = Vec3::Zero();
    double angle = 0.0;
    bool has_axis = false, has_angle = false;
    while (true) {
      const std::string key = identifier();
      if (!seen.insert(key).second) fail("parameter '" + key + "' given twice");
      expect('=');
      const std::vector<double> v = values(key);
      if (key == "center" || key == "axis") {
        if (v.size() != 3) {
          fail("'" + key + "' needs 3 values separated by ';', got " + std::to_string(v.size()));
        }
        (key == "center" ? s->center : axis) = Vec3(v[0], v[1], v[2]);
        if (key == "axis") has_axis = true;
      } else {
        if (v.size() != 1) fail("'" + key + "' takes one value, got " + std::to_string(v.size()));
        if (key == "angle_deg") {
          angle = v[0];
          has_angle = true;
        } else if (pose_only) {
          fail("'" + key + "' is not a pose key (a CSG node takes only center, axis, angle_deg)");
        } else {
          s->params[key] = v[0];
        }
      }
      if (!peek(',')) break;
      ++pos_;
    }
    if (has_axis != has_angle) fail("'axis' and 'angle_deg' must be given together");
    if (has_axis) {
      try {
        s->rotation = rotationFromAxisAngle(axis, angle);
      } catch (const InvalidArgument& e) {
        fail(e.what());
      }
    }
  }

  static constexpr int kMaxCsgDepth = 64;
  int depth_ = 0;
  std::string original_;
  std::string text_;
  std::size_t pos_ = 0;
};

Isometry3 makePose(const Vec3& center, const Mat3& rotation) {
  if (!center.allFinite()) throw InvalidArgument("shape: 'center' is not finite");
  Isometry3 pose = Isometry3::Identity();
  pose.linear() = rotation;
  pose.translation() = center;
  return pose;
}

}  // namespace

const std::vector<std::string>& implicitShapeTypes() {
  static const std::vector<std::string> types = {"sphere",  "ellipsoid", "box",
                                                 "capsule", "torus",     "superquadric"};
  return types;
}

Mat3 rotationFromAxisAngle(const Vec3& axis, double angle_deg) {
  if (!axis.allFinite() || !(axis.norm() > 0.0)) {
    throw InvalidArgument("rotation: 'axis' must be a finite non-zero vector");
  }
  if (!std::isfinite(angle_deg)) throw InvalidArgument("rotation: 'angle_deg' is not finite");
  return Eigen::AngleAxisd(angle_deg * 3.14159265358979323846 / 180.0, axis.normalized())
      .toRotationMatrix();
}

ImplicitShapePtr makeShape(const std::string& type, const std::map<std::string, double>& params,
                           const Vec3& center, const Mat3& rotation) {
  const auto it = primitiveKeys().find(type);
  if (it == primitiveKeys().end()) {
    throw InvalidArgument("unknown shape type '" + type +
                          "' (known: " + joined(implicitShapeTypes()) + ")");
  }
  const KeySet& keys = it->second;
  std::map<std::string, double> p = keys.optional;
  for (const auto& kv : params) {
    const bool known =
        std::find(keys.required.begin(), keys.required.end(), kv.first) != keys.required.end() ||
        keys.optional.count(kv.first);
    if (!known) {
      throw InvalidArgument(type + ": unknown parameter '" + kv.first +
                            "' (expected: " + expectedKeys(keys) + ")");
    }
    if (!std::isfinite(kv.second)) {
      throw InvalidArgument(type + ": parameter '" + kv.first + "' is not finite");
    }
    p[kv.first] = kv.second;
  }
  for (const auto& k : keys.required) {
    if (!params.count(k)) throw InvalidArgument(type + ": missing parameter '" + k + "'");
  }
  const Isometry3 pose = makePose(center, rotation);
  if (type == "sphere") return std::make_shared<ImplicitSphere>(p["r"], pose);
  if (type == "ellipsoid") return std::make_shared<ImplicitEllipsoid>(p["a"], p["b"], p["c"], pose);
  if (type == "box") {
    return std::make_shared<ImplicitRoundedBox>(Vec3(p["x"], p["y"], p["z"]), p["round"], pose);
  }
  if (type == "capsule") return std::make_shared<ImplicitCapsule>(p["r"], p["length"], pose);
  if (type == "torus") return std::make_shared<ImplicitTorus>(p["R"], p["r"], pose);
  return std::make_shared<ImplicitSuperquadric>(p["a"], p["b"], p["c"], p["e1"], p["e2"], pose);
}

ImplicitShapePtr makeCsg(const std::string& op, std::vector<ImplicitShapePtr> children,
                         const Vec3& center, const Mat3& rotation) {
  ImplicitCsg::Op o;
  if (op == "union") {
    o = ImplicitCsg::Op::kUnion;
  } else if (op == "intersection") {
    o = ImplicitCsg::Op::kIntersection;
  } else if (op == "difference") {
    o = ImplicitCsg::Op::kDifference;
  } else {
    throw InvalidArgument("unknown CSG operation '" + op +
                          "' (known: union, intersection, difference)");
  }
  return std::make_shared<ImplicitCsg>(o, std::move(children), makePose(center, rotation));
}

ShapeSpec parseShapeSpec(const std::string& spec) { return Parser(spec).parseAll(); }

ImplicitShapePtr buildShape(const ShapeSpec& spec) {
  if (isCsgName(spec.type)) {
    if (!spec.params.empty()) {
      throw InvalidArgument(spec.type + ": takes no shape parameters (got '" +
                            spec.params.begin()->first + "')");
    }
    std::vector<ImplicitShapePtr> children;
    for (const ShapeSpec& c : spec.children) children.push_back(buildShape(c));
    return makeCsg(spec.type, std::move(children), spec.center, spec.rotation);
  }
  if (!spec.children.empty()) {
    throw InvalidArgument(spec.type + ": a primitive shape has no children");
  }
  return makeShape(spec.type, spec.params, spec.center, spec.rotation);
}

ImplicitShapePtr parseShape(const std::string& spec) {
  const ShapeSpec s = parseShapeSpec(spec);
  try {
    return buildShape(s);
  } catch (const InvalidArgument& e) {
    throw InvalidArgument("shape spec '" + spec + "': " + e.what());
  }
}

}  // namespace core
}  // namespace particle_organ_model
