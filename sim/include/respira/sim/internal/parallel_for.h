#pragma once
// ParallelFor: the per-element loop of parallel.h's contract, on the pool of
// ParallelOptions (internal/thread_pool.h). Serial, on the calling thread,
// with one thread, without a pool, or when the loop's work is below
// min_items. The loop [0, n) is cut into a fixed partition of chunks (a
// function of n and the pool's size only); each iteration must be
// independent of the others, so results do not depend on the thread count
// nor on which thread runs a chunk.
#include <algorithm>
#include <cstdint>

#include "respira/sim/internal/thread_pool.h"
#include "respira/sim/parallel.h"

namespace respira::sim::internal {

// Chunks per thread: more than one, so that a thread the OS does not
// schedule holds back at most a small part of a loop (the others claim the
// rest), few enough that claiming costs nothing.
constexpr int kChunksPerThread = 4;

// The loops that were OpenMP regions before the pool (the *Outlined
// variants) run each range inside an OpenMP region of one thread: GCC
// outlines the region's loop into a function of its own, and since it fuses
// multiply-adds (FMA) per function, where a loop's code stands decides its
// last bits. Compiled there as before, the double step stays bitwise that of
// the OpenMP build (sim_jet_bench's double_x_hash), for any thread count: the
// pool's chunks run the same outlined loop. A team of one thread starts no
// thread and waits for none (libgomp runs it on the caller).
template <typename Body>
void RunRangeOutlined(const Body& body, int begin, int end) {
#pragma omp parallel for schedule(static) num_threads(1)
  for (int i = begin; i < end; ++i) body(i);
}

// body(begin, end) over a fixed partition of [0, n) into ranges. `work`
// (defaults to n) is what is compared with min_items, for loops over blocks
// of items.
template <typename Body>
inline void ParallelForRanges(int n, const ParallelOptions& par, const Body& body, int64_t work = -1) {
  if (n <= 0) return;
  if (work < 0) work = n;
  if (par.threads <= 1 || par.pool == nullptr || par.pool->threads() <= 1 || work < par.min_items || n < 2) {
    body(0, n);
    return;
  }
  const int chunks = std::min(n, kChunksPerThread * std::min(par.threads, par.pool->threads()));
  par.pool->Run(chunks, [&](int c) {
    const int begin = static_cast<int>(int64_t(n) * c / chunks);
    const int end = static_cast<int>(int64_t(n) * (c + 1) / chunks);
    body(begin, end);
  });
}

// body(i) for every i in [0, n).
template <typename Body>
inline void ParallelFor(int n, const ParallelOptions& par, const Body& body, int64_t work = -1) {
  ParallelForRanges(
      n, par,
      [&](int begin, int end) {
        for (int i = begin; i < end; ++i) body(i);
      },
      work);
}

// The same, each range in RunRangeOutlined (above).
template <typename Body>
inline void ParallelForOutlined(int n, const ParallelOptions& par, const Body& body, int64_t work = -1) {
  ParallelForRanges(n, par, [&](int begin, int end) { RunRangeOutlined(body, begin, end); }, work);
}

}  // namespace respira::sim::internal
