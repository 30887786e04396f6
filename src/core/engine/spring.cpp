#include "particle_organ_model/core/engine/spring.hpp"

#include <cmath>
#include <sstream>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {

std::size_t SpringNetwork::add(const Spring& s) {
  auto fail = [&](const char* what) {
    std::ostringstream m;
    m << "spring " << springs_.size() << " (" << s.i << ", " << s.j << "): " << what;
    throw InvalidArgument(m.str());
  };
  if (s.i < 0 || s.j < 0) fail("particle index must be >= 0");
  if (s.i == s.j) fail("the two particles must differ");
  if (!std::isfinite(s.rest_length) || s.rest_length <= 0.0)
    fail("rest_length must be finite and > 0");
  if (!std::isfinite(s.ks) || s.ks < 0.0) fail("ks must be finite and >= 0");
  if (!std::isfinite(s.kd) || s.kd < 0.0) fail("kd must be finite and >= 0");
  if (std::isnan(s.break_elongation) || s.break_elongation <= 0.0) {
    fail("break_elongation must be > 0 (+inf = never)");
  }
  springs_.push_back(s);
  if (s.broken) ++broken_;
  return springs_.size() - 1;
}

std::size_t SpringNetwork::add(Index i, Index j, double rest_length, double ks, double kd,
                               double break_elongation) {
  Spring s;
  s.i = i;
  s.j = j;
  s.rest_length = rest_length;
  s.ks = ks;
  s.kd = kd;
  s.break_elongation = break_elongation;
  return add(s);
}

double SpringNetwork::compute(ParticleSet& ps) const {
  const Index n = static_cast<Index>(ps.size());
  double energy = 0.0;
  for (std::size_t k = 0; k < springs_.size(); ++k) {
    const Spring& s = springs_[k];
    if (s.broken) continue;
    if (s.i >= n || s.j >= n) {
      throw InvalidArgument("spring " + std::to_string(k) +
                            " refers to a particle outside the set");
    }
    const Vec3 d = ps.position[s.j] - ps.position[s.i];
    const double r = d.norm();
    const double stretch = r - s.rest_length;
    energy += 0.5 * s.ks * stretch * stretch;
    if (!(r > 0.0)) continue;  // coincident particles: no direction, no force
    const Vec3 u = d / r;
    // Undamped springs (kd = 0, the common case) skip the two velocity reads.
    const double damping = s.kd != 0.0 ? s.kd * (ps.velocity[s.j] - ps.velocity[s.i]).dot(u) : 0.0;
    const Vec3 f1 = (s.ks * stretch + damping) * u;
    ps.force[s.i] += f1;
    ps.force[s.j] -= f1;
  }
  return energy;
}

double SpringNetwork::elongation(const ParticleSet& ps, std::size_t k) const {
  const Spring& s = springs_.at(k);
  return ((ps.position[s.j] - ps.position[s.i]).norm() - s.rest_length) / s.rest_length;
}

std::vector<std::size_t> SpringNetwork::applyFracture(const ParticleSet& ps) {
  std::vector<std::size_t> out;
  for (std::size_t k = 0; k < springs_.size(); ++k) {
    Spring& s = springs_[k];
    if (s.broken || !std::isfinite(s.break_elongation)) continue;
    if (elongation(ps, k) > s.break_elongation) {
      s.broken = true;
      ++broken_;
      ++broken_total_;
      out.push_back(k);
    }
  }
  return out;
}

void SpringNetwork::remap(const std::vector<Index>& map) {
  std::vector<Spring> kept;
  kept.reserve(springs_.size());
  broken_ = 0;
  for (Spring s : springs_) {
    if (s.i >= static_cast<Index>(map.size()) || s.j >= static_cast<Index>(map.size())) continue;
    const Index a = map[s.i], b = map[s.j];
    if (a < 0 || b < 0) continue;
    s.i = a;
    s.j = b;
    if (s.broken) ++broken_;
    kept.push_back(s);
  }
  springs_.swap(kept);
}

void SpringNetwork::addStiffness(const ParticleSet& ps, std::vector<double>* diag,
                                 std::vector<double>* offdiag) const {
  diag->resize(ps.size(), 0.0);
  offdiag->resize(ps.size(), 0.0);
  for (const Spring& s : springs_) {
    if (s.broken || s.i >= static_cast<Index>(ps.size()) || s.j >= static_cast<Index>(ps.size())) {
      continue;
    }
    (*diag)[s.i] += s.ks;
    (*diag)[s.j] += s.ks;
    if (!ps.isFixed(s.j)) (*offdiag)[s.i] += s.ks;
    if (!ps.isFixed(s.i)) (*offdiag)[s.j] += s.ks;
  }
}

void SpringNetwork::addBlockStiffness(const ParticleSet& ps, std::vector<Mat3>* diag,
                                      std::vector<double>* offdiag) const {
  diag->resize(ps.size(), Mat3::Zero());
  offdiag->resize(ps.size(), 0.0);
  for (const Spring& s : springs_) {
    if (s.broken || s.i >= static_cast<Index>(ps.size()) || s.j >= static_cast<Index>(ps.size())) {
      continue;
    }
    const Vec3 d = ps.position[s.j] - ps.position[s.i];
    const double len = d.norm();
    if (!(len > 0.0)) continue;
    const Vec3 e = d / len;
    const Mat3 k = s.ks * e * e.transpose();
    (*diag)[s.i] += k;
    (*diag)[s.j] += k;
    if (!ps.isFixed(s.j)) (*offdiag)[s.i] += s.ks;
    if (!ps.isFixed(s.i)) (*offdiag)[s.j] += s.ks;
  }
}

}  // namespace core
}  // namespace particle_organ_model
