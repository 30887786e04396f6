// Mesh query throughput, single thread: signed distance, inside (winding number), closest point,
// on ~100k-triangle meshes generated in code (a torus and a UV sphere), for query points uniform
// in the padded bounding box and near the surface (surface samples + 1 mm Gaussian noise).
// Build and run (Release):
//   cmake --build build --target mesh_query_bench -j2
//   ./build/devel/lib/particle_organ_model/mesh_query_bench --benchmark_min_time=0.5
// (the binary may also land in build/; `find build -name mesh_query_bench`).
#include <benchmark/benchmark.h>

#include <memory>
#include <random>
#include <vector>

#include "particle_organ_model/core/geometry/distance_grid.hpp"
#include "particle_organ_model/core/geometry/mesh_generators.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"
#include "particle_organ_model/core/mesh/mesh_validation.hpp"

using namespace particle_organ_model::core;

namespace {

enum Shape { kTorus = 0, kSphere = 1 };
enum Points { kUniform = 0, kNear = 1 };

TriangleMesh makeShape(int shape) {
  // Torus 316 x 158 quads: 99856 triangles; UV sphere 224 x 224: 99904 triangles. Metres.
  return shape == kTorus ? makeTorus(0.08, 0.03, 316, 158) : makeUvSphere(0.06, 224, 224);
}

const MeshBoundary& boundary(int shape) {
  static std::shared_ptr<MeshBoundary> cache[2];
  if (!cache[shape]) cache[shape] = std::make_shared<MeshBoundary>(makeShape(shape), "bench");
  return *cache[shape];
}

const std::vector<Vec3>& points(int shape, int kind) {
  static std::vector<Vec3> cache[2][2];
  std::vector<Vec3>& pts = cache[shape][kind];
  if (!pts.empty()) return pts;
  const MeshBoundary& b = boundary(shape);
  std::mt19937_64 rng(1234);
  if (kind == kUniform) {
    const Aabb box = b.bounds();
    const Vec3 lo = box.min - 0.1 * box.size(), hi = box.max + 0.1 * box.size();
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 65536; ++i) {
      pts.push_back(lo + (hi - lo).cwiseProduct(Vec3(u(rng), u(rng), u(rng))));
    }
  } else {
    std::normal_distribution<double> g(0.0, 1e-3);
    for (const Vec3& s : b.sampleSurface(65536, 99))
      pts.push_back(s + Vec3(g(rng), g(rng), g(rng)));
  }
  return pts;
}

void BM_SignedDistance(benchmark::State& state) {
  const MeshBoundary& b = boundary(static_cast<int>(state.range(0)));
  const auto& pts = points(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(b.signedDistance(pts[i++ & 65535]));
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_Inside(benchmark::State& state) {
  const MeshBoundary& b = boundary(static_cast<int>(state.range(0)));
  const auto& pts = points(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(b.inside(pts[i++ & 65535]));
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_ClosestPointAndNormal(benchmark::State& state) {
  const MeshBoundary& b = boundary(static_cast<int>(state.range(0)));
  const auto& pts = points(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  std::size_t i = 0;
  Vec3 c, n;
  for (auto _ : state) {
    b.closestPoint(pts[i++ & 65535], &c, &n);
    benchmark::DoNotOptimize(c);
    benchmark::DoNotOptimize(n);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_GridSignedDistance(benchmark::State& state) {
  static std::shared_ptr<DistanceGridBoundary> grid;
  if (!grid) {
    DistanceGridOptions o;
    o.spacing = 0.002;  // 2 mm: error <= 1.73 mm; exact values everywhere (no band)
    o.padding = 0.025;  // covers the uniform query box (bbox + 10%)
    grid = std::make_shared<DistanceGridBoundary>(
        std::make_shared<MeshBoundary>(makeShape(kTorus), "bench"), o);
  }
  const auto& pts = points(kTorus, static_cast<int>(state.range(1)));
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(grid->signedDistance(pts[i++ & 65535]));
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_BuildBoundary(benchmark::State& state) {
  const TriangleMesh m = makeShape(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    MeshBoundary b(m, "bench");
    benchmark::DoNotOptimize(b.volume());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(m.triangles.size()));
}

// Args: {shape (0 torus, 1 sphere), points (0 uniform in box, 1 near surface)}
BENCHMARK(BM_SignedDistance)->Args({0, 0})->Args({0, 1})->Args({1, 0})->Args({1, 1});
BENCHMARK(BM_Inside)->Args({0, 0})->Args({0, 1})->Args({1, 0})->Args({1, 1});
BENCHMARK(BM_ClosestPointAndNormal)->Args({0, 1})->Args({1, 1});
BENCHMARK(BM_GridSignedDistance)->Args({0, 0})->Args({0, 1});
BENCHMARK(BM_BuildBoundary)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
