/// @file node_options.hpp
/// The node's options, read in one place from its private parameters (strict: a missing required
/// parameter, a wrong type, a value out of range or an unknown parameter is an error that names the
/// parameter). The organs, obstacles, respiration and integrator come from the patient config YAML
/// (the scene format, core/config/scene.hpp), whose loader is strict in the same way.
#pragma once

#include <ros/node_handle.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "particle_organ_model/core/anim/organ_placement.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/ros/markers.hpp"

namespace particle_organ_model_ros {

namespace core = ::particle_organ_model::core;

struct NodeOptions {
  /// Path of the patient config YAML (scene format). Required.
  std::string patient_config;
  std::string world_frame = "world";      ///< parent of the patient frame (static tf)
  std::string patient_frame = "patient";  ///< frame of every published datum
  /// Pose of the patient frame in the world frame: [x, y, z [m], roll, pitch, yaw [rad]].
  std::vector<double> patient_pose = {0, 0, 0, 0, 0, 0};
  bool publish_tf = true;  ///< broadcast world -> patient (static)

  double dt = 0.0;             ///< [s] integrator step override; 0 = the patient config's dt
  bool real_time = true;       ///< pace the simulation to real time (false: as fast as possible)
  double time_scale = 1.0;     ///< simulated seconds per wall second when real_time (0.1 to 10)
  double publish_rate = 30.0;  ///< [Hz] rate of ~particles, ~markers, ~surfaces, ~state
  double diagnostic_period = 1.0;  ///< [s] diagnostic_updater period
  bool start_paused = false;       ///< start with the simulation paused (~resume starts it)
  bool reconstruct_on_start =
      true;  ///< fill every organ at start (false: empty until ~reconstruct)

  bool publish_particles = true;  ///< ~particles (PointCloud2)
  bool publish_markers = true;    ///< ~markers (MarkerArray)
  MarkerOptions markers;          ///< ~marker_surfaces, ~marker_particles, ...

  /// Directories from which mesh files (~reconstruct mesh_uri) may be read, besides package://.
  std::vector<std::string> allowed_mesh_dirs;
  /// Mesh formats read besides STL, OBJ, PLY and OFF (extensions without the dot, e.g. "dae"):
  /// only these reach assimp's other importers (see core/mesh/mesh_io.hpp).
  std::vector<std::string> extra_mesh_formats;
  /// Directories where ~save_model may write and ~load_model may read (besides package:// for
  /// load).
  std::vector<std::string> allowed_model_dirs;
  std::int64_t max_file_bytes = 256LL << 20;    ///< [bytes] largest mesh / model file read
  std::int64_t max_request_vertices = 2000000;  ///< largest mesh accepted on a service or topic
  std::int64_t max_request_triangles = 4000000;
  std::int64_t max_particles = 2000000;  ///< largest total particle count after a change
  /// [s] wall time after which a reconstruction is abandoned (LIMIT_EXCEEDED; the previous model
  /// is kept); checked at every progress report of the fill. 0 = no bound.
  double max_reconstruction_seconds = 600.0;
  /// A new boundary given with ~reconstruct whose volume differs from the organ's configured
  /// boundary's by more than this factor (either way) is refused (INVALID_ARGUMENT) unless the
  /// request sets `volume_change_intended`. 0 = no check.
  double max_volume_change_factor = 5.0;
  /// After this many refused steps in a row, the organ that the last refusal names is set back
  /// to rest (every organ when none is named), logged as POM_WORLD_RECOVERED and reported ERROR
  /// on /diagnostics; the simulation then goes on. 0 = never.
  std::int64_t recover_after_refused_steps = 10;
  /// A new model (~reconstruct, ~boundary_mesh) whose particles penetrate another organ's or an
  /// obstacle by more than new_organ_overlap_tolerance of their radius (at their current
  /// positions) is relaxed against them (at most new_organ_relax_sweeps projection sweeps, the
  /// others fixed, no particle moving more than new_organ_max_shift radii; not when more than
  /// new_organ_max_overlap_fraction of its particles overlap) or refused with
  /// INVALID_ARGUMENT naming the overlap, the previous model kept (core/anim/organ_placement.hpp).
  /// false: taken as it is (a model inside another organ then freezes the World until the
  /// recovery above).
  bool new_organ_overlap_check = true;
  std::int64_t new_organ_relax_sweeps = 100;
  double new_organ_overlap_tolerance = 0.5;
  double new_organ_max_shift = 2.0;
  /// A model of which more than this fraction of the particles overlap lies inside the others:
  /// refused without relaxing.
  double new_organ_max_overlap_fraction = 0.25;
  /// The five new_organ_* parameters as the World takes them.
  core::OrganPlacementOptions placement() const;
  /// [1/s] largest change of the live respiration amplitude per simulated second: the amplitude
  /// given to the World approaches the newest ~respiration_signal sample at this rate (4: a full
  /// breath 0 -> 1 in 0.25 s at the least, faster than any breathing). A jump in the signal, or a
  /// simulation slower than real time, then moves the obstacles at a bounded speed instead of
  /// within one step (a blow-up the World refuses, again and again). 0 = no limit.
  double max_respiration_rate = 4.0;
  /// [s] how far ahead ~targets_predicted looks (core/planning/prediction.hpp); finite, (0, 2].
  double prediction_horizon = 0.2;

  /// Obstacles that follow a tf frame: obstacle name -> frame id (looked up in the patient frame
  /// at every publish period).
  std::map<std::string, std::string> follow_tf;

  /// Tests only: every reconstruction, once marked busy (listed in ~state's `reconstructing`),
  /// waits until the service ~test/release_reconstructions is called, so that a test can observe
  /// a reconstruction in progress without relying on its duration.
  bool test_hold_reconstructions = false;

  /// @throw core::ConfigError naming the parameter when a value is out of range.
  void validate() const;
};

/// Names of every private parameter the node reads (for the unknown-key check).
const std::vector<std::string>& knownParameterNames();

/// Read and validate the options from the private node handle `pnh`.
/// @throw core::ConfigError naming the parameter (with its full name, e.g. "/organ_model/dt") when
///        one is missing, has the wrong type, is out of range or is unknown.
NodeOptions readNodeOptions(const ::ros::NodeHandle& pnh);

}  // namespace particle_organ_model_ros
