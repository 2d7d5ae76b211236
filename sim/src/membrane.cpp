#include "respira/sim/membrane.h"

#include <map>
#include <string>
#include <utility>

#include "respira/sim/builder.h"

namespace respira::sim {

bool MembraneTriangleRest(const Eigen::Vector3d& X0, const Eigen::Vector3d& X1, const Eigen::Vector3d& X2,
                          Eigen::Matrix2d* rest_inverse, double* area_m2) {
  const Eigen::Vector3d a = X1 - X0, b = X2 - X0;
  const Eigen::Vector3d n = a.cross(b);
  const double twice_area = n.norm();
  // Relative to the edges' scale, so that mm and m meshes are judged alike.
  if (!(twice_area > 1e-12 * (a.squaredNorm() + b.squaredNorm()))) return false;
  const Eigen::Vector3d e1 = a.normalized();
  const Eigen::Vector3d e2 = (n / twice_area).cross(e1);
  Eigen::Matrix2d Dm;
  Dm << a.dot(e1), b.dot(e1), a.dot(e2), b.dot(e2);
  *rest_inverse = Dm.inverse();
  *area_m2 = 0.5 * twice_area;
  return true;
}

Membrane<double> BuildMembrane(const std::string& region_name, const Triangles& F, const Matrix3X<double>& X,
                               const MembraneParameters& p) {
  const std::string where = "region '" + region_name + "': membrane: ";
  if (!(p.youngs_modulus_times_thickness_N_per_m >= 0) || !std::isfinite(p.youngs_modulus_times_thickness_N_per_m))
    throw ModelError(where + "youngs_modulus_times_thickness_N_per_m must be finite and >= 0");
  if (!(p.poisson_ratio > -1.0 && p.poisson_ratio <= 0.5))
    throw ModelError(where + "poisson_ratio must be in (-1, 0.5]");
  if (!(p.bending_modulus_N_m >= 0) || !std::isfinite(p.bending_modulus_N_m))
    throw ModelError(where + "bending_modulus_N_m must be finite and >= 0");
  Membrane<double> m;
  m.youngs_modulus_times_thickness_N_per_m = p.youngs_modulus_times_thickness_N_per_m;
  m.poisson_ratio = p.poisson_ratio;
  m.bending_modulus_N_m = p.bending_modulus_N_m;
  const Eigen::Index nt = F.rows();
  m.rest_inverse.resize(static_cast<size_t>(nt));
  m.rest_area_m2.resize(static_cast<size_t>(nt));
  // Directed edge (a, b) -> (triangle, opposite vertex).
  std::map<std::pair<Index, Index>, std::pair<Eigen::Index, Index>> directed;
  for (Eigen::Index t = 0; t < nt; ++t) {
    if (!MembraneTriangleRest(X.col(F(t, 0)), X.col(F(t, 1)), X.col(F(t, 2)), &m.rest_inverse[t], &m.rest_area_m2[t]))
      throw ModelError(where + "triangle " + std::to_string(t) + " has no area at rest");
    for (int k = 0; k < 3; ++k) {
      const Index a = F(t, k), b = F(t, (k + 1) % 3), c = F(t, (k + 2) % 3);
      if (!directed.emplace(std::make_pair(a, b), std::make_pair(t, c)).second)
        throw ModelError(where + "edge " + std::to_string(a) + "-" + std::to_string(b) +
                         " is used twice in the same direction (non-manifold or inconsistently oriented)");
    }
  }
  // One hinge per interior edge (a, b) with a < b, seen from the triangle
  // that runs a -> b.
  for (const auto& [edge, tri] : directed) {
    const auto [a, b] = edge;
    if (a > b) continue;
    auto other = directed.find({b, a});
    if (other == directed.end()) continue;  // boundary edge: no hinge (free rotation)
    const std::array<Index, 4> q{a, b, tri.second, other->second.second};
    const double rest = HingeAngle<double>(X.col(q[0]), X.col(q[1]), X.col(q[2]), X.col(q[3]));
    const double areas = m.rest_area_m2[tri.first] + m.rest_area_m2[other->second.first];
    m.hinge.push_back(q);
    m.hinge_rest_angle_rad.push_back(rest);
    m.hinge_weight.push_back((X.col(b) - X.col(a)).squaredNorm() / areas);
  }
  return m;
}

}  // namespace respira::sim
