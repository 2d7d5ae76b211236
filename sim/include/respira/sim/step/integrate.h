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
//
// With SimulationOptions::implicit_contraction the ends of contraction
// segments (ws->contraction_node) take the implicit kick of
// implicit_contraction.h instead, with the same kick durations.
#include "respira/sim/internal/parallel_for.h"
#include "respira/sim/step/implicit_contraction.h"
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

// Also saves the start-of-step state of the elements it integrates
// (x_previous, v_previous) and their unconstrained positions; with the
// workspace's node lists (workspace.h) only those columns, else all.
template <typename T>
void IntegrateUnconstrained(Model<T>* model, IntegratorType integrator, double dt, const ParallelOptions& par,
                            StepWorkspace<T>* ws) {
  // Time steps as doubles: a Jet times a double costs half a Jet times a Jet.
  const double h = dt, half_h = 0.5 * dt;
  Matrix3X<T>& x = model->x;
  Matrix3X<T>& v = model->v;
  const bool first = ws->first_step;
  const bool implicit = !ws->contraction_node.empty();
  auto body = [&](int i) {
    ws->x_previous.col(i) = x.col(i);
    ws->v_previous.col(i) = v.col(i);
    const Vec3<T> a = ws->force.col(i) * ws->inverse_mass[i];
    if (implicit && ws->contraction_node[i]) {
      const bool verlet = integrator == IntegratorType::kVelocityVerlet;
      const Vec3<T> applied = ImplicitContractionKick(v.col(i), a, verlet && first ? half_h : h, h,
                                                      ws->contraction_stiffness_N_per_m[i], ws->inverse_mass[i],
                                                      ws->contraction_lumping);
      if (verlet) ws->acceleration_previous.col(i) = applied;
    } else if (integrator == IntegratorType::kSymplecticEuler) {
      v.col(i) += h * a;
    } else {
      if (!first) v.col(i) += half_h * a;  // completes v_n
      v.col(i) += half_h * a;              // v_{n+1/2}
      ws->acceleration_previous.col(i) = a;
    }
    x.col(i) += h * v.col(i);
    ws->x_unconstrained.col(i) = x.col(i);
  };
  if (ws->node_lists) {
    const std::vector<int32_t>& list = ws->integrated;
    internal::ParallelFor(static_cast<int>(list.size()), par, [&](int k) { body(list[k]); });
  } else {
    ws->x_previous = x;
    ws->v_previous = v;
    internal::ParallelFor(model->num_elements(), par, [&](int i) {
      if (!ws->pinned[i]) body(i);
    });
    ws->x_unconstrained = x;
  }
  ws->first_step = false;
}

}  // namespace respira::sim
