#include "respira/phantoms/biceps_shapes.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Geometry>

namespace respira::phantoms {

void MakeSpindle(const Eigen::Vector3d& proximal_m, const Eigen::Vector3d& distal_m, double end_radius_m,
                 double belly_radius_m, int n_rings, int n_around, Eigen::MatrixX3d* V, MatrixX3i* F,
                 std::vector<int>* proximal_cap, std::vector<int>* distal_cap) {
  if (n_rings < 3) throw std::invalid_argument("MakeSpindle: n_rings must be >= 3, got " + std::to_string(n_rings));
  if (n_around < 3)
    throw std::invalid_argument("MakeSpindle: n_around must be >= 3, got " + std::to_string(n_around));
  if (!proximal_m.allFinite() || !distal_m.allFinite() || !((distal_m - proximal_m).norm() > 0))
    throw std::invalid_argument("MakeSpindle: the end points must be finite and distinct");
  if (!(end_radius_m > 0) || !(belly_radius_m >= end_radius_m) || !std::isfinite(belly_radius_m))
    throw std::invalid_argument("MakeSpindle: need 0 < end_radius_m <= belly_radius_m (finite)");
  const Eigen::Vector3d t = (distal_m - proximal_m).normalized();
  const Eigen::Vector3d ref = std::abs(t.x()) > std::cos(25.0 * M_PI / 180.0) ? Eigen::Vector3d::UnitY()
                                                                              : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d e1 = (ref - ref.dot(t) * t).normalized();
  const Eigen::Vector3d e2 = t.cross(e1);
  const int nr = n_rings, na = n_around;
  V->resize(nr * na + 2, 3);
  for (int k = 0; k < nr; ++k) {
    const double s = static_cast<double>(k) / (nr - 1);
    const double r = end_radius_m + (belly_radius_m - end_radius_m) * std::sin(M_PI * s);
    const Eigen::Vector3d c = proximal_m + s * (distal_m - proximal_m);
    for (int j = 0; j < na; ++j) {
      const double phi = 2.0 * M_PI * j / na;
      V->row(k * na + j) = (c + r * (std::cos(phi) * e1 + std::sin(phi) * e2)).transpose();
    }
  }
  const int cp = nr * na, cd = nr * na + 1;
  V->row(cp) = proximal_m.transpose();
  V->row(cd) = distal_m.transpose();
  // (e1, e2, t) is right-handed. Side quad a = (k,j), b = (k+1,j),
  // c = (k+1,j+1), d = (k,j+1): (c - a) x (b - a) ~ e_phi x t = the outward
  // radial direction, so (a, c, b) and (a, d, c) face outward.
  F->resize(2 * na * (nr - 1) + 2 * na, 3);
  int f = 0;
  for (int k = 0; k + 1 < nr; ++k)
    for (int j = 0; j < na; ++j) {
      const int a = k * na + j, b = (k + 1) * na + j, c = (k + 1) * na + (j + 1) % na, d = k * na + (j + 1) % na;
      F->row(f++) << a, c, b;
      F->row(f++) << a, d, c;
    }
  for (int j = 0; j < na; ++j) {
    F->row(f++) << cp, (j + 1) % na, j;                                     // seen from -t
    F->row(f++) << cd, (nr - 1) * na + j, (nr - 1) * na + (j + 1) % na;     // seen from +t
  }
  if (proximal_cap) {
    proximal_cap->clear();
    for (int j = 0; j < na; ++j) proximal_cap->push_back(j);
    proximal_cap->push_back(cp);
  }
  if (distal_cap) {
    distal_cap->clear();
    for (int j = 0; j < na; ++j) distal_cap->push_back((nr - 1) * na + j);
    distal_cap->push_back(cd);
  }
}

void AppendMesh(const Eigen::MatrixX3d& V2, const MatrixX3i& F2, Eigen::MatrixX3d* V, MatrixX3i* F) {
  const Eigen::Index nv = V->rows(), nf = F->rows();
  V->conservativeResize(nv + V2.rows(), 3);
  V->bottomRows(V2.rows()) = V2;
  F->conservativeResize(nf + F2.rows(), 3);
  F->bottomRows(F2.rows()) = F2.array() + static_cast<int>(nv);
}

}  // namespace respira::phantoms
