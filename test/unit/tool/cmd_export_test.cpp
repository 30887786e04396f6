// organ_tool export with plastimatch as a real client (docs/export.md): plastimatch reads every
// exported RTSTRUCT with the ROI names (organ, zone, target) and rasterises each ROI to within
// 3 % of the deformed surface's volume; it reads the ITV structure set (same frame of reference
// and study) and rasterises the target's ITV to within 3 % of the ITV mesh's volume, which holds
// every phase's target volume; `plastimatch warp` of a bright sphere at the tumour's end-exhale
// position with the exported DVF of a phase moves its centre to the model's tumour position in
// that phase within 1 mm. Plus the tool's refusals (a DVF grid too large, a length without a
// unit).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "mesh_test_util.hpp"
#include "particle_organ_model/core/planning/meta_image.hpp"
#include "particle_organ_model/core/shapes/rtstruct.hpp"
#include "tool/tool_run.hpp"

using namespace particle_organ_model::core;

namespace {

using pom_test::runTool;
using pom_test::ToolRun;

// A spring "liver" under a Lujan diaphragm (config/scenarios/breathing.yaml with a 2 s period),
// with a tumour zone (a sphere) around a tracked point: the zone is exported as its own ROI, and
// the planning target GTV on that zone as another (its surface as ~targets gives it), with its
// ITV in itv_rtstruct.dcm. The point target is not a ROI.
const char* kScene =
    "name: export_client\n"
    "gravity: [0, 0, -9.81]\n"
    "integrator: {method: semi_implicit_euler, dt: 2.0e-4, max_substeps: 16}\n"
    "respiration: {model: lujan, period: 2.0, amplitude: 1.0, n: 2, phi: 0.0}\n"
    "organs:\n"
    "  - name: liver\n"
    "    shape: \"ellipsoid:a=0.06,b=0.04,c=0.03,center=0;0;0.0155\"\n"
    "    fill: lattice\n"
    "    layers:\n"
    "      - {name: skin, radius: 0.004, density: 1060, lj: {m: 12, n: 6, e: 4.0e-5}}\n"
    "    links: {mode: springs, drag: 2.0e-2, springs: {kd: 0.0, range: 1.5}}\n"
    "    zones:\n"
    "      - {name: tumour, shape: \"sphere:r=0.008,center=0.01;0;0.02\"}\n"
    "    tracked_points:\n"
    "      - {name: tumour, position: [0.01, 0, 0.02]}\n"
    "targets:\n"
    "  - {name: GTV, organ: liver, zone: tumour}\n"
    "  - {name: GTV_centre, organ: liver, tracked_points: [tumour]}\n"
    "obstacles:\n"
    "  - {name: diaphragm, type: plane, normal: [0, 0, 1], friction: 0.3,\n"
    "     pose: {position: [0, 0, 0.0]},\n"
    "     motion: {type: respiration, direction: [0, 0, -1], travel: 0.015}}\n"
    "  - {name: wall, type: plane, normal: [0, 0, -1], pose: {position: [0, 0, 0.0465]},\n"
    "     friction: 0.3}\n";

/// phases.csv as rows of column -> value.
std::vector<std::map<std::string, std::string>> readCsv(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::string> head;
  std::vector<std::map<std::string, std::string>> rows;
  auto split = [](const std::string& l) {
    std::vector<std::string> f;
    std::stringstream s(l);
    std::string x;
    while (std::getline(s, x, ',')) f.push_back(x);
    return f;
  };
  if (std::getline(in, line)) head = split(line);
  while (std::getline(in, line)) {
    const auto f = split(line);
    std::map<std::string, std::string> r;
    for (std::size_t i = 0; i < f.size() && i < head.size(); ++i) r[head[i]] = f[i];
    rows.push_back(r);
  }
  return rows;
}

/// Runs a plastimatch command line (output to `log`); true when it exits with 0.
bool plastimatch(const std::string& args, const std::string& log) {
  return std::system(("plastimatch " + args + " >" + log + " 2>&1").c_str()) == 0;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// plastimatch convert of one structure set: the ROI names in order and each ROI's rasterised
/// volume [mm^3] (voxel count times voxel volume).
/// `geometry`: plastimatch's output grid options (empty: its own choice from the contours).
std::vector<std::pair<std::string, double>> rasterise(const std::string& rt,
                                                      const std::string& masks,
                                                      const std::string& geometry = "") {
  std::vector<std::pair<std::string, double>> out;
  if (!plastimatch("convert --input " + rt + " --output-prefix " + masks +
                       " --prefix-format mha --xor-contours --output-ss-list " + masks + ".txt " +
                       geometry,
                   masks + ".log")) {
    ADD_FAILURE() << slurp(masks + ".log");
    return out;
  }
  // The ROI list: index|colour|name, in the exported order.
  std::stringstream list(slurp(masks + ".txt"));
  std::string line;
  while (std::getline(list, line)) {
    if (line.empty()) continue;
    const std::string roi = line.substr(line.rfind('|') + 1);
    const MetaImage m = readMetaImage(masks + "/" + roi + ".mha");
    std::size_t on = 0;
    for (float v : m.data) on += v > 0.0f ? 1 : 0;
    out.emplace_back(roi, static_cast<double>(on) * m.grid.spacing.prod());
  }
  return out;
}

Vec3 tumourAt(const std::map<std::string, std::string>& row) {
  return Vec3(std::stod(row.at("liver.tumour_x_mm")), std::stod(row.at("liver.tumour_y_mm")),
              std::stod(row.at("liver.tumour_z_mm")));
}

class CmdExport : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new pom_test::TempDir;
    {
      std::ofstream f(dir_->file("scene.yaml"));
      f << kScene;
    }
    run_ =
        new ToolRun(runTool("export " + dir_->file("scene.yaml") + " --out " + dir_->file("out") +
                                " --cycles 0 --phases 10 --slice 2.5mm --dvf-voxel 3mm --quiet",
                            *dir_));
  }
  static void TearDownTestSuite() {
    delete run_;
    delete dir_;
  }
  void SetUp() override {
    ASSERT_EQ(std::system("plastimatch --version >/dev/null 2>&1"), 0)
        << "plastimatch is not installed (scripts/setup installs it)";
    ASSERT_EQ(run_->status, 0) << run_->err;
  }
  static std::string out(const std::string& name) { return dir_->file("out/" + name); }
  static pom_test::TempDir* dir_;
  static ToolRun* run_;
};
pom_test::TempDir* CmdExport::dir_ = nullptr;
ToolRun* CmdExport::run_ = nullptr;

}  // namespace

TEST_F(CmdExport, PlastimatchReadsEveryRtstructWithTheSurfacesVolumes) {
  const auto rows = readCsv(out("phases.csv"));
  ASSERT_EQ(rows.size(), 10u);
  std::string frame, study;
  for (const auto& row : rows) {
    const std::string tag = row.at("percent");
    const std::string rt = out("phase_" + tag + "_rtstruct.dcm");
    // One frame of reference and one study for every phase (our reader).
    const RtStructureSet set = readRtStruct(rt);
    if (frame.empty()) frame = set.frame_of_reference_uid;
    if (study.empty()) study = set.study_instance_uid;
    EXPECT_EQ(set.frame_of_reference_uid, frame) << rt;
    EXPECT_EQ(set.study_instance_uid, study) << rt;
    EXPECT_FALSE(frame.empty());
    const auto rois = rasterise(rt, dir_->file("masks_" + tag));
    std::vector<std::string> names;
    for (const auto& r : rois) names.push_back(r.first);
    ASSERT_EQ(names, (std::vector<std::string>{"liver", "tumour", "GTV"}));
    for (const auto& [roi, volume] : rois) {
      const double surface = std::stod(row.at(roi + "_volume_mm3"));
      EXPECT_NEAR(volume, surface, 0.03 * surface) << roi << " at phase " << tag << " %";
      std::cout << "phase " << tag << " % " << roi << ": plastimatch " << volume
                << " mm^3, surface " << surface << " mm^3 (" << 100.0 * (volume / surface - 1.0)
                << " %)\n";
    }
  }
}

TEST_F(CmdExport, PlastimatchReadsTheItvOfTheTargetOverThePhases) {
  const auto rows = readCsv(out("phases.csv"));
  ASSERT_EQ(rows.size(), 10u);
  const auto itvs = readCsv(out("itv.csv"));
  ASSERT_EQ(itvs.size(), 1u);  // GTV only: the point target has no volume
  const auto& itv = itvs.front();
  EXPECT_EQ(itv.at("target"), "GTV");
  EXPECT_EQ(itv.at("roi"), "ITV_GTV");
  EXPECT_EQ(std::stod(itv.at("voxel_mm")), 1.0);
  const double mesh_volume = std::stod(itv.at("itv_volume_mm3"));
  // The union holds every phase's target, and the target moves: the ITV is larger than any.
  double largest = 0.0;
  for (const auto& row : rows) largest = std::max(largest, std::stod(row.at("GTV_volume_mm3")));
  EXPECT_NEAR(std::stod(itv.at("target_volume_max_mm3")), largest, 1e-6 * largest);
  EXPECT_GT(mesh_volume, 1.2 * largest);
  // The same frame of reference and study as the phases.
  const RtStructureSet set = readRtStruct(out("itv_rtstruct.dcm"));
  const RtStructureSet phase0 = readRtStruct(out("phase_00_rtstruct.dcm"));
  EXPECT_EQ(set.frame_of_reference_uid, phase0.frame_of_reference_uid);
  EXPECT_EQ(set.study_instance_uid, phase0.study_instance_uid);
  // plastimatch's own grid for a structure set spans its first to its last contour slice less
  // one slice (measured: 10 slices for the ITV's 11, -4.4 %); with several ROIs of different
  // extents, as in the phases, the target is inside that span. So the grid is given here: the
  // contours' extent plus 2 mm in x and y at 0.1 mm, and one empty slice below and above at the
  // contour spacing (2.5 mm, on the contours' planes).
  Vec3 lo = Vec3::Constant(1e9), hi = -lo;
  for (const RtStructRoi& r : set.rois)
    for (const auto& c : r.contours)
      for (const Vec3& p : c) {
        lo = lo.cwiseMin(1e3 * p);
        hi = hi.cwiseMax(1e3 * p);
      }
  ASSERT_LT(lo.z(), hi.z());
  const int nx = static_cast<int>(std::ceil((hi.x() - lo.x() + 4.0) / 0.1)) + 1;
  const int ny = static_cast<int>(std::ceil((hi.y() - lo.y() + 4.0) / 0.1)) + 1;
  const int nz = static_cast<int>(std::lround((hi.z() - lo.z()) / 2.5)) + 3;
  std::ostringstream geometry;
  geometry << "--origin \"" << lo.x() - 2.0 << " " << lo.y() - 2.0 << " " << lo.z() - 2.5
           << "\" --spacing \"0.1 0.1 2.5\" --dim \"" << nx << " " << ny << " " << nz << "\"";
  const auto rois = rasterise(out("itv_rtstruct.dcm"), dir_->file("masks_itv"), geometry.str());
  ASSERT_EQ(rois.size(), 1u);
  EXPECT_EQ(rois[0].first, "ITV_GTV");
  EXPECT_NEAR(rois[0].second, mesh_volume, 0.03 * mesh_volume);
  std::cout << "ITV_GTV: plastimatch " << rois[0].second << " mm^3, mesh " << mesh_volume
            << " mm^3 (" << 100.0 * (rois[0].second / mesh_volume - 1.0)
            << " %), the target at most " << largest << " mm^3\n";
}

TEST_F(CmdExport, PlastimatchWarpMovesASphereToTheTumoursPositionInThePhase) {
  const auto rows = readCsv(out("phases.csv"));
  ASSERT_EQ(rows.size(), 10u);
  const Vec3 reference = tumourAt(rows[0]);  // end-exhale: the DVF's reference phase [mm]
  // The synthetic image: a bright sphere (radius 6 mm, soft edge one voxel wide) at the
  // tumour's reference position, on a 1 mm grid over the DVF's extent.
  const MetaImage dvf0 = readMetaImage(out("phase_00_dvf.mha"));
  for (float v : dvf0.data) ASSERT_EQ(v, 0.0f);  // the reference phase against itself
  MetaImage img;
  img.grid.origin = dvf0.grid.origin;
  img.grid.spacing = Vec3::Ones();
  for (int a = 0; a < 3; ++a)
    img.grid.dims[a] = static_cast<int>((dvf0.grid.dims[a] - 1) * dvf0.grid.spacing[a]) + 1;
  img.data.assign(img.grid.count(), 0.0f);
  for (int k = 0; k < img.grid.dims[2]; ++k)
    for (int j = 0; j < img.grid.dims[1]; ++j)
      for (int i = 0; i < img.grid.dims[0]; ++i) {
        const double d = (img.grid.centre(i, j, k) - reference).norm();
        img.data[img.grid.index(i, j, k)] =
            static_cast<float>(1000.0 * std::clamp(6.0 - d + 0.5, 0.0, 1.0));
      }
  const std::string sphere = dir_->file("sphere.mha");
  writeMetaImage(sphere, img);
  for (const int bin : {4, 5, 6}) {
    const auto& row = rows[bin];
    const Vec3 expected = tumourAt(row);
    // The phase moves the tumour far more than the tolerance: the direction is tested.
    ASSERT_GT((expected - reference).norm(), 5.0) << "phase " << row.at("percent");
    const std::string warped = dir_->file("warped_" + row.at("percent") + ".mha");
    ASSERT_TRUE(plastimatch("warp --input " + sphere + " --xf " +
                                out("phase_" + row.at("percent") + "_dvf.mha") + " --fixed " +
                                sphere + " --output-img " + warped,
                            warped + ".log"))
        << slurp(warped + ".log");
    const MetaImage w = readMetaImage(warped);
    double mass = 0.0;
    Vec3 c = Vec3::Zero();
    for (int k = 0; k < w.grid.dims[2]; ++k)
      for (int j = 0; j < w.grid.dims[1]; ++j)
        for (int i = 0; i < w.grid.dims[0]; ++i) {
          const double v = w.data[w.grid.index(i, j, k)];
          mass += v;
          c += v * w.grid.centre(i, j, k);
        }
    ASSERT_GT(mass, 0.0);
    c /= mass;
    std::cout << "phase " << row.at("percent") << " %: tumour moved "
              << (expected - reference).norm() << " mm, warped sphere centre off by "
              << (c - expected).norm() << " mm\n";
    EXPECT_LT((c - expected).norm(), 1.0)
        << "phase " << row.at("percent") << ": warped sphere at " << c.transpose()
        << " mm, the model's tumour at " << expected.transpose() << " mm";
  }
}

TEST(CmdExportRefusals, AGridTooLargeBeforeSimulatingAndALengthWithoutUnit) {
  pom_test::TempDir dir;
  {
    std::ofstream f(dir.file("scene.yaml"));
    f << kScene;
  }
  ToolRun r = runTool(
      "export " + dir.file("scene.yaml") + " --out " + dir.file("o") + " --dvf-voxel 0.1mm --quiet",
      dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("the DVF grid would have"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("the limit is 8000000: use a voxel of at least"), std::string::npos)
      << r.err;
  EXPECT_FALSE(std::ifstream(dir.file("o/phases.csv")).good());
  r = runTool("export " + dir.file("scene.yaml") + " --out " + dir.file("o") + " --slice 2.5", dir);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("--slice: '2.5' is not a length with a unit"), std::string::npos) << r.err;
}
