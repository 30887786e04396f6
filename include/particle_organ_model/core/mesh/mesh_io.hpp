/// @file mesh_io.hpp
/// Reading triangle meshes from files (through assimp: STL ascii/binary, OBJ, PLY, OFF and every
/// other format assimp reads) and writing them (own writers: STL binary/ascii, OBJ, PLY, OFF).
///
/// Units: files carry no unit; the caller says which one (LengthUnit, common/units.hpp). The
/// default for mesh files is millimetres, because medical exports (planning systems, segmentation
/// tools) are in mm. Inside the core everything is metres.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/common/units.hpp"

namespace particle_organ_model {
namespace core {

/// Options of readMeshFile.
struct MeshReadOptions {
  LengthUnit units = LengthUnit::kMillimetre;  ///< unit of the file's coordinates
  std::uint64_t max_file_bytes = 1ull << 30;   ///< files larger than this are refused [bytes]
  std::size_t max_triangles = 5000000;         ///< meshes with more triangles are refused
  /// Extensions (lower case, without the dot, e.g. "dae") of further formats handed to assimp as
  /// they are. By default only STL, OBJ, PLY and OFF files are read, and only when their content
  /// is of the format their extension names: assimp's other importers (MD3, MD5, LWO, AC3D, ...)
  /// have a record of heap overflows on hostile files, so they see no file unless allowed here.
  std::vector<std::string> extra_formats;
  /// @throw InvalidArgument naming the bad field (zero limits, an extension that is empty, has a
  /// dot or upper case letters, or is one of the four formats already read).
  void validate() const;
};

/// The allow-list readMeshFile applies before assimp sees a file: an extension .stl, .obj, .ply
/// or .off whose content is of that format (STL: "solid" text, or a binary of 84 + 50 n bytes;
/// OBJ: text whose lines start with OBJ keywords; PLY: the "ply" magic line; OFF: a first word
/// [ST][C][N][4][n]OFF), or an extension listed in `extra_formats`.
/// @throw ParseError naming the file and what is wrong (extension not allowed, or content that is
/// not the format of the extension)
void checkMeshFileAllowed(const std::string& path, std::uintmax_t bytes,
                          const std::vector<std::string>& extra_formats = {});

/// Reads every triangle of every mesh in the file, with node transforms applied, scaled to metres.
/// Polygons are triangulated; points and lines are ignored. Vertices are NOT merged and nothing
/// is repaired (see mesh_validation.hpp): the result is exactly what the file says.
/// @param path   the file; its extension and content must pass checkMeshFileAllowed
/// @return the triangles [m] in the file's frame (no patient transform yet)
/// @throw Error(kFileNotFound) when path does not exist or is not a regular file
/// @throw LimitExceeded when the file is larger than max_file_bytes or has more than max_triangles
/// @throw ParseError naming the file and assimp's reason when it cannot be read as a mesh
/// @throw MeshDefect when the file holds no triangle at all
TriangleMesh readMeshFile(const std::string& path, const MeshReadOptions& options = {});

/// Output formats of writeMeshFile.
enum class MeshFileFormat { kStlBinary, kStlAscii, kObj, kPly, kOff };

/// Format from the extension: .stl (binary), .obj, .ply, .off.
/// @throw InvalidArgument for another extension.
MeshFileFormat meshFileFormatFromPath(const std::string& path);

/// Writes a mesh given in metres, converted to `units` (default mm, the reader's default, so that
/// write + read round-trips). PLY is ASCII. Vertices are shared (indexed) in OBJ, PLY and OFF;
/// STL repeats them per triangle as the format requires.
/// @throw InvalidArgument on an empty path or a triangle index out of range
/// @throw Error(kAccessDenied) when the file cannot be opened for writing
void writeMeshFile(const std::string& path, const TriangleMesh& mesh, MeshFileFormat format,
                   LengthUnit units = LengthUnit::kMillimetre);
/// Same, with the format from the extension (see meshFileFormatFromPath).
void writeMeshFile(const std::string& path, const TriangleMesh& mesh,
                   LengthUnit units = LengthUnit::kMillimetre);

}  // namespace core
}  // namespace particle_organ_model
