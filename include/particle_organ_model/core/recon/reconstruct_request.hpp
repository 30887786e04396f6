/// @file reconstruct_request.hpp
/// The work of ~reconstruct that runs without the World lock: build the
/// boundary named by the request (a mesh from the message, a mesh file, an
/// RTSTRUCT ROI, or the organ's configured boundary) and fill it with layered
/// particles (core/recon/reconstruction.hpp). No ROS calls, no World.
#pragma once

#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/config/scene.hpp"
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
  std::string units;        ///< units of `file` ("" = the organ's configured units, else mm)
  double precision = 0.0;   ///< [m] skin radius; 0 = from the organ's config
  std::string layers_yaml;  ///< layer overrides (core/recon/layers.hpp format); "" =
                            ///< configured
  std::uint64_t max_file_bytes = 256ull << 20;
  std::size_t max_triangles = 4000000;
  std::size_t max_particles = 2000000;
  /// A boundary given with the request (mesh or file) whose volume differs from the organ's
  /// configured boundary's by more than this factor, either way, is refused (InvalidArgument)
  /// unless `volume_change_intended`. 0 = no check.
  double max_volume_change_factor = 0.0;
  bool volume_change_intended = false;
};

/// Builds the boundary, checks that a requested one has a plausible organ size
/// (core/recon/plausibility.hpp: a file in the wrong units is refused) and a volume within
/// max_volume_change_factor of the configured one, and fills it.
/// @param warnings when not null, receives the mesh validation's warnings (open, inside-out,
///        duplicate or degenerate faces repaired)
/// @param config the organ's entry in the patient config (layers, seed, pose,
/// default boundary)
/// @throw core::Error (MeshDefect, ParseError, NotFound for a missing ROI,
/// InvalidArgument for a
///        precision that does not fit the organ, LimitExceeded, ...) naming the
///        defect.
core::OrganReconstruction runReconstruction(const ReconstructRequest& request,
                                            const core::OrganConfig& config,
                                            const core::ReconstructionCallback& progress = {},
                                            std::vector<std::string>* warnings = nullptr);

/// The reconstruction options of an organ of the patient config (layers,
/// precision, seed), with a request's overrides applied.
/// @throw core::ConfigError / ParseError for bad layer overrides.
core::ReconstructionOptions reconstructionOptionsFor(const core::OrganConfig& config,
                                                     const ReconstructRequest& request);

}  // namespace core
}  // namespace particle_organ_model
