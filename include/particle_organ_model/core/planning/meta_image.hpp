/// @file meta_image.hpp
/// MetaImage (`.mha`, header and data in one file) images on a regular axis-aligned grid, as ITK
/// and plastimatch read and write them: a text header (`ObjectType = Image`, `NDims = 3`,
/// `Offset` = the position of the first voxel's centre, `ElementSpacing`, `DimSize`,
/// `ElementNumberOfChannels`, `ElementType`, `ElementDataFile = LOCAL`), then the voxels, x
/// fastest, little endian, uncompressed. Coordinates are those of the file: the export writes
/// millimetres in the DICOM patient frame (LPS, `AnatomicalOrientation = RAI` in ITK's words),
/// identity `TransformMatrix`.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

/// A regular axis-aligned grid: voxel (i, j, k) has its centre at origin + (i, j, k) * spacing.
struct VoxelGrid {
  Vec3 origin = Vec3::Zero();          ///< centre of voxel (0, 0, 0), in the file's unit
  Vec3 spacing = Vec3::Ones();         ///< voxel size per axis, > 0, in the file's unit
  std::array<int, 3> dims{{0, 0, 0}};  ///< voxels per axis
  std::size_t count() const {
    return static_cast<std::size_t>(dims[0]) * static_cast<std::size_t>(dims[1]) *
           static_cast<std::size_t>(dims[2]);
  }
  /// Linear index of voxel (i, j, k), x fastest.
  std::size_t index(int i, int j, int k) const {
    return (static_cast<std::size_t>(k) * dims[1] + j) * dims[0] + i;
  }
  Vec3 centre(int i, int j, int k) const {
    return origin + Vec3(i * spacing.x(), j * spacing.y(), k * spacing.z());
  }
};

/// An image: `channels` values per voxel, stored as float (voxel-major: the channels of one voxel
/// are contiguous, as in the file).
struct MetaImage {
  VoxelGrid grid;
  int channels = 1;
  std::vector<float> data;  ///< grid.count() * channels values
};

/// Write `image` as an uncompressed MetaImage with ElementType MET_FLOAT.
/// @throw InvalidArgument when data.size() != grid.count() * channels, a dimension < 1, a
///        spacing <= 0 or a non-finite origin or spacing;
///        Error(kAccessDenied) when the file cannot be written (names the path).
void writeMetaImage(const std::string& path, const MetaImage& image);

/// Read an uncompressed 3D MetaImage with local data (ElementDataFile = LOCAL) of element type
/// MET_UCHAR, MET_CHAR, MET_USHORT, MET_SHORT, MET_UINT, MET_INT, MET_FLOAT or MET_DOUBLE (any
/// channel count); the values are converted to float. A TransformMatrix other than the identity
/// is refused (the grid is axis-aligned).
/// @throw Error(kFileNotFound) a missing file; ParseError a malformed header, compressed or
///        external data, an unsupported element type, a big-endian file, truncated data.
MetaImage readMetaImage(const std::string& path);

}  // namespace core
}  // namespace particle_organ_model
