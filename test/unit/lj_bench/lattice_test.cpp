// fcc lattice and thermal velocities.
#include "particle_organ_model/lj_bench/lattice.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "particle_organ_model/core/common/errors.hpp"

using namespace particle_organ_model::core;

TEST(Lattice, FccCountDensityAndNearestNeighbours) {
  const double a = fccLatticeConstant(0.8442);
  EXPECT_NEAR(4.0 / (a * a * a), 0.8442, 1e-12);
  const auto p = fccLattice(3, 4, 5, a);
  ASSERT_EQ(p.size(), 4u * 3 * 4 * 5);
  // Every site has 12 nearest neighbours at a / sqrt(2) (periodic images included).
  const Vec3 box(3 * a, 4 * a, 5 * a);
  for (std::size_t i = 0; i < p.size(); i += 7) {
    int count = 0;
    for (std::size_t j = 0; j < p.size(); ++j) {
      Vec3 d = p[j] - p[i];
      for (int k = 0; k < 3; ++k) d[k] -= box[k] * std::round(d[k] / box[k]);
      if (j != i && std::fabs(d.norm() - a / std::sqrt(2.0)) < 1e-9) ++count;
    }
    EXPECT_EQ(count, 12);
  }
  EXPECT_THROW(fccLattice(0, 1, 1, a), InvalidArgument);
  EXPECT_THROW(fccLatticeConstant(-1), InvalidArgument);
}

TEST(Lattice, ThermalVelocitiesHaveExactTemperatureAndNoMomentum) {
  std::vector<double> m(500, 1.0);
  for (std::size_t i = 0; i < m.size(); i += 3) m[i] = 2.5;
  const auto v = thermalVelocities(m, 1.44, 7);
  EXPECT_NEAR(temperatureOf(m, v), 1.44, 1e-12);
  Vec3 p = Vec3::Zero();
  for (std::size_t i = 0; i < v.size(); ++i) p += m[i] * v[i];
  EXPECT_LT(p.norm(), 1e-12);
  EXPECT_EQ(thermalVelocities(m, 1.44, 7), v);  // deterministic for a seed
  EXPECT_NE(thermalVelocities(m, 1.44, 8), v);
  EXPECT_THROW(thermalVelocities(m, -1.0, 7), InvalidArgument);
}
