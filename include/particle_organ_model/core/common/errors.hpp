/// @file errors.hpp
/// The core's exception hierarchy. Every error carries a searchable code (also sent as the
/// status code of ROS service answers) and a message that names the defect.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace particle_organ_model {
namespace core {

/// Status codes, stable: they are sent on ROS services (`code` field) and printed by organ_tool.
enum class ErrorCode : std::uint8_t {
  kOk = 0,
  kInvalidArgument = 1,  ///< a value out of range, NaN/Inf, an unknown name
  kFileNotFound = 2,     ///< a path that does not exist
  kAccessDenied = 3,     ///< a path outside the allowed directories
  kParseError = 4,       ///< a file that cannot be parsed (not a mesh, malformed YAML, truncated)
  kMeshDefect = 5,       ///< a mesh that cannot be used (open beyond repair, zero volume, ...)
  kLimitExceeded = 6,    ///< too many triangles / particles / bytes
  kNumericalError = 7,   ///< NaN/Inf or a blow-up during a step
  kBusy = 8,             ///< an operation on that organ is already running
  kConfigError = 9,      ///< a bad key in a config or scene (missing, unknown, out of range)
  kNotFound = 10,        ///< an unknown organ, obstacle or ROI name
  kCancelled = 11,       ///< work stopped on request (~cancel_reconstruction); nothing changed
  kInternal = 255,
};

/// Short upper-case name of a code, e.g. "MESH_DEFECT" (used as a searchable log prefix).
inline const char* errorCodeName(ErrorCode c) {
  switch (c) {
    case ErrorCode::kOk:
      return "OK";
    case ErrorCode::kInvalidArgument:
      return "INVALID_ARGUMENT";
    case ErrorCode::kFileNotFound:
      return "FILE_NOT_FOUND";
    case ErrorCode::kAccessDenied:
      return "ACCESS_DENIED";
    case ErrorCode::kParseError:
      return "PARSE_ERROR";
    case ErrorCode::kMeshDefect:
      return "MESH_DEFECT";
    case ErrorCode::kLimitExceeded:
      return "LIMIT_EXCEEDED";
    case ErrorCode::kNumericalError:
      return "NUMERICAL_ERROR";
    case ErrorCode::kBusy:
      return "BUSY";
    case ErrorCode::kConfigError:
      return "CONFIG_ERROR";
    case ErrorCode::kNotFound:
      return "NOT_FOUND";
    case ErrorCode::kCancelled:
      return "CANCELLED";
    case ErrorCode::kInternal:
      return "INTERNAL";
  }
  return "INTERNAL";
}

/// Base of every exception the core throws.
class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ErrorCode code() const { return code_; }

 private:
  ErrorCode code_;
};

/// A value out of range, NaN/Inf, or an unknown name.
class InvalidArgument : public Error {
 public:
  explicit InvalidArgument(const std::string& m) : Error(ErrorCode::kInvalidArgument, m) {}
};
/// A bad config or scene key; the message names the key (and the file when known).
class ConfigError : public Error {
 public:
  explicit ConfigError(const std::string& m) : Error(ErrorCode::kConfigError, m) {}
};
/// A file that cannot be read or parsed.
class ParseError : public Error {
 public:
  explicit ParseError(const std::string& m) : Error(ErrorCode::kParseError, m) {}
};
/// A mesh that cannot be used; the message names the defect and where it is.
class MeshDefect : public Error {
 public:
  explicit MeshDefect(const std::string& m) : Error(ErrorCode::kMeshDefect, m) {}
};
/// A configured limit exceeded.
class LimitExceeded : public Error {
 public:
  explicit LimitExceeded(const std::string& m) : Error(ErrorCode::kLimitExceeded, m) {}
};
/// NaN/Inf or an energy/speed blow-up; the state was not changed.
class NumericalError : public Error {
 public:
  explicit NumericalError(const std::string& m) : Error(ErrorCode::kNumericalError, m) {}
};
/// An unknown organ, obstacle or ROI name.
class NotFound : public Error {
 public:
  explicit NotFound(const std::string& m) : Error(ErrorCode::kNotFound, m) {}
};

/// Work stopped because a caller asked for it (a cancelled reconstruction); nothing was changed.
class Cancelled : public Error {
 public:
  explicit Cancelled(const std::string& m) : Error(ErrorCode::kCancelled, m) {}
};

}  // namespace core
}  // namespace particle_organ_model
