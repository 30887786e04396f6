#include "particle_organ_model/ros/path_security.hpp"

#include <ros/package.h>
#include <sys/stat.h>

#include <climits>
#include <cstdlib>
#include <memory>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model_ros {
namespace {

using core::Error;
using core::ErrorCode;

/// The URI as it may appear in a message: control characters (a NUL would cut the message
/// short, before the reason) escaped as \xHH.
std::string printable(const std::string& uri) {
  std::string out;
  for (const char c : uri) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) {
      static const char* kHex = "0123456789abcdef";
      out += "\\x";
      out += kHex[u >> 4];
      out += kHex[u & 15];
    } else {
      out += c;
    }
  }
  return out;
}

[[noreturn]] void deny(const std::string& uri, const std::string& why) {
  throw Error(ErrorCode::kAccessDenied, "access to '" + printable(uri) + "' denied: " + why);
}

/// realpath(3); empty when the path does not exist.
std::string canonical(const std::string& path) {
  std::unique_ptr<char, decltype(&std::free)> r(::realpath(path.c_str(), nullptr), &std::free);
  return r ? std::string(r.get()) : std::string();
}

bool isInside(const std::string& path, const std::string& dir) {
  if (dir == "/") return true;
  return path.size() > dir.size() && path.compare(0, dir.size(), dir) == 0 &&
         path[dir.size()] == '/';
}

}  // namespace

std::string resolveAllowedPath(const std::string& uri, const std::vector<std::string>& allowed_dirs,
                               PathUse use, std::uintmax_t max_bytes) {
  if (uri.empty()) throw Error(ErrorCode::kInvalidArgument, "empty file URI");
  if (uri.find('\0') != std::string::npos) deny(uri, "NUL character");
  std::string path;
  std::vector<std::string> roots;
  const std::string kPackage = "package://";
  const std::string kFile = "file://";
  if (uri.compare(0, kPackage.size(), kPackage) == 0) {
    if (use == PathUse::kWrite) deny(uri, "package:// URIs are read-only");
    const std::string rest = uri.substr(kPackage.size());
    const std::size_t slash = rest.find('/');
    if (slash == std::string::npos || slash == 0) deny(uri, "expected package://<package>/<path>");
    const std::string pkg = rest.substr(0, slash);
    const std::string pkg_path = ::ros::package::getPath(pkg);
    if (pkg_path.empty())
      throw Error(ErrorCode::kFileNotFound,
                  "unknown package '" + pkg + "' in '" + printable(uri) + "'");
    path = pkg_path + rest.substr(slash);
    roots.push_back(canonical(pkg_path));
  } else {
    path = uri.compare(0, kFile.size(), kFile) == 0 ? uri.substr(kFile.size()) : uri;
    if (path.empty() || path[0] != '/')
      deny(uri, "only package:// URIs and absolute paths are accepted");
    for (const auto& d : allowed_dirs) {
      const std::string c = canonical(d);
      if (!c.empty()) roots.push_back(c);
    }
    if (roots.empty()) deny(uri, "no allowed directory is configured (parameter allowed_*_dirs)");
  }

  std::string resolved;
  if (use == PathUse::kRead) {
    resolved = canonical(path);
    if (resolved.empty())
      throw Error(ErrorCode::kFileNotFound, "file '" + printable(uri) + "' does not exist");
  } else {
    const std::size_t slash = path.find_last_of('/');
    const std::string dir = canonical(slash == 0 ? "/" : path.substr(0, slash));
    const std::string name = path.substr(slash + 1);
    if (dir.empty())
      throw Error(ErrorCode::kFileNotFound, "directory of '" + printable(uri) + "' does not exist");
    if (name.empty() || name == "." || name == "..") deny(uri, "not a file name");
    resolved = (dir == "/" ? "" : dir) + "/" + name;
  }
  bool inside = false;
  for (const auto& r : roots) inside = inside || isInside(resolved, r);
  if (!inside) deny(uri, "it resolves to '" + resolved + "', outside the allowed directories");

  struct stat st {};
  if (::lstat(resolved.c_str(), &st) == 0) {
    if (!S_ISREG(st.st_mode)) deny(uri, "not a regular file");
    if (use == PathUse::kRead && static_cast<std::uintmax_t>(st.st_size) > max_bytes) {
      throw Error(ErrorCode::kLimitExceeded,
                  "file '" + printable(uri) + "' is " + std::to_string(st.st_size) +
                      " bytes, above the limit of " + std::to_string(max_bytes));
    }
  } else if (use == PathUse::kRead) {
    throw Error(ErrorCode::kFileNotFound, "file '" + printable(uri) + "' cannot be read");
  }
  return resolved;
}

}  // namespace particle_organ_model_ros
