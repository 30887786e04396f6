// Length units (units.hpp).
#include "particle_organ_model/core/common/units.hpp"

#include <algorithm>
#include <cctype>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {

double metresPerUnit(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMillimetre:
      return 1e-3;
    case LengthUnit::kCentimetre:
      return 1e-2;
    case LengthUnit::kMetre:
      return 1.0;
  }
  return 1.0;
}

const char* lengthUnitName(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMillimetre:
      return "mm";
    case LengthUnit::kCentimetre:
      return "cm";
    case LengthUnit::kMetre:
      return "m";
  }
  return "m";
}

LengthUnit parseLengthUnit(const std::string& text) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  if (t == "mm" || t == "millimetre" || t == "millimetres" || t == "millimeter" ||
      t == "millimeters") {
    return LengthUnit::kMillimetre;
  }
  if (t == "cm" || t == "centimetre" || t == "centimetres" || t == "centimeter" ||
      t == "centimeters") {
    return LengthUnit::kCentimetre;
  }
  if (t == "m" || t == "metre" || t == "metres" || t == "meter" || t == "meters") {
    return LengthUnit::kMetre;
  }
  throw InvalidArgument("unknown units '" + text + "' (expected mm, cm or m)");
}

}  // namespace core
}  // namespace particle_organ_model
