// organ_tool inspect: load a mesh file, validate and repair it, print the report.
#include <algorithm>
#include <cctype>
#include <cstdint>
#include <iostream>
#include <string>

#include "commands.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/common/json_writer.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"
#include "particle_organ_model/core/mesh/mesh_io.hpp"
#include "particle_organ_model/core/mesh/mesh_validation.hpp"
#include "particle_organ_model/core/shapes/rtstruct.hpp"
#include "tool_args.hpp"

namespace particle_organ_model {
namespace tool {

namespace {

const char* kInspectUsage =
    "usage: organ_tool inspect FILE [--units mm|cm|m] [--roi NAME] [--json]\n"
    "                          [--resolution R] [--surface-out FILE] [--max-triangles N]\n"
    "                          [--max-bytes N]\n"
    "Reads a mesh (STL, OBJ, PLY, OFF and every other format assimp reads), merges duplicate\n"
    "vertices, checks and repairs it, and prints the validation report: closed, manifold,\n"
    "orientation (inside-out meshes are flipped), degenerate and duplicate faces, components,\n"
    "Euler characteristic, genus, area, volume, bounding box (SI units).\n"
    "A DICOM RT Structure Set lists its ROIs (number, name, contours, points); with --roi NAME\n"
    "the ROI's contour stack is checked (planar, non-crossing contours), its closed surface is\n"
    "built (marching tetrahedra of the interpolated stack) and validated like a mesh.\n"
    "  --units U          unit of the file's coordinates (default mm; DICOM is always mm)\n"
    "  --roi NAME         for a DICOM RT Structure Set: the ROI to inspect (exact name)\n"
    "  --resolution R     cell size of the ROI's surface [m] (default: the smaller of the\n"
    "                     slice spacing and 1/64 of the ROI's largest extent)\n"
    "  --surface-out FILE with --roi: write the ROI's repaired surface (.stl .obj .ply .off, in\n"
    "                     mm), e.g. to convert an RTSTRUCT ROI into a mesh file\n"
    "  --json             one JSON object on stdout instead of the text report\n"
    "  --max-triangles N  refuse larger meshes (default 5000000)\n"
    "  --max-bytes N      refuse larger files (default 1073741824)\n"
    "Exit status: 0 usable, 1 unusable or unreadable (the error on stderr), 2 bad usage.\n";

/// A DICOM file: the Part 10 preamble, or the .dcm extension (files without a preamble).
bool isDicomInput(const std::string& path) {
  if (path.size() >= 4) {
    std::string ext = path.substr(path.size() - 4);
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ext == ".dcm") return true;
  }
  return core::looksLikeDicom(path);
}

double parsePositiveLength(const std::string& flag, const std::string& text) {
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used != text.size() || !(v > 0.0) || !(v < 1.0)) throw std::invalid_argument(text);
    return v;
  } catch (const std::exception&) {
    throw core::InvalidArgument(flag + " needs a length in metres in (0, 1), got '" + text + "'");
  }
}

/// 0 for a usable mesh; else 1, each error on stderr as "organ_tool inspect: MESH_DEFECT: ...".
int exitStatus(const core::MeshReport& r) {
  for (const std::string& e : r.errors) {
    std::cerr << "organ_tool inspect: " << core::errorCodeName(core::ErrorCode::kMeshDefect) << ": "
              << e << "\n";
  }
  return r.usable() ? 0 : 1;
}

void writeRoiList(const std::vector<core::RtStructRoiInfo>& rois, core::JsonWriter* w) {
  w->key("rois").beginArray();
  for (const core::RtStructRoiInfo& r : rois) {
    w->beginObject()
        .field("number", r.number)
        .field("name", r.name)
        .field("contours", r.contours)
        .field("points", r.points)
        .field("interpreted_type", r.interpreted_type)
        .field("open_contours", r.open_contours);
    w->key("markers_mm").beginArray();
    for (const core::Vec3& m : r.markers) w->value(core::Vec3(m * 1e3));
    w->endArray();
    w->endObject();
  }
  w->endArray();
}

std::string millimetres(const core::Vec3& p) {
  return "(" + core::formatNumber(p.x() * 1e3) + ", " + core::formatNumber(p.y() * 1e3) + ", " +
         core::formatNumber(p.z() * 1e3) + ") mm";
}

std::string roiListText(const std::string& file, const std::vector<core::RtStructRoiInfo>& rois) {
  std::string t = "RT Structure Set " + file + ": " + std::to_string(rois.size()) +
                  (rois.size() == 1 ? " ROI" : " ROIs") +
                  " (number, name, closed contours, points)\n";
  for (const core::RtStructRoiInfo& r : rois) {
    t += "  " + std::to_string(r.number) + "  '" + r.name + "'  " + std::to_string(r.contours) +
         " contours  " + std::to_string(r.points) + " points";
    if (!r.markers.empty()) {
      t += "  " + std::to_string(r.markers.size()) +
           (r.markers.size() == 1 ? " point marker " : " point markers ");
      for (std::size_t m = 0; m < r.markers.size(); ++m) {
        t += (m ? ", " : "") + millimetres(r.markers[m]);
      }
    }
    if (r.open_contours > 0) {
      t += "  " + std::to_string(r.open_contours) + " open contours (ignored: no volume)";
    }
    if (!r.interpreted_type.empty()) t += "  [" + r.interpreted_type + "]";
    t += "\n";
  }
  return t;
}

/// inspect on an RTSTRUCT: the ROI list, and with a ROI its contour stack and surface report.
int inspectRtStruct(const std::string& file, const std::string& roi_name, double resolution,
                    const std::string& surface_out, bool json) {
  const std::vector<core::RtStructRoiInfo> rois = core::listRtStructRois(file);
  if (roi_name.empty()) {
    if (!surface_out.empty()) {
      std::cerr << "organ_tool inspect: --surface-out needs --roi NAME (which ROI to write)\n";
      return 2;
    }
    if (json) {
      core::JsonWriter w(2);
      w.beginObject().field("file", file).field("format", "rtstruct").field("units", "mm");
      writeRoiList(rois, &w);
      w.endObject();
      std::cout << w.str() << "\n";
    } else {
      std::cout << roiListText(file, rois) << (rois.empty() ? "" : "inspect one with --roi NAME\n");
    }
    if (rois.empty()) {
      std::cerr << "organ_tool inspect: " << core::errorCodeName(core::ErrorCode::kNotFound) << ": "
                << file << " has no ROI\n";
      return 1;
    }
    return 0;
  }
  const core::RtStructRoi roi = core::readRtStructRoi(file, roi_name);
  if (roi.contours.empty() && !roi.markers.empty()) {
    // A point ROI (fiducial, reference point): no volume, usable as a tracked point.
    if (json) {
      core::JsonWriter w(2);
      w.beginObject().field("file", file).field("format", "rtstruct").field("units", "mm");
      writeRoiList(rois, &w);
      w.key("roi")
          .beginObject()
          .field("number", roi.number)
          .field("name", roi.name)
          .field("interpreted_type", roi.interpreted_type)
          .field("tracked_point", roi.markers.size() == 1);
      w.key("markers_mm").beginArray();
      for (const core::Vec3& m : roi.markers) w.value(core::Vec3(m * 1e3));
      w.endArray();
      w.endObject();
      w.endObject();
      std::cout << w.str() << "\n";
    } else {
      std::cout << roiListText(file, rois) << "ROI '" << roi.name << "' (number " << roi.number
                << ", " << roi.interpreted_type << "): " << roi.markers.size()
                << (roi.markers.size() == 1 ? " point marker at " : " point markers, the first at ")
                << millimetres(roi.markers.front()) << ", no volume\n";
      if (roi.markers.size() == 1) {
        std::cout << "a tracked point in a patient config: tracked_points: [{rtstruct: " << file
                  << ", roi: " << roi.name << "}]\n";
      }
    }
    return 0;
  }
  const core::ContourStack stack = core::contourStackFromRoi(roi);
  core::ContourBoundaryOptions boundary_options;
  boundary_options.name = roi_name;
  const core::ContourBoundary boundary(stack, boundary_options);
  if (resolution <= 0.0) {
    const double extent = boundary.bounds().size().maxCoeff();
    resolution = std::max(std::min(stack.sliceSpacing(), extent / 64.0), extent / 400.0);
  }
  core::TriangleMesh mesh = boundary.toMesh(resolution);
  core::MeshValidationOptions validation;
  validation.display_unit = "mm";
  validation.display_metres_per_unit = 1e-3;
  const std::string name = file + " ROI '" + roi_name + "'";
  const core::MeshReport r = core::validateAndRepairMesh(&mesh, name, validation);
  const std::size_t polygons = stack.totalPolygons();
  if (!surface_out.empty() && r.usable()) core::writeMeshFile(surface_out, mesh);
  if (json) {
    core::JsonWriter w(2);
    w.beginObject().field("file", file).field("format", "rtstruct").field("units", "mm");
    writeRoiList(rois, &w);
    w.key("roi")
        .beginObject()
        .field("number", roi.number)
        .field("name", roi.name)
        .field("interpreted_type", roi.interpreted_type)
        .field("contours", polygons)
        .field("skipped_contours", roi.skipped_contours)
        .field("points", stack.totalPoints())
        .field("slices", stack.slices().size())
        .field("slice_spacing_m", stack.sliceSpacing())
        .field("planimetric_volume_m3", stack.planimetricVolume())
        .field("surface_resolution_m", resolution)
        .endObject();
    core::writeMeshReportFields(r, &w);
    w.endObject();
    std::cout << w.str() << "\n";
  } else {
    std::cout << roiListText(file, rois) << "ROI '" << roi.name << "' (number " << roi.number
              << ", " << roi.interpreted_type << "): " << polygons << " contours on "
              << stack.slices().size() << " slices, " << stack.totalPoints()
              << " points, slice spacing " << core::formatNumber(stack.sliceSpacing() * 1e3)
              << " mm, planimetric volume " << core::formatNumber(stack.planimetricVolume() * 1e6)
              << " cm^3";
    if (roi.skipped_contours > 0) {
      std::cout << "; " << roi.skipped_contours << " open contours ignored (no volume)";
    }
    if (!roi.markers.empty()) {
      std::cout << "; " << roi.markers.size() << " point markers (not part of the volume)";
    }
    std::cout << "\nsurface built at " << core::formatNumber(resolution * 1e3) << " mm:\n"
              << r.text();
  }
  return exitStatus(r);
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
  double resolution = 0.0;
  std::string surface_out;
  core::MeshLoadOptions options;
  OptionReader opts(args, "inspect", kInspectUsage);
  while (opts.next()) {
    try {
      if (opts.isHelp()) return opts.help();
      if (opts.is("--json")) {
        json = true;
      } else if (opts.is("--units")) {
        options.read.units = core::parseLengthUnit(opts.value());
      } else if (opts.is("--roi")) {
        roi = opts.value();
      } else if (opts.is("--resolution")) {
        resolution = parsePositiveLength("--resolution", opts.value());
      } else if (opts.is("--surface-out")) {
        surface_out = opts.value();
        core::meshFileFormatFromPath(surface_out);  // InvalidArgument for an unknown extension
      } else if (opts.is("--max-triangles")) {
        options.read.max_triangles = parseCount("--max-triangles", opts.value());
      } else if (opts.is("--max-bytes")) {
        options.read.max_file_bytes = parseCount("--max-bytes", opts.value());
      } else if (opts.isOption()) {
        return opts.unknown();
      } else if (file.empty()) {
        file = opts.arg();
      } else {
        std::cerr << "organ_tool inspect: one FILE only ('" << opts.arg() << "' is extra)\n";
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
  if (isDicomInput(file)) return inspectRtStruct(file, roi, resolution, surface_out, json);
  if (!roi.empty()) {
    std::cerr << "organ_tool inspect: --roi applies to DICOM RT Structure Sets only (" << file
              << " is not DICOM)\n";
    return 2;
  }
  if (resolution > 0.0 || !surface_out.empty()) {
    std::cerr << "organ_tool inspect: --resolution and --surface-out apply to DICOM RT Structure "
                 "Sets only\n";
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
  return exitStatus(r);
}

}  // namespace tool
}  // namespace particle_organ_model
