#include "particle_organ_model/core/recon/reconstruct_request.hpp"

#include <algorithm>
#include <memory>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"
#include "particle_organ_model/core/mesh/mesh_io.hpp"
#include "particle_organ_model/core/recon/layers.hpp"
#include "particle_organ_model/core/recon/organ_builder.hpp"
#include "particle_organ_model/core/recon/plausibility.hpp"
#include "particle_organ_model/core/shapes/contour_stack.hpp"
#include "particle_organ_model/core/shapes/rtstruct.hpp"

namespace particle_organ_model {
namespace core {
namespace {

bool endsWith(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  std::string tail = s.substr(s.size() - suffix.size());
  std::transform(tail.begin(), tail.end(), tail.begin(), ::tolower);
  return tail == suffix;
}

core::BoundaryPtr boundaryOf(const ReconstructRequest& r, const core::OrganConfig& config,
                             std::vector<std::string>* warnings) {
  if (r.has_mesh) {
    if (r.mesh.triangles.size() > r.max_triangles) {
      throw core::LimitExceeded("mesh has " + std::to_string(r.mesh.triangles.size()) +
                                " triangles, above the limit of " +
                                std::to_string(r.max_triangles));
    }
    auto b = std::make_shared<core::MeshBoundary>(r.mesh, r.organ);
    *warnings = b->report().warnings;
    return b;
  }
  if (!r.file.empty()) {
    // A file given on the service is in the patient frame already: no configured pose.
    if (!r.roi.empty() || endsWith(r.file, ".dcm") || core::looksLikeDicom(r.file)) {
      if (r.roi.empty()) {
        throw core::InvalidArgument("'" + r.file + "' is a DICOM file: give the ROI name ('roi')");
      }
      const core::RtStructRoi roi = core::readRtStructRoi(r.file, r.roi);
      return std::make_shared<core::ContourBoundary>(core::contourStackFromRoi(roi));
    }
    core::MeshLoadOptions lo;
    lo.read.units =
        r.units.empty() ? core::LengthUnit::kMillimetre : core::parseLengthUnit(r.units);
    lo.read.max_file_bytes = r.max_file_bytes;
    lo.read.max_triangles = r.max_triangles;
    auto b = core::MeshBoundary::load(r.file, lo);
    *warnings = b->report().warnings;
    return b;
  }
  // No boundary in the request: the organ's configured one (e.g. to change the precision).
  return core::makeOrganBoundary(config);
}

/// A requested boundary far from the organ's configured size (the open tetrahedron sent as a
/// liver encloses 1/80 of it) is refused unless the request says it is meant.
void checkVolumeChange(const ReconstructRequest& r, const core::OrganConfig& config,
                       const core::Boundary& boundary) {
  if (r.max_volume_change_factor <= 0.0 || r.volume_change_intended) return;
  if (!r.has_mesh && r.file.empty()) return;  // the configured boundary itself
  const double reference = core::makeOrganBoundary(config)->volume();
  core::requireSimilarVolume(boundary.volume(), reference, r.max_volume_change_factor,
                             r.has_mesh ? "mesh of organ '" + r.organ + "'" : r.file,
                             "the configured boundary of '" + r.organ + "'");
}

}  // namespace

core::ReconstructionOptions reconstructionOptionsFor(const core::OrganConfig& config,
                                                     const ReconstructRequest& request,
                                                     const core::Boundary& boundary) {
  core::ReconstructionOptions o;
  o.seed = config.seed;
  o.max_particles = request.max_particles;
  if (!request.layers_yaml.empty()) {
    o.layers = core::parseLayersYaml(request.layers_yaml, "layers_yaml of organ " + request.organ);
  } else if (request.precision > 0.0) {
    o.precision = request.precision;  // recon's default layers for this precision
  } else if (!config.layers.empty()) {
    o.layers = core::organLayers(config, boundary);
  } else if (config.precision > 0.0) {
    o.precision = config.precision;
  }
  o.validate();
  return o;
}

core::OrganReconstruction runReconstruction(const ReconstructRequest& request,
                                            const core::OrganConfig& config,
                                            const core::ReconstructionCallback& progress,
                                            std::vector<std::string>* warnings) {
  std::vector<std::string> mesh_warnings;
  const core::BoundaryPtr boundary = boundaryOf(request, config, &mesh_warnings);
  if (warnings) *warnings = mesh_warnings;
  // A boundary given with the request may be in the wrong units (a liver in mm read as m is 197 m
  // across): refused before filling. (The configured boundary is the patient config's own.)
  if (request.has_mesh || !request.file.empty()) {
    core::requirePlausibleOrganSize(
        *boundary, request.has_mesh ? "mesh of organ '" + request.organ + "'" : request.file);
  }
  checkVolumeChange(request, config, *boundary);
  const core::ReconstructionOptions options = reconstructionOptionsFor(config, request, *boundary);
  core::OrganReconstruction rec = core::reconstruct(boundary, options, progress);
  if (!request.units.empty()) rec.units = request.units;
  return rec;
}

}  // namespace core
}  // namespace particle_organ_model
