/// @file bounded_read.hpp
/// Reading a whole input file with its size bounded BEFORE it is read: a path that names a
/// device (/dev/zero, /dev/urandom), a FIFO or a directory, or a file larger than the limit, must
/// be refused rather than exhaust memory or block. Used by every file loader of the core
/// (models, scenes, layer files, respiration traces); mesh files have their own check in
/// mesh_io (MeshReadOptions::max_file_bytes).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace particle_organ_model {
namespace core {

/// Default bounds [bytes]. A model of kMaxParticles particles is about 100 bytes per particle.
constexpr std::uint64_t kMaxModelFileBytes = 4ull << 30;  ///< 4 GiB (40 M particles)
constexpr std::uint64_t kMaxTextFileBytes = 64ull << 20;  ///< 64 MiB: scenes, layers, traces

/// Reads the whole file at `path` if it is a regular file (links are followed) of at most
/// `max_bytes` bytes.
/// @param what names the file's role in messages ("model file", "scene file")
/// @return the contents, or nullopt when the file does not exist or cannot be opened (callers
///         keep their own "not found" error)
/// @throw Error(kFileNotFound) "<what> '<path>' is not a regular file" (a directory, device,
///        FIFO or socket)
/// @throw LimitExceeded "<what> '<path>' has N bytes, more than the limit M"
std::optional<std::string> readRegularFile(const std::string& path, std::uint64_t max_bytes,
                                           const std::string& what);

/// Writes `bytes` to `path` so that a reader (or a process killed mid-write) sees either the old
/// file or the complete new one, never a part: the bytes go to a new temporary file in the same
/// directory (mkstemp: created exclusively, never through an existing name or link), are flushed
/// to disk (fsync), and the temporary file is renamed over `path` (atomic within a directory);
/// the directory is then flushed too. On any failure the temporary file is removed and `path` is
/// unchanged.
/// @param what names the file's role in messages ("model file", "world file")
/// @throw Error(kFileNotFound) "cannot write <what> '<path>': <reason>"
void writeFileAtomically(const std::string& path, const std::string& bytes,
                         const std::string& what);

}  // namespace core
}  // namespace particle_organ_model
