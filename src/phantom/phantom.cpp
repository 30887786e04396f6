// The default thorax phantom: design numbers -> implicit shape specs -> boundary files.
#include "particle_organ_model/phantom/phantom.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {
namespace {

/// Six significant digits, no trailing zeros ("0.125", "-0.055", "1e-05").
std::string num(double v) {
  if (v == 0.0) return "0";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

std::string vec(const Vec3& v) { return num(v.x()) + ";" + num(v.y()) + ";" + num(v.z()); }

std::string sphere(double r, const Vec3& c) { return "sphere:r=" + num(r) + ",center=" + vec(c); }
std::string box(const Vec3& size, const Vec3& c) {
  return "box:x=" + num(size.x()) + ",y=" + num(size.y()) + ",z=" + num(size.z()) +
         ",center=" + vec(c);
}
std::string roundedBox(const Vec3& size, double round, const Vec3& c) {
  return "box:x=" + num(size.x()) + ",y=" + num(size.y()) + ",z=" + num(size.z()) +
         ",round=" + num(round) + ",center=" + vec(c);
}
std::string csg(const std::string& op, const std::vector<std::string>& children) {
  std::string s = op + "(";
  for (std::size_t i = 0; i < children.size(); ++i) s += (i ? " | " : "") + children[i];
  return s + ")";
}

std::string boxSpec(const PhantomBox& b) {
  std::string s = box(b.size, b.center);
  if (b.tilt_deg != 0.0) s += ",axis=1;0;0,angle_deg=" + num(b.tilt_deg);
  return s;
}

void requireFinite(const Vec3& v, const char* name) {
  if (!v.allFinite())
    throw InvalidArgument(std::string("phantom design: ") + name + " is not finite");
}
void requireFinite(double v, const char* name) {
  if (!std::isfinite(v))
    throw InvalidArgument(std::string("phantom design: ") + name + " is not finite");
}
void requirePositive(double v, const char* name) {
  if (!std::isfinite(v) || v <= 0.0) {
    throw InvalidArgument(std::string("phantom design: ") + name + " must be > 0 (got " + num(v) +
                          ")");
  }
}
void requirePositive(const Vec3& v, const char* name) {
  if (!v.allFinite() || (v.array() <= 0.0).any()) {
    throw InvalidArgument(std::string("phantom design: ") + name + " must be > 0 in x, y and z");
  }
}

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

void PhantomDesign::validate() const {
  requireFinite(cavity_center, "cavity_center");
  requirePositive(cavity_size, "cavity_size");
  requirePositive(chest_wall_thickness, "chest_wall_thickness");
  requireFinite(right_diaphragm_top_z, "right_diaphragm_top_z");
  requireFinite(left_diaphragm_top_z, "left_diaphragm_top_z");
  requirePositive(diaphragm_thickness, "diaphragm_thickness");
  requireFinite(diaphragm_tilt_deg, "diaphragm_tilt_deg");
  if (std::abs(diaphragm_tilt_deg) > 30.0) {
    throw InvalidArgument("phantom design: |diaphragm_tilt_deg| must be <= 30");
  }
  requirePositive(diaphragm_midline_overlap, "diaphragm_midline_overlap");
  const double cav_bottom = cavity_center.z() - 0.5 * cavity_size.z();
  const double cav_top = cavity_center.z() + 0.5 * cavity_size.z();
  for (double z : {right_diaphragm_top_z, left_diaphragm_top_z}) {
    if (z <= cav_bottom + 0.08 || z >= cav_top - 0.10) {
      throw InvalidArgument(
          "phantom design: a diaphragm top must lie at least 8 cm above the "
          "cavity bottom and 10 cm below its top");
    }
  }
  // The two slabs must overlap in z at the midline, or the left lung leaks under the right slab.
  if (std::abs(right_diaphragm_top_z - left_diaphragm_top_z) >= diaphragm_thickness) {
    throw InvalidArgument(
        "phantom design: the hemidiaphragm heights must differ by less than "
        "diaphragm_thickness (the slabs seal each other at the midline)");
  }
  requireFinite(heart_center, "heart_center");
  requirePositive(heart_radius, "heart_radius");
  const Vec3 cav_min = cavity_center - 0.5 * cavity_size;
  const Vec3 cav_max = cavity_center + 0.5 * cavity_size;
  if ((heart_center.array() - heart_radius < cav_min.array() - chest_wall_thickness).any() ||
      (heart_center.array() + heart_radius > cav_max.array() + chest_wall_thickness).any()) {
    throw InvalidArgument("phantom design: the heart must stay inside the chest wall's outer box");
  }
  requireFinite(liver_bottom_z, "liver_bottom_z");
  requireFinite(liver_medial_x, "liver_medial_x");
  if (liver_medial_x >= -diaphragm_midline_overlap) {
    throw InvalidArgument(
        "phantom design: liver_medial_x must be left of the left slab's reach "
        "(< -diaphragm_midline_overlap)");
  }
  requirePositive(liver_wall_gap, "liver_wall_gap");
  requirePositive(liver_round, "liver_round");
  requirePositive(abdomen_height, "abdomen_height");
  if (liver_bottom_z - abdomen_height <= cav_bottom - 0.05) {
    throw InvalidArgument("phantom design: the abdomen block must end above the chest wall bottom");
  }
  requireFinite(tumour_center, "tumour_center");
  requirePositive(tumour_radius, "tumour_radius");
  requireFinite(upper_lobe_point, "upper_lobe_point");
  requireFinite(liver_point, "liver_point");
  requireFinite(body_anterior_point, "body_anterior_point");
  requireFinite(body_center, "body_center");
  requirePositive(body_size, "body_size");
  requirePositive(body_round, "body_round");
  if (body_round > 0.5 * body_size.minCoeff()) {
    throw InvalidArgument("phantom design: body_round must be <= min(body_size) / 2");
  }
  const Vec3 wall_outer = cavity_size + Vec3::Constant(2.0 * chest_wall_thickness);
  if ((body_size.head<2>().array() < wall_outer.head<2>().array() + 0.05).any()) {
    throw InvalidArgument(
        "phantom design: body_size must exceed the chest wall's outer size by "
        "at least 5 cm in x and y (a shell of 2.5 cm or more)");
  }
  if (!std::isfinite(body_wall_overlap) || body_wall_overlap < 0.0 ||
      body_wall_overlap >= 0.5 * chest_wall_thickness) {
    throw InvalidArgument(
        "phantom design: body_wall_overlap must be in [0, chest_wall_thickness / 2)");
  }
  if (!std::isfinite(diaphragm_travel) || diaphragm_travel < 0.0 || diaphragm_travel > 0.05) {
    throw InvalidArgument("phantom design: diaphragm_travel must be in [0, 0.05] m");
  }
  if (!std::isfinite(chest_wall_expansion) || chest_wall_expansion < 0.0 ||
      chest_wall_expansion > 0.1) {
    throw InvalidArgument("phantom design: chest_wall_expansion must be in [0, 0.1]");
  }
  requireFinite(chest_wall_center, "chest_wall_center");
  requirePositive(contour_spacing, "contour_spacing");
  requirePositive(contour_pixel, "contour_pixel");
  requirePositive(mesh_resolution, "mesh_resolution");
  requirePositive(body_mesh_resolution, "body_mesh_resolution");
}

std::vector<PhantomBox> phantomBoxes(const PhantomDesign& d) {
  d.validate();
  const double w = d.chest_wall_thickness;
  const Vec3 c = d.cavity_center;
  const Vec3 h = 0.5 * d.cavity_size;
  const Vec3 outer = d.cavity_size + Vec3::Constant(2.0 * w);
  std::vector<PhantomBox> out;
  // Walls: the lateral ones span the full outer box in y and z, the anterior/posterior ones the
  // full outer box in x and z, the top one everything: they overlap at every edge.
  out.push_back(
      {"chest_wall_right", c - Vec3(h.x() + 0.5 * w, 0, 0), Vec3(w, outer.y(), outer.z())});
  out.push_back(
      {"chest_wall_left", c + Vec3(h.x() + 0.5 * w, 0, 0), Vec3(w, outer.y(), outer.z())});
  out.push_back(
      {"chest_wall_anterior", c - Vec3(0, h.y() + 0.5 * w, 0), Vec3(outer.x(), w, outer.z())});
  out.push_back(
      {"chest_wall_posterior", c + Vec3(0, h.y() + 0.5 * w, 0), Vec3(outer.x(), w, outer.z())});
  out.push_back({"chest_wall_top", c + Vec3(0, 0, h.z() + 0.5 * w), Vec3(outer.x(), outer.y(), w)});
  // Hemidiaphragms: from the wall's middle to past the midline, through the whole AP depth. The
  // length along y is chosen so that the tilted slab's corners stay inside the walls.
  const double t = d.diaphragm_thickness;
  const double tilt = d.diaphragm_tilt_deg * kPi / 180.0;
  const double len_y = (outer.y() - w - t * std::abs(std::sin(tilt))) / std::cos(tilt);
  const double x_wall = h.x() + 0.5 * w;
  const double x_mid = d.diaphragm_midline_overlap;
  auto slab = [&](const std::string& name, double top_z, double sign) {
    // top face centre at (x, c.y, top_z): the slab centre is t/2 below along the tilted normal.
    const double x0 = c.x() + sign * 0.5 * (x_wall - x_mid);
    const Vec3 normal(0.0, -std::sin(tilt), std::cos(tilt));  // local +z after rotation about x
    const Vec3 centre = Vec3(x0, c.y(), top_z) - 0.5 * t * normal;
    return PhantomBox{name, centre, Vec3(x_wall + x_mid, len_y, t), d.diaphragm_tilt_deg};
  };
  out.push_back(slab("diaphragm_right", d.right_diaphragm_top_z, -1.0));
  out.push_back(slab("diaphragm_left", d.left_diaphragm_top_z, +1.0));
  // Abdomen: right below the liver, the liver's footprint.
  const double lx0 = c.x() - h.x() + d.liver_wall_gap, lx1 = d.liver_medial_x;
  const double ly0 = c.y() - h.y() + d.liver_wall_gap, ly1 = c.y() + h.y() - d.liver_wall_gap;
  out.push_back(
      {"abdomen",
       Vec3(0.5 * (lx0 + lx1), 0.5 * (ly0 + ly1), d.liver_bottom_z - 0.5 * d.abdomen_height),
       Vec3(lx1 - lx0, ly1 - ly0, d.abdomen_height)});
  return out;
}

std::string phantomObstaclesYaml(const PhantomDesign& d) {
  const std::vector<PhantomBox> boxes = phantomBoxes(d);
  auto v3 = [](const Vec3& v) {
    return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]";
  };
  std::ostringstream os;
  os << "obstacles:\n";
  for (const auto& b : boxes) {
    os << "  - name: " << b.name << "\n    type: box\n    half_extents: " << v3(0.5 * b.size)
       << "\n    pose: {position: " << v3(b.center);
    if (b.tilt_deg != 0.0) os << ", rpy: [" << num(b.tilt_deg * kPi / 180.0) << ", 0, 0]";
    os << "}\n    motion: {type: respiration, ";
    if (b.name.rfind("chest_wall", 0) == 0) {
      os << "travel: 0, expansion: " << num(d.chest_wall_expansion)
         << ", center: " << v3(d.chest_wall_center) << "}\n";
    } else {
      os << "direction: [0, 0, -1], travel: " << num(d.diaphragm_travel) << "}\n";
    }
  }
  os << "  - name: heart\n    type: sphere\n    radius: " << num(d.heart_radius)
     << "\n    pose: {position: " << v3(d.heart_center) << "}\n";
  const double couch_y = d.body_center.y() + 0.5 * d.body_size.y();
  os << "  - name: couch\n    type: plane\n    normal: [0, -1, 0]\n    size: 0.3\n"
     << "    pose: {position: " << v3(Vec3(0.0, couch_y, d.body_center.z())) << "}\n";
  return os.str();
}

PhantomSpecs phantomSpecs(const PhantomDesign& d) {
  const std::vector<PhantomBox> boxes = phantomBoxes(d);  // validates
  auto find = [&](const std::string& n) -> const PhantomBox& {
    for (const auto& b : boxes)
      if (b.name == n) return b;
    throw InvalidArgument("phantom: no box " + n);
  };
  const Vec3 c = d.cavity_center;
  const Vec3 h = 0.5 * d.cavity_size;
  const double big = 1.0;
  PhantomSpecs s;
  s.cavity = box(d.cavity_size, c);
  const std::string heart = sphere(d.heart_radius, d.heart_center);
  // Half-space above a slab's top face: a big box, same tilt, whose bottom face is that top face.
  auto above = [&](const PhantomBox& slab) {
    const double tilt = slab.tilt_deg * kPi / 180.0;
    const Vec3 normal(0.0, -std::sin(tilt), std::cos(tilt));
    PhantomBox b{"", slab.center + (0.5 * slab.size.z() + 0.5 * big) * normal, Vec3::Constant(big),
                 slab.tilt_deg};
    return boxSpec(b);
  };
  auto below = [&](const PhantomBox& slab) {
    const double tilt = slab.tilt_deg * kPi / 180.0;
    const Vec3 normal(0.0, -std::sin(tilt), std::cos(tilt));
    PhantomBox b{"", slab.center - (0.5 * slab.size.z() + 0.5 * big) * normal, Vec3::Constant(big),
                 slab.tilt_deg};
    return boxSpec(b);
  };
  const PhantomBox& dr = find("diaphragm_right");
  const PhantomBox& dl = find("diaphragm_left");
  const std::string right_side = box(Vec3::Constant(big), Vec3(-0.5 * big, 0.0, 0.0));
  const std::string left_side = box(Vec3::Constant(big), Vec3(0.5 * big, 0.0, 0.0));
  s.right_lung = csg("difference", {csg("intersection", {s.cavity, above(dr), right_side}), heart});
  s.left_lung = csg("difference",
                    {csg("intersection", {s.cavity, above(dl), left_side}), heart, boxSpec(dr)});
  // Liver: a rounded block (vertical edges rounded) between the right slab and the abdomen.
  const double lx0 = c.x() - h.x() + d.liver_wall_gap, lx1 = d.liver_medial_x;
  const double ly0 = c.y() - h.y() + d.liver_wall_gap, ly1 = c.y() + h.y() - d.liver_wall_gap;
  const double top = d.right_diaphragm_top_z + 0.1;  // above the slab: cut by below(dr)
  const std::string block =
      roundedBox(Vec3(lx1 - lx0, ly1 - ly0, top - d.liver_bottom_z), d.liver_round,
                 Vec3(0.5 * (lx0 + lx1), 0.5 * (ly0 + ly1), 0.5 * (top + d.liver_bottom_z)));
  s.liver = csg("intersection", {block, below(dr)});
  s.tumour = sphere(d.tumour_radius, d.tumour_center);
  // Body: outer rounded box minus the chest wall's outer box extended to below the body.
  const Vec3 outer = d.cavity_size + Vec3::Constant(2.0 * d.chest_wall_thickness);
  const double ov = d.body_wall_overlap;
  const double hole_top = c.z() + 0.5 * outer.z() - ov;
  const double hole_bottom = d.body_center.z() - 0.5 * d.body_size.z() - 0.1;
  const std::string hole =
      box(Vec3(outer.x() - 2.0 * ov, outer.y() - 2.0 * ov, hole_top - hole_bottom),
          Vec3(c.x(), c.y(), 0.5 * (hole_top + hole_bottom)));
  s.body = csg("difference", {roundedBox(d.body_size, d.body_round, d.body_center), hole});
  std::vector<std::string> all;
  for (const auto& b : boxes) all.push_back(boxSpec(b));
  all.push_back(heart);
  s.obstacles = csg("union", all);
  return s;
}

// ---------------------------------------------------------------------------------------------
// Breathing analysis.

void BreathingMonitorOptions::validate() const {
  auto need = [](const std::string& v, const char* name) {
    if (v.empty()) throw InvalidArgument(std::string("breathing monitor: ") + name + " is empty");
  };
  need(tumour_organ, "tumour_organ");
  need(tumour_point, "tumour_point");
  need(upper_point, "upper_point");
  need(body_organ, "body_organ");
  need(body_point, "body_point");
  need(diaphragm_obstacle, "diaphragm_obstacle");
  if (lung_organs.empty()) throw InvalidArgument("breathing monitor: lung_organs is empty");
  if (!std::isfinite(diaphragm_rest_top_z)) {
    throw InvalidArgument("breathing monitor: diaphragm_rest_top_z is not finite");
  }
  if (!(period > 0.0) || !std::isfinite(period)) {
    throw InvalidArgument("breathing monitor: period must be > 0");
  }
  if (!(settle >= 0.0) || !std::isfinite(settle)) {
    throw InvalidArgument("breathing monitor: settle must be >= 0");
  }
}

BreathingMonitor::BreathingMonitor(BreathingMonitorOptions options) : options_(std::move(options)) {
  options_.validate();
}

void BreathingMonitor::add(double time, double amplitude, const std::vector<OrganMetrics>& metrics,
                           const std::vector<ObstacleView>& obstacles) {
  const BreathingMonitorOptions& o = options_;
  BreathingSample s;
  s.time = time;
  s.amplitude = amplitude;
  auto organ = [&](const std::string& name) -> const OrganMetrics& {
    for (const auto& m : metrics)
      if (m.name == name) return m;
    throw NotFound("breathing monitor: no organ '" + name + "' in the metrics");
  };
  auto point = [&](const OrganMetrics& m, const std::string& name) {
    const auto it = m.tracked_points.find(name);
    if (it == m.tracked_points.end()) {
      throw NotFound("breathing monitor: organ '" + m.name + "' has no tracked point '" + name +
                     "'");
    }
    return it->second;
  };
  const OrganMetrics& tumour_organ = organ(o.tumour_organ);
  s.tumour = point(tumour_organ, o.tumour_point);
  s.upper = point(tumour_organ, o.upper_point);
  s.body_point = point(organ(o.body_organ), o.body_point);
  s.lung_volume = 0.0;
  for (const auto& l : o.lung_organs) s.lung_volume += organ(l).volume;
  for (const auto& m : metrics) s.volume_ratio[m.name] = m.volume_ratio;
  const ObstacleView* dia = nullptr;
  for (const auto& v : obstacles)
    if (v.name == o.diaphragm_obstacle) dia = &v;
  if (!dia) throw NotFound("breathing monitor: no obstacle '" + o.diaphragm_obstacle + "'");
  // The pose of a respiration-driven obstacle is its base pose moved by the driver; the scale
  // (chest wall) does not apply to the diaphragm.
  const double z = dia->pose.translation().z();
  if (!have_ref_) {
    diaphragm_ref_ = z;
    have_ref_ = true;
  }
  s.diaphragm_z = o.diaphragm_rest_top_z + (z - diaphragm_ref_);
  add(s);
}

void BreathingMonitor::add(const BreathingSample& sample) {
  auto finite = [](const Vec3& v) { return v.allFinite(); };
  if (!std::isfinite(sample.time) || !std::isfinite(sample.amplitude) || !finite(sample.tumour) ||
      !finite(sample.upper) || !finite(sample.body_point) || !std::isfinite(sample.diaphragm_z) ||
      !std::isfinite(sample.lung_volume)) {
    throw InvalidArgument("breathing monitor: a sample value is NaN or infinite");
  }
  if (!samples_.empty() && !(sample.time > samples_.back().time)) {
    throw InvalidArgument("breathing monitor: sample times must increase");
  }
  samples_.push_back(sample);
}

BreathingSummary BreathingMonitor::summary() const {
  const BreathingMonitorOptions& o = options_;
  std::vector<const BreathingSample*> w;
  for (const auto& s : samples_)
    if (s.time >= o.settle) w.push_back(&s);
  if (w.empty()) {
    throw InvalidArgument("breathing monitor: no sample after the settling time " + num(o.settle) +
                          " s");
  }
  BreathingSummary r;
  r.analysed_seconds = w.back()->time - w.front()->time;
  Vec3 tmin = Vec3::Constant(kInf), tmax = Vec3::Constant(-kInf);
  Vec3 umin = tmin, umax = tmax;
  double dmin = kInf, dmax = -kInf;
  for (const auto* s : w) {
    tmin = tmin.cwiseMin(s->tumour);
    tmax = tmax.cwiseMax(s->tumour);
    umin = umin.cwiseMin(s->upper);
    umax = umax.cwiseMax(s->upper);
    dmin = std::min(dmin, s->diaphragm_z);
    dmax = std::max(dmax, s->diaphragm_z);
  }
  r.tumour_amplitude = tmax - tmin;
  r.upper_amplitude = umax - umin;
  r.diaphragm_amplitude = dmax - dmin;
  r.tumour_to_diaphragm =
      r.diaphragm_amplitude > 0.0 ? r.tumour_amplitude.z() / r.diaphragm_amplitude : 0.0;
  // Lung volume change per breath: peak-to-peak within each complete cycle of the window.
  r.lung_rest_volume = samples_.front().lung_volume;
  const double t0 = w.front()->time;
  const int cycles = static_cast<int>(std::floor((w.back()->time - t0) / o.period + 1e-9));
  r.cycles = cycles;
  double sum = 0.0, body_sum = 0.0;
  for (int c = 0; c < cycles; ++c) {
    double vmin = kInf, vmax = -kInf;
    for (const auto* s : w) {
      if (s->time < t0 + c * o.period - 1e-9 || s->time > t0 + (c + 1) * o.period + 1e-9) continue;
      vmin = std::min(vmin, s->lung_volume);
      vmax = std::max(vmax, s->lung_volume);
    }
    sum += vmax - vmin;
    r.lung_volume_change_max = std::max(r.lung_volume_change_max, vmax - vmin);
    // Anterior rise of the body surface: the cycle's peak-to-peak of the point's y.
    double ymin = kInf, ymax = -kInf;
    for (const auto* s : w) {
      if (s->time < t0 + c * o.period - 1e-9 || s->time > t0 + (c + 1) * o.period + 1e-9) continue;
      ymin = std::min(ymin, s->body_point.y());
      ymax = std::max(ymax, s->body_point.y());
    }
    body_sum += ymax - ymin;
  }
  if (cycles > 0) r.body_anterior_rise = body_sum / cycles;
  if (cycles > 0) {
    r.lung_volume_change = sum / cycles;
  } else {  // shorter than a period: the window's peak-to-peak
    double vmin = kInf, vmax = -kInf;
    for (const auto* s : w) {
      vmin = std::min(vmin, s->lung_volume);
      vmax = std::max(vmax, s->lung_volume);
    }
    r.lung_volume_change = r.lung_volume_change_max = vmax - vmin;
    double ymin = kInf, ymax = -kInf;
    for (const auto* s : w) {
      ymin = std::min(ymin, s->body_point.y());
      ymax = std::max(ymax, s->body_point.y());
    }
    r.body_anterior_rise = ymax - ymin;
  }
  // Largest volume drift of the other organs (over every sample, the settling included).
  for (const auto& s : samples_) {
    for (const auto& kv : s.volume_ratio) {
      if (std::find(o.lung_organs.begin(), o.lung_organs.end(), kv.first) != o.lung_organs.end())
        continue;
      const double drift = std::abs(kv.second - 1.0);
      if (drift > r.max_drift || r.max_drift_organ.empty()) {
        r.max_drift = drift;
        r.max_drift_organ = kv.first;
      }
    }
  }
  return r;
}

std::string BreathingSummary::toText() const {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(1);
  os << "breathing (" << cycles << " cycles analysed, " << analysed_seconds << " s):\n";
  os << "  tumour motion amplitude [mm]: LR " << 1e3 * tumour_amplitude.x() << ", AP "
     << 1e3 * tumour_amplitude.y() << ", SI " << 1e3 * tumour_amplitude.z() << "\n";
  os << "  diaphragm SI travel [mm]: " << 1e3 * diaphragm_amplitude
     << "  (tumour SI / diaphragm SI = ";
  os.precision(2);
  os << tumour_to_diaphragm << ")\n";
  os.precision(1);
  os << "  upper-lobe point amplitude [mm]: LR " << 1e3 * upper_amplitude.x() << ", AP "
     << 1e3 * upper_amplitude.y() << ", SI " << 1e3 * upper_amplitude.z() << "\n";
  os << "  body surface anterior rise [mm]: " << 1e3 * body_anterior_rise << "\n";
  os.precision(3);
  os << "  lung volume change per breath [L]: " << 1e3 * lung_volume_change << " (max "
     << 1e3 * lung_volume_change_max << ", lungs at start " << 1e3 * lung_rest_volume << ")\n";
  os.precision(2);
  os << "  largest volume drift of the other organs: " << 100.0 * max_drift << " % ("
     << (max_drift_organ.empty() ? "-" : max_drift_organ) << ")\n";
  return os.str();
}

std::string BreathingSummary::toJson() const {
  std::ostringstream os;
  os.precision(9);
  auto v3 = [&](const Vec3& v) {
    std::ostringstream t;
    t.precision(9);
    t << "[" << 1e3 * v.x() << ", " << 1e3 * v.y() << ", " << 1e3 * v.z() << "]";
    return t.str();
  };
  os << "{\"cycles\": " << cycles << ", \"analysed_seconds\": " << analysed_seconds
     << ", \"tumour_amplitude_mm\": " << v3(tumour_amplitude)
     << ", \"upper_amplitude_mm\": " << v3(upper_amplitude)
     << ", \"diaphragm_amplitude_mm\": " << 1e3 * diaphragm_amplitude
     << ", \"tumour_to_diaphragm\": " << tumour_to_diaphragm
     << ", \"body_anterior_rise_mm\": " << 1e3 * body_anterior_rise
     << ", \"lung_volume_change_l\": " << 1e3 * lung_volume_change
     << ", \"lung_volume_change_max_l\": " << 1e3 * lung_volume_change_max
     << ", \"lung_rest_volume_l\": " << 1e3 * lung_rest_volume << ", \"max_drift_organ\": \""
     << max_drift_organ << "\", \"max_drift\": " << max_drift << "}";
  return os.str();
}

void BreathingMonitor::writeCsv(const std::string& path) const {
  std::ofstream f(path);
  if (!f) throw Error(ErrorCode::kAccessDenied, "breathing monitor: cannot write " + path);
  f.precision(9);
  f << "time,amplitude,diaphragm_z,tumour_x,tumour_y,tumour_z,upper_z,body_anterior_rise,"
       "lung_volume_change\n";
  if (samples_.empty()) return;
  const double y0 = samples_.front().body_point.y();
  const double v0 = samples_.front().lung_volume;
  for (const auto& s : samples_) {
    f << s.time << "," << s.amplitude << "," << s.diaphragm_z << "," << s.tumour.x() << ","
      << s.tumour.y() << "," << s.tumour.z() << "," << s.upper.z() << "," << (y0 - s.body_point.y())
      << "," << (s.lung_volume - v0) << "\n";
  }
  if (!f) throw Error(ErrorCode::kAccessDenied, "breathing monitor: write failed: " + path);
}

double breathe(World& world, double duration, double sample_interval, BreathingMonitor* monitor,
               const std::function<void(double)>& progress) {
  if (!(duration >= 0.0) || !std::isfinite(duration)) {
    throw InvalidArgument("breathe: duration must be >= 0 and finite");
  }
  if (!(sample_interval > 0.0) || !std::isfinite(sample_interval)) {
    throw InvalidArgument("breathe: sample_interval must be > 0");
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto record = [&]() {
    if (monitor) {
      monitor->add(world.time(), world.respirationAmplitude(), world.metrics(), world.obstacles());
    }
    if (progress) progress(world.time());
  };
  const double start = world.time();
  const double end = start + duration;
  double next = world.time();
  const double eps = 1e-9 * std::max(1.0, std::abs(end));
  while (true) {
    if (world.time() >= next - eps) {
      record();
      next += sample_interval;
    }
    if (world.time() >= end - eps) break;
    const StepReport r = world.step();
    if (!r.ok) throw NumericalError("breathe: " + r.message);
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace core
}  // namespace particle_organ_model
