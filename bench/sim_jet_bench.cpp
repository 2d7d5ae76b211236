// Cost of derivatives through the trunk's step (issue 13, "Derivatives"): a
// step with ceres::Jet<double, N> against a double step, measured in the
// same run and interleaved step by step (one double step, one Jet step, each
// timed with this thread's CPU clock), so that the ratio holds on a loaded
// machine. The trunk is built in-process by the phantoms library, as in
// trunk_bench; both simulators start from the same rest state and step into
// the contraction. Issue 13's target: ratio <= 1 + N for N = 4 and 8.
//   build/bench/sim_jet_bench --benchmark_counters_tabular=true
// Arguments: mean edge in mm (10 = default trunk, 20 = coarse).
// The Jets carry N tangents seeded on parameters calibration frees (the
// diaphragm contraction stiffness, shape-memory and link stiffnesses,
// damping), so the tangents are dense, as in a fit.
#include <benchmark/benchmark.h>
#include <ceres/jet.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "bench_trunk.h"
#include "respira/sim/simulator.h"

namespace {

using respira::bench::ThreadCpuSeconds;
using respira::bench::TrunkScene;

// Seeds tangent s (of N) on parameters in turn: every field keeps its value.
template <int N>
void SeedTangents(respira::sim::Model<ceres::Jet<double, N>>* m) {
  using Jet = ceres::Jet<double, N>;
  int s = 0;
  auto seed = [&](Jet* p) { p->v[s++ % N] += 1.0; };
  for (auto& mc : m->muscles) seed(&mc.k_N_per_m);
  for (auto& r : m->regions)
    if (r.memory.k_elasticity_N_per_m.a != 0.0) seed(&r.memory.k_elasticity_N_per_m);
  if (!m->links.empty()) {
    const int tangent = s++ % N;
    for (auto& l : m->links) l.k_N_per_m.v[tangent] += 1.0;
  }
  const int tangent = s++ % N;
  for (Jet& c : m->damping_N_s_per_m) c.v[tangent] += 1.0;
}

template <int N>
void BM_JetStep(benchmark::State& state) {
  using Jet = ceres::Jet<double, N>;
  const respira::data_io::Scene& scene = TrunkScene(static_cast<int>(state.range(0)));
  respira::sim::Model<double> model = scene.model;
  respira::sim::Model<Jet> model_jet = respira::sim::CastModel<Jet>(scene.model);
  SeedTangents<N>(&model_jet);
  respira::sim::SimulationOptions options = scene.options;
  options.threads = 1;
  options.guard.estimate_critical_time_step = false;
  respira::sim::Simulator<double> simulator(&model, options);
  respira::sim::Simulator<Jet> simulator_jet(&model_jet, options);
  double double_s = 0, jet_s = 0;
  for (auto _ : state) {
    // Sampled as Run samples with the default monitor interval (10 steps).
    const bool sampled = (simulator.steps() + 1) % 10 == 0;
    const double t0 = ThreadCpuSeconds();
    const bool ok = simulator.Step(sampled);
    const double t1 = ThreadCpuSeconds();
    const bool ok_jet = simulator_jet.Step(sampled);
    const double t2 = ThreadCpuSeconds();
    if (!ok || !ok_jet) state.SkipWithError("step failed");
    double_s += t1 - t0;
    jet_s += t2 - t1;
  }
  // The Jet run's values are the double run's (up to contraction of
  // multiply-adds): a check that both benchmarks stepped the same model.
  double diff = 0;
  for (Eigen::Index i = 0; i < model.x.cols(); ++i)
    for (int k = 0; k < 3; ++k) diff = std::max(diff, std::abs(model_jet.x(k, i).a - model.x(k, i)));
  // A hash of the double run's positions (FNV-1a over their bytes, 40 bits,
  // exact as a counter): equal across builds means the double step is
  // bitwise unchanged.
  uint64_t hash = 1469598103934665603ull;
  const auto* bytes = reinterpret_cast<const unsigned char*>(model.x.data());
  for (size_t b = 0; b < sizeof(double) * static_cast<size_t>(model.x.size()); ++b)
    hash = (hash ^ bytes[b]) * 1099511628211ull;
  state.counters["double_x_hash"] = static_cast<double>(hash >> 24);
  const double steps = static_cast<double>(state.iterations());
  state.counters["nodes"] = model.num_elements();
  state.counters["N"] = N;
  state.counters["double_ms"] = 1e3 * double_s / steps;
  state.counters["jet_ms"] = 1e3 * jet_s / steps;
  state.counters["ratio"] = jet_s / double_s;
  state.counters["target"] = 1 + N;
  state.counters["max_value_diff_m"] = diff;
}

}  // namespace

// Fixed iteration count: the same steps from rest for every N.
BENCHMARK_TEMPLATE(BM_JetStep, 1)->Arg(20)->Arg(10)->Iterations(300)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_JetStep, 4)->Arg(20)->Arg(10)->Iterations(300)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_JetStep, 8)->Arg(20)->Arg(10)->Iterations(300)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
