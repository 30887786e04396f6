#include "particle_organ_model/core/planning/meta_image.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {
namespace {

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

std::vector<double> numbers(const std::string& path, const std::string& key,
                            const std::string& value, std::size_t expected) {
  std::istringstream in(value);
  std::vector<double> v;
  std::string word;
  while (in >> word) {
    char* end = nullptr;
    const double x = std::strtod(word.c_str(), &end);
    if (*end != '\0' || !std::isfinite(x)) {
      throw ParseError(path + ": MetaImage key " + key + ": not a number: '" + word + "'");
    }
    v.push_back(x);
  }
  if (v.size() != expected) {
    throw ParseError(path + ": MetaImage key " + key + " has " + std::to_string(v.size()) +
                     " values, expected " + std::to_string(expected));
  }
  return v;
}

template <typename T>
void convert(const char* bytes, std::size_t n, std::vector<float>* out) {
  out->resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    T v;
    std::memcpy(&v, bytes + i * sizeof(T), sizeof(T));
    (*out)[i] = static_cast<float>(v);
  }
}

}  // namespace

void writeMetaImage(const std::string& path, const MetaImage& image) {
  const VoxelGrid& g = image.grid;
  for (int a = 0; a < 3; ++a) {
    if (g.dims[a] < 1) throw InvalidArgument("writeMetaImage: grid dimension < 1");
    if (!(g.spacing[a] > 0.0) || !std::isfinite(g.spacing[a]))
      throw InvalidArgument("writeMetaImage: grid spacing must be finite and > 0");
  }
  if (!g.origin.allFinite()) throw InvalidArgument("writeMetaImage: non-finite grid origin");
  if (image.channels < 1) throw InvalidArgument("writeMetaImage: channels must be >= 1");
  if (image.data.size() != g.count() * static_cast<std::size_t>(image.channels)) {
    throw InvalidArgument("writeMetaImage: " + std::to_string(image.data.size()) + " values for " +
                          std::to_string(g.count()) + " voxels of " +
                          std::to_string(image.channels) + " channels");
  }
  std::ofstream f(path, std::ios::binary);
  if (!f) throw Error(ErrorCode::kAccessDenied, "cannot write " + path);
  std::ostringstream h;
  h.precision(10);
  h << "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
       "CompressedData = False\nTransformMatrix = 1 0 0 0 1 0 0 0 1\n"
    << "Offset = " << g.origin.x() << " " << g.origin.y() << " " << g.origin.z() << "\n"
    << "CenterOfRotation = 0 0 0\nAnatomicalOrientation = RAI\n"
    << "ElementSpacing = " << g.spacing.x() << " " << g.spacing.y() << " " << g.spacing.z() << "\n"
    << "DimSize = " << g.dims[0] << " " << g.dims[1] << " " << g.dims[2] << "\n";
  if (image.channels > 1) h << "ElementNumberOfChannels = " << image.channels << "\n";
  h << "ElementType = MET_FLOAT\nElementDataFile = LOCAL\n";
  const std::string header = h.str();
  f.write(header.data(), static_cast<std::streamsize>(header.size()));
  static_assert(sizeof(float) == 4, "MET_FLOAT is 4 bytes");
  f.write(reinterpret_cast<const char*>(image.data.data()),
          static_cast<std::streamsize>(image.data.size() * sizeof(float)));
  if (!f) throw Error(ErrorCode::kAccessDenied, "cannot write " + path);
}

MetaImage readMetaImage(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw Error(ErrorCode::kFileNotFound, "MetaImage file not found: " + path);
  }
  std::ifstream f(path, std::ios::binary);
  std::map<std::string, std::string> keys;
  std::string line;
  bool data_follows = false;
  while (std::getline(f, line)) {
    const auto eq = line.find('=');
    if (eq == std::string::npos) throw ParseError(path + ": MetaImage header line without '='");
    const std::string key = trim(line.substr(0, eq)), value = trim(line.substr(eq + 1));
    keys[key] = value;
    if (key == "ElementDataFile") {
      data_follows = true;
      break;
    }
    if (keys.size() > 64) throw ParseError(path + ": MetaImage header too long");
  }
  if (!data_follows) throw ParseError(path + ": no ElementDataFile key (not a MetaImage)");
  auto get = [&](const std::string& key) -> std::string {
    const auto it = keys.find(key);
    if (it == keys.end()) throw ParseError(path + ": MetaImage key " + key + " missing");
    return it->second;
  };
  if (get("ElementDataFile") != "LOCAL")
    throw ParseError(path + ": only local data (ElementDataFile = LOCAL) is read");
  if (get("NDims") != "3") throw ParseError(path + ": only 3D MetaImages are read");
  for (const char* k : {"CompressedData", "BinaryDataByteOrderMSB", "ElementByteOrderMSB"}) {
    const auto it = keys.find(k);
    if (it != keys.end() && (it->second == "True" || it->second == "true"))
      throw ParseError(path + ": " + k + " = True is not supported");
  }
  const auto tm = keys.find("TransformMatrix");
  if (tm != keys.end()) {
    const std::vector<double> m = numbers(path, "TransformMatrix", tm->second, 9);
    const double id[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (int i = 0; i < 9; ++i)
      if (std::abs(m[i] - id[i]) > 1e-9)
        throw ParseError(path + ": a TransformMatrix other than the identity is not supported");
  }
  MetaImage img;
  const auto offset = keys.count("Offset") ? numbers(path, "Offset", keys["Offset"], 3)
                                           : std::vector<double>{0, 0, 0};
  const auto spacing = numbers(path, "ElementSpacing", get("ElementSpacing"), 3);
  const auto dims = numbers(path, "DimSize", get("DimSize"), 3);
  for (int a = 0; a < 3; ++a) {
    img.grid.origin[a] = offset[a];
    img.grid.spacing[a] = spacing[a];
    if (dims[a] < 1 || dims[a] > 1e5 || dims[a] != std::floor(dims[a]))
      throw ParseError(path + ": bad DimSize");
    img.grid.dims[a] = static_cast<int>(dims[a]);
  }
  if (keys.count("ElementNumberOfChannels")) {
    const double c =
        numbers(path, "ElementNumberOfChannels", keys["ElementNumberOfChannels"], 1)[0];
    if (c < 1 || c > 16 || c != std::floor(c)) throw ParseError(path + ": bad channel count");
    img.channels = static_cast<int>(c);
  }
  const std::string type = get("ElementType");
  const std::map<std::string, int> sizes = {{"MET_UCHAR", 1}, {"MET_CHAR", 1},  {"MET_USHORT", 2},
                                            {"MET_SHORT", 2}, {"MET_UINT", 4},  {"MET_INT", 4},
                                            {"MET_FLOAT", 4}, {"MET_DOUBLE", 8}};
  const auto st = sizes.find(type);
  if (st == sizes.end()) throw ParseError(path + ": unsupported ElementType " + type);
  const std::size_t n = img.grid.count() * static_cast<std::size_t>(img.channels);
  if (n > (std::size_t{1} << 31)) throw LimitExceeded(path + ": MetaImage too large");
  std::vector<char> bytes(n * static_cast<std::size_t>(st->second));
  f.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (static_cast<std::size_t>(f.gcount()) != bytes.size())
    throw ParseError(path + ": MetaImage data truncated (" + std::to_string(f.gcount()) + " of " +
                     std::to_string(bytes.size()) + " bytes)");
  if (type == "MET_UCHAR") convert<std::uint8_t>(bytes.data(), n, &img.data);
  if (type == "MET_CHAR") convert<std::int8_t>(bytes.data(), n, &img.data);
  if (type == "MET_USHORT") convert<std::uint16_t>(bytes.data(), n, &img.data);
  if (type == "MET_SHORT") convert<std::int16_t>(bytes.data(), n, &img.data);
  if (type == "MET_UINT") convert<std::uint32_t>(bytes.data(), n, &img.data);
  if (type == "MET_INT") convert<std::int32_t>(bytes.data(), n, &img.data);
  if (type == "MET_FLOAT") convert<float>(bytes.data(), n, &img.data);
  if (type == "MET_DOUBLE") convert<double>(bytes.data(), n, &img.data);
  return img;
}

}  // namespace core
}  // namespace particle_organ_model
