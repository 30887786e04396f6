#include "particle_organ_model/core/shapes/rtstruct.hpp"

#include <dcmtk/config/osconfig.h>  // must come first
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcuid.h>
#include <dcmtk/dcmrt/drtstrct.h>
#include <dcmtk/oflog/oflog.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {
namespace {

constexpr double kMmToM = 1e-3;

/// DCMTK logs warnings about unusual files to stderr by default; the core reports through
/// exceptions instead, so only fatal messages stay on.
void quietDcmtk() {
  static const bool once = [] {
    OFLog::configure(OFLogger::FATAL_LOG_LEVEL);
    return true;
  }();
  (void)once;
}

std::string cond(const OFCondition& c) { return c.text(); }

void requireFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw Error(ErrorCode::kFileNotFound, "RTSTRUCT file not found: " + path);
  }
  if (std::filesystem::is_directory(path, ec)) {
    throw ParseError("RTSTRUCT path is a directory, not a file: " + path);
  }
}

/// Load and parse the file into a structure set IOD.
std::unique_ptr<DRTStructureSetIOD> load(const std::string& path) {
  quietDcmtk();
  requireFile(path);
  const bool preamble = looksLikeDicom(path);
  DcmFileFormat ff;
  const OFCondition c = ff.loadFile(path.c_str());
  if (c.bad()) {
    throw ParseError(path + " is not a readable DICOM file" +
                     (preamble ? "" : " (no DICM preamble)") + ": " + cond(c));
  }
  OFString modality, sop_class;
  ff.getDataset()->findAndGetOFString(DCM_Modality, modality);
  ff.getDataset()->findAndGetOFString(DCM_SOPClassUID, sop_class);
  if (!preamble && modality.empty() && sop_class.empty()) {
    throw ParseError(path + " is not a DICOM file (no DICM preamble, no DICOM attributes)");
  }
  if (modality != "RTSTRUCT" && sop_class != UID_RTStructureSetStorage) {
    throw ParseError(path + " is a DICOM file but not an RT Structure Set (Modality '" +
                     std::string(modality.c_str()) + "')");
  }
  auto rt = std::make_unique<DRTStructureSetIOD>();
  const OFCondition r = rt->read(*ff.getDataset());
  if (r.bad()) throw ParseError(path + ": malformed RT Structure Set: " + cond(r));
  return rt;
}

struct RoiHeader {
  int number;
  std::string name;
};

std::vector<RoiHeader> roiHeaders(DRTStructureSetIOD& rt, const std::string& path) {
  std::vector<RoiHeader> out;
  DRTStructureSetROISequence& seq = rt.getStructureSetROISequence();
  for (std::size_t i = 0; i < seq.getNumberOfItems(); ++i) {
    DRTStructureSetROISequence::Item& item = seq.getItem(i);
    Sint32 number = 0;
    if (item.getROINumber(number).bad()) {
      throw ParseError(path + ": StructureSetROISequence item " + std::to_string(i) +
                       " has no ROI Number");
    }
    OFString name;
    item.getROIName(name);
    out.push_back({static_cast<int>(number), std::string(name.c_str())});
  }
  return out;
}

/// Contours by referenced ROI number.
struct RoiContours {
  std::vector<std::vector<Vec3>> contours;
  std::vector<Vec3> markers;
  std::vector<std::vector<Vec3>> open;
  std::array<int, 3> color{{255, 0, 0}};
  bool has_color = false;
};

std::map<int, RoiContours> roiContours(DRTStructureSetIOD& rt, const std::string& path) {
  std::map<int, RoiContours> out;
  DRTROIContourSequence& seq = rt.getROIContourSequence();
  for (std::size_t i = 0; i < seq.getNumberOfItems(); ++i) {
    DRTROIContourSequence::Item& item = seq.getItem(i);
    Sint32 ref = 0;
    if (item.getReferencedROINumber(ref).bad()) {
      throw ParseError(path + ": ROIContourSequence item " + std::to_string(i) +
                       " has no Referenced ROI Number");
    }
    RoiContours& rc = out[static_cast<int>(ref)];
    Sint32 rgb[3];
    if (item.getROIDisplayColor(rgb[0], 0).good() && item.getROIDisplayColor(rgb[1], 1).good() &&
        item.getROIDisplayColor(rgb[2], 2).good()) {
      rc.color = {static_cast<int>(rgb[0]), static_cast<int>(rgb[1]), static_cast<int>(rgb[2])};
      rc.has_color = true;
    }
    DRTContourSequence& cs = item.getContourSequence();
    for (std::size_t j = 0; j < cs.getNumberOfItems(); ++j) {
      DRTContourSequence::Item& c = cs.getItem(j);
      OFString type;
      c.getContourGeometricType(type);
      OFVector<Float64> data;
      if (c.getContourData(data).bad() || data.empty()) {
        throw ParseError(path + ": ROI " + std::to_string(ref) + " contour " + std::to_string(j) +
                         " has no Contour Data");
      }
      if (data.size() % 3 != 0) {
        throw ParseError(path + ": ROI " + std::to_string(ref) + " contour " + std::to_string(j) +
                         ": Contour Data has " + std::to_string(data.size()) +
                         " values, not a multiple of 3");
      }
      Sint32 declared = 0;
      if (c.getNumberOfContourPoints(declared).good() &&
          static_cast<std::size_t>(declared) * 3 != data.size()) {
        throw ParseError(path + ": ROI " + std::to_string(ref) + " contour " + std::to_string(j) +
                         ": Number of Contour Points " + std::to_string(declared) + " but " +
                         std::to_string(data.size() / 3) + " points in Contour Data");
      }
      std::vector<Vec3> poly;
      poly.reserve(data.size() / 3);
      for (std::size_t k = 0; k + 2 < data.size(); k += 3) {
        const Vec3 p(data[k], data[k + 1], data[k + 2]);
        if (!p.allFinite()) {
          throw ParseError(path + ": ROI " + std::to_string(ref) + " contour " + std::to_string(j) +
                           " point " + std::to_string(k / 3) + " is not finite");
        }
        poly.push_back(kMmToM * p);
      }
      if (type == "POINT" || poly.size() == 1) {
        rc.markers.insert(rc.markers.end(), poly.begin(), poly.end());
      } else if (type == "CLOSED_PLANAR") {
        rc.contours.push_back(std::move(poly));
      } else {
        rc.open.push_back(std::move(poly));
      }
    }
  }
  return out;
}

/// RT ROI Interpreted Type by referenced ROI number.
std::map<int, std::string> interpretedTypes(DRTStructureSetIOD& rt) {
  std::map<int, std::string> types;
  DRTRTROIObservationsSequence& obs = rt.getRTROIObservationsSequence();
  OFString s;
  for (std::size_t i = 0; i < obs.getNumberOfItems(); ++i) {
    Sint32 ref = 0;
    if (obs.getItem(i).getReferencedROINumber(ref).good() &&
        obs.getItem(i).getRTROIInterpretedType(s).good()) {
      types[static_cast<int>(ref)] = s.c_str();
    }
  }
  return types;
}

std::string newUid() {
  char buf[100];
  dcmGenerateUniqueIdentifier(buf, SITE_INSTANCE_UID_ROOT);
  return buf;
}

/// A DS value: at most 16 characters (PS3.5 6.2); 0.001 mm steps.
std::string decimal(double mm) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", mm);
  std::string s(buf);
  if (s.find('.') != std::string::npos) {
    while (!s.empty() && s.back() == '0') s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  if (s.size() > 16) {
    throw InvalidArgument("RTSTRUCT: coordinate " + s + " mm does not fit a DICOM decimal string");
  }
  return s;
}

void check(const OFCondition& c, const std::string& what, const std::string& path) {
  if (c.bad()) {
    throw Error(ErrorCode::kInternal, "RTSTRUCT " + path + ": cannot set " + what + ": " + cond(c));
  }
}

}  // namespace

bool looksLikeDicom(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  char buf[132];
  in.read(buf, sizeof(buf));
  return in.gcount() == 132 && std::string(buf + 128, 4) == "DICM";
}

std::vector<RtStructRoiInfo> listRtStructRois(const std::string& path) {
  const auto rt = load(path);
  const auto headers = roiHeaders(*rt, path);
  const auto contours = roiContours(*rt, path);
  const auto types = interpretedTypes(*rt);
  std::vector<RtStructRoiInfo> out;
  for (const auto& h : headers) {
    RtStructRoiInfo info;
    info.number = h.number;
    info.name = h.name;
    const auto it = contours.find(h.number);
    if (it != contours.end()) {
      info.contours = it->second.contours.size();
      for (const auto& c : it->second.contours) info.points += c.size();
      info.markers = it->second.markers;
      info.open_contours = it->second.open.size();
    }
    info.interpreted_type = types.count(h.number) ? types.at(h.number) : "";
    out.push_back(info);
  }
  return out;
}

RtStructureSet readRtStruct(const std::string& path) {
  const auto rt = load(path);
  RtStructureSet set;
  OFString s;
  if (rt->getStructureSetLabel(s).good()) set.label = s.c_str();
  if (rt->getPatientName(s).good()) set.patient_name = s.c_str();
  if (rt->getPatientID(s).good()) set.patient_id = s.c_str();
  if (rt->getStudyInstanceUID(s).good()) set.study_instance_uid = s.c_str();
  set.frame_of_reference_uid.clear();
  DRTStructureSetROISequence& ssr = rt->getStructureSetROISequence();
  if (ssr.getNumberOfItems() > 0 && ssr.getItem(0).getReferencedFrameOfReferenceUID(s).good()) {
    set.frame_of_reference_uid = s.c_str();
  }
  const auto headers = roiHeaders(*rt, path);
  auto contours = roiContours(*rt, path);
  auto types = interpretedTypes(*rt);
  for (const auto& h : headers) {
    RtStructRoi roi;
    roi.number = h.number;
    roi.name = h.name;
    roi.interpreted_type = types.count(h.number) ? types[h.number] : "";
    auto it = contours.find(h.number);
    if (it != contours.end()) {
      roi.contours = std::move(it->second.contours);
      roi.markers = std::move(it->second.markers);
      roi.open_contours = std::move(it->second.open);
      roi.skipped_contours = roi.open_contours.size();
      if (it->second.has_color) roi.color = it->second.color;
    }
    set.rois.push_back(std::move(roi));
  }
  return set;
}

RtStructRoi readRtStructRoi(const std::string& path, const std::string& roi_name) {
  RtStructureSet set = readRtStruct(path);
  std::string available;
  for (auto& roi : set.rois) {
    if (roi.name == roi_name) return std::move(roi);
    available += (available.empty() ? "'" : ", '") + roi.name + "'";
  }
  throw NotFound("RTSTRUCT " + path + ": no ROI named '" + roi_name +
                 "' (available: " + (available.empty() ? std::string("none") : available) + ")");
}

void writeRtStruct(const std::string& path, const RtStructureSet& set) {
  quietDcmtk();
  std::set<int> numbers;
  for (const auto& roi : set.rois) {
    if (!numbers.insert(roi.number).second) {
      throw InvalidArgument("RTSTRUCT: ROI number " + std::to_string(roi.number) +
                            " is used twice");
    }
    if (roi.name.empty()) {
      throw InvalidArgument("RTSTRUCT: ROI " + std::to_string(roi.number) + " has an empty name");
    }
    for (std::size_t c = 0; c < roi.contours.size(); ++c) {
      if (roi.contours[c].size() < 3) {
        throw InvalidArgument("RTSTRUCT: ROI '" + roi.name + "' contour " + std::to_string(c) +
                              " has fewer than 3 points");
      }
      for (const Vec3& p : roi.contours[c]) {
        if (!p.allFinite()) {
          throw InvalidArgument("RTSTRUCT: ROI '" + roi.name + "' contour " + std::to_string(c) +
                                " has a non-finite point");
        }
      }
    }
    for (std::size_t c = 0; c < roi.open_contours.size(); ++c) {
      if (roi.open_contours[c].size() < 2) {
        throw InvalidArgument("RTSTRUCT: ROI '" + roi.name + "' open contour " + std::to_string(c) +
                              " has fewer than 2 points");
      }
      for (const Vec3& p : roi.open_contours[c]) {
        if (!p.allFinite()) {
          throw InvalidArgument("RTSTRUCT: ROI '" + roi.name + "' open contour " +
                                std::to_string(c) + " has a non-finite point");
        }
      }
    }
    for (std::size_t m = 0; m < roi.markers.size(); ++m) {
      if (!roi.markers[m].allFinite()) {
        throw InvalidArgument("RTSTRUCT: ROI '" + roi.name + "' marker " + std::to_string(m) +
                              " is not finite");
      }
    }
    for (int k : roi.color) {
      if (k < 0 || k > 255) {
        throw InvalidArgument("RTSTRUCT: ROI '" + roi.name + "' colour component out of 0..255");
      }
    }
  }
  if (set.label.empty() || set.label.size() > 16) {
    throw InvalidArgument("RTSTRUCT: the structure set label must have 1 to 16 characters");
  }

  auto rt = std::make_unique<DRTStructureSetIOD>();
  const std::string frame =
      set.frame_of_reference_uid.empty() ? newUid() : set.frame_of_reference_uid;
  char date[16], time_of_day[16];
  const std::time_t now = std::time(nullptr);
  std::tm tm_utc{};
  gmtime_r(&now, &tm_utc);
  std::strftime(date, sizeof(date), "%Y%m%d", &tm_utc);
  std::strftime(time_of_day, sizeof(time_of_day), "%H%M%S", &tm_utc);

  check(rt->setSOPClassUID(UID_RTStructureSetStorage), "SOPClassUID", path);
  check(rt->setSOPInstanceUID(newUid().c_str()), "SOPInstanceUID", path);
  const std::string study = set.study_instance_uid.empty() ? newUid() : set.study_instance_uid;
  check(rt->setStudyInstanceUID(study.c_str()), "StudyInstanceUID", path);
  check(rt->setSeriesInstanceUID(newUid().c_str()), "SeriesInstanceUID", path);
  check(rt->setModality("RTSTRUCT"), "Modality", path);
  check(rt->setSeriesNumber("1"), "SeriesNumber", path);
  check(rt->setInstanceNumber("1"), "InstanceNumber", path);
  check(rt->setPatientName(set.patient_name.c_str()), "PatientName", path);
  check(rt->setPatientID(set.patient_id.c_str()), "PatientID", path);
  check(rt->setManufacturer("particle_organ_model"), "Manufacturer", path);
  check(rt->setStructureSetLabel(set.label.c_str()), "StructureSetLabel", path);
  check(rt->setStructureSetDate(date), "StructureSetDate", path);
  check(rt->setStructureSetTime(time_of_day), "StructureSetTime", path);
  check(rt->setFrameOfReferenceUID(frame.c_str()), "FrameOfReferenceUID", path);
  {
    DRTReferencedFrameOfReferenceSequence::Item* item = nullptr;
    check(rt->getReferencedFrameOfReferenceSequence().addItem(item),
          "ReferencedFrameOfReferenceSequence", path);
    check(item->setFrameOfReferenceUID(frame.c_str()), "FrameOfReferenceUID", path);
  }
  for (const RtStructRoi& roi : set.rois) {
    const std::string number = std::to_string(roi.number);
    DRTStructureSetROISequence::Item* ssr = nullptr;
    check(rt->getStructureSetROISequence().addItem(ssr), "StructureSetROISequence", path);
    check(ssr->setROINumber(number.c_str()), "ROINumber", path);
    check(ssr->setReferencedFrameOfReferenceUID(frame.c_str()), "ReferencedFrameOfReferenceUID",
          path);
    check(ssr->setROIName(roi.name.c_str()), "ROIName '" + roi.name + "'", path);
    check(ssr->setROIGenerationAlgorithm("AUTOMATIC"), "ROIGenerationAlgorithm", path);

    DRTROIContourSequence::Item* rc = nullptr;
    check(rt->getROIContourSequence().addItem(rc), "ROIContourSequence", path);
    check(rc->setReferencedROINumber(number.c_str()), "ReferencedROINumber", path);
    const std::string color = std::to_string(roi.color[0]) + "\\" + std::to_string(roi.color[1]) +
                              "\\" + std::to_string(roi.color[2]);
    check(rc->setROIDisplayColor(color.c_str()), "ROIDisplayColor", path);
    std::size_t contour_number = 0;
    auto addContour = [&](const std::vector<Vec3>& points, const char* type) {
      DRTContourSequence::Item* ci = nullptr;
      check(rc->getContourSequence().addItem(ci), "ContourSequence", path);
      check(ci->setContourNumber(std::to_string(++contour_number).c_str()), "ContourNumber", path);
      check(ci->setContourGeometricType(type), "ContourGeometricType", path);
      check(ci->setNumberOfContourPoints(std::to_string(points.size()).c_str()),
            "NumberOfContourPoints", path);
      std::string data;
      for (const Vec3& p : points) {
        for (int a = 0; a < 3; ++a) {
          if (!data.empty()) data += '\\';
          data += decimal(p[a] / kMmToM);
        }
      }
      check(ci->setContourData(data.c_str()), "ContourData", path);
    };
    for (const auto& c : roi.contours) addContour(c, "CLOSED_PLANAR");
    for (const auto& c : roi.open_contours) addContour(c, "OPEN_PLANAR");
    for (const Vec3& m : roi.markers) addContour({m}, "POINT");

    DRTRTROIObservationsSequence::Item* ob = nullptr;
    check(rt->getRTROIObservationsSequence().addItem(ob), "RTROIObservationsSequence", path);
    check(ob->setObservationNumber(number.c_str()), "ObservationNumber", path);
    check(ob->setReferencedROINumber(number.c_str()), "ReferencedROINumber", path);
    check(ob->setRTROIInterpretedType(roi.interpreted_type.c_str()), "RTROIInterpretedType", path);
    check(ob->setROIInterpreter(""), "ROIInterpreter", path);
  }

  DcmFileFormat ff;
  const OFCondition w = rt->write(*ff.getDataset());
  if (w.bad())
    throw Error(ErrorCode::kInternal, "RTSTRUCT " + path + ": cannot encode: " + cond(w));
  const OFCondition s = ff.saveFile(path.c_str(), EXS_LittleEndianExplicit);
  if (s.bad()) throw Error(ErrorCode::kInternal, "RTSTRUCT: cannot write " + path + ": " + cond(s));
}

ContourStack contourStackFromRoi(const RtStructRoi& roi, const ContourStackOptions& options) {
  if (roi.contours.empty()) {
    std::string what;
    if (!roi.markers.empty()) {
      what += std::to_string(roi.markers.size()) + " point marker(s): use it as a tracked point";
    }
    if (!roi.open_contours.empty()) {
      what += (what.empty() ? "" : "; ") + std::to_string(roi.open_contours.size()) +
              " open contour(s), which do not enclose a volume";
    }
    throw InvalidArgument("RTSTRUCT ROI '" + roi.name + "' has no closed planar contours" +
                          (what.empty() ? std::string() : " (" + what + ")"));
  }
  try {
    return ContourStack::fromPolygons(roi.contours, options);
  } catch (const MeshDefect& e) {
    throw MeshDefect("RTSTRUCT ROI '" + roi.name + "': " + e.what());
  } catch (const InvalidArgument& e) {
    throw InvalidArgument("RTSTRUCT ROI '" + roi.name + "': " + e.what());
  }
}

Vec3 readRtStructMarker(const std::string& path, const std::string& roi_name) {
  const RtStructRoi roi = readRtStructRoi(path, roi_name);
  if (roi.markers.size() != 1) {
    throw InvalidArgument("RTSTRUCT " + path + ": ROI '" + roi_name + "' has " +
                          std::to_string(roi.markers.size()) +
                          " point markers (POINT or single-point contours), not one");
  }
  return roi.markers.front();
}

std::string newDicomUid() { return newUid(); }

}  // namespace core
}  // namespace particle_organ_model
