// Fuzz target: the strict scene YAML loader (core/config/scene.hpp), from a string: the whole
// scene, an obstacle's motion alone, or the respiration alone (World::setObstacleMotion /
// setRespiration take those from service calls). Only typed errors are allowed.
#include <cstdint>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"

namespace core = particle_organ_model::core;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1 || size > 16384) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    switch (data[0] % 3) {
      case 0:
        core::parseScene(text, "fuzz.yaml", "/nonexistent");
        break;
      case 1:
        core::parseMotion(text, "/nonexistent");
        break;
      default:
        core::parseRespiration(text, "/nonexistent");
        break;
    }
  } catch (const core::Error&) {
  }
  return 0;
}
