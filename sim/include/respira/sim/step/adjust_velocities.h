#pragma once
// Step part 4: adjust the velocities to include the displacements imposed by
// the constraints (v += dx_constraint / dt), so that the next step starts from
// a consistent state. Imposed elements get the velocity of their prescribed
// motion, fixed elements none.
#include "respira/sim/step/workspace.h"

namespace respira::sim {

template <typename T>
void AdjustVelocities(Model<T>* model, double dt, const ParallelOptions& par, StepWorkspace<T>* ws) {
  const int n = model->num_elements();
  const T inv_dt = T(1.0 / dt);
#pragma omp parallel for schedule(static) num_threads(par.threads) if (n >= par.min_items)
  for (int i = 0; i < n; ++i) {
    if (model->fixed[i]) {
      model->v.col(i).setZero();
    } else if (ws->imposed[i]) {
      model->v.col(i) = (model->x.col(i) - ws->x_previous.col(i)) * inv_dt;
    } else {
      model->v.col(i) += (model->x.col(i) - ws->x_unconstrained.col(i)) * inv_dt;
    }
  }
}

}  // namespace respira::sim
