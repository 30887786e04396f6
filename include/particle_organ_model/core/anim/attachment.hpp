/// @file attachment.hpp
/// Sliding attachment of particles to obstacles (OrganConfig::attach): the pleura that holds a
/// lung on the chest wall and the diaphragm while it slides along them, a body wall's fascia on
/// the rib cage. A particle attached to an obstacle at the rest distance d0 [m] feels
///     f = -k g n - c ((v - v_ob) . n) n,     g = clamp(d - d0, -R, R),
/// d its distance to the obstacle's surface, n the obstacle's outward unit normal there (the
/// gradient of d), k the stiffness [N/m], c the damping [N s/m], R the reach [m] (the particle's
/// radius). Its energy is E = k g^2 / 2 within the reach and k R (|d - d0| - R / 2) beyond, so
/// that f = -dE/dx + damping: the pull does not grow beyond k R (a load above it pulls the
/// particle away, still held by k R). There is no tangential force: the particle slides along
/// the obstacle.
#pragma once

#include <vector>

#include "particle_organ_model/core/anim/obstacle.hpp"
#include "particle_organ_model/core/common/types.hpp"
#include "particle_organ_model/core/engine/particle_set.hpp"

namespace particle_organ_model {
namespace core {

struct Attachment {
  Index particle = 0;
  int obstacle = 0;        ///< index into the World's obstacles
  double distance = 0.0;   ///< [m] d0, the rest distance held
  double stiffness = 0.0;  ///< [N/m]
  double damping = 0.0;    ///< [N s/m]
  double reach = 0.0;      ///< [m] |d - d0| beyond which the pull stops growing
};

/// Which obstacles the particles of one organ attach to, and how (AttachConfig with the names
/// resolved to obstacle indices).
struct AttachRule {
  std::vector<int> obstacles;
  double stiffness = 0.0;  ///< [N/m]
  double damping = 0.0;    ///< [N s/m]
  double band = 0.0;       ///< [m] attached when the rest distance is at most radius + band
};

/// The attachments of particles at their rest positions `rest` (ps.organ[i] selects the rule;
/// fixed particles and organs without a rule have none), against the obstacles `at_rest` placed
/// as at t = 0; d0 = max(rest distance, radius). Sorted by particle (then in the rule's order).
std::vector<Attachment> findAttachments(const ParticleSet& ps, const std::vector<Vec3>& rest,
                                        const std::vector<AttachRule>& per_organ,
                                        const std::vector<Obstacle>& at_rest);

/// Adds the force of attachment `a` on a particle at x with velocity v to *f, the obstacle at
/// its current placement. @return the energy E [J] (the damping has none).
double attachmentForce(const Attachment& a, const Obstacle& ob, const Vec3& x, const Vec3& v,
                       Vec3* f);

}  // namespace core
}  // namespace particle_organ_model
