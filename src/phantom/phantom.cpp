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
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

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

std::string ellipsoid(const Vec3& semi, const Vec3& c) {
  return "ellipsoid:a=" + num(semi.x()) + ",b=" + num(semi.y()) + ",c=" + num(semi.z()) +
         ",center=" + vec(c);
}
std::string capsule(double r, double length, const Vec3& c) {
  return "capsule:r=" + num(r) + ",length=" + num(length) + ",center=" + vec(c);
}
std::string v3(const Vec3& v) {
  return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]";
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

/// The shapes every spec is built from.
struct Parts {
  std::string cavity;      // rib cage inside
  std::string cavity_ext;  // the same, continued downwards (the chest wall is open there)
  std::string outer;       // chest wall outer surface
  std::string mid;         // the chest wall's middle surface (the domes' rims end there)
  std::string hole;        // the outer surface continued downwards (the body's inside)
  std::string dome_outer[2], dome_inner[2], dome_upper[2], dome_lower[2];  // right, left
  std::string heart, mediastinum, spine;
};

Parts parts(const PhantomDesign& d) {
  const Vec3 c = d.cavity_center;
  const double w = d.chest_wall_thickness;
  const double top = c.z() + 0.5 * d.cavity_size.z();
  const double low = c.z() - 0.5 * d.cavity_size.z() - 0.30;  // far below the body
  Parts p;
  p.cavity = roundedBox(d.cavity_size, d.cavity_round, c);
  p.outer = roundedBox(d.cavity_size + Vec3::Constant(2.0 * w), d.cavity_round + w, c);
  p.mid = roundedBox(d.cavity_size + Vec3::Constant(w), d.cavity_round + 0.5 * w, c);
  const Vec3 ext(d.cavity_size.x(), d.cavity_size.y(), top - low);
  p.cavity_ext = roundedBox(ext, d.cavity_round, Vec3(c.x(), c.y(), 0.5 * (top + low)));
  const double ov = d.body_wall_overlap;
  p.hole = roundedBox(ext + Vec3(2.0 * (w - ov), 2.0 * (w - ov), w - ov), d.cavity_round + w - ov,
                      Vec3(c.x(), c.y(), 0.5 * (top + w - ov + low)));
  const double tops[2] = {d.right_diaphragm_top_z, d.left_diaphragm_top_z};
  for (int k = 0; k < 2; ++k) {
    const double sign = k == 0 ? -1.0 : 1.0;
    const double rim = tops[k] - d.dome_radius;
    const Vec3 centre(sign * d.dome_offset_x, d.dome_center_y, rim);
    p.dome_outer[k] = sphere(d.dome_radius, centre);
    p.dome_inner[k] = sphere(d.dome_radius - d.diaphragm_thickness, centre);
    p.dome_upper[k] = box(Vec3::Constant(1.0), Vec3(0.0, 0.0, rim + 0.5));
    p.dome_lower[k] = box(Vec3::Constant(1.0), Vec3(0.0, 0.0, rim - 0.5));
  }
  p.heart = sphere(d.heart_radius, d.heart_center);
  p.mediastinum = capsule(d.mediastinum_radius, d.mediastinum_length, d.mediastinum_center);
  p.spine = capsule(d.spine_radius, d.spine_length, d.spine_center);
  return p;
}

}  // namespace

void PhantomDesign::validate() const {
  requireFinite(cavity_center, "cavity_center");
  requirePositive(cavity_size, "cavity_size");
  requirePositive(cavity_round, "cavity_round");
  if (cavity_round > 0.4 * cavity_size.minCoeff()) {
    throw InvalidArgument("phantom design: cavity_round must be <= 0.4 x min(cavity_size)");
  }
  requirePositive(chest_wall_thickness, "chest_wall_thickness");
  requireFinite(right_diaphragm_top_z, "right_diaphragm_top_z");
  requireFinite(left_diaphragm_top_z, "left_diaphragm_top_z");
  const double dz = right_diaphragm_top_z - left_diaphragm_top_z;
  if (!(dz >= 0.0 && dz <= 0.03)) {
    throw InvalidArgument(
        "phantom design: left_diaphragm_top_z must be 0 to 3 cm below right_diaphragm_top_z "
        "(the right dome is the higher one)");
  }
  requirePositive(dome_offset_x, "dome_offset_x");
  requireFinite(dome_center_y, "dome_center_y");
  requirePositive(dome_radius, "dome_radius");
  requirePositive(diaphragm_thickness, "diaphragm_thickness");
  if (diaphragm_thickness >= 0.5 * dome_radius) {
    throw InvalidArgument("phantom design: diaphragm_thickness must be < dome_radius / 2");
  }
  // Each dome reaches the chest wall all round at its rim: the rib cage's half (its corners
  // taken as square) lies inside the dome's circle, which stays within 6 cm of the rib cage.
  {
    const Vec3 h = 0.5 * cavity_size;
    const double far_x = std::max(std::abs(cavity_center.x() - h.x() + dome_offset_x),
                                  std::abs(cavity_center.x() + dome_offset_x));
    const double far_y = std::max(std::abs(cavity_center.y() - h.y() - dome_center_y),
                                  std::abs(cavity_center.y() + h.y() - dome_center_y));
    if (!(std::hypot(far_x, far_y) < dome_radius)) {
      throw InvalidArgument(
          "phantom design: dome_radius too small: a dome's rim must reach the chest wall all "
          "round its half of the rib cage");
    }
    if (dome_radius > std::min(h.x(), h.y()) + 0.06 + dome_offset_x) {
      throw InvalidArgument("phantom design: dome_radius reaches too far beyond the rib cage");
    }
  }
  const double cav_bottom = cavity_center.z() - 0.5 * cavity_size.z();
  const double cav_top = cavity_center.z() + 0.5 * cavity_size.z();
  for (double z : {right_diaphragm_top_z, left_diaphragm_top_z}) {
    if (z - dome_radius <= cav_bottom || z >= cav_top - 0.10) {
      throw InvalidArgument(
          "phantom design: a dome's rim must lie above the rib cage's bottom and its crest 10 cm "
          "below the top");
    }
  }
  requireFinite(heart_center, "heart_center");
  requirePositive(heart_radius, "heart_radius");
  requireFinite(mediastinum_center, "mediastinum_center");
  requirePositive(mediastinum_radius, "mediastinum_radius");
  requirePositive(mediastinum_length, "mediastinum_length");
  requireFinite(spine_center, "spine_center");
  requirePositive(spine_radius, "spine_radius");
  requirePositive(spine_length, "spine_length");
  const Vec3 cav_min = cavity_center - 0.5 * cavity_size;
  const Vec3 cav_max = cavity_center + 0.5 * cavity_size;
  if ((heart_center.array() - heart_radius < cav_min.array() - chest_wall_thickness).any() ||
      (heart_center.array() + heart_radius > cav_max.array() + chest_wall_thickness).any()) {
    throw InvalidArgument("phantom design: the heart must stay inside the chest wall's outer box");
  }
  if (spine_center.y() + spine_radius > cav_max.y() + chest_wall_thickness + 1e-12) {
    throw InvalidArgument("phantom design: the spine must stay inside the chest wall's outer box");
  }
  requireFinite(liver_bottom_z, "liver_bottom_z");
  requireFinite(liver_medial_x, "liver_medial_x");
  if (liver_medial_x > 0.0) {
    throw InvalidArgument("phantom design: liver_medial_x must not be left of the midline (> 0)");
  }
  requirePositive(liver_wall_gap, "liver_wall_gap");
  requirePositive(liver_round, "liver_round");
  requirePositive(abdomen_height, "abdomen_height");
  if (liver_bottom_z >= right_diaphragm_top_z - dome_radius - 0.02) {
    throw InvalidArgument("phantom design: liver_bottom_z must be 2 cm below the right dome's rim");
  }
  requireFinite(stomach_center, "stomach_center");
  requirePositive(stomach_semi_axes, "stomach_semi_axes");
  requireFinite(abdomen_center, "abdomen_center");
  requirePositive(abdomen_semi_axes, "abdomen_semi_axes");
  requireFinite(abdomen_expansion_center, "abdomen_expansion_center");
  if (!std::isfinite(abdomen_expansion) || abdomen_expansion < 0.0 || abdomen_expansion > 0.2) {
    throw InvalidArgument("phantom design: abdomen_expansion must be in [0, 0.2]");
  }
  if (abdomen_center.z() + abdomen_semi_axes.z() * (1.0 + abdomen_expansion) >=
      liver_bottom_z - abdomen_height - diaphragm_travel) {
    throw InvalidArgument(
        "phantom design: the abdominal contents must stay below the abdomen block at full inhale "
        "(abdomen_center, abdomen_semi_axes)");
  }
  requireFinite(tumour_center, "tumour_center");
  requirePositive(tumour_radius, "tumour_radius");
  requireFinite(upper_lobe_point, "upper_lobe_point");
  requireFinite(liver_point, "liver_point");
  requireFinite(body_anterior_point, "body_anterior_point");
  requireFinite(body_abdomen_point, "body_abdomen_point");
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
  if (!chest_wall_expansion.allFinite() || chest_wall_expansion.minCoeff() < 0.0 ||
      chest_wall_expansion.maxCoeff() > 0.1) {
    throw InvalidArgument("phantom design: chest_wall_expansion must be in [0, 0.1] per axis");
  }
  if (!std::isfinite(diaphragm_flattening) || diaphragm_flattening < 0.0 ||
      diaphragm_flattening > 0.5) {
    throw InvalidArgument("phantom design: diaphragm_flattening must be in [0, 0.5]");
  }
  if (!(dome_base_depth > 0.0) || !(dome_base_depth <= dome_radius)) {
    throw InvalidArgument("phantom design: dome_base_depth must be in (0, dome_radius]");
  }
  if (diaphragm_flattening * dome_base_depth > diaphragm_travel) {
    throw InvalidArgument(
        "phantom design: diaphragm_flattening x dome_base_depth must not exceed diaphragm_travel "
        "(the domes' base planes would rise on inhale)");
  }
  requireFinite(chest_wall_center, "chest_wall_center");
  if (!std::isfinite(chest_wall_lag) || chest_wall_lag < 0.0 || chest_wall_lag > 2.0) {
    throw InvalidArgument("phantom design: chest_wall_lag must be in [0, 2] s");
  }
  requirePositive(contour_spacing, "contour_spacing");
  requirePositive(contour_pixel, "contour_pixel");
  requirePositive(mesh_resolution, "mesh_resolution");
  requirePositive(body_mesh_resolution, "body_mesh_resolution");
}

std::vector<PhantomObstacle> phantomObstacles(const PhantomDesign& d) {
  d.validate();
  const Parts p = parts(d);
  std::vector<PhantomObstacle> out;
  const std::string down =
      "    motion: {type: respiration, direction: [0, 0, -1], travel: " + num(d.diaphragm_travel) +
      "}\n";
  // A CSG spec in the patient frame, written as the same solid posed at the centre of its bounds
  // (to the mm): the CSG node carries the opposite offset, so that the obstacle's frame (its label
  // in rviz) sits at the part, not at the patient origin.
  auto shape = [&](const std::string& name, const std::string& spec, const std::string& motion) {
    const Aabb b = parseShape(spec)->bounds();
    Vec3 at = 0.5 * (b.min + b.max);
    for (int k = 0; k < 3; ++k) at[k] = std::round(at[k] * 1000.0) / 1000.0;
    out.push_back({name, spec,
                   "  - name: " + name + "\n    type: shape\n    shape: \"" + spec + ":center=" +
                       vec(-at) + "\"\n    pose: {position: " + v3(at) + "}\n" + motion});
  };
  // An ellipsoid posed at its centre.
  auto ellipsoidObstacle = [&](const std::string& name, const Vec3& semi, const Vec3& centre,
                               const std::string& motion) {
    out.push_back({name, ellipsoid(semi, centre),
                   "  - name: " + name + "\n    type: shape\n    shape: \"ellipsoid:a=" +
                       num(semi.x()) + ",b=" + num(semi.y()) + ",c=" + num(semi.z()) +
                       "\"\n    pose: {position: " + v3(centre) + "}\n" + motion});
  };
  // Chest wall: the shell between the rib cage and its outer surface, open at the bottom; it
  // expands about a point in front of the spine at the apex level, behind the diaphragm.
  shape("chest_wall", csg("difference", {p.outer, p.cavity_ext}),
        "    motion: {type: respiration, travel: 0, expansion: " + v3(d.chest_wall_expansion) +
            ", center: " + v3(d.chest_wall_center) + ", lag: " + num(d.chest_wall_lag) + "}\n");
  // Hemidiaphragms: the upper half of each spherical shell, clipped at the chest wall's middle
  // surface (hidden in the wall: the body's particles on the wall's outer surface do not rest
  // on a dome's rim face, which would ask exact crease queries).
  // They descend and flatten: a translation T a and an SI scale 1 - f a about the base plane
  // dome_base_depth below the crest; the crest moves by (1 - f a) T a + f a depth, diaphragm_travel
  // at a = 1.
  const char* names[2] = {"diaphragm_right", "diaphragm_left"};
  const double tops[2] = {d.right_diaphragm_top_z, d.left_diaphragm_top_z};
  const double f = d.diaphragm_flattening;
  const double dome_travel = (d.diaphragm_travel - f * d.dome_base_depth) / (1.0 - f);
  for (int k = 0; k < 2; ++k) {
    const Vec3 base((k == 0 ? -1.0 : 1.0) * d.dome_offset_x, d.dome_center_y,
                    tops[k] - d.dome_base_depth);
    shape(names[k],
          csg("intersection",
              {csg("difference", {p.dome_outer[k], p.dome_inner[k]}), p.dome_upper[k], p.mid}),
          "    motion: {type: respiration, direction: [0, 0, -1], travel: " + num(dome_travel) +
              ", expansion: " + v3(Vec3(0.0, 0.0, -f)) + ", center: " + v3(base) + "}\n");
  }
  // Abdomen block under the liver (moves with the diaphragm: brings the liver back up).
  const Vec3 c = d.cavity_center;
  const Vec3 h = 0.5 * d.cavity_size;
  const double lx0 = c.x() - h.x() + d.liver_wall_gap, lx1 = d.liver_medial_x;
  const double ly0 = c.y() - h.y() + d.liver_wall_gap, ly1 = c.y() + h.y() - d.liver_wall_gap;
  const Vec3 ab_size(lx1 - lx0, ly1 - ly0, d.abdomen_height);
  const Vec3 ab_centre(0.5 * (lx0 + lx1), 0.5 * (ly0 + ly1),
                       d.liver_bottom_z - 0.5 * d.abdomen_height);
  out.push_back({"abdomen", box(ab_size, ab_centre),
                 "  - name: abdomen\n    type: box\n    half_extents: " + v3(0.5 * ab_size) +
                     "\n    pose: {position: " + v3(ab_centre) + "}\n" + down});
  ellipsoidObstacle("stomach", d.stomach_semi_axes, d.stomach_center, down);
  ellipsoidObstacle(
      "abdominal_contents", d.abdomen_semi_axes, d.abdomen_center,
      "    motion: {type: respiration, travel: 0, expansion: " + num(d.abdomen_expansion) +
          ", center: " + v3(d.abdomen_expansion_center) + "}\n");
  out.push_back({"heart", p.heart,
                 "  - name: heart\n    type: sphere\n    radius: " + num(d.heart_radius) +
                     "\n    pose: {position: " + v3(d.heart_center) + "}\n"});
  auto capsuleYaml = [&](const std::string& name, double r, double len, const Vec3& at) {
    return "  - name: " + name + "\n    type: capsule\n    radius: " + num(r) +
           "\n    length: " + num(len) + "\n    pose: {position: " + v3(at) + "}\n";
  };
  out.push_back({"mediastinum", p.mediastinum,
                 capsuleYaml("mediastinum", d.mediastinum_radius, d.mediastinum_length,
                             d.mediastinum_center)});
  out.push_back(
      {"spine", p.spine, capsuleYaml("spine", d.spine_radius, d.spine_length, d.spine_center)});
  const double couch_y = d.body_center.y() + 0.5 * d.body_size.y();
  out.push_back({"couch", "",
                 "  - name: couch\n    type: plane\n    normal: [0, -1, 0]\n    size: 0.3\n"
                 "    pose: {position: " +
                     v3(Vec3(0.0, couch_y, d.body_center.z())) + "}\n"});
  return out;
}

std::string phantomObstaclesYaml(const PhantomDesign& d) {
  std::string s = "obstacles:\n";
  for (const auto& o : phantomObstacles(d)) s += o.yaml;
  return s;
}

PhantomSpecs phantomSpecs(const PhantomDesign& d) {
  const std::vector<PhantomObstacle> obstacles = phantomObstacles(d);  // validates
  const Parts p = parts(d);
  const double big = 1.0;
  PhantomSpecs s;
  s.cavity = p.cavity;
  const std::string right_side = box(Vec3::Constant(big), Vec3(-0.5 * big, 0.0, 0.0));
  const std::string left_side = box(Vec3::Constant(big), Vec3(0.5 * big, 0.0, 0.0));
  // Lungs: the rib cage above each dome, on its side of the midline, minus both domes' solids,
  // the heart, the mediastinum and the spine.
  s.right_lung =
      csg("difference", {csg("intersection", {p.cavity, right_side, p.dome_upper[0]}),
                         p.dome_outer[0], p.dome_outer[1], p.heart, p.mediastinum, p.spine});
  s.left_lung =
      csg("difference", {csg("intersection", {p.cavity, left_side, p.dome_upper[1]}),
                         p.dome_outer[1], p.dome_outer[0], p.heart, p.mediastinum, p.spine});
  // Liver: under the right dome (its top the dome's underside; below the dome's rim the rib cage
  // alone bounds it), liver_wall_gap inside the rib
  // cage (continued downwards), right of liver_medial_x, down to liver_bottom_z, minus the left
  // dome (it crosses the midline) and the spine.
  const Vec3 c = d.cavity_center;
  const Vec3 h = 0.5 * d.cavity_size;
  const double g = d.liver_wall_gap;
  const double lx0 = c.x() - h.x() + g, lx1 = d.liver_medial_x;
  const double ly0 = c.y() - h.y() + g, ly1 = c.y() + h.y() - g;
  const double top = d.right_diaphragm_top_z + 0.1;  // above the dome: cut by its underside
  const std::string block =
      roundedBox(Vec3(lx1 - lx0, ly1 - ly0, top - d.liver_bottom_z), d.liver_round,
                 Vec3(0.5 * (lx0 + lx1), 0.5 * (ly0 + ly1), 0.5 * (top + d.liver_bottom_z)));
  const double low = c.z() - h.z() - 0.30;
  const std::string inner_ext = roundedBox(
      Vec3(d.cavity_size.x() - 2.0 * g, d.cavity_size.y() - 2.0 * g, c.z() + h.z() - low),
      d.cavity_round - g, Vec3(c.x(), c.y(), 0.5 * (c.z() + h.z() + low)));
  s.liver = csg(
      "difference",
      {csg("intersection", {csg("union", {p.dome_inner[0], p.dome_lower[0]}), block, inner_ext}),
       p.dome_outer[1], capsule(d.spine_radius + g, d.spine_length, d.spine_center)});
  s.tumour = sphere(d.tumour_radius, d.tumour_center);
  // Body: outer rounded box minus the chest wall's outer surface continued downwards.
  s.body = csg("difference", {roundedBox(d.body_size, d.body_round, d.body_center), p.hole});
  std::vector<std::string> all;
  for (const auto& o : obstacles)
    if (!o.spec.empty()) all.push_back(o.spec);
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
  if (!diaphragm_crest.allFinite()) {
    throw InvalidArgument("breathing monitor: diaphragm_crest is not finite");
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
  for (const auto& m : metrics) {
    s.volume_ratio[m.name] = m.volume_ratio;
    for (const auto& tp : m.tracked_points) s.points[m.name + "/" + tp.first] = tp.second;
  }
  const ObstacleView* dia = nullptr;
  for (const auto& v : obstacles)
    if (v.name == o.diaphragm_obstacle) dia = &v;
  if (!dia) throw NotFound("breathing monitor: no obstacle '" + o.diaphragm_obstacle + "'");
  // The crest as a material point of the obstacle: its local position from the first sample's
  // placement (x = scale .* (R x_l) + t, ObstacleView), then moved by each placement.
  if (!have_ref_) {
    crest_local_ = dia->pose.linear().transpose() *
                   (o.diaphragm_crest - dia->pose.translation()).cwiseQuotient(dia->scale);
    have_ref_ = true;
  }
  s.diaphragm_z =
      (dia->scale.cwiseProduct(dia->pose.linear() * crest_local_) + dia->pose.translation()).z();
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

std::vector<ValidationRow> phantomValidation(const BreathingMonitor& monitor,
                                             const PhantomValidationInputs& in) {
  const BreathingMonitorOptions& o = monitor.options();
  const BreathingSummary sum = monitor.summary();  // throws when the window is empty
  if (sum.cycles < 1) throw InvalidArgument("phantom validation: no complete breathing cycle");
  std::vector<const BreathingSample*> w;
  for (const auto& s : monitor.samples())
    if (s.time >= o.settle) w.push_back(&s);
  const double t0 = w.front()->time;
  auto point = [&](const BreathingSample& s, const std::string& name) {
    const auto it = s.points.find(name);
    if (it == s.points.end()) throw NotFound("phantom validation: no tracked point '" + name + "'");
    return it->second;
  };
  auto peakToPeak = [&](const std::string& name) {
    Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
    for (const auto* s : w) {
      lo = lo.cwiseMin(point(*s, name));
      hi = hi.cwiseMax(point(*s, name));
    }
    return Vec3(hi - lo);
  };
  // Mean over the complete cycles of the per-cycle peak-to-peak of one coordinate.
  auto perCycle = [&](const std::string& name, int axis) {
    double total = 0.0;
    for (int c = 0; c < sum.cycles; ++c) {
      double lo = kInf, hi = -kInf;
      for (const auto* s : w) {
        if (s->time < t0 + c * o.period - 1e-9 || s->time > t0 + (c + 1) * o.period + 1e-9)
          continue;
        lo = std::min(lo, point(*s, name)[axis]);
        hi = std::max(hi, point(*s, name)[axis]);
      }
      total += hi - lo;
    }
    return total / sum.cycles;
  };
  std::vector<ValidationRow> rows;
  auto row = [&](const std::string& name, double v, double lo, double hi, const std::string& unit,
                 const std::string& source, const std::string& detail = std::string()) {
    ValidationRow r;
    r.name = name;
    r.value = v;
    r.lo = lo;
    r.hi = hi;
    r.unit = unit;
    r.source = source;
    r.met = v >= lo && v <= hi;
    r.detail = detail;
    rows.push_back(r);
  };
  const std::string seppen = "Seppenwoolde et al. 2002";
  const Vec3 t = 1e3 * sum.tumour_amplitude;
  row("tumour SI (lower lobe)", t.z(), 8.0, 16.0, "mm", seppen);
  row("tumour LR", t.x(), 0.0, 4.0, "mm", seppen);
  row("tumour AP", t.y(), 0.0, 4.0, "mm", seppen);
  // SI profile, apex to base.
  std::string detail;
  bool rising = true;
  double prev = -kInf;
  for (const auto& name : in.profile_points) {
    const double a = 1e3 * peakToPeak(name).z();
    detail += (detail.empty() ? "" : ", ") + num(std::round(a * 10.0) / 10.0);
    rising = rising && a > prev;
    prev = a;
  }
  ValidationRow prof;
  prof.name =
      "SI amplitude rising apex -> base (" + std::to_string(in.profile_points.size()) + " points)";
  prof.value = rising ? 1.0 : 0.0;
  prof.lo = 1.0;
  prof.hi = 1.0;
  prof.unit = "(1 = rising)";
  prof.source = seppen;
  prof.met = rising && in.profile_points.size() >= 5;
  prof.detail = detail + " mm";
  rows.push_back(prof);
  row("upper-lobe point SI", 1e3 * sum.upper_amplitude.z(), 0.0, 5.0, "mm", seppen);
  // Hysteresis over the last complete cycle.
  {
    const double c0 = t0 + (sum.cycles - 1) * o.period;
    std::vector<const BreathingSample*> cyc;
    for (const auto* s : w)
      if (s->time >= c0 - 1e-9 && s->time <= c0 + o.period + 1e-9) cyc.push_back(s);
    std::size_t peak = 0;
    for (std::size_t k = 0; k < cyc.size(); ++k)
      if (cyc[k]->tumour.z() < cyc[peak]->tumour.z()) peak = k;  // inhale: the tumour is lowest
    double zlo = kInf, zhi = -kInf;
    for (const auto* s : cyc) {
      zlo = std::min(zlo, s->tumour.z());
      zhi = std::max(zhi, s->tumour.z());
    }
    // (x, y) of a branch (samples [a, b) in time order) where it first crosses z.
    auto at = [&](std::size_t a, std::size_t b, double z, Vec3* out) {
      for (std::size_t k = a; k + 1 < b; ++k) {
        const double z0 = cyc[k]->tumour.z(), z1 = cyc[k + 1]->tumour.z();
        if ((z0 - z) * (z1 - z) <= 0.0 && z0 != z1) {
          const double f = (z - z0) / (z1 - z0);
          *out = cyc[k]->tumour + f * (cyc[k + 1]->tumour - cyc[k]->tumour);
          return true;
        }
      }
      return false;
    };
    double hyst = 0.0;
    for (int q = 0; q <= 12; ++q) {
      const double z = zlo + (0.2 + 0.6 * q / 12.0) * (zhi - zlo);
      Vec3 pi, pe;
      if (at(0, peak + 1, z, &pi) && at(peak, cyc.size(), z, &pe))
        hyst = std::max(hyst, (pi - pe).head<2>().norm());
    }
    row("hysteresis (tumour inhale/exhale paths)", 1e3 * hyst, 1.0, 3.0, "mm", seppen);
  }
  row("tidal volume", 1e3 * sum.lung_volume_change, 0.4, 0.7, "L",
      "quiet breathing of an adult, ~0.5 L (ICRP 66 reference values)");
  {
    double v = 0.0;
    int n = 0;
    for (const auto* s : w)
      if (s->amplitude < 0.01) {
        v += s->lung_volume;
        ++n;
      }
    const double rel = n > 0 && in.lung_boundary_volume > 0.0
                           ? 100.0 * (v / n / in.lung_boundary_volume - 1.0)
                           : kInf;
    row("lung volume at end-exhale vs its boundary", rel, -2.0, 2.0, "%",
        "model consistency with the planning contours (issue #14)");
  }
  row("anterior chest AP", 1e3 * sum.body_anterior_rise, 2.0, 6.0, "mm",
      "chest wall A-P 4.2-5.4 mm between breath holds (Lowanichkiattikul et al. 2016)");
  row("abdomen AP", 1e3 * perCycle(in.abdomen_point, 1), 5.0, 15.0, "mm",
      "issue #14 band (source not verified here)");
  row("liver dome SI", 1e3 * peakToPeak(in.liver_dome_point).z(), 10.0, 20.0, "mm",
      "diaphragm / liver dome motion in quiet breathing, ~10-20 mm (Balter et al. 1996)");
  {
    double drift = 0.0;
    for (const auto* s : w) {
      const auto it = s->volume_ratio.find(in.liver_organ);
      if (it != s->volume_ratio.end()) drift = std::max(drift, std::abs(it->second - 1.0));
    }
    row("liver volume change", 100.0 * drift, 0.0, 1.0, "%",
        "soft tissue is nearly incompressible (Poisson ratio 0.45-0.49)");
  }
  // The tumour at time t, linearly interpolated between the samples (false outside them): the
  // samples need not fall on a grid with the period (a scaled scene's step).
  const auto& all = monitor.samples();
  auto tumourAt = [&all](double t, Vec3* out) {
    if (all.empty() || t < all.front().time - 1e-9 || t > all.back().time + 1e-9) return false;
    auto it = std::lower_bound(all.begin(), all.end(), t,
                               [](const auto& smp, double v) { return smp.time < v; });
    if (it == all.end()) --it;
    const std::size_t hi = static_cast<std::size_t>(it - all.begin());
    if (hi == 0 || all[hi].time <= t) {
      *out = all[hi].tumour;
      return true;
    }
    const auto& p = all[hi - 1];
    const auto& q = all[hi];
    const double f = (t - p.time) / (q.time - p.time);
    *out = p.tumour + f * (q.tumour - p.tumour);
    return true;
  };
  // [mm] The largest distance between the tumour at the samples in [from, to) and the tumour
  // `shift` later (inf without any pair).
  auto apart = [&](double from, double to, double shift) {
    double worst = 0.0;
    std::size_t pairs = 0;
    for (const auto& smp : all) {
      if (smp.time < from - 1e-9) continue;
      if (smp.time >= to - 1e-9) break;
      Vec3 other;
      if (!tumourAt(smp.time + shift, &other)) continue;
      worst = std::max(worst, (other - smp.tumour).norm());
      ++pairs;
    }
    return pairs > 0 ? 1e3 * worst : kInf;
  };
  const double last0 = t0 + (sum.cycles - 1) * o.period;
  row("cycle-to-cycle (tumour, after the first cycle)",
      apart(std::max(last0, t0 + o.period), kInf, -o.period), 0.0, 0.2, "mm",
      "model repeatability (issue #14)");
  // The start: a model that starts from equilibrium repeats its first cycle; a settling
  // transient is the difference of the tumour's positions one period apart in the first cycle.
  const double first = all.empty() ? 0.0 : all.front().time;
  row("settling (tumour, first cycle against the second)", apart(first, first + o.period, o.period),
      0.0, 1.0, "mm", "the model starts from equilibrium (issue #14: no transient above 1 mm)");
  return rows;
}

std::string validationText(const std::vector<ValidationRow>& rows) {
  std::ostringstream os;
  os << "validation (docs/phantom.md):\n";
  for (const auto& r : rows) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.2f", r.value);
    os << "  " << r.name << ": " << buf << " " << r.unit << "  (band ";
    if (std::isinf(r.lo) && r.lo < 0) {
      os << "<= " << num(r.hi);
    } else {
      os << num(r.lo) << " to " << num(r.hi);
    }
    os << ")  " << (r.met ? "met" : "NOT MET");
    if (!r.detail.empty()) os << "  [" << r.detail << "]";
    os << "\n";
  }
  return os.str();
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
