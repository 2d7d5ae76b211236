#pragma once
// Strain stiffening of the local shape memory: the smallest extension of the
// elastic LAF (shape_memory.h) whose stiffness grows with the deformation,
// as biological membranes do (the red blood cell's spectrin network:
// Mills et al. 2004 needed a hyperelastic Yeoh term, C3 (I1 - 3)^3, for the
// same optical-tweezers data; one linear stiffness cannot follow both the
// soft start and the stiff end of that curve).
//
// For node i with residual r_i = P_i - T_i (shape_memory.h) the strain is
//   e_i = |r_i| / l_i,
// with l_i the node's rest ring radius (root mean square distance of its
// ring nodes from their centroid at rest, ShapeMemory::ring_radius_m), so
// that e0 is dimensionless and does not scale with the mesh. The energy is
//   E_i = 1/2 k [ |r_i|^2 + |r_i|^4 / (2 e0^2 l_i^2) ]
// and its gradient is the linear law's with the stiffness
//   k(e_i) = k (1 + (e_i / e0)^2)
// in place of k: the force on P_i is -k(e_i) r_i and the reactions on the
// ring are k(e_i) (dT_i/dQ_j)^T r_i. E_i still depends only on the
// rigid-invariant r_i, so the forces carry no net force or torque. e0 -> inf
// gives back the linear law; the scene key is `stiffening_strain` (e0,
// absent: linear).
//
// Stability: along r_i the tangent stiffness is k (1 + 3 (e_i / e0)^2), so
// the critical time step shrinks with the strain; the step estimated from k
// (the small-strain stiffness) holds only while e_i stays well below e0, and
// the stability guard stops a run that outgrows it.
#include "respira/sim/shape_memory.h"

namespace respira::sim {

// k(e) = k (1 + (e/e0)^2) with e^2 = residual_sq_m2 / ring_radius_m^2.
template <typename T>
T StiffenedShapeMemoryK(const T& k, const T& residual_sq_m2, double ring_radius_m, const T& e0) {
  return k * (T(1) + residual_sq_m2 / (e0 * e0 * T(ring_radius_m * ring_radius_m)));
}

// E_i = 1/2 k [s + s^2 / (2 e0^2 l^2)], s = |r|^2 (for tests and reports).
template <typename T>
T StiffenedShapeMemoryEnergy(const T& k, const T& residual_sq_m2, double ring_radius_m, const T& e0) {
  return T(0.5) * k *
         (residual_sq_m2 + residual_sq_m2 * residual_sq_m2 / (T(2) * e0 * e0 * T(ring_radius_m * ring_radius_m)));
}

// ShapeMemoryResidualAndReaction with the stiffened law: the reactions are
// linear in the stiffness, so the kernel runs once at stiffness 1 and its
// reactions are scaled by k(e). Returns r; *k_of_e = k(e) (the force on P is
// -k(e) r).
template <typename T, typename Ring, typename Grad>
Vec3<T> StiffenedShapeMemoryResidualAndReaction(const Ring& Q, bool closed, const T& alpha, const T& beta,
                                                const T& gamma, const Vec3<T>& P, const T& k, const T& e0,
                                                double ring_radius_m, Grad& grad_Q, T* k_of_e) {
  const Vec3<T> r = ShapeMemoryResidualAndReaction(Q, closed, alpha, beta, gamma, P, T(1), grad_Q);
  *k_of_e = StiffenedShapeMemoryK(k, r.squaredNorm(), ring_radius_m, e0);
  grad_Q *= *k_of_e;
  return r;
}

}  // namespace respira::sim
