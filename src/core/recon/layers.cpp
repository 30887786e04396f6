#include "particle_organ_model/core/recon/layers.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "particle_organ_model/core/common/bounded_read.hpp"
#include "particle_organ_model/core/common/format.hpp"

namespace particle_organ_model {
namespace core {

namespace {

void requireFinitePositive(double v, const std::string& key) {
  if (!std::isfinite(v) || v <= 0.0) {
    throw ConfigError(key + ": must be finite and > 0 (got " + formatNumber(v) + ")");
  }
}

}  // namespace

double Layer::particleMass() const { return mass > 0.0 ? mass : density * particleVolume(); }

double Layer::particleVolume() const { return 4.0 / 3.0 * kPi * radius * radius * radius; }

double Layer::stiffness() const {
  const double r0 = 2.0 * radius;
  return lj_e * lj_m * lj_n / (r0 * r0);
}

void Layer::validate(const std::string& prefix) const {
  if (name.empty()) throw ConfigError(prefix + ".name: must not be empty");
  requireFinitePositive(radius, prefix + ".radius");
  if (!std::isfinite(mass) || mass < 0.0) {
    throw ConfigError(prefix + ".mass: must be finite and >= 0 (got " + formatNumber(mass) + ")");
  }
  if (mass == 0.0) requireFinitePositive(density, prefix + ".density");
  if (!std::isfinite(band_min) || band_min < radius * (1.0 - 1e-9)) {
    throw ConfigError(prefix + ".band_min: must be >= the radius " + formatNumber(radius) +
                      " m so that the particles lie inside the boundary (got " +
                      formatNumber(band_min) + ")");
  }
  if (std::isnan(band_max) || band_max <= band_min) {
    throw ConfigError(prefix + ".band_max: must be > band_min " + formatNumber(band_min) +
                      " (got " + formatNumber(band_max) + ")");
  }
  requireFinitePositive(lj_n, prefix + ".lj.n");
  requireFinitePositive(lj_m, prefix + ".lj.m");
  if (lj_m <= lj_n) {
    throw ConfigError(prefix + ".lj.m: must be greater than lj.n (m " + formatNumber(lj_m) +
                      ", n " + formatNumber(lj_n) + ")");
  }
  requireFinitePositive(lj_e, prefix + ".lj.e");
}

LjPairParams layerPairParams(const Layer& a, const Layer& b) {
  LjPairParams p;
  p.m = 0.5 * (a.lj_m + b.lj_m);
  p.n = 0.5 * (a.lj_n + b.lj_n);
  p.epsilon = std::sqrt(a.lj_e * b.lj_e);
  p.r0 = 0.0;
  p.r0_scale = 1.0;
  p.cutoff_factor = 2.0;
  return p;
}

void validateLayers(const std::vector<Layer>& layers) {
  if (layers.empty()) throw ConfigError("layers: at least one layer is needed");
  std::set<std::string> names;
  for (std::size_t k = 0; k < layers.size(); ++k) {
    const std::string prefix = "layers[" + std::to_string(k) + "]";
    layers[k].validate(prefix);
    if (!names.insert(layers[k].name).second) {
      throw ConfigError(prefix + ".name: duplicate layer name '" + layers[k].name + "'");
    }
    if (k > 0 && layers[k].band_max > layers[k - 1].band_min * (1.0 + 1e-12)) {
      throw ConfigError(prefix +
                        ".band_max: bands must be disjoint and ordered from the inside "
                        "out: " +
                        formatNumber(layers[k].band_max) + " > layers[" + std::to_string(k - 1) +
                        "].band_min " + formatNumber(layers[k - 1].band_min));
    }
  }
  if (std::isfinite(layers[0].band_max)) {
    // Allowed, but then nothing fills what lies deeper: say so in the docs, not an error.
  }
}

void LayerDefaults::validate() const {
  requireFinitePositive(skin_ratio, "defaults.skin_ratio");
  requireFinitePositive(derm_ratio, "defaults.derm_ratio");
  requireFinitePositive(nucleus_ratio, "defaults.nucleus_ratio");
  if (derm_ratio < skin_ratio) throw ConfigError("defaults.derm_ratio: must be >= skin_ratio");
  if (nucleus_ratio < derm_ratio) {
    throw ConfigError("defaults.nucleus_ratio: must be >= derm_ratio");
  }
  requireFinitePositive(skin_thickness, "defaults.skin_thickness");
  requireFinitePositive(derm_thickness, "defaults.derm_thickness");
  requireFinitePositive(density, "defaults.density");
  requireFinitePositive(young_modulus, "defaults.young_modulus");
  requireFinitePositive(lj_n, "defaults.lj_n");
  if (!(lj_m > lj_n) || !std::isfinite(lj_m)) throw ConfigError("defaults.lj_m: must be > lj_n");
}

std::vector<Layer> defaultLayers(double precision, double max_depth,
                                 const LayerDefaults& defaults) {
  if (!std::isfinite(precision) || precision <= 0.0) {
    throw InvalidArgument("precision: must be finite and > 0 (got " + formatNumber(precision) +
                          " m)");
  }
  if (std::isnan(max_depth)) throw InvalidArgument("max_depth: NaN");
  defaults.validate();
  const double rs = defaults.skin_ratio * precision;
  const double rd = defaults.derm_ratio * precision;
  const double b_d = 2.0 * rs * defaults.skin_thickness + rd;
  // b_n = b_d - R_d + 2 R_d t_d + R_n; the nucleus has room when b_n + R_n <= max_depth.
  const double base_n = b_d - rd + 2.0 * rd * defaults.derm_thickness;
  double rn = defaults.nucleus_ratio * precision;
  if (base_n + 2.0 * rn > max_depth) rn = std::max(rd, 0.5 * (max_depth - base_n));
  const double b_n = base_n + rn;

  auto make = [&](const char* name, double r, double lo, double hi) {
    Layer l;
    l.name = name;
    l.radius = r;
    l.density = defaults.density;
    l.band_min = lo;
    l.band_max = hi;
    l.lj_m = defaults.lj_m;
    l.lj_n = defaults.lj_n;
    const double r0 = 2.0 * r;
    l.lj_e = defaults.young_modulus * r0 * r0 * r0 / (l.lj_m * l.lj_n);
    return l;
  };
  return {make("nucleus", rn, b_n, std::numeric_limits<double>::infinity()),
          make("derm", rd, b_d, b_n), make("skin", rs, rs, b_d)};
}

std::vector<Layer> layersFromConfig(const std::vector<LayerConfig>& configs, double density,
                                    const std::string& source) {
  const LayerDefaults defaults;
  std::vector<Layer> out;
  for (const LayerConfig& c : configs) {
    Layer l;
    l.name = c.name;
    l.radius = c.radius;
    l.density = c.density > 0.0 ? c.density : density;
    l.mass = c.mass;
    l.band_min = c.band_min >= 0.0 ? c.band_min : c.radius;
    l.band_max = std::numeric_limits<double>::infinity();
    l.lj_m = c.lj_m.value_or(defaults.lj_m);
    l.lj_n = c.lj_n.value_or(defaults.lj_n);
    const double r0 = 2.0 * c.radius;
    l.lj_e = c.lj_e.value_or(defaults.young_modulus * r0 * r0 * r0 / (l.lj_m * l.lj_n));
    out.push_back(l);
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (configs[i].band_max_set) {
      out[i].band_max = configs[i].band_max;
    } else if (i > 0) {
      out[i].band_max = out[i - 1].band_min;  // down to the next inner layer
    }
  }
  try {
    validateLayers(out);
  } catch (const ConfigError& e) {
    throw ConfigError(source + ": " + e.what());
  }
  return out;
}

std::vector<Layer> parseLayersYaml(const std::string& text, const std::string& source) {
  return layersFromConfig(parseLayerConfigs(text, source), LayerDefaults().density, source);
}

std::vector<Layer> loadLayersYaml(const std::string& path) {
  const auto text = readRegularFile(path, kMaxTextFileBytes, "layer file");
  if (!text) throw Error(ErrorCode::kFileNotFound, "layer file not found: " + path);
  return parseLayersYaml(*text, path);
}

}  // namespace core
}  // namespace particle_organ_model
