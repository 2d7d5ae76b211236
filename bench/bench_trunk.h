#pragma once
// The generic trunk as the benchmarks build it (in-process, by the phantoms
// library, loaded from memory exactly as `respira simulate` loads the written
// files), and this thread's CPU clock, which on a loaded machine measures
// the benchmark alone. Shared by trunk_bench and sim_jet_bench.
#include <time.h>

#include <map>

#include "bench_threads.h"
#include "respira/data_io/scene.h"
#include "respira/phantoms/trunk.h"

namespace respira::bench {

inline double ThreadCpuSeconds() { return CpuSeconds(CLOCK_THREAD_CPUTIME_ID); }

// The scene for a mean edge of `edge_mm`, built once per process.
inline const data_io::Scene& TrunkScene(int edge_mm) {
  static std::map<int, data_io::Scene> scenes;
  auto it = scenes.find(edge_mm);
  if (it != scenes.end()) return it->second;
  phantoms::TrunkOptions options;
  options.mean_edge_m = edge_mm * 1e-3;
  return scenes.emplace(edge_mm, phantoms::MakeTrunkPhantom(options).scene.Load()).first->second;
}

}  // namespace respira::bench
