#pragma once
// One thread against several, side by side in the same run: two simulators
// of the same model stepped alternately in blocks, so that the load of the
// other processes weighs on both alike (the ratio is what is meaningful on
// a loaded machine). Wall time per step and the process's CPU time (all its
// threads) per step, and the load average. Shared by sim_step_bench and
// trunk_bench.
#include <benchmark/benchmark.h>
#include <stdlib.h>
#include <time.h>

#include <chrono>
#include <cstdint>

namespace respira::bench {

// CPU seconds of a clock: CLOCK_PROCESS_CPUTIME_ID (all threads) or
// CLOCK_THREAD_CPUTIME_ID (this one).
inline double CpuSeconds(clockid_t clock) {
  timespec t;
  clock_gettime(clock, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

inline double ProcessCpuSeconds() { return CpuSeconds(CLOCK_PROCESS_CPUTIME_ID); }

// step(which, k) steps simulator `which` (0: one thread, 1: several) for its
// k-th time and returns false on failure. Each benchmark iteration is one
// block of `block` steps of each, the order of the two alternating.
template <typename Step>
void ThreadsSideBySide(benchmark::State& state, int block, const Step& step) {
  double wall[2] = {0, 0}, cpu[2] = {0, 0};
  int64_t steps[2] = {0, 0};
  double load_sum = 0;
  int64_t blocks = 0;
  for (auto _ : state) {
    for (int turn = 0; turn < 2; ++turn) {
      const int which = (turn + static_cast<int>(blocks)) % 2;
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = ProcessCpuSeconds();
      for (int k = 0; k < block; ++k)
        if (!step(which, steps[which]++)) state.SkipWithError("step failed");
      cpu[which] += ProcessCpuSeconds() - c0;
      wall[which] += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    double load[1] = {0};
    if (getloadavg(load, 1) == 1) load_sum += load[0];
    ++blocks;
  }
  const double n1 = static_cast<double>(steps[0]), n2 = static_cast<double>(steps[1]);
  state.counters["wall_ms_1"] = 1e3 * wall[0] / n1;
  state.counters["wall_ms_N"] = 1e3 * wall[1] / n2;
  state.counters["cpu_ms_1"] = 1e3 * cpu[0] / n1;
  state.counters["cpu_ms_N"] = 1e3 * cpu[1] / n2;
  // > 1: N threads are faster than one (wall clock, same run).
  state.counters["speedup"] = (wall[0] / n1) / (wall[1] / n2);
  state.counters["load_avg"] = blocks ? load_sum / static_cast<double>(blocks) : 0.0;
}

}  // namespace respira::bench
