/// @file envelope.hpp
/// The motion envelope of a planning target over breathing cycles or a time window, as
/// radiotherapy planning uses it (MODEL.md, "What planners consume"):
///  - ITV (internal target volume): the union of the target's volumes over the samples, by
///    voxelisation of each sampled closed surface (scanline parity of voxel centres, top-left
///    rule on shared edges) and polygonisation of the union at the voxel size
///    (geometry/marching_cubes.hpp), a closed mesh;
///  - excursion per axis of the centroid (min, max, peak-to-peak);
///  - mid-ventilation position: the time-weighted mean centroid (trapezoid weights over the
///    window, exact for a piecewise-linear path), and the phase of the sample nearest to it;
///  - per-axis histograms of the centroid position, time-weighted, as a probability density;
///  - the centroid in 10 phase bins, bin b = [b/10, (b+1)/10) of the breathing cycle, 0 % =
///    end-exhale, as a 4D CT bins it.
/// The World is sampled on a copy (computeMotionEnvelope advances the World it is given).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

class World;
class TargetTracker;

/// Options of the envelope.
struct EnvelopeOptions {
  int cycles = 1;                   ///< breathing cycles sampled, >= 1 (used when window is 0)
  double window = 0.0;              ///< [s] time window sampled instead of cycles (0: cycles)
  double sample_interval = 0.05;    ///< [s] between samples, > 0
  double voxel = 0.001;             ///< [m] ITV voxel edge, >= min_voxel
  int histogram_bins = 20;          ///< per axis, 1..1000
  double min_voxel = 1e-4;          ///< [m] smallest voxel accepted
  double max_window = 600.0;        ///< [s] longest window (cycles * period or window)
  std::size_t max_samples = 20000;  ///< most samples (window / sample_interval + 1)
  std::size_t max_voxels = std::size_t{1} << 24;  ///< most ITV grid voxels (~16.8 M)
  /// @throw InvalidArgument naming the field (cycles, window, sample_interval, voxel, ...).
  void validate() const;
};

/// min, max and peak-to-peak of one axis [m].
struct AxisExcursion {
  double min = 0.0, max = 0.0, peak_to_peak = 0.0;
};

/// Time-weighted histogram of one coordinate: bin i covers [lo + i width, lo + (i+1) width).
struct PositionHistogram {
  double lo = 0.0;              ///< [m]
  double width = 0.0;           ///< [m] bin width
  std::vector<double> density;  ///< [1/m] fraction of the time per metre; sums to 1 / width
};

/// One of the 10 phase bins.
struct PhaseBin {
  double phase_min = 0.0;        ///< [cycles] bin start (b / 10)
  std::size_t samples = 0;       ///< samples in the bin (0: centroid undefined, left at zero)
  double time = 0.0;             ///< [s] time weight of the bin
  Vec3 centroid = Vec3::Zero();  ///< [m] time-weighted mean centroid in the bin
};

/// One sample of the target: time, phase and centroid, and the surface's vertices (zone
/// targets; the triangles are the target's, the same for every sample).
struct EnvelopeSample {
  double time = 0.0;             ///< [s]
  double phase = 0.0;            ///< [cycles] in [0, 1)
  Vec3 centroid = Vec3::Zero();  ///< [m]
  double volume = 0.0;           ///< [m^3] of the target's surface (0 for point targets)
  std::vector<Vec3> vertices;    ///< [m]
};

struct MotionEnvelope {
  std::string target;
  double period = 0.0;      ///< [s] breathing period used (0: none, a window was given)
  double start_time = 0.0;  ///< [s] simulated time of the first sample
  double window = 0.0;      ///< [s] sampled time span
  std::size_t samples = 0;
  TriangleMesh itv;            ///< [m] closed surface of the union (empty for point targets)
  double itv_volume = 0.0;     ///< [m^3] enclosed by `itv`
  std::size_t itv_voxels = 0;  ///< occupied voxels
  double voxel = 0.0;          ///< [m]
  double volume_min = 0.0;     ///< [m^3] smallest target volume over the samples
  double volume_max = 0.0;     ///< [m^3] largest
  std::array<AxisExcursion, 3> excursion;
  Vec3 mid_ventilation = Vec3::Zero();  ///< [m] time-weighted mean centroid
  double mid_ventilation_phase = 0.0;   ///< [cycles] phase of the sample nearest to it
  double mid_ventilation_time = 0.0;    ///< [s] time of that sample
  std::array<PositionHistogram, 3> histograms;
  std::array<PhaseBin, 10> phase_bins;
};

/// The envelope of given samples (times increasing). `triangles` index the samples' vertices
/// (empty with no vertices: a point target, no ITV).
/// @throw InvalidArgument (fewer than 2 samples, times not increasing, vertex counts differ,
///        non-finite values), LimitExceeded (ITV grid above options.max_voxels, with the count).
MotionEnvelope envelopeFromSamples(const std::vector<EnvelopeSample>& samples,
                                   const std::vector<Triangle>& triangles,
                                   const EnvelopeOptions& options);

/// Breathing period [s] of the World's motion: the respiration driver's period (Lujan,
/// sinusoid), else the loop period of the first looping keyframed obstacle; 0 when none.
double motionPeriod(const World& world);

/// Sample target `target` of `tracker` on `world`, advancing it (give it a copy of the live
/// World) over options.window or options.cycles periods from its current time, every
/// sample_interval, and compute the envelope. The phase of a sample is the World's respiration
/// phase when a respiration driver is set, else frac(t / period) of the keyframe loop, else the
/// fraction of the window. Checked before any step: the options, the target name, the window
/// against max_window and max_samples, and a lower bound of the ITV grid (the target's current
/// bounds) against max_voxels. `cancel` (optional) stops it between steps (throws Error kBusy).
/// @throw NotFound (unknown target), InvalidArgument (bad options, cycles without a periodic
///        driver), LimitExceeded (window, samples, voxels), NumericalError (a refused step).
MotionEnvelope computeMotionEnvelope(World* world, TargetTracker* tracker,
                                     const std::string& target, const EnvelopeOptions& options,
                                     const std::atomic<bool>* cancel = nullptr);

}  // namespace core
}  // namespace particle_organ_model
