// The planning `targets` of a scene / patient config.
#include "scene_sections.hpp"

namespace particle_organ_model {
namespace core {
namespace config_yaml {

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

}  // namespace config_yaml

}  // namespace core
}  // namespace particle_organ_model
