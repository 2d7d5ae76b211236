// Umeyama's closed form and the point-to-plane step (transform_estimation.h).
#include "respira/registration/transform_estimation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace respira::registration {

Eigen::Matrix4d Similarity::ToMatrix() const {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() = scale * R;
  M.topRightCorner<3, 1>() = t;
  return M;
}

Similarity Similarity::Compose(const Similarity& inner) const {
  Similarity s;
  s.scale = scale * inner.scale;
  s.R = R * inner.R;
  s.t = scale * (R * inner.t) + t;
  return s;
}

namespace {
Eigen::VectorXd WeightsOrOnes(const Eigen::VectorXd& w, Eigen::Index n) {
  return w.size() == n ? w : Eigen::VectorXd::Ones(n);
}
}  // namespace

Similarity EstimateSimilarityUmeyama(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst,
                                     const Eigen::VectorXd& weights, bool with_scale, bool* ok) {
  if (ok) *ok = false;
  Similarity out;
  const Eigen::Index n = src.cols();
  if (n < 3 || dst.cols() != n) return out;
  const Eigen::VectorXd w = WeightsOrOnes(weights, n);
  const double W = w.sum();
  if (!(W > 0)) return out;
  const Eigen::Vector3d mu_s = src * w / W, mu_d = dst * w / W;
  const Eigen::Matrix3Xd S = src.colwise() - mu_s, D = dst.colwise() - mu_d;
  const Eigen::Matrix3d Sigma = D * w.asDiagonal() * S.transpose() / W;
  const double var_s = (S.array().square().rowwise() * w.transpose().array()).sum() / W;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(Sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  // Collinear (or coincident) points leave a rotation about their line free.
  if (!(var_s > 0) || sv(1) <= 1e-12 * sv(0)) return out;
  Eigen::Matrix3d Sg = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) Sg(2, 2) = -1;
  out.R = svd.matrixU() * Sg * svd.matrixV().transpose();
  out.scale = with_scale ? (sv.asDiagonal() * Sg).trace() / var_s : 1.0;
  out.t = mu_d - out.scale * out.R * mu_s;
  if (ok) *ok = true;
  return out;
}

Similarity PointToPlaneStep(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst,
                            const Eigen::Matrix3Xd& normals, const Eigen::VectorXd& weights, bool with_scale,
                            bool* ok) {
  if (ok) *ok = false;
  Similarity out;
  const Eigen::Index n = src.cols();
  if (n < 6 || dst.cols() != n || normals.cols() != n) return out;
  const Eigen::VectorXd w = WeightsOrOnes(weights, n);
  const double W = w.sum();
  if (!(W > 0)) return out;
  const Eigen::Vector3d c = src * w / W;
  const int dim = with_scale ? 7 : 6;
  Eigen::Matrix<double, 7, 7> A = Eigen::Matrix<double, 7, 7>::Zero();
  Eigen::Matrix<double, 7, 1> b = Eigen::Matrix<double, 7, 1>::Zero();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(w(i) > 0)) continue;
    const Eigen::Vector3d p = src.col(i) - c, q = dst.col(i) - c, nn = normals.col(i);
    Eigen::Matrix<double, 7, 1> J;
    J.head<3>() = p.cross(nn);  // d/d omega of n . (omega x p)
    J.segment<3>(3) = nn;
    J(6) = nn.dot(p);
    const double r = nn.dot(p - q);
    A.noalias() += w(i) * J * J.transpose();
    b.noalias() -= w(i) * r * J;
  }
  Eigen::VectorXd x;
  if (with_scale) {
    x = A.ldlt().solve(b);
  } else {
    x = A.topLeftCorner<6, 6>().ldlt().solve(b.head<6>());
  }
  if (!x.allFinite() || x.size() != dim) return out;
  const Eigen::Vector3d omega = x.head<3>();
  const double angle = omega.norm();
  out.R =
      angle > 0 ? Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
  out.scale = with_scale ? 1.0 + x(6) : 1.0;
  // About the centroid: x' = s R (x - c) + c + t.
  out.t = c + x.segment<3>(3) - out.scale * out.R * c;
  if (ok) *ok = true;
  return out;
}

double RotationAngle(const Eigen::Matrix3d& R) {
  const double c = std::clamp(0.5 * (R.trace() - 1.0), -1.0, 1.0);
  return std::acos(c);
}

}  // namespace respira::registration
