#pragma once
// Step part 4: adjust the velocities to include the displacements imposed by
// the constraints (v += dx_constraint / dt), so that the next step starts from
// a consistent state. Imposed elements get the velocity of their prescribed
// motion, fixed elements none.
#include <atomic>
#include <cmath>
#include <type_traits>

#include "respira/sim/internal/parallel_for.h"
#include "respira/sim/step/workspace.h"

namespace respira::sim {

//
// guard_fraction >= 0 also screens the step for the stability guard
// (Simulator::CheckStep) in the same pass: returns false if some non-fixed
// element may fail it, i.e. has a non-finite position or velocity, or moved
// more than guard_fraction * ws->shortest_edge_m in this step. It is a
// screen, never a verdict: false may be a false alarm (a sum that overflows),
// so the caller runs the exact check then; true means the exact check passes.
// For Jets the screen looks at the values, as the exact check does.
template <typename T>
bool AdjustVelocities(Model<T>* model, double dt, const ParallelOptions& par, StepWorkspace<T>* ws,
                      double guard_fraction = -1.0) {
  const int n = model->num_elements();
  const double inv_dt = 1.0 / dt;  // a double: cheaper with Jets, the same with doubles
  const bool screen = guard_fraction >= 0.0;
  // Raw columns: through Eigen blocks and the workspace's vectors the compiler
  // reloads every base pointer per element (they might alias the stores).
  T* const v = model->v.data();
  const T* const x = model->x.data();
  const T* const x0 = ws->x_previous.data();
  const T* const xu = ws->x_unconstrained.data();
  const uint8_t* const fixed = model->fixed.data();
  const uint8_t* const imposed = ws->imposed.data();
  const double* const edge = ws->shortest_edge_m.data();
  auto body = [&](int i) -> int {
    T* vi = v + 3 * i;
    const T* xi = x + 3 * i;
    if (fixed[i]) {
      vi[0] = vi[1] = vi[2] = T(0);
      return 0;
    }
    if (imposed[i]) {
      const T* x0i = x0 + 3 * i;
      for (int k = 0; k < 3; ++k) vi[k] = (xi[k] - x0i[k]) * inv_dt;
    } else {
      const T* xui = xu + 3 * i;
      for (int k = 0; k < 3; ++k) vi[k] += (xi[k] - xui[k]) * inv_dt;
    }
    if (!screen) return 0;
    // On the values (CheckStep looks at nothing else; ValueOf is the
    // identity for double).
    const T* x0i = x0 + 3 * i;
    double moved2 = 0;
    for (int k = 0; k < 3; ++k) {
      const double dk = ValueOf(xi[k]) - ValueOf(x0i[k]);
      moved2 += dk * dk;
    }
    const double limit = guard_fraction * edge[i];
    // Any infinity or NaN among the six makes the sum non-finite.
    const double s =
        ValueOf(xi[0]) + ValueOf(xi[1]) + ValueOf(xi[2]) + ValueOf(vi[0]) + ValueOf(vi[1]) + ValueOf(vi[2]);
    return !(moved2 <= limit * limit) || !std::isfinite(s);
  };
  std::atomic<int> suspect{0};  // an OR: the same whatever the order
  auto over = [&](int count, const auto& element) {
    internal::ParallelForRanges(count, par, [&](int begin, int end) {
      int any = 0;
      for (int k = begin; k < end; ++k) any |= body(element(k));
      if (any) suspect.fetch_or(any, std::memory_order_relaxed);
    });
  };
  if (!ws->node_lists || ws->full_step) {
    over(n, [](int i) { return i; });
  } else {
    // The elements that can have moved: integrated, placed, and the nodes of
    // the layers placed in this step (fixed ones keep v = 0 from the first).
    for (const std::vector<int32_t>* list : {&ws->integrated, &ws->placed})
      over(static_cast<int>(list->size()), [list](int k) { return (*list)[k]; });
    for (size_t l = 0; l < model->layers.size(); ++l) {
      if (!ws->layer_placed_now[l]) continue;
      const std::vector<Index>& nodes = model->layers[l].nodes;
      over(static_cast<int>(nodes.size()), [&nodes](int k) { return static_cast<int>(nodes[k]); });
    }
  }
  return !(screen && suspect.load(std::memory_order_relaxed));
}

}  // namespace respira::sim
