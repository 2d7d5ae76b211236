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
#include <cmath>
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
namespace internal {
// A plain 3-vector of scalars for the hot kernel: compilers keep its three
// components in registers, where Eigen's packet code for 3-vectors spends
// most of its instructions shuffling (measured: 3x fewer instructions).
template <typename T>
struct S3 {
  T x, y, z;
  S3 operator+(const S3& o) const { return {x + o.x, y + o.y, z + o.z}; }
  S3 operator-(const S3& o) const { return {x - o.x, y - o.y, z - o.z}; }
  // By a scalar of another type too: a constant (double, Pack) times Jets
  // costs a multiplication per tangent, a Jet times a Jet two.
  template <typename S>
  S3 operator*(const S& s) const { return {x * s, y * s, z * s}; }
  S3& operator+=(const S3& o) { x += o.x; y += o.y; z += o.z; return *this; }
  S3& operator-=(const S3& o) { x -= o.x; y -= o.y; z -= o.z; return *this; }
  T dot(const S3& o) const { return x * o.x + y * o.y + z * o.z; }
  S3 cross(const S3& o) const { return {y * o.z - z * o.y, z * o.x - x * o.z, x * o.y - y * o.x}; }
};
}  // namespace internal

namespace internal {
// The kernel on any lane type T: a scalar (double, Jet) or a pack of nodes
// (Pack, kPackLanes nodes of equal valence at once; JetPack, the same for
// Jets). Q(k, j), P and k are in T; the rest coordinates in C, which is T or,
// when no parameter flows into them, its constant counterpart (double for a
// Jet, Pack for a JetPack); store(j, v) receives the reaction force on ring
// node j.
template <typename T, typename C, typename Ring, typename Store>
S3<T> ShapeMemoryKernel(const Ring& Q, bool closed, const C& alpha, const C& beta, const C& gamma,
                        const S3<T>& p, const T& k, const Store& store) {
  using V = S3<T>;
  const int n = static_cast<int>(Q.cols());
  // ---- forward pass (as ShapeMemoryTarget), keeping the intermediates
  V a[kShapeMemoryMaxRing];
  V c{T(0), T(0), T(0)};
  for (int j = 0; j < n; ++j) {
    a[j] = V{Q(0, j), Q(1, j), Q(2, j)};
    c += a[j];
  }
  const C inv_n = C(1) / C(n);
  c = c * inv_n;
  for (int j = 0; j < n; ++j) a[j] -= c;
  V m{T(0), T(0), T(0)};
  for (int j = 0; j + 1 < n; ++j) m += a[j].cross(a[j + 1]);
  if (closed) m += a[n - 1].cross(a[0]);
  // Reciprocals once: divisions cost several multiplications each.
  const T inv_m_norm = T(1) / Sqrt(m.dot(m));
  const V nu = m * inv_m_norm;
  const T a1_nu = a[0].dot(nu);
  const V w = a[0] - nu * a1_nu;
  const T inv_w_norm = T(1) / Sqrt(w.dot(w));
  const V e1 = w * inv_w_norm;
  const V e2 = nu.cross(e1);
  const V r = p - (c + e1 * alpha + e2 * beta + nu * gamma);
  const V g = r * k;  // adjoint of T: force = -dE/dQ = (dT/dQ)^T k r

  // ---- reverse pass: adjoints of every intermediate, from T back to Q.
  const V g_e2 = g * beta;
  const V g_e1 = g * alpha + g_e2.cross(nu);  // e2 = nu x e1
  V g_nu = g * gamma + e1.cross(g_e2);
  // e1 = w / |w|
  const V g_w = (g_e1 - e1 * g_e1.dot(e1)) * inv_w_norm;
  // w = a1 - (a1.nu) nu
  const T g_w_nu = g_w.dot(nu);
  const V g_a1 = g_w - nu * g_w_nu;
  g_nu -= a[0] * g_w_nu + g_w * a1_nu;
  // nu = m / |m|
  const V g_m = (g_nu - nu * g_nu.dot(nu)) * inv_m_norm;
  // m = sum_j a_j x a_{j+1}: the adjoint of a_j is (a_{j+1} - a_{j-1}) x g_m,
  // with the missing neighbour taken as 0 at the ends of an open fan. These
  // adjoints sum to zero on a closed ring, and to (a_{n-1} - a_0) x g_m on an
  // open one. a_j = Q_j - c, and T depends on c directly, so
  // g_c = g - sum_j g_{a_j}, which c = mean(Q) spreads equally over the ring.
  V sum = g_a1;
  if (!closed) sum += (a[n - 1] - a[0]).cross(g_m);
  const V g_c_each = (g - sum) * inv_n;
  const V zero{T(0), T(0), T(0)};
  const V first_prev = closed ? a[n - 1] : zero;
  const V last_next = closed ? a[0] : zero;
  store(0, (a[1] - first_prev).cross(g_m) + g_a1 + g_c_each);
  for (int j = 1; j + 1 < n; ++j) store(j, (a[j + 1] - a[j - 1]).cross(g_m) + g_c_each);
  store(n - 1, (last_next - a[n - 2]).cross(g_m) + g_c_each);
  return r;
}
}  // namespace internal

template <typename T, typename C, typename Ring, typename Grad>
Vec3<T> ShapeMemoryResidualAndReaction(const Ring& Q, bool closed, const C& alpha, const C& beta,
                                       const C& gamma, const Vec3<T>& P, const T& k,
                                       Grad& grad_Q) {
  const internal::S3<T> r = internal::ShapeMemoryKernel(
      Q, closed, alpha, beta, gamma, internal::S3<T>{P(0), P(1), P(2)}, k,
      [&](int j, const internal::S3<T>& v) {
        grad_Q(0, j) = v.x;
        grad_Q(1, j) = v.y;
        grad_Q(2, j) = v.z;
      });
  return Vec3<T>(r.x, r.y, r.z);
}

namespace internal {
// kPackLanes doubles processed as one lane (GCC/Clang vector extension):
// that many nodes of the same valence go through the kernel together. The
// kernel is one long dependent chain (two square roots and divisions per
// node); packing independent nodes shortens the chain per node and fills the
// vector registers. Lane-wise arithmetic is the scalar arithmetic, so the
// results are bitwise those of the scalar path.
constexpr int kPackLanes = 4;
struct Pack {
  typedef double vec __attribute__((vector_size(8 * kPackLanes)));
  vec v;
  Pack() = default;
  Pack(double s) {  // NOLINT: broadcast, like a scalar literal
    for (int i = 0; i < kPackLanes; ++i) v[i] = s;
  }
  explicit Pack(vec w) : v(w) {}
  Pack operator+(const Pack& o) const { return Pack(v + o.v); }
  Pack operator-(const Pack& o) const { return Pack(v - o.v); }
  Pack operator*(const Pack& o) const { return Pack(v * o.v); }
  Pack operator/(const Pack& o) const { return Pack(v / o.v); }
  Pack& operator+=(const Pack& o) { v += o.v; return *this; }
  Pack& operator-=(const Pack& o) { v -= o.v; return *this; }
  double operator[](int i) const { return v[i]; }
  double& operator[](int i) { return v[i]; }
};
inline Pack Sqrt(const Pack& x) {
  Pack r;
  for (int i = 0; i < kPackLanes; ++i) r[i] = std::sqrt(x[i]);
  return r;
}
}  // namespace internal

}  // namespace respira::sim
