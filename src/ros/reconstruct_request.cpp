#include "particle_organ_model/ros/reconstruct_request.hpp"

#include <algorithm>
#include <memory>

#include "particle_organ_model/core/errors.hpp"
#include "particle_organ_model/core/implicit_spec.hpp"
#include "particle_organ_model/core/layers.hpp"
#include "particle_organ_model/core/mesh_boundary.hpp"
#include "particle_organ_model/core/mesh_io.hpp"

namespace particle_organ_model_ros {
namespace {

bool endsWith(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  std::string tail = s.substr(s.size() - suffix.size());
  std::transform(tail.begin(), tail.end(), tail.begin(), ::tolower);
  return tail == suffix;
}

core::LengthUnit unitsOf(const std::string& requested, double configured_metres_per_unit) {
  if (!requested.empty()) return core::parseLengthUnit(requested);
  if (configured_metres_per_unit == 1.0) return core::LengthUnit::kMetre;
  if (configured_metres_per_unit == 0.01) return core::LengthUnit::kCentimetre;
  return core::LengthUnit::kMillimetre;
}

core::BoundaryPtr meshFileBoundary(const std::string& path, core::LengthUnit units,
                                   const core::Isometry3& transform, const ReconstructRequest& r) {
  core::MeshLoadOptions lo;
  lo.read.units = units;
  lo.read.max_file_bytes = r.max_file_bytes;
  lo.read.max_triangles = r.max_triangles;
  lo.transform = transform;
  return core::MeshBoundary::load(path, lo);
}

core::BoundaryPtr boundaryOf(const ReconstructRequest& r, const core::OrganConfig& config) {
  if (r.has_mesh) {
    if (r.mesh.triangles.size() > r.max_triangles) {
      throw core::LimitExceeded("mesh has " + std::to_string(r.mesh.triangles.size()) +
                                " triangles, above the limit of " +
                                std::to_string(r.max_triangles));
    }
    return std::make_shared<core::MeshBoundary>(r.mesh, r.organ);
  }
  if (!r.file.empty()) {
    if (endsWith(r.file, ".dcm") || !r.roi.empty()) {
      throw core::InvalidArgument("RTSTRUCT input ('" + r.file +
                                  "') is not supported by this build of the node yet");
    }
    // A file given on the service is in the patient frame already: no
    // configured pose.
    return meshFileBoundary(r.file, unitsOf(r.units, 0.001), core::Isometry3::Identity(), r);
  }
  // No boundary in the request: the organ's configured one (e.g. to change the
  // precision).
  if (!config.mesh_file.empty()) {
    return meshFileBoundary(config.mesh_file, unitsOf(r.units, config.mesh_units), config.pose, r);
  }
  if (!config.shape.empty()) {
    // The organ's pose places the shape (whose spec may carry its own centre and axis).
    const core::ImplicitShapePtr shape = core::parseShape(config.shape);
    return shape->withPose(config.pose * shape->pose());
  }
  throw core::InvalidArgument("organ '" + r.organ +
                              "' has no configured mesh or shape: give 'mesh' or 'mesh_uri'");
}

}  // namespace

core::ReconstructionOptions reconstructionOptionsFor(const core::OrganConfig& config,
                                                     const ReconstructRequest& request) {
  core::ReconstructionOptions o;
  o.seed = config.seed;
  o.max_particles = request.max_particles;
  // The configured skin (outermost layer) radius is the precision; the layers
  // themselves are derived by the reconstruction from it and the organ's depth
  // unless overridden.
  if (!config.layers.empty() && config.layers.back().radius > 0.0) {
    o.precision = config.layers.back().radius;
  }
  if (request.precision > 0.0) o.precision = request.precision;
  if (!request.layers_yaml.empty()) {
    o.layers = core::parseLayersYaml(request.layers_yaml, "layers_yaml of organ " + request.organ);
  }
  o.validate();
  return o;
}

core::OrganReconstruction runReconstruction(const ReconstructRequest& request,
                                            const core::OrganConfig& config,
                                            const core::ReconstructionCallback& progress) {
  const core::ReconstructionOptions options = reconstructionOptionsFor(config, request);
  const core::BoundaryPtr boundary = boundaryOf(request, config);
  core::OrganReconstruction rec = core::reconstruct(boundary, options, progress);
  if (!request.units.empty()) rec.units = request.units;
  return rec;
}

}  // namespace particle_organ_model_ros
