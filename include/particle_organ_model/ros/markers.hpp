/// @file markers.hpp
/// Building the rviz markers of ~markers from the core's state: per organ (namespace
/// "organ/<name>") one TRIANGLE_LIST of its deformed surface, one SPHERE_LIST per layer coloured by
/// layer, and a text label; obstacles (namespace "obstacles") as TRIANGLE_LISTs, faint, and
/// labelled only when they are named as an organ (anatomyStyle(): the heart, the stomach, ...)
/// or MarkerOptions::obstacle_labels is set; the deformed surfaces of zone targets (namespace
/// "targets/<name>", the tumour) in a bright colour, whole when within
/// MarkerOptions::max_triangles. Organ surfaces take the patient config's colour, else the
/// conventional colour of their name (anatomyStyle()), else a palette colour. Labels (one per
/// organ, organ-named obstacle and zone target) stand in two columns beside the bounding box of
/// what they label, on its anterior side (-y), the patient's right (-x) column for what lies right
/// of the box's centre (what lies within a label height of the centre goes, in order, to the column
/// with fewer labels, the left (+x) one on ties), each joined to a lateral vertex of its organ (of
/// those within half a label height of the most lateral, the nearest its mid-height) by a
/// leader line (namespace "labels", one LINE_LIST); within a column consecutive labels are at
/// least 1.6 label heights apart in z, so that no two labels overlap.
/// The TRIANGLE_LISTs of large meshes are display copies made coarser by vertex clustering
/// (MarkerOptions::surface_resolution / obstacle_resolution, clusterMesh()); every other output
/// of the node (~surfaces, ~particles, targets) carries the full meshes.
#pragma once

#include <std_msgs/ColorRGBA.h>
#include <std_msgs/Header.h>
#include <visualization_msgs/MarkerArray.h>

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/engine/particle_set.hpp"
#include "particle_organ_model/core/planning/target.hpp"

namespace particle_organ_model_ros {

namespace core = ::particle_organ_model::core;

/// Marker ids inside an organ's namespace.
constexpr int kSurfaceMarkerId = 0;
constexpr int kLabelMarkerId = 1;
constexpr int kLayerMarkerIdBase = 10;  ///< layer l has id kLayerMarkerIdBase + l
/// Obstacle k (in the World's order) has its mesh at id 2k and its label at 2k + 1 of
/// kObstacleMarkerNamespace; a zone target's surface is id kSurfaceMarkerId and its label
/// kLabelMarkerId of "targets/<name>"; the leader lines of all labels are one LINE_LIST, id 0 of
/// kLabelMarkerNamespace.
/// Least z distance between consecutive labels of a column [label heights].
constexpr double kLabelSpacing = 1.6;
/// Width of a label's text assumed by the layout [label heights per character].
constexpr double kLabelCharWidth = 0.6;

/// What to draw and how.
struct MarkerOptions {
  bool surfaces = true;
  bool particles = true;
  bool obstacles = true;
  bool labels = true;
  /// Also label the obstacles not named as an organ (walls, domes, planes), each at its pose's
  /// translation. Off by default: the view labels organs only.
  bool obstacle_labels = false;
  /// Draw the deformed surfaces of the scene's zone targets (the tumour).
  bool targets = true;
  double surface_alpha = 0.45;   ///< [1] opacity of organ surfaces
  double obstacle_alpha = 0.08;  ///< [1] opacity of the other obstacles: faint
  double target_alpha = 1.0;     ///< [1] opacity of zone target surfaces
  /// [1] opacity of the obstacles named as an organ (solid organs such as the heart: opaque, so
  /// that rviz draws them in depth order among themselves)
  double organ_obstacle_alpha = 1.0;
  double particle_scale = 1.0;  ///< [1] sphere diameter = 2 * radius * particle_scale
  double label_height = 0.02;   ///< [m] text height
  /// [m] cell size of the vertex clustering of the organ surfaces drawn (0: the full surface).
  double surface_resolution = 0.008;
  /// [m] cell size of the vertex clustering of the obstacle meshes drawn (0: the full mesh).
  double obstacle_resolution = 0.015;
  /// Most triangles of one clustered mesh drawn (0: no limit): a mesh whose copy at its
  /// resolution has more is clustered at 1.25, 1.25^2, ... x that cell until it has at most this
  /// many (clusterMesh()).
  std::int64_t max_triangles = 6000;

  /// @throw core::ConfigError naming the field when a value is out of range.
  void validate() const;
};

/// Meshes of at most this many triangles are drawn as they are, whatever the resolution (the
/// primitive obstacles' meshes, up to 768 triangles; small meshes whose clustering could merge
/// their corners).
constexpr std::size_t kMinTrianglesToCluster = 1024;

/// A display copy of a mesh by vertex clustering: the cells of a grid of spacing `cell` [m]
/// (from the lower corner of the mesh's bounding box), each represented by the mesh vertex
/// closest to the mean of the cell's vertices; a triangle whose three vertices fall into three
/// different cells becomes the triangle of their representatives (same winding), and triangles
/// over the same three representatives are kept once. Every vertex of the copy is a vertex of the
/// mesh, and every point of the copy is within cell * sqrt(3) of the mesh (a point of a triangle
/// of representatives is that distance at most from the same barycentric point of the original
/// triangle), for the vertex positions it was made from.
struct ClusteredMesh {
  /// The copy's triangles as indices into the original mesh's vertices.
  std::vector<core::Triangle> triangles;
  std::size_t vertex_count = 0;                  ///< of the original mesh
  std::size_t triangle_count = 0;                ///< of the original mesh
  std::vector<core::Triangle> source_triangles;  ///< the original mesh's triangles
  double cell = 0.0;                             ///< [m] the cell used
  double requested_cell = 0.0;                   ///< [m] the cell asked for
  std::size_t max_triangles = 0;                 ///< the limit asked for (0: none)
};

/// The copy at `cell`, or, when it has more than max_triangles triangles (max_triangles > 0), at
/// the smallest cell * 1.25^k (k = 1, 2, ...) whose copy has at most that many.
/// @throw core::InvalidArgument when cell is not finite and > 0 or too small for the mesh's
///        extent (2e6 cells along an axis), or a triangle's index is out of range;
///        core::NumericalError when a vertex is not finite.
ClusteredMesh clusterMesh(const core::TriangleMesh& mesh, double cell,
                          std::size_t max_triangles = 0);

/// The clustered copies of the meshes drawn, kept between frames: a mesh keeps its clustering
/// while its vertex count, its triangles, the cell size and the triangle limit are the same (the
/// clustering is of the positions when it was made; the positions drawn are the current ones).
/// Thread-safe.
/// One clustering made by a DisplayMeshCache.
struct DisplayMeshBuild {
  std::string key;                ///< "<namespace>#<id>" of the marker
  std::size_t triangles_in = 0;   ///< of the mesh
  std::size_t triangles_out = 0;  ///< of the copy drawn
  double cell = 0.0;              ///< [m] the cell used
  double seconds = 0.0;           ///< [s] wall time of the clustering
};

class DisplayMeshCache {
 public:
  /// The clustering for the mesh drawn under `key` (made when absent or stale).
  std::shared_ptr<const ClusteredMesh> get(const std::string& key, const core::TriangleMesh& mesh,
                                           double cell, std::size_t max_triangles = 0);
  void clear();
  std::size_t size() const;
  /// How many clusterings were made (for tests: a mesh that did not change is clustered once).
  std::size_t builds() const;
  /// The clusterings made since the last call (at most 256 kept), for the node's log.
  std::vector<DisplayMeshBuild> takeBuilds();

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<const ClusteredMesh>> entries_;
  std::size_t builds_ = 0;
  std::vector<DisplayMeshBuild> recent_;
};

/// Colour of layer `layer` (0 = nucleus: red, 1 = derm: green, 2 = skin: blue, then a palette).
std_msgs::ColorRGBA layerColor(int layer);
/// Colour of a layer by its name ("nucleus", "derm", "skin": as above, whatever their index);
/// other names by index.
std_msgs::ColorRGBA layerColor(const std::string& name, int layer);
/// Colour of organ `index` (the surface colour), alpha 1.
std_msgs::ColorRGBA organColor(int index);

/// The conventional display colour of an anatomical name, matched by the words of the name
/// (split at '_', '-', ' ', '.', case-insensitive): lung pink, liver dark red-brown, heart red,
/// tumour / tumor / gtv / ctv / itv / ptv / lesion / nodule bright yellow, body / skin skin tone,
/// stomach orange-tan, spleen purple, kidney red-brown, spine / vertebra / bone ivory (these are
/// organs: `organ` true); rib / ribs / ribcage / chest (wall) ivory, diaphragm muscle red (walls,
/// drawn faint: `organ` false). Alpha 1.
struct AnatomyStyle {
  std_msgs::ColorRGBA color;
  bool organ = false;  ///< an organ: an obstacle of this name is drawn and labelled as one
};
std::optional<AnatomyStyle> anatomyStyle(const std::string& name);
/// Colour of zone target surfaces (anatomyStyle("tumour")), alpha 1.
std_msgs::ColorRGBA targetColor();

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
  /// (empty optional: anatomyStyle(name), else organColor(index)), and opacity in [0, 1] (negative:
  /// options.surface_alpha), from the scene's organs[].surface.color / alpha.
  std::vector<std::optional<core::Vec3>> surface_colors;
  std::vector<double> surface_alphas;
  /// Per organ index (may be shorter): false hides its particles
  /// (organs[].surface.particle_markers).
  std::vector<bool> particle_markers;
  /// The scene's targets at this state (optional): zone targets with a surface are drawn.
  const std::vector<core::TargetState>* targets = nullptr;
};

/// All markers of the current state. Every marker carries `header`; namespaces as in the file
/// comment. Layers without particles produce no marker. When `delete_all_first` is set, the array
/// starts with a DELETEALL marker (sent after ~reset or when the organ set changes). A surface or
/// obstacle mesh of more than kMinTrianglesToCluster triangles is drawn as its clusterMesh() at
/// options.surface_resolution / obstacle_resolution (when > 0) with at most options.max_triangles
/// triangles, from `cache` when given (else
/// clustered on every call).
/// @throw core::NumericalError when a position is NaN/Inf (nothing is published then).
visualization_msgs::MarkerArray buildMarkers(const MarkerInput& input,
                                             const std_msgs::Header& header,
                                             const MarkerOptions& options, bool delete_all_first,
                                             DisplayMeshCache* cache = nullptr);

/// A single DELETEALL marker.
visualization_msgs::Marker deleteAllMarker(const std_msgs::Header& header);

}  // namespace particle_organ_model_ros
