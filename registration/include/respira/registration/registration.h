#pragma once
// Registration of the generic trunk (a sim::Model at rest) to a subject's
// skin markers and (partial) surfaces such as the MRI diaphragm dome, region
// by region (issue 9, section 3). The source paper could not compare its trunk
// with real subjects for want of this step.
//
//   RegistrationProblem problem;
//   problem.model = &scene.model;             // generic trunk, x = rest positions
//   problem.markers = placement;              // labelled correspondences (register-cli reads the map)
//   problem.reference = frame;                // measured marker positions, metres
//   problem.surfaces.push_back(dome);         // optional, matched point to surface
//   RegistrationOptions options;              // marker_sigma_m = 1e-3, ...
//   RegistrationResult result;
//   RegistrationSummary summary = Register(problem, options, &result);
//   std::cout << summary.BriefReport() << "\n";
//   if (!summary.IsSolutionUsable()) ...      // never a silent "converged"
//
// Stages (each reports its own residuals in a StageReport):
//  1. "similarity": scale s, rotation R, translation t (generic -> subject).
//     Labelled markers: Umeyama's closed form (Umeyama 1991, "Least-squares
//     estimation of transformation parameters between two point patterns")
//     inside a trimmed loop (residuals above outlier_threshold_sigma * sigma
//     (3D) rejected, re-estimated, until the inlier set repeats). Unlabelled
//     points (auto placement): the identity and the centroids + principal
//     axes with those of the four right-handed axis flips within 60 degrees
//     of the identity (the trunk is nearly symmetric front to back, so the
//     subject's axes must roughly be the model's), each refined by robust
//     point-to-plane ICP with scale on a k-d tree of the skin; the most
//     inliers, then the lowest RMS, win. Markers are then matched to the
//     closest point of the (deformed) skin in every outer loop. A scale outside [min_scale, max_scale] is
//     refused (termination "failure") with a message suggesting a unit mismatch.
//  2. "surface_alignment": each surface target with align_rigidly_first is
//     aligned rigidly (robust point-to-plane ICP) to the model after stage 1.
//  3. "piecewise": every rigid region its own rigid transform (bones stay
//     rigid by construction), the elastic and muscular regions one smooth
//     deformation (an embedded deformation graph of translations, nodes every
//     graph_spacing_m, Sumner et al. 2007 weights, so shared elements stay
//     shared), and each layer (skin, lungs) its binding to the regions it
//     follows (so skin markers see the ribs under them) plus its own
//     correction graph (soft-tissue thickness, held to zero with
//     layer_correction_sigma_m); a refinement of the similarity's scale, since
//     bones cannot absorb a scale error. Solved together by Ceres (sparse
//     normal Cholesky) with a Huber loss on the data: markers (sigma
//     marker_sigma_m), surface points point-to-plane at their closest point
//     on the deformed region (surface_sigma_m, sim::SurfaceSearch), joints
//     (anchors and hinge axes, 0.1 mm), rigid elements shared with soft
//     regions, elastic links (a dead zone of link_stretch_max of the scaled
//     rest length, at least 5 mm). Outer loops re-estimate the surface
//     correspondences, re-flag the outliers and relax the graphs' stiffness
//     (x100, x10, x1 of smoothness_weight).
// Termination: a stage that hit its iteration limit -> "no_convergence"; an
// inlier marker RMS (3D distance) above poor_fit_sigma * sigma, or a broken
// consistency bound -> "poor_fit"; bad input or a refused scale -> "failure".
// Outliers are listed in RegistrationResult::marker_outlier and not counted.
//
// Units: metres throughout. Frames: the subject's (marker) frame for every
// result; surfaces are given in their own frame (surface_alignment maps it to
// the model/subject frame).
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "respira/sim/geometry.h"
#include "respira/sim/model.h"
#include "respira/sim/types.h"

namespace respira::registration {

// A measured point tied to a place on a region's surface (from the placement
// map, or estimated for auto placement).
struct MarkerCorrespondence {
  std::string label;
  int region = -1;                       // index in model.regions
  std::array<sim::Index, 3> corners{};   // global element indices of a triangle of that region
  Eigen::Vector3d barycentric{1, 0, 0};  // model point = sum w_i x[corners_i] (a vertex: {v,v,v},{1,0,0})
};

// One frame of measured markers, metres, subject frame.
struct MarkerFrame {
  std::vector<Eigen::Vector3d> measured_m;  // one per correspondence, same order
  std::vector<uint8_t> valid;               // 0: missing sample (NaN/masked); empty: all valid
};

// A measured (possibly partial) surface matched point-to-surface.
struct SurfaceTarget {
  std::string name;    // e.g. the file name (used in reports)
  int region = -1;     // model region it belongs to (e.g. diaphragm, skin)
  Eigen::MatrixX3d V;  // #V by 3, metres, in the surface's own frame
  sim::MatrixX3i F;    // #F by 3; may be empty for a point cloud (points matched to the model surface)
  bool align_rigidly_first = true;  // MRI and mocap frames differ: rigid pre-alignment to the marker fit
};

struct RegistrationProblem {
  const sim::Model<double>* model = nullptr;         // the generic model at rest (x = rest positions)
  std::vector<MarkerCorrespondence> markers;         // labelled; empty with auto placement
  MarkerFrame reference;                             // the reference frame's measurements
  std::vector<Eigen::Vector3d> unlabelled_points_m;  // auto placement: skin points without labels
  int unlabelled_region = -1;                        // region they lie on; -1: the region named "skin"
  std::vector<SurfaceTarget> surfaces;
};

struct RegistrationOptions {
  // ---- data
  double marker_sigma_m = 1e-3;   // per-axis marker noise (standard deviation)
  double surface_sigma_m = 1e-3;  // per-point noise of surface targets
  double marker_radius_m = 0.0;   // markers sit this far off the skin along its outward normal
  // ---- stages
  bool fit_similarity = true;               // false: the model is already in the subject frame (scale 1)
  bool piecewise = true;                    // false: stop after the similarity (and surface alignment)
  double min_scale = 0.5, max_scale = 2.0;  // outside: refused (unit mismatch)
  // ---- robust similarity / ICP. Termination of each loop: the inlier set
  // repeats (trimmed Umeyama); the pose update below rotation_tolerance_rad
  // and translation_tolerance_m (ICP); or max_icp_iterations (then
  // "no_convergence").
  int max_icp_iterations = 50;
  int max_trim_iterations = 20;
  double rotation_tolerance_rad = 1e-7;
  double translation_tolerance_m = 1e-7;
  double outlier_threshold_sigma = 5.0;  // 3D residual > this * marker_sigma_m * sqrt(3): outlier
  double icp_max_distance_m = 0.05;  // ICP pairs farther apart than this are rejected (after the first pass)
  // ---- piecewise: embedded deformation graph of the non-rigid regions
  double graph_spacing_m = 0.05;      // node spacing of the deformation graph
  double smoothness_weight = 1.0;     // final weight of the graph's smoothness term (relative)
  int max_piecewise_iterations = 10;  // outer loops (correspondences re-estimated, stiffness relaxed)
  int max_solver_iterations = 50;     // Ceres iterations per outer loop
  double max_surface_points = 4000;   // surface points used per target in the fit (evenly subsampled)
  // Layers (skin, lungs) follow their bindings plus a correction graph (the
  // subject's soft-tissue thickness change), held to zero with this sigma.
  double layer_correction_sigma_m = 3e-3;
  // Outer loops stop when the elements moved by less than this (RMS) in the
  // last one, with the outliers and the stiffness schedule settled and Ceres
  // converged; else "no_convergence" after max_piecewise_iterations.
  double outer_tolerance_m = 1e-4;
  // Tracking (Track) fits only the rigid poses of the bones, the elastic
  // deformation and the layer corrections held at the reference frame's.
  bool track_bones_only = false;
  // Tracking's per-frame solver. false: Gauss-Newton on the tracking
  // problem's fixed structure (normal equations analysed once, factorised per
  // step; src/track_solver.h); true: the reference registration's Ceres
  // problem rebuilt per outer loop (the earlier path, about 100x slower, kept
  // as the reference that the fast one is tested and benchmarked against).
  bool track_with_ceres = false;
  // ---- bounds checked on the result ("poor_fit" when broken)
  double poor_fit_sigma = 3.0;    // inlier marker RMS (3D) <= this * marker_sigma_m
  double joint_gap_max_m = 1e-3;  // joint anchors apart by at most this
  double link_stretch_max = 0.2;  // elastic links within this fraction of (scaled) rest length
  // ---- execution
  int threads = 1;
  uint64_t seed = 0;  // RANSAC / sampling seed (deterministic)

  bool IsValid(std::string* error) const;
};

struct ResidualStats {
  double mean_m = 0, rms_m = 0, max_m = 0, p95_m = 0;
  int count = 0;
};
// Statistics of the non-negative distances d (metres); p95 by nearest rank.
ResidualStats ComputeResidualStats(const std::vector<double>& d);

struct StageReport {  // one per stage: "similarity", "surface_alignment", "piecewise", "tracking"
  std::string name;
  std::string termination_type;  // "converged", "no_convergence", "poor_fit", "failure", "skipped"
  std::string message;
  int iterations = 0;
  double time_s = 0;
  ResidualStats markers;  // inlier markers, 3D distance
  std::vector<std::pair<std::string, ResidualStats>> per_region, per_surface;
};

struct RegistrationResult {
  Eigen::Matrix4d similarity = Eigen::Matrix4d::Identity();  // generic -> subject: x' = s R x + t
  double scale = 1.0;
  // Per model.rigid_bodies: generic rest -> subject of that bone's elements,
  // x_subject = rigid_pose * x_rest (a rotation times the similarity's scale).
  std::vector<Eigen::Matrix4d> rigid_pose;
  sim::Matrix3X<double> x_subject;  // every element, same order as model.x
  std::vector<Eigen::Vector3d>
      marker_residual_m;                // measured - model point, per correspondence (NaN: missing)
  std::vector<uint8_t> marker_outlier;  // flagged, not counted in the stats
  std::vector<Eigen::Matrix4d> surface_alignment;  // per surface: its frame -> subject frame (rigid)
  struct SurfaceDistance {
    std::vector<double> measured_to_model_m;  // per surface vertex, distance to the subject model surface
    ResidualStats stats;
    double hausdorff_m = 0;  // max of both directions (model side: the region's vertices)
  };
  std::vector<SurfaceDistance> surface_distance;
  // Internal state carried between frames by Track (deformation graph
  // translations, 3 by #nodes); callers may ignore it.
  sim::Matrix3X<double> deformation_m;
};

// The widest joint of the registered model (m): the distance between each
// joint's two anchors, each carried by its body's rigid_pose (the world side
// by the similarity). The piecewise stage bounds it by joint_gap_max_m.
double MaxJointGap(const sim::Model<double>& model, const RegistrationResult& result);

struct RegistrationSummary {
  std::string termination_type = "failure";  // "converged", "no_convergence", "poor_fit", "failure"
  std::string message;
  std::vector<StageReport> stages;
  std::vector<std::string> warnings;
  double total_time_s = 0;

  bool IsSolutionUsable() const;  // converged (poor_fit is usable only when the caller accepts it)
  std::string BriefReport() const;
  std::string FullReport() const;
};

// Registers problem.model to the data. *result is filled as far as the
// stages got (x_subject is always the best estimate so far).
RegistrationSummary Register(const RegistrationProblem& problem, const RegistrationOptions& options,
                             RegistrationResult* result);

// Tracking: registers each frame of `frames` (same correspondences as
// problem.markers; problem.reference is the reference frame, registered
// first with Register) starting from the previous frame's result: the
// similarity and its scale are kept, the rigid poses and the elastic
// deformation are re-fitted from the markers (surfaces belong to the
// reference frame) at the final graph stiffness, this frame's outliers
// flagged before the first solve, the priors centred on the reference fit
// (bones 4x tighter). Per frame: damped Gauss-Newton (at most 25 steps, the Huber loss
// as IRLS weights) on a structure laid out and analysed once for the whole
// trajectory, converged when its step is below 1e-6 m with the outliers
// settled (else re-flagged and solved again, at most 4 times);
// track_with_ceres: at most 4 outer loops of 15 Ceres iterations instead.
// A frame that does not change converges in one loop.
// per_frame gets one result per frame (without surface_distance).
RegistrationSummary Track(const RegistrationProblem& problem, const std::vector<MarkerFrame>& frames,
                          const RegistrationOptions& options, std::vector<RegistrationResult>* per_frame);

}  // namespace respira::registration
