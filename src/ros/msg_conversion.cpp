#include "particle_organ_model/ros/msg_conversion.hpp"

#include <sensor_msgs/point_cloud2_iterator.h>

#include <cmath>
#include <sstream>

#include "particle_organ_model/ros/constants.hpp"

namespace particle_organ_model_ros {
namespace {

bool finite(const core::Vec3& v) { return v.allFinite(); }

std::string str(const core::Vec3& v) {
  std::ostringstream os;
  os << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return os.str();
}

void requireFiniteOutput(double value, const std::string& what) {
  if (!std::isfinite(value)) throw core::NumericalError(what + " is not finite");
}

}  // namespace

std::optional<core::LengthUnit> unitsField(const std::string& units) {
  if (units.empty()) return std::nullopt;
  return core::parseLengthUnit(units);
}

double unitScale(const std::string& units, double fallback) {
  const std::optional<core::LengthUnit> u = unitsField(units);
  return u ? core::metresPerUnit(*u) : fallback;
}

std::uint8_t toStatusCode(core::ErrorCode code) { return static_cast<std::uint8_t>(code); }

core::Vec3 toVec3(const geometry_msgs::Point& p, const std::string& what) {
  const core::Vec3 v(p.x, p.y, p.z);
  if (!finite(v)) throw core::InvalidArgument(what + " has a NaN/Inf coordinate " + str(v));
  return v;
}

geometry_msgs::Point toPoint(const core::Vec3& v) {
  if (!finite(v)) throw core::NumericalError("point " + str(v) + " is not finite");
  geometry_msgs::Point p;
  p.x = v.x();
  p.y = v.y();
  p.z = v.z();
  return p;
}

core::Isometry3 toIsometry(const geometry_msgs::Pose& pose, const std::string& what) {
  const core::Vec3 t = toVec3(pose.position, what + ".position");
  Eigen::Quaterniond q(pose.orientation.w, pose.orientation.x, pose.orientation.y,
                       pose.orientation.z);
  if (!q.coeffs().allFinite()) {
    throw core::InvalidArgument(what + ".orientation has a NaN/Inf component");
  }
  const double n = q.norm();
  if (std::abs(n - 1.0) > 1e-3) {
    std::ostringstream os;
    os << what << ".orientation is not a unit quaternion (norm " << n << ")";
    throw core::InvalidArgument(os.str());
  }
  q.normalize();
  core::Isometry3 iso = core::Isometry3::Identity();
  iso.linear() = q.toRotationMatrix();
  iso.translation() = t;
  return iso;
}

geometry_msgs::Pose toPose(const core::Isometry3& iso) {
  if (!iso.matrix().allFinite()) throw core::NumericalError("pose is not finite");
  geometry_msgs::Pose pose;
  pose.position = toPoint(iso.translation());
  const Eigen::Quaterniond q(iso.rotation());
  pose.orientation.w = q.w();
  pose.orientation.x = q.x();
  pose.orientation.y = q.y();
  pose.orientation.z = q.z();
  return pose;
}

geometry_msgs::TransformStamped toTransformStamped(const core::Isometry3& child_in_parent,
                                                   const std::string& parent,
                                                   const std::string& child,
                                                   const ::ros::Time& stamp) {
  const geometry_msgs::Pose pose = toPose(child_in_parent);
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp;
  t.header.frame_id = parent;
  t.child_frame_id = child;
  t.transform.translation.x = pose.position.x;
  t.transform.translation.y = pose.position.y;
  t.transform.translation.z = pose.position.z;
  t.transform.rotation = pose.orientation;
  return t;
}

core::Isometry3 isometryFromXyzRpy(const std::vector<double>& v) {
  if (v.size() != 6) {
    throw core::InvalidArgument("expected 6 values [x, y, z, roll, pitch, yaw], got " +
                                std::to_string(v.size()));
  }
  for (double x : v) {
    if (!std::isfinite(x)) throw core::InvalidArgument("[x, y, z, roll, pitch, yaw] holds NaN/Inf");
  }
  // tf's setRPY: R = Rz(yaw) * Ry(pitch) * Rx(roll).
  core::Isometry3 iso = core::Isometry3::Identity();
  iso.linear() =
      (Eigen::AngleAxisd(v[5], core::Vec3::UnitZ()) * Eigen::AngleAxisd(v[4], core::Vec3::UnitY()) *
       Eigen::AngleAxisd(v[3], core::Vec3::UnitX()))
          .toRotationMatrix();
  iso.translation() = core::Vec3(v[0], v[1], v[2]);
  return iso;
}

core::TriangleMesh fromMessage(const shape_msgs::Mesh& msg, double scale) {
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    throw core::InvalidArgument("mesh scale must be finite and > 0");
  }
  core::TriangleMesh mesh;
  mesh.vertices.reserve(msg.vertices.size());
  for (std::size_t i = 0; i < msg.vertices.size(); ++i) {
    const auto& p = msg.vertices[i];
    mesh.vertices.push_back(toVec3(p, "mesh.vertices[" + std::to_string(i) + "]") * scale);
  }
  const std::size_t nv = mesh.vertices.size();
  mesh.triangles.reserve(msg.triangles.size());
  for (std::size_t i = 0; i < msg.triangles.size(); ++i) {
    core::Triangle t;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t index = msg.triangles[i].vertex_indices[k];
      if (index >= nv) {
        throw core::InvalidArgument("mesh.triangles[" + std::to_string(i) + "] refers to vertex " +
                                    std::to_string(index) + " but the mesh has " +
                                    std::to_string(nv) + " vertices");
      }
      t[k] = static_cast<core::Index>(index);
    }
    mesh.triangles.push_back(t);
  }
  return mesh;
}

shape_msgs::Mesh toMessage(const core::TriangleMesh& mesh) {
  shape_msgs::Mesh msg;
  msg.vertices.resize(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const core::Vec3& v = mesh.vertices[i];
    if (!finite(v)) {
      throw core::NumericalError("mesh vertex " + std::to_string(i) + " is not finite");
    }
    msg.vertices[i].x = v.x();
    msg.vertices[i].y = v.y();
    msg.vertices[i].z = v.z();
  }
  msg.triangles.resize(mesh.triangles.size());
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      msg.triangles[i].vertex_indices[k] = static_cast<std::uint32_t>(mesh.triangles[i][k]);
    }
  }
  return msg;
}

core::NamedMesh fromMessage(const ::particle_organ_model::NamedMesh& msg) {
  if (msg.name.empty()) throw core::InvalidArgument("NamedMesh.name is empty");
  core::NamedMesh out;
  out.name = msg.name;
  out.mesh = fromMessage(msg.mesh, unitScale(msg.units, 1.0));
  return out;
}

double enclosedVolume(const core::TriangleMesh& mesh) {
  // V = 1/6 sum over triangles of a . (b x c) (divergence theorem, origin as apex).
  double six_v = 0.0;
  for (const core::Triangle& t : mesh.triangles) {
    const core::Vec3& a = mesh.vertices[t[0]];
    const core::Vec3& b = mesh.vertices[t[1]];
    const core::Vec3& c = mesh.vertices[t[2]];
    six_v += a.dot(b.cross(c));
  }
  return six_v / 6.0;
}

RespirationInput fromMessage(const ::particle_organ_model::RespirationSample& msg) {
  if (!std::isfinite(msg.amplitude)) {
    throw core::InvalidArgument("RespirationSample.amplitude is not finite");
  }
  RespirationInput in;
  in.amplitude = msg.amplitude;
  if (msg.has_phase) {
    if (!std::isfinite(msg.phase) || msg.phase < 0.0 || msg.phase >= 1.0) {
      std::ostringstream os;
      os << "RespirationSample.phase " << msg.phase << " is outside [0, 1)";
      throw core::InvalidArgument(os.str());
    }
    in.phase = msg.phase;
  }
  return in;
}

std::vector<NamedIsometry> fromMessage(const ::particle_organ_model::NamedPoseArray& msg) {
  std::vector<NamedIsometry> out;
  out.reserve(msg.poses.size());
  for (std::size_t i = 0; i < msg.poses.size(); ++i) {
    const std::string what = "NamedPoseArray.poses[" + std::to_string(i) + "]";
    if (msg.poses[i].name.empty()) throw core::InvalidArgument(what + ".name is empty");
    out.push_back({msg.poses[i].name, toIsometry(msg.poses[i].pose, what + ".pose")});
  }
  return out;
}

::particle_organ_model::OrganState toMessage(const core::OrganMetrics& m) {
  const std::string who = "organ '" + m.name + "' ";
  requireFiniteOutput(m.volume, who + "volume");
  requireFiniteOutput(m.rest_volume, who + "rest_volume");
  requireFiniteOutput(m.volume_ratio, who + "volume_ratio");
  requireFiniteOutput(m.kinetic_energy, who + "kinetic_energy");
  requireFiniteOutput(m.max_displacement, who + "max_displacement");
  if (!finite(m.centroid)) throw core::NumericalError(who + "centroid is not finite");
  ::particle_organ_model::OrganState s;
  s.name = m.name;
  s.centroid = toPoint(m.centroid);
  s.volume = m.volume;
  s.rest_volume = m.rest_volume;
  s.volume_ratio = m.volume_ratio;
  s.kinetic_energy = m.kinetic_energy;
  s.max_displacement = m.max_displacement;
  s.broken_springs = m.broken_springs;
  s.components = m.components;
  s.particles = static_cast<std::uint32_t>(m.particles);
  for (const auto& [name, position] : m.tracked_points) {
    if (!finite(position)) {
      throw core::NumericalError(who + "tracked point '" + name + "' is not finite");
    }
    ::particle_organ_model::TrackedPoint tp;
    tp.name = name;
    tp.position = toPoint(position);
    s.tracked_points.push_back(tp);
  }
  return s;
}

::particle_organ_model::OrganStateArray toMessage(const std::vector<core::OrganMetrics>& metrics,
                                                  const std_msgs::Header& header, double sim_time,
                                                  double respiration_amplitude,
                                                  double respiration_phase, bool paused) {
  requireFiniteOutput(sim_time, "sim_time");
  requireFiniteOutput(respiration_amplitude, "respiration amplitude");
  requireFiniteOutput(respiration_phase, "respiration phase");
  ::particle_organ_model::OrganStateArray msg;
  msg.header = header;
  msg.sim_time = sim_time;
  msg.respiration_amplitude = respiration_amplitude;
  msg.respiration_phase = respiration_phase;
  msg.paused = paused;
  msg.organs.reserve(metrics.size());
  for (const auto& m : metrics) msg.organs.push_back(toMessage(m));
  return msg;
}

::particle_organ_model::OrganSurfaceArray toMessage(const std::vector<core::NamedMesh>& surfaces,
                                                    const std::vector<core::OrganMetrics>& metrics,
                                                    const std_msgs::Header& header,
                                                    double sim_time) {
  requireFiniteOutput(sim_time, "sim_time");
  ::particle_organ_model::OrganSurfaceArray msg;
  msg.header = header;
  msg.sim_time = sim_time;
  msg.surfaces.reserve(surfaces.size());
  for (const auto& s : surfaces) {
    ::particle_organ_model::OrganSurface out;
    out.name = s.name;
    out.mesh = toMessage(s.mesh);
    const core::OrganMetrics* m = nullptr;
    for (const auto& candidate : metrics) {
      if (candidate.name == s.name) m = &candidate;
    }
    out.volume = m ? m->volume : enclosedVolume(s.mesh);
    out.rest_volume = m ? m->rest_volume : out.volume;
    requireFiniteOutput(out.volume, "surface '" + s.name + "' volume");
    requireFiniteOutput(out.rest_volume, "surface '" + s.name + "' rest_volume");
    msg.surfaces.push_back(std::move(out));
  }
  return msg;
}

::particle_organ_model::ReconstructionReport toMessage(const core::QualityReport& report,
                                                       const std::string& organ,
                                                       const std::string& source) {
  const std::string who = "report of '" + organ + "' ";
  requireFiniteOutput(report.filled_fraction, who + "filled_fraction");
  requireFiniteOutput(report.coverage_max, who + "coverage_max");
  requireFiniteOutput(report.coverage_p95, who + "coverage_p95");
  requireFiniteOutput(report.coverage_mean, who + "coverage_mean");
  requireFiniteOutput(report.max_depth, who + "max_depth");
  for (const core::CoverageGap& g : report.worst_gaps) {
    if (!finite(g.position) || !std::isfinite(g.gap))
      throw core::NumericalError(who + "worst_gaps: not finite");
  }
  requireFiniteOutput(report.coverage_tolerance, who + "coverage_tolerance");
  requireFiniteOutput(report.min_pair_ratio, who + "min_pair_ratio");
  requireFiniteOutput(report.seconds, who + "seconds");
  ::particle_organ_model::ReconstructionReport msg;
  msg.organ = organ;
  msg.boundary = source;
  for (const auto& l : report.layers) {
    requireFiniteOutput(l.radius, who + "layer '" + l.name + "' radius");
    ::particle_organ_model::LayerReport lr;
    lr.name = l.name;
    lr.count = static_cast<std::uint32_t>(l.count);
    lr.radius = l.radius;
    msg.layers.push_back(lr);
  }
  msg.particles = static_cast<std::uint32_t>(report.particles);
  msg.filled_fraction = report.filled_fraction;
  msg.coverage_samples = static_cast<std::uint32_t>(report.coverage_samples);
  msg.coverage_max = report.coverage_max;
  msg.coverage_p95 = report.coverage_p95;
  msg.coverage_mean = report.coverage_mean;
  msg.coverage_tolerance = report.coverage_tolerance;
  msg.precision_met = report.precision_met;
  msg.uncovered_samples = static_cast<std::uint32_t>(report.uncovered_samples);
  for (const core::CoverageGap& g : report.worst_gaps) {
    geometry_msgs::Point p;
    p.x = g.position.x();
    p.y = g.position.y();
    p.z = g.position.z();
    msg.worst_gap_positions.push_back(p);
    msg.worst_gaps.push_back(g.gap);
  }
  msg.edge_particles = static_cast<std::uint32_t>(report.edge_particles);
  msg.outside = static_cast<std::uint32_t>(report.outside);
  msg.protruding = static_cast<std::uint32_t>(report.protruding);
  msg.max_depth = report.max_depth;
  msg.min_pair_ratio = report.min_pair_ratio;
  msg.iterations = static_cast<std::uint32_t>(report.iterations);
  msg.refinement_passes = static_cast<std::uint32_t>(report.refinement_passes);
  msg.seconds = report.seconds;
  return msg;
}

sensor_msgs::PointCloud2 toPointCloud(const core::ParticleSet& particles,
                                      const std_msgs::Header& header) {
  const std::size_t n = particles.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite(particles.position[i]) || !std::isfinite(particles.radius[i])) {
      throw core::NumericalError("particle " + std::to_string(i) + " is not finite");
    }
  }
  sensor_msgs::PointCloud2 cloud;
  cloud.header = header;
  sensor_msgs::PointCloud2Modifier modifier(cloud);
  modifier.setPointCloud2Fields(
      7, "x", 1, sensor_msgs::PointField::FLOAT32, "y", 1, sensor_msgs::PointField::FLOAT32, "z", 1,
      sensor_msgs::PointField::FLOAT32, kFieldRadius, 1, sensor_msgs::PointField::FLOAT32,
      kFieldOrgan, 1, sensor_msgs::PointField::INT32, kFieldLayer, 1,
      sensor_msgs::PointField::INT32, kFieldZone, 1, sensor_msgs::PointField::INT32);
  modifier.resize(n);
  cloud.height = 1;
  cloud.width = static_cast<std::uint32_t>(n);
  cloud.is_dense = true;
  // No iterator over an empty cloud: its constructor takes data.front() of the empty vector
  // (undefined behaviour, found by UBSan; MsgConversion.EmptyPointCloud).
  if (n == 0) return cloud;
  sensor_msgs::PointCloud2Iterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z");
  sensor_msgs::PointCloud2Iterator<float> radius(cloud, kFieldRadius);
  sensor_msgs::PointCloud2Iterator<std::int32_t> organ(cloud, kFieldOrgan);
  sensor_msgs::PointCloud2Iterator<std::int32_t> layer(cloud, kFieldLayer);
  sensor_msgs::PointCloud2Iterator<std::int32_t> zone(cloud, kFieldZone);
  for (std::size_t i = 0; i < n; ++i, ++x, ++y, ++z, ++radius, ++organ, ++layer, ++zone) {
    const core::Vec3& p = particles.position[i];
    *x = static_cast<float>(p.x());
    *y = static_cast<float>(p.y());
    *z = static_cast<float>(p.z());
    *radius = static_cast<float>(particles.radius[i]);
    *organ = particles.organ[i];
    *layer = particles.layer[i];
    *zone = particles.zone[i];
  }
  return cloud;
}

::particle_organ_model::TargetState toMessage(const core::TargetState& target,
                                              const ::ros::Time& stamp) {
  if (!target.finite()) throw core::NumericalError("target '" + target.name + "' is not finite");
  ::particle_organ_model::TargetState m;
  m.name = target.name;
  m.organ = target.organ;
  m.stamp = stamp;
  m.sim_time = target.sim_time;
  m.centroid = toPoint(target.centroid);
  m.velocity.x = target.velocity.x();
  m.velocity.y = target.velocity.y();
  m.velocity.z = target.velocity.z();
  m.volume = target.volume;
  m.has_surface = target.has_surface && !target.surface.vertices.empty();
  if (m.has_surface) m.surface = toMessage(target.surface);
  m.respiration_amplitude = target.respiration_amplitude;
  m.respiration_phase = target.respiration_phase;
  return m;
}

void toMessage(const core::MotionEnvelope& e,
               ::particle_organ_model::ComputeMotionEnvelope::Response* r) {
  auto check = [&](double v, const char* what) {
    if (!std::isfinite(v))
      throw core::NumericalError("envelope of '" + e.target + "': " + what + " is not finite");
    return v;
  };
  r->start_time = check(e.start_time, "start_time");
  r->period = check(e.period, "period");
  r->window = check(e.window, "window");
  r->samples = static_cast<std::uint32_t>(e.samples);
  r->itv = toMessage(e.itv);
  r->itv_volume = check(e.itv_volume, "itv_volume");
  core::Vec3 lo, hi, mid = e.mid_ventilation, hlo, hw;
  for (int a = 0; a < 3; ++a) {
    lo[a] = e.excursion[a].min;
    hi[a] = e.excursion[a].max;
    hlo[a] = e.histograms[a].lo;
    hw[a] = e.histograms[a].width;
  }
  if (!finite(lo) || !finite(hi) || !finite(mid) || !finite(hlo) || !finite(hw))
    throw core::NumericalError("envelope of '" + e.target + "': a position is not finite");
  r->excursion_min = toPoint(lo);
  r->excursion_max = toPoint(hi);
  r->peak_to_peak.x = hi.x() - lo.x();
  r->peak_to_peak.y = hi.y() - lo.y();
  r->peak_to_peak.z = hi.z() - lo.z();
  r->mid_ventilation = toPoint(mid);
  r->mid_ventilation_phase = check(e.mid_ventilation_phase, "mid_ventilation_phase");
  r->phase_bin_centroids.clear();
  r->phase_bin_samples.clear();
  for (const core::PhaseBin& b : e.phase_bins) {
    if (!finite(b.centroid))
      throw core::NumericalError("envelope of '" + e.target + "': a phase bin is not finite");
    r->phase_bin_centroids.push_back(toPoint(b.centroid));
    r->phase_bin_samples.push_back(static_cast<std::uint32_t>(b.samples));
  }
  r->histogram_lo = toPoint(hlo);
  r->histogram_bin_width.x = hw.x();
  r->histogram_bin_width.y = hw.y();
  r->histogram_bin_width.z = hw.z();
  std::vector<double>* h[3] = {&r->histogram_x, &r->histogram_y, &r->histogram_z};
  for (int a = 0; a < 3; ++a) {
    h[a]->clear();
    for (double d : e.histograms[a].density) h[a]->push_back(check(d, "a histogram value"));
  }
}

}  // namespace particle_organ_model_ros
