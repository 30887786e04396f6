#include "particle_organ_model/lj_bench/lattice.hpp"

#include <cmath>
#include <random>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {

std::vector<Vec3> fccLattice(int nx, int ny, int nz, double a, const Vec3& origin) {
  if (nx < 1 || ny < 1 || nz < 1) throw InvalidArgument("fccLattice: cell counts must be >= 1");
  if (!std::isfinite(a) || a <= 0.0) throw InvalidArgument("fccLattice: a must be finite and > 0");
  if (!origin.allFinite()) throw InvalidArgument("fccLattice: origin must be finite");
  static const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  std::vector<Vec3> out;
  out.reserve(static_cast<std::size_t>(4) * nx * ny * nz);
  for (int k = 0; k < nz; ++k) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        for (const auto& b : basis) {
          out.emplace_back(origin + a * Vec3(i + b[0], j + b[1], k + b[2]));
        }
      }
    }
  }
  return out;
}

double fccLatticeConstant(double density) {
  if (!std::isfinite(density) || density <= 0.0) {
    throw InvalidArgument("fccLatticeConstant: density must be finite and > 0");
  }
  return std::cbrt(4.0 / density);
}

std::vector<Vec3> thermalVelocities(const std::vector<double>& masses, double temperature,
                                    std::uint64_t seed) {
  if (!std::isfinite(temperature) || temperature < 0.0) {
    throw InvalidArgument("thermalVelocities: temperature must be finite and >= 0");
  }
  const std::size_t n = masses.size();
  if (n < 2) throw InvalidArgument("thermalVelocities: need at least 2 particles");
  std::mt19937_64 rng(seed);
  // Uniform in [-1/2, 1/2) from the top 53 bits (std::uniform_real_distribution is not specified
  // bit for bit across standard libraries).
  auto uniform = [&rng]() { return static_cast<double>(rng() >> 11) * 0x1.0p-53 - 0.5; };
  std::vector<Vec3> v(n);
  Vec3 p = Vec3::Zero();
  double mtot = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!(masses[i] > 0.0)) throw InvalidArgument("thermalVelocities: masses must be > 0");
    const double x = uniform(), y = uniform(), z = uniform();
    v[i] = Vec3(x, y, z);
    p += masses[i] * v[i];
    mtot += masses[i];
  }
  const Vec3 vcm = p / mtot;
  for (auto& vi : v) vi -= vcm;
  const double t = temperatureOf(masses, v);
  const double s = t > 0.0 ? std::sqrt(temperature / t) : 0.0;
  for (auto& vi : v) vi *= s;
  return v;
}

double temperatureOf(const std::vector<double>& masses, const std::vector<Vec3>& velocities) {
  const std::size_t n = velocities.size();
  if (n < 2 || masses.size() != n) return 0.0;
  double s = 0.0;
  for (std::size_t i = 0; i < n; ++i) s += masses[i] * velocities[i].squaredNorm();
  return s / static_cast<double>(3 * n - 3);
}

}  // namespace core
}  // namespace particle_organ_model
