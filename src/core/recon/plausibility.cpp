// Plausible organ sizes: catches wrong units (see plausibility.hpp).
#include "particle_organ_model/core/recon/plausibility.hpp"

#include <cmath>
#include <sstream>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/geometry/boundary.hpp"

namespace particle_organ_model {
namespace core {
namespace {

bool bad(double v) { return std::isnan(v) || v < 0.0; }

/// The units mix-up that brings `value` back inside [lo, hi] when multiplied by a power of ten
/// (length scale `power` = 1 for a diagonal, 3 for a volume); empty when none does.
std::string unitsHint(double value, double lo, double hi, int power) {
  struct Mixup {
    double length_factor;  // multiply the lengths by this to undo the mix-up
    const char* text;
  };
  static const Mixup kMixups[] = {
      // the most common mix-up first: mm <-> m, then mm <-> cm, then cm <-> m
      {1e-3, "a file in mm read as m?"},  {1e3, "a file in m read as mm?"},
      {1e-1, "a file in mm read as cm?"}, {1e1, "a file in cm read as mm?"},
      {1e-2, "a file in cm read as m?"},  {1e2, "a file in m read as cm?"},
  };
  for (const Mixup& m : kMixups) {
    const double v = value * std::pow(m.length_factor, power);
    if (v >= lo && v <= hi) return m.text;
  }
  return "";
}

std::string describe(double v, const char* unit) {
  std::ostringstream os;
  os.precision(3);
  os << v << " " << unit;
  return os.str();
}

}  // namespace

void PlausibilityOptions::validate() const {
  auto check = [](const char* key, double v) {
    if (bad(v)) throw ConfigError(std::string("plausibility.") + key + ": must be >= 0");
  };
  check("min_diagonal", min_diagonal);
  check("max_diagonal", max_diagonal);
  check("min_volume", min_volume);
  check("max_volume", max_volume);
  if (min_diagonal > max_diagonal)
    throw ConfigError("plausibility.min_diagonal: must be <= max_diagonal");
  if (min_volume > max_volume) throw ConfigError("plausibility.min_volume: must be <= max_volume");
}

std::string implausibleOrganSize(const Aabb& bbox, double volume, const std::string& name,
                                 const PlausibilityOptions& o) {
  o.validate();
  const std::string who = name.empty() ? std::string("organ") : name;
  if (bbox.empty() || !bbox.min.allFinite() || !bbox.max.allFinite())
    return who + ": implausible organ size: the bounding box is empty or not finite";
  const double diag = (bbox.max - bbox.min).norm();
  std::ostringstream os;
  auto finish = [&](double ratio, const std::string& hint) {
    os.precision(3);
    os << " (" << ratio << (ratio >= 1.0 ? " times too big" : " times too small");
    if (!hint.empty()) os << "; " << hint;
    os << ")";
    return os.str();
  };
  if (diag > o.max_diagonal) {
    os << who << ": implausible organ size: bounding-box diagonal " << describe(diag, "m")
       << " is above the maximum " << describe(o.max_diagonal, "m");
    return finish(diag / o.max_diagonal, unitsHint(diag, o.min_diagonal, o.max_diagonal, 1));
  }
  if (diag < o.min_diagonal) {
    os << who << ": implausible organ size: bounding-box diagonal " << describe(diag, "m")
       << " is below the minimum " << describe(o.min_diagonal, "m");
    return finish(diag / o.min_diagonal, unitsHint(diag, o.min_diagonal, o.max_diagonal, 1));
  }
  if (volume >= 0.0 || std::isnan(volume)) {
    if (!std::isfinite(volume)) return who + ": implausible organ size: the volume is not finite";
    if (volume > o.max_volume) {
      os << who << ": implausible organ size: volume " << describe(volume, "m^3")
         << " is above the maximum " << describe(o.max_volume, "m^3");
      return finish(volume / o.max_volume, unitsHint(volume, o.min_volume, o.max_volume, 3));
    }
    if (volume < o.min_volume) {
      os << who << ": implausible organ size: volume " << describe(volume, "m^3")
         << " is below the minimum " << describe(o.min_volume, "m^3");
      return finish(volume / o.min_volume, unitsHint(volume, o.min_volume, o.max_volume, 3));
    }
  }
  return "";
}

void requirePlausibleOrganSize(const Aabb& bbox, double volume, const std::string& name,
                               const PlausibilityOptions& options) {
  const std::string why = implausibleOrganSize(bbox, volume, name, options);
  if (!why.empty()) throw InvalidArgument(why);
}

void requirePlausibleOrganSize(const Boundary& boundary, const std::string& name,
                               const PlausibilityOptions& options) {
  requirePlausibleOrganSize(boundary.bounds(), boundary.volume(), name, options);
}

void requireSimilarVolume(double volume, double reference, double factor, const std::string& name,
                          const std::string& reference_name) {
  if (!(factor >= 1.0)) {
    throw ConfigError("volume change factor: " + formatNumber(factor) + " must be >= 1");
  }
  if (!(reference > 0.0) || !std::isfinite(reference)) return;  // nothing to compare with
  if (!(volume > 0.0) || !std::isfinite(volume)) {
    throw InvalidArgument(name + " encloses a volume of " + formatNumber(volume) +
                          " m^3: not a usable organ boundary");
  }
  const double ratio = volume / reference;
  if (ratio <= factor && ratio >= 1.0 / factor) return;
  const bool more = ratio > 1.0;
  throw InvalidArgument(
      name + " encloses " + formatNumber(volume) + " m^3, " +
      formatNumber(more ? ratio : 1.0 / ratio) + " times " + (more ? "more" : "less") + " than " +
      reference_name + " (" + formatNumber(reference) + " m^3), beyond the factor " +
      formatNumber(factor) + " allowed; set volume_change_intended if that is meant");
}

}  // namespace core
}  // namespace particle_organ_model
