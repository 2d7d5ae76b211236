#include "respira/sim/muscle.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>

namespace respira::sim {

namespace {

// Global element index -> position in `elements` (or -1), sized to X.
std::vector<int> LocalIndex(const Matrix3X<double>& X, const std::vector<Index>& elements, const char* what) {
  std::vector<int> local(static_cast<size_t>(X.cols()), -1);
  for (size_t l = 0; l < elements.size(); ++l) {
    const Index e = elements[l];
    if (e < 0 || e >= X.cols())
      throw std::invalid_argument(std::string(what) + ": element " + std::to_string(e) +
                                  " is out of range (positions have " + std::to_string(X.cols()) +
                                  " columns)");
    local[e] = static_cast<int>(l);
  }
  return local;
}

void CheckTriangles(const Matrix3X<double>& X, const Triangles& F, const char* what) {
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) < 0 || F(f, k) >= X.cols())
        throw std::invalid_argument(std::string(what) + ": triangle " + std::to_string(f) +
                                    " refers to element " + std::to_string(F(f, k)) + ", out of range");
}

ContractionFibres MakeFibres(const Matrix3X<double>& X, std::vector<std::pair<Index, Index>> segments,
                             double max_contraction) {
  ContractionFibres out;
  out.max_contraction = max_contraction;
  out.segments = std::move(segments);
  for (const auto& [i, j] : out.segments) {
    const double L0 = (X.col(i) - X.col(j)).norm();
    out.rest_length_m.push_back(L0);
    out.contracted_length_m.push_back((1.0 - max_contraction) * L0);
  }
  return out;
}

void CheckOptions(const FibreOptions& o, const char* what) {
  if (!(o.min_abs_cos >= 0.0 && o.min_abs_cos <= 1.0))
    throw std::invalid_argument(std::string(what) + ": min_abs_cos must be in [0, 1]");
  if (!(o.max_contraction >= 0.0 && o.max_contraction < 1.0))
    throw std::invalid_argument(std::string(what) + ": max_contraction must be in [0, 1)");
}

}  // namespace

// ---------------------------------------------------------------- fibres

std::vector<std::pair<Index, Index>> UniqueEdges(const Triangles& F) {
  std::vector<std::pair<Index, Index>> edges;
  edges.reserve(static_cast<size_t>(3 * F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Index a = F(f, k), b = F(f, (k + 1) % 3);
      if (a != b) edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

ContractionFibres FibresFromDirectionField(const Matrix3X<double>& X, const std::vector<Index>& elements,
                                           const Triangles& F, const Matrix3X<double>& direction,
                                           const FibreOptions& options) {
  const char* what = "FibresFromDirectionField";
  CheckOptions(options, what);
  if (direction.cols() != static_cast<Eigen::Index>(elements.size()))
    throw std::invalid_argument(std::string(what) + ": direction has " + std::to_string(direction.cols()) +
                                " columns, the region " + std::to_string(elements.size()) + " nodes");
  if (!direction.allFinite()) throw std::invalid_argument(std::string(what) + ": non-finite direction");
  CheckTriangles(X, F, what);
  const std::vector<int> local = LocalIndex(X, elements, what);
  std::vector<std::pair<Index, Index>> kept;
  for (const auto& [i, j] : UniqueEdges(F)) {
    if (local[i] < 0 || local[j] < 0)
      throw std::invalid_argument(std::string(what) + ": triangle corner " +
                                  std::to_string(local[i] < 0 ? i : j) + " is not a region element");
    const Eigen::Vector3d di = direction.col(local[i]), dj = direction.col(local[j]);
    const double ni = di.norm(), nj = dj.norm();
    Eigen::Vector3d u = Eigen::Vector3d::Zero();
    if (ni > 0) u += di / ni;
    if (nj > 0) u += (u.dot(dj) < 0 ? -1.0 : 1.0) * dj / nj;  // axial: align the signs
    const double nu = u.norm();
    if (!(nu > 0)) continue;
    const Eigen::Vector3d e = X.col(j) - X.col(i);
    const double ne = e.norm();
    if (!(ne > 0)) continue;
    if (std::abs(e.dot(u)) >= options.min_abs_cos * ne * nu) kept.emplace_back(i, j);
  }
  return MakeFibres(X, std::move(kept), options.max_contraction);
}

ContractionFibres FibresFromDirection(const Matrix3X<double>& X, const Triangles& F,
                                      const Eigen::Vector3d& direction, const FibreOptions& options) {
  const char* what = "FibresFromDirection";
  CheckOptions(options, what);
  const double nd = direction.norm();
  if (!(nd > 0) || !direction.allFinite())
    throw std::invalid_argument(std::string(what) + ": the direction must be finite and non-zero");
  CheckTriangles(X, F, what);
  const Eigen::Vector3d u = direction / nd;
  std::vector<std::pair<Index, Index>> kept;
  for (const auto& [i, j] : UniqueEdges(F)) {
    const Eigen::Vector3d e = X.col(j) - X.col(i);
    const double ne = e.norm();
    if (ne > 0 && std::abs(e.dot(u)) >= options.min_abs_cos * ne) kept.emplace_back(i, j);
  }
  return MakeFibres(X, std::move(kept), options.max_contraction);
}

Matrix3X<double> RimDirectionField(const Matrix3X<double>& X, const std::vector<Index>& elements,
                                   const Triangles& F, const std::vector<Index>& rim_a,
                                   const std::vector<Index>& rim_b) {
  const char* what = "RimDirectionField";
  CheckTriangles(X, F, what);
  const std::vector<int> local = LocalIndex(X, elements, what);
  for (const auto* rim : {&rim_a, &rim_b}) {
    const char* name = rim == &rim_a ? "rim A" : "rim B";
    if (rim->empty()) throw std::invalid_argument(std::string(what) + ": " + name + " is empty");
    for (Index e : *rim)
      if (e < 0 || e >= X.cols() || local[e] < 0)
        throw std::invalid_argument(std::string(what) + ": " + name + " element " + std::to_string(e) +
                                    " is not a region element");
  }
  // Vertex normals: sum of the incident faces' area vectors (2x area, which
  // does not matter: only the direction is used).
  Matrix3X<double> normal = Matrix3X<double>::Zero(3, static_cast<Eigen::Index>(elements.size()));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Index a = F(f, 0), b = F(f, 1), c = F(f, 2);
    if (local[a] < 0 || local[b] < 0 || local[c] < 0)
      throw std::invalid_argument(std::string(what) + ": triangle " + std::to_string(f) +
                                  " has a corner that is not a region element");
    const Eigen::Vector3d n = (X.col(b) - X.col(a)).cross(X.col(c) - X.col(a));
    normal.col(local[a]) += n;
    normal.col(local[b]) += n;
    normal.col(local[c]) += n;
  }
  auto nearest = [&](const Eigen::Vector3d& p, const std::vector<Index>& rim) {
    Index best = rim[0];
    double best_d2 = std::numeric_limits<double>::infinity();
    for (Index e : rim) {
      const double d2 = (X.col(e) - p).squaredNorm();
      if (d2 < best_d2 || (d2 == best_d2 && e < best)) {
        best_d2 = d2;
        best = e;
      }
    }
    return best;
  };
  Matrix3X<double> dir = Matrix3X<double>::Zero(3, static_cast<Eigen::Index>(elements.size()));
  for (size_t l = 0; l < elements.size(); ++l) {
    const Eigen::Vector3d p = X.col(elements[l]);
    const Eigen::Vector3d w = X.col(nearest(p, rim_b)) - X.col(nearest(p, rim_a));
    const double nw = w.norm();
    if (!(nw > 0)) continue;
    Eigen::Vector3d t = w;
    const double nn = normal.col(l).norm();
    if (nn > 0) {
      const Eigen::Vector3d n = normal.col(l) / nn;
      t -= w.dot(n) * n;
    }
    const double nt = t.norm();
    if (nt >= 0.1 * nw) dir.col(l) = t / nt;
  }
  return dir;
}

ContractionFibres FibresFromRims(const Matrix3X<double>& X, const std::vector<Index>& elements,
                                 const Triangles& F, const std::vector<Index>& rim_a,
                                 const std::vector<Index>& rim_b, const FibreOptions& options) {
  return FibresFromDirectionField(X, elements, F, RimDirectionField(X, elements, F, rim_a, rim_b), options);
}

// ---------------------------------------------------------------- measurements

Eigen::Vector3d FibreAxis(const Matrix3X<double>& x, const ContractionFibres& fibres) {
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (const auto& [i, j] : fibres.segments) {
    const Eigen::Vector3d d = x.col(i) - x.col(j);
    const double L = d.norm();
    if (L > 0) S += d * d.transpose() / L;
  }
  if (fibres.segments.empty() || !(S.norm() > 0)) return Eigen::Vector3d::Zero();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(S);
  Eigen::Vector3d a = eig.eigenvectors().col(2);  // eigenvalues ascending
  Eigen::Index k;
  a.cwiseAbs().maxCoeff(&k);
  if (a(k) < 0) a = -a;
  return a;
}

}  // namespace respira::sim
