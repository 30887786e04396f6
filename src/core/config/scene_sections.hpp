// The section readers of a scene / patient config, one file each; parseScene (scene.cpp)
// composes them. Private to src/core/config/.
#pragma once

#include <string>
#include <vector>

#include "particle_organ_model/core/config/scene.hpp"
#include "yaml_reader.hpp"

namespace particle_organ_model {
namespace core {
namespace config_yaml {

// motion_config.cpp
/// An obstacle's `motion` (static, keyframes, respiration).
MotionConfig readMotion(Reader r, const std::string& base_dir);
/// The scene's `respiration` driver.
RespirationConfig readRespiration(Reader r, const std::string& base_dir);

// organ_config.cpp
/// One entry of `organs` (boundary source, fill, layers, links, zones, tracked points, surface).
OrganConfig readOrgan(Reader r, const std::string& base_dir);
/// An organ's `layers` or a layer file's: the one layer reader (LayerConfig's rule).
std::vector<LayerConfig> readLayers(Reader ls);
/// `tracked_points` of an organ or of the scene.
std::vector<TrackedPointConfig> readTrackedPoints(Reader ts, const std::string& base_dir);

// target_config.cpp
/// `targets` (checked against the organs in SceneConfig::validate()).
std::vector<TargetConfig> readTargets(Reader ts);

// obstacle_config.cpp
/// One entry of `obstacles`.
ObstacleConfig readObstacle(Reader r, const std::string& base_dir);

}  // namespace config_yaml

}  // namespace core
}  // namespace particle_organ_model
