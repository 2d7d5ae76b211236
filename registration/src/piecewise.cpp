// The piecewise stage: one Ceres problem per outer loop (piecewise.h).
#include "piecewise.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "respira/registration/correspondence.h"
#include "respira/sim/contact.h"

namespace respira::registration::internal {

namespace {

// Stiffness schedule of the deformation graphs (non-rigid ICP style): the
// smoothness weight is multiplied by these, stiff first.
constexpr double kSchedule[] = {100.0, 10.0, 1.0};
constexpr int kScheduleSteps = kFinalStiffnessStep + 1;
static_assert(sizeof(kSchedule) / sizeof(kSchedule[0]) == kScheduleSteps);

// A residual on an expression P (point_expr.h): the vector P (3), |P| - L
// outside the band [-band, band] (1), or n . P (1), divided by sigma. Measurements are folded into c.
struct ExprCost {
  enum Kind { kVector, kLength, kPlane };
  Kind kind = kVector;
  Eigen::Vector3d c = Eigen::Vector3d::Zero(), cs = Eigen::Vector3d::Zero();
  // Parameter blocks: ds (1), then one per rigid term (6), then one per node (3).
  std::vector<std::pair<double, Eigen::Vector3d>> rigid;  // (W, m)
  std::vector<double> node_w;                             // one parameter block each (3)
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double length = 0, band = 0;
  double inv_sigma = 1;

  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    const T g = T(1) + p[0][0];
    Eigen::Matrix<T, 3, 1> P = c.cast<T>() + g * cs.cast<T>();
    size_t k = 0;
    for (; k < rigid.size(); ++k) {
      const T* q = p[1 + k];
      const T m[3] = {T(rigid[k].second.x()), T(rigid[k].second.y()), T(rigid[k].second.z())};
      T out[3];
      ceres::AngleAxisRotatePoint(q, m, out);
      const T W(rigid[k].first);
      for (int a = 0; a < 3; ++a) P(a) += g * out[a] + W * q[3 + a];
    }
    for (size_t j = 0; j < node_w.size(); ++j) {
      const T* u = p[1 + k + j];
      for (int a = 0; a < 3; ++a) P(a) += T(node_w[j]) * u[a];
    }
    const T s(inv_sigma);
    switch (kind) {
      case kVector:
        for (int a = 0; a < 3; ++a) r[a] = s * P(a);
        break;
      case kLength: {  // dead zone: only the part of |len - L| beyond `band` costs
        using std::sqrt;
        const T e = sqrt(P.squaredNorm() + T(1e-30)) - T(length);
        r[0] = e > T(band) ? s * (e - T(band)) : (e < T(-band) ? s * (e + T(band)) : T(0) * e);
        break;
      }
      case kPlane:
        r[0] = s * (T(normal.x()) * P(0) + T(normal.y()) * P(1) + T(normal.z()) * P(2));
        break;
    }
    return true;
  }
};

void AddExpr(ceres::Problem* problem, const PointExpr& e, ExprCost::Kind kind, const Eigen::Vector3d& normal,
             double length, double band, double inv_sigma, ceres::LossFunction* loss, PiecewiseState* s) {
  auto* f = new ExprCost;
  f->kind = kind;
  f->c = e.c;
  f->cs = e.cs;
  f->normal = normal;
  f->length = length;
  f->band = band;
  f->inv_sigma = inv_sigma;
  auto* cost = new ceres::DynamicAutoDiffCostFunction<ExprCost, 8>(f);
  std::vector<double*> blocks;
  cost->AddParameterBlock(1);
  blocks.push_back(&s->ds);
  for (const RigidTerm& r : e.rigid) {
    if (r.W == 0 && r.m.squaredNorm() == 0) continue;
    f->rigid.emplace_back(r.W, r.m);
    cost->AddParameterBlock(6);
    blocks.push_back(&s->poses[6 * r.body]);
  }
  for (const NodeTerm& n : e.nodes) {
    if (n.w == 0) continue;
    f->node_w.push_back(n.w);
    cost->AddParameterBlock(3);
    blocks.push_back(&s->nodes[3 * n.node]);
  }
  cost->SetNumResiduals(kind == ExprCost::kVector ? 3 : 1);
  if (blocks.size() == 1 && e.cs.squaredNorm() == 0) {  // a constant: nothing to fit
    delete cost;
    return;
  }
  problem->AddResidualBlock(cost, loss, blocks);
}

// (u_i - u_j) / sigma, or u_i / sigma with one block.
struct DiffCost {
  double inv_sigma;
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = T(inv_sigma) * (a[k] - b[k]);
    return true;
  }
};
// (u - centre) / sigma.
struct PriorCost {
  double inv_sigma;
  Eigen::Vector3d centre;
  template <typename T>
  bool operator()(const T* a, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = T(inv_sigma) * (a[k] - T(centre(k)));
    return true;
  }
};
struct PosePriorCost {
  Eigen::Matrix<double, 6, 1> centre;
  double sigma_scale;
  template <typename T>
  bool operator()(const T* q, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = (q[k] - T(centre(k))) / T(sigma_scale * kPosePriorSigma_rad);
    for (int k = 3; k < 6; ++k) r[k] = (q[k] - T(centre(k))) / T(sigma_scale * kPosePriorSigma_m);
    return true;
  }
};
// Hinge: (R_a a) x (R_b b) = 0; b fixed when body b is the world.
struct AxisCost {
  Eigen::Vector3d a, b;
  template <typename T>
  bool operator()(const T* qa, const T* qb, T* r) const {
    const T av[3] = {T(a.x()), T(a.y()), T(a.z())}, bv[3] = {T(b.x()), T(b.y()), T(b.z())};
    T ra[3], rb[3];
    ceres::AngleAxisRotatePoint(qa, av, ra);
    ceres::AngleAxisRotatePoint(qb, bv, rb);
    r[0] = (ra[1] * rb[2] - ra[2] * rb[1]) / T(kAxisSigma_rad);
    r[1] = (ra[2] * rb[0] - ra[0] * rb[2]) / T(kAxisSigma_rad);
    r[2] = (ra[0] * rb[1] - ra[1] * rb[0]) / T(kAxisSigma_rad);
    return true;
  }
};
struct AxisWorldCost {
  Eigen::Vector3d a, b;
  template <typename T>
  bool operator()(const T* qa, T* r) const {
    const T av[3] = {T(a.x()), T(a.y()), T(a.z())};
    T ra[3];
    ceres::AngleAxisRotatePoint(qa, av, ra);
    r[0] = (ra[1] * T(b.z()) - ra[2] * T(b.y())) / T(kAxisSigma_rad);
    r[1] = (ra[2] * T(b.x()) - ra[0] * T(b.z())) / T(kAxisSigma_rad);
    r[2] = (ra[0] * T(b.y()) - ra[1] * T(b.x())) / T(kAxisSigma_rad);
    return true;
  }
};

}  // namespace

PointExpr FoldNodes(PointExpr e, const std::vector<double>& nodes) {
  for (const NodeTerm& n : e.nodes) e.c += n.w * Eigen::Vector3d(&nodes[3 * n.node]);
  e.nodes.clear();
  return e;
}

PointExpr AnchorExpr(const sim::Model<double>& model, const ModelExpressions& ex, int body,
                     const Eigen::Vector3d& anchor) {
  PointExpr e;
  e.c = ex.c0;
  if (body < 0) {
    e.cs = ex.similarity.Apply(anchor) - ex.c0;
    return e;
  }
  const auto& B = model.rigid_bodies[body];
  const Eigen::Vector3d world = B.centre_m + B.orientation * anchor;
  e.cs = ex.centre[body] - ex.c0;
  e.rigid.push_back({body, 1.0, ex.similarity.Apply(world) - ex.centre[body]});
  return e;
}

Eigen::Vector3d AxisSim(const sim::Model<double>& model, const ModelExpressions& ex, int body,
                        const Eigen::Vector3d& axis) {
  const Eigen::Vector3d w = body < 0 ? axis : Eigen::Vector3d(model.rigid_bodies[body].orientation * axis);
  return (ex.similarity.R * w).normalized();
}

double OutlierDistance(const RegistrationOptions& options) {
  return options.outlier_threshold_sigma * options.marker_sigma_m * std::sqrt(3.0);
}

PointExpr MarkerExpr(const PiecewiseData& d, size_t i) {
  const MarkerCorrespondence& m = d.markers[i];
  PointExpr e;
  for (int k = 0; k < 3; ++k)
    if (m.barycentric(k) != 0) AddScaled(d.ex.element[m.corners[k]], m.barycentric(k), &e);
  if (i < d.marker_offset.size()) e.cs += d.marker_offset[i];
  return e;
}

Eigen::Matrix3Xd EvaluateAll(const PiecewiseData& d, const PiecewiseState& s) {
  Eigen::Matrix3Xd x(3, d.ex.element.size());
  for (size_t e = 0; e < d.ex.element.size(); ++e)
    x.col(e) = Evaluate(d.ex.element[e], s.ds, s.poses, s.nodes);
  return x;
}

// Outliers, re-flagged from every valid marker against the current state x
// (3 by #elements); returns whether a flag changed. The residual is the one
// fitted: the 3D distance for labelled markers, the distance along the
// skin's normal for unlabelled ones (auto placement), whose closest point
// slides along the skin from loop to loop.
bool FlagOutliers(const PiecewiseData& d, const Eigen::Matrix3Xd& x,
                  const std::vector<Eigen::Vector3d>& measured, const std::vector<uint8_t>& valid,
                  const RegistrationOptions& options, PiecewiseState* s) {
  const size_t nm = d.markers.size();
  std::vector<double> dist;
  std::vector<double> all(nm, 0.0);
  for (size_t i = 0; i < nm; ++i) {
    if (!valid[i]) continue;
    const Eigen::Vector3d r = Evaluate(MarkerExpr(d, i), s->ds, s->poses, s->nodes) - measured[i];
    all[i] = r.norm();
    if (d.reestimate_markers) {
      const auto& c = d.markers[i].corners;
      const Eigen::Vector3d n = (x.col(c[1]) - x.col(c[0])).cross(x.col(c[2]) - x.col(c[0]));
      if (n.norm() > 0) all[i] = std::abs(n.normalized().dot(r));
    }
    if (!s->outlier[i]) dist.push_back(all[i]);
  }
  const double threshold = std::max(OutlierDistance(options), 3.0 * MedianAbsolute(dist));
  bool changed = false;
  for (size_t i = 0; i < nm; ++i) {
    const uint8_t o = valid[i] && all[i] > threshold;
    changed |= o != s->outlier[i];
    s->outlier[i] = o;
  }
  return changed;
}

double GraphEdgeInvSigma(const RegistrationOptions& options, int step, double edge_length_m) {
  const double stiff = std::sqrt(options.smoothness_weight * kSchedule[step]);
  return stiff / (0.1 * std::max(edge_length_m, 1e-3));
}

PiecewiseReport RunPiecewise(PiecewiseData* d, const std::vector<Eigen::Vector3d>& measured,
                             const std::vector<uint8_t>& valid, const RegistrationOptions& options,
                             int first_step, int max_outer, PiecewiseState* s) {
  const sim::Model<double>& model = *d->model;
  const ModelExpressions& ex = d->ex;
  PiecewiseReport rep;
  if (s->poses.size() != 6 * model.rigid_bodies.size()) s->poses.assign(6 * model.rigid_bodies.size(), 0.0);
  if (s->nodes.size() != 3 * static_cast<size_t>(ex.num_nodes)) s->nodes.assign(3 * ex.num_nodes, 0.0);
  const size_t nm = d->markers.size();
  if (s->outlier.size() != nm) s->outlier.assign(nm, 0);
  const double sigma = options.marker_sigma_m;
  const double scale = ex.similarity.scale;

  Eigen::Matrix3Xd x = EvaluateAll(*d, *s);
  std::vector<sim::SurfaceSearch> search(model.regions.size());
  std::vector<uint8_t> built(model.regions.size(), 0);
  auto surface_of = [&](int region) -> sim::SurfaceSearch& {
    if (!built[region]) {
      search[region].Build(x, model.regions[region].triangles);
      built[region] = 1;
    } else {
      search[region].Refit(x);
    }
    return search[region];
  };

  // A warm start (tracking: the previous frame's fit at the final
  // stiffness) is close enough to tell this frame's outliers at once, so
  // that the first solve does not follow them.
  if (first_step >= kScheduleSteps - 1) FlagOutliers(*d, x, measured, valid, options, s);
  for (int outer = 0; outer < max_outer; ++outer) {
    rep.iterations = outer + 1;
    const int step = std::min(first_step + outer, kScheduleSteps - 1);
    // Auto placement: markers to the closest point of the deformed region.
    if (d->reestimate_markers && d->marker_region >= 0) {
      sim::SurfaceSearch& ss = surface_of(d->marker_region);
      const auto& tri = model.regions[d->marker_region].triangles;
      for (size_t i = 0; i < nm; ++i) {
        if (!valid[i]) continue;
        const sim::ClosestFeature f = ss.Closest(
            measured[i] - (i < d->marker_offset.size() ? d->marker_offset[i] : Eigen::Vector3d::Zero()));
        if (f.triangle < 0) continue;
        for (int k = 0; k < 3; ++k) d->markers[i].corners[k] = tri(f.triangle, k);
        d->markers[i].barycentric = f.barycentric;
      }
    }
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    // Markers: labelled ones point to point; unlabelled ones (auto placement)
    // point to plane at their closest skin point, so that they do not drag the
    // skin along itself.
    for (size_t i = 0; i < nm; ++i) {
      if (!valid[i] || s->outlier[i]) continue;
      PointExpr e = d->bones_only ? FoldNodes(MarkerExpr(*d, i), s->nodes) : MarkerExpr(*d, i);
      if (d->bones_only && e.rigid.empty()) continue;  // on soft tissue only: held
      e.c -= measured[i];
      if (d->reestimate_markers) {
        const auto& c = d->markers[i].corners;
        Eigen::Vector3d n = (x.col(c[1]) - x.col(c[0])).cross(x.col(c[2]) - x.col(c[0]));
        if (!(n.norm() > 0)) continue;
        AddExpr(&problem, e, ExprCost::kPlane, n.normalized(), 0, 0, 1.0 / sigma,
                new ceres::HuberLoss(kHuber), s);
      } else {
        AddExpr(&problem, e, ExprCost::kVector, Eigen::Vector3d::Zero(), 0, 0, 1.0 / sigma,
                new ceres::HuberLoss(kHuber), s);
      }
    }
    // Surfaces: point to plane at the closest point of the deformed region.
    for (const auto& sf : d->surfaces) {
      sim::SurfaceSearch& ss = surface_of(sf.region);
      const auto& tri = model.regions[sf.region].triangles;
      std::vector<double> dist(sf.points.cols());
      std::vector<sim::ClosestFeature> feat(sf.points.cols());
      for (Eigen::Index p = 0; p < sf.points.cols(); ++p) {
        feat[p] = ss.Closest(sf.points.col(p));
        dist[p] = feat[p].distance_m;
      }
      const double trim = std::max(5.0 * options.surface_sigma_m, 3.0 * MedianAbsolute(dist));
      for (Eigen::Index p = 0; p < sf.points.cols(); ++p) {
        const sim::ClosestFeature& f = feat[p];
        if (f.triangle < 0 || !(dist[p] <= trim)) continue;
        const Eigen::Vector3d a = x.col(tri(f.triangle, 0)), b = x.col(tri(f.triangle, 1)),
                              c = x.col(tri(f.triangle, 2));
        Eigen::Vector3d n = (b - a).cross(c - a);
        if (!(n.norm() > 0)) continue;
        n.normalize();
        PointExpr e;
        for (int k = 0; k < 3; ++k)
          if (f.barycentric(k) != 0) AddScaled(ex.element[tri(f.triangle, k)], f.barycentric(k), &e);
        e.c -= sf.points.col(p);
        AddExpr(&problem, e, ExprCost::kPlane, n, 0, 0, 1.0 / options.surface_sigma_m,
                new ceres::HuberLoss(kHuber), s);
      }
    }
    // Joints (ball: anchors together; hinge: also the axes aligned).
    for (const sim::Joint& j : model.joints) {
      PointExpr e = AnchorExpr(model, ex, j.body_a, j.anchor_a_body_m);
      AddScaled(AnchorExpr(model, ex, j.body_b, j.anchor_b_body_m), -1.0, &e);
      AddExpr(&problem, e, ExprCost::kVector, Eigen::Vector3d::Zero(), 0, 0, 1.0 / kJointSigma_m, nullptr, s);
      if (j.type == sim::JointType::kHinge && j.body_a >= 0) {
        const Eigen::Vector3d a = AxisSim(model, ex, j.body_a, j.axis_a_body);
        const Eigen::Vector3d b = AxisSim(model, ex, j.body_b, j.axis_b_body);
        if (j.body_b >= 0) {
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AxisCost, 3, 6, 6>(new AxisCost{a, b}),
                                   nullptr, &s->poses[6 * j.body_a], &s->poses[6 * j.body_b]);
        } else {
          problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<AxisWorldCost, 3, 6>(new AxisWorldCost{a, b}), nullptr,
              &s->poses[6 * j.body_a]);
        }
      }
    }
    // Shared elements: the soft deformation agrees with the bone (not in
    // bones-only tracking, where the soft deformation is held).
    for (const auto& [e, soft] : ex.shared_soft) {
      if (d->bones_only) break;
      PointExpr diff = soft;
      AddScaled(ex.element[e], -1.0, &diff);
      AddExpr(&problem, diff, ExprCost::kVector, Eigen::Vector3d::Zero(), 0, 0, 1.0 / kJointSigma_m, nullptr,
              s);
    }
    // Elastic links: a length change beyond link_stretch_max of the scaled
    // rest length (at least kLinkBand_m) costs; inside, links are free.
    for (const auto& L : model.links) {
      PointExpr e = ex.element[L.element];
      for (int k = 0; k < 3; ++k)
        if (L.barycentric(k) != 0) AddScaled(ex.element[L.corners[k]], -L.barycentric(k), &e);
      if (d->bones_only) e = FoldNodes(std::move(e), s->nodes);
      if (d->bones_only && e.rigid.empty()) continue;  // soft to soft: held
      const double L0 = scale * L.rest_length_m;
      AddExpr(&problem, e, ExprCost::kLength, Eigen::Vector3d::Zero(), L0,
              std::max(kLinkBand_m, options.link_stretch_max * L0), 1.0 / kJointSigma_m, nullptr, s);
    }
    // Graph smoothness (stiffness schedule) and priors.
    for (size_t g = 0; g < ex.graphs.size() && !d->bones_only; ++g) {
      const Graph& G = ex.graphs[g];
      for (const auto& [i, j] : G.edges) {
        const double inv = GraphEdgeInvSigma(options, step, (G.nodes.col(i) - G.nodes.col(j)).norm());
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<DiffCost, 3, 3, 3>(new DiffCost{inv}),
                                 nullptr, &s->nodes[3 * (G.first_node + i)],
                                 &s->nodes[3 * (G.first_node + j)]);
      }
      const double prior = g == 0 ? kSoftPriorSigma_m : options.layer_correction_sigma_m;
      for (Eigen::Index j = 0; j < G.nodes.cols(); ++j) {
        const size_t k = 3 * (G.first_node + j);
        const Eigen::Vector3d centre =
            d->prior.nodes.empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(&d->prior.nodes[k]);
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<PriorCost, 3, 3>(new PriorCost{1.0 / prior, centre}), nullptr,
            &s->nodes[k]);
      }
    }
    for (size_t b = 0; b < model.rigid_bodies.size(); ++b) {
      Eigen::Matrix<double, 6, 1> centre = Eigen::Matrix<double, 6, 1>::Zero();
      if (!d->prior.poses.empty())
        centre = Eigen::Map<const Eigen::Matrix<double, 6, 1>>(&d->prior.poses[6 * b]);
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PosePriorCost, 6, 6>(
                                   new PosePriorCost{centre, d->pose_prior_scale}),
                               nullptr, &s->poses[6 * b]);
    }

    if (!d->fit_scale && problem.HasParameterBlock(&s->ds)) problem.SetParameterBlockConstant(&s->ds);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    so.max_num_iterations = options.max_solver_iterations;
    so.num_threads = options.threads;
    so.function_tolerance = 1e-10;
    so.parameter_tolerance = 1e-10;
    so.gradient_tolerance = 1e-12;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    rep.solver_iterations += static_cast<int>(summary.iterations.size());
    if (summary.termination_type == ceres::FAILURE || summary.termination_type == ceres::USER_FAILURE) {
      rep.termination_type = "failure";
      rep.message = "Ceres: " + summary.message;
      return rep;
    }
    const Eigen::Matrix3Xd x_new = EvaluateAll(*d, *s);
    const double change = std::sqrt((x_new - x).colwise().squaredNorm().mean());  // RMS over elements
    x = x_new;
    const bool flags_changed = FlagOutliers(*d, x, measured, valid, options, s);
    const bool schedule_done = first_step + outer >= kScheduleSteps - 1;
    if (schedule_done && !flags_changed && change < options.outer_tolerance_m &&
        summary.termination_type == ceres::CONVERGENCE) {
      rep.termination_type = "converged";
      rep.message = "the model moved less than the tolerance in the last outer loop";
      return rep;
    }
  }
  rep.termination_type = "no_convergence";
  rep.message = "max_piecewise_iterations reached";
  return rep;
}

}  // namespace respira::registration::internal
