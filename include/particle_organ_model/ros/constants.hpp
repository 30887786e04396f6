/// @file constants.hpp
/// Default names of the node's topics, services and frames. All are relative to the node's private
/// namespace ("~name") and are expected to be remapped (e.g. `<remap from="~particles"
/// to="..."/>`).
#pragma once

// The ROS layer lives in its own top-level namespace (as cartographer_ros does): a namespace
// particle_organ_model::ros would hide ::ros inside the generated message headers of this package,
// which live in namespace particle_organ_model and name `ros::message_operations` unqualified.

namespace particle_organ_model_ros {

// Published topics.
constexpr char kParticlesTopic[] = "particles";  ///< sensor_msgs/PointCloud2
constexpr char kMarkersTopic[] = "markers";      ///< visualization_msgs/MarkerArray
constexpr char kSurfacesTopic[] = "surfaces";    ///< particle_organ_model/OrganSurfaceArray
constexpr char kStateTopic[] = "state";          ///< particle_organ_model/OrganStateArray
/// particle_organ_model/TargetArray: ~targets ~prediction_horizon seconds ahead
constexpr char kTargetsPredictedTopic[] = "targets_predicted";
constexpr char kReconstructionTopic[] =
    "reconstruction_reports";  ///< ReconstructionReport (latched)

// Planning targets.
constexpr char kTargetsTopic[] = "targets";  ///< particle_organ_model/TargetArray

// Subscribed topics.
constexpr char kRespirationTopic[] =
    "respiration_signal";  ///< particle_organ_model/RespirationSample
constexpr char kObstaclePosesTopic[] = "obstacle_poses";  ///< particle_organ_model/NamedPoseArray
constexpr char kBoundaryMeshTopic[] = "boundary_mesh";    ///< particle_organ_model/NamedMesh

// Services.
constexpr char kReconstructService[] = "reconstruct";
constexpr char kSetObstacleMotionService[] = "set_obstacle_motion";
constexpr char kSetRespirationService[] = "set_respiration";
constexpr char kAddParticlesService[] = "add_particles";
constexpr char kRemoveParticlesService[] = "remove_particles";
constexpr char kResetService[] = "reset";
constexpr char kCancelReconstructionService[] = "cancel_reconstruction";
constexpr char kGetModelInfoService[] = "get_model_info";
constexpr char kSaveModelService[] = "save_model";
constexpr char kLoadModelService[] = "load_model";
constexpr char kPauseService[] = "pause";
constexpr char kResumeService[] = "resume";
constexpr char kComputeMotionEnvelopeService[] = "compute_motion_envelope";

// Frames (REP 103 / DICOM patient coordinates: +x left, +y posterior, +z superior).
constexpr char kDefaultWorldFrame[] = "world";
constexpr char kDefaultPatientFrame[] = "patient";

// Marker namespaces: one per organ ("organ/<name>"), and one for the obstacles.
constexpr char kOrganMarkerNamespacePrefix[] = "organ/";
constexpr char kObstacleMarkerNamespace[] = "obstacles";
constexpr char kTargetMarkerNamespacePrefix[] = "targets/";  ///< "targets/<name>": zone targets
constexpr char kLabelMarkerNamespace[] = "labels";           ///< the labels' leader lines

// Point cloud field names of ~particles.
constexpr char kFieldRadius[] = "radius";  ///< float32 [m]
constexpr char kFieldOrgan[] = "organ";    ///< int32 organ index (order of ~state)
constexpr char kFieldLayer[] = "layer";    ///< int32, 0 = innermost (nucleus)
constexpr char kFieldZone[] = "zone";      ///< int32 material zone index

}  // namespace particle_organ_model_ros
