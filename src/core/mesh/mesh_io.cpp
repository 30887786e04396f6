#include "particle_organ_model/core/mesh/mesh_io.hpp"

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {

void MeshReadOptions::validate() const {
  if (max_file_bytes == 0) throw InvalidArgument("max_file_bytes must be > 0");
  if (max_triangles == 0) throw InvalidArgument("max_triangles must be > 0");
  for (const std::string& e : extra_formats) {
    const bool plain = !e.empty() && std::all_of(e.begin(), e.end(), [](unsigned char c) {
      return std::islower(c) || std::isdigit(c);
    });
    if (!plain) {
      throw InvalidArgument("extra_formats entry '" + e +
                            "' is not an extension (lower-case letters and digits, no dot)");
    }
    if (e == "stl" || e == "obj" || e == "ply" || e == "off") {
      throw InvalidArgument("extra_formats entry '" + e + "' is read without being listed");
    }
  }
}

namespace {

std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext;
}

/// Refuses an STL file that assimp would only report as "Failed to determine STL storage
/// representation": a binary STL (80-byte header, uint32 triangle count n, then 50 bytes per
/// triangle) must have exactly 84 + 50 n bytes. A file is taken as ASCII STL when it starts with
/// "solid" and its first kilobyte is text or contains "facet" (binary headers may also start with
/// "solid", but the count and the floats that follow are not text).
void checkStlSize(const std::string& path, std::uintmax_t bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ParseError("cannot open mesh file '" + path + "'");
  std::string head(static_cast<std::size_t>(std::min<std::uintmax_t>(bytes, 1024)), '\0');
  in.read(&head[0], static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  const bool text = std::all_of(head.begin(), head.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return (u >= 0x20 && u < 0x7f) || u == '\n' || u == '\r' || u == '\t' || u == '\f' || u == '\v';
  });
  const std::size_t first = head.find_first_not_of(" \t\r\n");
  const bool solid = first != std::string::npos && head.compare(first, 5, "solid") == 0;
  if (solid && (text || head.find("facet") != std::string::npos)) return;  // ASCII: assimp
  if (text) {
    throw ParseError("mesh file '" + path +
                     "' is not an STL file: it is text but does not start "
                     "with \"solid\"");
  }
  if (bytes < 84) {
    throw ParseError("truncated binary STL '" + path + "': " + std::to_string(bytes) +
                     " bytes, less than the 84-byte header");
  }
  std::uint32_t n = 0;
  std::memcpy(&n, head.data() + 80, 4);  // little-endian, as STL stores it
  const std::uint64_t expected = 84 + 50 * static_cast<std::uint64_t>(n);
  if (bytes != expected) {
    throw ParseError(std::string(bytes < expected ? "truncated binary STL" : "binary STL") + " '" +
                     path + "': header says " + std::to_string(n) + " triangles (" +
                     std::to_string(expected) + " bytes) but the file has " +
                     std::to_string(bytes) + " bytes");
  }
}

/// The element counts an OFF or PLY header declares, checked before assimp sees the file: a
/// header of a few bytes claiming 10^9 faces would otherwise make the importer allocate and fill
/// gigabytes (a 50-byte OFF file held a loader for minutes). Refused: more faces than
/// max_triangles (LimitExceeded), and counts the file is too small to hold, at the smallest
/// encoding of each element (ParseError "truncated ..."). Headers this parser does not understand
/// are left to assimp.
void checkDeclaredCounts(const std::string& path, std::uintmax_t bytes,
                         std::uint64_t max_triangles) {
  const std::string ext = lowerExtension(path);
  if (ext != ".off" && ext != ".ply") return;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ParseError("cannot open mesh file '" + path + "'");
  std::string head(static_cast<std::size_t>(std::min<std::uintmax_t>(bytes, 65536)), '\0');
  in.read(&head[0], static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  auto refuse = [&](const std::string& kind, double vertices, double faces, double min_bytes) {
    std::ostringstream os;
    os << "truncated " << kind << " file '" << path << "': its header declares "
       << static_cast<std::uint64_t>(vertices) << " vertices and "
       << static_cast<std::uint64_t>(faces) << " faces (at least "
       << static_cast<std::uint64_t>(min_bytes) << " bytes) but the file has " << bytes << " bytes";
    throw ParseError(os.str());
  };
  auto tooMany = [&](const std::string& kind, double faces) {
    std::ostringstream os;
    os << kind << " file '" << path << "' declares " << static_cast<std::uint64_t>(faces)
       << " faces, more than max_triangles = " << max_triangles;
    throw LimitExceeded(os.str());
  };
  if (ext == ".off") {
    // Tokens, '#' comments skipped: [ST][C][N][4][n]OFF, then nv nf ne (ASCII only).
    std::istringstream is(head);
    std::vector<std::string> tok;
    std::string line;
    while (tok.size() < 5 && std::getline(is, line)) {
      const auto hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      std::istringstream ls(line);
      std::string t;
      while (tok.size() < 5 && ls >> t) tok.push_back(t);
    }
    if (tok.size() < 3 || tok[0].size() < 3 || tok[0].compare(tok[0].size() - 3, 3, "OFF") != 0)
      return;
    if (tok.size() > 1 && tok[1] == "BINARY") return;
    double nv = 0.0, nf = 0.0;
    try {
      std::size_t used = 0;
      nv = std::stod(tok[1], &used);
      if (used != tok[1].size()) return;
      nf = std::stod(tok[2], &used);
      if (used != tok[2].size()) return;
    } catch (const std::exception&) {
      return;
    }
    if (nv < 0 || nf < 0) {
      throw ParseError("OFF file '" + path + "' declares a negative vertex or face count (" +
                       tok[1] + ", " + tok[2] + ")");
    }
    if (nf > static_cast<double>(max_triangles)) tooMany("OFF", nf);
    const double min_bytes = 6.0 * nv + 8.0 * nf;  // "0 0 0\n" and "3 0 1 2\n"
    if (min_bytes > static_cast<double>(bytes)) refuse("OFF", nv, nf, min_bytes);
    return;
  }
  // PLY: "format ascii|binary_* 1.0", "element NAME N", "property TYPE NAME" or
  // "property list TYPE TYPE NAME", up to "end_header".
  if (head.compare(0, 3, "ply") != 0) return;
  const std::size_t end = head.find("end_header");
  if (end == std::string::npos) return;
  std::istringstream is(head.substr(0, end));
  auto typeSize = [](const std::string& t) -> double {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" ||
        t == "float32")
      return 4;
    if (t == "double" || t == "float64") return 8;
    return 1;
  };
  bool ascii = true;
  std::string line, element;
  double nv = 0.0, nf = 0.0, min_bytes = 0.0, element_count = 0.0, element_bytes = 0.0;
  auto closeElement = [&]() { min_bytes += element_count * element_bytes; };
  while (std::getline(is, line)) {
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "format") {
      std::string f;
      ls >> f;
      ascii = f == "ascii";
    } else if (key == "element") {
      closeElement();
      double n = -1.0;
      ls >> element >> n;
      if (!ls || n < 0) return;  // assimp's to refuse
      element_count = n;
      element_bytes = 0.0;
      if (element == "vertex") nv = n;
      if (element == "face") nf = n;
    } else if (key == "property") {
      std::string type;
      ls >> type;
      if (type == "list") {
        std::string count_type, item_type;
        ls >> count_type >> item_type;
        // A face has at least 3 indices; other lists may be empty.
        const double items = element == "face" ? 3.0 : 0.0;
        element_bytes +=
            ascii ? 2.0 * (1.0 + items) : typeSize(count_type) + items * typeSize(item_type);
      } else {
        element_bytes += ascii ? 2.0 : typeSize(type);
      }
    }
  }
  closeElement();
  if (nf > static_cast<double>(max_triangles)) tooMany("PLY", nf);
  if (min_bytes > static_cast<double>(bytes)) refuse("PLY", nv, nf, min_bytes);
}

/// The first `limit` bytes of the file.
std::string fileHead(const std::string& path, std::uintmax_t bytes, std::size_t limit) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ParseError("cannot open mesh file '" + path + "'");
  std::string head(static_cast<std::size_t>(std::min<std::uintmax_t>(bytes, limit)), '\0');
  in.read(&head[0], static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  return head;
}

bool isText(unsigned char u) {
  return (u >= 0x20 && u < 0x7f) || u == '\n' || u == '\r' || u == '\t' || u == '\f' || u == '\v' ||
         u >= 0x80;  // >= 0x80: UTF-8 in comments and object names
}

/// A printable excerpt of `word` for an error message.
std::string excerpt(const std::string& word) {
  std::string out;
  for (char c : word.substr(0, 16)) {
    out += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  }
  return word.size() > 16 ? out + "..." : out;
}

/// OBJ: text whose non-empty, non-comment lines (in the first 64 KiB) start with an OBJ keyword,
/// at least one of them a vertex.
void checkObjContent(const std::string& path, std::uintmax_t bytes) {
  static const std::set<std::string> kKeywords = {
      "v",         "vt",    "vn",     "vp",     "f",        "l",        "p",     "o",
      "g",         "s",     "mtllib", "usemtl", "cstype",   "deg",      "bmat",  "step",
      "curv",      "curv2", "surf",   "parm",   "trim",     "hole",     "scrv",  "sp",
      "end",       "con",   "mg",     "bevel",  "c_interp", "d_interp", "lod",   "shadow_obj",
      "trace_obj", "ctech", "stech",  "call",   "csh",      "maplib",   "usemap"};
  const std::string head = fileHead(path, bytes, 65536);
  const bool truncated = head.size() < bytes;
  if (!std::all_of(head.begin(), head.end(), [](char c) { return isText(c); })) {
    throw ParseError("mesh file '" + path + "' is not an OBJ file: it is not text");
  }
  std::istringstream is(head);
  std::string line;
  std::size_t number = 0;
  bool vertex = false;
  while (std::getline(is, line)) {
    ++number;
    if (truncated && is.eof()) break;  // the last line may be cut by the window
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    std::string key;
    if (!(ls >> key)) continue;
    if (kKeywords.count(key) == 0) {
      throw ParseError("mesh file '" + path + "' is not an OBJ file: line " +
                       std::to_string(number) + " starts with '" + excerpt(key) +
                       "', not an OBJ keyword");
    }
    vertex = vertex || key == "v";
  }
  if (!vertex && !truncated) {
    throw ParseError("mesh file '" + path + "' is not an OBJ file: it has no vertex ('v') line");
  }
}

}  // namespace

void checkMeshFileAllowed(const std::string& path, std::uintmax_t bytes,
                          const std::vector<std::string>& extra_formats) {
  const std::string ext = lowerExtension(path);
  if (ext == ".stl") {
    checkStlSize(path, bytes);
  } else if (ext == ".obj") {
    checkObjContent(path, bytes);
  } else if (ext == ".ply") {
    const std::string head = fileHead(path, bytes, 5);
    if (head.compare(0, 3, "ply") != 0 || head.size() < 4 || (head[3] != '\n' && head[3] != '\r')) {
      throw ParseError("mesh file '" + path +
                       "' is not a PLY file: it does not start with the line \"ply\"");
    }
  } else if (ext == ".off") {
    std::istringstream is(fileHead(path, bytes, 4096));
    std::string line, first;
    while (first.empty() && std::getline(is, line)) {
      const auto hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      std::istringstream ls(line);
      ls >> first;
    }
    // [ST][C][N][4][n]OFF, possibly glued to the vertex count's line in old files: the word
    // must end with OFF and have at most 5 letters before it.
    const bool off =
        first.size() >= 3 && first.size() <= 8 && first.compare(first.size() - 3, 3, "OFF") == 0;
    if (!off) {
      throw ParseError("mesh file '" + path + "' is not an OFF file: its first word is '" +
                       excerpt(first) + "', not OFF");
    }
  } else {
    const std::string bare = ext.empty() ? "" : ext.substr(1);
    if (bare.empty() ||
        std::find(extra_formats.begin(), extra_formats.end(), bare) == extra_formats.end()) {
      throw ParseError("mesh file '" + path + "': " +
                       (ext.empty() ? std::string("no extension") : "extension '" + ext + "'") +
                       " is not an allowed mesh format (STL, OBJ, PLY and OFF are read; other "
                       "assimp formats only when listed in extra_formats, the node's "
                       "~extra_mesh_formats)");
    }
  }
}

TriangleMesh readMeshFile(const std::string& path, const MeshReadOptions& options) {
  options.validate();
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) {
    throw Error(ErrorCode::kFileNotFound, "mesh file '" + path + "' does not exist");
  }
  if (!fs::is_regular_file(st)) {
    throw Error(ErrorCode::kFileNotFound, "mesh file '" + path + "' is not a regular file");
  }
  const std::uintmax_t bytes = fs::file_size(path, ec);
  if (ec) throw ParseError("cannot read the size of mesh file '" + path + "': " + ec.message());
  if (bytes > options.max_file_bytes) {
    throw LimitExceeded(
        "mesh file '" + path + "' has " + std::to_string(bytes) +
        " bytes, more than max_file_bytes = " + std::to_string(options.max_file_bytes));
  }
  if (bytes == 0) throw ParseError("mesh file '" + path + "' is empty (0 bytes)");
  checkMeshFileAllowed(path, bytes, options.extra_formats);
  checkDeclaredCounts(path, bytes, options.max_triangles);

  Assimp::Importer importer;
  // Points and lines are dropped; polygons are split into triangles. Nothing else: no vertex
  // joining, no normal fixing, no degenerate removal (mesh_validation does that, and reports).
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_SortByPType);
  if (scene == nullptr) {
    throw ParseError("cannot read mesh file '" + path + "': " + importer.GetErrorString());
  }
  if (scene->mNumMeshes == 0) {
    throw ParseError("mesh file '" + path + "' contains no mesh (assimp found " +
                     std::to_string(scene->mNumMeshes) + " meshes)");
  }

  const double scale = metresPerUnit(options.units);
  TriangleMesh out;
  std::size_t total = 0;
  auto appendMesh = [&](const aiMesh* m, const aiMatrix4x4& tf) {
    std::size_t tris = 0;
    for (unsigned f = 0; f < m->mNumFaces; ++f) tris += m->mFaces[f].mNumIndices == 3 ? 1 : 0;
    total += tris;
    if (total > options.max_triangles) {
      throw LimitExceeded("mesh file '" + path + "' has more than max_triangles = " +
                          std::to_string(options.max_triangles) + " triangles");
    }
    if (tris == 0) return;
    const Index base = static_cast<Index>(out.vertices.size());
    out.vertices.reserve(out.vertices.size() + m->mNumVertices);
    for (unsigned v = 0; v < m->mNumVertices; ++v) {
      // A vertex with a non-finite coordinate is kept untransformed, so that validation can name
      // the bad coordinate: through the node transform (even the identity) 0 * NaN and 0 * Inf
      // would make all three NaN.
      const aiVector3D& raw = m->mVertices[v];
      const bool finite = std::isfinite(raw.x) && std::isfinite(raw.y) && std::isfinite(raw.z);
      const aiVector3D q = finite ? tf * raw : raw;
      out.vertices.emplace_back(scale * static_cast<double>(q.x), scale * static_cast<double>(q.y),
                                scale * static_cast<double>(q.z));
    }
    for (unsigned f = 0; f < m->mNumFaces; ++f) {
      const aiFace& face = m->mFaces[f];
      if (face.mNumIndices != 3) continue;
      Triangle t;
      for (int k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= m->mNumVertices) {
          throw ParseError("mesh file '" + path + "': face " + std::to_string(f) +
                           " refers to vertex " + std::to_string(face.mIndices[k]) + " of " +
                           std::to_string(m->mNumVertices));
        }
        t[k] = base + static_cast<Index>(face.mIndices[k]);
      }
      out.triangles.push_back(t);
    }
  };
  if (scene->mRootNode != nullptr) {
    std::function<void(const aiNode*, const aiMatrix4x4&, int)> walk =
        [&](const aiNode* node, const aiMatrix4x4& parent, int depth) {
          if (depth > 256) throw ParseError("mesh file '" + path + "': scene graph too deep");
          const aiMatrix4x4 tf = parent * node->mTransformation;
          for (unsigned i = 0; i < node->mNumMeshes; ++i) {
            if (node->mMeshes[i] < scene->mNumMeshes)
              appendMesh(scene->mMeshes[node->mMeshes[i]], tf);
          }
          for (unsigned c = 0; c < node->mNumChildren; ++c) walk(node->mChildren[c], tf, depth + 1);
        };
    walk(scene->mRootNode, aiMatrix4x4(), 0);
  } else {
    for (unsigned i = 0; i < scene->mNumMeshes; ++i) appendMesh(scene->mMeshes[i], aiMatrix4x4());
  }
  if (out.triangles.empty()) {
    throw MeshDefect("mesh file '" + path + "' contains no triangle");
  }
  return out;
}

MeshFileFormat meshFileFormatFromPath(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (ext == ".stl") return MeshFileFormat::kStlBinary;
  if (ext == ".obj") return MeshFileFormat::kObj;
  if (ext == ".ply") return MeshFileFormat::kPly;
  if (ext == ".off") return MeshFileFormat::kOff;
  throw InvalidArgument("cannot write mesh file '" + path +
                        "': unknown extension (expected .stl, .obj, .ply or .off)");
}

namespace {

void putU32(std::ostream& os, std::uint32_t v) {
  const unsigned char b[4] = {static_cast<unsigned char>(v), static_cast<unsigned char>(v >> 8),
                              static_cast<unsigned char>(v >> 16),
                              static_cast<unsigned char>(v >> 24)};
  os.write(reinterpret_cast<const char*>(b), 4);
}

void putF32(std::ostream& os, double d) {
  const float f = static_cast<float>(d);
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  putU32(os, u);
}

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

}  // namespace

void writeMeshFile(const std::string& path, const TriangleMesh& mesh, MeshFileFormat format,
                   LengthUnit units) {
  if (path.empty()) throw InvalidArgument("writeMeshFile: empty path");
  const Index nv = static_cast<Index>(mesh.vertices.size());
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    for (Index v : mesh.triangles[f]) {
      if (v < 0 || v >= nv) {
        throw InvalidArgument("writeMeshFile: triangle " + std::to_string(f) +
                              " refers to vertex " + std::to_string(v) + " of " +
                              std::to_string(nv));
      }
    }
  }
  const double inv = 1.0 / metresPerUnit(units);
  std::ofstream os(path, format == MeshFileFormat::kStlBinary ? std::ios::binary | std::ios::out
                                                              : std::ios::out);
  if (!os) throw Error(ErrorCode::kAccessDenied, "cannot open '" + path + "' for writing");
  auto vtx = [&](Index i) { return Vec3(mesh.vertices[i] * inv); };
  auto normal = [&](const Triangle& t) {
    const Vec3 n = (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                       .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    const double l = n.norm();
    return l > 0.0 ? Vec3(n / l) : Vec3::Zero();
  };
  switch (format) {
    case MeshFileFormat::kStlBinary: {
      char header[80] = {0};
      std::snprintf(header, sizeof(header), "particle_organ_model binary STL, units %s",
                    lengthUnitName(units));
      os.write(header, 80);
      putU32(os, static_cast<std::uint32_t>(mesh.triangles.size()));
      for (const Triangle& t : mesh.triangles) {
        const Vec3 n = normal(t);
        for (int k = 0; k < 3; ++k) putF32(os, n[k]);
        for (Index v : t) {
          const Vec3 p = vtx(v);
          for (int k = 0; k < 3; ++k) putF32(os, p[k]);
        }
        const char attr[2] = {0, 0};
        os.write(attr, 2);
      }
      break;
    }
    case MeshFileFormat::kStlAscii: {
      os << "solid particle_organ_model\n";
      for (const Triangle& t : mesh.triangles) {
        const Vec3 n = normal(t);
        os << "  facet normal " << num(n.x()) << " " << num(n.y()) << " " << num(n.z()) << "\n";
        os << "    outer loop\n";
        for (Index v : t) {
          const Vec3 p = vtx(v);
          os << "      vertex " << num(p.x()) << " " << num(p.y()) << " " << num(p.z()) << "\n";
        }
        os << "    endloop\n  endfacet\n";
      }
      os << "endsolid particle_organ_model\n";
      break;
    }
    case MeshFileFormat::kObj: {
      os << "# particle_organ_model, units " << lengthUnitName(units) << "\n";
      for (Index i = 0; i < nv; ++i) {
        const Vec3 p = vtx(i);
        os << "v " << num(p.x()) << " " << num(p.y()) << " " << num(p.z()) << "\n";
      }
      for (const Triangle& t : mesh.triangles) {
        os << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
      }
      break;
    }
    case MeshFileFormat::kPly: {
      os << "ply\nformat ascii 1.0\ncomment particle_organ_model, units " << lengthUnitName(units)
         << "\nelement vertex " << nv
         << "\nproperty float x\nproperty float y\nproperty float z\nelement face "
         << mesh.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
      for (Index i = 0; i < nv; ++i) {
        const Vec3 p = vtx(i);
        os << num(p.x()) << " " << num(p.y()) << " " << num(p.z()) << "\n";
      }
      for (const Triangle& t : mesh.triangles) {
        os << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
      }
      break;
    }
    case MeshFileFormat::kOff: {
      os << "OFF\n" << nv << " " << mesh.triangles.size() << " 0\n";
      for (Index i = 0; i < nv; ++i) {
        const Vec3 p = vtx(i);
        os << num(p.x()) << " " << num(p.y()) << " " << num(p.z()) << "\n";
      }
      for (const Triangle& t : mesh.triangles) {
        os << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
      }
      break;
    }
  }
  os.flush();
  if (!os) throw Error(ErrorCode::kAccessDenied, "writing '" + path + "' failed");
}

void writeMeshFile(const std::string& path, const TriangleMesh& mesh, LengthUnit units) {
  writeMeshFile(path, mesh, meshFileFormatFromPath(path), units);
}

}  // namespace core
}  // namespace particle_organ_model
