#include "tool_args.hpp"

#include <cmath>
#include <cstdlib>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace tool {

double parseNumber(const std::string& opt, const std::string& v) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(x)) {
    throw core::InvalidArgument(opt + ": not a number: '" + v + "'");
  }
  return x;
}

double parseLength(const std::string& opt, const std::string& v, BareLength bare) {
  struct Unit {
    const char* suffix;
    double metres;
  };
  for (const Unit& u : {Unit{"mm", 1e-3}, Unit{"cm", 1e-2}, Unit{"m", 1.0}}) {
    const std::string s = u.suffix;
    if (v.size() > s.size() && v.compare(v.size() - s.size(), s.size(), s) == 0) {
      const std::string number = v.substr(0, v.size() - s.size());
      if (bare == BareLength::kMetres) return parseNumber(opt, number) * u.metres;
      char* end = nullptr;
      const double x = std::strtod(number.c_str(), &end);
      if (*end == '\0' && end != number.c_str() && std::isfinite(x)) return x * u.metres;
      break;
    }
  }
  if (bare == BareLength::kMetres) return parseNumber(opt, v);
  throw core::InvalidArgument(opt + ": '" + v +
                              "' is not a length with a unit (mm, cm or m), e.g. 2.5mm");
}

}  // namespace tool
}  // namespace particle_organ_model
