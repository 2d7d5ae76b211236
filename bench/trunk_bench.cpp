// Speed of the generic trunk (`respira phantom trunk`, issue 3): steps per
// second of the whole model and the ratio of simulated time to wall time,
// single-threaded. The scene is built in-process by the phantoms library
// (phantoms::MakeTrunkPhantom) and loaded from memory exactly as
// `respira simulate` loads the written files; stepping starts from rest and
// runs on through the breathing cycle (the activation is periodic).
// Issue 3's target: the default trunk (mean edge <= 10 mm) at least 2x faster
// than real time on one core with a 1 ms step (real_time_ratio >= 2).
//   build/bench/trunk_bench --benchmark_counters_tabular=true
// Arguments: mean edge in mm (10 = default trunk, 20 = coarse).
#include <benchmark/benchmark.h>

#include <chrono>

#include "bench_threads.h"
#include "bench_trunk.h"
#include "respira/sim/simulator.h"

namespace {

using respira::bench::ThreadCpuSeconds;
using respira::bench::TrunkScene;

void BM_TrunkStep(benchmark::State& state) {
  const respira::data_io::Scene& scene = TrunkScene(static_cast<int>(state.range(0)));
  respira::sim::Model<double> model = scene.model;
  respira::sim::SimulationOptions options = scene.options;
  options.threads = 1;
  options.guard.estimate_critical_time_step = false;
  respira::sim::Simulator<double> simulator(&model, options);
  double wall_s = 0, cpu_s = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = ThreadCpuSeconds();
    // Sampled as Run samples with the default monitor interval (10 steps)
    // and no frames: layers are placed in those steps only.
    if (!simulator.Step(/*sampled=*/(simulator.steps() + 1) % 10 == 0)) state.SkipWithError("step failed");
    cpu_s += ThreadCpuSeconds() - c0;
    wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  const double steps = static_cast<double>(state.iterations());
  state.counters["nodes"] = model.num_elements();
  state.counters["time_step_ms"] = options.time_step_s * 1e3;
  state.counters["steps_per_s"] = steps / wall_s;
  // Simulated seconds per wall-clock second (>= 2: the target).
  state.counters["real_time_ratio"] = steps * options.time_step_s / wall_s;
  // The same from this thread's CPU time: on a loaded machine wall time
  // also measures the other processes.
  state.counters["cpu_time_ratio"] = steps * options.time_step_s / cpu_s;
}

// One thread against state.range(1) threads on the trunk, alternated in
// blocks of 20 steps, each sampled every 10 steps as above (bench_threads.h).
// Issue 13's target: speedup >= 1.6 with 2 threads at the default mesh.
void BM_TrunkThreadsSideBySide(benchmark::State& state) {
  const respira::data_io::Scene& scene = TrunkScene(static_cast<int>(state.range(0)));
  respira::sim::Model<double> m1 = scene.model, m2 = scene.model;
  respira::sim::SimulationOptions options = scene.options;
  options.guard.estimate_critical_time_step = false;
  options.threads = 1;
  respira::sim::Simulator<double> one(&m1, options);
  options.threads = static_cast<int>(state.range(1));
  respira::sim::Simulator<double> many(&m2, options);
  respira::bench::ThreadsSideBySide(state, 20, [&](int which, int64_t k) {
    return (which ? many : one).Step(/*sampled=*/(k + 1) % 10 == 0);
  });
  state.counters["nodes"] = m1.num_elements();
}

}  // namespace

// Fixed iteration count: 1000 steps from rest into the contraction.
BENCHMARK(BM_TrunkStep)->Arg(10)->Arg(20)->Iterations(1000)->Unit(benchmark::kMillisecond)->UseRealTime();
// 50 blocks: 1000 steps of each from rest into the contraction.
BENCHMARK(BM_TrunkThreadsSideBySide)->Args({10, 2})->Args({20, 2})->Iterations(50)->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_MAIN();
