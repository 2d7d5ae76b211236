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

// Consistency terms, as standard deviations: joints and shared elements
// (0.1 mm, ten times inside the 1 mm bound), hinge axes (rad).
constexpr double kJointSigma_m = 1e-4;
constexpr double kAxisSigma_rad = 1e-3;
// Priors that remove the gauge freedoms without biasing observed parts:
// soft-graph drift, bone poses relative to the similarity (the layer
// corrections' prior is RegistrationOptions::layer_correction_sigma_m).
constexpr double kSoftPriorSigma_m = 0.1;
constexpr double kPosePriorSigma_rad = 0.2, kPosePriorSigma_m = 0.05;
// Smallest dead zone of the link-length term (links of near-zero rest length).
constexpr double kLinkBand_m = 5e-3;
// Huber loss threshold of the data terms, in units of the residual's sigma.
constexpr double kHuber = 3.0;

// The last step of the stiffness schedule (piecewise.cpp; 0 is the stiffest).
constexpr int kFinalStiffnessStep = 2;
// 1 / sigma of a graph edge's smoothness term (u_i - u_j) at schedule step
// `step` for an edge of rest length edge_length_m.
double GraphEdgeInvSigma(const RegistrationOptions& options, int step, double edge_length_m);

// Bones-only tracking: the graph translations are constants of the frame,
// folded into e.c, so that only the poses are parameters.
PointExpr FoldNodes(PointExpr e, const std::vector<double>& nodes);
// Expression of a joint anchor of body `body` (-1: the world), given in that
// body's frame.
PointExpr AnchorExpr(const sim::Model<double>& model, const ModelExpressions& ex, int body,
                     const Eigen::Vector3d& anchor);
// A body's axis (body frame; the world's for body -1) in the similarity frame.
Eigen::Vector3d AxisSim(const sim::Model<double>& model, const ModelExpressions& ex, int body,
                        const Eigen::Vector3d& axis);

// Expression of a marker (corners' expressions, barycentric, plus its offset).
PointExpr MarkerExpr(const PiecewiseData& d, size_t i);
// Every element's subject position (3 by #elements).
Eigen::Matrix3Xd EvaluateAll(const PiecewiseData& d, const PiecewiseState& s);

struct PiecewiseReport {
  std::string termination_type;  // "converged", "no_convergence", "failure"
  std::string message;
  int iterations = 0;  // outer loops
  int solver_iterations = 0;
  int factorizations = 0;  // FrameSolver: numeric factorisations of the normal equations
};

// Outliers re-flagged from every valid marker against the state s (x: its
// element positions, read for auto placement's normals); returns whether a
// flag changed (registration.h: the threshold).
bool FlagOutliers(const PiecewiseData& d, const Eigen::Matrix3Xd& x,
                  const std::vector<Eigen::Vector3d>& measured, const std::vector<uint8_t>& valid,
                  const RegistrationOptions& options, PiecewiseState* s);

// Runs outer loops from `first_step` of the stiffness schedule (0: stiffest;
// tracking starts at kFinalStiffnessStep, outliers flagged before the first
// solve) for at most max_outer loops.
PiecewiseReport RunPiecewise(PiecewiseData* d, const std::vector<Eigen::Vector3d>& measured,
                             const std::vector<uint8_t>& valid, const RegistrationOptions& options,
                             int first_step, int max_outer, PiecewiseState* s);

}  // namespace respira::registration::internal
