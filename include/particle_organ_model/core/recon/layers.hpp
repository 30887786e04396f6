/// @file layers.hpp
/// The layers of a reconstructed organ (Jaillet, Shariat, Vandorpe, section 2.2, Fig. 1): from
/// the inside out, a nucleus of big particles far from the boundary, a derm of medium particles
/// and a skin of small particles next to the boundary. Any number of layers is allowed.
///
/// A layer owns a distance band: the centre of each of its particles lies at a depth
/// d = -signedDistance(p) in [band_min, band_max) below the boundary. Bands are disjoint and
/// ordered (an outer layer is shallower), so layers never mix.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/engine/lennard_jones.hpp"

namespace particle_organ_model {
namespace core {

/// One layer's particles and interaction parameters. Index 0 is the innermost layer.
struct Layer {
  std::string name;     ///< "nucleus", "derm", "skin", ...
  double radius = 0.0;  ///< particle radius R [m], > 0
  /// Density [kg/m^3] used when `mass` is 0: mass = density * 4/3 pi R^3. Soft tissue ~1060.
  double density = 1060.0;
  double mass = 0.0;  ///< particle mass [kg]; 0 = derived from `density`
  /// Distance band of the particle centres below the boundary [m]: band_min <= d < band_max,
  /// band_min >= radius (the sphere lies inside), band_max = +inf for the innermost layer.
  double band_min = 0.0;
  double band_max = std::numeric_limits<double>::infinity();
  /// Generalized Lennard-Jones exponents m > n > 0 and depth e [J] (MODEL.md):
  /// E(r) = e/(m-n) [n (r0/r)^m - m (r0/r)^n], r0 = R_i + R_j.
  double lj_m = 12.0;
  double lj_n = 6.0;
  double lj_e = 0.0;  ///< [J], > 0 (defaultLayers() derives it from a Young's modulus)

  /// Particle mass [kg]: `mass` if set, else density * 4/3 pi R^3.
  double particleMass() const;
  /// Particle volume 4/3 pi R^3 [m^3].
  double particleVolume() const;
  /// LJ stiffness at the equilibrium distance for a pair of this layer [N/m]:
  /// k = E''(r0) = e m n / r0^2 with r0 = 2R.
  double stiffness() const;

  /// Checks the ranges; the message names the key with `prefix` (e.g. "layers[2].radius").
  /// @throw ConfigError naming the bad key.
  void validate(const std::string& prefix = "layer") const;
};

/// Checks every layer and the stack: at least one layer, unique names, bands disjoint and
/// ordered from the inside out (layers[k+1].band_max <= layers[k].band_min).
/// @throw ConfigError naming the bad key ("layers[1].band_max").
void validateLayers(const std::vector<Layer>& layers);

/// The LJ law between a particle of layer a and one of layer b (the engine's LjPairParams):
/// r0 = 0 (i.e. R_i + R_j), e = sqrt(e_a e_b), m = (m_a + m_b)/2, n = (n_a + n_b)/2
/// (Lorentz-Berthelot-like mixing; equal to the layer's own law when a == b), cutoff 2 r0.
/// The World builds its zone table with this so that the model it animates is the one
/// that was reconstructed.
LjPairParams layerPairParams(const Layer& a, const Layer& b);

/// How defaultLayers() derives the three default layers from one precision p [m].
struct LayerDefaults {
  double skin_ratio = 1.0;       ///< skin radius = skin_ratio * p
  double derm_ratio = 2.0;       ///< derm radius = derm_ratio * p
  double nucleus_ratio = 4.0;    ///< nucleus radius = nucleus_ratio * p (upper bound)
  double skin_thickness = 1.0;   ///< skin shell thickness, in skin diameters
  double derm_thickness = 1.0;   ///< derm shell thickness, in derm diameters
  double density = 1060.0;       ///< [kg/m^3], soft tissue
  double young_modulus = 5.0e3;  ///< [Pa], sets e (liver: a few kPa)
  double lj_m = 12.0;
  double lj_n = 6.0;
  void validate() const;  ///< @throw ConfigError naming the bad key
};

/// The default three layers (nucleus, derm, skin) for precision p [m] in an organ whose deepest
/// inner point lies `max_depth` [m] below the boundary (use +inf when unknown).
///
/// Radii: R_s = p, R_d = 2p, R_n = 4p. Bands (centre depths, the skin touches the boundary):
///   skin    [R_s, b_d)          with b_d = 2 R_s t_s + R_d      (t_s skin diameters of room)
///   derm    [b_d, b_n)          with b_n = b_d - R_d + 2 R_d t_d + R_n
///   nucleus [b_n, +inf)
/// so that the derm's outer surface leaves t_s skin diameters to the boundary and the nucleus'
/// outer surface leaves t_d derm diameters to the derm's band. With the defaults, b_d = 4p and
/// b_n = 6p + R_n. The nucleus radius is bounded so that the nucleus has room: R_n is the
/// largest value in [R_d, 4p] with b_n + R_n <= max_depth (else R_d).
/// Interaction: m = 12, n = 6 and e = E r0^3 / (m n), r0 = 2R, from the stiffness of a
/// simple cubic lattice of springs k = E r0 and k = E''(r0) = e m n / r0^2 (order of magnitude).
/// @throw InvalidArgument if p is not finite and > 0.
std::vector<Layer> defaultLayers(double precision, double max_depth,
                                 const LayerDefaults& defaults = LayerDefaults());

/// The layers of LayerConfig entries (config/scene.hpp) resolved by the one rule of both the
/// patient config and the layer files: density (or mass) else `density` [kg/m^3]; band_min else
/// the radius; band_max else the next inner layer's band_min (inf for the innermost); LJ m, n
/// else 12, 6 and e else E (2R)^3 / (m n) with E = 5 kPa (LayerDefaults). Then validateLayers().
/// @param source prefixes the messages ("organ 'liver'", a file name)
/// @throw ConfigError naming the layer key.
std::vector<Layer> layersFromConfig(const std::vector<LayerConfig>& configs, double density,
                                    const std::string& source);

/// Parses a layer file (YAML, strict keys, metres; the patient config's layer reader,
/// parseLayerConfigs() in config/scene.hpp, and layersFromConfig() with 1060 kg/m^3), e.g.
///   layers:                       # innermost first
///     - name: nucleus             # optional, default "layer<i>"
///       radius: 0.012             # required
///       density: 1060             # or `mass` [kg] (not both)
///       band_min: 0.030           # [m] centre depth from the boundary; default: the radius
///       band_max: .inf            # optional, default: the next inner layer's band_min, or inf
///       lj: {m: 12, n: 6, e: 1.0e-4}   # optional, e [J] default from E = 5 kPa
///     - name: derm
///       ...
/// `source` names the file in messages.
/// @throw ConfigError naming the key (unknown key, missing key, bad value), ParseError for
/// malformed YAML.
std::vector<Layer> parseLayersYaml(const std::string& text, const std::string& source = "layers");
/// Reads and parses a layer file. @throw FileNotFound, ParseError, ConfigError.
std::vector<Layer> loadLayersYaml(const std::string& path);

}  // namespace core
}  // namespace particle_organ_model
