#include "particle_organ_model/core/mesh_io.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "particle_organ_model/core/errors.hpp"

namespace particle_organ_model {
namespace core {

double metresPerUnit(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMillimetre: return 1e-3;
    case LengthUnit::kCentimetre: return 1e-2;
    case LengthUnit::kMetre: return 1.0;
  }
  return 1.0;
}

const char* lengthUnitName(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kMillimetre: return "mm";
    case LengthUnit::kCentimetre: return "cm";
    case LengthUnit::kMetre: return "m";
  }
  return "m";
}

LengthUnit parseLengthUnit(const std::string& text) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  if (t == "mm" || t == "millimetre" || t == "millimetres" || t == "millimeter" ||
      t == "millimeters") {
    return LengthUnit::kMillimetre;
  }
  if (t == "cm" || t == "centimetre" || t == "centimetres" || t == "centimeter" ||
      t == "centimeters") {
    return LengthUnit::kCentimetre;
  }
  if (t == "m" || t == "metre" || t == "metres" || t == "meter" || t == "meters") {
    return LengthUnit::kMetre;
  }
  throw InvalidArgument("unknown length unit '" + text + "' (expected mm, cm or m)");
}

void MeshReadOptions::validate() const {
  if (max_file_bytes == 0) throw InvalidArgument("max_file_bytes must be > 0");
  if (max_triangles == 0) throw InvalidArgument("max_triangles must be > 0");
}

namespace {

bool meshExtensionIsStl(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".stl";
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
    throw ParseError("mesh file '" + path + "' is not an STL file: it is text but does not start "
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

}  // namespace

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
    throw LimitExceeded("mesh file '" + path + "' has " + std::to_string(bytes) +
                        " bytes, more than max_file_bytes = " +
                        std::to_string(options.max_file_bytes));
  }
  if (bytes == 0) throw ParseError("mesh file '" + path + "' is empty (0 bytes)");
  if (meshExtensionIsStl(path)) checkStlSize(path, bytes);

  Assimp::Importer importer;
  // Points and lines are dropped; polygons are split into triangles. Nothing else: no vertex
  // joining, no normal fixing, no degenerate removal (mesh_validation does that, and reports).
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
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
            if (node->mMeshes[i] < scene->mNumMeshes) appendMesh(scene->mMeshes[node->mMeshes[i]], tf);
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
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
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
