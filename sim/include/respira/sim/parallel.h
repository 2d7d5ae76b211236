#pragma once
// How the per-element loops are parallelised (OpenMP). Loops shorter than
// min_items run serially: below it the thread start-up costs more than it
// saves. Results never depend on `threads` (fixed-order reductions).
namespace respira::sim {

struct ParallelOptions {
  int threads = 1;
  int min_items = 2048;
};

}  // namespace respira::sim
