#pragma once
// How the per-element loops are parallelised (internal::ParallelFor on a
// Simulator's thread pool, internal/thread_pool.h). Loops shorter than
// min_items run serially: below it the hand-over costs more than it saves.
// Results never depend on `threads` (fixed partitions, fixed-order
// reductions). Without a pool (a free function called outside a Simulator)
// every loop runs on the calling thread, whatever `threads` says.
namespace respira::sim {

namespace internal {
class ThreadPool;
}

struct ParallelOptions {
  int threads = 1;
  int min_items = 2048;
  internal::ThreadPool* pool = nullptr;  // not owned
};

}  // namespace respira::sim
