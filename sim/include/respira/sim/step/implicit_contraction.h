#pragma once
// Muscle contraction LAFs integrated implicitly (SimulationOptions::
// implicit_contraction), so that their stiffness no longer sets the stable
// time step.
//
// Each contraction LAF pulls end i of a segment towards a target P*_i
// (muscle.h): F_i = -k (P_i - P*_i), whose derivative with respect to P_i,
// the target held, is -k I. With K_i the sum of k(t) over the segments at
// node i, the LAFs' force at the end of the step is taken as
//   F_i(x + h v') ~ F_i(x) - h K_i (v' - g v),
// g = SimulationOptions::implicit_contraction_lumping in [0, 1]: g = 0 holds
// the target over the step (backward Euler in the LAF, forward in every
// other force); g = 1 lets it move with the node's start-of-step velocity
// (its fibre neighbours lumped onto the node). Per node, with a kick of
// duration tau (h, or h/2 for velocity Verlet's first half kick):
//   v' = v + tau F_i(x) w_i - (1 - g) h^2 K_i w_i v,   w_i = 1 / (m_i + h^2 K_i),
//   x' = x + h v'.
// g = 0 is the implicit-Euler recurrence of the oscillator (one node on an
// LAF converges to its target at any step, its LAF mode damped by the factor
// m / (m + h^2 K) on the velocity per step); g = 1 adds no damping: it is the
// explicit step with the node's inertia m + h^2 K (mass scaling).
// The constraint projections (compartments) weight these nodes by the same
// w_i: with the physical 1/m the projection's reaction on them would be
// (m + h^2 K) / m times too strong, and the equilibrium would move (the
// trunk's apex descended 13.6 instead of 20.0 mm).
// Why this removes K from the stability limit: the LAFs' stiffness matrix
// K_laf has per segment the blocks [A -A; -A A] with A <= k I (the target-
// held stiffness bounds the true one: A = k (u u^T + (1 - Lc/L)(I - u u^T))),
// so K_laf <= 2 D with D = diag(K_i I). A mode of stiffness kappa is stable
// while h^2 kappa <= 4 m + 2 (1 + g) h^2 D (the roots l of
// (m + h^2 D) l^2 - (2 m + (1 + g) h^2 D - h^2 kappa) l + m + g h^2 D = 0
// satisfy |l| <= 1), i.e. while the other forces alone satisfy the explicit
// limit h <= 2 sqrt(m / k_other).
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
// once each; sets ws->contraction_node (per element, 1 for those), sizes
// ws->contraction_stiffness_N_per_m (per element, 0) and keeps the lumping
// (SimulationOptions::implicit_contraction_lumping, in [0, 1]).
template <typename T>
void PrepareImplicitContraction(const Model<T>& model, double lumping, StepWorkspace<T>* ws) {
  const int n = model.num_elements();
  ws->contraction_node.assign(n, 0);
  ws->contraction_stiffness_N_per_m.assign(n, T(0));
  ws->contraction_nodes.clear();
  ws->contraction_lumping = lumping;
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
// no direction and no force, so no stiffness either), and the inverse mass
// of those nodes for this step of h seconds, 1 / (m_i + h^2 K_i), which the
// kick and the constraint projections use.
template <typename T>
void ImplicitContractionStiffness(const Model<T>& model, const Matrix3X<T>& x, double t_s, double h,
                                  StepWorkspace<T>* ws) {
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
  for (int32_t i : ws->contraction_nodes) ws->inverse_mass[i] = T(1) / (model.mass_kg[i] + (h * h) * K[i]);
}

// The implicit kick of one node (formula at the top), with the step's
// inverse mass w = 1 / (m + h^2 K) and a = F w. Returns the acceleration the
// kick applied, (v' - v) / tau.
template <typename T, typename Col>
Vec3<T> ImplicitContractionKick(Col v, const Vec3<T>& a, double tau, double h, const T& K_i, const T& inverse_mass,
                                double lumping = 0.0) {
  const Vec3<T> v_old = v;
  const Vec3<T> v_new = v_old + tau * a - (((1.0 - lumping) * h * h) * K_i * inverse_mass) * v_old;
  v = v_new;
  return (v_new - v_old) / tau;
}

}  // namespace respira::sim
