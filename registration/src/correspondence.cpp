// k-d tree (nanoflann), normal estimation and rejection (correspondence.h).
#include "respira/registration/correspondence.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>

namespace respira::registration {

namespace {
// nanoflann's dataset adaptor over the columns of a 3 by N matrix.
struct Cloud {
  Eigen::Matrix3Xd P;
  size_t kdtree_get_point_count() const { return static_cast<size_t>(P.cols()); }
  double kdtree_get_pt(size_t i, size_t d) const {
    return P(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(i));
  }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 3, int>;
}  // namespace

struct PointIndex::Impl {
  Cloud cloud;
  std::unique_ptr<Tree> tree;
};

PointIndex::PointIndex(Eigen::Matrix3Xd points) : impl_(std::make_unique<Impl>()) {
  impl_->cloud.P = std::move(points);
  impl_->tree = std::make_unique<Tree>(3, impl_->cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  impl_->tree->buildIndex();
}

PointIndex::~PointIndex() = default;

const Eigen::Matrix3Xd& PointIndex::points() const { return impl_->cloud.P; }

int PointIndex::Nearest(const Eigen::Vector3d& q, double* distance2_m2) const {
  int idx = -1;
  double d2 = std::numeric_limits<double>::infinity();
  if (impl_->cloud.P.cols() > 0) impl_->tree->knnSearch(q.data(), 1, &idx, &d2);
  if (distance2_m2) *distance2_m2 = d2;
  return idx;
}

void PointIndex::Knn(const Eigen::Vector3d& q, int k, std::vector<int>* indices,
                     std::vector<double>* distance2_m2) const {
  k = std::max(0, std::min<int>(k, static_cast<int>(impl_->cloud.P.cols())));
  indices->assign(k, -1);
  distance2_m2->assign(k, 0.0);
  if (k == 0) return;
  const size_t n =
      impl_->tree->knnSearch(q.data(), static_cast<size_t>(k), indices->data(), distance2_m2->data());
  indices->resize(n);
  distance2_m2->resize(n);
}

Eigen::Matrix3Xd EstimateNormals(const PointIndex& index, int k, const Eigen::Vector3d& centre) {
  const Eigen::Matrix3Xd& P = index.points();
  Eigen::Matrix3Xd N(3, P.cols());
  std::vector<int> nb;
  std::vector<double> d2;
  for (Eigen::Index i = 0; i < P.cols(); ++i) {
    index.Knn(P.col(i), k, &nb, &d2);
    Eigen::Vector3d mu = Eigen::Vector3d::Zero();
    for (int j : nb) mu += P.col(j);
    mu /= std::max<size_t>(1, nb.size());
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (int j : nb) C += (P.col(j) - mu) * (P.col(j) - mu).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    Eigen::Vector3d n = es.eigenvectors().col(0);
    if (n.dot(P.col(i) - centre) < 0) n = -n;
    N.col(i) = n;
  }
  return N;
}

double MedianAbsolute(const std::vector<double>& d) {
  std::vector<double> a;
  a.reserve(d.size());
  for (double v : d)
    if (std::isfinite(v)) a.push_back(std::abs(v));
  if (a.empty()) return 0.0;
  const size_t m = a.size() / 2;
  std::nth_element(a.begin(), a.begin() + m, a.end());
  return 1.4826 * a[m];
}

std::vector<uint8_t> RejectAbove(const std::vector<double>& d, double threshold) {
  std::vector<uint8_t> keep(d.size());
  for (size_t i = 0; i < d.size(); ++i) keep[i] = std::isfinite(d[i]) && d[i] <= threshold;
  return keep;
}

}  // namespace respira::registration
