#pragma once
// Step part 2: explicit integration of the equation of motion, without any
// constraint. Fixed and imposed elements are left in place here; part 3 puts
// imposed elements where their time function says.
//
// Symplectic Euler (first order):  v += dt F/m;  x += dt v.
// Velocity Verlet (second order for position-dependent forces), written as
// kick-drift-kick with one force evaluation per step: the model's v holds the
// half-step velocity v_{n-1/2}; with a_n = F(x_n)/m,
//   v_n = v_{n-1/2} + dt/2 a_n,   v_{n+1/2} = v_n + dt/2 a_n,
//   x_{n+1} = x_n + dt v_{n+1/2}.
// Velocity-dependent forces (the viscous medium) are evaluated with the
// prediction v_n ~ v_{n-1/2} + dt/2 a_{n-1}, whose O(dt^2) error keeps the
// scheme second order.
#include "respira/sim/step/workspace.h"

namespace respira::sim {

// The velocity at which forces are evaluated at the start of a step.
template <typename T>
const Matrix3X<T>& VelocityForForces(const Model<T>& model, IntegratorType integrator, double dt,
                                     StepWorkspace<T>* ws, Matrix3X<T>* scratch) {
  if (integrator == IntegratorType::kSymplecticEuler || ws->first_step) return model.v;
  *scratch = model.v + T(0.5 * dt) * ws->acceleration_previous;
  return *scratch;
}

template <typename T>
void IntegrateUnconstrained(Model<T>* model, IntegratorType integrator, double dt, const ParallelOptions& par,
                            StepWorkspace<T>* ws) {
  const int n = model->num_elements();
  const T h = T(dt), half_h = T(0.5 * dt);
  Matrix3X<T>& x = model->x;
  Matrix3X<T>& v = model->v;
  ws->x_previous = x;
#pragma omp parallel for schedule(static) num_threads(par.threads) if (n >= par.min_items)
  for (int i = 0; i < n; ++i) {
    if (ws->pinned[i]) continue;
    const Vec3<T> a = ws->force.col(i) * ws->inverse_mass[i];
    if (integrator == IntegratorType::kSymplecticEuler) {
      v.col(i) += h * a;
    } else {
      if (!ws->first_step) v.col(i) += half_h * a;  // completes v_n
      v.col(i) += half_h * a;                       // v_{n+1/2}
      ws->acceleration_previous.col(i) = a;
    }
    x.col(i) += h * v.col(i);
  }
  ws->first_step = false;
  ws->x_unconstrained = x;
}

}  // namespace respira::sim
