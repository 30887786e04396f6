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

// The request's boundary (null when it names none) and the units its source was read in.
core::BoundaryPtr boundaryOf(const ReconstructRequest& r, const core::OrganConfig& config,
                             std::vector<std::string>* warnings,
                             std::optional<core::LengthUnit>* units) {
  if (r.has_mesh) {
    if (r.mesh.triangles.size() > r.max_triangles) {
      throw core::LimitExceeded("mesh has " + std::to_string(r.mesh.triangles.size()) +
                                " triangles, above the limit of " +
                                std::to_string(r.max_triangles));
    }
    auto b = std::make_shared<core::MeshBoundary>(r.mesh, r.organ);
    *warnings = b->report().warnings;
    *units = r.units.value_or(core::LengthUnit::kMetre);
    return b;
  }
  if (!r.file.empty()) {
    // A file given on the service is in the patient frame already: no configured pose.
    if (!r.roi.empty() || endsWith(r.file, ".dcm") || core::looksLikeDicom(r.file)) {
      if (r.roi.empty()) {
        throw core::InvalidArgument("'" + r.file + "' is a DICOM file: give the ROI name ('roi')");
      }
      const core::RtStructRoi roi = core::readRtStructRoi(r.file, r.roi);
      *units = core::LengthUnit::kMillimetre;  // DICOM patient coordinates
      return std::make_shared<core::ContourBoundary>(core::contourStackFromRoi(roi));
    }
    *units = r.units.value_or(config.mesh_units);
    core::MeshLoadOptions lo;
    lo.read.units = **units;
    lo.read.max_file_bytes = r.max_file_bytes;
    lo.read.max_triangles = r.max_triangles;
    lo.read.extra_formats = r.extra_mesh_formats;
    auto b = core::MeshBoundary::load(r.file, lo);
    *warnings = b->report().warnings;
    return b;
  }
  return nullptr;  // the organ's configured boundary (e.g. to change the precision)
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

core::OrganOverrides requestOverrides(const ReconstructRequest& request,
                                      const core::OrganConfig& config,
                                      std::vector<std::string>* warnings) {
  std::vector<std::string> mesh_warnings;
  core::OrganOverrides o;
  o.boundary = boundaryOf(request, config, &mesh_warnings, &o.units);
  if (warnings) *warnings = mesh_warnings;
  // A boundary given with the request may be in the wrong units (a liver in mm read as m is 197 m
  // across): refused before filling. (The configured boundary is the patient config's own.)
  if (o.boundary) {
    core::requirePlausibleOrganSize(
        *o.boundary, request.has_mesh ? "mesh of organ '" + request.organ + "'" : request.file);
    checkVolumeChange(request, config, *o.boundary);
  }
  if (!request.layers_yaml.empty()) {
    // The patient config's layer rule, with the organ's density for layers without one.
    const std::string source = "layers_yaml of organ " + request.organ;
    o.layers = core::layersFromConfig(core::parseLayerConfigs(request.layers_yaml, source),
                                      config.density, source);
  } else if (request.precision > 0.0) {
    o.precision = request.precision;
  }
  o.max_particles = request.max_particles;
  return o;
}

core::OrganReconstruction runReconstruction(const ReconstructRequest& request,
                                            const core::OrganConfig& config,
                                            const core::ReconstructionCallback& progress,
                                            std::vector<std::string>* warnings) {
  const core::OrganOverrides overrides = requestOverrides(request, config, warnings);
  return core::buildOrganModel(config, request.threads, overrides, progress);
}

}  // namespace core
}  // namespace particle_organ_model
