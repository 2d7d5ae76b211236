#pragma once
// Robust point-to-plane ICP (Chen & Medioni 1992) of a source point set to a
// target point set with normals on a k-d tree, assembled from the parts in
// correspondence.h (nearest neighbour, rejection) and
// transform_estimation.h (point-to-plane step). Used for unlabelled markers,
// for the rigid pre-alignment of surfaces and in the rigid-stage benchmark.
//
// Each iteration: transform the source by the current estimate; pair every
// source point with its nearest target point (k-d tree); reject pairs farther
// than max_distance_m (after the first iteration) and pairs whose
// point-to-plane distance exceeds trim_mad times the robust scale
// (MedianAbsolute); take one point-to-plane Gauss-Newton step and compose it.
// Termination criteria (IcpSummary::termination_type):
//   "converged": the step's rotation is below rotation_tolerance_rad and its
//                translation below translation_tolerance_m (and, with scale,
//                |ds| below translation_tolerance_m / extent);
//   "no_convergence": max_iterations reached first;
//   "failure": fewer than 6 pairs survived rejection, or a degenerate step.
#include <Eigen/Core>
#include <string>

#include "respira/registration/correspondence.h"
#include "respira/registration/transform_estimation.h"

namespace respira::registration {

struct IcpOptions {
  bool with_scale = false;
  int max_iterations = 50;
  double rotation_tolerance_rad = 1e-7;
  double translation_tolerance_m = 1e-7;
  double max_distance_m = 0.05;  // pairs farther apart rejected (from the second iteration)
  double trim_mad = 3.0;         // |point-to-plane distance| > trim_mad * MedianAbsolute rejected
  double min_trim_m = 1e-4;      // the trim threshold never goes below this (noise-free data)
};

struct IcpSummary {
  std::string termination_type = "failure";  // "converged", "no_convergence", "failure"
  std::string message;
  int iterations = 0;
  int inliers = 0;
  double rms_m = 0;  // point-to-plane RMS of the inlier pairs at the last iteration
};

// *T: in the initial estimate (source -> target), out the result.
// source: 3 by N; target: the k-d tree of the target points; target_normals:
// 3 by #target unit normals.
IcpSummary AlignPointToPlane(const Eigen::Matrix3Xd& source, const PointIndex& target,
                             const Eigen::Matrix3Xd& target_normals, const IcpOptions& options,
                             Similarity* T);

}  // namespace respira::registration
