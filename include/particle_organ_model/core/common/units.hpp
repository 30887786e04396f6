/// @file units.hpp
/// The length unit of a file or a request: the one type every part uses for units (mesh and
/// contour files, scene keys `units`, the `~reconstruct` request, observation CSVs, model files).
/// Inside the core everything is metres; a unit is applied once, where a file's numbers are read.
#pragma once

#include <string>

namespace particle_organ_model {
namespace core {

/// A length unit of file coordinates.
enum class LengthUnit { kMillimetre, kCentimetre, kMetre };

/// Metres per unit: 0.001, 0.01, 1.
double metresPerUnit(LengthUnit unit);
/// "mm", "cm", "m".
const char* lengthUnitName(LengthUnit unit);
/// Parses "mm", "cm", "m" (also "millimetre(s)", "centimetre(s)", "metre(s)", "meter(s)", any
/// case). @throw InvalidArgument "unknown units 'TEXT' (expected mm, cm or m)" for anything else.
LengthUnit parseLengthUnit(const std::string& text);

}  // namespace core
}  // namespace particle_organ_model
