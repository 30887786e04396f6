// An organ of a scene / patient config: its boundary source, fill, layers, links, zones,
// tracked points and surface options.
#include "particle_organ_model/core/common/format.hpp"
#include "particle_organ_model/core/shapes/rtstruct.hpp"
#include "scene_sections.hpp"

namespace particle_organ_model {
namespace core {
namespace config_yaml {

namespace {

ZoneParams readZoneParams(Reader& r) {
  ZoneParams p;
  p.mass = r.optNumber("mass", 0.0, 1e3, true);
  p.radius = r.optNumber("radius", 0.0, 1.0, true);
  p.ks = r.optNumber("ks", 0.0, 1e9);
  p.kd = r.optNumber("kd", 0.0, 1e6);
  p.cohesion = r.optNumber("cohesion", 0.0, kInf, true);
  p.drag = r.optNumber("drag", 0.0, 1e6);
  if (r.has("lj")) {
    Reader lj = r.child("lj");
    lj.expectMap();
    p.lj_m = lj.optNumber("m", 0.0, 64.0, true);
    p.lj_n = lj.optNumber("n", 0.0, 64.0, true);
    p.lj_e = lj.optNumber("e", 0.0, 1e3);
    lj.finish();
  }
  return p;
}

LinkConfig readLinks(Reader r) {
  LinkConfig l;
  r.expectMap();
  const std::string mode = r.choice("mode", "lj", {"springs", "lj"});
  l.mode = mode == "springs" ? LinkMode::kSprings : LinkMode::kLennardJones;
  l.drag = r.number("drag", 0.0, 0.0, 1e6);
  if (r.has("springs")) {
    Reader s = r.child("springs");
    s.expectMap();
    l.ks = s.optNumber("ks", 0.0, 1e9);
    l.kd = s.number("kd", l.kd, 0.0, 1e6);
    l.cohesion = s.number("cohesion", l.cohesion, 0.0, kInf, true);
    l.link_range = s.number("range", l.link_range, 1.0, 3.0);
    s.finish();
  }
  if (r.has("lj")) {
    Reader s = r.child("lj");
    s.expectMap();
    l.lj_m = s.optNumber("m", 0.0, 64.0, true);
    l.lj_n = s.optNumber("n", 0.0, 64.0, true);
    l.lj_e = s.optNumber("e", 0.0, 1e3, true);
    l.cutoff = s.number("cutoff", l.cutoff, 1.0, 3.0, true);
    s.finish();
    if (l.lj_m && l.lj_n && !(*l.lj_m > *l.lj_n)) s.fail("m must be greater than n");
  }
  r.finish();
  return l;
}

/// `rtstruct: FILE` + `roi: NAME` of an organ or a zone: the file resolved against the config's
/// directory, read now so that a missing file, an unknown ROI (the message lists the ROIs
/// present) or an ROI without closed contours (only markers or open contours) is a config error
/// at that key. DICOM contours are in millimetres: `units` does not apply.
void readRtStructSource(Reader& r, const std::string& base_dir, std::string* file,
                        std::string* roi) {
  *file = resolvePath(base_dir, r.child("rtstruct").asString());
  if (!r.has("roi")) r.failKey("roi", "required with 'rtstruct' (the ROI name)");
  *roi = r.child("roi").asString();
  if (roi->empty()) r.failKey("roi", "must not be empty");
  if (r.has("units"))
    r.failKey("units", "not used with 'rtstruct' (DICOM contours are in millimetres)");
  try {
    contourStackFromRoi(readRtStructRoi(*file, *roi));
  } catch (const Error& e) {
    const bool file_error =
        e.code() == ErrorCode::kFileNotFound || e.code() == ErrorCode::kParseError;
    r.failKey(file_error ? "rtstruct" : "roi", e.what());
  }
}

}  // namespace

/// `tracked_points`: a list of `{name, position: [x, y, z]}` or `{rtstruct: FILE, roi: NAME}`
/// (the ROI's point marker, read now; `name` defaults to the ROI name).
std::vector<TrackedPointConfig> readTrackedPoints(Reader ts, const std::string& base_dir) {
  if (!ts.node().IsSequence()) ts.fail("must be a list");
  std::vector<TrackedPointConfig> out;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    Reader t = ts.at(i);
    t.expectMap();
    TrackedPointConfig tc;
    if (t.has("rtstruct")) {
      if (t.has("position")) t.failKey("position", "give position or rtstruct, not both");
      tc.rtstruct_file = resolvePath(base_dir, t.child("rtstruct").asString());
      tc.roi = t.required("roi").asString();
      tc.name = t.string("name", tc.roi);
      try {
        tc.position = readRtStructMarker(tc.rtstruct_file, tc.roi);
      } catch (const Error& e) {
        // A file that is missing or not an RTSTRUCT is named under `rtstruct`, the rest under
        // `roi`.
        const bool file =
            e.code() == ErrorCode::kFileNotFound || e.code() == ErrorCode::kParseError;
        t.failKey(file ? "rtstruct" : "roi", e.what());
      }
    } else {
      tc.name = t.required("name").asString();
      tc.position = t.required("position").asVec3();
    }
    t.finish();
    out.push_back(tc);
  }
  return out;
}

/// An organ's `layers` or a layer file's: the one layer reader (LayerConfig's rule).
std::vector<LayerConfig> readLayers(Reader ls) {
  if (!ls.node().IsSequence() || ls.size() < 1) ls.fail("must be a non-empty list of layers");
  std::vector<LayerConfig> layers;
  for (std::size_t i = 0; i < ls.size(); ++i) {
    Reader l = ls.at(i);
    l.expectMap();
    LayerConfig lc;
    lc.name = l.string("name", "layer" + std::to_string(i));
    if (lc.name.empty()) l.failKey("name", "must not be empty");
    lc.radius = l.required("radius").asDouble();
    if (!(lc.radius > 0.0 && lc.radius < 1.0)) l.failKey("radius", "must be in (0, 1) m");
    lc.density = l.number("density", 0.0, 0.0, 1e5, true);
    lc.mass = l.number("mass", 0.0, 0.0, 1e3, true);
    if (l.has("density") && l.has("mass")) l.failKey("mass", "give density or mass, not both");
    lc.band_min = l.number("band_min", -1.0, 0.0, 10.0);
    if (l.has("band_max")) {
      lc.band_max = l.number("band_max", kInf, 0.0, kInf, true);
      lc.band_max_set = true;
    }
    if (l.has("lj")) {
      Reader lj = l.child("lj");
      lj.expectMap();
      lc.lj_m = lj.optNumber("m", 0.0, 64.0, true);
      lc.lj_n = lj.optNumber("n", 0.0, 64.0, true);
      lc.lj_e = lj.optNumber("e", 0.0, 1e3, true);
      lj.finish();
      if (lc.lj_m && lc.lj_n && !(*lc.lj_m > *lc.lj_n)) {
        lj.failKey("m", "must be greater than lj.n (m " + formatNumber(*lc.lj_m) + ", n " +
                            formatNumber(*lc.lj_n) + ")");
      }
    }
    l.finish();
    layers.push_back(lc);
  }
  return layers;
}

OrganConfig readOrgan(Reader r, const std::string& base_dir) {
  OrganConfig o;
  r.expectMap();
  o.name = r.required("name").asString();
  if (o.name.empty()) r.failKey("name", "must not be empty");
  int sources = 0;
  if (r.has("shape")) {
    o.shape = r.child("shape").asString();
    ++sources;
  }
  if (r.has("mesh")) {
    o.mesh_file = resolvePath(base_dir, r.child("mesh").asString());
    ++sources;
  }
  if (r.has("model")) {
    o.model_file = resolvePath(base_dir, r.child("model").asString());
    ++sources;
  }
  const bool rtstruct = r.has("rtstruct");
  if (rtstruct) ++sources;
  if (sources != 1) r.fail("needs exactly one boundary source: shape, mesh, rtstruct or model");
  if (rtstruct) {
    readRtStructSource(r, base_dir, &o.rtstruct_file, &o.roi);
  } else if (r.has("roi")) {
    r.failKey("roi", "only with 'rtstruct' (the RTSTRUCT file it names an ROI of)");
  }
  o.mesh_units = readUnits(r, "units", LengthUnit::kMillimetre);
  if (r.has("pose")) o.pose = readPose(r.child("pose"));
  o.fill = r.choice("fill", "reconstruct", {"reconstruct", "lattice"}) == "lattice"
               ? FillMode::kLattice
               : FillMode::kReconstruct;
  o.density = r.number("density", o.density, 0.0, 1e5, true);
  o.seed = static_cast<std::uint64_t>(r.integer("seed", 1, 0, 1 << 30));
  o.initial_velocity = r.vec3("velocity", Vec3::Zero());
  o.relax_steps = r.integer("relax_steps", 0, 0, 1000000);
  o.fill_grow_time = r.number("fill_grow_time", o.fill_grow_time, 0.0, 100.0, true);
  o.bulk_modulus = r.number("bulk_modulus", 0.0, 0.0, 1e12);
  o.edge_radius_ratio = r.number("edge_radius_ratio", o.edge_radius_ratio, 0.05, 1.0);
  if (o.model_file.empty()) {
    o.precision = r.number("precision", 0.0, 0.0, 1.0, true);
    if (!r.has("layers") && !(o.precision > 0.0))
      r.fail("needs 'layers' or 'precision' (the skin radius of the default layers)");
  }
  if (o.model_file.empty() && r.has("layers")) {
    o.layers = readLayers(r.child("layers"));
  } else if (r.has("layers")) {
    r.failKey("layers", "not allowed with 'model' (the saved model has its layers)");
  }
  if (r.has("links")) o.links = readLinks(r.child("links"));
  if (r.has("zones")) {
    Reader zs = r.child("zones");
    if (!zs.node().IsSequence()) zs.fail("must be a list of zones");
    for (std::size_t i = 0; i < zs.size(); ++i) {
      Reader z = zs.at(i);
      z.expectMap();
      ZoneConfig zc;
      zc.name = z.required("name").asString();
      int kinds = 0;
      if (z.has("layer")) {
        zc.kind = ZoneConfig::Kind::kLayer;
        zc.layer = z.child("layer").asString();
        ++kinds;
      }
      if (z.has("shape")) {
        zc.kind = ZoneConfig::Kind::kShape;
        zc.shape = z.child("shape").asString();
        ++kinds;
      }
      if (z.has("surface")) {
        zc.kind = ZoneConfig::Kind::kSurface;
        zc.surface_file = resolvePath(base_dir, z.child("surface").asString());
        ++kinds;
      }
      const bool rtstruct = z.has("rtstruct");
      if (rtstruct) {
        zc.kind = ZoneConfig::Kind::kSurface;
        ++kinds;
      }
      if (kinds != 1) z.fail("needs exactly one of: layer, shape, surface, rtstruct");
      if (rtstruct) {
        readRtStructSource(z, base_dir, &zc.rtstruct_file, &zc.roi);
      } else if (z.has("roi")) {
        z.failKey("roi", "only with 'rtstruct' (the RTSTRUCT file it names an ROI of)");
      }
      zc.surface_units = readUnits(z, "units", LengthUnit::kMillimetre);
      if (z.has("pose")) zc.pose = readPose(z.child("pose"));
      zc.params = readZoneParams(z);
      z.finish();
      o.zones.push_back(zc);
    }
  }
  if (r.has("tracked_points"))
    o.tracked_points = readTrackedPoints(r.child("tracked_points"), base_dir);
  if (r.has("surface")) {
    Reader s = r.child("surface");
    s.expectMap();
    o.surface.k = s.integer("k", o.surface.k, 1, 32);
    o.surface.power = s.number("power", o.surface.power, 0.0, 8.0);
    o.surface.resolution = s.number("resolution", 0.0, 0.0, 1.0);
    o.surface.implicit = s.boolean("implicit", false);
    o.surface.implicit_cell = s.number("implicit_cell", 0.0, 0.0, 1.0);
    if (s.has("color")) {
      const Vec3 c = s.child("color").asVec3();
      if (!(c.minCoeff() >= 0.0 && c.maxCoeff() <= 1.0))
        s.child("color").fail("RGB components must be in [0, 1]");
      o.surface.color = c;
    }
    o.surface.alpha = s.number("alpha", -1.0, 0.0, 1.0);
    o.surface.particle_markers = s.boolean("particle_markers", true);
    s.finish();
  }
  if (r.has("attach")) {
    Reader a = r.child("attach");
    a.expectMap();
    Reader names = a.required("obstacles");
    if (!names.node().IsSequence() || names.size() == 0)
      names.fail("must be a non-empty list of obstacle names");
    for (std::size_t i = 0; i < names.size(); ++i)
      o.attach.obstacles.push_back(names.at(i).asString());
    a.required("stiffness");
    o.attach.stiffness = a.number("stiffness", 0.0, 0.0, 1e9, true);
    o.attach.damping = a.number("damping", 0.0, 0.0, 1e9);
    o.attach.band = a.number("band", 0.0, 0.0, 1.0);
    a.finish();
  }
  r.finish();
  return o;
}

}  // namespace config_yaml

const char* fillModeName(FillMode fill) {
  return fill == FillMode::kLattice ? "lattice" : "reconstruct";
}

std::vector<LayerConfig> parseLayerConfigs(const std::string& yaml_text,
                                           const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ParseError(source + ": malformed YAML: " + e.what());
  }
  config_yaml::Reader r(root, "", source);
  if (!root.IsMap()) r.fail("the top level must be a map with key 'layers'");
  const bool has_layers = r.has("layers");
  r.finish();  // an unknown top-level key first: it may be the misspelt 'layers'
  if (!has_layers) r.fail("missing required key 'layers' (a list, innermost first)");
  return config_yaml::readLayers(r.child("layers"));
}

}  // namespace core
}  // namespace particle_organ_model
