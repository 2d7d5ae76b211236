#pragma once
// The weight of an incompressible compartment's contents (issue 12 item 1):
// under gravity g the contents (density rho) carry a hydrostatic pressure
// gradient, p(x) = p0 + rho |g| (g^ . (x - c)), g^ = g / |g|, c the mean of
// the contour's vertices. The constant p0 is the compartment's own pressure
// (the multiplier of its volume constraint, volume.h), so only the gradient
// is a load: on each wall triangle (a, b, c; outward) the contents push with
// p at its centroid over its area, spread equally over its corners:
//   F_a = F_b = F_c = p_f (b - a) x (c - a) / 6.
// Summed over the closed contour, sum p_f A_f n_f = rho g V: the contents'
// weight, carried by the wall (and, through the wall, by the supports). The
// contents add no inertia (their mass is not in the elements'): the term is
// meant for the quasi-static rest shape and slow breathing.
#include "respira/sim/model.h"

namespace respira::sim {

template <typename T>
void AddHydrostaticForces(const Compartment<T>& c, const Vec3<T>& gravity_m_per_s2, const Matrix3X<T>& x,
                          Matrix3X<T>* f) {
  if (!(ValueOf(c.contents_density_kg_per_m3) > 0.0) || c.vertices.empty()) return;
  const T g2 = gravity_m_per_s2.squaredNorm();
  if (!(ValueOf(g2) > 0.0)) return;
  Vec3<T> centre = Vec3<T>::Zero();
  for (Index e : c.vertices) centre += x.col(e);
  centre /= T(static_cast<double>(c.vertices.size()));
  // rho |g| g^ = rho g: the pressure gradient.
  const Vec3<T> gradient = c.contents_density_kg_per_m3 * gravity_m_per_s2;
  for (Eigen::Index t = 0; t < c.triangles.rows(); ++t) {
    const Index a = c.triangles(t, 0), b = c.triangles(t, 1), d = c.triangles(t, 2);
    const Vec3<T> pa = x.col(a), pb = x.col(b), pd = x.col(d);
    const T p = gradient.dot((pa + pb + pd) / T(3) - centre);
    const Vec3<T> F = p * (pb - pa).cross(pd - pa) / T(6);
    f->col(a) += F;
    f->col(b) += F;
    f->col(d) += F;
  }
}

}  // namespace respira::sim
