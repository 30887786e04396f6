/// @file parameters.hpp
/// The parameters a calibration can fit, addressed by a path into the scene (docs/calibration.md):
///   organs.<organ>.stiffness | kd | drag | lj_e | bulk_modulus
///   organs.<organ>.zones.<zone>.stiffness | drag | lj_e
///   obstacles.<obstacle>.travel | expansion
///   respiration.amplitude | period | phi | phase | baseline
///   contact.e
/// (stiffness = the spring ks [N/m]; lj_e = the LJ depth e [J]; travel [m]; phi [rad] is Lujan's
/// phase, phase [cycles] the sinusoid's). Each comes with bounds, from a spec such as
/// `organs.liver.stiffness=[5,50]` (organ_tool calibrate --params) or from the scene's
/// `calibration: {params: {path: [lower, upper]}}` block. Parameters that must be positive
/// (stiffness, kd, drag, lj_e, bulk_modulus, period, contact.e) with a lower bound > 0 are scaled
/// logarithmically by the optimiser, the others linearly.
#pragma once

#include <string>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {

struct SceneConfig;

struct ParameterSpec {
  std::string path;    ///< e.g. "organs.liver.zones.upper.stiffness"
  double lower = 0.0;  ///< bound, in the parameter's SI unit
  double upper = 0.0;
  bool log_scale = false;  ///< set by resolveParameters()
};

/// Parse `path=[lower,upper]` items separated by ';' or by commas outside brackets.
/// @throw InvalidArgument naming the item: no '=', bounds that are not two finite numbers in
///        brackets, lower >= upper ("bounds inverted"), a path given twice.
std::vector<ParameterSpec> parseParameterSpecs(const std::string& spec);

/// The `calibration` block of a scene's YAML text (empty when it has none).
/// @throw ParseError (not YAML), ConfigError naming the key (calibration.params.<path>: bounds).
std::vector<ParameterSpec> calibrationBlockParameters(const std::string& scene_yaml,
                                                      const std::string& source = "<string>");

/// Check every path against the scene and set log_scale. @throw InvalidArgument naming the path
/// and why: an unknown field, organ, zone or obstacle (listing the known ones), a parameter the
/// scene does not set (a spring ks of an LJ organ, a zone without that key: its start value),
/// a respiration field of another model, a start value outside the bounds.
void resolveParameters(const SceneConfig& scene, std::vector<ParameterSpec>* params);

/// The current value of a parameter in a scene. @throw InvalidArgument as resolveParameters().
double parameterValue(const SceneConfig& scene, const std::string& path);
/// Set it. @throw InvalidArgument as resolveParameters().
void setParameterValue(SceneConfig* scene, const std::string& path, double value);

/// The scene's YAML text (`scene` parsed from it) with the parameters replaced by `values` (the
/// keys the scene reader reads; the comments of the input are not kept).
/// @throw ParseError, InvalidArgument.
std::string writeParameters(const std::string& scene_yaml, const SceneConfig& scene,
                            const std::vector<ParameterSpec>& params,
                            const std::vector<double>& values);

}  // namespace core
}  // namespace particle_organ_model
