/// @file model_io.hpp
/// Saving and loading a reconstructed organ (OrganReconstruction) in the native, versioned
/// binary format (.pom), and exporting its particles as PLY or CSV for other tools.
///
/// Native format, version 1 (all integers and IEEE-754 doubles little-endian):
///
///   offset  size  content
///   0       8     magic "POMODEL" followed by a zero byte
///   8       4     u32 format version (1)
///   12      4     u32 reserved (0)
///   16      8     u64 payload length L [bytes]
///   24      L     payload (below)
///   24+L    8     u64 FNV-1a 64-bit hash of the payload bytes
///
/// Payload, in order (str = u32 byte length + UTF-8 bytes):
///   str source; str units;
///   u32 layer count; per layer: str name, f64 radius, density, mass, band_min, band_max,
///       lj_m, lj_n, lj_e;
///   u64 options.seed; u32 option count; per option: str key, f64 value (every scalar of
///       ReconstructionOptions except layers and seed, by its C++ name);
///   u64 particle count N; f64 mass[N]; f64 radius[N]; f64 position[3N]; f64 velocity[3N];
///       f64 force[3N]; i32 organ[N]; i32 layer[N]; i32 zone[N]; u8 flags[N];
///   u64 vertex count V; f64 vertices[3V]; u64 triangle count F; i32 triangles[3F];
///   u32 report field count; per field: str key, f64 value (QualityReport scalars by name).
/// Loading validates like any input: bad magic, unknown version, truncation, a wrong hash,
/// trailing bytes, NaN or infinite values (except a layer's band_max = +inf), out-of-range
/// indices, non-positive radii or masses and inconsistent layers are all refused.
#pragma once

#include <iosfwd>
#include <string>

#include "particle_organ_model/core/recon/reconstruction.hpp"

namespace particle_organ_model {
namespace core {

constexpr std::uint32_t kModelFormatVersion = 1;

/// Serialises a model into the native format.
std::string encodeModel(const OrganReconstruction& model);
/// Parses and validates a native-format buffer; `name` appears in messages.
/// The boundary pointer of the result is null (the surface mesh is the boundary).
/// @throw ParseError naming the defect (and the byte offset for truncation).
OrganReconstruction decodeModel(const std::string& bytes, const std::string& name = "model");

/// Writes the native format (to a temporary file renamed into place).
/// @throw Error(kFileNotFound) if the directory does not exist / cannot be written.
void saveModel(const OrganReconstruction& model, const std::string& path);
/// Reads a native-format file. @throw Error(kFileNotFound), ParseError.
OrganReconstruction loadModel(const std::string& path);

/// ASCII PLY point cloud: one vertex per particle with properties x y z radius [m] (double),
/// layer, organ, zone (int), mass [kg] (double), flags (uchar).
void exportPly(const OrganReconstruction& model, std::ostream& out);
void exportPly(const OrganReconstruction& model, const std::string& path);

/// CSV with a header row: x,y,z,radius,layer,layer_name,mass,organ,zone,flags (SI units).
void exportCsv(const OrganReconstruction& model, std::ostream& out);
void exportCsv(const OrganReconstruction& model, const std::string& path);

/// Writes by extension: ".pom" native, ".ply" PLY, ".csv" CSV (case-insensitive).
/// @throw InvalidArgument for any other extension.
void writeModelFile(const OrganReconstruction& model, const std::string& path);

}  // namespace core
}  // namespace particle_organ_model
