// Cost of one simulation step per node on the icosphere phantom: elastic
// (shape memory) + incompressible, gravity and a viscous medium. Reported as
// ns per node-step (the "ns_per_node_step" counter). Issue 2's target: at most
// 100 ns per node-step single-threaded at 10k nodes (aim below 50).
//   build/bench/sim_step_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include "respira/sim/builder.h"
#include "respira/sim/geometry.h"
#include "bench_sphere.h"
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

}  // namespace

// 2562, 10242 and 40962 nodes; 1 thread and 2 (all cores of the CI machine).
BENCHMARK(BM_Step)->ArgsProduct({{4, 5, 6}, {1, 2}})->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_MAIN();
