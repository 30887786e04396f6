/// @file markers.hpp
/// Building the rviz markers of ~markers from the core's state: per organ (namespace
/// "organ/<name>") one TRIANGLE_LIST of its deformed surface, one SPHERE_LIST per layer coloured by
/// layer, and a text label; obstacles (namespace "obstacles") as TRIANGLE_LISTs with labels.
#pragma once

#include <std_msgs/ColorRGBA.h>
#include <std_msgs/Header.h>
#include <visualization_msgs/MarkerArray.h>

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/engine/particle_set.hpp"

namespace particle_organ_model_ros {

namespace core = ::particle_organ_model::core;

/// Marker ids inside an organ's namespace.
constexpr int kSurfaceMarkerId = 0;
constexpr int kLabelMarkerId = 1;
constexpr int kLayerMarkerIdBase = 10;  ///< layer l has id kLayerMarkerIdBase + l

/// What to draw and how.
struct MarkerOptions {
  bool surfaces = true;
  bool particles = true;
  bool obstacles = true;
  bool labels = true;
  double surface_alpha = 0.45;   ///< [1] opacity of organ surfaces
  double obstacle_alpha = 0.25;  ///< [1] opacity of obstacles
  double particle_scale = 1.0;   ///< [1] sphere diameter = 2 * radius * particle_scale
  double label_height = 0.02;    ///< [m] text height

  /// @throw core::ConfigError naming the field when a value is out of range.
  void validate() const;
};

/// Colour of layer `layer` (0 = nucleus: red, 1 = derm: green, 2 = skin: blue, then a palette).
std_msgs::ColorRGBA layerColor(int layer);
/// Colour of a layer by its name ("nucleus", "derm", "skin": as above, whatever their index);
/// other names by index.
std_msgs::ColorRGBA layerColor(const std::string& name, int layer);
/// Colour of organ `index` (the surface colour), alpha 1.
std_msgs::ColorRGBA organColor(int index);

/// Everything the markers show, copied from the World under its lock.
struct MarkerInput {
  std::vector<std::string> organ_names;  ///< index = particle organ tag
  /// Per organ index, its layer names (index = particle layer tag); may be empty.
  std::vector<std::vector<std::string>> layer_names;
  const core::ParticleSet* particles = nullptr;
  const std::vector<core::NamedMesh>* surfaces = nullptr;
  const std::vector<core::ObstacleView>* obstacles = nullptr;
  const std::vector<core::OrganMetrics>* metrics = nullptr;  ///< for label positions (optional)
  /// Per organ index (may be shorter or empty), the surface's display colour, RGB in [0, 1]
  /// (empty optional: organColor(index)), and opacity in [0, 1] (negative: options.surface_alpha),
  /// from the scene's organs[].surface.color / alpha.
  std::vector<std::optional<core::Vec3>> surface_colors;
  std::vector<double> surface_alphas;
  /// Per organ index (may be shorter): false hides its particles
  /// (organs[].surface.particle_markers).
  std::vector<bool> particle_markers;
};

/// All markers of the current state. Every marker carries `header`; namespaces as in the file
/// comment. Layers without particles produce no marker. When `delete_all_first` is set, the array
/// starts with a DELETEALL marker (sent after ~reset or when the organ set changes).
/// @throw core::NumericalError when a position is NaN/Inf (nothing is published then).
visualization_msgs::MarkerArray buildMarkers(const MarkerInput& input,
                                             const std_msgs::Header& header,
                                             const MarkerOptions& options, bool delete_all_first);

/// A single DELETEALL marker.
visualization_msgs::Marker deleteAllMarker(const std_msgs::Header& header);

}  // namespace particle_organ_model_ros
