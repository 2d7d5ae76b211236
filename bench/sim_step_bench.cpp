// Cost of one simulation step per node on the icosphere phantom: elastic
// (shape memory) + incompressible, gravity and a viscous medium. Reported as
// ns per node-step (the "ns_per_node_step" counter). Issue 2's target: at most
// 100 ns per node-step single-threaded at 10k nodes (aim below 50).
//   build/bench/sim_step_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include "respira/sim/builder.h"
#include "respira/sim/geometry.h"
#include "bench_sphere.h"
#include "bench_threads.h"
#include "respira/sim/simulator.h"

namespace {

using namespace respira::sim;

Model<double> Sphere(int subdivisions) {
  return respira::bench::BenchSphere(subdivisions);
}

void BM_Step(benchmark::State& state) {
  const int subdivisions = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  Model<double> m = Sphere(subdivisions);
  SimulationOptions o;
  o.time_step_s = 1e-5;  // small: the state stays smooth over many iterations
  o.threads = threads;
  Simulator<double> s(&m, o);
  for (auto _ : state) {
    if (!s.Step()) state.SkipWithError("step failed");
  }
  const double node_steps = static_cast<double>(state.iterations()) * m.num_elements();
  state.counters["nodes"] = m.num_elements();
  state.counters["ns_per_node_step"] =
      benchmark::Counter(node_steps * 1e-9, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// One thread against state.range(1) threads on the same sphere, alternated
// in blocks of 16 steps (bench_threads.h): issue 13's target is speedup >=
// 1.6 with 2 threads at 10k nodes, and never < 1 under load.
void BM_ThreadsSideBySide(benchmark::State& state) {
  const int subdivisions = static_cast<int>(state.range(0));
  Model<double> m1 = Sphere(subdivisions), m2 = m1;
  SimulationOptions o;
  o.time_step_s = 1e-5;
  o.threads = 1;
  Simulator<double> one(&m1, o);
  o.threads = static_cast<int>(state.range(1));
  Simulator<double> many(&m2, o);
  respira::bench::ThreadsSideBySide(state, 16, [&](int which, int64_t) { return (which ? many : one).Step(); });
  state.counters["nodes"] = m1.num_elements();
}

}  // namespace

// 2562, 10242 and 40962 nodes; 1 thread and 2 (all cores of the CI machine).
BENCHMARK(BM_Step)->ArgsProduct({{4, 5, 6}, {1, 2}})->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK(BM_ThreadsSideBySide)->ArgsProduct({{5, 6}, {2}})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
