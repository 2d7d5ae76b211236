#pragma once
// Enclosed volume of a closed triangulated surface and its gradient: the
// kernels of the incompressibility constraint (section 2.4 of the paper).
//
//   V = 1/6 sum_f x_a . (x_b x x_c)               (divergence theorem; faces
//                                                  counter-clockwise from outside)
//   grad_a V = 1/6 sum_{f containing a} x_b x x_c  (b, c the next corners of f)
//
// Projection along the mass-weighted gradient, x_i(l) = x_i + l d_i with
// d_i = grad_i V / m_i, makes V(l) a cubic in l; VolumeCubic gives its
// coefficients so that the constraint V(l) = V_target is solved exactly.
#include <array>

#include "respira/sim/types.h"

namespace respira::sim {

// Signed volume (m^3) of the closed surface (X: 3 by #elements, F: #F by 3).
template <typename T>
T SurfaceVolume(const Matrix3X<T>& X, const Triangles& F) {
  T v = T(0);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    v += X.col(F(f, 0)).dot(X.col(F(f, 1)).cross(X.col(F(f, 2))));
  return v / T(6);
}

// Contribution of one face to grad V at its three corners (each 1/6 b x c).
template <typename T>
void FaceVolumeGradient(const Vec3<T>& a, const Vec3<T>& b, const Vec3<T>& c,
                        Vec3<T>* ga, Vec3<T>* gb, Vec3<T>* gc) {
  const T s = T(1) / T(6);
  *ga = s * b.cross(c);
  *gb = s * c.cross(a);
  *gc = s * a.cross(b);
}

// Coefficients {c0, c1, c2, c3} of 6 V(l) restricted to one face, for corner
// positions a, b, c moving along da, db, dc: a(l) = a + l da, ...
template <typename T>
std::array<T, 4> FaceVolumeCubic(const Vec3<T>& a, const Vec3<T>& b, const Vec3<T>& c,
                                 const Vec3<T>& da, const Vec3<T>& db, const Vec3<T>& dc) {
  const Vec3<T> bc = b.cross(c), dbdc = db.cross(dc);
  const Vec3<T> dbc = db.cross(c), bdc = b.cross(dc);
  return {a.dot(bc), da.dot(bc) + a.dot(dbc + bdc), a.dot(dbdc) + da.dot(dbc + bdc),
          da.dot(dbdc)};
}

// The real root of c3 l^3 + c2 l^2 + c1 l + c0 = 0 of smallest magnitude
// (double: the caller polishes it in T by one Newton step, which also gives
// exact derivatives by the implicit function theorem). Returns false when
// there is no real root.
bool SmallestRealCubicRoot(double c0, double c1, double c2, double c3, double* root);

}  // namespace respira::sim
