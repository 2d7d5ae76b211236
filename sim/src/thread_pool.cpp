#include "respira/sim/internal/thread_pool.h"

#include <chrono>

namespace respira::sim::internal {
namespace {

std::atomic<int> live_workers{0};
thread_local bool in_job = false;  // a chunk is running on this thread: Run nests serially

uint64_t Generation(uint64_t word) { return word >> 32; }
int ChunkCount(uint64_t word) { return static_cast<int>((word >> 16) & 0xFFFFu); }
int NextChunk(uint64_t word) { return static_cast<int>(word & 0xFFFFu); }

inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#else
  std::this_thread::yield();
#endif
}

// Spins until done() or kSpinMicroseconds have passed; returns done().
template <typename Done>
bool SpinBriefly(const Done& done) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::microseconds(ThreadPool::kSpinMicroseconds);
  for (int i = 0;; ++i) {
    if (done()) return true;
    CpuRelax();
    if ((i & 31) == 31 && std::chrono::steady_clock::now() >= deadline) return done();
  }
}

}  // namespace

ThreadPool::ThreadPool(int threads) {
  workers_.reserve(threads > 1 ? static_cast<size_t>(threads - 1) : 0);
  for (int i = 1; i < threads; ++i) {
    ++live_workers;  // counted from here, so that LiveWorkers is exact once this returns
    workers_.emplace_back([this] { WorkerLoop(); });
  }
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_.store(true);
  }
  work_cv_.notify_all();
  for (std::thread& t : workers_) t.join();
}

int ThreadPool::LiveWorkers() { return live_workers.load(); }

bool ThreadPool::RunChunks(uint64_t word) {
  const uint64_t generation = Generation(word);
  bool ran = false;
  while (Generation(word) == generation && NextChunk(word) < ChunkCount(word)) {
    // The claim: only a CAS on the whole word, so the chunk belongs to the
    // job whose fields (fn_, context_) were published before it.
    if (!job_.compare_exchange_weak(word, word + 1, std::memory_order_acq_rel, std::memory_order_acquire)) continue;
    const bool outer = in_job;
    in_job = true;
    fn_(context_, NextChunk(word));
    in_job = outer;
    ran = true;
    if (remaining_.fetch_sub(1) == 1 && caller_sleeping_.load()) {
      std::lock_guard<std::mutex> lock(mutex_);
      done_cv_.notify_one();
    }
    word = job_.load(std::memory_order_acquire);
  }
  return ran;
}

void ThreadPool::WorkerLoop() {
  uint64_t seen = 0;  // the generation last worked on
  auto news = [&] { return stop_.load() || Generation(job_.load()) != seen; };
  for (;;) {
    if (!SpinBriefly(news)) {
      std::unique_lock<std::mutex> lock(mutex_);
      ++sleeping_workers_;  // before the check in wait: Run sees it or we see the job
      work_cv_.wait(lock, news);
      --sleeping_workers_;
    }
    if (stop_.load()) break;
    const uint64_t word = job_.load(std::memory_order_acquire);
    seen = Generation(word);
    RunChunks(word);
  }
  --live_workers;
}

void ThreadPool::Run(int chunks, void (*fn)(void*, int), void* context) {
  if (chunks <= 0) return;
  bool serial = workers_.empty() || chunks == 1 || chunks > 0xFFFF || in_job;
  if (!serial) serial = busy_.exchange(true, std::memory_order_acquire);  // true: another Run owns the pool
  if (serial) {
    for (int c = 0; c < chunks; ++c) fn(context, c);
    return;
  }
  fn_ = fn;
  context_ = context;
  remaining_.store(chunks, std::memory_order_relaxed);
  const uint64_t generation = Generation(job_.load(std::memory_order_relaxed)) + 1;
  job_.store((generation << 32) | (static_cast<uint64_t>(chunks) << 16));  // published
  if (sleeping_workers_.load() > 0) {
    { std::lock_guard<std::mutex> lock(mutex_); }
    work_cv_.notify_all();
  }
  RunChunks(job_.load(std::memory_order_acquire));
  auto done = [&] { return remaining_.load() == 0; };  // seq_cst: pairs with caller_sleeping_
  if (!SpinBriefly(done)) {
    std::unique_lock<std::mutex> lock(mutex_);
    caller_sleeping_.store(true);
    done_cv_.wait(lock, done);
    caller_sleeping_.store(false);
  }
  busy_.store(false, std::memory_order_release);
}

}  // namespace respira::sim::internal
