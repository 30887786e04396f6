// Thread pool: every chunk runs exactly once (back to back and after blocking), exceptions
// propagate, chunks tile the range.
#include "particle_organ_model/core/common/parallel.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <tuple>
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

TEST(ThreadPool, BackToBackAndSlowRunsSeeEveryWrite) {
  // Runs that follow each other at once (the workers still spinning) and runs where a thread
  // sleeps past the spin (the others block): every index runs once a round and the caller sees
  // every write of the round; more threads than cores too; pools made and destroyed while their
  // workers spin.
  for (int threads : {2, 8}) {
    ThreadPool pool(threads);
    std::vector<long> value(threads, 0);
    long expect = 0;
    for (int round = 1; round <= 400; ++round) {
      pool.run([&](int t) {
        if (round % 50 == 0 && t == threads - 1)
          std::this_thread::sleep_for(std::chrono::microseconds(300));
        value[t] += round;
      });
      expect += round;
      for (int t = 0; t < threads; ++t) ASSERT_EQ(value[t], expect) << "round " << round;
    }
  }
  for (int k = 0; k < 50; ++k) {
    ThreadPool pool(3);
    std::atomic<int> n{0};
    pool.run([&](int) { ++n; });
    EXPECT_EQ(n.load(), 3);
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

TEST(ParallelChunks, RunsThePoolsChunksOnceOrSeriallyBelowTheThreshold) {
  for (int threads : {1, 2, 3}) {
    ThreadPool pool(threads);
    for (std::size_t n : {0u, 5u, 300u, 5000u}) {
      std::mutex m;
      std::vector<std::tuple<std::size_t, std::size_t, int>> calls;
      parallelChunks(&pool, n, 256, [&](std::size_t b, std::size_t e, int t) {
        std::lock_guard<std::mutex> lock(m);
        calls.emplace_back(b, e, t);
      });
      if (threads == 1 || n < 256) {
        ASSERT_EQ(calls.size(), 1u);
        EXPECT_EQ(calls[0], std::make_tuple(std::size_t(0), n, 0));
        continue;
      }
      ASSERT_EQ(calls.size(), static_cast<std::size_t>(threads));
      std::sort(calls.begin(), calls.end(),
                [](const auto& a, const auto& b) { return std::get<2>(a) < std::get<2>(b); });
      for (int t = 0; t < threads; ++t) {
        std::size_t b, e;
        ThreadPool::chunk(n, threads, t, &b, &e);
        EXPECT_EQ(calls[t], std::make_tuple(b, e, t)) << "n " << n << " thread " << t;
      }
    }
  }
  // Without a pool: serial.
  int calls = 0;
  parallelChunks(nullptr, 10000, 1, [&](std::size_t b, std::size_t e, int t) {
    ++calls;
    EXPECT_EQ(b, 0u);
    EXPECT_EQ(e, 10000u);
    EXPECT_EQ(t, 0);
  });
  EXPECT_EQ(calls, 1);
}
