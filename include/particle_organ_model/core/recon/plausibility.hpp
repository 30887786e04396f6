/// @file plausibility.hpp
/// Plausible-size bounds for an organ boundary, to catch a file read in the wrong units: a liver
/// exported in millimetres but read as metres is 1000 times too big (a 150 m "liver"), one in
/// metres read as millimetres 1000 times too small (0.15 mm). Neither can be right, and both
/// would otherwise give either an exhausting particle count or a model of a few particles.
///
/// The check is on the diagonal of the axis-aligned bounding box (in the patient frame) and on the
/// enclosed volume. Defaults: a diagonal in [5 mm, 1 m] (a small lymph node or a seminal vesicle
/// is above 5 mm, a whole torso below 1 m) and a volume in [1e-8, 0.2] m^3 (10 mm^3 to 200 l).
/// Both are configurable (PlausibilityOptions), e.g. for phantoms or animal models.
#pragma once

#include <string>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

class Boundary;

/// Bounds of a plausible organ. Set a bound to 0 (min) or +inf (max) to disable it.
struct PlausibilityOptions {
  double min_diagonal = 0.005;  ///< [m] smallest bounding-box diagonal
  double max_diagonal = 1.0;    ///< [m] largest bounding-box diagonal
  double min_volume = 1e-8;     ///< [m^3] smallest enclosed volume
  double max_volume = 0.2;      ///< [m^3] largest enclosed volume
  /// @throw ConfigError naming the bad key (negative, NaN, min > max).
  void validate() const;
};

/// Why a size is implausible, or an empty string when it is plausible. The text names the size,
/// the bound, and the units mix-up that would explain it ("1000 times too big: a file in mm read
/// as m?").
/// @param bbox bounding box [m]; @param volume enclosed volume [m^3] (< 0: not checked)
/// @param name used in the message ("liver.stl")
std::string implausibleOrganSize(const Aabb& bbox, double volume, const std::string& name,
                                 const PlausibilityOptions& options = {});

/// @throw InvalidArgument with implausibleOrganSize()'s text when the box or volume is outside
/// the bounds (also for an empty or non-finite box).
void requirePlausibleOrganSize(const Aabb& bbox, double volume, const std::string& name,
                               const PlausibilityOptions& options = {});

/// Same for a boundary (its bounds() and volume()).
void requirePlausibleOrganSize(const Boundary& boundary, const std::string& name,
                               const PlausibilityOptions& options = {});

/// Refuses a new boundary whose volume differs from a reference (the organ's configured
/// boundary) by more than `factor` either way: "mesh of organ 'liver' encloses 1.9e-05 m^3, 80
/// times less than the configured boundary of 'liver' (0.0015 m^3), beyond the factor 5 allowed;
/// set volume_change_intended if that is meant".
/// @param factor >= 1; @throw InvalidArgument as above (also for a non-finite or non-positive
/// volume), ConfigError for a factor below 1.
void requireSimilarVolume(double volume, double reference, double factor, const std::string& name,
                          const std::string& reference_name);

}  // namespace core
}  // namespace particle_organ_model
