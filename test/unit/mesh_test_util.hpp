// Helpers shared by the mesh unit tests (header only; not a test binary itself).
#pragma once

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "particle_organ_model/core/common/types.hpp"

namespace pom_test {

/// A fresh temporary directory, removed at scope exit.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = std::filesystem::temp_directory_path() /
            ("pom_mesh_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + "_" +
             std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

/// Uniform random point in the box [lo, hi]^3 per axis.
inline particle_organ_model::core::Vec3 randomPoint(std::mt19937_64& rng,
                                                    const particle_organ_model::core::Vec3& lo,
                                                    const particle_organ_model::core::Vec3& hi) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  return lo + (hi - lo).cwiseProduct(particle_organ_model::core::Vec3(u(rng), u(rng), u(rng)));
}

/// A regular n-gon of radius r around c in the plane z = c.z (counter-clockwise seen from +z).
inline std::vector<particle_organ_model::core::Vec3> circlePolygon(
    const particle_organ_model::core::Vec3& c, double r, int n) {
  std::vector<particle_organ_model::core::Vec3> p;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * 3.14159265358979323846 * i / n;
    p.push_back(c + particle_organ_model::core::Vec3(r * std::cos(a), r * std::sin(a), 0.0));
  }
  return p;
}

}  // namespace pom_test
