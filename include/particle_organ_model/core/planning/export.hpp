/// @file export.hpp
/// The 4D export a planning system reads (docs/export.md): the scene simulated over a breathing
/// cycle, sampled in phase bins (0 % = end-exhale, as a 4D CT is binned), and per phase
///  - an RTSTRUCT of every organ's deformed surface, of every zone that has a surface (shape or
///    mesh zones), and of every planning target with a surface (core/planning/target.hpp: the
///    target's surface as ~targets gives it), sliced into closed axial contours (one frame of
///    reference UID for all phases);
///  - one RTSTRUCT with each surfaced target's ITV: the union of its surfaces over the sampled
///    phases, voxelised and polygonised by the motion envelope's code (envelope.hpp);
///  - a displacement vector field from the reference phase (0 %) as a MetaImage of 3 float
///    components in mm, patient frame (DICOM LPS), in plastimatch's convention: for each voxel y
///    of the warped image (phase k), the offset v(y) at which the input image (phase 0) is sampled,
///    I_k(y) = I_0(y + v(y)).
/// The field at a grid point y is the Shepard (normalised) average of the particles' offsets
/// x_i(0) - x_i(k) with the compact poly6 kernel w = (1 - (d / h_i)^2)^3 of the distance
/// d = |y - x_i(k)| for d < h_i = support * R_i (R_i the particle's radius): it is exact for a
/// rigid translation, reaches about one particle radius beyond the organs' surfaces, and is zero
/// where no particle is within its support.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/planning/meta_image.hpp"
#include "particle_organ_model/core/shapes/rtstruct.hpp"

namespace particle_organ_model {
namespace core {

class World;

/// Options of the 4D export.
struct ExportOptions {
  int phases = 10;                    ///< phase bins of a cycle, in [2, 100]
  double slice = 0.0025;              ///< [m] axial contour spacing (slices at multiples of it)
  double dvf_voxel = 0.003;           ///< [m] DVF voxel size (cubic voxels)
  int warmup_cycles = 1;              ///< whole cycles simulated before the sampled one, >= 0
  double support = 2.0;               ///< DVF kernel support h_i [particle radii], in [1, 10]
  double margin = 0.01;               ///< [m] DVF grid margin around the organs' surfaces, >= 0
  std::size_t max_voxels = 16000000;  ///< refuse a DVF grid larger than this, >= 1
  double max_time = 600.0;   ///< [s] simulated time allowed to reach the sampled cycle, > 0
  double itv_voxel = 0.001;  ///< [m] voxel edge of the targets' ITVs, >= 0.1 mm
  std::size_t max_itv_voxels = std::size_t{1} << 24;  ///< refuse a larger ITV grid, >= 1
  bool write_dvf = true;                              ///< false: contours only
  /// @throw InvalidArgument naming the field out of range.
  void validate() const;
};

/// Slice a closed triangle mesh [m] by the axial planes z = k * spacing into closed planar
/// polygons (each at its plane's z; outer loops counter-clockwise seen from +z, holes clockwise).
/// Vertices closer than 1e-9 m are welded first; a chain that does not close (an open mesh) is
/// dropped and counted in `dropped` when given.
/// @throw InvalidArgument spacing <= 0 or not finite.
std::vector<std::vector<Vec3>> sliceMeshAxial(const TriangleMesh& mesh, double spacing,
                                              std::size_t* dropped = nullptr);

/// Area-weighted volume of axial contours at spacing s: sum of polygon areas (holes negative)
/// times s [m^3] (what a planning system's voxelisation of the contours gives).
double planimetricVolume(const std::vector<std::vector<Vec3>>& polygons, double spacing);

/// The pull displacement field on `grid` (grid in metres): for every grid point y the Shepard
/// average (see the file comment) of values[i] over the particles at `positions` of radii
/// `radii`, with support h_i = support * radii[i]; zero where no particle reaches. Returns
/// 3 * grid.count() values [m], voxel-major.
/// @throw InvalidArgument mismatched sizes, support <= 0.
std::vector<float> shepardField(const VoxelGrid& grid, const std::vector<Vec3>& positions,
                                const std::vector<double>& radii, const std::vector<Vec3>& values,
                                double support);

/// Displace points by the particles' displacement: p + Shepard average of (to_i - from_i) over
/// the particles at `from` (support h_i = support * radii[i]); a point that no particle reaches
/// is kept. Deforms a zone's rest surface with its organ's particles.
std::vector<Vec3> displacePoints(const std::vector<Vec3>& points, const std::vector<Vec3>& from,
                                 const std::vector<Vec3>& to, const std::vector<double>& radii,
                                 double support);

/// One sampled phase.
struct PhaseSample {
  int bin = 0;             ///< 0 .. phases - 1
  double phase = 0.0;      ///< driver's phase at the sample [cycles, 0..1)
  double time = 0.0;       ///< [s] simulated time
  double amplitude = 0.0;  ///< respiration amplitude [-]
  /// organs, then zones with a surface, then targets with a surface [m]
  std::vector<NamedMesh> surfaces;
  std::vector<std::string> kinds;       ///< "organ", "zone" or "target", per surface
  std::vector<Vec3> positions;          ///< every particle [m]
  std::map<std::string, Vec3> tracked;  ///< "organ.point" -> position [m]
};

/// Simulate `world` through `warmup_cycles` whole cycles (counted between crossings of phase 0
/// by the respiration driver's phase; the part before the first crossing is warm-up too), then
/// sample the next cycle at the first step at or past each bin's phase k / phases.
/// @param progress optional (fraction done [0,1], text).
/// @throw ConfigError a scene without a respiration driver (model none);
///        LimitExceeded when the sampled cycle is not complete within max_time (names it);
///        Error(kNumericalError) a refused step.
std::vector<PhaseSample> samplePhases(
    World* world, const ExportOptions& options,
    const std::function<void(double, const std::string&)>& progress = {});

/// The DVF grid [m] covering `bounds` plus options.margin, cubic voxels of options.dvf_voxel,
/// origin on a multiple of the voxel size.
/// @throw LimitExceeded when it has more than options.max_voxels voxels (gives the count, the
///        memory and the voxel size that would fit).
VoxelGrid dvfGrid(const Aabb& bounds, const ExportOptions& options);

/// The ITV of one surfaced target over the sampled phases.
struct ExportItv {
  std::string target;              ///< target name
  std::string roi;                 ///< ROI name in itv_rtstruct.dcm: ITV_<target>
  TriangleMesh mesh;               ///< [m] closed surface of the union
  double volume = 0.0;             ///< [m^3] enclosed by `mesh`
  std::size_t voxels = 0;          ///< occupied voxels of the union
  double target_volume_max = 0.0;  ///< [m^3] largest target volume over the phases
};

/// The ITV of every surfaced target (in config order) over the phase samples: the union of the
/// target's surfaces (PhaseSample::surfaces of kind "target") at options.itv_voxel, by
/// envelopeFromSamples (envelope.hpp, the code of `organ_tool envelope`).
/// @throw InvalidArgument fewer than 2 samples; LimitExceeded a grid above options.max_itv_voxels.
std::vector<ExportItv> phaseItvs(const std::vector<PhaseSample>& samples,
                                 const ExportOptions& options);

/// Files written by export4d.
struct ExportReport {
  std::vector<std::string> files;
  std::vector<ExportItv> itvs;  ///< one per surfaced target
  std::string frame_of_reference_uid;
  VoxelGrid dvf_grid;  ///< [mm]
  std::vector<PhaseSample> samples;
};

/// The whole export into `dir` (created): per phase bin k (two digits, `kk` = 10 k / phases as
/// a percentage for 10 bins) `phase_kk_rtstruct.dcm` and `phase_kk_dvf.mha`, and `phases.csv`
/// (bin, percent, time, phase, amplitude, every tracked point's x, y, z [mm], then every ROI's
/// deformed surface volume [mm^3], in the RTSTRUCT's ROI order); with surfaced targets,
/// `itv_rtstruct.dcm` (ROI `ITV_<target>` per target, the same frame of reference and study)
/// and `itv.csv` (target, roi, itv_volume_mm3, voxels, voxel_mm, target_volume_max_mm3).
/// @throw as samplePhases and dvfGrid (the grid of the rest surfaces is checked before
///        simulating); LimitExceeded when a target's rest surface alone needs an ITV grid of more
///        than options.max_itv_voxels (checked before simulating, names the target);
///        Error(kAccessDenied) a directory or file that cannot be written.
ExportReport export4d(World* world, const std::string& dir, const ExportOptions& options,
                      const std::function<void(double, const std::string&)>& progress = {});

}  // namespace core
}  // namespace particle_organ_model
