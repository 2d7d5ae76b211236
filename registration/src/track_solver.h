#pragma once
// Private: the per-frame solve of tracking (registration.h, Track) on a
// structure fixed for the whole trajectory. With labelled markers the
// correspondences do not change from frame to frame, so the tracking problem
// of RunPiecewise at the final stiffness (the same terms, weights and priors,
// the scale held) has a fixed residual layout and the Gauss-Newton normal
// equations J^T W J a fixed sparsity. FrameSolver lays the terms out and
// analyses that pattern once (Eigen SimplicialLDLT, AMD ordering; a dense LDLT
// for bones only, 6 unknowns per bone); each frame then runs Gauss-Newton
// from the previous frame's state:
//   - the Huber loss of the markers as IRLS weights (the same minimum as
//     Ceres' robustified problem), missing markers and outliers weight 0;
//   - the exact Jacobian in the angle-axis parameters of the Ceres problem:
//     d(R(w) m)/dw = -R [m]x Jr(w), Jr the right Jacobian of SO(3);
//   - the graph smoothness and all priors are linear: their part of the
//     normal equations is assembled once;
//   - the factorisation reused for kChordSteps steps (the steps after the
//     first from a warm start are small corrections);
//   - Levenberg-Marquardt damping (as Ceres' trust region): a step that
//     raises the cost is refused and damped (the elastic links' dead zone is
//     a kink that the Gauss-Newton model cannot see);
//   - converged when the largest step of freshly factorised equations is
//     below kStepTolerance_m (rotations times a 0.2 m lever; 1 um, a
//     thousandth of the marker noise) at the initial damping; then the
//     outliers are re-flagged and, when a flag changed, the frame solved
//     again (at most max_outer times).
// Same input, same output: no threads, a fixed summation order.
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

#include "piecewise.h"

namespace respira::registration::internal {

class FrameSolver {
 public:
  // d: the tracking data (labelled markers, d.fit_scale false: ds is held at
  // s.ds; d.bones_only: only the poses); the layout is that of s's sizes.
  FrameSolver(const PiecewiseData& d, const RegistrationOptions& options, const PiecewiseState& s);
  ~FrameSolver();
  FrameSolver(const FrameSolver&) = delete;
  FrameSolver& operator=(const FrameSolver&) = delete;

  // One frame from *s (the previous frame's fit); the outliers flagged
  // first, as RunPiecewise does from a warm start. iterations: the solves
  // (outlier re-flags + 1); solver_iterations: the Gauss-Newton steps.
  PiecewiseReport Solve(const std::vector<Eigen::Vector3d>& measured, const std::vector<uint8_t>& valid,
                        int max_outer, PiecewiseState* s);

  // Every element's subject position at s (3 by #elements; as EvaluateAll)
  // from a flat copy of the element expressions made once (bones only: the
  // held graphs folded in, the elements that no bone moves computed once).
  void Positions(const PiecewiseState& s, Eigen::Matrix3Xd* x);

  int num_unknowns() const { return n_; }
  // 0.5 * sum of the (robustified) squared residuals at *s for these
  // measurements and s->outlier, and its gradient in the unknowns (tests:
  // against finite differences).
  double Cost(const std::vector<Eigen::Vector3d>& measured, const std::vector<uint8_t>& valid,
              const PiecewiseState& s, Eigen::VectorXd* gradient);

  static constexpr int kMaxGaussNewton = 25;
  // Levenberg-Marquardt damping of the diagonal, H_kk (1 + lambda): from
  // nearly Gauss-Newton, x10 on a step that raised the cost, /10 on one that
  // lowered it.
  static constexpr double kInitialDamping = 1e-4;
  // Steps taken with one factorisation (chord steps: the normal equations
  // of a few steps back, the gradient of this one); a refused step or a
  // change of damping refactorises.
  static constexpr int kChordSteps = 4;
  static constexpr double kStepTolerance_m = 1e-6;

  struct Term;

 private:
  // Cost at x_, with (optionally) the normal equations' values h_ and the gradient g_.
  double Assemble(bool with_normal_equations);
  void ToUnknowns(const PiecewiseState& s);
  void SaveDiagonal();  // diag_ from h_
  void FromUnknowns(PiecewiseState* s) const;
  void SetMarkers(const std::vector<Eigen::Vector3d>& measured, const std::vector<uint8_t>& valid,
                  const std::vector<uint8_t>& outlier);

  const PiecewiseData& d_;
  RegistrationOptions options_;
  bool bones_only_;
  int num_bodies_ = 0, n_ = 0;
  int max_local_ = 0;  // the most unknowns of one term
  std::vector<Term> terms_;
  std::vector<double> marker_weight_;  // per term: 1 active, 0 missing/outlier (markers only)
  // Linear terms (smoothness, priors): fixed normal-equation values, and what
  // the gradient needs: edges (dof a, dof b, 1/sigma^2), priors (dof, centre, 1/sigma^2).
  std::vector<double> h_const_;
  struct Edge {
    int a, b;
    double w;
  };
  std::vector<Edge> edges_;
  struct Prior {
    int dof;
    double centre, w;
  };
  std::vector<Prior> priors_;
  // Normal equations: values in the layout of the sparse pattern (lower
  // triangle, column-major) or of the dense matrix (bones only).
  Eigen::SparseMatrix<double> H_;
  Eigen::MatrixXd Hd_;
  double* h_ = nullptr;
  Eigen::VectorXd g_, x_;
  std::vector<int> diag_slot_;  // position of (k, k) in h_
  Eigen::VectorXd diag_;        // the undamped diagonal
  // Flat element expressions: the elements evaluated per frame, their
  // constant parts and their terms [begin[i], begin[i + 1]).
  struct FlatRigid {
    int body;
    double W;
    Eigen::Vector3d m;
  };
  std::vector<int> moving_;
  std::vector<Eigen::Vector3d> moving_c_;
  std::vector<int> rigid_begin_, node_begin_;
  std::vector<FlatRigid> rigid_flat_;
  std::vector<NodeTerm> node_flat_;
  Eigen::Matrix3Xd x_fixed_;  // the elements not in moving_
  // Per-iteration body data: rotation and d(R m)/dw = -R [m]x Jr.
  std::vector<Eigen::Matrix3d> R_, RJr_;
  struct Factor;
  std::unique_ptr<Factor> factor_;
};

}  // namespace respira::registration::internal
