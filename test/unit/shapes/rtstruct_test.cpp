// RTSTRUCT files built here with DCMTK (no downloaded data): a two-ROI set round-trips (names,
// numbers, colours, contours in metres to 1 um), the contour stack of a written sphere has the
// expected volume, a missing ROI is NotFound listing the available ones, a file that is not DICOM
// is a ParseError, a DICOM file that is not an RTSTRUCT is a ParseError, a missing file is
// FILE_NOT_FOUND, bad ROI data is refused on writing.
#include "particle_organ_model/core/shapes/rtstruct.hpp"

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcuid.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/shapes/implicit_shapes.hpp"

namespace pom = particle_organ_model;
using namespace pom::core;

namespace {

using pom_test::TempDir;

std::vector<Vec3> circle(const Vec3& c, double r, int n) {
  return pom_test::circlePolygon(c, r, n);
}

RtStructureSet twoRois() {
  RtStructureSet set;
  set.label = "TEST";
  RtStructRoi liver;
  liver.number = 3;
  liver.name = "Liver";
  liver.color = {{200, 120, 40}};
  const double R = 0.05, s = 0.0025;
  for (int k = 0; k < 40; ++k) {
    const double z = 0.1 - R + (k + 0.5) * s;  // a sphere centred at (0.02, -0.01, 0.1)
    liver.contours.push_back(
        circle(Vec3(0.02, -0.01, z), std::sqrt(R * R - (z - 0.1) * (z - 0.1)), 72));
  }
  RtStructRoi gtv;
  gtv.number = 7;
  gtv.name = "GTV 1";
  gtv.interpreted_type = "GTV";
  gtv.contours = {circle(Vec3(0.03, 0, 0.095), 0.01, 24), circle(Vec3(0.03, 0, 0.1), 0.012, 24),
                  circle(Vec3(0.03, 0, 0.105), 0.01, 24)};
  set.rois = {liver, gtv};
  return set;
}

}  // namespace

TEST(RtStruct, TwoRoisRoundTrip) {
  TempDir dir;
  const std::string path = dir.file("two.dcm");
  const RtStructureSet in = twoRois();
  writeRtStruct(path, in);
  EXPECT_TRUE(looksLikeDicom(path));

  const auto list = listRtStructRois(path);
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0].number, 3);
  EXPECT_EQ(list[0].name, "Liver");
  EXPECT_EQ(list[0].contours, 40u);
  EXPECT_EQ(list[0].points, 40u * 72u);
  EXPECT_EQ(list[1].number, 7);
  EXPECT_EQ(list[1].name, "GTV 1");
  EXPECT_EQ(list[1].contours, 3u);

  const RtStructureSet out = readRtStruct(path);
  EXPECT_EQ(out.label, "TEST");
  EXPECT_FALSE(out.frame_of_reference_uid.empty());
  ASSERT_EQ(out.rois.size(), 2u);
  for (std::size_t r = 0; r < 2; ++r) {
    const RtStructRoi &a = in.rois[r], &b = out.rois[r];
    EXPECT_EQ(a.number, b.number);
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.color, b.color);
    EXPECT_EQ(a.interpreted_type, b.interpreted_type);
    EXPECT_EQ(b.skipped_contours, 0u);
    ASSERT_EQ(a.contours.size(), b.contours.size());
    for (std::size_t c = 0; c < a.contours.size(); ++c) {
      ASSERT_EQ(a.contours[c].size(), b.contours[c].size());
      for (std::size_t i = 0; i < a.contours[c].size(); ++i) {
        // Written in mm with 0.001 mm resolution: 0.5 um after rounding.
        EXPECT_LE((a.contours[c][i] - b.contours[c][i]).cwiseAbs().maxCoeff(), 0.5e-6 + 1e-12);
      }
    }
  }
  const RtStructRoi gtv = readRtStructRoi(path, "GTV 1");
  EXPECT_EQ(gtv.number, 7);
  EXPECT_NEAR(gtv.contours[1][0].x(), 0.042, 1e-9);  // 42 mm, in metres
  EXPECT_NEAR(gtv.contours[1][0].z(), 0.1, 1e-9);

  // The liver stack: a sphere of radius 5 cm in 2.5 mm slices, 72-gons.
  const ContourStack stack = contourStackFromRoi(readRtStructRoi(path, "Liver"));
  EXPECT_EQ(stack.slices().size(), 40u);
  EXPECT_NEAR(stack.sliceSpacing(), 0.0025, 1e-6);
  const double sphere = 4.0 / 3.0 * kPi * 1.25e-4;
  EXPECT_NEAR(stack.planimetricVolume(), sphere, 0.01 * sphere);
  const ContourBoundary b(stack);
  EXPECT_TRUE(b.inside(Vec3(0.02, -0.01, 0.1)));
  EXPECT_TRUE(b.inside(Vec3(0.02 + 0.048, -0.01, 0.1)));
  EXPECT_FALSE(b.inside(Vec3(0.02 + 0.051, -0.01, 0.1)));
}

TEST(RtStruct, MissingRoiIsNotFoundAndListsTheOthers) {
  TempDir dir;
  const std::string path = dir.file("two.dcm");
  writeRtStruct(path, twoRois());
  try {
    readRtStructRoi(path, "Spleen");
    FAIL() << "no exception";
  } catch (const NotFound& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("'Spleen'"), std::string::npos) << m;
    EXPECT_NE(m.find("'Liver'"), std::string::npos) << m;
    EXPECT_NE(m.find("'GTV 1'"), std::string::npos) << m;
  }
  EXPECT_THROW(readRtStructRoi(path, "liver"), NotFound);  // names are case-sensitive
}

TEST(RtStruct, NotDicomIsAParseError) {
  TempDir dir;
  const std::string text = dir.file("notes.txt");
  std::ofstream(text) << "solid liver\n  facet normal 0 0 1\nendsolid\n";
  EXPECT_FALSE(looksLikeDicom(text));
  EXPECT_THROW(listRtStructRois(text), ParseError);
  EXPECT_THROW(readRtStruct(text), ParseError);
  const std::string empty = dir.file("empty.dcm");
  std::ofstream(empty).close();
  EXPECT_THROW(readRtStruct(empty), ParseError);
  // A truncated RTSTRUCT.
  const std::string full = dir.file("full.dcm");
  writeRtStruct(full, twoRois());
  const std::string cut = dir.file("cut.dcm");
  {
    std::ifstream in(full, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  EXPECT_THROW(readRtStruct(cut), Error);
  // A DICOM file of another kind (a CT image header).
  const std::string ct = dir.file("ct.dcm");
  {
    DcmFileFormat ff;
    ff.getDataset()->putAndInsertString(DCM_SOPClassUID, UID_CTImageStorage);
    ff.getDataset()->putAndInsertString(DCM_SOPInstanceUID, "1.2.3.4.5");
    ff.getDataset()->putAndInsertString(DCM_Modality, "CT");
    ASSERT_TRUE(ff.saveFile(ct.c_str(), EXS_LittleEndianExplicit).good());
  }
  EXPECT_TRUE(looksLikeDicom(ct));
  try {
    readRtStruct(ct);
    FAIL() << "no exception";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("not an RT Structure Set"), std::string::npos) << e.what();
  }
  try {
    readRtStruct(dir.file("missing.dcm"));
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kFileNotFound);
  }
}

TEST(RtStruct, BadRoisAreRefusedOnWriting) {
  TempDir dir;
  RtStructureSet set = twoRois();
  set.rois[1].number = 3;
  EXPECT_THROW(writeRtStruct(dir.file("a.dcm"), set), InvalidArgument);
  set = twoRois();
  set.rois[0].name.clear();
  EXPECT_THROW(writeRtStruct(dir.file("b.dcm"), set), InvalidArgument);
  set = twoRois();
  set.rois[0].contours[0][1].x() = std::nan("");
  EXPECT_THROW(writeRtStruct(dir.file("c.dcm"), set), InvalidArgument);
  set = twoRois();
  set.rois[0].contours[0].resize(2);
  EXPECT_THROW(writeRtStruct(dir.file("d.dcm"), set), InvalidArgument);
  EXPECT_THROW(writeRtStruct(dir.file("no_such_dir/e.dcm"), twoRois()), Error);
  RtStructRoi empty;
  empty.name = "Empty";
  EXPECT_THROW(contourStackFromRoi(empty), InvalidArgument);
}

TEST(RtStruct, PhantomTorusThroughSlicesAndBack) {
  // The phantom path: an analytic organ -> planar sections -> RTSTRUCT -> contour stack.
  const ImplicitTorus torus(0.05, 0.02, Isometry3(Eigen::Translation3d(0, 0, 0.1)));
  std::vector<double> w;
  for (int k = 0; k < 16; ++k) w.push_back(0.1 - 0.02 + (k + 0.5) * 0.0025);
  RtStructureSet set;
  RtStructRoi roi;
  roi.number = 1;
  roi.name = "Torus";
  roi.contours = sliceBoundary(torus, w, 0.0005);
  set.rois = {roi};
  TempDir dir;
  const std::string path = dir.file("torus.dcm");
  writeRtStruct(path, set);
  const ContourStack stack = contourStackFromRoi(readRtStructRoi(path, "Torus"));
  EXPECT_EQ(stack.slices().size(), 16u);
  const double exact = torus.volume();
  // Midpoint rule over 2.5 mm slabs of a tube of radius 2 cm: within 1 %.
  EXPECT_NEAR(stack.planimetricVolume(), exact, 0.01 * exact);
  const ContourBoundary b(stack);
  EXPECT_FALSE(b.inside(Vec3(0, 0, 0.1)));  // the hole
  EXPECT_TRUE(b.inside(Vec3(0.05, 0, 0.1)));
  EXPECT_NEAR(b.volume(), exact, 0.03 * exact);
}

namespace {

// A minimal RTSTRUCT written attribute by attribute (not by writeRtStruct), as another planning
// system might: one ROI with a closed contour, an open one and a point.
void writeHandMade(const std::string& path, const char* declared_points) {
  DcmFileFormat ff;
  DcmDataset* ds = ff.getDataset();
  ds->putAndInsertString(DCM_SOPClassUID, UID_RTStructureSetStorage);
  ds->putAndInsertString(DCM_SOPInstanceUID, "1.2.826.0.1.3680043.2.1125.1");
  ds->putAndInsertString(DCM_Modality, "RTSTRUCT");
  ds->putAndInsertString(DCM_StructureSetLabel, "HAND");
  DcmItem* roi = nullptr;
  ds->findOrCreateSequenceItem(DCM_StructureSetROISequence, roi, -2);
  roi->putAndInsertString(DCM_ROINumber, "5");
  roi->putAndInsertString(DCM_ROIName, "Bladder");
  roi->putAndInsertString(DCM_ReferencedFrameOfReferenceUID, "1.2.826.0.1.3680043.2.1125.2");
  roi->putAndInsertString(DCM_ROIGenerationAlgorithm, "MANUAL");
  DcmItem* rc = nullptr;
  ds->findOrCreateSequenceItem(DCM_ROIContourSequence, rc, -2);
  rc->putAndInsertString(DCM_ReferencedROINumber, "5");
  rc->putAndInsertString(DCM_ROIDisplayColor, "0\\128\\255");
  DcmItem* c = nullptr;
  rc->findOrCreateSequenceItem(DCM_ContourSequence, c, -2);
  c->putAndInsertString(DCM_ContourGeometricType, "CLOSED_PLANAR");
  c->putAndInsertString(DCM_NumberOfContourPoints, declared_points);
  c->putAndInsertString(DCM_ContourData,
                        "-10\\-10\\25.5\\10\\-10\\25.5\\10\\10\\25.5\\-10\\10\\25.5");
  rc->findOrCreateSequenceItem(DCM_ContourSequence, c, -2);
  c->putAndInsertString(DCM_ContourGeometricType, "OPEN_PLANAR");
  c->putAndInsertString(DCM_NumberOfContourPoints, "2");
  c->putAndInsertString(DCM_ContourData, "0\\0\\28\\5\\5\\28");
  rc->findOrCreateSequenceItem(DCM_ContourSequence, c, -2);
  c->putAndInsertString(DCM_ContourGeometricType, "POINT");
  c->putAndInsertString(DCM_NumberOfContourPoints, "1");
  c->putAndInsertString(DCM_ContourData, "1\\2\\3");
  ASSERT_TRUE(ff.saveFile(path.c_str(), EXS_LittleEndianExplicit).good());
}

// One ROI with a closed contour of a single point (a marker, as some systems store seeds) and
// one of two points (too few for a polygon).
void writeFewPoints(const std::string& path) {
  DcmFileFormat ff;
  DcmDataset* ds = ff.getDataset();
  ds->putAndInsertString(DCM_SOPClassUID, UID_RTStructureSetStorage);
  ds->putAndInsertString(DCM_SOPInstanceUID, "1.2.826.0.1.3680043.2.1125.3");
  ds->putAndInsertString(DCM_Modality, "RTSTRUCT");
  DcmItem* roi = nullptr;
  ds->findOrCreateSequenceItem(DCM_StructureSetROISequence, roi, -2);
  roi->putAndInsertString(DCM_ROINumber, "6");
  roi->putAndInsertString(DCM_ROIName, "Seeds");
  DcmItem* rc = nullptr;
  ds->findOrCreateSequenceItem(DCM_ROIContourSequence, rc, -2);
  rc->putAndInsertString(DCM_ReferencedROINumber, "6");
  DcmItem* c = nullptr;
  rc->findOrCreateSequenceItem(DCM_ContourSequence, c, -2);
  c->putAndInsertString(DCM_ContourGeometricType, "CLOSED_PLANAR");
  c->putAndInsertString(DCM_NumberOfContourPoints, "1");
  c->putAndInsertString(DCM_ContourData, "4\\5\\6");
  rc->findOrCreateSequenceItem(DCM_ContourSequence, c, -2);
  c->putAndInsertString(DCM_ContourGeometricType, "CLOSED_PLANAR");
  c->putAndInsertString(DCM_NumberOfContourPoints, "2");
  c->putAndInsertString(DCM_ContourData, "0\\0\\6\\5\\5\\6");
  ASSERT_TRUE(ff.saveFile(path.c_str(), EXS_LittleEndianExplicit).good());
}

}  // namespace

TEST(RtStruct, ReadsAMinimalFileFromElsewhere) {
  TempDir dir;
  const std::string path = dir.file("hand.dcm");
  writeHandMade(path, "4");
  const auto list = listRtStructRois(path);
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list[0].number, 5);
  EXPECT_EQ(list[0].name, "Bladder");
  EXPECT_EQ(list[0].contours, 1u);
  const RtStructRoi roi = readRtStructRoi(path, "Bladder");
  EXPECT_EQ(roi.skipped_contours, 1u);  // the open contour
  ASSERT_EQ(roi.open_contours.size(), 1u);
  EXPECT_EQ(roi.open_contours[0].size(), 2u);
  ASSERT_EQ(roi.markers.size(), 1u);  // the point
  EXPECT_NEAR((roi.markers[0] - Vec3(0.001, 0.002, 0.003)).norm(), 0.0, 1e-12);
  EXPECT_EQ(list[0].markers.size(), 1u);
  EXPECT_EQ(list[0].open_contours, 1u);
  EXPECT_EQ(roi.color, (std::array<int, 3>{{0, 128, 255}}));
  ASSERT_EQ(roi.contours.size(), 1u);
  ASSERT_EQ(roi.contours[0].size(), 4u);
  EXPECT_NEAR(roi.contours[0][2].x(), 0.010, 1e-12);  // mm -> m
  EXPECT_NEAR(roi.contours[0][2].z(), 0.0255, 1e-12);
  // A point count that contradicts the data is a ParseError naming the ROI and contour.
  const std::string bad = dir.file("bad.dcm");
  writeHandMade(bad, "5");
  try {
    readRtStruct(bad);
    FAIL() << "no exception";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("ROI 5 contour 0"), std::string::npos) << e.what();
  }
}

TEST(RtStruct, PointRoisAreMarkers) {
  TempDir dir;
  const std::string path = dir.file("markers.dcm");
  RtStructureSet set = twoRois();
  RtStructRoi fiducial;
  fiducial.number = 9;
  fiducial.name = "Fiducial 1";
  fiducial.interpreted_type = "MARKER";
  fiducial.markers = {Vec3(0.0123, -0.0456, 0.0987)};
  set.rois[1].open_contours = {{Vec3(0, 0, 0.1), Vec3(0.01, 0.01, 0.1)}};
  set.rois.push_back(fiducial);
  writeRtStruct(path, set);
  const auto list = listRtStructRois(path);
  ASSERT_EQ(list.size(), 3u);
  EXPECT_EQ(list[2].name, "Fiducial 1");
  EXPECT_EQ(list[2].interpreted_type, "MARKER");
  EXPECT_EQ(list[2].contours, 0u);
  ASSERT_EQ(list[2].markers.size(), 1u);
  EXPECT_EQ(list[1].open_contours, 1u);
  EXPECT_EQ(list[1].contours, 3u);
  // At its coordinates (written to 0.001 mm).
  EXPECT_NEAR((readRtStructMarker(path, "Fiducial 1") - fiducial.markers[0]).norm(), 0.0, 1e-9);
  try {
    readRtStructMarker(path, "Liver");
    FAIL() << "no exception";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("ROI 'Liver' has 0 point markers"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(readRtStructMarker(path, "fiducial 1"), NotFound);
  try {
    contourStackFromRoi(readRtStructRoi(path, "Fiducial 1"));
    FAIL() << "no exception";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("1 point marker(s): use it as a tracked point"),
              std::string::npos)
        << e.what();
  }
  // The open contour takes no part in the GTV's volume.
  EXPECT_EQ(contourStackFromRoi(readRtStructRoi(path, "GTV 1")).totalPolygons(), 3u);
  // Single-point and two-point closed contours from elsewhere.
  writeFewPoints(dir.file("few.dcm"));
  const RtStructRoi seeds = readRtStructRoi(dir.file("few.dcm"), "Seeds");
  ASSERT_EQ(seeds.markers.size(), 1u);
  EXPECT_NEAR((seeds.markers[0] - Vec3(0.004, 0.005, 0.006)).norm(), 0.0, 1e-12);
  ASSERT_EQ(seeds.contours.size(), 1u);
  try {
    contourStackFromRoi(seeds);
    FAIL() << "no exception";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("has 2 distinct points (at least 3 needed)"),
              std::string::npos)
        << e.what();
  }
  // A marker that is not finite is refused on writing.
  set.rois.back().markers[0].x() = std::nan("");
  EXPECT_THROW(writeRtStruct(dir.file("nan.dcm"), set), InvalidArgument);
}
