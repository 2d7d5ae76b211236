// Robust point-to-plane ICP (icp.h).
#include "respira/registration/icp.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace respira::registration {

IcpSummary AlignPointToPlane(const Eigen::Matrix3Xd& source, const PointIndex& target,
                             const Eigen::Matrix3Xd& target_normals, const IcpOptions& options,
                             Similarity* T) {
  IcpSummary s;
  const Eigen::Index n = source.cols();
  if (n < 6 || target.points().cols() < 6) {
    s.message = "too few points (need 6)";
    return s;
  }
  const double extent = (source.rowwise().maxCoeff() - source.rowwise().minCoeff()).norm();
  std::vector<int> idx(n);
  std::vector<double> dist(n), plane(n);
  Eigen::Matrix3Xd src(3, n), dst(3, n), nrm(3, n);
  Eigen::VectorXd w(n);
  for (int it = 1; it <= options.max_iterations; ++it) {
    s.iterations = it;
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector3d p = T->Apply(source.col(i));
      double d2;
      idx[i] = target.Nearest(p, &d2);
      dist[i] = std::sqrt(d2);
      plane[i] = target_normals.col(idx[i]).dot(p - target.points().col(idx[i]));
      src.col(i) = p;
      dst.col(i) = target.points().col(idx[i]);
      nrm.col(i) = target_normals.col(idx[i]);
    }
    const double trim = std::max(options.min_trim_m, options.trim_mad * MedianAbsolute(plane));
    double sum2 = 0;
    int kept = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const bool ok = std::abs(plane[i]) <= trim && (it == 1 || dist[i] <= options.max_distance_m);
      w(i) = ok ? 1.0 : 0.0;
      if (ok) {
        ++kept;
        sum2 += plane[i] * plane[i];
      }
    }
    s.inliers = kept;
    s.rms_m = kept ? std::sqrt(sum2 / kept) : 0.0;
    if (kept < 6) {
      s.termination_type = "failure";
      s.message = "fewer than 6 pairs left after rejection";
      return s;
    }
    bool ok = false;
    const Similarity step = PointToPlaneStep(src, dst, nrm, w, options.with_scale, &ok);
    if (!ok) {
      s.termination_type = "failure";
      s.message = "degenerate point-to-plane system";
      return s;
    }
    *T = step.Compose(*T);
    const double dt =
        (step.t + (step.scale * step.R - Eigen::Matrix3d::Identity()) * (src * w / w.sum())).norm();
    if (RotationAngle(step.R) < options.rotation_tolerance_rad && dt < options.translation_tolerance_m &&
        std::abs(step.scale - 1.0) * extent < options.translation_tolerance_m) {
      s.termination_type = "converged";
      return s;
    }
  }
  s.termination_type = "no_convergence";
  s.message = "max_iterations reached";
  return s;
}

}  // namespace respira::registration
