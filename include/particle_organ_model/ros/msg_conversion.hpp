/// @file msg_conversion.hpp
/// Every conversion between the core's types and ROS messages, in one place (after
/// cartographer_ros's msg_conversion.h). Inputs are validated: a NaN/Inf value, an index out of
/// range or an unknown unit is refused with core::InvalidArgument naming the field; outputs are
/// checked too, so that nothing non-finite is ever published (core::NumericalError).
#pragma once

#include <geometry_msgs/Point.h>
#include <geometry_msgs/Pose.h>
#include <geometry_msgs/TransformStamped.h>
#include <ros/time.h>
#include <sensor_msgs/PointCloud2.h>
#include <shape_msgs/Mesh.h>

#include <optional>
#include <string>
#include <vector>

#include "particle_organ_model/ComputeMotionEnvelope.h"
#include "particle_organ_model/NamedMesh.h"
#include "particle_organ_model/NamedPoseArray.h"
#include "particle_organ_model/OrganState.h"
#include "particle_organ_model/OrganStateArray.h"
#include "particle_organ_model/OrganSurfaceArray.h"
#include "particle_organ_model/ReconstructionReport.h"
#include "particle_organ_model/RespirationSample.h"
#include "particle_organ_model/TargetArray.h"
#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/common/units.hpp"
#include "particle_organ_model/core/engine/particle_set.hpp"
#include "particle_organ_model/core/planning/envelope.hpp"
#include "particle_organ_model/core/planning/target.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"

namespace particle_organ_model_ros {

namespace core = ::particle_organ_model::core;

/// The `units` field of a message or request as the core's length unit (core::parseLengthUnit's
/// words); none when the field is empty.
/// @throw core::InvalidArgument "unknown units 'TEXT' (expected mm, cm or m)".
std::optional<core::LengthUnit> unitsField(const std::string& units);
/// Scale factor [m/unit] of the `units` field: "m" -> 1, "cm" -> 0.01, "mm" -> 0.001; `fallback`
/// when it is empty. @throw as unitsField().
double unitScale(const std::string& units, double fallback = 1.0);

/// The service status code of a core error code (the numbers are the same, by design).
std::uint8_t toStatusCode(core::ErrorCode code);

// ---------------------------------------------------------------------------------------------
// Geometry.

/// @throw core::InvalidArgument when a coordinate is NaN/Inf (`what` names the field).
core::Vec3 toVec3(const geometry_msgs::Point& p, const std::string& what = "point");
/// @throw core::NumericalError when a coordinate is NaN/Inf.
geometry_msgs::Point toPoint(const core::Vec3& v);

/// A pose message as an isometry. The quaternion is normalised when its norm is within 1e-3 of 1
/// (float round-off of senders); otherwise it is refused.
/// @throw core::InvalidArgument on NaN/Inf or a quaternion that is not a unit quaternion.
core::Isometry3 toIsometry(const geometry_msgs::Pose& pose, const std::string& what = "pose");
/// @throw core::NumericalError when the isometry holds NaN/Inf.
geometry_msgs::Pose toPose(const core::Isometry3& iso);

/// The transform `parent -> child` (the child frame's pose in the parent) stamped `stamp`.
geometry_msgs::TransformStamped toTransformStamped(const core::Isometry3& child_in_parent,
                                                   const std::string& parent,
                                                   const std::string& child,
                                                   const ::ros::Time& stamp);

/// An isometry from [x, y, z [m], roll, pitch, yaw [rad]] (fixed axes X, then Y, then Z, as tf).
/// @throw core::InvalidArgument on NaN/Inf or a wrong size.
core::Isometry3 isometryFromXyzRpy(const std::vector<double>& xyz_rpy);

// ---------------------------------------------------------------------------------------------
// Meshes.

/// A shape_msgs/Mesh as a core mesh, vertices multiplied by `scale` [m/unit].
/// @throw core::InvalidArgument on NaN/Inf vertices (naming the vertex), a triangle index out of
///        range (naming the triangle), or a non-positive scale.
core::TriangleMesh fromMessage(const shape_msgs::Mesh& msg, double scale = 1.0);
/// @throw core::NumericalError when a vertex is NaN/Inf.
shape_msgs::Mesh toMessage(const core::TriangleMesh& mesh);

/// A NamedMesh message (units from its `units` field, default metres) as a core named mesh.
/// @throw core::InvalidArgument as fromMessage(), or for an empty name or unknown units.
core::NamedMesh fromMessage(const ::particle_organ_model::NamedMesh& msg);

/// Volume [m^3] enclosed by a closed, outward-oriented triangle mesh (divergence theorem).
double enclosedVolume(const core::TriangleMesh& mesh);

// ---------------------------------------------------------------------------------------------
// Inputs from topics.

/// A respiration sample as handed to World::pushRespirationSample().
struct RespirationInput {
  double amplitude = 0.0;       ///< [driver units]
  std::optional<double> phase;  ///< [cycles] in [0, 1)
};
/// @throw core::InvalidArgument on NaN/Inf amplitude or phase, or a phase outside [0, 1).
RespirationInput fromMessage(const ::particle_organ_model::RespirationSample& msg);

/// One externally driven obstacle pose.
struct NamedIsometry {
  std::string name;
  core::Isometry3 pose = core::Isometry3::Identity();
};
/// @throw core::InvalidArgument on an empty name, NaN/Inf or a non-unit quaternion (naming the
/// entry).
std::vector<NamedIsometry> fromMessage(const ::particle_organ_model::NamedPoseArray& msg);

// ---------------------------------------------------------------------------------------------
// Outputs.

/// @throw core::NumericalError when a metric is NaN/Inf (naming the organ and the field).
::particle_organ_model::OrganState toMessage(const core::OrganMetrics& metrics);

/// Every organ's metrics as one stamped message.
/// @throw core::NumericalError as above.
::particle_organ_model::OrganStateArray toMessage(const std::vector<core::OrganMetrics>& metrics,
                                                  const std_msgs::Header& header, double sim_time,
                                                  double respiration_amplitude,
                                                  double respiration_phase, bool paused);

/// The organs' surfaces with their volumes (volume and rest volume taken from `metrics` when an
/// entry of the same name exists, else computed from the mesh).
/// @throw core::NumericalError when a vertex or a volume is NaN/Inf.
::particle_organ_model::OrganSurfaceArray toMessage(const std::vector<core::NamedMesh>& surfaces,
                                                    const std::vector<core::OrganMetrics>& metrics,
                                                    const std_msgs::Header& header,
                                                    double sim_time);

/// A reconstruction's quality report for organ `organ` whose boundary is described by `source`.
/// @throw core::NumericalError when a figure is NaN/Inf.
::particle_organ_model::ReconstructionReport toMessage(const core::QualityReport& report,
                                                       const std::string& organ,
                                                       const std::string& source);

/// The particles as a PointCloud2 with fields x, y, z, radius (float32 [m]) and organ, layer,
/// zone (int32), filled with the sensor_msgs iterators; unorganised (height 1), dense.
/// @throw core::NumericalError when a position or radius is NaN/Inf (naming the particle).
sensor_msgs::PointCloud2 toPointCloud(const core::ParticleSet& particles,
                                      const std_msgs::Header& header);

/// One planning target's state; `stamp` is the ROS time of that state.
/// @throw core::NumericalError when a value or a surface vertex is NaN/Inf (naming the target).
::particle_organ_model::TargetState toMessage(const core::TargetState& target,
                                              const ::ros::Time& stamp);

/// The figures of a motion envelope into a ~compute_motion_envelope answer (code and message
/// are left to the caller). @throw core::NumericalError when a figure is NaN/Inf.
void toMessage(const core::MotionEnvelope& envelope,
               ::particle_organ_model::ComputeMotionEnvelope::Response* response);

}  // namespace particle_organ_model_ros
