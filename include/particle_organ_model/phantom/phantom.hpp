/// @file phantom.hpp
/// The default patient: a breathing thorax phantom in the patient frame (metres; +x patient's left,
/// +y posterior, +z superior; DICOM patient coordinates). Everything is built from implicit shapes
/// (implicit_spec.hpp), so the anatomy below is a set of one-line shape specs derived from a few
/// design numbers; the generator then writes the boundary files that exercise every input path of
/// the package (docs/phantom.md):
///
///   organ        source in config/patients/phantom.yaml          written by writePhantomFiles()
///   right_lung   RTSTRUCT ROI "right_lung" (tumour zone: ROI      phantom/thorax_rtstruct.dcm
///                "tumour_gtv")
///   left_lung    RTSTRUCT ROI "left_lung"                        phantom/thorax_rtstruct.dcm
///   liver        RTSTRUCT ROI "liver" (the same shape as an STL  phantom/thorax_rtstruct.dcm,
///                mesh in mm, an example input)                   phantom/liver.stl
///   body         OBJ mesh in millimetres (external surface)      phantom/body.obj
///   obstacles    diaphragm, chest wall, mediastinum: shape specs (and STL copies for display)
///
/// Anatomy (end-exhale, the rest state; z = 0 is the top of the right hemidiaphragm), all smooth
/// implicit shapes (rounded boxes, ellipsoids, spheres, capsules and their CSG):
///  - rib cage (inner surface of the chest wall): a rounded box 22 x 15 x 33 cm (LR x AP x SI),
///    edges rounded by 4.5 cm (rounded apices, costal surfaces turning round the corners); the
///    chest wall is the 12 mm shell outside it, open at the bottom (the abdomen continues);
///  - diaphragm: two hemidiaphragm domes (they descend and flatten on inhale), the upper halves of
///  spherical shells (2 cm thick,
///    radius 10.5 cm) whose crests are at right_diaphragm_top_z and left_diaphragm_top_z (the right
///    1.5 cm higher), reaching into the chest wall all round; they slope 1.5 cm (laterally),
///    2.3 cm (anteriorly) and 4.3 cm (posteriorly) down to the chest wall (the costophrenic
///    recesses);
///  - lungs: the rib cage above each dome, on each side of the midline, minus the heart, the
///    mediastinum and the spine (2-3 L each, the left one smaller);
///  - heart: a sphere on the left dome, anterior; mediastinum: a vertical capsule above it
///    (great vessels, trachea) between the lungs; spine: a vertical capsule at the posterior
///    wall;
///  - liver: under the right dome, its domed top the dome's underside, 6 mm from the rib cage;
///    an abdomen block under it moves with the diaphragm (it brings the liver back up);
///  - stomach: an ellipsoid under the left dome that moves with it;
///  - abdominal contents: an ellipsoid under the liver inside the body that expands anteriorly
///    and laterally with the diaphragm's descent (the abdominal wall moves out);
///  - tumour: a 25 mm sphere in the posterior right lower lobe, about 3 cm above the dome;
///  - body: the external surface, a rounded box 34 x 25 x 56 cm (chest and abdomen), a shell
///    around the chest wall and the abdominal contents, open at the bottom.
/// Sizes follow adult reference values (ICRP 89: lungs 2-3 L each at FRC, liver 1.4-1.8 L;
/// quiet-breathing diaphragm travel 10-20 mm).
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

/// Design numbers of the phantom [m]. Defaults are the shipped phantom.
struct PhantomDesign {
  // Rib cage (inner surface of the chest wall): a rounded box.
  Vec3 cavity_center = Vec3(0.0, 0.010, 0.005);
  Vec3 cavity_size = Vec3(0.220, 0.150, 0.330);
  double cavity_round = 0.045;  ///< edge radius of the rib cage (apices, costal corners)
  double chest_wall_thickness = 0.012;
  // Hemidiaphragms: upper halves of spherical shells centred at x = -/+ dome_offset_x (right /
  // left), y = dome_center_y (anterior of the rib cage's centre: the posterior recess is the
  // deepest), outer radius dome_radius, the crest at the given z.
  double right_diaphragm_top_z = 0.0;
  double left_diaphragm_top_z = -0.015;
  double dome_offset_x = 0.055;
  double dome_center_y = 0.0;
  double dome_radius = 0.105;
  double diaphragm_thickness = 0.020;
  // Heart (static sphere), mediastinum and spine (static vertical capsules: centre, radius and
  // the length of the cylindrical part).
  Vec3 heart_center = Vec3(0.030, -0.020, 0.020);
  double heart_radius = 0.055;
  Vec3 mediastinum_center = Vec3(0.0, 0.005, 0.090);
  double mediastinum_radius = 0.020;
  double mediastinum_length = 0.080;
  Vec3 spine_center = Vec3(0.0, 0.080, -0.050);
  double spine_radius = 0.017;
  double spine_length = 0.260;
  // Liver: under the right dome (its top is the dome's underside), down to liver_bottom_z,
  // medial edge at liver_medial_x, liver_wall_gap from the rib cage; the abdomen block is right
  // below it.
  double liver_bottom_z = -0.190;
  double liver_medial_x = 0.0;
  double liver_wall_gap = 0.006;
  double liver_round = 0.020;
  double abdomen_height = 0.010;
  // Stomach (an ellipsoid under the left dome, moving with it).
  Vec3 stomach_center = Vec3(0.060, 0.0, -0.100);
  Vec3 stomach_semi_axes = Vec3(0.045, 0.060, 0.045);
  // Abdominal contents: an ellipsoid under the liver that expands by abdomen_expansion x a(t)
  // about abdomen_expansion_center (posterior: the anterior wall moves most).
  Vec3 abdomen_center = Vec3(0.0, 0.010, -0.285);
  Vec3 abdomen_semi_axes = Vec3(0.115, 0.085, 0.055);
  double abdomen_expansion = 0.140;
  Vec3 abdomen_expansion_center = Vec3(0.0, 0.095, -0.285);
  // Tumour (a zone of the right lung) and tracked points.
  Vec3 tumour_center = Vec3(-0.075, 0.035, 0.035);
  double tumour_radius = 0.0125;
  Vec3 upper_lobe_point = Vec3(-0.060, -0.010, 0.140);
  Vec3 liver_point = Vec3(-0.060, 0.010, -0.070);
  Vec3 body_anterior_point = Vec3(0.0, -0.096, 0.050);
  Vec3 body_abdomen_point = Vec3(0.0, -0.100, -0.280);
  // Body: outer rounded box; the hole is the chest wall's outer surface extended downwards.
  Vec3 body_center = Vec3(0.0, 0.010, -0.050);
  Vec3 body_size = Vec3(0.340, 0.250, 0.560);
  double body_round = 0.050;
  double body_wall_overlap = 0.0;  ///< the body's hole is this much inside the chest wall, so
                                   ///< the body is pressed onto the wall at rest
  // Breathing (the obstacles' respiration drivers; a(t) in [0, 1], 1 = full inhale).
  /// [m] inferior motion of each dome's crest, of the stomach and of the abdomen block at a = 1
  double diaphragm_travel = 0.015;
  /// [-] the domes flatten: at a = 1 each dome's SI height above its base plane (dome_base_depth
  /// below its crest) shrinks by this fraction (an SI scale 1 - f a about that plane, on top of a
  /// translation (diaphragm_travel - f dome_base_depth) / (1 - f) a, so that the crest moves by
  /// diaphragm_travel and the base plane by f dome_base_depth less).
  double diaphragm_flattening = 0.05;
  double dome_base_depth = 0.045;  ///< [m] (about the posterior recess's depth below the crest)
  /// Relative scaling of the chest wall at a = 1 along x (LR: bucket handle), y (AP: pump
  /// handle) and z (SI: none, the rib cage does not stretch along the body axis).
  Vec3 chest_wall_expansion = Vec3(0.035, 0.030, 0.0);
  /// Scaling centre of the chest wall: in front of the spine (so the anterior wall moves most:
  /// pump handle; the lateral walls move out symmetrically: bucket handle).
  Vec3 chest_wall_center = Vec3(0.0, 0.050, 0.170);
  double chest_wall_lag = 0.5;  ///< [s] the rib cage follows a(t - lag): behind the diaphragm
  // Files.
  double contour_spacing = 0.005;       ///< [m] slice spacing of the RTSTRUCT (CT-like)
  double contour_pixel = 0.002;         ///< [m] in-plane grid of the contour tracing
  double mesh_resolution = 0.005;       ///< [m] marching-cubes cell of the liver mesh
  double body_mesh_resolution = 0.010;  ///< [m] the same for the body (coarse organ)

  /// @throw InvalidArgument naming the field when a value is out of range or not finite.
  void validate() const;
};

/// One obstacle of the phantom: its name, its solid as an implicit shape spec (for the overlap
/// checks and display) and its `obstacles:` entry in config/patients/phantom.yaml.
struct PhantomObstacle {
  std::string name;
  std::string spec;  ///< the solid, implicit_spec grammar, patient frame [m]
  std::string yaml;  ///< the config entry ("  - name: ...\n    type: ...\n...")
};

/// The obstacles of the design, in the order of config/patients/phantom.yaml: chest_wall,
/// diaphragm_right, diaphragm_left, abdomen (block under the liver), stomach,
/// abdominal_contents, heart, mediastinum, spine, couch (a plane under the patient's back).
std::vector<PhantomObstacle> phantomObstacles(const PhantomDesign& design = PhantomDesign());

/// The `obstacles:` list of config/patients/phantom.yaml for this design (the obstacles with their
/// respiration drivers), exactly as the shipped config holds it.
std::string phantomObstaclesYaml(const PhantomDesign& design = PhantomDesign());

/// The anatomy as implicit shape specs (implicit_spec.hpp grammar), patient frame [m].
struct PhantomSpecs {
  std::string cavity;  ///< inside of the rib cage (not an organ; used to build others)
  std::string right_lung;
  std::string left_lung;
  std::string liver;
  std::string tumour;  ///< zone of the right lung
  std::string body;
  std::string obstacles;  ///< union of every obstacle but the couch (overlap checks)
};

/// Build the specs from the design. Numbers are printed with 6 significant digits, so the specs
/// are stable text (config/patients/phantom.yaml holds copies; a test checks they match).
/// @throw InvalidArgument when the design is invalid.
PhantomSpecs phantomSpecs(const PhantomDesign& design = PhantomDesign());

/// One planar contour stack: closed polygons per slice, all points of a slice share its z [m].
struct PlanarContours {
  std::vector<double> slice_z;                           ///< [m], increasing
  std::vector<std::vector<std::vector<Vec3>>> polygons;  ///< per slice: closed polygons (CCW)
};

/// Trace the cross-sections of an implicit shape (given by its spec) on planes z = z0 + k spacing
/// with marching squares on a grid of `pixel` [m], as a treatment planning system samples a
/// structure on CT slices. Polygons are closed (the last point is not repeated), counter-clockwise
/// seen from +z for outer contours; slices without inside area are skipped.
/// @throw InvalidArgument on a bad spec or non-positive spacing/pixel.
PlanarContours traceContours(const std::string& spec, double spacing, double pixel);

/// What writePhantomFiles() wrote.
struct PhantomFile {
  std::string organ;         ///< organ or obstacle name
  std::string path;          ///< written file
  std::string kind;          ///< "stl-mm", "obj-mm", "rtstruct"
  double volume_m3 = 0.0;    ///< enclosed volume of what was written (mesh or contour stack)
  std::size_t elements = 0;  ///< triangles, or contour polygons
};

/// Write the phantom's boundary files into `dir` (created if missing): liver.stl (mm),
/// body.obj (mm) and, once the RTSTRUCT writer is available, thorax_rtstruct.dcm.
/// Deterministic: the same design writes the same bytes.
/// @throw InvalidArgument on a bad design; Error(kAccessDenied) when a file cannot be written.
std::vector<PhantomFile> writePhantomFiles(const std::string& dir,
                                           const PhantomDesign& design = PhantomDesign());

// ---------------------------------------------------------------------------------------------
// Breathing analysis: what scripts/demo prints, computed from the model's metrics.

/// Which organs, tracked points and obstacle the analysis looks at (the phantom's by default).
struct BreathingMonitorOptions {
  std::string tumour_organ = "right_lung";
  std::string tumour_point = "tumour";
  std::string upper_point = "upper_lobe";  ///< in tumour_organ
  std::string body_organ = "body";
  std::string body_point = "anterior_surface";
  std::vector<std::string> lung_organs = {"right_lung", "left_lung"};
  std::string diaphragm_obstacle = "diaphragm_right";
  /// [m] rest position of the diaphragm's crest (the top of diaphragm_obstacle): the SI position
  /// recorded is this material point's z as the obstacle's placement moves it (the domes
  /// flatten: the crest moves more than the obstacle's frame).
  Vec3 diaphragm_crest = Vec3(-0.055, 0.0, 0.0);
  double period = 4.0;  ///< [s] breathing period (cycles for the per-breath figures)
  double settle = 4.0;  ///< [s] samples before this time are recorded but not analysed

  /// @throw InvalidArgument naming the field.
  void validate() const;
};

/// One recorded instant.
struct BreathingSample {
  double time = 0.0;                           ///< [s]
  double amplitude = 0.0;                      ///< respiration signal a(t)
  Vec3 tumour = Vec3::Zero();                  ///< [m]
  Vec3 upper = Vec3::Zero();                   ///< [m]
  Vec3 body_point = Vec3::Zero();              ///< [m]
  double diaphragm_z = 0.0;                    ///< [m]
  double lung_volume = 0.0;                    ///< [m^3] sum over lung_organs
  std::map<std::string, double> volume_ratio;  ///< per organ: volume / rest volume
  /// Every tracked point, "organ/point" -> position [m] (filled by the metrics overload of add).
  std::map<std::string, Vec3> points;
};

/// The summary (peak-to-peak over the analysed window [settle, last sample]).
struct BreathingSummary {
  int cycles = 0;                        ///< complete breathing cycles analysed
  double analysed_seconds = 0.0;         ///< [s]
  Vec3 tumour_amplitude = Vec3::Zero();  ///< [m] peak-to-peak in x (LR), y (AP), z (SI)
  Vec3 upper_amplitude = Vec3::Zero();   ///< [m]
  double diaphragm_amplitude = 0.0;      ///< [m] SI peak-to-peak
  double tumour_to_diaphragm = 0.0;      ///< tumour SI / diaphragm SI
  double body_anterior_rise = 0.0;       ///< [m] mean per-cycle peak-to-peak of the body point in y
  double lung_volume_change = 0.0;       ///< [m^3] mean per-cycle peak-to-peak (total lungs)
  double lung_volume_change_max = 0.0;   ///< [m^3] largest per-cycle peak-to-peak
  double lung_rest_volume = 0.0;         ///< [m^3] at the first sample
  std::string max_drift_organ;           ///< the non-lung organ with the largest drift
  double max_drift = 0.0;                ///< max |volume_ratio - 1| over time, non-lung organs
  /// Multi-line text, as scripts/demo prints it.
  std::string toText() const;
  /// One JSON object (keys: cycles, tumour_amplitude_mm [LR, AP, SI], ...).
  std::string toJson() const;
};

/// Records the model's metrics over time and summarises the breathing.
class BreathingMonitor {
 public:
  /// @throw InvalidArgument for bad options.
  explicit BreathingMonitor(BreathingMonitorOptions options = BreathingMonitorOptions());

  /// Record one instant from the World's outputs.
  /// @throw NotFound when an organ, tracked point or obstacle named in the options is missing.
  void add(double time, double amplitude, const std::vector<OrganMetrics>& metrics,
           const std::vector<ObstacleView>& obstacles);
  /// Record an already extracted sample (the ROS client path builds these from ~state).
  void add(const BreathingSample& sample);

  const std::vector<BreathingSample>& samples() const { return samples_; }
  const BreathingMonitorOptions& options() const { return options_; }
  /// @throw InvalidArgument when there is no sample in the analysed window.
  BreathingSummary summary() const;
  /// CSV with a header row: time, amplitude, diaphragm_z, tumour_x, tumour_y, tumour_z, upper_z,
  /// body_anterior_rise, lung_volume_change (SI units) — the input of scripts/plot_motion.py.
  /// @throw Error(kAccessDenied) when the file cannot be written.
  void writeCsv(const std::string& path) const;

 private:
  BreathingMonitorOptions options_;
  std::vector<BreathingSample> samples_;
  Vec3 crest_local_ = Vec3::Zero();  // the crest in the diaphragm obstacle's local frame
  bool have_ref_ = false;
};

/// One row of the phantom's validation table (docs/phantom.md): a figure computed from the
/// recorded breathing, its published band and whether it lies in it.
struct ValidationRow {
  std::string name;    ///< what is measured
  double value = 0.0;  ///< in `unit`
  double lo = 0.0;     ///< band [lo, hi] in `unit` (-inf / inf: one-sided)
  double hi = 0.0;
  std::string unit;
  std::string source;  ///< where the band comes from
  bool met = false;
  std::string detail;  ///< extra values (e.g. the SI profile), may be empty
};

/// What phantomValidation() needs besides the samples.
struct PhantomValidationInputs {
  double lung_boundary_volume = 0.0;  ///< [m^3] sum of the lungs' boundary (contour) volumes
  /// Tracked points from apex to base ("organ/point") for the SI profile row.
  std::vector<std::string> profile_points = {"right_lung/si_1", "right_lung/si_2",
                                             "right_lung/si_3", "right_lung/si_4",
                                             "right_lung/si_5"};
  std::string abdomen_point = "body/abdomen_surface";
  std::string liver_dome_point = "liver/liver_dome";
  std::string liver_organ = "liver";
};

/// The validation table's rows from the monitor's samples (the analysed window: after
/// `settle`; per-cycle figures over its complete cycles). Definitions (docs/phantom.md):
/// tumour LR / AP / SI peak-to-peak; SI peak-to-peak of each profile point (met when strictly
/// rising from apex to base); upper-lobe point SI; hysteresis: the largest LR-AP distance between
/// the tumour's inhale and exhale paths at the same SI position (20-80 % of its SI range, last
/// complete cycle); tidal volume (mean per-cycle peak-to-peak of the lungs' volume); lung volume at
/// end-exhale (samples with a(t) < 0.01) against `lung_boundary_volume` [%]; anterior chest and
/// abdomen AP (mean per-cycle peak-to-peak of y); liver dome SI peak-to-peak; liver volume (max
/// |volume ratio - 1| [%]); cycle-to-cycle: the largest |p(t) - p(t - period)| of the tumour in
/// the last cycle.
/// @throw InvalidArgument no sample in the window or no complete cycle; NotFound a missing point.
std::vector<ValidationRow> phantomValidation(const BreathingMonitor& monitor,
                                             const PhantomValidationInputs& inputs);
/// The rows as text, one per line: "name: value unit (band lo-hi) met|NOT MET".
std::string validationText(const std::vector<ValidationRow>& rows);

/// Advance `world` by `duration` [s] of simulated time, recording into `monitor` after every
/// `sample_interval` [s] of simulated time (and at the start). This is the breathing loop of
/// `organ_tool phantom --simulate` and of the tests.
/// @param progress optional, called after each sample with the simulated time.
/// @return wall-clock seconds spent.
/// @throw NumericalError when a step is refused (the World's report message).
double breathe(World& world, double duration, double sample_interval, BreathingMonitor* monitor,
               const std::function<void(double)>& progress = {});

}  // namespace core
}  // namespace particle_organ_model
