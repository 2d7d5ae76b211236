#pragma once
// Membrane elasticity of an elastic or muscular region in physical units: a
// thin shell whose in-plane stiffness is a surface Young's modulus Et (N/m,
// Young's modulus times thickness) with a Poisson ratio nu, and whose bending
// stiffness is a bending modulus D (N*m). Unlike the local shape memory
// (shape_memory.h), whose stiffness is per node, the energy below is a sum of
// integrals over the surface, so the same Et, nu, D give the same response on
// any sufficiently fine mesh.
//
//   // rest data once (BuildMembrane, builder.h), then every step:
//   AddMembraneForces(region.membrane, region.triangles, x, &force);
//
// In-plane: the constant-strain triangle with the St-Venant-Kirchhoff law
// (e.g. Bonet & Wood, Nonlinear Continuum Mechanics, ch. 6; Sifakis & Barbic
// 2012, "FEM simulation of 3D deformable solids", section 4). For triangle t
// with rest edge matrix Dm (2 by 2, in a rest frame of the triangle's plane),
// rest area A and current edges Ds = [x1 - x0, x2 - x0] (3 by 2):
//   F   = Ds Dm^-1                          deformation gradient, 3 by 2
//   E   = 1/2 (F^T F - I)                   Green strain, 2 by 2
//   S   = lambda tr(E) I + 2 mu E           second Piola-Kirchhoff stress, N/m
//   W   = lambda/2 tr(E)^2 + mu tr(E^2)     energy per rest area, J/m^2
//   lambda = Et nu / (1 - nu^2),  mu = Et / (2 (1 + nu))   (plane stress)
//   E_t = A W,  forces [f1 f2] = -A F S Dm^-T,  f0 = -f1 - f2.
// In the small-strain limit this is linear plane-stress elasticity: a uniform
// biaxial strain e gives the membrane tension Et e / (1 - nu) (N/m).
//
// Bending: the discrete-shell hinge (Grinspun et al. 2003, "Discrete
// shells"; Bergou et al. 2006). For each interior edge e = (x0, x1) with
// opposite vertices x2 (triangle x0 x1 x2) and x3 (triangle x1 x0 x3):
//   theta = atan2((N1 x N2) . e/|e|, N1 . N2),  N1 = e x (x2 - x0),
//           N2 = (x3 - x0) x e                    signed dihedral angle, rad
//   E_e   = D/2 w_e (theta - theta_rest)^2,  w_e = |e_rest|^2 / (A1 + A2)_rest.
// The weight is |e|^2 / A_e of Grinspun et al. (A_e = (A1 + A2) / 3, the area
// the edge stands for) divided by 3: on an equilateral mesh, with a small
// deflection w of a flat plate, the sum is then exactly the Kirchhoff plate
// energy D/2 [(w_xx + w_yy)^2 - 2 (1 - nu_b) (w_xx w_yy - w_xy^2)] with an
// effective bending Poisson ratio nu_b = -1/3 (derived in
// tests/sim/membrane_test.cpp). The (Laplacian w)^2 term, which alone sets a
// clamped plate's deflection, has the coefficient D/2 on such meshes. The
// hinge energy is known to depend on the triangulation's anisotropy
// (Wardetzky et al. 2007, "Discrete quadratic curvature energies"): on
// strongly irregular meshes expect errors of tens of percent in D.
// A clamped edge is a fixed band of triangles; the zero slope then holds
// on the band's midline (a piecewise-linear surface has its slopes on the
// triangles), which is where the edge is. Boundary edges have no hinge: a
// free or simply supported edge rotates freely.
// theta > 0 where the surface is convex seen from outside (a sphere with
// outward triangles); theta_rest is the rest angle, so the rest shape has
// no bending energy.
//
// All forces are -dE/dx (tested against finite differences of the energy),
// with no net force or torque (the energy is invariant under rigid motions).
// Explicit time steps: in-plane waves limit dt ~ h sqrt(rho_s / Et), bending
// dt ~ h^2 sqrt(rho_s / D) (h: edge length, rho_s: mass per area); the
// simulator's critical time step estimate includes both.
#include <array>
#include <cmath>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "respira/sim/types.h"

namespace respira::sim {

// Moduli and rest data of a region's membrane. Rest data (double: geometry,
// never fitted) come from BuildMembrane; the three moduli are T so that a
// calibration can fit them.
template <typename T>
struct Membrane {
  T youngs_modulus_times_thickness_N_per_m = T(0);  // Et, >= 0
  T poisson_ratio = T(0);                           // nu, in (-1, 0.5]
  T bending_modulus_N_m = T(0);                     // D, >= 0
  // Per row of Region::triangles: the inverse rest edge matrix Dm^-1 (1/m)
  // and the rest area (m^2).
  std::vector<Eigen::Matrix2d> rest_inverse;
  std::vector<double> rest_area_m2;
  // Per interior edge: {x0, x1, x2, x3} (global element indices; x0 x1 the
  // edge, x2 and x3 the opposite vertices, as in the header comment), the
  // rest dihedral angle (rad) and the weight w_e = |e|^2 / (A1 + A2) (1).
  std::vector<std::array<Index, 4>> hinge;
  std::vector<double> hinge_rest_angle_rad;
  std::vector<double> hinge_weight;

  bool empty() const { return rest_area_m2.empty(); }
};

// Plane-stress Lame constants (N/m) of a surface modulus Et and Poisson ratio nu.
template <typename T>
void MembraneLame(const T& Et, const T& nu, T* lambda, T* mu) {
  *lambda = Et * nu / (T(1) - nu * nu);
  *mu = Et / (T(2) * (T(1) + nu));
}

// The rest data of one triangle: Dm^-1 in the frame (e1 along x1 - x0, e2 in
// the plane) and the area. Returns false for a degenerate triangle.
bool MembraneTriangleRest(const Eigen::Vector3d& X0, const Eigen::Vector3d& X1, const Eigen::Vector3d& X2,
                          Eigen::Matrix2d* rest_inverse, double* area_m2);

// St-Venant-Kirchhoff energy (J) of one constant-strain triangle; with f
// non-null, adds its forces -dE/dx_k to f[0..2].
template <typename T>
T MembraneTriangleEnergy(const Vec3<T>& x0, const Vec3<T>& x1, const Vec3<T>& x2,
                         const Eigen::Matrix2d& rest_inverse, double area_m2, const T& lambda, const T& mu,
                         Vec3<T>* f0 = nullptr, Vec3<T>* f1 = nullptr, Vec3<T>* f2 = nullptr) {
  Eigen::Matrix<T, 3, 2> Ds;
  Ds.col(0) = x1 - x0;
  Ds.col(1) = x2 - x0;
  const Eigen::Matrix<T, 2, 2> Dinv = rest_inverse.template cast<T>();
  const Eigen::Matrix<T, 3, 2> F = Ds * Dinv;
  Eigen::Matrix<T, 2, 2> E = T(0.5) * (F.transpose() * F);
  E(0, 0) -= T(0.5);
  E(1, 1) -= T(0.5);
  const T trace = E(0, 0) + E(1, 1);
  const T A = T(area_m2);
  const T energy =
      A * (T(0.5) * lambda * trace * trace +
           mu * (E(0, 0) * E(0, 0) + E(1, 1) * E(1, 1) + T(2) * E(0, 1) * E(0, 1)));
  if (f0 != nullptr) {
    Eigen::Matrix<T, 2, 2> S = T(2) * mu * E;
    S(0, 0) += lambda * trace;
    S(1, 1) += lambda * trace;
    const Eigen::Matrix<T, 3, 2> H = -A * (F * S) * Dinv.transpose();
    *f1 += H.col(0);
    *f2 += H.col(1);
    *f0 -= H.col(0) + H.col(1);
  }
  return energy;
}

// The signed dihedral angle (rad) of the hinge x0 x1 (x2, x3) (header
// comment); with grad non-null, its gradient d theta / d x_k in grad[0..3].
template <typename T>
T HingeAngle(const Vec3<T>& x0, const Vec3<T>& x1, const Vec3<T>& x2, const Vec3<T>& x3,
             std::array<Vec3<T>, 4>* grad = nullptr) {
  using std::atan2;
  const Vec3<T> e = x1 - x0;
  const Vec3<T> N1 = e.cross(x2 - x0);
  const Vec3<T> N2 = (x3 - x0).cross(e);
  const T len = Sqrt(e.squaredNorm());
  const T theta = atan2(N1.cross(N2).dot(e) / len, N1.dot(N2));
  if (grad != nullptr) {
    // Moving x2 along n1 by d rotates triangle 1 about the edge by -d / h2
    // (h2 = |N1| / |e|); the edge vertices take the barycentric shares that
    // keep the gradient free of net force and torque.
    const Vec3<T> g2 = -len / N1.squaredNorm() * N1;
    const Vec3<T> g3 = -len / N2.squaredNorm() * N2;
    const T inv = T(1) / e.squaredNorm();
    (*grad)[2] = g2;
    (*grad)[3] = g3;
    (*grad)[0] = ((x2 - x1).dot(e) * inv) * g2 + ((x3 - x1).dot(e) * inv) * g3;
    (*grad)[1] = -((x2 - x0).dot(e) * inv) * g2 - ((x3 - x0).dot(e) * inv) * g3;
  }
  return theta;
}

// Bending energy (J) of one hinge, E = D/2 w (theta - theta_rest)^2; with f
// non-null, adds its forces -dE/dx_k to f[0..3].
template <typename T>
T HingeBendingEnergy(const Vec3<T>& x0, const Vec3<T>& x1, const Vec3<T>& x2, const Vec3<T>& x3,
                     double rest_angle_rad, double weight, const T& D, std::array<Vec3<T>, 4>* f = nullptr) {
  std::array<Vec3<T>, 4> g;
  const T theta = HingeAngle(x0, x1, x2, x3, f ? &g : nullptr);
  const T d = theta - T(rest_angle_rad);
  const T kw = D * T(weight);
  if (f != nullptr)
    for (int k = 0; k < 4; ++k) (*f)[k] -= (kw * d) * g[k];
  return T(0.5) * kw * d * d;
}

// Total membrane energy (J) of a region at positions x (3 by #elements);
// triangles: the region's (global indices, the rows rest_inverse refers to).
template <typename T>
T MembraneEnergy(const Membrane<T>& m, const Triangles& triangles, const Matrix3X<T>& x) {
  T lambda, mu;
  MembraneLame(m.youngs_modulus_times_thickness_N_per_m, m.poisson_ratio, &lambda, &mu);
  T energy = T(0);
  for (Eigen::Index t = 0; t < triangles.rows(); ++t)
    energy += MembraneTriangleEnergy<T>(x.col(triangles(t, 0)), x.col(triangles(t, 1)), x.col(triangles(t, 2)),
                                        m.rest_inverse[t], m.rest_area_m2[t], lambda, mu);
  for (size_t h = 0; h < m.hinge.size(); ++h) {
    const auto& q = m.hinge[h];
    energy += HingeBendingEnergy<T>(x.col(q[0]), x.col(q[1]), x.col(q[2]), x.col(q[3]), m.hinge_rest_angle_rad[h],
                                    m.hinge_weight[h], m.bending_modulus_N_m);
  }
  return energy;
}

// Adds the membrane forces -dE/dx of a region to force (3 by #elements).
// Serial, in triangle then hinge order: the same sums for any thread count.
template <typename T>
void AddMembraneForces(const Membrane<T>& m, const Triangles& triangles, const Matrix3X<T>& x, Matrix3X<T>* force) {
  T lambda, mu;
  MembraneLame(m.youngs_modulus_times_thickness_N_per_m, m.poisson_ratio, &lambda, &mu);
  // A zero modulus contributes nothing in double; for a Jet its derivative
  // part may not be zero, so every term is evaluated.
  constexpr bool kDouble = std::is_same_v<T, double>;
  const bool stretch = !kDouble || ValueOf(m.youngs_modulus_times_thickness_N_per_m) != 0.0;
  for (Eigen::Index t = 0; stretch && t < triangles.rows(); ++t) {
    const Index a = triangles(t, 0), b = triangles(t, 1), c = triangles(t, 2);
    Vec3<T> f[3] = {Vec3<T>::Zero(), Vec3<T>::Zero(), Vec3<T>::Zero()};
    MembraneTriangleEnergy<T>(x.col(a), x.col(b), x.col(c), m.rest_inverse[t], m.rest_area_m2[t], lambda, mu, &f[0],
                              &f[1], &f[2]);
    force->col(a) += f[0];
    force->col(b) += f[1];
    force->col(c) += f[2];
  }
  if (kDouble && ValueOf(m.bending_modulus_N_m) == 0.0) return;
  for (size_t h = 0; h < m.hinge.size(); ++h) {
    const auto& q = m.hinge[h];
    std::array<Vec3<T>, 4> f = {Vec3<T>::Zero(), Vec3<T>::Zero(), Vec3<T>::Zero(), Vec3<T>::Zero()};
    HingeBendingEnergy<T>(x.col(q[0]), x.col(q[1]), x.col(q[2]), x.col(q[3]), m.hinge_rest_angle_rad[h],
                          m.hinge_weight[h], m.bending_modulus_N_m, &f);
    for (int k = 0; k < 4; ++k) force->col(q[k]) += f[k];
  }
}

}  // namespace respira::sim
