// Parsing of organ_tool's option values, shared by the subcommands: a value that is not what the
// option takes is an InvalidArgument naming the option and the text.
#pragma once

#include <string>

namespace particle_organ_model {
namespace tool {

/// A finite number, the whole text ("1e-3", "-2"). @throw InvalidArgument "OPT: not a number: 'V'"
double parseNumber(const std::string& opt, const std::string& v);

/// How parseLength takes a number without a unit.
enum class BareLength { kMetres, kRefused };

/// A length "2.5mm", "0.25cm", "0.0025m" -> metres. A bare number is metres (kMetres) or refused
/// (kRefused: "OPT: 'V' is not a length with a unit (mm, cm or m), e.g. 2.5mm").
/// @throw InvalidArgument naming the option and the text
double parseLength(const std::string& opt, const std::string& v, BareLength bare);

}  // namespace tool
}  // namespace particle_organ_model
