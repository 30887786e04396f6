/// @file path_security.hpp
/// Resolution of file URIs given on services (mesh_uri, model paths): only `package://` (resolved
/// with ros::package::getPath) and files inside configured allowed directories are accepted. The
/// path is canonicalised (realpath), so `..` components and symbolic links that lead out of the
/// package or the allowed directory are refused; only regular files of bounded size are accepted.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model_ros {

namespace core = ::particle_organ_model::core;

/// What a resolved path is for.
enum class PathUse { kRead, kWrite };

/// Resolve `uri` to a canonical absolute path.
/// @param uri `package://pkg/relative/path`, `file:///abs/path` or `/abs/path`.
/// @param allowed_dirs absolute directories in which plain paths may lie (package:// may always
///        be read; it is never written).
/// @param use kRead: the file must exist, be a regular file and at most `max_bytes` long;
///        kWrite: its parent directory must exist inside an allowed directory; the file itself,
///        when it exists, must be a regular file (a symlink is refused).
/// @return the canonical path.
/// @throw core::Error with code kAccessDenied (outside, escaping, not a regular file, scheme not
///        allowed), kFileNotFound (missing) or kLimitExceeded (too big); the message names the URI.
std::string resolveAllowedPath(const std::string& uri, const std::vector<std::string>& allowed_dirs,
                               PathUse use, std::uintmax_t max_bytes);

}  // namespace particle_organ_model_ros
