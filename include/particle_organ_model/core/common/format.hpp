/// @file format.hpp
/// Number formatting shared by the core's error messages and reports.
#pragma once

#include <sstream>
#include <string>

namespace particle_organ_model {
namespace core {

/// A value as printed in messages: 6 significant digits ("0.0125", "1e-07").
inline std::string formatNumber(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

}  // namespace core
}  // namespace particle_organ_model
