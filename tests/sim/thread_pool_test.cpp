// The simulator's thread pool (internal/thread_pool.h) and ParallelFor on it:
// every chunk exactly once, nested and concurrent Runs, the fixed partition,
// and no thread left behind by many simulators in a row.
#include "respira/sim/internal/thread_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <thread>
#include <vector>

#include "respira/sim/internal/parallel_for.h"
#include "respira/sim/simulator.h"
#include "sim_test_util.h"

namespace respira::sim {
namespace {

using internal::ThreadPool;

// Runs `chunks` chunks `repeats` times; each chunk adds 1 to its counter.
std::vector<int> CountChunkCalls(ThreadPool* pool, int chunks, int repeats) {
  std::vector<std::atomic<int>> calls(static_cast<size_t>(chunks));
  for (auto& c : calls) c.store(0);
  for (int r = 0; r < repeats; ++r) pool->Run(chunks, [&](int c) { calls[c].fetch_add(1); });
  std::vector<int> out;
  for (auto& c : calls) out.push_back(c.load());
  return out;
}

TEST(ThreadPool, EveryChunkRunsExactlyOncePerRun) {
  for (int threads : {1, 2, 3}) {
    ThreadPool pool(threads);
    EXPECT_EQ(pool.threads(), threads);
    for (int chunks : {1, 2, 7, 1000}) {
      const std::vector<int> calls = CountChunkCalls(&pool, chunks, 300);
      for (int c = 0; c < chunks; ++c)
        ASSERT_EQ(calls[c], 300) << "chunk " << c << " of " << chunks << ", " << threads << " threads";
    }
  }
}

TEST(ThreadPool, NestedAndConcurrentRunsCompleteOnTheCallingThread) {
  ThreadPool pool(2);
  // Nested: a Run from inside a chunk runs its chunks serially, on that thread.
  std::atomic<int> inner{0};
  pool.Run(8, [&](int) {
    const std::thread::id me = std::this_thread::get_id();
    pool.Run(5, [&](int) {
      EXPECT_EQ(std::this_thread::get_id(), me);
      inner.fetch_add(1);
    });
  });
  EXPECT_EQ(inner.load(), 8 * 5);
  // Concurrent: two threads share one pool (one of them runs serially).
  std::atomic<int> total{0};
  auto user = [&] {
    for (int r = 0; r < 500; ++r) pool.Run(16, [&](int) { total.fetch_add(1); });
  };
  std::thread a(user), b(user);
  a.join();
  b.join();
  EXPECT_EQ(total.load(), 2 * 500 * 16);
}

TEST(ThreadPool, ParallelForCoversTheRangeInAFixedPartition) {
  ThreadPool pool(3);
  ParallelOptions par{3, 1, &pool};
  for (int n : {1, 2, 5, 12, 13, 10001}) {
    std::vector<int> hits(static_cast<size_t>(n), 0);
    std::vector<std::pair<int, int>> ranges(static_cast<size_t>(3 * internal::kChunksPerThread), {-1, -1});
    std::atomic<int> calls{0};
    internal::ParallelForRanges(n, par, [&](int begin, int end) {
      for (int i = begin; i < end; ++i) ++hits[i];
      ranges[calls.fetch_add(1)] = {begin, end};
    });
    for (int i = 0; i < n; ++i) ASSERT_EQ(hits[i], 1) << "item " << i << " of " << n;
    // min(n, 12) chunks, of n / chunks items rounded down or up.
    const int chunks = std::min(n, 3 * internal::kChunksPerThread);
    EXPECT_EQ(calls.load(), chunks) << n;
    for (int c = 0; c < calls.load(); ++c) {
      const int size = ranges[c].second - ranges[c].first;
      EXPECT_GE(size, n / chunks);
      EXPECT_LE(size, n / chunks + 1);
    }
  }
  // Below min_items, or without a pool: one range, on the calling thread.
  int calls = 0;
  internal::ParallelForRanges(100, ParallelOptions{3, 101, &pool}, [&](int b, int e) { calls += (b == 0 && e == 100); });
  internal::ParallelForRanges(100, ParallelOptions{3, 1, nullptr}, [&](int b, int e) { calls += (b == 0 && e == 100); });
  EXPECT_EQ(calls, 2);
}

TEST(ThreadPool, FiftySimulatorsInARowLeaveNoThreadBehind) {
  const int before = ThreadPool::LiveWorkers();
  testing::SphereSpec spec;
  spec.incompressible = true;
  for (int k = 0; k < 50; ++k) {
    Model<double> m = testing::ElasticSphere(spec);
    SimulationOptions o;
    o.time_step_s = 1e-4;
    o.threads = 1 + k % 4;  // 0 to 3 workers
    o.parallel_min_items = 16;
    {
      Simulator<double> s(&m, o);
      EXPECT_EQ(ThreadPool::LiveWorkers() - before, o.threads - 1) << "simulator " << k;
      for (int i = 0; i < 5; ++i) ASSERT_TRUE(s.Step());
    }
    // Workers count themselves out before join returns.
    ASSERT_EQ(ThreadPool::LiveWorkers(), before) << "after simulator " << k;
  }
}

}  // namespace
}  // namespace respira::sim
