// An obstacle of a scene / patient config (type, geometry, pose, contact, motion).
#include "scene_sections.hpp"

namespace particle_organ_model {
namespace core {
namespace config_yaml {

ObstacleConfig readObstacle(Reader r, const std::string& base_dir) {
  ObstacleConfig c;
  r.expectMap();
  c.name = r.required("name").asString();
  if (c.name.empty()) r.failKey("name", "must not be empty");
  if (!r.has("type")) r.fail("missing required key 'type'");
  const std::string type =
      r.choice("type", "", {"plane", "sphere", "capsule", "box", "mesh", "shape"});
  for (auto t :
       {ObstacleConfig::Type::kPlane, ObstacleConfig::Type::kSphere, ObstacleConfig::Type::kCapsule,
        ObstacleConfig::Type::kBox, ObstacleConfig::Type::kMesh, ObstacleConfig::Type::kShape}) {
    if (type == obstacleTypeName(t)) c.type = t;
  }
  if (r.has("pose")) c.pose = readPose(r.child("pose"));
  c.restitution = r.number("restitution", 0.0, 0.0, 1.0);
  c.friction = r.number("friction", 0.0, 0.0, 1e3);
  if (c.type == ObstacleConfig::Type::kPlane) {
    Vec3 n = r.vec3("normal", Vec3::UnitZ());
    if (!(n.norm() > 1e-12)) r.failKey("normal", "must be a non-zero vector");
    c.normal = n.normalized();
    c.size = r.number("size", c.size, 0.0, 100.0, true);
  } else if (c.type == ObstacleConfig::Type::kSphere) {
    c.radius = r.required("radius").asDouble();
    if (!(c.radius > 0.0 && c.radius < 100.0)) r.failKey("radius", "must be in (0, 100) m");
  } else if (c.type == ObstacleConfig::Type::kCapsule) {
    c.radius = r.required("radius").asDouble();
    if (!(c.radius > 0.0 && c.radius < 100.0)) r.failKey("radius", "must be in (0, 100) m");
    c.length = r.number("length", 0.0, 0.0, 100.0);
  } else if (c.type == ObstacleConfig::Type::kBox) {
    c.half_extents = r.required("half_extents").asVec3();
    if ((c.half_extents.array() <= 0.0).any())
      r.failKey("half_extents", "every half extent must be > 0");
  } else if (c.type == ObstacleConfig::Type::kMesh) {
    c.mesh_file = resolvePath(base_dir, r.required("file").asString());
    c.mesh_units = readUnits(r, "units", LengthUnit::kMillimetre);
  } else if (c.type == ObstacleConfig::Type::kShape) {
    c.shape = r.required("shape").asString();
  }
  if (c.type == ObstacleConfig::Type::kMesh || c.type == ObstacleConfig::Type::kShape) {
    c.contact_grid = r.number("contact_grid", c.contact_grid, 0.0, 0.05);
    if (c.contact_grid > 0.0 && c.contact_grid < 5e-4)
      r.failKey("contact_grid", "must be 0 (no grid) or in [0.0005, 0.05] m, got " +
                                    std::to_string(c.contact_grid));
    c.contact_tolerance = r.number("contact_tolerance", c.contact_tolerance, 0.0, 0.01, true);
  }
  if (r.has("motion")) c.motion = readMotion(r.child("motion"), base_dir);
  r.finish();
  return c;
}

}  // namespace config_yaml

const char* obstacleTypeName(ObstacleConfig::Type type) {
  switch (type) {
    case ObstacleConfig::Type::kPlane:
      return "plane";
    case ObstacleConfig::Type::kSphere:
      return "sphere";
    case ObstacleConfig::Type::kCapsule:
      return "capsule";
    case ObstacleConfig::Type::kBox:
      return "box";
    case ObstacleConfig::Type::kMesh:
      return "mesh";
    case ObstacleConfig::Type::kShape:
      return "shape";
  }
  return "?";
}

}  // namespace core
}  // namespace particle_organ_model
