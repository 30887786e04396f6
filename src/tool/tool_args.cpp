#include "tool_args.hpp"

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <stdexcept>
#include <utility>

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

long long parseInteger(const std::string& opt, const std::string& v, long long lo, long long hi) {
  try {
    std::size_t used = 0;
    const long long n = std::stoll(v, &used);
    if (used != v.size() || n < lo || n > hi) throw std::out_of_range(v);
    return n;
  } catch (const std::exception&) {
    throw core::InvalidArgument(opt + ": expected an integer in [" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "], got '" + v + "'");
  }
}

OptionReader::OptionReader(const std::vector<std::string>& args, std::string command,
                           const char* usage)
    : args_(args), command_(std::move(command)), usage_(usage) {}

bool OptionReader::next() {
  if (started_) ++i_;
  started_ = true;
  return i_ < args_.size();
}

std::string OptionReader::value() {
  const std::string& opt = args_[i_];
  if (i_ + 1 >= args_.size()) throw core::InvalidArgument(opt + ": missing value");
  return args_[++i_];
}

double OptionReader::number() {
  const std::string opt = arg();
  return parseNumber(opt, value());
}

int OptionReader::help() const {
  std::cout << usage_;
  return 0;
}

int OptionReader::unknown() const {
  std::cerr << "organ_tool " << command_ << ": unknown option '" << arg() << "'\n" << usage_;
  return 2;
}

}  // namespace tool
}  // namespace particle_organ_model
