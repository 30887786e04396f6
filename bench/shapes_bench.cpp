// Shapes throughput, single thread: signed distance of implicit shapes and of a contour stack
// (a liver-sized ellipsoid cut into 2.5 mm slices, 1 mm contour points, like a planning-system
// RTSTRUCT), and marching-tetrahedra polygonisation (grid points per second).
// Build and run (Release):
//   cmake --build build --target shapes_bench -j2
//   $(find build -name shapes_bench -type f) --benchmark_min_time=0.5
#include <benchmark/benchmark.h>

#include <memory>
#include <random>
#include <vector>

#include "particle_organ_model/core/geometry/marching_cubes.hpp"
#include "particle_organ_model/core/shapes/contour_stack.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

using namespace particle_organ_model::core;

namespace {

const char* kSpecs[] = {
    "sphere:r=0.05",
    "ellipsoid:a=0.1,b=0.07,c=0.05",
    "box:x=0.1,y=0.05,z=0.04,round=0.01",
    "torus:R=0.06,r=0.02",
    "superquadric:a=0.08,b=0.06,c=0.05,e1=0.5,e2=1.5",
    "difference(box:x=0.1,y=0.1,z=0.1 | sphere:r=0.06)",
    "union(sphere:r=0.05 | box:x=0.08,y=0.06,z=0.06,round=0.005,center=0.03;0.01;0)",
    "intersection(sphere:r=0.05 | sphere:r=0.04,center=0.03;0;0)",
    "superquadric:a=0.08,b=0.06,c=0.05,e1=0.1,e2=0.1",
    "superquadric:a=0.08,b=0.06,c=0.05,e1=2,e2=2",
};
constexpr int kNumSpecs = sizeof(kSpecs) / sizeof(kSpecs[0]);

std::vector<Vec3> queryPoints(const Aabb& box, int n) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> p;
  const Vec3 lo = box.min - 0.1 * box.size(), size = 1.2 * box.size();
  for (int i = 0; i < n; ++i) p.push_back(lo + Vec3(u(rng), u(rng), u(rng)).cwiseProduct(size));
  return p;
}

void BM_ImplicitSignedDistance(benchmark::State& state) {
  const auto shape = parseShape(kSpecs[state.range(0)]);
  const auto pts = queryPoints(shape->bounds(), 4096);
  std::size_t i = 0;
  double sink = 0.0;
  for (auto _ : state) {
    sink += shape->signedDistance(pts[i++ & 4095]);
  }
  benchmark::DoNotOptimize(sink);
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(shape->describe());
}
BENCHMARK(BM_ImplicitSignedDistance)->DenseRange(0, kNumSpecs - 1);

void BM_ImplicitClosestPoint(benchmark::State& state) {
  const auto shape = parseShape(kSpecs[state.range(0)]);
  const auto pts = queryPoints(shape->bounds(), 4096);
  std::size_t i = 0;
  Vec3 sink = Vec3::Zero();
  for (auto _ : state) {
    Vec3 c, n;
    shape->closestPoint(pts[i++ & 4095], &c, &n);
    sink += c + n;
  }
  benchmark::DoNotOptimize(sink);
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(shape->describe());
}
BENCHMARK(BM_ImplicitClosestPoint)->DenseRange(0, kNumSpecs - 1);

void BM_ImplicitGradient(benchmark::State& state) {
  const auto shape = parseShape(kSpecs[state.range(0)]);
  const auto pts = queryPoints(shape->bounds(), 4096);
  std::size_t i = 0;
  Vec3 sink = Vec3::Zero();
  for (auto _ : state) sink += shape->gradient(pts[i++ & 4095]);
  benchmark::DoNotOptimize(sink);
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(shape->describe());
}
BENCHMARK(BM_ImplicitGradient)->DenseRange(0, kNumSpecs - 1);

const ContourBoundary& liverStack() {
  static std::shared_ptr<ContourBoundary> b;
  if (!b) {
    const auto liver = parseShape("ellipsoid:a=0.1,b=0.07,c=0.05");
    std::vector<double> w;
    for (double z = -0.04875; z < 0.05; z += 0.0025) w.push_back(z);
    b = std::make_shared<ContourBoundary>(
        ContourStack::fromPolygons(sliceBoundary(*liver, w, 0.001)));
  }
  return *b;
}

void BM_ContourSignedDistance(benchmark::State& state) {
  const ContourBoundary& b = liverStack();
  const auto pts = queryPoints(b.bounds(), 4096);
  std::size_t i = 0;
  double sink = 0.0;
  for (auto _ : state) sink += b.signedDistance(pts[i++ & 4095]);
  benchmark::DoNotOptimize(sink);
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(b.describe());
}
BENCHMARK(BM_ContourSignedDistance);

void BM_ContourStackBuild(benchmark::State& state) {
  const auto liver = parseShape("ellipsoid:a=0.1,b=0.07,c=0.05");
  std::vector<double> w;
  for (double z = -0.04875; z < 0.05; z += 0.0025) w.push_back(z);
  const auto polys = sliceBoundary(*liver, w, 0.001);
  for (auto _ : state) {
    ContourBoundary b(ContourStack::fromPolygons(polys));
    benchmark::DoNotOptimize(&b);
  }
}
BENCHMARK(BM_ContourStackBuild)->Unit(benchmark::kMillisecond);

void BM_PolygoniseSphere(benchmark::State& state) {
  const double h = 2.4 / state.range(0);
  Aabb box;
  box.min = Vec3::Constant(-1.2);
  box.max = Vec3::Constant(1.2);
  std::size_t triangles = 0;
  for (auto _ : state) {
    const TriangleMesh m = polygonise([](const Vec3& p) { return p.norm() - 1.0; }, 0.0, box, h);
    triangles = m.triangles.size();
  }
  const double points = std::pow(state.range(0) + 1.0, 3);
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * points));
  state.counters["triangles"] = static_cast<double>(triangles);
}
BENCHMARK(BM_PolygoniseSphere)->Arg(64)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
