// The per-frame tracking solve on a fixed structure (track_solver.h).
#include "track_solver.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <functional>
#include <utility>

#include "respira/sim/model.h"

namespace respira::registration::internal {

// A residual of the tracking problem (piecewise.cpp's terms): a point
// expression P = c + sum_b (R_b m_b + W_b t_b) + sum_j w_j u_j (the scale
// refinement held, folded into c and m) as the vector P / sigma (kVector), its
// length outside a dead zone (kLength), or a hinge's axes (R_a a) x (R_b b) /
// sigma (kAxis).
struct FrameSolver::Term {
  enum Kind : uint8_t { kVector, kLength, kAxis };
  Kind kind = kVector;
  int marker = -1;  // a marker term: its measurement is subtracted, Huber loss, per-frame weight
  Eigen::Vector3d c = Eigen::Vector3d::Zero();  // constant part (markers: before the measurement)
  Eigen::Vector3d c_frame = Eigen::Vector3d::Zero();
  struct Rigid {
    int body;
    double W;
    Eigen::Vector3d m;
  };
  std::vector<Rigid> rigid;
  std::vector<NodeTerm> nodes;
  double inv_sigma = 1, length = 0, band = 0;
  int body_a = -1, body_b = -1;  // kAxis (body_b -1: b is fixed)
  Eigen::Vector3d axis_a = Eigen::Vector3d::Zero(), axis_b = Eigen::Vector3d::Zero();
  std::vector<int> dof;  // local unknown -> global unknown
  // Pairs of local unknowns (i, j) with dof[i] >= dof[j] and the position of
  // (dof[i], dof[j]) in the normal equations' values.
  std::vector<int> pair_i, pair_j, slot;
};

struct FrameSolver::Factor {
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>> sparse;
  // Bones only: the priors make the normal equations positive definite, so
  // a blocked Cholesky (several times faster than the pivoting LDLT); a
  // failure is damped as any other.
  Eigen::LLT<Eigen::MatrixXd, Eigen::Lower> dense;
};

namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d K;
  K << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return K;
}

// The right Jacobian of SO(3) at the angle-axis w: R(w + dw) = R(w) exp(Jr dw).
Eigen::Matrix3d RightJacobian(const Eigen::Vector3d& w) {
  const double t2 = w.squaredNorm();
  const Eigen::Matrix3d K = Skew(w);
  if (t2 < 1e-12) return Eigen::Matrix3d::Identity() - 0.5 * K + (1.0 / 6.0) * K * K;
  const double t = std::sqrt(t2);
  return Eigen::Matrix3d::Identity() - (1 - std::cos(t)) / t2 * K + (t - std::sin(t)) / (t2 * t) * K * K;
}

}  // namespace

FrameSolver::FrameSolver(const PiecewiseData& d, const RegistrationOptions& options, const PiecewiseState& s)
    : d_(d), options_(options), bones_only_(d.bones_only), factor_(std::make_unique<Factor>()) {
  const sim::Model<double>& model = *d.model;
  const ModelExpressions& ex = d.ex;
  num_bodies_ = static_cast<int>(model.rigid_bodies.size());
  n_ = 6 * num_bodies_ + (bones_only_ ? 0 : 3 * ex.num_nodes);
  const double g = 1 + s.ds;
  const double scale = ex.similarity.scale;

  // The expression terms, in RunPiecewise's order.
  auto add = [&](PointExpr e, Term::Kind kind, double inv_sigma, int marker) {
    if (bones_only_) e = FoldNodes(std::move(e), s.nodes);
    Term t;
    t.kind = kind;
    t.marker = marker;
    t.inv_sigma = inv_sigma;
    t.c = e.c + g * e.cs;
    for (const RigidTerm& r : e.rigid) {
      if (r.W == 0 && r.m.squaredNorm() == 0) continue;
      t.rigid.push_back({r.body, r.W, g * r.m});
      for (int k = 0; k < 6; ++k) t.dof.push_back(6 * r.body + k);
    }
    for (const NodeTerm& n : e.nodes) {
      if (n.w == 0) continue;
      t.nodes.push_back(n);
      for (int k = 0; k < 3; ++k) t.dof.push_back(6 * num_bodies_ + 3 * n.node + k);
    }
    if (t.dof.empty()) return static_cast<Term*>(nullptr);  // a constant: nothing to fit
    terms_.push_back(std::move(t));
    return &terms_.back();
  };
  const double sigma = options.marker_sigma_m;
  for (size_t i = 0; i < d.markers.size(); ++i) {
    PointExpr e = MarkerExpr(d, i);
    if (bones_only_ && e.rigid.empty()) continue;  // on soft tissue only: held
    add(std::move(e), Term::kVector, 1.0 / sigma, static_cast<int>(i));
  }
  for (const sim::Joint& j : model.joints) {
    PointExpr e = AnchorExpr(model, ex, j.body_a, j.anchor_a_body_m);
    AddScaled(AnchorExpr(model, ex, j.body_b, j.anchor_b_body_m), -1.0, &e);
    add(std::move(e), Term::kVector, 1.0 / kJointSigma_m, -1);
    if (j.type == sim::JointType::kHinge && j.body_a >= 0) {
      Term t;
      t.kind = Term::kAxis;
      t.inv_sigma = 1.0 / kAxisSigma_rad;
      t.body_a = j.body_a;
      t.body_b = j.body_b;
      t.axis_a = AxisSim(model, ex, j.body_a, j.axis_a_body);
      t.axis_b = AxisSim(model, ex, j.body_b, j.axis_b_body);
      for (int k = 0; k < 3; ++k) t.dof.push_back(6 * j.body_a + k);
      if (j.body_b >= 0)
        for (int k = 0; k < 3; ++k) t.dof.push_back(6 * j.body_b + k);
      terms_.push_back(std::move(t));
    }
  }
  if (!bones_only_) {
    for (const auto& [e, soft] : ex.shared_soft) {
      PointExpr diff = soft;
      AddScaled(ex.element[e], -1.0, &diff);
      add(std::move(diff), Term::kVector, 1.0 / kJointSigma_m, -1);
    }
  }
  for (const auto& L : model.links) {
    PointExpr e = ex.element[L.element];
    for (int k = 0; k < 3; ++k)
      if (L.barycentric(k) != 0) AddScaled(ex.element[L.corners[k]], -L.barycentric(k), &e);
    if (bones_only_ && e.rigid.empty()) continue;  // soft to soft: held
    const double L0 = scale * L.rest_length_m;
    if (Term* t = add(std::move(e), Term::kLength, 1.0 / kJointSigma_m, -1)) {
      t->length = L0;
      t->band = std::max(kLinkBand_m, options.link_stretch_max * L0);
    }
  }
  // Linear terms: graph smoothness at the final stiffness, node and pose priors.
  if (!bones_only_) {
    for (size_t gi = 0; gi < ex.graphs.size(); ++gi) {
      const Graph& G = ex.graphs[gi];
      for (const auto& [i, j] : G.edges) {
        const double inv =
            GraphEdgeInvSigma(options, kFinalStiffnessStep, (G.nodes.col(i) - G.nodes.col(j)).norm());
        for (int k = 0; k < 3; ++k)
          edges_.push_back({6 * num_bodies_ + 3 * (G.first_node + i) + k,
                            6 * num_bodies_ + 3 * (G.first_node + j) + k, inv * inv});
      }
      const double prior = gi == 0 ? kSoftPriorSigma_m : options.layer_correction_sigma_m;
      for (Eigen::Index j = 0; j < G.nodes.cols(); ++j)
        for (int k = 0; k < 3; ++k) {
          const size_t q = 3 * (G.first_node + j) + k;
          priors_.push_back({6 * num_bodies_ + static_cast<int>(q),
                             d.prior.nodes.empty() ? 0.0 : d.prior.nodes[q], 1.0 / (prior * prior)});
        }
    }
  }
  for (int b = 0; b < num_bodies_; ++b)
    for (int k = 0; k < 6; ++k) {
      const double sd = d.pose_prior_scale * (k < 3 ? kPosePriorSigma_rad : kPosePriorSigma_m);
      priors_.push_back({6 * b + k, d.prior.poses.empty() ? 0.0 : d.prior.poses[6 * b + k], 1.0 / (sd * sd)});
    }

  // The pattern of the normal equations (lower triangle), once.
  std::vector<std::pair<int, int>> entries;  // (column, row), row >= column
  for (const Term& t : terms_)
    for (size_t i = 0; i < t.dof.size(); ++i)
      for (size_t j = 0; j < t.dof.size(); ++j)
        if (t.dof[i] >= t.dof[j]) entries.emplace_back(t.dof[j], t.dof[i]);
  for (const Edge& e : edges_) {
    entries.emplace_back(std::min(e.a, e.b), std::max(e.a, e.b));
    entries.emplace_back(e.a, e.a);
    entries.emplace_back(e.b, e.b);
  }
  for (int k = 0; k < n_; ++k) entries.emplace_back(k, k);
  std::sort(entries.begin(), entries.end());
  entries.erase(std::unique(entries.begin(), entries.end()), entries.end());
  std::function<int(int, int)> slot_of;
  if (bones_only_) {
    Hd_ = Eigen::MatrixXd::Zero(n_, n_);
    h_ = Hd_.data();
    slot_of = [this](int row, int col) { return col * n_ + row; };
  } else {
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(entries.size());
    for (const auto& [col, row] : entries) trip.emplace_back(row, col, 0.0);
    H_.resize(n_, n_);
    H_.setFromTriplets(trip.begin(), trip.end());
    H_.makeCompressed();
    h_ = H_.valuePtr();
    slot_of = [this](int row, int col) {
      const int* begin = H_.innerIndexPtr() + H_.outerIndexPtr()[col];
      const int* end = H_.innerIndexPtr() + H_.outerIndexPtr()[col + 1];
      return static_cast<int>(std::lower_bound(begin, end, row) - H_.innerIndexPtr());
    };
  }
  for (Term& t : terms_)
    for (size_t i = 0; i < t.dof.size(); ++i)
      for (size_t j = 0; j < t.dof.size(); ++j)
        if (t.dof[i] >= t.dof[j]) {
          t.pair_i.push_back(static_cast<int>(i));
          t.pair_j.push_back(static_cast<int>(j));
          t.slot.push_back(slot_of(t.dof[i], t.dof[j]));
        }
  const size_t nh = bones_only_ ? static_cast<size_t>(n_) * n_ : static_cast<size_t>(H_.nonZeros());
  h_const_.assign(nh, 0.0);
  for (const Edge& e : edges_) {
    h_const_[slot_of(e.a, e.a)] += e.w;
    h_const_[slot_of(e.b, e.b)] += e.w;
    h_const_[slot_of(std::max(e.a, e.b), std::min(e.a, e.b))] -= e.w;
  }
  for (const Prior& p : priors_) h_const_[slot_of(p.dof, p.dof)] += p.w;
  diag_slot_.resize(n_);
  for (int k = 0; k < n_; ++k) diag_slot_[k] = slot_of(k, k);
  diag_.resize(n_);
  if (!bones_only_) factor_->sparse.analyzePattern(H_);
  // The flat element expressions.
  const Eigen::Index ne = static_cast<Eigen::Index>(ex.element.size());
  x_fixed_ = Eigen::Matrix3Xd::Zero(3, ne);
  rigid_begin_.push_back(0);
  node_begin_.push_back(0);
  for (Eigen::Index e = 0; e < ne; ++e) {
    const PointExpr& pe = ex.element[e];
    Eigen::Vector3d c = pe.c + g * pe.cs;
    if (bones_only_) {
      for (const NodeTerm& n : pe.nodes) c += n.w * Eigen::Vector3d(&s.nodes[3 * n.node]);
      if (pe.rigid.empty()) {
        x_fixed_.col(e) = c;
        continue;
      }
    } else {
      for (const NodeTerm& n : pe.nodes) node_flat_.push_back(n);
    }
    for (const RigidTerm& r : pe.rigid) rigid_flat_.push_back({r.body, r.W, g * r.m});
    moving_.push_back(static_cast<int>(e));
    moving_c_.push_back(c);
    rigid_begin_.push_back(static_cast<int>(rigid_flat_.size()));
    node_begin_.push_back(static_cast<int>(node_flat_.size()));
  }
  marker_weight_.assign(terms_.size(), 1.0);
  link_index_.assign(terms_.size(), -1);
  int num_links = 0;
  for (size_t k = 0; k < terms_.size(); ++k)
    if (terms_[k].kind == Term::kLength) {
      link_index_[k] = num_links++;
      link_term_.push_back(static_cast<int>(k));
    }
  link_side_.assign(num_links, 0);
  link_excess_.assign(num_links, 0.0);
  link_row_.assign(num_links, Eigen::VectorXd());
  factored_row_.assign(num_links, Eigen::VectorXd());
  for (const Term& t : terms_) max_local_ = std::max(max_local_, static_cast<int>(t.dof.size()));
  R_.resize(num_bodies_);
  RJr_.resize(num_bodies_);
  x_.resize(n_);
  g_.resize(n_);
}

FrameSolver::~FrameSolver() = default;

void FrameSolver::Positions(const PiecewiseState& s, Eigen::Matrix3Xd* x) {
  for (int b = 0; b < num_bodies_; ++b) {
    const Eigen::Vector3d w(&s.poses[6 * b]);
    const double a = w.norm();
    R_[b] = a > 0 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
  }
  *x = x_fixed_;
  for (size_t i = 0; i < moving_.size(); ++i) {
    Eigen::Vector3d P = moving_c_[i];
    for (int k = rigid_begin_[i]; k < rigid_begin_[i + 1]; ++k) {
      const FlatRigid& r = rigid_flat_[k];
      P += R_[r.body] * r.m + r.W * Eigen::Vector3d(&s.poses[6 * r.body + 3]);
    }
    for (int k = node_begin_[i]; k < node_begin_[i + 1]; ++k)
      P += node_flat_[k].w * Eigen::Vector3d(&s.nodes[3 * node_flat_[k].node]);
    x->col(moving_[i]) = P;
  }
}

void FrameSolver::SaveDiagonal() {
  for (int k = 0; k < n_; ++k) diag_[k] = h_[diag_slot_[k]];
}

void FrameSolver::ToUnknowns(const PiecewiseState& s) {
  for (int k = 0; k < 6 * num_bodies_; ++k) x_(k) = s.poses[k];
  if (!bones_only_)
    for (size_t k = 0; k < s.nodes.size(); ++k) x_(6 * num_bodies_ + k) = s.nodes[k];
}

void FrameSolver::FromUnknowns(PiecewiseState* s) const {
  for (int k = 0; k < 6 * num_bodies_; ++k) s->poses[k] = x_(k);
  if (!bones_only_)
    for (size_t k = 0; k < s->nodes.size(); ++k) s->nodes[k] = x_(6 * num_bodies_ + k);
}

void FrameSolver::SetMarkers(const std::vector<Eigen::Vector3d>& measured, const std::vector<uint8_t>& valid,
                             const std::vector<uint8_t>& outlier) {
  for (size_t k = 0; k < terms_.size(); ++k) {
    Term& t = terms_[k];
    if (t.marker < 0) {
      t.c_frame = t.c;
      continue;
    }
    const bool active = valid[t.marker] && !outlier[t.marker];
    marker_weight_[k] = active ? 1.0 : 0.0;
    t.c_frame = active ? Eigen::Vector3d(t.c - measured[t.marker]) : t.c;
  }
}

double FrameSolver::Assemble(bool with_normal_equations) {
  for (int b = 0; b < num_bodies_; ++b) {
    const Eigen::Vector3d w = x_.segment<3>(6 * b);
    const double a = w.norm();
    // As point_expr.cpp's PoseRotation, so that the fit and its evaluation agree bitwise.
    R_[b] = a > 0 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
    RJr_[b] = R_[b] * RightJacobian(w);
  }
  if (with_normal_equations) {
    std::copy(h_const_.begin(), h_const_.end(), h_);
    g_.setZero();
  }
  double cost = 0;
  Eigen::Matrix<double, 3, Eigen::Dynamic> J_all(3, max_local_);
  for (size_t k = 0; k < terms_.size(); ++k) {
    const Term& t = terms_[k];
    if (marker_weight_[k] == 0) continue;
    const int nl = static_cast<int>(t.dof.size());
    auto J = J_all.leftCols(nl);
    Eigen::Vector3d r;
    int rows = 3;
    if (t.kind == Term::kAxis) {
      const Eigen::Vector3d u = R_[t.body_a] * t.axis_a;
      const Eigen::Vector3d v = t.body_b >= 0 ? Eigen::Vector3d(R_[t.body_b] * t.axis_b) : t.axis_b;
      r = t.inv_sigma * u.cross(v);
      if (with_normal_equations) {
        // d(u x v) = -[v]x du + [u]x dv, du = -[u]x R_a Jr_a dw_a.
        J.leftCols<3>() = t.inv_sigma * Skew(v) * Skew(u) * RJr_[t.body_a];
        if (t.body_b >= 0) J.middleCols<3>(3) = -t.inv_sigma * Skew(u) * Skew(v) * RJr_[t.body_b];
      }
    } else {
      Eigen::Vector3d P = t.c_frame;
      int col = 0;
      for (const Term::Rigid& q : t.rigid) {
        const Eigen::Vector3d Rm = R_[q.body] * q.m;
        P += Rm + q.W * x_.segment<3>(6 * q.body + 3);
        if (with_normal_equations) {
          J.middleCols<3>(col) = -Skew(Rm) * RJr_[q.body];
          J.middleCols<3>(col + 3) = q.W * Eigen::Matrix3d::Identity();
        }
        col += 6;
      }
      for (const NodeTerm& n : t.nodes) {
        P += n.w * x_.segment<3>(6 * num_bodies_ + 3 * n.node);
        if (with_normal_equations) J.middleCols<3>(col) = n.w * Eigen::Matrix3d::Identity();
        col += 3;
      }
      if (t.kind == Term::kVector) {
        r = t.inv_sigma * P;
        if (with_normal_equations) J *= t.inv_sigma;
      } else {  // dead zone: only the part of |len - L| beyond `band` costs
        const double len = std::sqrt(P.squaredNorm() + 1e-30);
        const double e = len - t.length;
        link_excess_[link_index_[k]] = std::abs(e) - t.band;  // > 0: outside the dead zone
        if (with_normal_equations) link_side_[link_index_[k]] = std::abs(e) <= t.band ? 0 : (e > 0 ? 1 : -1);
        if (std::abs(e) <= t.band) continue;
        r = Eigen::Vector3d(t.inv_sigma * (e > 0 ? e - t.band : e + t.band), 0, 0);
        rows = 1;
        if (with_normal_equations) {
          J.row(0) = (t.inv_sigma / len) * (P.transpose() * J);
          link_row_[link_index_[k]] = J.row(0).transpose();
        }
      }
    }
    const double s2 = r.head(rows).squaredNorm();
    double w = 1;
    if (t.marker >= 0 && s2 > kHuber * kHuber) {  // Huber: rho(s) = 2 a sqrt(s) - a^2, weight rho'(s)
      const double sq = std::sqrt(s2);
      cost += 0.5 * (2 * kHuber * sq - kHuber * kHuber);
      w = kHuber / sq;
    } else {
      cost += 0.5 * s2;
    }
    if (!with_normal_equations) continue;
    const auto Jr = J.topRows(rows);
    for (int i = 0; i < nl; ++i) g_(t.dof[i]) += w * Jr.col(i).dot(r.head(rows));
    for (size_t p = 0; p < t.slot.size(); ++p) h_[t.slot[p]] += w * Jr.col(t.pair_i[p]).dot(Jr.col(t.pair_j[p]));
  }
  for (const Edge& e : edges_) {
    const double diff = x_(e.a) - x_(e.b);
    cost += 0.5 * e.w * diff * diff;
    if (with_normal_equations) {
      g_(e.a) += e.w * diff;
      g_(e.b) -= e.w * diff;
    }
  }
  for (const Prior& p : priors_) {
    const double diff = x_(p.dof) - p.centre;
    cost += 0.5 * p.w * diff * diff;
    if (with_normal_equations) g_(p.dof) += p.w * diff;
  }
  return cost;
}

double FrameSolver::Cost(const std::vector<Eigen::Vector3d>& measured, const std::vector<uint8_t>& valid,
                         const PiecewiseState& s, Eigen::VectorXd* gradient) {
  SetMarkers(measured, valid, s.outlier);
  ToUnknowns(s);
  const double cost = Assemble(gradient != nullptr);
  if (gradient) *gradient = g_;
  return cost;
}

PiecewiseReport FrameSolver::Solve(const std::vector<Eigen::Vector3d>& measured,
                                   const std::vector<uint8_t>& valid, int max_outer, PiecewiseState* s) {
  PiecewiseReport rep;
  const Eigen::Matrix3Xd no_positions;  // labelled markers: FlagOutliers reads no normals
  if (s->outlier.size() != d_.markers.size()) s->outlier.assign(d_.markers.size(), 0);
  // From a warm start this frame's outliers are told at once (RunPiecewise).
  FlagOutliers(d_, no_positions, measured, valid, options_, s);
  ToUnknowns(*s);
  Eigen::VectorXd dx(n_), x_prev(n_);
  std::vector<int8_t> factored_links;  // the links' side of their dead zone when last factorised
  for (int outer = 0; outer < max_outer; ++outer) {
    rep.iterations = outer + 1;
    SetMarkers(measured, valid, s->outlier);
    bool converged = false;
    double cost = Assemble(true);
    SaveDiagonal();
    base_excess_ = link_excess_;
    double lambda = kInitialDamping;
    bool refactor = true;
    int chord = 0;           // steps taken with the current factorisation
    double last_step = 0;    // the previous full chord step of this factorisation (0: none)
    for (int it = 0; it < kMaxGaussNewton; ++it) {
      ++rep.solver_iterations;
      bool solved = true;
      if (refactor) {
        for (int k = 0; k < n_; ++k) h_[diag_slot_[k]] = diag_[k] * (1 + lambda);
        solved = Factorize();
        ++rep.factorizations;
        factored_links = link_side_;
        for (size_t q = 0; q < link_side_.size(); ++q)
          if (link_side_[q] != 0) factored_row_[q] = link_row_[q];
        refactor = false;
        chord = 0;
        last_step = 0;
      }
      if (solved) dx = SolveWithLinkUpdates(-g_, factored_links);
      if (!solved || !dx.allFinite()) {
        lambda *= 10;
        refactor = true;
        continue;
      }
      ++chord;
      const double step = StepLength(dx);
      x_prev = x_;
      x_ += dx;
      if (step < kStepTolerance_m && lambda <= kInitialDamping) {
        // A chord step converges linearly and can be small far from the
        // minimum: converged on a step of freshly factorised equations, or on
        // a chord step whose contraction theta bounds the distance left
        // (theta / (1 - theta) * step, below the step for theta < 1/2).
        if (chord == 1 || (last_step > 0 && step < kMaxChordContraction * last_step)) {
          converged = true;
          break;
        }
        refactor = true;
        last_step = 0;
        continue;
      }
      double next = Assemble(false);
      double alpha = 1;
      if (next > cost) {
        // A refused step has mostly pushed a link through its dead zone's
        // edge: a kink the Gauss-Newton model does not see, beyond which the
        // link costs with sigma 0.1 mm. The line's minimum then lies just
        // past the first edge crossed, at alpha_c (linear in the links'
        // excess lengths): there the model phi(a) = cost + slope (a - a^2 / 2)
        // plus the link's stiffness K (a - alpha_c)^2 / 2, K from phi(1), is
        // least. A cost evaluation, where damping costs a factorisation.
        const double slope = g_.dot(dx);
        double alpha_c = 1;
        for (size_t q = 0; q < link_excess_.size(); ++q) {
          const double e0 = base_excess_[q], e1 = link_excess_[q];
          if (e0 <= 0 && e1 > 0) alpha_c = std::min(alpha_c, -e0 / (e1 - e0));
        }
        const double model1 = cost + 0.5 * slope;
        if (alpha_c < 1 && next > model1) {
          const double K = 2 * (next - model1) / ((1 - alpha_c) * (1 - alpha_c));
          alpha = (K * alpha_c - slope) / (K - slope);
          x_ = x_prev + alpha * dx;
          next = Assemble(false);
          if (next > cost) {
            alpha = alpha_c;
            x_ = x_prev + alpha * dx;
            next = Assemble(false);
          }
        }
        // Otherwise (or still refused) backtracking from the quadratic
        // through cost, the slope g.dx and next.
        for (int k = 0; k < kBacktracks && next > cost; ++k) {
          const double curv = next - cost - alpha * slope;  // phi(a) ~ cost + a slope + curv (a / alpha)^2
          double a = curv > 0 ? -slope * alpha * alpha / (2 * curv) : 0.5 * alpha;
          a = std::clamp(a, 0.1 * alpha, 0.5 * alpha);
          alpha = a;
          x_ = x_prev + alpha * dx;
          next = Assemble(false);
        }
      }
      if (next <= cost) {  // accepted: back towards Gauss-Newton (a fresh factorisation when damped)
        cost = Assemble(true);
        SaveDiagonal();
        base_excess_ = link_excess_;
        if (lambda > kInitialDamping) {
          lambda = std::max(kInitialDamping, 0.1 * lambda);
          refactor = true;
        }
        // The factorisation is stale once more than kMaxLinkUpdates links
        // crossed their dead zone's edge (fewer are low-rank updates,
        // SolveWithLinkUpdates), the line search cut the step below
        // kRefactorStep (a poor direction), the chord steps stop
        // contracting, or after kChordSteps.
        if (LinkUpdates(factored_links) < 0 || chord >= kChordSteps || alpha < kRefactorStep ||
            (last_step > 0 && step > kRefactorContraction * last_step))
          refactor = true;
        last_step = alpha == 1 ? step : 0;
      } else {  // still refused: damped more (Levenberg-Marquardt), refactorised at this point
        x_ = x_prev;
        lambda *= 10;
        refactor = true;
      }
    }
    if (!x_.allFinite()) {
      rep.termination_type = "failure";
      rep.message = "tracking: the Gauss-Newton system could not be solved";
      return rep;
    }
    FromUnknowns(s);
    const bool flags_changed = FlagOutliers(d_, no_positions, measured, valid, options_, s);
    if (converged && !flags_changed) {
      rep.termination_type = "converged";
      rep.message = "the Gauss-Newton step fell below the tolerance with the outliers settled";
      return rep;
    }
  }
  rep.termination_type = "no_convergence";
  rep.message = "the frame's outer loops (outliers re-flagged) or Gauss-Newton steps ran out";
  return rep;
}

double FrameSolver::StepLength(const Eigen::VectorXd& dx) const {
  // The largest move of a point: rotations over a 0.2 m lever.
  double step = 0;
  for (int k = 0; k < n_; ++k)
    step = std::max(step, std::abs(dx(k)) * (k < 6 * num_bodies_ && k % 6 < 3 ? 0.2 : 1.0));
  return step;
}

int FrameSolver::LinkUpdates(const std::vector<int8_t>& factored) const {
  int k = 0;
  for (size_t q = 0; q < link_side_.size(); ++q) {
    if (link_side_[q] == factored[q]) continue;
    if (link_side_[q] != 0 && factored[q] != 0) return -1;  // from long to short at once: refactorise
    ++k;
  }
  return k <= kMaxLinkUpdates ? k : -1;
}

Eigen::VectorXd FrameSolver::SolveWithLinkUpdates(const Eigen::VectorXd& b, const std::vector<int8_t>& factored) {
  Eigen::VectorXd y = SolveFactored(b);
  const int k = LinkUpdates(factored);
  if (k <= 0) return y;
  // The normal equations are the factorised A plus (a link now outside
  // its dead zone) or minus (one now inside) the rank-1 terms u u^T of the
  // links that crossed an edge since: Woodbury's identity,
  // (A + U S U^T)^-1 b = y - Z (S + U^T Z)^-1 U^T y, y = A^-1 b, Z = A^-1 U.
  Eigen::MatrixXd U = Eigen::MatrixXd::Zero(n_, k);
  Eigen::VectorXd S(k);
  int c = 0;
  for (size_t q = 0; q < link_side_.size(); ++q) {
    if (link_side_[q] == factored[q]) continue;
    const bool added = link_side_[q] != 0;
    const Eigen::VectorXd& row = added ? link_row_[q] : factored_row_[q];
    const Term& t = terms_[link_term_[q]];
    for (size_t i = 0; i < t.dof.size(); ++i) U(t.dof[i], c) += row(static_cast<Eigen::Index>(i));
    S(c) = added ? 1.0 : -1.0;
    ++c;
  }
  const Eigen::MatrixXd Z = SolveFactored(U);
  Eigen::MatrixXd C = U.transpose() * Z;
  C.diagonal() += S;
  return y - Z * C.partialPivLu().solve(U.transpose() * y);
}

bool FrameSolver::Factorize() {
  if (bones_only_) {
    factor_->dense.compute(Hd_);
    return factor_->dense.info() == Eigen::Success;
  }
  factor_->sparse.factorize(H_);
  return factor_->sparse.info() == Eigen::Success;
}

Eigen::MatrixXd FrameSolver::SolveFactored(const Eigen::MatrixXd& b) const {
  if (bones_only_) return factor_->dense.solve(b);
  return factor_->sparse.solve(b);
}

}  // namespace respira::registration::internal
