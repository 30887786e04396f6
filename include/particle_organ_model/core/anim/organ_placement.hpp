/// @file organ_placement.hpp
/// Placing a new organ model among the organs and obstacles already there (World::replaceOrgan):
/// its overlap with them is measured, a shallow overlap is relaxed away with everything else
/// fixed, and a deep one is reported so that the model can be refused before it goes live (an
/// organ filled inside another one or inside an obstacle makes every later step a blow-up).
///
/// Overlap: particle i of the new organ penetrates a particle j of another organ by
/// p = R_i + R_j - |x_i - x_j| (the contact distance of the repulsive LJ between organs is
/// R_i + R_j) and an obstacle by p = R_i - d_i (d_i: signed distance of its centre to the
/// obstacle's surface, > 0 on the free side). It counts as an overlap when p > tolerance * R_i
/// (below that it is contact: the phantom's lungs press on their walls by 0.2 R by design).
///
/// A model of which more than max_overlap_fraction of the particles overlap is not relaxed (it
/// lies inside the others, and pushing it out would make another shape of it).
/// Relaxation: Gauss-Seidel position projection (the non-penetration constraints of position-based
/// dynamics, Mueller et al. 2007, "Position based dynamics", sec. 3.3) of the new organ's particles
/// only, the other organs' particles and the obstacles fixed: each sweep moves every penetrating
/// particle out of each obstacle and away from each other organ's particle by its penetration, and
/// keeps two particles of the new organ at least kIntraScale (R_i + R_j) apart (or as far as they
/// were, if closer); a particle never ends farther than max_shift * R_i from where the fill put it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

class Obstacle;

/// How a new organ is placed (World::setPlacementOptions).
struct OrganPlacementOptions {
  /// false: the model is taken as it is, overlapping or not (the World then refuses its steps;
  /// the node recovers after ~recover_after_refused_steps).
  bool check = true;
  int relax_sweeps = 100;  ///< projection sweeps at most, in [0, 100000]; 0 = refuse any overlap
  /// [1] a penetration up to this fraction of the particle's radius is contact, in [0, 1].
  double tolerance = 0.5;
  /// [1] largest displacement of a particle by the relaxation, in its radii, in [0, 100]: a model
  /// that can only be freed by moving particles farther is refused (it lies inside another organ
  /// or an obstacle, not against it).
  double max_shift = 2.0;
  /// [1] a model of which more than this fraction of the particles overlap lies inside the
  /// others, not against them: refused without relaxing, in [0, 1].
  double max_overlap_fraction = 0.25;
  /// @throw InvalidArgument naming the bad field
  void validate() const;
};

/// The overlap of the new organ with one other organ or obstacle.
struct PlacementOverlap {
  std::string with;           ///< organ or obstacle name
  bool obstacle = false;      ///< true: an obstacle
  std::size_t particles = 0;  ///< particles of the new organ penetrating it beyond the tolerance
  double depth = 0.0;         ///< [m] largest penetration
};

/// What placeOrgan found and did.
struct PlacementResult {
  std::vector<PlacementOverlap> before;  ///< overlaps of the model as given
  std::vector<PlacementOverlap> after;   ///< left after the relaxation (empty: placed)
  std::size_t particles = 0;             ///< particles of the new organ
  std::size_t overlapping = 0;           ///< of them, overlapping anything as given
  int sweeps = 0;                        ///< projection sweeps run
  std::size_t moved = 0;                 ///< particles of the new organ displaced
  double max_displacement = 0.0;         ///< [m]
  bool placed() const { return after.empty(); }
};

/// Measures the overlap of organ `organ`'s particles with the other organs' particles and the
/// obstacles and, when some is above the tolerance, relaxes them (see the file comment).
/// @param position   #N particle positions [m]; those of `organ` (not fixed) are moved in place
/// @param radius     #N radii [m]
/// @param organ_of   #N organ index of each particle
/// @param fixed      #N true for a particle that must not move (kept where it is)
/// @param organ      index of the new organ
/// @param organ_names  name of every organ index (messages)
/// @param obstacles  the obstacles at their current placement
/// @throw InvalidArgument for bad options or inconsistent sizes
PlacementResult placeOrgan(std::vector<Vec3>* position, const std::vector<double>& radius,
                           const std::vector<std::int32_t>& organ_of,
                           const std::vector<bool>& fixed, int organ,
                           const std::vector<std::string>& organ_names,
                           const std::vector<Obstacle>& obstacles,
                           const OrganPlacementOptions& options);

/// "organ 'kidney' (12 particles, up to 8.5 mm deep), obstacle 'plate' (3 particles, up to
/// 2 mm deep)"
std::string overlapText(const std::vector<PlacementOverlap>& overlaps);

}  // namespace core
}  // namespace particle_organ_model
