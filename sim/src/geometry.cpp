#include "respira/sim/geometry.h"

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <limits>
#include <map>
#include <utility>

namespace respira::sim {

void MakeIcosphere(int subdivisions, double radius_m, const Eigen::Vector3d& centre_m,
                   Eigen::MatrixX3d* V, MatrixX3i* F) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      const int id = static_cast<int>(v.size()) - 1;
      mid.emplace(key, id);
      return id;
    };
    std::vector<Eigen::Vector3i> g;
    g.reserve(f.size() * 4);
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]), c = midpoint(tri[2], tri[0]);
      g.push_back({tri[0], a, c});
      g.push_back({tri[1], b, a});
      g.push_back({tri[2], c, b});
      g.push_back({a, b, c});
    }
    f.swap(g);
  }
  V->resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) V->row(i) = (centre_m + radius_m * v[i]).transpose();
  F->resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) F->row(i) = f[i].transpose();
}

int IcosphereSubdivisionsForNodes(int nodes) {
  long n = 12;
  for (int s = 0; s < 10; ++s) {
    if (n == nodes) return s;
    n = 10 * (n - 2) * 4 / 10 + 2;  // 10 * 4^s + 2
  }
  return -1;
}

double MeshVolume(const Eigen::MatrixX3d& V, const MatrixX3i& F) {
  double v = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    v += V.row(F(f, 0)).dot(V.row(F(f, 1)).cross(V.row(F(f, 2))));
  return v / 6.0;
}

double MeshArea(const Eigen::MatrixX3d& V, const MatrixX3i& F) {
  double a = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    a += 0.5 * (V.row(F(f, 1)) - V.row(F(f, 0))).cross(V.row(F(f, 2)) - V.row(F(f, 0))).norm();
  return a;
}

Eigen::VectorXd VertexAreas(const Eigen::MatrixX3d& V, const MatrixX3i& F) {
  Eigen::VectorXd A = Eigen::VectorXd::Zero(V.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const double a =
        0.5 * (V.row(F(f, 1)) - V.row(F(f, 0))).cross(V.row(F(f, 2)) - V.row(F(f, 0))).norm();
    for (int k = 0; k < 3; ++k) A(F(f, k)) += a / 3.0;
  }
  return A;
}

Eigen::VectorXd ShortestIncidentEdge(const Eigen::MatrixX3d& V, const MatrixX3i& F) {
  Eigen::VectorXd e = Eigen::VectorXd::Constant(V.rows(), std::numeric_limits<double>::infinity());
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      const double len = (V.row(a) - V.row(b)).norm();
      e(a) = std::min(e(a), len);
      e(b) = std::min(e(b), len);
    }
  return e;
}

SurfaceTopology AnalyzeSurface(const MatrixX3i& F, int /*num_vertices*/) {
  SurfaceTopology t;
  // Directed edge counts: an oriented closed manifold uses each undirected
  // edge exactly once in each direction.
  std::map<std::pair<int, int>, std::pair<int, int>> edges;  // (min,max) -> (forward, backward)
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (F(f, 0) == F(f, 1) || F(f, 1) == F(f, 2) || F(f, 2) == F(f, 0)) ++t.degenerate_triangles;
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      auto& c = edges[std::minmax(a, b)];
      (a < b ? c.first : c.second) += 1;
    }
  }
  t.oriented = true;
  for (const auto& [key, c] : edges) {
    const int uses = c.first + c.second;
    if (uses == 1) ++t.boundary_edges;
    if (uses > 2) ++t.non_manifold_edges;
    if (c.first > 1 || c.second > 1) t.oriented = false;
  }
  t.edge_manifold = t.non_manifold_edges == 0;
  t.closed = t.boundary_edges == 0 && t.edge_manifold;
  return t;
}

void RigidAlignmentError(const Eigen::MatrixX3d& P, const Eigen::MatrixX3d& Q, double* rms_m,
                         double* max_m) {
  const Eigen::RowVector3d cp = P.colwise().mean(), cq = Q.colwise().mean();
  const Eigen::MatrixX3d A = P.rowwise() - cp, B = Q.rowwise() - cq;
  const Eigen::Matrix3d H = A.transpose() * B;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();  // B ~ R A
  const Eigen::MatrixX3d E = (A * R.transpose()) - B;
  const Eigen::VectorXd d = E.rowwise().norm();
  *rms_m = std::sqrt(d.squaredNorm() / std::max<Eigen::Index>(1, d.size()));
  *max_m = d.size() ? d.maxCoeff() : 0.0;
}

}  // namespace respira::sim
