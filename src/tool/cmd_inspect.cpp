// organ_tool inspect: load a mesh file, validate and repair it, print the report.
#include <cctype>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>

#include "commands.hpp"
#include "particle_organ_model/core/errors.hpp"
#include "particle_organ_model/core/json_writer.hpp"
#include "particle_organ_model/core/mesh_boundary.hpp"

namespace particle_organ_model {
namespace tool {

namespace {

const char* kInspectUsage =
    "usage: organ_tool inspect FILE [--units mm|cm|m] [--roi NAME] [--json]\n"
    "                          [--max-triangles N] [--max-bytes N]\n"
    "Reads a mesh (STL, OBJ, PLY, OFF and every other format assimp reads), merges duplicate\n"
    "vertices, checks and repairs it, and prints the validation report: closed, manifold,\n"
    "orientation (inside-out meshes are flipped), degenerate and duplicate faces, components,\n"
    "Euler characteristic, genus, area, volume, bounding box (SI units).\n"
    "  --units U          unit of the file's coordinates (default mm)\n"
    "  --roi NAME         for a DICOM RT Structure Set: the ROI to inspect\n"
    "  --json             one JSON object on stdout instead of the text report\n"
    "  --max-triangles N  refuse larger meshes (default 5000000)\n"
    "  --max-bytes N      refuse larger files (default 1073741824)\n"
    "Exit status: 0 usable, 1 unusable or unreadable (the error on stderr), 2 bad usage.\n";

bool looksLikeDicom(const std::string& path) {
  if (path.size() >= 4) {
    std::string ext = path.substr(path.size() - 4);
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ext == ".dcm") return true;
  }
  std::ifstream f(path, std::ios::binary);
  char buf[132];
  if (!f.read(buf, sizeof(buf))) return false;
  return std::memcmp(buf + 128, "DICM", 4) == 0;
}

std::uint64_t parseCount(const std::string& flag, const std::string& text) {
  try {
    std::size_t used = 0;
    const unsigned long long v = std::stoull(text, &used);
    if (used != text.size() || v == 0 || text[0] == '-') throw std::invalid_argument(text);
    return v;
  } catch (const std::exception&) {
    throw core::InvalidArgument(flag + " needs a positive integer, got '" + text + "'");
  }
}

}  // namespace

int runInspect(const Args& args) {
  std::string file, roi;
  bool json = false;
  core::MeshLoadOptions options;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto next = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw core::InvalidArgument(a + " needs a value");
      return args[++i];
    };
    try {
      if (a == "--help" || a == "-h") {
        std::cout << kInspectUsage;
        return 0;
      } else if (a == "--json") {
        json = true;
      } else if (a == "--units") {
        options.read.units = core::parseLengthUnit(next());
      } else if (a == "--roi") {
        roi = next();
      } else if (a == "--max-triangles") {
        options.read.max_triangles = parseCount(a, next());
      } else if (a == "--max-bytes") {
        options.read.max_file_bytes = parseCount(a, next());
      } else if (!a.empty() && a[0] == '-') {
        std::cerr << "organ_tool inspect: unknown option '" << a << "'\n" << kInspectUsage;
        return 2;
      } else if (file.empty()) {
        file = a;
      } else {
        std::cerr << "organ_tool inspect: one FILE only ('" << a << "' is extra)\n";
        return 2;
      }
    } catch (const core::InvalidArgument& e) {
      std::cerr << "organ_tool inspect: " << e.what() << "\n" << kInspectUsage;
      return 2;
    }
  }
  if (file.empty()) {
    std::cerr << "organ_tool inspect: missing FILE\n" << kInspectUsage;
    return 2;
  }
  if (looksLikeDicom(file)) {
    std::cerr << "organ_tool inspect: " << file
              << ": DICOM RT Structure Sets are not supported by this build yet\n";
    return 1;
  }
  if (!roi.empty()) {
    std::cerr << "organ_tool inspect: --roi applies to DICOM RT Structure Sets only\n";
    return 2;
  }
  const core::LoadedMesh loaded = core::loadMesh(file, options);
  const core::MeshReport& r = loaded.report;
  if (json) {
    core::JsonWriter w(2);
    w.beginObject().field("file", file).field("units", core::lengthUnitName(options.read.units));
    core::writeMeshReportFields(r, &w);
    w.endObject();
    std::cout << w.str() << "\n";
  } else {
    std::cout << "units of " << file << ": " << core::lengthUnitName(options.read.units) << "\n"
              << r.text();
  }
  if (!r.usable()) {
    for (const std::string& e : r.errors) {
      std::cerr << "organ_tool inspect: " << core::errorCodeName(core::ErrorCode::kMeshDefect)
                << ": " << e << "\n";
    }
    return 1;
  }
  return 0;
}

}  // namespace tool
}  // namespace particle_organ_model
