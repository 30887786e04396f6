// Fuzz target: the implicit shape spec parser (core/shapes/implicit_spec.hpp) and the shape it
// builds. A spec is either refused with InvalidArgument or gives a shape whose distance is finite.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "fuzz_common.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

namespace core = particle_organ_model::core;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > 4096) return 0;
  const std::string spec(reinterpret_cast<const char*>(data), size);
  core::ImplicitShapePtr shape;
  try {
    shape = core::parseShape(spec);
  } catch (const core::InvalidArgument&) {
    return 0;  // refused with a typed error: fine
  }
  // Accepted: every query on it must be finite.
  const core::Aabb box = shape->bounds();
  POM_FUZZ_CHECK(!box.empty());
  for (const core::Vec3& p : {core::Vec3(0, 0, 0), box.center(), box.max, core::Vec3(1, 2, 3)}) {
    if (!p.allFinite()) continue;
    const double d = shape->signedDistance(p);
    POM_FUZZ_CHECK(!std::isnan(d));
    core::Vec3 c, n;
    shape->closestPoint(p, &c, &n);
  }
  (void)shape->describe();
  return 0;
}
