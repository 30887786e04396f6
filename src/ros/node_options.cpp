#include "particle_organ_model/ros/node_options.hpp"

#include <ros/param.h>
#include <xmlrpcpp/XmlRpcValue.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/mesh/mesh_io.hpp"

namespace particle_organ_model_ros {
namespace {

// Reads one parameter at a time from the private namespace, with type checks; remembers the keys
// it was asked for so that the unknown-key check can name the rest.
class ParamReader {
 public:
  explicit ParamReader(const ::ros::NodeHandle& pnh) : pnh_(pnh) {}

  std::string full(const std::string& key) const { return pnh_.resolveName(key); }

  bool fetch(const std::string& key, XmlRpc::XmlRpcValue* v) const {
    return pnh_.getParam(key, *v);
  }

  [[noreturn]] void typeError(const std::string& key, const char* expected) const {
    throw core::ConfigError("parameter '" + full(key) + "' must be " + expected);
  }

  void get(const std::string& key, std::string* out, bool required = false) const {
    XmlRpc::XmlRpcValue v;
    if (!fetch(key, &v)) {
      if (required) throw core::ConfigError("required parameter '" + full(key) + "' is missing");
      return;
    }
    if (v.getType() != XmlRpc::XmlRpcValue::TypeString) typeError(key, "a string");
    *out = static_cast<std::string>(v);
  }

  void get(const std::string& key, double* out) const {
    XmlRpc::XmlRpcValue v;
    if (!fetch(key, &v)) return;
    *out = number(key, v);
  }

  void get(const std::string& key, bool* out) const {
    XmlRpc::XmlRpcValue v;
    if (!fetch(key, &v)) return;
    if (v.getType() != XmlRpc::XmlRpcValue::TypeBoolean) typeError(key, "true or false");
    *out = static_cast<bool>(v);
  }

  void get(const std::string& key, std::int64_t* out) const {
    XmlRpc::XmlRpcValue v;
    if (!fetch(key, &v)) return;
    const double d = number(key, v);
    if (d != std::floor(d)) typeError(key, "an integer");
    *out = static_cast<std::int64_t>(d);
  }

  void get(const std::string& key, std::vector<double>* out) const {
    XmlRpc::XmlRpcValue v;
    if (!fetch(key, &v)) return;
    if (v.getType() != XmlRpc::XmlRpcValue::TypeArray) typeError(key, "a list of numbers");
    out->clear();
    for (int i = 0; i < v.size(); ++i) out->push_back(number(key, v[i]));
  }

  void get(const std::string& key, std::vector<std::string>* out) const {
    XmlRpc::XmlRpcValue v;
    if (!fetch(key, &v)) return;
    if (v.getType() != XmlRpc::XmlRpcValue::TypeArray) typeError(key, "a list of strings");
    out->clear();
    for (int i = 0; i < v.size(); ++i) {
      if (v[i].getType() != XmlRpc::XmlRpcValue::TypeString) typeError(key, "a list of strings");
      out->push_back(static_cast<std::string>(v[i]));
    }
  }

  void get(const std::string& key, std::map<std::string, std::string>* out) const {
    XmlRpc::XmlRpcValue v;
    if (!fetch(key, &v)) return;
    if (v.getType() != XmlRpc::XmlRpcValue::TypeStruct) {
      typeError(key, "a dictionary {obstacle: frame_id}");
    }
    out->clear();
    for (auto it = v.begin(); it != v.end(); ++it) {
      if (it->second.getType() != XmlRpc::XmlRpcValue::TypeString) {
        typeError(key + "/" + it->first, "a frame id (string)");
      }
      (*out)[it->first] = static_cast<std::string>(it->second);
    }
  }

 private:
  double number(const std::string& key, XmlRpc::XmlRpcValue& v) const {
    double d = 0.0;
    if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) {
      d = static_cast<int>(v);
    } else if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) {
      d = static_cast<double>(v);
    } else {
      typeError(key, "a number");
    }
    if (!std::isfinite(d)) typeError(key, "a finite number");
    return d;
  }

  const ::ros::NodeHandle& pnh_;
};

void requireRange(double v, double lo, double hi, const char* key, const char* unit) {
  if (!(v >= lo && v <= hi)) {
    throw core::ConfigError("parameter '" + std::string(key) + "' = " + std::to_string(v) +
                            " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) +
                            "] " + unit);
  }
}

}  // namespace

void NodeOptions::validate() const {
  if (patient_config.empty()) throw core::ConfigError("parameter 'patient_config' is empty");
  if (world_frame.empty()) throw core::ConfigError("parameter 'world_frame' is empty");
  if (patient_frame.empty()) throw core::ConfigError("parameter 'patient_frame' is empty");
  if (world_frame == patient_frame) {
    throw core::ConfigError("parameters 'world_frame' and 'patient_frame' must differ");
  }
  if (patient_pose.size() != 6) {
    throw core::ConfigError("parameter 'patient_pose' must be [x, y, z, roll, pitch, yaw]");
  }
  for (double v : patient_pose) {
    if (!std::isfinite(v)) throw core::ConfigError("parameter 'patient_pose' holds NaN/Inf");
  }
  if (dt != 0.0) requireRange(dt, 1e-7, 0.1, "dt", "s (0 = the patient config's dt)");
  requireRange(time_scale, 0.01, 100.0, "time_scale", "");
  requireRange(publish_rate, 0.1, 1000.0, "publish_rate", "Hz");
  if (!(std::isfinite(prediction_horizon) && prediction_horizon > 0.0 && prediction_horizon <= 2.0))
    throw core::ConfigError("parameter 'prediction_horizon' must be finite and in (0, 2] s, got " +
                            std::to_string(prediction_horizon));
  requireRange(diagnostic_period, 0.01, 60.0, "diagnostic_period", "s");
  requireRange(static_cast<double>(max_file_bytes), 1.0, 16e9, "max_file_bytes", "bytes");
  requireRange(static_cast<double>(max_request_vertices), 3.0, 1e8, "max_request_vertices", "");
  requireRange(static_cast<double>(max_request_triangles), 1.0, 2e8, "max_request_triangles", "");
  requireRange(static_cast<double>(max_particles), 1.0, 1e8, "max_particles", "");
  requireRange(max_reconstruction_seconds, 0.0, 1e6, "max_reconstruction_seconds",
               "s (0 = no bound)");
  requireRange(max_volume_change_factor, 0.0, 1e6, "max_volume_change_factor", "(0 = no check)");
  if (max_volume_change_factor > 0.0 && max_volume_change_factor < 1.0) {
    throw core::ConfigError(
        "parameter 'max_volume_change_factor' = " + std::to_string(max_volume_change_factor) +
        " is below 1 (a factor either way; 0 = no check)");
  }
  requireRange(static_cast<double>(recover_after_refused_steps), 0.0, 1e9,
               "recover_after_refused_steps", "(0 = never)");
  requireRange(max_respiration_rate, 0.0, 1e6, "max_respiration_rate", "1/s (0 = no limit)");
  requireRange(static_cast<double>(new_organ_relax_sweeps), 0.0, 100000.0, "new_organ_relax_sweeps",
               "(0 = refuse any overlap)");
  requireRange(new_organ_overlap_tolerance, 0.0, 1.0, "new_organ_overlap_tolerance",
               "particle radii");
  requireRange(new_organ_max_shift, 0.0, 100.0, "new_organ_max_shift", "particle radii");
  requireRange(new_organ_max_overlap_fraction, 0.0, 1.0, "new_organ_max_overlap_fraction", "");
  for (const auto& d : allowed_mesh_dirs) {
    if (d.empty() || d[0] != '/') {
      throw core::ConfigError("parameter 'allowed_mesh_dirs': '" + d + "' is not an absolute path");
    }
  }
  try {
    core::MeshReadOptions read;
    read.extra_formats = extra_mesh_formats;
    read.validate();
  } catch (const core::Error& e) {
    throw core::ConfigError(std::string("parameter 'extra_mesh_formats': ") + e.what());
  }
  for (const auto& d : allowed_model_dirs) {
    if (d.empty() || d[0] != '/') {
      throw core::ConfigError("parameter 'allowed_model_dirs': '" + d +
                              "' is not an absolute path");
    }
  }
  for (const auto& [obstacle, frame] : follow_tf) {
    if (frame.empty()) {
      throw core::ConfigError("parameter 'follow_tf/" + obstacle + "' is an empty frame id");
    }
  }
  markers.validate();
}

const std::vector<std::string>& knownParameterNames() {
  static const std::vector<std::string> kNames = {"patient_config",
                                                  "world_frame",
                                                  "patient_frame",
                                                  "patient_pose",
                                                  "publish_tf",
                                                  "dt",
                                                  "real_time",
                                                  "time_scale",
                                                  "publish_rate",
                                                  "diagnostic_period",
                                                  "start_paused",
                                                  "reconstruct_on_start",
                                                  "publish_particles",
                                                  "publish_markers",
                                                  "marker_surfaces",
                                                  "marker_particles",
                                                  "marker_obstacles",
                                                  "marker_labels",
                                                  "marker_obstacle_labels",
                                                  "marker_targets",
                                                  "marker_target_alpha",
                                                  "marker_organ_obstacle_alpha",
                                                  "marker_surface_alpha",
                                                  "marker_obstacle_alpha",
                                                  "marker_particle_scale",
                                                  "marker_label_height",
                                                  "marker_surface_resolution",
                                                  "marker_obstacle_resolution",
                                                  "marker_max_triangles",
                                                  "allowed_mesh_dirs",
                                                  "extra_mesh_formats",
                                                  "allowed_model_dirs",
                                                  "max_file_bytes",
                                                  "max_request_vertices",
                                                  "max_request_triangles",
                                                  "max_particles",
                                                  "follow_tf",
                                                  "test_hold_reconstructions",
                                                  "max_respiration_rate",
                                                  "max_reconstruction_seconds",
                                                  "max_volume_change_factor",
                                                  "recover_after_refused_steps",
                                                  "new_organ_overlap_check",
                                                  "new_organ_relax_sweeps",
                                                  "new_organ_overlap_tolerance",
                                                  "new_organ_max_shift",
                                                  "new_organ_max_overlap_fraction"};
  return kNames;
}

core::OrganPlacementOptions NodeOptions::placement() const {
  core::OrganPlacementOptions p;
  p.check = new_organ_overlap_check;
  p.relax_sweeps = static_cast<int>(new_organ_relax_sweeps);
  p.tolerance = new_organ_overlap_tolerance;
  p.max_shift = new_organ_max_shift;
  p.max_overlap_fraction = new_organ_max_overlap_fraction;
  return p;
}

NodeOptions readNodeOptions(const ::ros::NodeHandle& pnh) {
  // Unknown keys first: a typo must not be silently ignored.
  std::vector<std::string> all;
  if (::ros::param::getParamNames(all)) {
    const std::string prefix = pnh.getNamespace() + "/";
    std::set<std::string> unknown;
    for (const auto& name : all) {
      if (name.compare(0, prefix.size(), prefix) != 0) continue;
      const std::string rest = name.substr(prefix.size());
      const std::string first = rest.substr(0, rest.find('/'));
      const auto& known = knownParameterNames();
      if (std::find(known.begin(), known.end(), first) == known.end())
        unknown.insert(prefix + first);
    }
    if (!unknown.empty()) {
      std::string list;
      for (const auto& u : unknown) list += (list.empty() ? "" : ", ") + ("'" + u + "'");
      throw core::ConfigError("unknown parameter " + list + " (known: see docs/node.md)");
    }
  }

  ParamReader r(pnh);
  NodeOptions o;
  r.get("patient_config", &o.patient_config, /*required=*/true);
  r.get("world_frame", &o.world_frame);
  r.get("patient_frame", &o.patient_frame);
  r.get("patient_pose", &o.patient_pose);
  r.get("publish_tf", &o.publish_tf);
  r.get("dt", &o.dt);
  r.get("real_time", &o.real_time);
  r.get("time_scale", &o.time_scale);
  r.get("publish_rate", &o.publish_rate);
  r.get("prediction_horizon", &o.prediction_horizon);
  r.get("diagnostic_period", &o.diagnostic_period);
  r.get("start_paused", &o.start_paused);
  r.get("reconstruct_on_start", &o.reconstruct_on_start);
  r.get("publish_particles", &o.publish_particles);
  r.get("publish_markers", &o.publish_markers);
  r.get("marker_surfaces", &o.markers.surfaces);
  r.get("marker_particles", &o.markers.particles);
  r.get("marker_obstacles", &o.markers.obstacles);
  r.get("marker_labels", &o.markers.labels);
  r.get("marker_obstacle_labels", &o.markers.obstacle_labels);
  r.get("marker_targets", &o.markers.targets);
  r.get("marker_target_alpha", &o.markers.target_alpha);
  r.get("marker_organ_obstacle_alpha", &o.markers.organ_obstacle_alpha);
  r.get("marker_surface_alpha", &o.markers.surface_alpha);
  r.get("marker_obstacle_alpha", &o.markers.obstacle_alpha);
  r.get("marker_particle_scale", &o.markers.particle_scale);
  r.get("marker_label_height", &o.markers.label_height);
  r.get("marker_surface_resolution", &o.markers.surface_resolution);
  r.get("marker_obstacle_resolution", &o.markers.obstacle_resolution);
  r.get("marker_max_triangles", &o.markers.max_triangles);
  r.get("allowed_mesh_dirs", &o.allowed_mesh_dirs);
  r.get("extra_mesh_formats", &o.extra_mesh_formats);
  r.get("allowed_model_dirs", &o.allowed_model_dirs);
  r.get("max_file_bytes", &o.max_file_bytes);
  r.get("max_request_vertices", &o.max_request_vertices);
  r.get("max_request_triangles", &o.max_request_triangles);
  r.get("max_particles", &o.max_particles);
  r.get("follow_tf", &o.follow_tf);
  r.get("test_hold_reconstructions", &o.test_hold_reconstructions);
  r.get("max_respiration_rate", &o.max_respiration_rate);
  r.get("max_reconstruction_seconds", &o.max_reconstruction_seconds);
  r.get("max_volume_change_factor", &o.max_volume_change_factor);
  r.get("recover_after_refused_steps", &o.recover_after_refused_steps);
  r.get("new_organ_overlap_check", &o.new_organ_overlap_check);
  r.get("new_organ_relax_sweeps", &o.new_organ_relax_sweeps);
  r.get("new_organ_overlap_tolerance", &o.new_organ_overlap_tolerance);
  r.get("new_organ_max_shift", &o.new_organ_max_shift);
  r.get("new_organ_max_overlap_fraction", &o.new_organ_max_overlap_fraction);
  try {
    o.validate();
  } catch (const core::ConfigError& e) {
    throw core::ConfigError(std::string(e.what()) + " (in namespace " + pnh.getNamespace() + ")");
  }
  return o;
}

}  // namespace particle_organ_model_ros
