/// @file reconstruct_request.hpp
/// The work of ~reconstruct that runs without the World lock: build the boundary named by the
/// request (a mesh from the message, a mesh file, an RTSTRUCT ROI, or the organ's configured
/// boundary) and fill it with the organ's recipe (buildOrganModel(), organ_builder.hpp: the same
/// function the World builds its organs with at start-up, so a request without overrides gives
/// the start-up model bitwise). No ROS calls, no World.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/recon/organ_builder.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"

namespace particle_organ_model {
namespace core {

/// A validated ~reconstruct request (paths already resolved by
/// resolveAllowedPath).
struct ReconstructRequest {
  std::string organ;
  bool has_mesh = false;
  core::TriangleMesh mesh;  ///< [m], patient frame (when has_mesh)
  std::string file;         ///< canonical path of a mesh file or RTSTRUCT ("" = none)
  std::string roi;          ///< ROI name in an RTSTRUCT
  /// Units of `file` or `mesh` (none: for a file the organ's configured units, mm by default;
  /// a mesh message is in m).
  std::optional<core::LengthUnit> units;
  double precision = 0.0;   ///< [m] skin radius of the default layers; 0 = the organ's layers
  std::string layers_yaml;  ///< layer overrides (core/recon/layers.hpp format); "" = configured
  int threads = 1;          ///< worker threads of a reconstruction (the scene's integrator.threads)
  std::uint64_t max_file_bytes = 256ull << 20;
  std::size_t max_triangles = 4000000;
  std::vector<std::string> extra_mesh_formats;  ///< MeshReadOptions::extra_formats of `file`
  std::size_t max_particles = 2000000;
  /// A boundary given with the request (mesh or file) whose volume differs from the organ's
  /// configured boundary's by more than this factor, either way, is refused (InvalidArgument)
  /// unless `volume_change_intended`. 0 = no check.
  double max_volume_change_factor = 0.0;
  bool volume_change_intended = false;
};

/// Builds the boundary, checks that a requested one has a plausible organ size
/// (core/recon/plausibility.hpp: a file in the wrong units is refused) and a volume within
/// max_volume_change_factor of the configured one, and fills it with the organ's recipe: its fill
/// mode (lattice or reconstruct), seed and density, with the request's boundary, units, precision
/// and layers as overrides (requestOverrides()).
/// @param warnings when not null, receives the mesh validation's warnings (open, inside-out,
///        duplicate or degenerate faces repaired)
/// @param config the organ's entry in the patient config
/// @throw core::Error (MeshDefect, ParseError, NotFound for a missing ROI, InvalidArgument for a
///        precision that does not fit the organ, LimitExceeded, ...) naming the defect.
core::OrganReconstruction runReconstruction(const ReconstructRequest& request,
                                            const core::OrganConfig& config,
                                            const core::ReconstructionCallback& progress = {},
                                            std::vector<std::string>* warnings = nullptr);

/// The overrides of the organ's recipe that a request makes: its boundary (null when the request
/// names none), the units it was read in, its precision and its parsed layers_yaml.
/// @throw as runReconstruction() for the boundary, ConfigError / ParseError for bad layers_yaml.
core::OrganOverrides requestOverrides(const ReconstructRequest& request,
                                      const core::OrganConfig& config,
                                      std::vector<std::string>* warnings = nullptr);

}  // namespace core
}  // namespace particle_organ_model
