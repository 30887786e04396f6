/// @file rtstruct.hpp
/// DICOM RT Structure Set (RTSTRUCT) reading and writing with DCMTK's dcmrt.
///
/// The ROIs are listed from the StructureSetROISequence (3006,0020) (ROI number and name); their
/// contours come from the ROIContourSequence (3006,0039) -> ContourSequence (3006,0040) ->
/// ContourData (3006,0050), x\y\z triples in millimetres in the DICOM patient coordinate system,
/// which IS the patient frame of this package (+x left, +y posterior, +z superior): the only
/// conversion is mm -> m. CLOSED_PLANAR contours of two or more points define a volume; POINT
/// contours and contours of a single point (of any type) are markers (fiducials, reference
/// points: what tracking follows); OPEN_PLANAR and OPEN_NONPLANAR contours are kept apart and do
/// not take part in the volume.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/shapes/contour_stack.hpp"

namespace particle_organ_model {
namespace core {

/// One region of interest of a structure set.
struct RtStructRoi {
  int number = 0;                           ///< ROI Number (3006,0022), unique in the set
  std::string name;                         ///< ROI Name (3006,0026)
  std::array<int, 3> color{{255, 0, 0}};    ///< ROI Display Color (3006,002A), RGB 0..255
  std::string interpreted_type = "ORGAN";   ///< RT ROI Interpreted Type (3006,00A4)
  std::vector<std::vector<Vec3>> contours;  ///< CLOSED_PLANAR polygons, patient frame [m]
  /// POINT contours and single-point contours, patient frame [m] (written as POINT).
  std::vector<Vec3> markers;
  /// OPEN_PLANAR / OPEN_NONPLANAR contours [m] (written as OPEN_PLANAR); no part of the volume.
  std::vector<std::vector<Vec3>> open_contours;
  /// Contours not read as a polygon or a marker (the open ones) when reading.
  std::size_t skipped_contours = 0;
};

/// A structure set: the ROIs and the identifiers a writer needs.
struct RtStructureSet {
  std::string label = "POM";  ///< Structure Set Label (3006,0002), <= 16 chars
  std::string patient_name = "PHANTOM";
  std::string patient_id = "POM0001";
  std::string frame_of_reference_uid;  ///< generated when empty on write
  std::string study_instance_uid;      ///< generated when empty on write
  std::vector<RtStructRoi> rois;
};

/// ROI summary as listed by listRtStructRois().
struct RtStructRoiInfo {
  int number = 0;
  std::string name;
  std::string interpreted_type;   ///< RT ROI Interpreted Type (MARKER, ORGAN, ...), may be empty
  std::size_t contours = 0;       ///< CLOSED_PLANAR contours
  std::size_t points = 0;         ///< points of those contours
  std::vector<Vec3> markers;      ///< POINT and single-point contours [m]
  std::size_t open_contours = 0;  ///< OPEN_PLANAR / OPEN_NONPLANAR contours (not a volume)
};

/// True when the file has the DICOM Part 10 preamble ("DICM" at byte 128).
bool looksLikeDicom(const std::string& path);

/// List the ROIs of an RTSTRUCT file.
/// @throw Error(kFileNotFound) missing file; ParseError not DICOM, not an RTSTRUCT, malformed.
std::vector<RtStructRoiInfo> listRtStructRois(const std::string& path);

/// Read every ROI (contours in metres).
/// @throw as listRtStructRois; ParseError a contour whose point count does not match its data.
RtStructureSet readRtStruct(const std::string& path);

/// Read the ROI named `roi_name` (exact, case-sensitive match).
/// @throw NotFound naming the ROI and listing the available ones; otherwise as readRtStruct.
RtStructRoi readRtStructRoi(const std::string& path, const std::string& roi_name);

/// Write a valid RTSTRUCT (SOP class 1.2.840.10008.5.1.4.1.1.481.3, explicit VR little endian)
/// with one StructureSetROISequence, ROIContourSequence and RTROIObservationsSequence item per
/// ROI; contours written as CLOSED_PLANAR, markers as POINT, open contours as OPEN_PLANAR, in mm
/// (0.001 mm resolution).
/// @throw InvalidArgument duplicate ROI numbers, empty names, non-finite points, closed contours
///        of fewer than 3 points, open contours of fewer than 2;
///        Error(kInternal) when DCMTK cannot encode or save the file (names the path).
void writeRtStruct(const std::string& path, const RtStructureSet& set);

/// A new DICOM UID (DCMTK's generator under its site root): e.g. one frame of reference UID that
/// several structure sets share.
std::string newDicomUid();

/// The contour stack of an ROI (slices perpendicular to options.axis, patient z by default).
/// @throw InvalidArgument an ROI without closed contours (names it, and says when it has markers
///        or open contours only); as ContourStack::fromPolygons.
ContourStack contourStackFromRoi(const RtStructRoi& roi,
                                 const ContourStackOptions& options = ContourStackOptions());

/// The marker of a point ROI: its only marker, e.g. a fiducial or a reference point [m].
/// @throw NotFound no ROI of that name (lists the available ones);
///        InvalidArgument the ROI has no marker, or several (names the ROI and the count);
///        otherwise as readRtStruct.
Vec3 readRtStructMarker(const std::string& path, const std::string& roi_name);

}  // namespace core
}  // namespace particle_organ_model
