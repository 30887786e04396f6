// World files: World::save and World::load.
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "particle_organ_model/core/common/bounded_read.hpp"
#include "particle_organ_model/core/recon/model_io.hpp"
#include "world_impl.hpp"

namespace particle_organ_model {
namespace core {

// World file: "POMWORLD" + u32 version 1 + u32 organ count, then per organ: u32 name length,
// name bytes, u64 model length, the organ's model in recon's native format (model_io.hpp, which
// carries its own checksum).
namespace {
constexpr char kWorldMagic[8] = {'P', 'O', 'M', 'W', 'O', 'R', 'L', 'D'};
template <class T>
void putRaw(std::string* out, T v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <class T>
T getRaw(const std::string& in, std::size_t* at, const std::string& path) {
  if (*at + sizeof(T) > in.size())
    throw ParseError(path + ": truncated world file at byte " + std::to_string(*at));
  T v;
  std::memcpy(&v, in.data() + *at, sizeof(T));
  *at += sizeof(T);
  return v;
}
}  // namespace

void World::save(const std::string& path) const {
  std::string out(kWorldMagic, 8);
  putRaw<std::uint32_t>(&out, 1);
  putRaw<std::uint32_t>(&out, static_cast<std::uint32_t>(impl_->organs.size()));
  for (const auto& o : impl_->organs) {
    putRaw<std::uint32_t>(&out, static_cast<std::uint32_t>(o.config.name.size()));
    out += o.config.name;
    const std::string m = encodeModel(o.rec);
    putRaw<std::uint64_t>(&out, m.size());
    out += m;
  }
  writeFileAtomically(path, out, "world file");  // a kill mid-save leaves the old file
}

void World::load(const std::string& path) {
  const std::optional<std::string> file = readRegularFile(path, kMaxModelFileBytes, "world file");
  if (!file) throw Error(ErrorCode::kFileNotFound, path + ": cannot open");
  const std::string& in = *file;
  if (in.size() < 16 || in.compare(0, 8, std::string(kWorldMagic, 8)) != 0)
    throw ParseError(path + ": not a world file (bad magic)");
  std::size_t at = 8;
  const auto version = getRaw<std::uint32_t>(in, &at, path);
  if (version != 1)
    throw ParseError(path + ": unknown world file version " + std::to_string(version));
  const auto count = getRaw<std::uint32_t>(in, &at, path);
  if (count > 10000) throw ParseError(path + ": implausible organ count");
  std::vector<std::pair<std::string, OrganReconstruction>> models;
  for (std::uint32_t k = 0; k < count; ++k) {
    const auto n = getRaw<std::uint32_t>(in, &at, path);
    if (at + n > in.size()) throw ParseError(path + ": truncated organ name");
    std::string name = in.substr(at, n);
    at += n;
    const auto len = getRaw<std::uint64_t>(in, &at, path);
    if (at + len > in.size()) throw ParseError(path + ": truncated model of '" + name + "'");
    models.emplace_back(name, decodeModel(in.substr(at, len), path + ":" + name));
    at += len;
    impl_->organIndex(models.back().first);  // NotFound for an organ this scene does not have
  }
  if (at != in.size()) throw ParseError(path + ": trailing bytes");
  Impl copy(*impl_);
  copy.placement.check = false;  // the saved models are placed together, not one by one
  for (auto& m : models) copy.replaceOrgan(copy.organIndex(m.first), m.second);
  copy.placement = impl_->placement;
  *impl_ = std::move(copy);
}

}  // namespace core
}  // namespace particle_organ_model
