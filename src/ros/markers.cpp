#include "particle_organ_model/ros/markers.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <unordered_map>
#include <unordered_set>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/ros/constants.hpp"

namespace particle_organ_model_ros {
namespace {

std_msgs::ColorRGBA rgba(float r, float g, float b, float a = 1.0f) {
  std_msgs::ColorRGBA c;
  c.r = r;
  c.g = g;
  c.b = b;
  c.a = a;
  return c;
}

geometry_msgs::Point point(const core::Vec3& v, const char* what) {
  if (!v.allFinite()) throw core::NumericalError(std::string(what) + " position is not finite");
  geometry_msgs::Point p;
  p.x = v.x();
  p.y = v.y();
  p.z = v.z();
  return p;
}

visualization_msgs::Marker baseMarker(const std_msgs::Header& header, const std::string& ns, int id,
                                      int type) {
  visualization_msgs::Marker m;
  m.header = header;
  m.ns = ns;
  m.id = id;
  m.type = type;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = 1.0;
  m.frame_locked = false;
  return m;
}

std::size_t maxTriangles(const MarkerOptions& o) {
  return static_cast<std::size_t>(std::max<std::int64_t>(o.max_triangles, 0));
}

/// The triangles `triangles` over the vertices of `mesh` (the mesh's own, or a clustered copy's).
visualization_msgs::Marker triangleList(const std_msgs::Header& header, const std::string& ns,
                                        int id, const core::TriangleMesh& mesh,
                                        const std::vector<core::Triangle>& triangles,
                                        const std_msgs::ColorRGBA& color, const char* what) {
  visualization_msgs::Marker m =
      baseMarker(header, ns, id, visualization_msgs::Marker::TRIANGLE_LIST);
  m.color = color;
  const std::size_t n = mesh.vertices.size();
  for (const core::Triangle& t : triangles) {
    for (int k = 0; k < 3; ++k) {
      if (static_cast<std::size_t>(t[k]) >= n)
        throw core::InvalidArgument(std::string(what) + " index out of range");
    }
  }
  // rviz lights a triangle by the normal of its winding: an inside-out mesh (negative enclosed
  // volume) is drawn with the winding reversed so that its outside is lit.
  double six_volume = 0.0;
  for (const core::Triangle& t : triangles) {
    six_volume += mesh.vertices[t[0]].dot(mesh.vertices[t[1]].cross(mesh.vertices[t[2]]));
  }
  const int order[2][3] = {{0, 1, 2}, {0, 2, 1}};
  const int* o = order[six_volume < 0.0 ? 1 : 0];
  m.points.reserve(3 * triangles.size());
  for (const core::Triangle& t : triangles) {
    for (int k = 0; k < 3; ++k) m.points.push_back(point(mesh.vertices[t[o[k]]], what));
  }
  return m;
}

/// The marker of a surface or obstacle mesh: its clustered copy at `cell` [m] when cell > 0 and
/// the mesh has more than kMinTrianglesToCluster triangles, else the mesh itself.
visualization_msgs::Marker meshMarker(const std_msgs::Header& header, const std::string& ns, int id,
                                      const core::TriangleMesh& mesh, double cell,
                                      std::size_t max_triangles, DisplayMeshCache* cache,
                                      const std_msgs::ColorRGBA& color, const char* what) {
  if (cell > 0.0 && mesh.triangles.size() > kMinTrianglesToCluster) {
    std::shared_ptr<const ClusteredMesh> c;
    if (cache) {
      c = cache->get(ns + "#" + std::to_string(id), mesh, cell, max_triangles);
    } else {
      c = std::make_shared<const ClusteredMesh>(clusterMesh(mesh, cell, max_triangles));
    }
    return triangleList(header, ns, id, mesh, c->triangles, color, what);
  }
  return triangleList(header, ns, id, mesh, mesh.triangles, color, what);
}

visualization_msgs::Marker label(const std_msgs::Header& header, const std::string& ns, int id,
                                 const std::string& text, const core::Vec3& where, double height) {
  visualization_msgs::Marker m =
      baseMarker(header, ns, id, visualization_msgs::Marker::TEXT_VIEW_FACING);
  m.text = text;
  m.pose.position = point(where, "label");
  m.scale.x = m.scale.y = m.scale.z = height;
  m.color = rgba(1.0f, 1.0f, 1.0f, 1.0f);
  return m;
}

/// Something labelled in the columns: its vertices (or one point) and where its label goes.
struct LabelItem {
  static constexpr std::size_t kNoSlot = std::numeric_limits<std::size_t>::max();
  std::string ns;
  int id = kLabelMarkerId;
  std::string text;
  const std::vector<core::Vec3>* vertices = nullptr;  ///< when drawn as a mesh
  core::Vec3 point = core::Vec3::Zero();              ///< else this point
  bool have_point = false;
  std::size_t slot = kNoSlot;  ///< an obstacle's: index in the obstacle markers
};

struct PlacedLabel {
  core::Vec3 text;          ///< centre of the text
  core::Vec3 leader_start;  ///< the leader's end at the text
  core::Vec3 anchor;        ///< the leader's end on the organ
};

core::Aabb itemBounds(const LabelItem& item) {
  core::Aabb box;
  if (item.vertices) {
    for (const auto& v : *item.vertices) box.extend(v);
  } else {
    box.extend(item.point);
  }
  return box;
}

/// The two-column layout of the file comment of markers.hpp, for text height h [m].
std::vector<PlacedLabel> layoutLabels(const std::vector<LabelItem>& items, double h) {
  std::vector<core::Aabb> boxes;
  core::Aabb all;
  for (const auto& item : items) {
    boxes.push_back(itemBounds(item));
    all.extend(boxes.back());
  }
  const double mid = all.center().x();
  const double gap = 2.0 * h;
  std::vector<PlacedLabel> out(items.size());
  std::vector<std::size_t> column[2];  // 0: the -x side, 1: the +x side
  // Sides: by the centre's side of `mid`; what lies within a label height of it (the body, the
  // spine) goes, in item order, to the column with fewer labels (the +x one on ties), so that a
  // label does not hop from column to column as the organs move about the middle.
  std::vector<int> sides(items.size(), -1);
  for (std::size_t i = 0; i < items.size(); ++i) {
    const double dx = boxes[i].center().x() - mid;
    if (std::abs(dx) >= h) sides[i] = dx < 0.0 ? 0 : 1;
  }
  std::size_t count[2] = {0, 0};
  for (int side : sides) {
    if (side >= 0) ++count[side];
  }
  for (int& side : sides) {
    if (side < 0) side = count[0] < count[1] ? 0 : 1, ++count[side];
  }
  for (std::size_t i = 0; i < items.size(); ++i) {
    const int side = sides[i];
    column[side].push_back(i);
    // The anchor: of the vertices within half a label height of the farthest out on this side,
    // the one nearest the box's mid-height (the lowest index on ties): a lung's costal surface
    // at mid-height rather than a corner.
    core::Vec3 anchor = boxes[i].center();
    if (items[i].vertices) {
      const double sign = side == 0 ? -1.0 : 1.0;
      double extreme = -std::numeric_limits<double>::infinity();
      for (const auto& v : *items[i].vertices) extreme = std::max(extreme, sign * v.x());
      double best = std::numeric_limits<double>::infinity();
      for (const auto& v : *items[i].vertices) {
        if (sign * v.x() < extreme - 0.5 * h) continue;
        const double dz = std::abs(v.z() - boxes[i].center().z());
        if (dz < best) {
          best = dz;
          anchor = v;
        }
      }
    }
    out[i].anchor = anchor;
  }
  for (int side = 0; side < 2; ++side) {
    std::vector<std::size_t>& c = column[side];
    // Highest anchor first; each label at its anchor's height, or lower to keep the spacing.
    std::stable_sort(c.begin(), c.end(), [&](std::size_t a, std::size_t b) {
      return out[a].anchor.z() > out[b].anchor.z();
    });
    double z_prev = std::numeric_limits<double>::infinity();
    for (std::size_t i : c) {
      const double z = std::min(out[i].anchor.z(), z_prev - kLabelSpacing * h);
      z_prev = z;
      const double half_width =
          0.5 * kLabelCharWidth * h * static_cast<double>(items[i].text.size());
      const double edge = side == 0 ? all.min.x() - gap : all.max.x() + gap;
      const double sign = side == 0 ? -1.0 : 1.0;
      out[i].text = core::Vec3(edge + sign * half_width, all.min.y(), z);
      out[i].leader_start = core::Vec3(edge - sign * 0.5 * h, all.min.y(), z);
    }
  }
  return out;
}

}  // namespace

namespace {

ClusteredMesh clusterOnce(const core::TriangleMesh& mesh, double cell) {
  if (!(std::isfinite(cell) && cell > 0.0)) {
    throw core::InvalidArgument("clusterMesh: cell must be finite and > 0 m, got " +
                                std::to_string(cell));
  }
  const std::size_t n = mesh.vertices.size();
  for (const core::Triangle& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      if (t[k] < 0 || static_cast<std::size_t>(t[k]) >= n)
        throw core::InvalidArgument("clusterMesh: triangle index out of range");
    }
  }
  ClusteredMesh out;
  out.vertex_count = n;
  out.triangle_count = mesh.triangles.size();
  out.source_triangles = mesh.triangles;
  out.cell = cell;
  if (n == 0) return out;
  core::Aabb box;
  for (const core::Vec3& v : mesh.vertices) {
    if (!v.allFinite()) throw core::NumericalError("clusterMesh: a vertex is not finite");
    box.extend(v);
  }
  const core::Vec3 extent = (box.max - box.min) / cell;
  if (!(extent.maxCoeff() < 2.0e6)) {  // cell keys fit in 21 bits per axis
    throw core::InvalidArgument("clusterMesh: cell " + std::to_string(cell) +
                                " m is too small for the mesh's extent");
  }
  // Cell of every vertex; per cell the sum of its vertices.
  std::vector<std::size_t> cluster_of(n);
  std::unordered_map<std::uint64_t, std::size_t> cluster_index;
  std::vector<core::Vec3> sum;
  std::vector<int> count;
  for (std::size_t i = 0; i < n; ++i) {
    const core::Vec3 q = (mesh.vertices[i] - box.min) / cell;
    const auto ix = static_cast<std::uint64_t>(std::floor(q.x()));
    const auto iy = static_cast<std::uint64_t>(std::floor(q.y()));
    const auto iz = static_cast<std::uint64_t>(std::floor(q.z()));
    const std::uint64_t key = (ix << 42) | (iy << 21) | iz;
    auto [it, fresh] = cluster_index.emplace(key, sum.size());
    if (fresh) {
      sum.push_back(core::Vec3::Zero());
      count.push_back(0);
    }
    cluster_of[i] = it->second;
    sum[it->second] += mesh.vertices[i];
    ++count[it->second];
  }
  // Representative: the vertex closest to its cell's mean (the lowest index on ties).
  std::vector<core::Index> rep(sum.size(), -1);
  std::vector<double> best(sum.size(), std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t c = cluster_of[i];
    const double d = (mesh.vertices[i] - sum[c] / count[c]).squaredNorm();
    if (d < best[c]) {
      best[c] = d;
      rep[c] = static_cast<core::Index>(i);
    }
  }
  struct TripleHash {
    std::size_t operator()(const std::array<std::size_t, 3>& s) const {
      return std::hash<std::size_t>()(s[0] * 1000003u ^ s[1] * 998244353u ^ s[2]);
    }
  };
  std::unordered_set<std::array<std::size_t, 3>, TripleHash> seen;
  for (const core::Triangle& t : mesh.triangles) {
    const std::size_t a = cluster_of[static_cast<std::size_t>(t[0])];
    const std::size_t b = cluster_of[static_cast<std::size_t>(t[1])];
    const std::size_t c = cluster_of[static_cast<std::size_t>(t[2])];
    if (a == b || b == c || a == c) continue;
    std::array<std::size_t, 3> s = {a, b, c};
    std::sort(s.begin(), s.end());
    if (!seen.insert(s).second) continue;
    out.triangles.push_back({rep[a], rep[b], rep[c]});
  }
  return out;
}

}  // namespace

ClusteredMesh clusterMesh(const core::TriangleMesh& mesh, double cell, std::size_t max_triangles) {
  ClusteredMesh out = clusterOnce(mesh, cell);
  // Coarser by 1.25 x until the limit holds: at a cell larger than the mesh's extent, at most 8
  // cells remain (and at most 56 triangles), so this ends after a bounded number of tries.
  for (int k = 0; k < 400 && max_triangles > 0 && out.triangles.size() > max_triangles; ++k) {
    out = clusterOnce(mesh, out.cell * 1.25);
  }
  out.requested_cell = cell;
  out.max_triangles = max_triangles;
  return out;
}

std::shared_ptr<const ClusteredMesh> DisplayMeshCache::get(const std::string& key,
                                                           const core::TriangleMesh& mesh,
                                                           double cell, std::size_t max_triangles) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = entries_.find(key);
    if (it != entries_.end()) {
      const ClusteredMesh& c = *it->second;
      // The same triangles, compared as bytes (Triangle is three int32, no padding).
      static_assert(sizeof(core::Triangle) == 3 * sizeof(core::Index), "no padding");
      if (c.vertex_count == mesh.vertices.size() &&
          c.source_triangles.size() == mesh.triangles.size() && c.requested_cell == cell &&
          c.max_triangles == max_triangles &&
          (mesh.triangles.empty() ||
           std::memcmp(c.source_triangles.data(), mesh.triangles.data(),
                       mesh.triangles.size() * sizeof(core::Triangle)) == 0)) {
        return it->second;
      }
    }
  }
  const auto start = std::chrono::steady_clock::now();
  auto made = std::make_shared<const ClusteredMesh>(clusterMesh(mesh, cell, max_triangles));
  DisplayMeshBuild report;
  report.key = key;
  report.triangles_in = mesh.triangles.size();
  report.triangles_out = made->triangles.size();
  report.cell = made->cell;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::lock_guard<std::mutex> lock(mutex_);
  entries_[key] = made;
  ++builds_;
  if (recent_.size() < 256) recent_.push_back(std::move(report));
  return made;
}

std::vector<DisplayMeshBuild> DisplayMeshCache::takeBuilds() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<DisplayMeshBuild> out;
  out.swap(recent_);
  return out;
}

void DisplayMeshCache::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  entries_.clear();
}

std::size_t DisplayMeshCache::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return entries_.size();
}

std::size_t DisplayMeshCache::builds() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return builds_;
}

void MarkerOptions::validate() const {
  auto unit = [](double v, const char* key) {
    if (!(v >= 0.0 && v <= 1.0)) {
      throw core::ConfigError(std::string("marker option '") + key + "' must be in [0, 1]");
    }
  };
  unit(surface_alpha, "surface_alpha");
  unit(obstacle_alpha, "obstacle_alpha");
  unit(target_alpha, "target_alpha");
  unit(organ_obstacle_alpha, "organ_obstacle_alpha");
  if (!(particle_scale > 0.0 && particle_scale <= 10.0)) {
    throw core::ConfigError("marker option 'particle_scale' must be in (0, 10]");
  }
  if (!(label_height > 0.0 && label_height <= 1.0)) {
    throw core::ConfigError("marker option 'label_height' must be in (0, 1] m");
  }
  if (!(surface_resolution >= 0.0 && surface_resolution <= 1.0)) {
    throw core::ConfigError(
        "marker option 'surface_resolution' (~marker_surface_resolution) "
        "must be in [0, 1] m (0: the full surfaces)");
  }
  if (max_triangles < 0 || max_triangles > 100000000) {
    throw core::ConfigError(
        "marker option 'max_triangles' (~marker_max_triangles) must be in "
        "[0, 100000000] (0: no limit), got " +
        std::to_string(max_triangles));
  }
  if (!(obstacle_resolution >= 0.0 && obstacle_resolution <= 1.0)) {
    throw core::ConfigError(
        "marker option 'obstacle_resolution' (~marker_obstacle_resolution) "
        "must be in [0, 1] m (0: the full meshes)");
  }
}

std_msgs::ColorRGBA layerColor(const std::string& name, int layer) {
  if (name == "nucleus") return layerColor(0);
  if (name == "derm") return layerColor(1);
  if (name == "skin") return layerColor(2);
  return layerColor(layer);
}

std_msgs::ColorRGBA layerColor(int layer) {
  // Saturated primaries for the three default layers so that they are easy to tell apart (and to
  // find in a screenshot); further layers from a fixed palette.
  static const std::array<std::array<float, 3>, 6> kPalette = {{{0.90f, 0.10f, 0.10f},
                                                                {0.10f, 0.80f, 0.10f},
                                                                {0.15f, 0.35f, 1.00f},
                                                                {0.95f, 0.85f, 0.10f},
                                                                {0.85f, 0.15f, 0.85f},
                                                                {0.10f, 0.85f, 0.85f}}};
  const auto& c = kPalette[static_cast<std::size_t>(std::abs(layer)) % kPalette.size()];
  return rgba(c[0], c[1], c[2]);
}

std_msgs::ColorRGBA organColor(int index) {
  // Pale, low-saturation tones: translucent over the particles, and never mistaken for a layer
  // colour.
  static const std::array<std::array<float, 3>, 6> kPalette = {{{0.95f, 0.78f, 0.60f},
                                                                {0.85f, 0.85f, 0.55f},
                                                                {0.82f, 0.65f, 0.82f},
                                                                {0.62f, 0.85f, 0.80f},
                                                                {0.92f, 0.65f, 0.65f},
                                                                {0.78f, 0.78f, 0.78f}}};
  const auto& c = kPalette[static_cast<std::size_t>(std::abs(index)) % kPalette.size()];
  return rgba(c[0], c[1], c[2]);
}

namespace {

bool hasWord(const std::string& name, const std::vector<std::string>& words) {
  std::string lower;
  for (char ch : name)
    lower.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(ch))));
  std::size_t start = 0;
  while (start <= lower.size()) {
    std::size_t end = lower.find_first_of("_- .", start);
    if (end == std::string::npos) end = lower.size();
    const std::string word = lower.substr(start, end - start);
    for (const auto& w : words) {
      if (word == w) return true;
    }
    start = end + 1;
  }
  return false;
}

}  // namespace

std::optional<AnatomyStyle> anatomyStyle(const std::string& name) {
  struct Entry {
    std::vector<std::string> words;
    std::array<float, 3> rgb;
    bool organ;
  };
  // Conventional atlas colours; the walls (ribs, diaphragm) are drawn faint.
  static const std::vector<Entry> kTable = {
      {{"tumour", "tumor", "gtv", "ctv", "itv", "ptv", "lesion", "nodule"},
       {1.0f, 0.92f, 0.0f},
       true},
      {{"lung", "lungs"}, {0.96f, 0.62f, 0.68f}, true},
      {{"liver"}, {0.45f, 0.15f, 0.10f}, true},
      {{"heart"}, {0.80f, 0.08f, 0.10f}, true},
      {{"body", "skin"}, {0.93f, 0.80f, 0.70f}, true},
      {{"stomach"}, {0.90f, 0.62f, 0.38f}, true},
      {{"spleen"}, {0.45f, 0.18f, 0.40f}, true},
      {{"kidney", "kidneys"}, {0.55f, 0.20f, 0.18f}, true},
      {{"spine", "vertebra", "vertebrae", "bone"}, {0.92f, 0.90f, 0.80f}, true},
      {{"rib", "ribs", "ribcage", "chest"}, {0.92f, 0.90f, 0.80f}, false},
      {{"diaphragm", "hemidiaphragm"}, {0.70f, 0.32f, 0.30f}, false},
  };
  for (const auto& e : kTable) {
    if (hasWord(name, e.words)) {
      AnatomyStyle s;
      s.color = rgba(e.rgb[0], e.rgb[1], e.rgb[2]);
      s.organ = e.organ;
      return s;
    }
  }
  return std::nullopt;
}

std_msgs::ColorRGBA targetColor() { return anatomyStyle("tumour")->color; }

visualization_msgs::Marker deleteAllMarker(const std_msgs::Header& header) {
  visualization_msgs::Marker m;
  m.header = header;
  m.action = visualization_msgs::Marker::DELETEALL;
  m.pose.orientation.w = 1.0;
  return m;
}

visualization_msgs::MarkerArray buildMarkers(const MarkerInput& input,
                                             const std_msgs::Header& header,
                                             const MarkerOptions& options, bool delete_all_first,
                                             DisplayMeshCache* cache) {
  visualization_msgs::MarkerArray array;
  if (delete_all_first) array.markers.push_back(deleteAllMarker(header));
  const auto& names = input.organ_names;
  auto organName = [&](int index) {
    return (index >= 0 && static_cast<std::size_t>(index) < names.size())
               ? names[static_cast<std::size_t>(index)]
               : "organ" + std::to_string(index);
  };

  // Organs: their surfaces (the config's colour, else the conventional one of the name, else the
  // palette's).
  if (options.surfaces && input.surfaces) {
    for (const auto& s : *input.surfaces) {
      int index = 0;
      for (std::size_t i = 0; i < names.size(); ++i) {
        if (names[i] == s.name) index = static_cast<int>(i);
      }
      const std::optional<AnatomyStyle> style = anatomyStyle(s.name);
      std_msgs::ColorRGBA c = style ? style->color : organColor(index);
      c.a = static_cast<float>(options.surface_alpha);
      const auto k = static_cast<std::size_t>(index);
      if (k < input.surface_colors.size() && input.surface_colors[k]) {
        const core::Vec3& rgb = *input.surface_colors[k];
        c.r = static_cast<float>(rgb.x());
        c.g = static_cast<float>(rgb.y());
        c.b = static_cast<float>(rgb.z());
      }
      if (k < input.surface_alphas.size() && input.surface_alphas[k] >= 0.0) {
        c.a = static_cast<float>(input.surface_alphas[k]);
      }
      array.markers.push_back(meshMarker(header, kOrganMarkerNamespacePrefix + s.name,
                                         kSurfaceMarkerId, s.mesh, options.surface_resolution,
                                         maxTriangles(options), cache, c, "surface vertex"));
    }
  }

  if (options.particles && input.particles) {
    // One SPHERE_LIST per (organ, layer); the sphere size is the layer's mean diameter.
    struct Group {
      visualization_msgs::Marker marker;
      double radius_sum = 0.0;
    };
    std::map<std::pair<int, int>, Group> groups;
    const core::ParticleSet& p = *input.particles;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const auto organ_index = static_cast<std::size_t>(std::max(p.organ[i], 0));
      if (organ_index < input.particle_markers.size() && !input.particle_markers[organ_index])
        continue;
      const std::pair<int, int> key(p.organ[i], p.layer[i]);
      auto it = groups.find(key);
      if (it == groups.end()) {
        Group g;
        g.marker =
            baseMarker(header, kOrganMarkerNamespacePrefix + organName(key.first),
                       kLayerMarkerIdBase + key.second, visualization_msgs::Marker::SPHERE_LIST);
        const std::size_t organ = static_cast<std::size_t>(std::max(key.first, 0));
        const std::size_t layer = static_cast<std::size_t>(std::max(key.second, 0));
        const bool named =
            organ < input.layer_names.size() && layer < input.layer_names[organ].size();
        g.marker.color = layerColor(named ? input.layer_names[organ][layer] : "", key.second);
        it = groups.emplace(key, std::move(g)).first;
      }
      it->second.marker.points.push_back(point(p.position[i], "particle"));
      it->second.radius_sum += p.radius[i];
    }
    for (auto& [key, g] : groups) {
      const double mean_r = g.radius_sum / static_cast<double>(g.marker.points.size());
      if (!std::isfinite(mean_r)) throw core::NumericalError("particle radius is not finite");
      g.marker.scale.x = g.marker.scale.y = g.marker.scale.z =
          2.0 * mean_r * options.particle_scale;
      array.markers.push_back(std::move(g.marker));
    }
  }

  // What gets a label in the columns: every organ, every obstacle named as an organ, every zone
  // target drawn.
  std::vector<LabelItem> items;
  if (options.labels) {
    for (std::size_t i = 0; i < names.size(); ++i) {
      LabelItem item;
      item.ns = kOrganMarkerNamespacePrefix + names[i];
      item.id = kLabelMarkerId;
      item.text = names[i];
      if (input.surfaces) {
        for (const auto& s : *input.surfaces) {
          if (s.name == names[i] && !s.mesh.vertices.empty()) item.vertices = &s.mesh.vertices;
        }
      }
      if (!item.vertices && input.metrics) {
        for (const auto& m : *input.metrics) {
          if (m.name == names[i] && m.particles > 0) {
            item.point = m.centroid;
            item.have_point = true;
          }
        }
      }
      if (item.vertices || item.have_point) items.push_back(std::move(item));
    }
  }
  const bool draw_targets = options.targets && input.targets;
  if (draw_targets) {
    for (const auto& t : *input.targets) {
      if (!t.has_surface || t.surface.triangles.empty()) continue;
      std_msgs::ColorRGBA c = targetColor();
      c.a = static_cast<float>(options.target_alpha);
      // A target is small and the one thing to see sharply: drawn whole within the limit.
      const bool whole =
          maxTriangles(options) == 0 || t.surface.triangles.size() <= maxTriangles(options);
      array.markers.push_back(meshMarker(header, kTargetMarkerNamespacePrefix + t.name,
                                         kSurfaceMarkerId, t.surface,
                                         whole ? 0.0 : options.surface_resolution,
                                         maxTriangles(options), cache, c, "target vertex"));
      if (options.labels) {
        LabelItem item;
        item.ns = kTargetMarkerNamespacePrefix + t.name;
        item.id = kLabelMarkerId;
        item.text = t.name;
        item.vertices = &t.surface.vertices;
        items.push_back(std::move(item));
      }
    }
  }
  // Obstacle k: mesh 2k, label 2k + 1; an obstacle named as an organ is drawn as one.
  std::vector<visualization_msgs::Marker> obstacle_markers;
  if (options.obstacles && input.obstacles) {
    int id = 0;
    for (const auto& o : *input.obstacles) {
      const std::optional<AnatomyStyle> style = anatomyStyle(o.name);
      const bool organ = style && style->organ;
      std_msgs::ColorRGBA c = style ? style->color : rgba(0.7f, 0.7f, 0.7f);
      c.a = static_cast<float>(organ ? options.organ_obstacle_alpha : options.obstacle_alpha);
      if (!o.mesh.triangles.empty()) {
        obstacle_markers.push_back(meshMarker(header, kObstacleMarkerNamespace, id, o.mesh,
                                              options.obstacle_resolution, maxTriangles(options),
                                              cache, c, "obstacle vertex"));
      }
      ++id;
      if (options.labels && organ) {
        LabelItem item;
        item.ns = kObstacleMarkerNamespace;
        item.id = id;
        item.text = o.name;
        if (!o.mesh.vertices.empty()) {
          item.vertices = &o.mesh.vertices;
        } else {
          item.point = o.pose.translation();
          item.have_point = true;
        }
        item.slot = obstacle_markers.size();  // its label goes right after its mesh
        items.push_back(std::move(item));
        obstacle_markers.emplace_back();  // the slot, filled below
      } else if (options.labels && options.obstacle_labels) {
        obstacle_markers.push_back(label(header, kObstacleMarkerNamespace, id, o.name,
                                         o.pose.translation(), options.label_height));
      }
      ++id;
    }
  }
  if (!items.empty()) {
    const std::vector<PlacedLabel> placed = layoutLabels(items, options.label_height);
    visualization_msgs::Marker leaders =
        baseMarker(header, kLabelMarkerNamespace, 0, visualization_msgs::Marker::LINE_LIST);
    leaders.scale.x = leaders.scale.y = leaders.scale.z = 0.08 * options.label_height;
    leaders.color = rgba(1.0f, 1.0f, 1.0f, 0.6f);
    for (std::size_t i = 0; i < items.size(); ++i) {
      visualization_msgs::Marker m = label(header, items[i].ns, items[i].id, items[i].text,
                                           placed[i].text, options.label_height);
      if (items[i].slot != LabelItem::kNoSlot) {
        obstacle_markers[items[i].slot] = std::move(m);
      } else {
        array.markers.push_back(std::move(m));
      }
      leaders.points.push_back(point(placed[i].leader_start, "label"));
      leaders.points.push_back(point(placed[i].anchor, "label"));
    }
    for (auto& m : obstacle_markers) array.markers.push_back(std::move(m));
    array.markers.push_back(std::move(leaders));
  } else {
    for (auto& m : obstacle_markers) array.markers.push_back(std::move(m));
  }
  return array;
}

}  // namespace particle_organ_model_ros
