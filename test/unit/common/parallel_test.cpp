// Thread pool: every chunk runs exactly once, exceptions propagate, chunks tile the range.
#include "particle_organ_model/core/common/parallel.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

#include "particle_organ_model/core/common/errors.hpp"

using namespace particle_organ_model::core;

TEST(ThreadPool, RunsEachThreadIndexOnceManyTimes) {
  for (int threads : {1, 2, 5}) {
    ThreadPool pool(threads);
    std::vector<int> hits(threads, 0);
    for (int round = 0; round < 200; ++round) pool.run([&](int t) { ++hits[t]; });
    for (int h : hits) EXPECT_EQ(h, 200);
  }
}

TEST(ThreadPool, ChunksTileTheRange) {
  for (std::size_t n : {0u, 1u, 7u, 1000u}) {
    for (int parts : {1, 3, 8}) {
      std::size_t expect = 0;
      for (int t = 0; t < parts; ++t) {
        std::size_t b, e;
        ThreadPool::chunk(n, parts, t, &b, &e);
        EXPECT_EQ(b, expect);
        EXPECT_LE(b, e);
        expect = e;
      }
      EXPECT_EQ(expect, n);
    }
  }
}

TEST(ThreadPool, ExceptionsPropagateAndPoolStaysUsable) {
  ThreadPool pool(3);
  EXPECT_THROW(pool.run([](int t) {
    if (t == 2) throw std::runtime_error("worker failed");
  }),
               std::runtime_error);
  std::atomic<int> n{0};
  pool.run([&](int) { ++n; });
  EXPECT_EQ(n.load(), 3);
  EXPECT_THROW(ThreadPool(0), InvalidArgument);
}
