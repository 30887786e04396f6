// Fuzz target: the layer file parser (core/recon/layers.hpp). Only typed errors are allowed;
// accepted layers validate.
#include <cstdint>
#include <string>

#include "particle_organ_model/core/recon/layers.hpp"

namespace core = particle_organ_model::core;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > 16384) return 0;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto layers = core::parseLayersYaml(text, "fuzz.yaml");
    core::validateLayers(layers);
  } catch (const core::Error&) {
  }
  return 0;
}
