#include "particle_organ_model/core/calib/parameters.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <sstream>

#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/config/scene.hpp"

namespace particle_organ_model {
namespace core {
namespace {

std::vector<std::string> splitPath(const std::string& path) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream is(path);
  while (std::getline(is, cur, '.')) out.push_back(cur);
  return out;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

/// One step into the scene YAML: a map key, or the element of a sequence whose `name` is given.
struct YamlStep {
  std::string key;
  bool by_name = false;
};

/// Where a parameter lives: the value in the SceneConfig and the key path in the YAML.
struct Location {
  double* value = nullptr;
  std::vector<YamlStep> yaml;
  bool positive = false;  ///< a material constant (> 0): log-scaled when its lower bound is > 0
};

template <class T>
std::string names(const std::vector<T>& items) {
  std::string s;
  for (const auto& i : items) s += (s.empty() ? "" : ", ") + i.name;
  return s.empty() ? "none" : s;
}

Location locate(SceneConfig* s, const std::string& path) {
  const std::vector<std::string> p = splitPath(path);
  auto fail = [&](const std::string& why) -> Location {
    throw InvalidArgument("parameter '" + path + "': " + why);
  };
  auto need = [&](std::optional<double>& v, const std::string& key) -> double* {
    if (!v) fail(key + " is not set in the scene (it gives the start value)");
    return &*v;
  };
  Location loc;
  if (p.size() >= 3 && p[0] == "organs") {
    OrganConfig* o = nullptr;
    for (auto& c : s->organs)
      if (c.name == p[1]) o = &c;
    if (!o) fail("no organ '" + p[1] + "' (organs: " + names(s->organs) + ")");
    loc.yaml = {{"organs"}, {p[1], true}};
    if (p.size() == 3) {
      const std::string& f = p[2];
      loc.positive = true;
      if (f == "stiffness") {
        if (o->links.mode != LinkMode::kSprings)
          fail("organ '" + p[1] + "' is not spring-linked (links.mode: lj; fit lj_e instead)");
        loc.value = need(o->links.ks, "links.springs.ks");
        loc.yaml.insert(loc.yaml.end(), {{"links"}, {"springs"}, {"ks"}});
      } else if (f == "kd") {
        loc.value = &o->links.kd;
        loc.yaml.insert(loc.yaml.end(), {{"links"}, {"springs"}, {"kd"}});
      } else if (f == "drag") {
        loc.value = &o->links.drag;
        loc.yaml.insert(loc.yaml.end(), {{"links"}, {"drag"}});
      } else if (f == "lj_e") {
        loc.value = need(o->links.lj_e, "links.lj.e");
        loc.yaml.insert(loc.yaml.end(), {{"links"}, {"lj"}, {"e"}});
      } else if (f == "bulk_modulus") {
        loc.value = &o->bulk_modulus;
        loc.yaml.push_back({"bulk_modulus"});
      } else {
        fail("unknown organ parameter '" + f + "' (stiffness, kd, drag, lj_e, bulk_modulus)");
      }
      return loc;
    }
    if (p.size() == 5 && p[2] == "zones") {
      ZoneConfig* z = nullptr;
      for (auto& c : o->zones)
        if (c.name == p[3]) z = &c;
      if (!z)
        fail("organ '" + p[1] + "' has no zone '" + p[3] + "' (zones: " + names(o->zones) + ")");
      loc.yaml.insert(loc.yaml.end(), {{"zones"}, {p[3], true}});
      loc.positive = true;
      const std::string& f = p[4];
      if (f == "stiffness") {
        loc.value = need(z->params.ks, "zone '" + p[3] + "' ks");
        loc.yaml.push_back({"ks"});
      } else if (f == "drag") {
        loc.value = need(z->params.drag, "zone '" + p[3] + "' drag");
        loc.yaml.push_back({"drag"});
      } else if (f == "lj_e") {
        loc.value = need(z->params.lj_e, "zone '" + p[3] + "' lj.e");
        loc.yaml.insert(loc.yaml.end(), {{"lj"}, {"e"}});
      } else {
        fail("unknown zone parameter '" + f + "' (stiffness, drag, lj_e)");
      }
      return loc;
    }
  } else if (p.size() == 3 && p[0] == "obstacles") {
    ObstacleConfig* b = nullptr;
    for (auto& c : s->obstacles)
      if (c.name == p[1]) b = &c;
    if (!b) fail("no obstacle '" + p[1] + "' (obstacles: " + names(s->obstacles) + ")");
    if (b->motion.type != MotionConfig::Type::kRespiration)
      fail("obstacle '" + p[1] + "' has no respiration driver (motion.type: respiration)");
    loc.yaml = {{"obstacles"}, {p[1], true}, {"motion"}};
    if (p[2] == "travel") {
      loc.value = &b->motion.travel;
    } else if (p[2] == "expansion") {
      if (b->motion.expansion_axes)
        fail("obstacle '" + p[1] +
             "' has a per-axis expansion [ex, ey, ez]; only the uniform (scalar) expansion is "
             "a calibration parameter");
      loc.value = &b->motion.expansion;
    } else {
      fail("unknown obstacle parameter '" + p[2] + "' (travel, expansion)");
    }
    loc.yaml.push_back({p[2]});
    return loc;
  } else if (p.size() == 2 && p[0] == "respiration") {
    RespirationConfig& r = s->respiration;
    const bool periodic = r.model == RespirationConfig::Model::kLujan ||
                          r.model == RespirationConfig::Model::kSinusoid;
    loc.yaml = {{"respiration"}, {p[1]}};
    if (p[1] == "amplitude") {
      loc.value = &r.amplitude;
    } else if (p[1] == "baseline") {
      loc.value = &r.baseline;
    } else if (p[1] == "period" && periodic) {
      loc.value = &r.period;
      loc.positive = true;
    } else if (p[1] == "phi" && r.model == RespirationConfig::Model::kLujan) {
      loc.value = &r.phi;
    } else if (p[1] == "phase" && r.model == RespirationConfig::Model::kSinusoid) {
      loc.value = &r.phase;
    } else if (p[1] == "period" || p[1] == "phi" || p[1] == "phase") {
      fail("the scene's respiration model has no '" + p[1] +
           "' (period: lujan or sinusoid, phi: lujan, phase: sinusoid)");
    } else {
      fail("unknown respiration parameter '" + p[1] +
           "' (amplitude, baseline, period, phi, phase)");
    }
    return loc;
  } else if (p.size() == 2 && p[0] == "contact" && p[1] == "e") {
    loc.value = &s->contact.e;
    loc.positive = true;
    loc.yaml = {{"contact"}, {"e"}};
    return loc;
  }
  return fail(
      "unknown parameter (organs.<organ>.<field>, organs.<organ>.zones.<zone>.<field>, "
      "obstacles.<obstacle>.<field>, respiration.<field>, contact.e)");
}

std::string formatExact(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", v);  // exact: the calibrated scene reproduces the fit
  return buf;
}

/// `what` names the parameter in the message.
void checkBounds(const std::string& what, double lo, double hi) {
  if (!std::isfinite(lo) || !std::isfinite(hi))
    throw InvalidArgument(what + ": bounds must be finite");
  if (!(lo < hi))
    throw InvalidArgument(what + ": bounds inverted [" + formatNumber(lo) + ", " +
                          formatNumber(hi) + "] (lower must be below upper)");
}

}  // namespace

std::vector<ParameterSpec> parseParameterSpecs(const std::string& spec) {
  // Split at ';' and at commas outside brackets.
  std::vector<std::string> items;
  std::string cur;
  int depth = 0;
  for (char c : spec) {
    if (c == '[') ++depth;
    if (c == ']') --depth;
    if ((c == ';' || (c == ',' && depth == 0))) {
      items.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  items.push_back(cur);
  std::vector<ParameterSpec> out;
  std::set<std::string> seen;
  for (const std::string& raw : items) {
    const std::string item = trim(raw);
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos)
      throw InvalidArgument("--params '" + item + "': expected path=[lower,upper]");
    ParameterSpec p;
    p.path = trim(item.substr(0, eq));
    const std::string b = trim(item.substr(eq + 1));
    const auto comma = b.find(',');
    if (b.size() < 5 || b.front() != '[' || b.back() != ']' || comma == std::string::npos)
      throw InvalidArgument("--params '" + item + "': bounds must be [lower,upper]");
    const std::string lo = trim(b.substr(1, comma - 1)),
                      hi = trim(b.substr(comma + 1, b.size() - comma - 2));
    char* e1 = nullptr;
    char* e2 = nullptr;
    p.lower = std::strtod(lo.c_str(), &e1);
    p.upper = std::strtod(hi.c_str(), &e2);
    if (lo.empty() || hi.empty() || *e1 != '\0' || *e2 != '\0')
      throw InvalidArgument("--params '" + item + "': bounds must be two numbers [lower,upper]");
    checkBounds("--params '" + p.path + "'", p.lower, p.upper);
    if (!seen.insert(p.path).second)
      throw InvalidArgument("--params: '" + p.path + "' is given twice");
    out.push_back(p);
  }
  return out;
}

std::vector<ParameterSpec> calibrationBlockParameters(const std::string& scene_yaml,
                                                      const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(scene_yaml);
  } catch (const YAML::Exception& e) {
    throw ParseError(source + ": malformed YAML: " + e.what());
  }
  std::vector<ParameterSpec> out;
  if (!root.IsMap() || !root["calibration"]) return out;
  const YAML::Node c = root["calibration"];
  if (!c.IsMap()) throw ConfigError(source + ": calibration: must be a map with key 'params'");
  for (const auto& kv : c) {
    if (kv.first.as<std::string>() != "params")
      throw ConfigError(source + ": calibration: unknown key '" + kv.first.as<std::string>() +
                        "' (params)");
  }
  const YAML::Node params = c["params"];
  if (!params || !params.IsMap())
    throw ConfigError(source + ": calibration.params: must be a map path: [lower, upper]");
  for (const auto& kv : params) {
    ParameterSpec p;
    p.path = kv.first.as<std::string>();
    const std::string where = source + ": calibration.params.";
    const YAML::Node& b = kv.second;
    try {
      if (!b.IsSequence() || b.size() != 2) throw YAML::Exception(YAML::Mark(), "");
      p.lower = b[0].as<double>();
      p.upper = b[1].as<double>();
    } catch (const YAML::Exception&) {
      throw ConfigError(where + p.path + ": bounds must be [lower, upper]");
    }
    try {
      checkBounds(where + p.path, p.lower, p.upper);
    } catch (const InvalidArgument& e) {
      throw ConfigError(e.what());
    }
    out.push_back(p);
  }
  return out;
}

void resolveParameters(const SceneConfig& scene, std::vector<ParameterSpec>* params) {
  SceneConfig copy = scene;
  for (auto& p : *params) {
    const Location loc = locate(&copy, p.path);
    const double v = *loc.value;
    if (v < p.lower || v > p.upper)
      throw InvalidArgument("parameter '" + p.path + "': the scene's value " + formatNumber(v) +
                            " is outside its bounds [" + formatNumber(p.lower) + ", " +
                            formatNumber(p.upper) + "]");
    p.log_scale = loc.positive && p.lower > 0.0;
    if (loc.positive && p.lower < 0.0)
      throw InvalidArgument("parameter '" + p.path + "': lower bound " + formatNumber(p.lower) +
                            " < 0 for a positive quantity");
  }
}

double parameterValue(const SceneConfig& scene, const std::string& path) {
  SceneConfig copy = scene;
  return *locate(&copy, path).value;
}

void setParameterValue(SceneConfig* scene, const std::string& path, double value) {
  *locate(scene, path).value = value;
}

std::string writeParameters(const std::string& scene_yaml, const SceneConfig& scene,
                            const std::vector<ParameterSpec>& params,
                            const std::vector<double>& values) {
  if (values.size() != params.size())
    throw InvalidArgument("writeParameters: " + std::to_string(values.size()) + " values for " +
                          std::to_string(params.size()) + " parameters");
  YAML::Node root;
  try {
    root = YAML::Load(scene_yaml);
  } catch (const YAML::Exception& e) {
    throw ParseError(std::string("scene: malformed YAML: ") + e.what());
  }
  for (std::size_t i = 0; i < params.size(); ++i) {
    SceneConfig copy = scene;
    const Location loc = locate(&copy, params[i].path);
    YAML::Node node = root;
    for (std::size_t k = 0; k < loc.yaml.size(); ++k) {
      const YamlStep& st = loc.yaml[k];
      const bool last = k + 1 == loc.yaml.size();
      if (st.by_name) {
        YAML::Node found;
        for (std::size_t j = 0; j < node.size(); ++j)
          if (node[j]["name"] && node[j]["name"].as<std::string>() == st.key) found = node[j];
        node.reset(found);
      } else if (last) {
        node[st.key] = formatExact(values[i]);
      } else {
        if (!node[st.key]) node[st.key] = YAML::Node(YAML::NodeType::Map);
        YAML::Node next = node[st.key];
        node.reset(next);
      }
    }
  }
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

}  // namespace core
}  // namespace particle_organ_model
