#pragma once
// Private: the piecewise stage (registration.h, stage 3) as one Ceres
// problem over the rigid poses and the deformation-graph translations of
// point_expr.h, re-linearised in outer loops (surface and, for auto
// placement, marker correspondences re-estimated on the deformed model;
// outliers re-flagged; the graph stiffness relaxed along a schedule).
#include <string>
#include <vector>

#include "point_expr.h"
#include "respira/registration/registration.h"

namespace respira::registration::internal {

// The 3D marker residual above which a marker is an outlier candidate
// (registration.h: outlier_threshold_sigma times the per-axis sigma times
// sqrt(3), the RMS of a 3D distance of pure noise), before the robust scale.
double OutlierDistance(const RegistrationOptions& options);

struct PiecewiseState {
  double ds = 0;                 // scale refinement: the subject scale is similarity.scale * (1 + ds)
  std::vector<double> poses;     // 6 per rigid body: angle-axis (rad), translation (m), about the body centre
  std::vector<double> nodes;     // 3 per graph node (m)
  std::vector<uint8_t> outlier;  // per marker
};

struct PiecewiseData {
  const sim::Model<double>* model = nullptr;
  ModelExpressions ex;
  std::vector<MarkerCorrespondence> markers;   // re-estimated when reestimate_markers
  std::vector<Eigen::Vector3d> marker_offset;  // marker radius along the rest normal (similarity frame)
  bool reestimate_markers = false;
  bool bones_only = false;  // tracking: only the rigid poses are fitted (the graphs held)
  bool fit_scale = true;    // false (tracking): the subject's scale is that of the reference frame
  int marker_region = -1;   // for re-estimation
  struct Surface {
    int target = -1;  // index in problem.surfaces
    int region = -1;
    Eigen::Matrix3Xd points;  // subject frame (aligned), subsampled
  };
  std::vector<Surface> surfaces;
  // Centres of the priors on the poses and graph nodes (empty: zero, the
  // similarity). Tracking centres them on the reference frame's fit, so that
  // a bone whose markers are missing in a frame keeps the subject's pose and
  // the soft-tissue correction its thickness.
  PiecewiseState prior;
  double pose_prior_scale = 1.0;  // multiplies the pose priors' sigmas (piecewise.cpp)
};

// Expression of a marker (corners' expressions, barycentric, plus its offset).
PointExpr MarkerExpr(const PiecewiseData& d, size_t i);
// Every element's subject position (3 by #elements).
Eigen::Matrix3Xd EvaluateAll(const PiecewiseData& d, const PiecewiseState& s);

struct PiecewiseReport {
  std::string termination_type;  // "converged", "no_convergence", "failure"
  std::string message;
  int iterations = 0;  // outer loops
  int solver_iterations = 0;
};

// The last step of the stiffness schedule (piecewise.cpp; 0 is the stiffest).
constexpr int kFinalStiffnessStep = 2;

// Runs outer loops from `first_step` of the stiffness schedule (0: stiffest;
// tracking starts at kFinalStiffnessStep, outliers flagged before the first
// solve) for at most max_outer loops.
PiecewiseReport RunPiecewise(PiecewiseData* d, const std::vector<Eigen::Vector3d>& measured,
                             const std::vector<uint8_t>& valid, const RegistrationOptions& options,
                             int first_step, int max_outer, PiecewiseState* s);

}  // namespace respira::registration::internal
