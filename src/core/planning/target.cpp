// Planning targets: binding of a zone's rest surface or tracked points to the organ's particles,
// and the deformed surface's volume, centroid and their rates.
#include "particle_organ_model/core/planning/target.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "particle_organ_model/core/anim/world.hpp"
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/geometry/boundary.hpp"
#include "particle_organ_model/core/recon/organ_builder.hpp"

namespace particle_organ_model {
namespace core {

bool TargetState::finite() const {
  if (!centroid.allFinite() || !velocity.allFinite() || !std::isfinite(volume) ||
      !std::isfinite(sim_time) || !std::isfinite(respiration_amplitude) ||
      !std::isfinite(respiration_phase))
    return false;
  for (const Vec3& v : surface.vertices)
    if (!v.allFinite()) return false;
  return true;
}

void TargetTrackerOptions::validate() const {
  if (!(resolution >= 0.0) || !std::isfinite(resolution))
    throw InvalidArgument("TargetTrackerOptions.resolution: must be >= 0 and finite (got " +
                          formatNumber(resolution) + " m)");
}

MeshMoments meshMoments(const TriangleMesh& mesh, const std::vector<Vec3>& velocities) {
  const bool rates = !velocities.empty();
  if (rates && velocities.size() != mesh.vertices.size())
    throw InvalidArgument("meshMoments: " + std::to_string(velocities.size()) + " velocities for " +
                          std::to_string(mesh.vertices.size()) + " vertices");
  MeshMoments m;
  if (mesh.vertices.empty()) return m;
  const Vec3 o = mesh.vertices.front();  // reference point: small lever arms, little cancellation
  double v = 0.0, dv = 0.0;
  Vec3 m1 = Vec3::Zero(), dm1 = Vec3::Zero();
  for (const Triangle& t : mesh.triangles) {
    const Vec3 a = mesh.vertices[t[0]] - o, b = mesh.vertices[t[1]] - o,
               c = mesh.vertices[t[2]] - o;
    const Vec3 bxc = b.cross(c);
    const double vt = a.dot(bxc) / 6.0;
    const Vec3 mt = (a + b + c) / 4.0;
    v += vt;
    m1 += vt * mt;
    if (rates) {
      // Rates of the positions relative to o (which moves with vertex 0).
      const Vec3 da = velocities[t[0]] - velocities.front();
      const Vec3 db = velocities[t[1]] - velocities.front();
      const Vec3 dc = velocities[t[2]] - velocities.front();
      const double dvt = (da.dot(bxc) + a.dot(db.cross(c)) + a.dot(b.cross(dc))) / 6.0;
      dv += dvt;
      dm1 += dvt * mt + vt * (da + db + dc) / 4.0;
    }
  }
  m.volume = v;
  if (v != 0.0) m.centroid = o + m1 / v;
  if (rates) {
    m.volume_rate = dv;
    // c = o + m1 / v: c' = o' + (m1' - (m1 / v) v') / v.
    if (v != 0.0) m.centroid_rate = velocities.front() + (dm1 - (m1 / v) * dv) / v;
  }
  return m;
}

TargetTracker::TargetTracker(const World& world, const TargetTrackerOptions& options)
    : options_(options) {
  options_.validate();
  const SceneConfig& scene = world.scene();
  const std::vector<std::string> organs = world.organNames();
  for (std::size_t i = 0; i < scene.targets.size(); ++i) {
    const TargetConfig& tc = scene.targets[i];
    const std::string key = scene.source + ": targets[" + std::to_string(i) + "]";
    Bound b;
    b.config = tc;
    b.organ = static_cast<int>(std::find(organs.begin(), organs.end(), tc.organ) - organs.begin());
    if (b.organ >= static_cast<int>(organs.size()))
      throw ConfigError(key + ".organ: unknown organ '" + tc.organ + "'");
    const OrganConfig& oc = scene.organs[b.organ];
    if (!tc.zone.empty()) {
      const ZoneConfig* zone = nullptr;
      for (const auto& z : oc.zones)
        if (z.name == tc.zone) zone = &z;
      if (!zone || zone->kind == ZoneConfig::Kind::kLayer)
        throw ConfigError(key + ".zone: organ '" + tc.organ + "' has no zone '" + tc.zone +
                          "' with a surface");
      const BoundaryPtr boundary = makeZoneBoundary(*zone);
      double res = options_.resolution > 0.0 ? options_.resolution : oc.surface.resolution;
      if (!(res > 0.0)) {
        // The smallest particle radius, and at least 20 edges across the zone's smallest
        // extent (a tumour smaller than the organ's particles keeps its shape and volume).
        const Aabb zb = boundary->bounds();
        res = (zb.max - zb.min).minCoeff() / 20.0;
        for (const auto& l : world.organReconstruction(tc.organ).layers)
          res = std::min(res, l.radius);
        if (!(res > 0.0) || !std::isfinite(res)) res = 0.001;
      }
      b.rest_surface = boundary->toMesh(res);
      if (b.rest_surface.triangles.empty())
        throw ConfigError(key + ".zone: zone '" + tc.zone + "' gives an empty surface");
    } else {
      for (std::size_t k = 0; k < tc.tracked_points.size(); ++k) {
        const std::string& n = tc.tracked_points[k];
        const TrackedPointConfig* p = nullptr;
        for (const auto& t : oc.tracked_points)
          if (t.name == n) p = &t;
        if (!p) {
          // A scene-level point belongs to the organ when the World bound it there.
          const auto bound = world.organMetrics(tc.organ).tracked_points;
          for (const auto& t : scene.tracked_points)
            if (t.name == n && bound.count(n)) p = &t;
        }
        if (!p)
          throw ConfigError(key + ".tracked_points[" + std::to_string(k) + "]: point '" + n +
                            "' is not a tracked point inside organ '" + tc.organ + "'");
        b.rest_points.push_back(p->position);
      }
    }
    targets_.push_back(std::move(b));
  }
  bindAll(world);
}

void TargetTracker::bindAll(const World& world) {
  const ParticleSet& ps = world.particles();
  const std::vector<Vec3>& rest = world.restPositions();
  for (Bound& b : targets_) {
    std::vector<Index> candidates;
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (ps.organ[i] == b.organ) candidates.push_back(static_cast<Index>(i));
    if (candidates.empty())
      throw ConfigError(world.scene().source + ": target '" + b.config.name + "': organ '" +
                        b.config.organ + "' has no particles to bind it to");
    const SurfaceConfig& sc = world.scene().organs[b.organ].surface;
    b.binding.bind(b.config.zone.empty() ? b.rest_points : b.rest_surface.vertices, rest,
                   candidates, sc.k, sc.power);
    b.bound_rest.clear();
    for (Index j : b.binding.particles()) b.bound_rest.push_back(rest[j]);
  }
  bound_particles_ = ps.size();
}

bool TargetTracker::sync(const World& world) {
  const ParticleSet& ps = world.particles();
  const std::vector<Vec3>& rest = world.restPositions();
  bool same = ps.size() == bound_particles_;
  for (std::size_t t = 0; t < targets_.size() && same; ++t) {
    const Bound& b = targets_[t];
    const auto& pid = b.binding.particles();
    for (std::size_t j = 0; j < pid.size() && same; ++j)
      same = ps.organ[pid[j]] == b.organ && rest[pid[j]] == b.bound_rest[j];
  }
  if (same) return false;
  bindAll(world);
  return true;
}

std::size_t TargetTracker::index(const std::string& name) const {
  std::string known;
  for (std::size_t i = 0; i < targets_.size(); ++i) {
    if (targets_[i].config.name == name) return i;
    known += (i ? ", " : "") + targets_[i].config.name;
  }
  throw NotFound("unknown target '" + name + "' (targets: " + (known.empty() ? "none" : known) +
                 ")");
}

TargetState TargetTracker::state(const World& world, std::size_t i, bool with_surface) const {
  const Bound& b = targets_.at(i);
  const ParticleSet& ps = world.particles();
  if (ps.size() != bound_particles_)
    throw InvalidArgument("target '" + b.config.name + "': the World's particles changed (" +
                          std::to_string(ps.size()) + " now, " + std::to_string(bound_particles_) +
                          " bound); sync() first");
  const std::vector<Vec3>& rest = world.restPositions();
  TargetState s;
  s.name = b.config.name;
  s.organ = b.config.organ;
  s.sim_time = world.time();
  s.respiration_amplitude = world.respirationAmplitude();
  s.respiration_phase = world.respirationPhase();
  std::vector<Vec3> pts;
  b.binding.deform(ps.position, rest, &pts);
  // Velocities through the same weights: q' = sum_i w_i v_i.
  std::vector<Vec3> vel(pts.size(), Vec3::Zero());
  const auto& off = b.binding.offsets();
  const auto& pid = b.binding.particles();
  const auto& w = b.binding.weights();
  for (std::size_t k = 0; k < pts.size(); ++k)
    for (Index j = off[k]; j < off[k + 1]; ++j) vel[k] += w[j] * ps.velocity[pid[j]];
  if (b.config.zone.empty()) {
    for (std::size_t k = 0; k < pts.size(); ++k) {
      s.centroid += pts[k];
      s.velocity += vel[k];
    }
    s.centroid /= static_cast<double>(pts.size());
    s.velocity /= static_cast<double>(pts.size());
    return s;
  }
  s.has_surface = true;
  TriangleMesh mesh;
  mesh.vertices = std::move(pts);
  mesh.triangles = b.rest_surface.triangles;
  const MeshMoments m = meshMoments(mesh, vel);
  s.volume = m.volume;
  s.centroid = m.centroid;
  s.velocity = m.centroid_rate;
  if (with_surface) s.surface = std::move(mesh);
  return s;
}

std::vector<TargetState> TargetTracker::states(const World& world, bool with_surface) const {
  std::vector<TargetState> out;
  for (std::size_t i = 0; i < targets_.size(); ++i) out.push_back(state(world, i, with_surface));
  return out;
}

}  // namespace core
}  // namespace particle_organ_model
