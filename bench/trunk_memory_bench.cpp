// Peak resident memory of a run per node (issue 13's target: at most 2 KiB
// per node above a 12-node model's, the libraries' own share). Not a Google
// Benchmark: peak RSS is per process, so each model runs in a process of its
// own:
//   build/bench/trunk_memory_bench sphere 12      (icosahedron, the baseline)
//   build/bench/trunk_memory_bench sphere 40962
//   build/bench/trunk_memory_bench trunk          (the default trunk)
//   bash scripts/memory_per_node.sh build          (all three, KiB per node)
// The model is built in-process; its construction's temporaries are returned
// to the system (malloc_trim) and the peak is reset (/proc/self/clear_refs)
// before the run, so the figure is the run's: model, simulator and 200 steps
// (sampled every 10, as Run does). Prints "nodes N peak_rss_kib K".
#include <malloc.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "respira/data_io/scene.h"
#include "respira/phantoms/trunk.h"
#include "bench_sphere.h"
#include "respira/sim/builder.h"
#include "respira/sim/geometry.h"
#include "respira/sim/simulator.h"

namespace {

using namespace respira::sim;

long StatusKib(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) return std::atol(line.c_str() + std::string(key).size());
  return -1;
}

Model<double> Sphere(int nodes) {
  const int s = IcosphereSubdivisionsForNodes(nodes);
  if (s < 0) {
    std::fprintf(stderr, "no icosphere has %d nodes (12, 42, 162, ..., 40962)\n", nodes);
    std::exit(2);
  }
  return respira::bench::BenchSphere(s);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string what = argc > 1 ? argv[1] : "";
  Model<double> model;
  SimulationOptions options;
  if (what == "sphere" && argc > 2) {
    model = Sphere(std::atoi(argv[2]));
    options.time_step_s = 1e-5;
  } else if (what == "trunk") {
    respira::data_io::Scene scene = respira::phantoms::MakeTrunkPhantom({}).scene.Load();
    model = scene.model;
    options = scene.options;
  } else {
    std::fprintf(stderr, "usage: %s sphere NODES | trunk\n", argv[0]);
    return 2;
  }
  options.threads = 1;
  options.guard.estimate_critical_time_step = false;
  malloc_trim(0);
  { std::ofstream("/proc/self/clear_refs") << "5"; }  // VmHWM := VmRSS
  Simulator<double> simulator(&model, options);
  for (int k = 1; k <= 200; ++k)
    if (!simulator.Step(k % 10 == 0)) {
      std::fprintf(stderr, "step %d failed\n", k);
      return 1;
    }
  std::printf("nodes %d peak_rss_kib %ld\n", model.num_elements(), StatusKib("VmHWM:"));
  return 0;
}
