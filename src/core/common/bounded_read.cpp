// Reading input files with the size bounded before reading (see bounded_read.hpp).
#include "particle_organ_model/core/common/bounded_read.hpp"

#include <sys/stat.h>

#include <fstream>
#include <iterator>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {

std::optional<std::string> readRegularFile(const std::string& path, std::uint64_t max_bytes,
                                           const std::string& what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return std::nullopt;  // does not exist / no access
  if (!S_ISREG(st.st_mode)) {
    throw Error(ErrorCode::kFileNotFound,
                what + " '" + path + "' is not a regular file (a directory, device or pipe)");
  }
  const auto size = static_cast<std::uint64_t>(st.st_size);
  if (size > max_bytes) {
    throw LimitExceeded(what + " '" + path + "' has " + std::to_string(size) +
                        " bytes, more than the limit " + std::to_string(max_bytes));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::string bytes;
  bytes.reserve(static_cast<std::size_t>(size));
  // Read at most max_bytes + 1 even if the file grew after stat(): the bound holds regardless.
  char buf[65536];
  while (in && bytes.size() <= max_bytes) {
    in.read(buf, sizeof(buf));
    bytes.append(buf, static_cast<std::size_t>(in.gcount()));
  }
  if (bytes.size() > max_bytes) {
    throw LimitExceeded(what + " '" + path + "' has more than the limit " +
                        std::to_string(max_bytes) + " bytes");
  }
  return bytes;
}

}  // namespace core
}  // namespace particle_organ_model
