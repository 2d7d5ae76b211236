#pragma once
// Muscle contraction LAFs integrated implicitly (SimulationOptions::
// implicit_contraction), so that their stiffness no longer sets the stable
// time step.
//
// Each contraction LAF pulls end i of a segment towards a target P*_i
// (muscle.h): F_i = -k (P_i - P*_i). With the target held over the step
// (its dependence on the other end and on the segment's direction stays
// explicit) the LAF's force at the end of the step is, exactly for this
// linear law, F_i(x + h v') = F_i(x) - k h v'. Taking it there (backward
// Euler in the LAF, forward in everything else) gives per node, with
// K_i = sum of k(t) over the segments at node i and a kick of duration tau
// (h, or h/2 for velocity Verlet's first half kick):
//   v' (1 + tau h K_i / m_i) = v + tau F_i(x) / m_i,     x' = x + h v'.
// Why this removes K from the stability limit: the LAFs' stiffness matrix
// K_laf has per segment the blocks [A -A; -A A] with A <= k I (the target-
// held stiffness bounds the true one: A = k (u u^T + (1 - Lc/L)(I - u u^T))),
// so K_laf <= 2 D with D = diag(K_i I). A mode of stiffness kappa of the
// scheme is stable while h^2 kappa <= 4 m + 2 h^2 D (the linear recurrence
// (m + h^2 D) l^2 - (2 m + h^2 D - h^2 kappa) l + m = 0 has |l| <= 1), i.e.
// while the other forces alone satisfy the explicit limit h <= 2 sqrt(m/k).
// The price: the LAF mode is damped numerically (the denominator), by a
// factor 1 / (1 + h^2 K_i / m_i) on its velocity per step; a single node
// on an LAF follows the implicit-Euler recurrence of the oscillator.
//
// Everything is templated on T (the stiffness is k a(t), so a Jet carries
// dK/dparameter); fixed-order serial loops (deterministic).
#include <algorithm>
#include <vector>

#include "respira/sim/model.h"
#include "respira/sim/muscle.h"
#include "respira/sim/step/workspace.h"

namespace respira::sim {

// The integrated elements that are ends of a contraction segment, ascending,
// once each; sets ws->contraction_node (per element, 1 for those) and sizes
// ws->contraction_stiffness_N_per_m (per element, 0).
template <typename T>
void PrepareImplicitContraction(const Model<T>& model, StepWorkspace<T>* ws) {
  const int n = model.num_elements();
  ws->contraction_node.assign(n, 0);
  ws->contraction_stiffness_N_per_m.assign(n, T(0));
  ws->contraction_nodes.clear();
  for (const MuscleContraction<T>& mc : model.muscles)
    for (const auto& [i, j] : mc.fibres.segments) {
      if (!ws->pinned[i]) ws->contraction_node[i] = 1;
      if (!ws->pinned[j]) ws->contraction_node[j] = 1;
    }
  for (int i = 0; i < n; ++i)
    if (ws->contraction_node[i]) ws->contraction_nodes.push_back(i);
}

// K_i = sum over the segments at node i of k(t_s) (N/m), for the segments
// AddContractionForces applies at positions x (a segment of zero length has
// no direction and no force, so no stiffness either).
template <typename T>
void ImplicitContractionStiffness(const Model<T>& model, const Matrix3X<T>& x, double t_s, StepWorkspace<T>* ws) {
  std::vector<T>& K = ws->contraction_stiffness_N_per_m;
  for (int32_t i : ws->contraction_nodes) K[i] = T(0);
  for (const MuscleContraction<T>& mc : model.muscles) {
    const T k = ContractionStiffness(mc, t_s);
    for (const auto& [i, j] : mc.fibres.segments) {
      if (!(ValueOf((x.col(i) - x.col(j)).squaredNorm()) > 0.0)) continue;
      if (ws->contraction_node[i]) K[i] += k;
      if (ws->contraction_node[j]) K[j] += k;
    }
  }
}

// The implicit kick of one node (formula at the top): v <- (v + tau a) /
// (1 + tau h K_i / m_i), with a = F_i / m_i. Returns the acceleration the
// kick applied, (v' - v) / tau = a - h K_i v' / m_i.
template <typename T, typename Col>
Vec3<T> ImplicitContractionKick(Col v, const Vec3<T>& a, double tau, double h, const T& K_i, const T& inverse_mass) {
  const T scale = T(1) / (T(1) + (tau * h) * K_i * inverse_mass);
  const Vec3<T> v_new = (Vec3<T>(v) + tau * a) * scale;
  v = v_new;
  return a - (h * K_i * inverse_mass) * v_new;
}

}  // namespace respira::sim
