#pragma once
// Local shape memory: the elasticity of an elastic region (Promayon et al.
// 1996/1997; section 2.3 of the source paper). Each node P_i is coded at rest
// by three scalars (alpha, beta, gamma) relative to its 1-ring; at every step
// the ring gives back a target T_i, and a Linear Actuator Force pulls P_i
// towards it.
//
// The papers give no formula, so respira defines one. For node i with ring
// Q_1..Q_n (its neighbours, ordered counter-clockwise seen from outside; for
// a boundary node of an open surface the fan is open, from one boundary
// neighbour to the other):
//
//   c   = (1/n) sum_k Q_k                         ring centroid
//   a_k = Q_k - c
//   m   = sum_k a_k x a_{k+1}                     ring area vector (closed
//                                                 rings wrap k = n -> 1)
//   nu  = m / |m|                                 local normal
//   w   = a_1 - (a_1 . nu) nu,  e1 = w / |w|      first tangent, towards Q_1
//   e2  = nu x e1                                 second tangent
//   T_i = c + alpha e1 + beta e2 + gamma nu
//
// At rest (alpha, beta, gamma) = ((P_i - c).e1, (P_i - c).e2, (P_i - c).nu),
// so T_i = P_i. Properties, each tested:
// - Rigid motions: c, e1, e2, nu move with the ring, so T_i moves with P_i: no
//   force at rest or after any rotation + translation.
// - Not scale invariant: alpha, beta, gamma are lengths in metres, so a
//   uniformly scaled ring does not give back a scaled node. The rest size is
//   part of the memory.
// - Any valence >= 2. A boundary node with only two neighbours has a
//   degenerate fan (m = 0), so its ring is completed with the third vertex of
//   the triangle across the edge Q_1 Q_2 (see BuildShapeMemory).
//
// Forces: the elastic energy of a region with stiffness k is
//   E = 1/2 k sum_i |P_i - T_i|^2 .
// The force on every element is -dE/dP: on P_i itself -k (P_i - T_i) (the LAF
// of the paper) plus, on each ring node Q_j, the reaction
// k (dT_i/dQ_j)^T (P_i - T_i). Because E is invariant under rigid motions its
// gradient carries no net force and no net torque, so a deformed free body
// cannot propel or spin itself. The reaction is computed by reverse-mode
// differentiation of the formula above (ShapeMemoryResidualAndReaction).
#include <vector>

#include "respira/sim/types.h"

namespace respira::sim {

// Largest ring (valence) the shape-memory kernels support without allocation.
constexpr int kShapeMemoryMaxRing = 32;

struct ShapeMemoryCoordinates {
  double alpha_m = 0.0;  // along e1
  double beta_m = 0.0;   // along e2
  double gamma_m = 0.0;  // along nu (signed height above the ring plane)
};

// The target position T of a node with ring positions Q (3 by n, ordered),
// `closed` telling whether the ring wraps. Q must have n >= 2 columns and not
// be degenerate (collinear); the caller guards for non-finite results.
template <typename T, typename Ring>
Vec3<T> ShapeMemoryTarget(const Ring& Q, bool closed, const T& alpha, const T& beta,
                          const T& gamma) {
  const int n = static_cast<int>(Q.cols());
  Vec3<T> c = Q.col(0);
  for (int k = 1; k < n; ++k) c += Q.col(k);
  c /= T(n);
  Vec3<T> m = Vec3<T>::Zero();
  const int edges = closed ? n : n - 1;
  for (int k = 0; k < edges; ++k) {
    const int k1 = (k + 1 == n) ? 0 : k + 1;
    m += (Q.col(k) - c).cross(Q.col(k1) - c);
  }
  const Vec3<T> nu = m / Sqrt(m.squaredNorm());
  const Vec3<T> a1 = Q.col(0) - c;
  const Vec3<T> w = a1 - a1.dot(nu) * nu;
  const Vec3<T> e1 = w / Sqrt(w.squaredNorm());
  const Vec3<T> e2 = nu.cross(e1);
  return c + alpha * e1 + beta * e2 + gamma * nu;
}

// Rest coordinates of P relative to its ring Q (double only: rest data).
ShapeMemoryCoordinates ComputeShapeMemoryCoordinates(const Eigen::Vector3d& P,
                                                     const Eigen::Matrix3Xd& Q, bool closed);

// One node's share of the elastic forces, for stiffness k and node position P:
// returns the residual r = P - T (so the force on P is -k r) and writes into
// reaction_Q(:, j) = k (dT / dQ_j)^T r, the force on ring node j (the
// vector-Jacobian product of the target, by reverse-mode differentiation).
// `reaction_Q` must be 3 by n; it is overwritten. No allocation.
template <typename T, typename Ring, typename Grad>
Vec3<T> ShapeMemoryResidualAndReaction(const Ring& Q, bool closed, const T& alpha, const T& beta,
                                       const T& gamma, const Vec3<T>& P, const T& k,
                                       Grad& grad_Q) {
  const int n = static_cast<int>(Q.cols());
  // ---- forward pass (as ShapeMemoryTarget), keeping the intermediates
  Vec3<T> c = Q.col(0);
  for (int j = 1; j < n; ++j) c += Q.col(j);
  const T inv_n = T(1) / T(n);
  c *= inv_n;
  Vec3<T> a[kShapeMemoryMaxRing];
  for (int j = 0; j < n; ++j) a[j] = Q.col(j) - c;
  Vec3<T> m = Vec3<T>::Zero();
  for (int j = 0; j + 1 < n; ++j) m += a[j].cross(a[j + 1]);
  if (closed) m += a[n - 1].cross(a[0]);
  // Reciprocals once: divisions cost several multiplications each.
  const T inv_m_norm = T(1) / Sqrt(m.squaredNorm());
  const Vec3<T> nu = m * inv_m_norm;
  const T a1_nu = a[0].dot(nu);
  const Vec3<T> w = a[0] - a1_nu * nu;
  const T inv_w_norm = T(1) / Sqrt(w.squaredNorm());
  const Vec3<T> e1 = w * inv_w_norm;
  const Vec3<T> e2 = nu.cross(e1);
  const Vec3<T> residual = P - (c + alpha * e1 + beta * e2 + gamma * nu);
  const Vec3<T> g = k * residual;  // adjoint of T: force = -dE/dQ = (dT/dQ)^T k r

  // ---- reverse pass: adjoints of every intermediate, from T back to Q.
  const Vec3<T> g_e2 = beta * g;
  const Vec3<T> g_e1 = alpha * g + g_e2.cross(nu);  // e2 = nu x e1
  Vec3<T> g_nu = gamma * g + e1.cross(g_e2);
  // e1 = w / |w|
  const Vec3<T> g_w = (g_e1 - g_e1.dot(e1) * e1) * inv_w_norm;
  // w = a1 - (a1.nu) nu
  const T g_w_nu = g_w.dot(nu);
  const Vec3<T> g_a1 = g_w - g_w_nu * nu;
  g_nu -= g_w_nu * a[0] + a1_nu * g_w;
  // nu = m / |m|
  const Vec3<T> g_m = (g_nu - g_nu.dot(nu) * nu) * inv_m_norm;
  // m = sum_j a_j x a_{j+1}: the adjoint of a_j is (a_{j+1} - a_{j-1}) x g_m,
  // with the missing neighbour taken as 0 at the ends of an open fan. These
  // adjoints sum to zero on a closed ring, and to
  // (a_{n-1} - a_0) x g_m on an open one.
  Vec3<T> sum = g_a1;
  if (closed) {
    grad_Q.col(0) = (a[1] - a[n - 1]).cross(g_m) + g_a1;
    for (int j = 1; j + 1 < n; ++j) grad_Q.col(j) = (a[j + 1] - a[j - 1]).cross(g_m);
    grad_Q.col(n - 1) = (a[0] - a[n - 2]).cross(g_m);
  } else {
    grad_Q.col(0) = a[1].cross(g_m) + g_a1;
    for (int j = 1; j + 1 < n; ++j) grad_Q.col(j) = (a[j + 1] - a[j - 1]).cross(g_m);
    grad_Q.col(n - 1) = (-a[n - 2]).cross(g_m);
    // The telescoping sum leaves only the ends of the fan.
    sum += (a[n - 1] - a[0]).cross(g_m);
  }
  // a_j = Q_j - c, and T depends on c directly: g_c = g - sum_j g_{a_j};
  // c = mean(Q) spreads g_c equally over the ring.
  const Vec3<T> g_c_each = (g - sum) * inv_n;
  for (int j = 0; j < n; ++j) grad_Q.col(j) += g_c_each;
  return residual;
}

}  // namespace respira::sim
