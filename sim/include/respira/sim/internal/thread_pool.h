#pragma once
// A small persistent thread pool for the step's per-element loops
// (ParallelFor, parallel_for.h), owned by a Simulator: `threads - 1` workers
// started once, the calling thread being the last one.
//
// Why not OpenMP: libgomp opens a team per loop (about a dozen per step) and
// its default wait spins for ~100 ms, so on a loaded machine two threads were
// 60x slower than one (BENCHMARKS.md, Speed). Here:
// - the wait is passive: a worker spins for at most kSpinMicroseconds after
//   its last job, then blocks on a condition variable;
// - chunks are claimed, not assigned: the caller claims chunks too and runs
//   every chunk no worker has claimed yet, so a worker the OS does not
//   schedule delays a loop by at most the one chunk it holds, never by a
//   whole share. Which thread runs a chunk does not change the result:
//   chunks are a fixed partition of the loop, and each iteration writes only
//   its own outputs (fixed-order reductions, kReductionBlock).
// - Run is not re-entrant: a Run from inside a job, or from a second thread
//   while one is under way, runs its chunks serially on the calling thread.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace respira::sim::internal {

class ThreadPool {
 public:
  // Bounded spin of a waiting thread before it blocks (see above).
  static constexpr int kSpinMicroseconds = 20;

  explicit ThreadPool(int threads);  // threads >= 1; 1: no worker at all
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  // Calls fn(context, c) once for every chunk c in [0, chunks) on the
  // calling thread and the workers; returns when every call has returned.
  // chunks < 2^16.
  void Run(int chunks, void (*fn)(void*, int), void* context);
  template <typename F>
  void Run(int chunks, const F& f) {
    Run(chunks, [](void* c, int i) { (*static_cast<const F*>(c))(i); }, const_cast<F*>(&f));
  }

  // Worker threads alive in the process (all pools): for leak tests.
  static int LiveWorkers();

 private:
  void WorkerLoop();
  // Claims and runs chunks of the job published as `word` (generation,
  // chunk count, next chunk: see job_); false when none was left.
  bool RunChunks(uint64_t word);

  std::vector<std::thread> workers_;
  // The job: generation (bits 32-63), chunk count (16-31), next unclaimed
  // chunk (0-15), in one word so that a late worker cannot claim a chunk of
  // a job other than the one whose fields it reads (a claim is a CAS on it).
  std::atomic<uint64_t> job_{0};
  void (*fn_)(void*, int) = nullptr;  // written before job_ is published
  void* context_ = nullptr;
  std::atomic<int> remaining_{0};     // chunks of the current job not finished
  std::atomic<bool> busy_{false};     // a Run is under way
  std::atomic<bool> stop_{false};
  // Blocking: workers wait for a new generation, the caller for remaining_ 0.
  std::mutex mutex_;
  std::condition_variable work_cv_, done_cv_;
  std::atomic<int> sleeping_workers_{0};
  std::atomic<bool> caller_sleeping_{false};
};

}  // namespace respira::sim::internal
