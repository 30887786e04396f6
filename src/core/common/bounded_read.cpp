// Reading input files with the size bounded before reading, writing them atomically (see
// bounded_read.hpp).
#include "particle_organ_model/core/common/bounded_read.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <vector>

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

void writeFileAtomically(const std::string& path, const std::string& bytes,
                         const std::string& what) {
  auto fail = [&](const std::string& why) {
    throw Error(ErrorCode::kFileNotFound, "cannot write " + what + " '" + path + "': " + why);
  };
  if (path.empty() || path.back() == '/') fail("not a file name");
  const std::size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash + 1);
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  std::string pattern = dir + (dir.back() == '/' ? "" : "/") + "." + base + ".tmp.XXXXXX";
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) fail(std::strerror(errno));
  const std::string tmp(name.data());
  auto abandon = [&](const std::string& why) {
    ::close(fd);
    ::unlink(tmp.c_str());
    fail(why);
  };
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) abandon(std::string("write failed: ") + std::strerror(errno) + " (disk full?)");
    done += static_cast<std::size_t>(n);
  }
  // mkstemp creates 0600; a saved file is as readable as one written by ofstream (0666 & umask).
  const mode_t mask = ::umask(0);
  ::umask(mask);
  if (::fchmod(fd, 0666 & ~mask) != 0) abandon(std::strerror(errno));
  if (::fsync(fd) != 0) abandon(std::string("fsync failed: ") + std::strerror(errno));
  if (::close(fd) != 0) {
    ::unlink(tmp.c_str());
    fail(std::string("close failed: ") + std::strerror(errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    fail("rename failed: " + why);
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {  // the rename itself survives a power loss
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace core
}  // namespace particle_organ_model
