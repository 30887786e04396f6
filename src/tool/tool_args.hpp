// Parsing of organ_tool's option values, shared by the subcommands: a value that is not what the
// option takes is an InvalidArgument naming the option and the text.
#pragma once

#include <string>
#include <vector>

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

/// An integer in [lo, hi], the whole text.
/// @throw InvalidArgument "OPT: expected an integer in [LO, HI], got 'V'"
long long parseInteger(const std::string& opt, const std::string& v, long long lo, long long hi);

/// Walks a subcommand's arguments in order, the one option loop of the subcommands:
///
///     OptionReader r(args, "simulate", kUsage);
///     while (r.next()) {
///       if (r.isHelp()) return r.help();
///       if (r.is("--duration")) duration = r.number();
///       else if (r.is("--quiet")) quiet = true;
///       else if (r.isOption()) return r.unknown();
///       else scene = r.arg();  // a positional argument
///     }
class OptionReader {
 public:
  /// `command`: the subcommand's name in messages; `usage`: its usage text.
  OptionReader(const std::vector<std::string>& args, std::string command, const char* usage);
  /// Moves to the next argument. @return false past the last one.
  bool next();
  /// The current argument (an option's name while its value has not been taken).
  const std::string& arg() const { return args_[i_]; }
  bool is(const char* option) const { return arg() == option; }
  /// -h or --help.
  bool isHelp() const { return is("-h") || is("--help"); }
  /// Starts with '-' and is longer than "-" (a lone "-" is a positional argument).
  bool isOption() const { return arg().size() > 1 && arg()[0] == '-'; }
  /// The option's value: the next argument. @throw InvalidArgument "OPT: missing value"
  std::string value();
  /// The value as parseNumber reads it.
  double number();
  /// Prints the usage on stdout. @return 0, the exit status of --help.
  int help() const;
  /// Prints "organ_tool CMD: unknown option 'A'" and the usage on stderr. @return 2 (bad usage).
  int unknown() const;

 private:
  const std::vector<std::string>& args_;
  std::string command_;
  const char* usage_;
  std::size_t i_ = 0;
  bool started_ = false;
};

}  // namespace tool
}  // namespace particle_organ_model
