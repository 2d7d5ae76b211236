#pragma once
// ParallelFor: the per-element loop of parallel.h's contract. Serial (no
// OpenMP region at all) when one thread is asked for or the loop is shorter
// than min_items: an OpenMP region with a false `if` clause still costs a
// team set-up per loop, about a dozen per step. Each iteration must be
// independent of the others, so results do not depend on the thread count.
#include "respira/sim/parallel.h"

namespace respira::sim::internal {

template <typename Body>
inline void ParallelFor(int n, const ParallelOptions& par, const Body& body) {
  if (par.threads > 1 && n >= par.min_items) {
#pragma omp parallel for schedule(static) num_threads(par.threads)
    for (int i = 0; i < n; ++i) body(i);
  } else {
    for (int i = 0; i < n; ++i) body(i);
  }
}

}  // namespace respira::sim::internal
