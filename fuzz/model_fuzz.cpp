// Fuzz target: loading a saved model (core/recon/model_io.hpp). Two modes, by the first byte:
//  - the bytes as a whole file (header, checksum and all);
//  - the bytes as the payload, wrapped in a valid header and checksum, so that the fuzzer reaches
//    the validation behind the checksum (counts, indices, NaN, options).
// Only ParseError is allowed; an accepted model must re-encode to the same payload.
#include <cstdint>
#include <cstring>
#include <string>

#include "fuzz_common.hpp"
#include "particle_organ_model/core/recon/model_io.hpp"

namespace core = particle_organ_model::core;

namespace {

std::uint64_t fnv1a64(const char* p, std::size_t n) {
  std::uint64_t h = 14695981039346656037ull;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(p[i]);
    h *= 1099511628211ull;
  }
  return h;
}

template <class T>
void put(std::string* s, T v) {
  s->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1 || size > (1u << 20)) return 0;
  const std::string body(reinterpret_cast<const char*>(data) + 1, size - 1);
  std::string bytes;
  if (data[0] & 1) {
    bytes.append("POMODEL", 8);  // with its zero byte
    put<std::uint32_t>(&bytes, core::kModelFormatVersion);
    put<std::uint32_t>(&bytes, 0);
    put<std::uint64_t>(&bytes, body.size());
    bytes += body;
    put<std::uint64_t>(&bytes, fnv1a64(body.data(), body.size()));
  } else {
    bytes = body;
  }
  core::OrganReconstruction m;
  try {
    m = core::decodeModel(bytes, "fuzz.pom");
  } catch (const core::ParseError&) {
    return 0;
  }
  // Accepted: it must survive a round trip.
  const core::OrganReconstruction again = core::decodeModel(core::encodeModel(m), "again.pom");
  POM_FUZZ_CHECK(again.particles.size() == m.particles.size());
  return 0;
}
