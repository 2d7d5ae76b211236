#pragma once
// Private: the per-frame solve of tracking (registration.h, Track) on a
// structure fixed for the whole trajectory. With labelled markers the
// correspondences do not change from frame to frame, so the tracking problem
// of RunPiecewise at the final stiffness (the same terms, weights and priors,
// the scale held) has a fixed residual layout and the Gauss-Newton normal
// equations J^T W J a fixed sparsity. FrameSolver lays the terms out and
// analyses that pattern once (Eigen SimplicialLDLT, AMD ordering; a dense LLT
// for bones only, 6 unknowns per bone); each frame then runs Gauss-Newton
// from the previous frame's state:
//   - the Huber loss of the markers as IRLS weights (the same minimum as
//     Ceres' robustified problem), missing markers and outliers weight 0;
//   - the exact Jacobian in the angle-axis parameters of the Ceres problem:
//     d(R(w) m)/dw = -R [m]x Jr(w), Jr the right Jacobian of SO(3);
//   - the graph smoothness and all priors are linear: their part of the
//     normal equations is assembled once;
//   - the factorisation reused (chord steps) while no link crossed its dead
//     zone's edge and the steps contract by kMaxChordContraction, for at
//     most kChordSteps steps;
//   - a step that raises the cost has mostly pushed a link through its
//     dead zone's edge (a kink the Gauss-Newton model cannot see): a line
//     search along it to just past the first edge crossed, then
//     backtracking; only a step still refused is damped (Levenberg-
//     Marquardt, refactorised);
//   - converged when the largest step (rotations times a 0.2 m lever) is
//     below kStepTolerance_m (1 um, a thousandth of the marker noise) at
//     the initial damping, on freshly factorised equations or on a chord
//     step contracting by kMaxChordContraction (the distance left is then
//     below the step); then the outliers are re-flagged and, when a flag
//     changed, the frame solved again (at most max_outer times).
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
  // nearly Gauss-Newton, x10 on a step that the line search could not
  // save, /10 on one that lowered the cost. Small: the joints' stiff terms
  // (sigma 0.1 mm) put large values on the bones' diagonal while a bone's
  // rotation about its joint is soft, so a damping of 1e-4 (the earlier
  // value) already slowed Gauss-Newton to a linear rate of about 1/3.
  static constexpr double kInitialDamping = 1e-9;
  // Steps taken with one factorisation at most (chord steps: the normal
  // equations of a few steps back, the gradient of this one); a refused
  // step, a change of damping, or more link side changes than
  // kMaxLinkUpdates refactorises.
  static constexpr int kChordSteps = 8;
  static constexpr double kStepTolerance_m = 1e-6;
  // A chord step at most this fraction of the previous one, below the
  // tolerance, is one to stop on (the distance left is below the step).
  static constexpr double kMaxChordContraction = 0.5;
  // A chord step above this fraction of the previous one refactorises (a
  // step costs a solve, a factorisation about ten).
  static constexpr double kRefactorContraction = 0.7;
  // A step that the line search shortened below this fraction refactorises.
  static constexpr double kRefactorStep = 0.1;
  // Shorter steps along a refused step's direction before it is damped.
  static constexpr int kBacktracks = 3;
  // At most this many links crossing their dead zone's edge are rank-1
  // updates of the factorisation (Woodbury: a solve each), more refactorise.
  static constexpr int kMaxLinkUpdates = 8;

  struct Term;

 private:
  // Cost at x_, with (optionally) the normal equations' values h_ and the gradient g_.
  double Assemble(bool with_normal_equations);
  void ToUnknowns(const PiecewiseState& s);
  void SaveDiagonal();  // diag_ from h_
  double StepLength(const Eigen::VectorXd& dx) const;
  bool Factorize();  // the normal equations h_ as they are (damped)
  Eigen::MatrixXd SolveFactored(const Eigen::MatrixXd& b) const;
  // The links that crossed a dead zone's edge since the factorisation
  // (sides `factored`), or -1 when too many (or one went from long to short).
  int LinkUpdates(const std::vector<int8_t>& factored) const;
  // The step of the current normal equations from the factorisation and
  // those links' rank-1 terms.
  Eigen::VectorXd SolveWithLinkUpdates(const Eigen::VectorXd& b, const std::vector<int8_t>& factored);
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
  std::vector<int> link_index_;        // per term: its index among the link (kLength) terms, -1 otherwise
  std::vector<double> link_excess_;    // per link at the last Assemble: |length - rest| - band (m)
  std::vector<double> base_excess_;    // the same at the current iterate
  std::vector<int> link_term_;                // per link: its term
  std::vector<Eigen::VectorXd> link_row_;     // per link: its Jacobian row (term's unknowns) at the last Assemble(true)
  std::vector<Eigen::VectorXd> factored_row_;  // the same when last factorised (links then outside)
  std::vector<int8_t> link_side_;      // per link at the last Assemble(true): -1 short, 0 dead zone, 1 long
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
