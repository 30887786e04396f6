/// @file lattice.hpp
/// Regular particle lattices (initial states for benchmarks and tests) and thermal velocities.
#pragma once

#include <cstdint>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"

namespace particle_organ_model {
namespace core {

/// Face-centred cubic lattice: nx * ny * nz cubic cells of edge a [m], 4 sites per cell at
/// (0,0,0), (1/2,1/2,0), (1/2,0,1/2), (0,1/2,1/2) a, starting at `origin`; the box is
/// [origin, origin + a (nx, ny, nz)). Order: cells z-major, then y, then x; basis order within.
/// @throw InvalidArgument for counts < 1 or a not finite / <= 0.
std::vector<Vec3> fccLattice(int nx, int ny, int nz, double a, const Vec3& origin = Vec3::Zero());

/// fcc cell edge for a reduced number density rho (sites per unit volume): a = (4 / rho)^(1/3),
/// as LAMMPS' `lattice fcc rho` in lj units. @throw InvalidArgument for rho not finite or <= 0.
double fccLatticeConstant(double density);

/// Random velocities at temperature T (k_B = 1 units): each component uniform in [-1/2, 1/2),
/// then the mean (total momentum for equal masses) removed, then all scaled so that
/// sum m v^2 / (3N - 3) = T -- what LAMMPS' `velocity all create T seed` does (dist uniform,
/// mom yes) though its random stream differs. Deterministic for a seed.
/// @param masses one per particle (> 0). @throw InvalidArgument for T < 0 or fewer than 2 masses.
std::vector<Vec3> thermalVelocities(const std::vector<double>& masses, double temperature,
                                    std::uint64_t seed);

/// Temperature sum m v^2 / (dof) with dof = 3N - 3 (momentum removed), k_B = 1 units.
double temperatureOf(const std::vector<double>& masses, const std::vector<Vec3>& velocities);

}  // namespace core
}  // namespace particle_organ_model
