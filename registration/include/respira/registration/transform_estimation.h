#pragma once
// Transform estimation, one of the swappable parts of the registration
// (STYLE.md item 20): pure functions of paired points. Correspondence
// estimation and rejection are in correspondence.h.
//
// Shapes: src, dst: 3 by N (metres), column i of src paired with column i of
// dst; weights: N non-negative (empty: all 1).
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace respira::registration {

// x' = scale * R * x + t.
struct Similarity {
  double scale = 1.0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  Eigen::Vector3d Apply(const Eigen::Vector3d& x) const { return scale * (R * x) + t; }
  Eigen::Matrix4d ToMatrix() const;
  Similarity Compose(const Similarity& inner) const;  // this o inner
};

// Weighted least squares similarity (with_scale) or rigid transform
// minimising sum w_i |dst_i - (s R src_i + t)|^2: Umeyama (1991), IEEE PAMI
// 13(4) 376-380, with the weighted centroids and the sign correction that
// keeps det R = +1. Needs >= 3 non-collinear weighted points; otherwise
// returns the identity and *ok = false.
Similarity EstimateSimilarityUmeyama(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst,
                                     const Eigen::VectorXd& weights, bool with_scale, bool* ok = nullptr);

// One Gauss-Newton step of point-to-plane alignment (Chen & Medioni 1992;
// the linearisation of Low 2004): minimises
//   sum w_i ( n_i . ((1 + ds) src_i + omega x src_i + t - dst_i) )^2
// over omega (rotation vector, rad), t (m) and, with_scale, ds, the points
// taken relative to the weighted centroid of src for conditioning. Returns
// the increment as a Similarity (R = exp(omega), the rotation made exact)
// to compose on the left of the current estimate. normals: 3 by N, unit, at dst.
Similarity PointToPlaneStep(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst,
                            const Eigen::Matrix3Xd& normals, const Eigen::VectorXd& weights, bool with_scale,
                            bool* ok = nullptr);

// Rotation angle (rad) of R and translation of a rigid difference, for
// convergence tests and error reports.
double RotationAngle(const Eigen::Matrix3d& R);

}  // namespace respira::registration
