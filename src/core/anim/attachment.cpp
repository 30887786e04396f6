// Sliding attachment of particles to obstacles (attachment.hpp).
#include "particle_organ_model/core/anim/attachment.hpp"

#include <algorithm>
#include <cmath>

namespace particle_organ_model {
namespace core {

std::vector<Attachment> findAttachments(const ParticleSet& ps, const std::vector<Vec3>& rest,
                                        const std::vector<AttachRule>& per_organ,
                                        const std::vector<Obstacle>& at_rest) {
  std::vector<Attachment> out;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const int k = ps.organ[i];
    if (k < 0 || static_cast<std::size_t>(k) >= per_organ.size() || ps.isFixed(i)) continue;
    const AttachRule& rule = per_organ[k];
    const double R = ps.radius[i];
    for (int o : rule.obstacles) {
      Vec3 n;
      const double d = at_rest[o].distanceWithin(rest[i], R + rule.band, &n);
      if (!(d <= R + rule.band)) continue;
      out.push_back({static_cast<Index>(i), o, std::max(d, R), rule.stiffness, rule.damping, R});
    }
  }
  return out;
}

double attachmentForce(const Attachment& a, const Obstacle& ob, const Vec3& x, const Vec3& v,
                       Vec3* f) {
  Vec3 n;
  const double limit = a.distance + a.reach;
  double d = ob.distanceWithin(x, limit, &n);
  if (!(d <= limit)) d = ob.distance(x, &n);  // torn beyond the reach: the exact normal
  const double gap = std::clamp(d - a.distance, -a.reach, a.reach);
  const double over = std::abs(d - a.distance) - a.reach;
  double fn = -a.stiffness * gap;
  if (a.damping > 0.0) fn -= a.damping * (v - ob.velocityAt(x)).dot(n);
  *f += fn * n;
  return 0.5 * a.stiffness * gap * gap + (over > 0.0 ? a.stiffness * a.reach * over : 0.0);
}

}  // namespace core
}  // namespace particle_organ_model
