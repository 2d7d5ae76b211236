#pragma once
// Step part 4: adjust the velocities to include the displacements imposed by
// the constraints (v += dx_constraint / dt), so that the next step starts from
// a consistent state. Imposed elements get the velocity of their prescribed
// motion, fixed elements none.
#include <cmath>
#include <type_traits>

#include "respira/sim/step/workspace.h"

namespace respira::sim {

//
// guard_fraction >= 0 also screens the step for the stability guard
// (Simulator::CheckStep) in the same pass: returns false if some non-fixed
// element may fail it, i.e. has a non-finite position or velocity, or moved
// more than guard_fraction * ws->shortest_edge_m in this step. It is a
// screen, never a verdict: false may be a false alarm (a sum that overflows),
// so the caller runs the exact check then; true means the exact check passes.
// For T other than double it always returns false when screening.
template <typename T>
bool AdjustVelocities(Model<T>* model, double dt, const ParallelOptions& par, StepWorkspace<T>* ws,
                      double guard_fraction = -1.0) {
  const int n = model->num_elements();
  const T inv_dt = T(1.0 / dt);
  const bool screen = guard_fraction >= 0.0;
  constexpr bool kDouble = std::is_same_v<T, double>;
  Matrix3X<T>& x = model->x;
  Matrix3X<T>& v = model->v;
  const Matrix3X<T>& x0 = ws->x_previous;
  const Matrix3X<T>& xu = ws->x_unconstrained;
  const double* edge = ws->shortest_edge_m.data();
  auto body = [&](int i) -> int {
    if (model->fixed[i]) {
      v.col(i).setZero();
      return 0;
    }
    if (ws->imposed[i]) {
      v.col(i) = (x.col(i) - x0.col(i)) * inv_dt;
    } else {
      v.col(i) += (x.col(i) - xu.col(i)) * inv_dt;
    }
    if (!screen) return 0;
    if constexpr (kDouble) {
      double moved2 = 0;
      for (int k = 0; k < 3; ++k) {
        const double dk = x(k, i) - x0(k, i);
        moved2 += dk * dk;
      }
      const double limit = guard_fraction * edge[i];
      // Any infinity or NaN among the six makes the sum non-finite.
      const double s = x(0, i) + x(1, i) + x(2, i) + v(0, i) + v(1, i) + v(2, i);
      return !(moved2 <= limit * limit) || !std::isfinite(s);
    } else {
      return 1;
    }
  };
  int suspect = 0;
  if (par.threads > 1 && n >= par.min_items) {
#pragma omp parallel for schedule(static) num_threads(par.threads) reduction(| : suspect)
    for (int i = 0; i < n; ++i) suspect |= body(i);
  } else {
    for (int i = 0; i < n; ++i) suspect |= body(i);
  }
  return !(screen && suspect);
}

}  // namespace respira::sim
