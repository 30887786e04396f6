#include "particle_organ_model/core/engine/spring.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <sstream>

#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/common/parallel.hpp"

namespace particle_organ_model {
namespace core {

namespace {

/// Below this many springs compute() and applyFracture() run serially: waking the pool's
/// workers costs more than the loop.
constexpr std::size_t kParallelSprings = 4096;

/// Spring s at the current state: its energy ks (r - l)^2 / 2, and its force f_1 on s.i when it
/// has one (false for coincident particles: no direction). Both compute() paths use it, so
/// their forces and energies have the same bits.
inline bool evaluateSpring(const Spring& s, const ParticleSet& ps, double* energy, Vec3* f1) {
  const Vec3 d = ps.position[s.j] - ps.position[s.i];
  const double r = d.norm();
  const double stretch = r - s.rest_length;
  *energy = 0.5 * s.ks * stretch * stretch;
  if (!(r > 0.0)) return false;
  const Vec3 u = d / r;
  // Undamped springs (kd = 0, the common case) skip the two velocity reads.
  const double damping = s.kd != 0.0 ? s.kd * (ps.velocity[s.j] - ps.velocity[s.i]).dot(u) : 0.0;
  *f1 = (s.ks * stretch + damping) * u;
  return true;
}

InvalidArgument outsideTheSet(std::size_t k) {
  return InvalidArgument("spring " + std::to_string(k) + " refers to a particle outside the set");
}

}  // namespace

std::uint64_t SpringNetwork::newTopologyId() {
  static std::atomic<std::uint64_t> next{1};
  return next.fetch_add(1, std::memory_order_relaxed);
}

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
  topology_ = newTopologyId();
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
  double energy = 0.0, block = 0.0;
  for (std::size_t k = 0; k < springs_.size(); ++k) {
    if (k % kEnergyBlock == 0) {
      energy += block;
      block = 0.0;
    }
    const Spring& s = springs_[k];
    if (s.broken) continue;
    if (s.i >= n || s.j >= n) throw outsideTheSet(k);
    double e;
    Vec3 f1;
    const bool has_force = evaluateSpring(s, ps, &e, &f1);
    block += e;
    if (!has_force) continue;
    ps.force[s.i] += f1;
    ps.force[s.j] -= f1;
  }
  return energy + block;
}

void SpringNetwork::prepare(std::size_t n, int threads, SpringForceWorkspace* w) const {
  const std::size_t m = springs_.size();
  if (w->topology_ == topology_ && w->particles_ == n && w->threads_ == threads) return;
  w->clear();
  for (std::size_t k = 0; k < m; ++k) {
    const Spring& s = springs_[k];
    if (s.i >= static_cast<Index>(n) || s.j >= static_cast<Index>(n)) throw outsideTheSet(k);
  }
  // Particle p belongs to the range t with begin(t) <= p < begin(t + 1) (ThreadPool::chunk).
  std::vector<std::size_t> begin(static_cast<std::size_t>(threads) + 1, n);
  for (int t = 0; t < threads; ++t) {
    std::size_t e;
    ThreadPool::chunk(n, threads, t, &begin[static_cast<std::size_t>(t)], &e);
  }
  auto rangeOf = [&](Index p) {
    const auto it = std::upper_bound(begin.begin(), begin.end(), static_cast<std::size_t>(p));
    return static_cast<std::size_t>(it - begin.begin()) - 1;
  };
  w->touching_.assign(static_cast<std::size_t>(threads), {});
  for (std::size_t k = 0; k < m; ++k) {
    const std::size_t a = rangeOf(springs_[k].i), b = rangeOf(springs_[k].j);
    w->touching_[a].push_back(static_cast<std::uint32_t>(k));
    if (b != a) w->touching_[b].push_back(static_cast<std::uint32_t>(k));
  }
  w->energy_.assign(m, 0.0);
  w->block_energy_.assign((m + kEnergyBlock - 1) / kEnergyBlock, 0.0);
  w->topology_ = topology_;
  w->particles_ = n;
  w->threads_ = threads;
}

double SpringNetwork::compute(ParticleSet& ps, ThreadPool* pool, SpringForceWorkspace* w) const {
  const std::size_t m = springs_.size();
  // Spring indices are kept in 32 bits.
  if (!pool || pool->threads() == 1 || !w || m < kParallelSprings || m >= (1ull << 32)) {
    return compute(ps);
  }
  const std::size_t n = ps.size();
  const int nt = pool->threads();
  prepare(n, nt, w);
  pool->run([&](int t) {
    std::size_t lo, hi;
    ThreadPool::chunk(n, nt, t, &lo, &hi);
    const Index first = static_cast<Index>(lo), last = static_cast<Index>(hi);
    auto mine = [&](Index p) { return p >= first && p < last; };
    for (std::uint32_t k : w->touching_[static_cast<std::size_t>(t)]) {
      const Spring& s = springs_[k];
      const bool own_i = mine(s.i);
      if (s.broken) {
        if (own_i) w->energy_[k] = 0.0;
        continue;
      }
      double e;
      Vec3 f1;
      const bool has_force = evaluateSpring(s, ps, &e, &f1);
      if (own_i) w->energy_[k] = e;
      if (!has_force) continue;
      if (own_i) ps.force[s.i] += f1;
      if (mine(s.j)) ps.force[s.j] -= f1;
    }
  });
  // The blocks of compute(ps): each summed from 0 in index order, then the blocks in order
  // (a broken spring's 0 leaves a sum >= +0 unchanged).
  const std::size_t blocks = w->block_energy_.size();
  parallelChunks(pool, blocks, 0, [&](std::size_t b, std::size_t e, int) {
    for (std::size_t q = b; q < e; ++q) {
      double block = 0.0;
      const std::size_t end = std::min(m, (q + 1) * kEnergyBlock);
      for (std::size_t k = q * kEnergyBlock; k < end; ++k) block += w->energy_[k];
      w->block_energy_[q] = block;
    }
  });
  double energy = 0.0;
  for (double block : w->block_energy_) energy += block;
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

std::vector<std::size_t> SpringNetwork::applyFracture(const ParticleSet& ps, ThreadPool* pool,
                                                      SpringForceWorkspace* w) {
  const std::size_t m = springs_.size();
  if (!pool || pool->threads() == 1 || !w || m < kParallelSprings) return applyFracture(ps);
  const int nt = pool->threads();
  w->found_.resize(static_cast<std::size_t>(nt));
  // Chunk t finds its springs in ascending order; the chunks are concatenated in order, so the
  // list (and the network) is the serial loop's for any thread count.
  parallelChunks(pool, m, 0, [&](std::size_t b, std::size_t e, int t) {
    std::vector<std::size_t>& found = w->found_[static_cast<std::size_t>(t)];
    found.clear();
    for (std::size_t k = b; k < e; ++k) {
      const Spring& s = springs_[k];
      if (s.broken || !std::isfinite(s.break_elongation)) continue;
      if (elongation(ps, k) > s.break_elongation) found.push_back(k);
    }
  });
  std::vector<std::size_t> out;
  for (const std::vector<std::size_t>& found : w->found_) {
    for (std::size_t k : found) {
      springs_[k].broken = true;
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
  topology_ = newTopologyId();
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
