// Register and Track: the stages in order (registration.h).
#include "respira/registration/registration.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numeric>

#include "piecewise.h"
#include "point_expr.h"
#include "track_solver.h"
#include "respira/registration/correspondence.h"
#include "respira/registration/icp.h"
#include "respira/registration/transform_estimation.h"
#include "respira/sim/contact.h"

namespace respira::registration {

namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string Fmt(const char* f, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}

// Area-weighted unit vertex normals of a region (3 by #elements; zero for
// elements not on it).
Eigen::Matrix3Xd RegionVertexNormals(const sim::Model<double>& m, int region, const Eigen::Matrix3Xd& x) {
  Eigen::Matrix3Xd n = Eigen::Matrix3Xd::Zero(3, x.cols());
  const auto& T = m.regions[region].triangles;
  for (Eigen::Index f = 0; f < T.rows(); ++f) {
    const Eigen::Vector3d a = x.col(T(f, 0)), b = x.col(T(f, 1)), c = x.col(T(f, 2));
    const Eigen::Vector3d fn = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) n.col(T(f, k)) += fn;
  }
  for (Eigen::Index e = 0; e < n.cols(); ++e)
    if (n.col(e).norm() > 0) n.col(e).normalize();
  return n;
}

std::vector<int> RegionVertices(const sim::Model<double>& m, int region) {
  std::vector<int> v;
  const auto& T = m.regions[region].triangles;
  for (Eigen::Index f = 0; f < T.rows(); ++f)
    for (int k = 0; k < 3; ++k) v.push_back(T(f, k));
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

// Checks the problem; returns an empty string when usable.
std::string CheckProblem(const RegistrationProblem& p) {
  if (!p.model) return "no model";
  const sim::Model<double>& m = *p.model;
  const int nr = static_cast<int>(m.regions.size());
  const sim::Index ne = m.num_elements();
  for (size_t i = 0; i < p.markers.size(); ++i) {
    const MarkerCorrespondence& c = p.markers[i];
    const std::string who = "marker " + std::to_string(i) + " (" + c.label + ")";
    if (c.region < 0 || c.region >= nr)
      return who + ": region index " + std::to_string(c.region) + " out of range";
    for (sim::Index e : c.corners)
      if (e < 0 || e >= ne) return who + ": element index " + std::to_string(e) + " out of range";
    if (!c.barycentric.allFinite() || std::abs(c.barycentric.sum() - 1.0) > 1e-6 ||
        c.barycentric.minCoeff() < -1e-9)
      return who + ": barycentric coordinates must be >= 0 and sum to 1";
  }
  if (!p.markers.empty()) {
    if (p.reference.measured_m.size() != p.markers.size())
      return "reference frame: " + std::to_string(p.reference.measured_m.size()) + " measurements for " +
             std::to_string(p.markers.size()) + " markers";
    if (!p.reference.valid.empty() && p.reference.valid.size() != p.markers.size())
      return "reference frame: valid has the wrong size";
  }
  for (size_t s = 0; s < p.surfaces.size(); ++s) {
    const SurfaceTarget& t = p.surfaces[s];
    const std::string who = "surface " + std::to_string(s) + " (" + t.name + ")";
    if (t.region < 0 || t.region >= nr) return who + ": region index out of range";
    if (m.regions[t.region].triangles.rows() == 0) return who + ": model region has no triangles";
    if (t.V.rows() < 6) return who + ": fewer than 6 points";
    if (!t.V.allFinite()) return who + ": non-finite coordinates";
    if (t.F.size() > 0 && (t.F.minCoeff() < 0 || t.F.maxCoeff() >= t.V.rows()))
      return who + ": face index out of range";
  }
  return "";
}

// Usable markers of a frame: valid flag and finite coordinates.
std::vector<uint8_t> UsableMarkers(const MarkerFrame& f, size_t n) {
  std::vector<uint8_t> u(n, 0);
  for (size_t i = 0; i < n && i < f.measured_m.size(); ++i)
    u[i] = (f.valid.empty() || f.valid[i]) && f.measured_m[i].allFinite();
  return u;
}

// Stage 1, labelled: trimmed Umeyama. Rejects 3D residuals above
// max(OutlierDistance, 3 * robust scale) and re-estimates
// until the inlier set repeats.
bool SimilarityLabelled(const Eigen::Matrix3Xd& model_pts, const Eigen::Matrix3Xd& meas,
                        const std::vector<uint8_t>& use, const RegistrationOptions& o, Similarity* S,
                        StageReport* st) {
  const Eigen::Index n = model_pts.cols();
  Eigen::VectorXd w(n);
  for (Eigen::Index i = 0; i < n; ++i) w(i) = use[i] ? 1.0 : 0.0;
  std::vector<Eigen::VectorXd> seen;  // inlier sets met so far: a repeat (a cycle) ends the loop
  for (int it = 1; it <= o.max_trim_iterations; ++it) {
    st->iterations = it;
    bool ok = false;
    *S = EstimateSimilarityUmeyama(model_pts, meas, w, o.fit_similarity, &ok);
    if (!ok) {
      st->termination_type = "failure";
      st->message = "fewer than 3 usable, non-collinear markers";
      return false;
    }
    std::vector<double> d, inl;
    for (Eigen::Index i = 0; i < n; ++i) {
      d.push_back(use[i] ? (S->Apply(model_pts.col(i)) - meas.col(i)).norm() : NAN);
      if (use[i] && w(i) > 0) inl.push_back(d.back());
    }
    const double thr = std::max(internal::OutlierDistance(o), 3.0 * MedianAbsolute(inl));
    Eigen::VectorXd w2(n);
    for (Eigen::Index i = 0; i < n; ++i) w2(i) = use[i] && d[i] <= thr ? 1.0 : 0.0;
    if (w2.sum() < 3) w2 = w;  // never trim below the minimum
    seen.push_back(w);
    if (std::find(seen.begin(), seen.end(), w2) != seen.end()) {
      st->termination_type = "converged";
      st->message = "inlier set repeated";
      return true;
    }
    w = w2;
  }
  st->termination_type = "no_convergence";
  st->message = "max_trim_iterations reached";
  return true;
}

// Rotations about the principal axes that keep the frame right-handed.
std::vector<Eigen::Matrix3d> AxisFlips() {
  std::vector<Eigen::Matrix3d> f;
  f.push_back(Eigen::Matrix3d::Identity());
  f.push_back(Eigen::Vector3d(1, -1, -1).asDiagonal());
  f.push_back(Eigen::Vector3d(-1, 1, -1).asDiagonal());
  f.push_back(Eigen::Vector3d(-1, -1, 1).asDiagonal());
  return f;
}

// Stage 1, unlabelled: candidates (identity; centroids + principal axes with
// the flips near the identity), each refined by point-to-plane ICP with scale; the one with the
// most inliers and then the lowest RMS wins.
bool SimilarityUnlabelled(const std::vector<Eigen::Vector3d>& pts, const Eigen::Matrix3Xd& skin,
                          const Eigen::Matrix3Xd& skin_normals, const RegistrationOptions& o, Similarity* S,
                          StageReport* st) {
  Eigen::Matrix3Xd src(3, pts.size());  // the model is the source: measured -> model then inverted
  for (size_t i = 0; i < pts.size(); ++i) src.col(i) = pts[i];
  PointIndex index(skin);
  IcpOptions io;
  io.with_scale = o.fit_similarity;
  io.max_iterations = o.max_icp_iterations;
  io.rotation_tolerance_rad = o.rotation_tolerance_rad;
  io.translation_tolerance_m = o.translation_tolerance_m;
  io.max_distance_m = o.icp_max_distance_m;
  auto pca = [](const Eigen::Matrix3Xd& P, Eigen::Vector3d* mu, Eigen::Matrix3d* axes) {
    *mu = P.rowwise().mean();
    const Eigen::Matrix3Xd C = P.colwise() - *mu;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C * C.transpose());
    *axes = es.eigenvectors();
    if (axes->determinant() < 0) axes->col(0) = -axes->col(0);
  };
  Eigen::Vector3d mu_d, mu_m;
  Eigen::Matrix3d A_d, A_m;
  pca(src, &mu_d, &A_d);
  pca(skin, &mu_m, &A_m);
  std::vector<Similarity> starts(1);  // identity
  // The trunk is nearly symmetric front to back, so a flip can fit partial
  // (front) data as well as the truth: only the flips within 60 degrees of
  // the identity are tried (the subject's axes roughly the model's RAS axes;
  // the capture range is 30 degrees).
  for (const Eigen::Matrix3d& F : AxisFlips()) {
    Similarity c;
    c.R = A_m * F * A_d.transpose();
    c.t = mu_m - c.R * mu_d;
    if (RotationAngle(c.R) <= M_PI / 3) starts.push_back(c);
  }
  bool found = false;
  IcpSummary best;
  Similarity best_T;
  int total = 0;
  for (const Similarity& start : starts) {
    Similarity T = start;
    const IcpSummary s = AlignPointToPlane(src, index, skin_normals, io, &T);
    total += s.iterations;
    if (s.termination_type == "failure") continue;
    const bool better =
        !found || s.inliers > best.inliers + static_cast<int>(0.02 * src.cols()) ||
        (s.inliers >= best.inliers - static_cast<int>(0.02 * src.cols()) && s.rms_m < best.rms_m);
    if (better) {
      found = true;
      best = s;
      best_T = T;
    }
  }
  st->iterations = total;
  if (!found) {
    st->termination_type = "failure";
    st->message = "ICP failed from every start";
    return false;
  }
  // Invert measured -> model into model -> subject.
  S->scale = 1.0 / best_T.scale;
  S->R = best_T.R.transpose();
  S->t = -S->scale * (S->R * best_T.t);
  st->termination_type = best.termination_type;
  st->message = "point-to-plane ICP from " + std::to_string(starts.size()) + " starts; " + best.message;
  return true;
}

}  // namespace

namespace {

void FillResult(const RegistrationProblem& p, internal::PiecewiseData& d, const internal::PiecewiseState& s,
                const std::vector<Eigen::Vector3d>& measured, const std::vector<uint8_t>& use,
                const std::vector<Eigen::Matrix4d>& surface_alignment, RegistrationResult* r, StageReport* st,
                bool surface_distances = true, internal::FrameSolver* solver = nullptr) {
  const sim::Model<double>& m = *p.model;
  const Similarity& S = d.ex.similarity;
  // The similarity refined by the piecewise stage's scale about c0.
  const double g = 1 + s.ds;
  const Eigen::Vector3d c0 = d.ex.c0;
  Similarity Sr = S;
  Sr.scale = g * S.scale;
  Sr.t = c0 + g * (S.t - c0);
  r->similarity = Sr.ToMatrix();
  r->scale = Sr.scale;
  if (solver) {  // tracking: its flat copy of the expressions
    solver->Positions(s, &r->x_subject);
  } else {
    r->x_subject = internal::EvaluateAll(d, s);
  }
  r->rigid_pose.resize(m.rigid_bodies.size());
  for (size_t b = 0; b < m.rigid_bodies.size(); ++b) {
    const double* q = s.poses.empty() ? nullptr : &s.poses[6 * b];
    Eigen::Matrix3d Rb = Eigen::Matrix3d::Identity();
    Eigen::Vector3d tb = Eigen::Vector3d::Zero();
    if (q) {
      const Eigen::Vector3d w(q[0], q[1], q[2]);
      if (w.norm() > 0) Rb = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
      tb = Eigen::Vector3d(q[3], q[4], q[5]);
    }
    const Eigen::Vector3d c = d.ex.centre[b];
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    M.topLeftCorner<3, 3>() = g * S.scale * Rb * S.R;
    M.topRightCorner<3, 1>() = g * (Rb * (S.t - c)) + c0 + g * (c - c0) + tb;
    r->rigid_pose[b] = M;
  }
  r->deformation_m = Eigen::Map<const Eigen::Matrix3Xd>(s.nodes.data(), 3, s.nodes.size() / 3);
  const size_t nm = d.markers.size();
  r->marker_residual_m.assign(nm, Eigen::Vector3d::Constant(NAN));
  r->marker_outlier.assign(nm, 0);
  std::vector<double> inl;
  std::vector<std::vector<double>> per_region(m.regions.size());
  for (size_t i = 0; i < nm; ++i) {
    if (!use[i]) continue;
    const Eigen::Vector3d res =
        measured[i] - internal::Evaluate(internal::MarkerExpr(d, i), s.ds, s.poses, s.nodes);
    r->marker_residual_m[i] = res;
    r->marker_outlier[i] = i < s.outlier.size() ? s.outlier[i] : 0;
    if (!r->marker_outlier[i]) {
      inl.push_back(res.norm());
      per_region[d.markers[i].region].push_back(res.norm());
    }
  }
  st->markers = ComputeResidualStats(inl);
  st->per_region.clear();
  for (size_t g = 0; g < m.regions.size(); ++g)
    if (!per_region[g].empty())
      st->per_region.emplace_back(m.regions[g].name, ComputeResidualStats(per_region[g]));
  // Surfaces: measured -> model distances, Hausdorff both ways.
  r->surface_alignment = surface_alignment;
  r->surface_distance.assign(surface_distances ? p.surfaces.size() : 0, {});
  st->per_surface.clear();
  for (size_t k = 0; k < r->surface_distance.size(); ++k) {
    const SurfaceTarget& t = p.surfaces[k];
    sim::SurfaceSearch ss;
    ss.Build(r->x_subject, m.regions[t.region].triangles);
    const Eigen::Matrix4d& A = surface_alignment[k];
    Eigen::Matrix3Xd pts(3, t.V.rows());
    for (Eigen::Index v = 0; v < t.V.rows(); ++v)
      pts.col(v) = A.topLeftCorner<3, 3>() * t.V.row(v).transpose() + A.topRightCorner<3, 1>();
    auto& sd = r->surface_distance[k];
    sd.measured_to_model_m.resize(pts.cols());
    double h = 0;
    for (Eigen::Index v = 0; v < pts.cols(); ++v) {
      sd.measured_to_model_m[v] = ss.Closest(pts.col(v)).distance_m;
      h = std::max(h, sd.measured_to_model_m[v]);
    }
    sd.stats = ComputeResidualStats(sd.measured_to_model_m);
    // Model -> measured: the region's vertices to the measured points (or surface).
    const std::vector<int> verts = RegionVertices(m, t.region);
    if (t.F.rows() > 0) {
      sim::Triangles F(t.F.rows(), 3);
      for (Eigen::Index f = 0; f < t.F.rows(); ++f)
        for (int c = 0; c < 3; ++c) F(f, c) = t.F(f, c);
      sim::SurfaceSearch ts;
      ts.Build(sim::Matrix3X<double>(pts), F);
      for (int v : verts) h = std::max(h, ts.Closest(r->x_subject.col(v)).distance_m);
    } else {
      PointIndex ti(pts);
      for (int v : verts) {
        double d2;
        ti.Nearest(r->x_subject.col(v), &d2);
        h = std::max(h, std::sqrt(d2));
      }
    }
    sd.hausdorff_m = h;
    st->per_surface.emplace_back(t.name, sd.stats);
  }
}

// The worst of two termination types.
std::string Worse(const std::string& a, const std::string& b) {
  auto rank = [](const std::string& t) {
    if (t == "failure") return 3;
    if (t == "no_convergence") return 2;
    if (t == "poor_fit") return 1;
    return 0;
  };
  return rank(b) > rank(a) ? b : a;
}

// Consistency bounds and the marker fit bar; downgrades *st.
void CheckBounds(const sim::Model<double>& m, const RegistrationResult& r, const RegistrationOptions& o,
                 StageReport* st, std::vector<std::string>* warnings) {
  if (st->markers.count > 0 && st->markers.rms_m > o.poor_fit_sigma * o.marker_sigma_m) {
    st->termination_type = Worse(st->termination_type, "poor_fit");
    st->message += Fmt("; inlier marker RMS %.2f mm above %.1f sigma (%.2f mm)", 1e3 * st->markers.rms_m,
                       o.poor_fit_sigma, 1e3 * o.poor_fit_sigma * o.marker_sigma_m);
  }
  const double worst_gap = MaxJointGap(m, r);
  if (worst_gap > o.joint_gap_max_m) {
    st->termination_type = Worse(st->termination_type, "poor_fit");
    st->message +=
        Fmt("; a joint is open by %.2f mm (bound %.2f mm)", 1e3 * worst_gap, 1e3 * o.joint_gap_max_m);
  }
  int stretched = 0;
  double worst = 0;
  for (const auto& L : m.links) {
    Eigen::Vector3d q = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) q += L.barycentric(k) * r.x_subject.col(L.corners[k]);
    const double len = (r.x_subject.col(L.element) - q).norm(), L0 = r.scale * L.rest_length_m;
    const double strain = L0 > 0 ? std::abs(len - L0) / L0 : 0.0;
    worst = std::max(worst, strain);
    if (strain > o.link_stretch_max) ++stretched;
  }
  if (stretched > 0)
    warnings->push_back(
        std::to_string(stretched) + " elastic links beyond " +
        Fmt("%.0f%% of their scaled rest length (worst %.0f%%)", 100 * o.link_stretch_max, 100 * worst));
}

}  // namespace

namespace {

// Register, keeping the piecewise data and state for Track.
RegistrationSummary RegisterInternal(const RegistrationProblem& problem, const RegistrationOptions& options,
                                     RegistrationResult* result, internal::PiecewiseData* d_out,
                                     internal::PiecewiseState* s_out) {
  const auto t_start = Clock::now();
  RegistrationSummary summary;
  std::string error;
  if (!options.IsValid(&error)) {
    summary.message = "invalid options: " + error;
    return summary;
  }
  if (!result) {
    summary.message = "no result";
    return summary;
  }
  error = CheckProblem(problem);
  if (!error.empty()) {
    summary.message = error;
    return summary;
  }
  const sim::Model<double>& m = *problem.model;
  result->x_subject = m.x;
  const bool labelled = !problem.markers.empty();
  const int skin = problem.unlabelled_region >= 0 ? problem.unlabelled_region : m.FindRegion("skin");

  // ---- stage 1: similarity
  StageReport st1;
  st1.name = "similarity";
  auto t0 = Clock::now();
  Similarity S;
  std::vector<MarkerCorrespondence> markers = problem.markers;
  std::vector<Eigen::Vector3d> measured = problem.reference.measured_m;
  std::vector<uint8_t> use;
  std::vector<Eigen::Vector3d> offset_rest;  // marker radius along the rest normal
  auto offsets = [&](const std::vector<MarkerCorrespondence>& mk) {
    offset_rest.assign(mk.size(), Eigen::Vector3d::Zero());
    if (options.marker_radius_m == 0) return;
    std::vector<Eigen::Matrix3Xd> normals(m.regions.size());
    for (size_t i = 0; i < mk.size(); ++i) {
      if (normals[mk[i].region].cols() == 0)
        normals[mk[i].region] = RegionVertexNormals(m, mk[i].region, m.x);
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) n += mk[i].barycentric(k) * normals[mk[i].region].col(mk[i].corners[k]);
      if (n.norm() > 0) offset_rest[i] = options.marker_radius_m * n.normalized();
    }
  };
  bool ok;
  if (labelled) {
    use = UsableMarkers(problem.reference, markers.size());
    const int usable = std::accumulate(use.begin(), use.end(), 0);
    if (usable < 3) {
      summary.message = "fewer than 3 usable markers in the reference frame (" + std::to_string(usable) + ")";
      return summary;
    }
    offsets(markers);
    Eigen::Matrix3Xd mp(3, markers.size()), ms(3, markers.size());
    for (size_t i = 0; i < markers.size(); ++i) {
      Eigen::Vector3d p = offset_rest[i];
      for (int k = 0; k < 3; ++k) p += markers[i].barycentric(k) * m.x.col(markers[i].corners[k]);
      mp.col(i) = p;
      ms.col(i) = use[i] ? measured[i] : Eigen::Vector3d::Zero();
    }
    if (options.fit_similarity) {
      ok = SimilarityLabelled(mp, ms, use, options, &S, &st1);
    } else {
      ok = true;
      st1.termination_type = "skipped";
    }
  } else {
    if (problem.unlabelled_points_m.size() < 6 || skin < 0) {
      summary.message = skin < 0 ? "auto placement: the model has no region named skin"
                                 : "auto placement: fewer than 6 unlabelled points";
      return summary;
    }
    const std::vector<int> verts = RegionVertices(m, skin);
    const Eigen::Matrix3Xd vn = RegionVertexNormals(m, skin, m.x);
    Eigen::Matrix3Xd P(3, verts.size()), N(3, verts.size());
    for (size_t i = 0; i < verts.size(); ++i) {
      P.col(i) = m.x.col(verts[i]);
      N.col(i) = vn.col(verts[i]);
    }
    ok = SimilarityUnlabelled(problem.unlabelled_points_m, P, N, options, &S, &st1);
    // Correspondences: the closest point of the skin under the similarity.
    if (ok) {
      sim::SurfaceSearch ss;
      Eigen::Matrix3Xd xs(3, m.num_elements());
      for (Eigen::Index e = 0; e < xs.cols(); ++e) xs.col(e) = S.Apply(m.x.col(e));
      ss.Build(sim::Matrix3X<double>(xs), m.regions[skin].triangles);
      measured = problem.unlabelled_points_m;
      for (size_t i = 0; i < measured.size(); ++i) {
        const sim::ClosestFeature f = ss.Closest(measured[i]);
        MarkerCorrespondence c;
        c.label = "auto_" + std::to_string(i);
        c.region = skin;
        for (int k = 0; k < 3; ++k) c.corners[k] = m.regions[skin].triangles(f.triangle, k);
        c.barycentric = f.barycentric;
        markers.push_back(c);
      }
      use.assign(markers.size(), 1);
      for (size_t i = 0; i < measured.size(); ++i) use[i] = measured[i].allFinite();
      offsets(markers);
    }
  }
  st1.time_s = Seconds(t0);
  if (ok && (S.scale < options.min_scale || S.scale > options.max_scale)) {
    st1.termination_type = "failure";
    st1.message =
        Fmt("fitted scale %.4g outside [%.3g, %.3g]: are the data in another unit than the model "
            "(millimetres read as metres, or the reverse)?",
            S.scale, options.min_scale, options.max_scale);
    ok = false;
  }
  internal::PiecewiseData& d = *d_out;
  d.model = &m;
  d.markers = markers;
  d.reestimate_markers = !labelled;
  d.marker_region = skin;
  internal::PiecewiseState& s = *s_out;
  std::vector<Eigen::Matrix4d> alignment(problem.surfaces.size(), Eigen::Matrix4d::Identity());
  auto build = [&]() {
    d.ex = internal::BuildExpressions(m, S, options.graph_spacing_m);
    d.marker_offset.resize(offset_rest.size());
    // The marker radius is a physical length in the subject frame: rotated, not scaled.
    for (size_t i = 0; i < offset_rest.size(); ++i) d.marker_offset[i] = S.R * offset_rest[i];
  };
  if (!ok) {
    summary.termination_type = "failure";
    summary.message = "similarity: " + st1.message;
    summary.stages.push_back(st1);
    summary.total_time_s = Seconds(t_start);
    return summary;
  }
  build();
  s.poses.assign(6 * m.rigid_bodies.size(), 0.0);
  s.nodes.assign(3 * static_cast<size_t>(d.ex.num_nodes), 0.0);
  s.outlier.assign(markers.size(), 0);
  FillResult(problem, d, s, measured, use, alignment, result, &st1);
  summary.stages.push_back(st1);
  summary.termination_type = st1.termination_type == "skipped" ? "converged" : st1.termination_type;

  // ---- stage 2: rigid pre-alignment of the surfaces
  if (!problem.surfaces.empty()) {
    StageReport st2;
    st2.name = "surface_alignment";
    t0 = Clock::now();
    st2.termination_type = "skipped";
    for (size_t k = 0; k < problem.surfaces.size(); ++k) {
      const SurfaceTarget& t = problem.surfaces[k];
      if (!t.align_rigidly_first) continue;
      const std::vector<int> verts = RegionVertices(m, t.region);
      const Eigen::Matrix3Xd vn = RegionVertexNormals(m, t.region, d.ex.x_sim);
      Eigen::Matrix3Xd P(3, verts.size()), N(3, verts.size());
      for (size_t i = 0; i < verts.size(); ++i) {
        P.col(i) = d.ex.x_sim.col(verts[i]);
        N.col(i) = vn.col(verts[i]);
      }
      PointIndex index(P);
      IcpOptions io;
      io.max_iterations = options.max_icp_iterations;
      io.rotation_tolerance_rad = options.rotation_tolerance_rad;
      io.translation_tolerance_m = options.translation_tolerance_m;
      io.max_distance_m = options.icp_max_distance_m;
      Similarity T;
      const IcpSummary is = AlignPointToPlane(Eigen::Matrix3Xd(t.V.transpose()), index, N, io, &T);
      st2.iterations += is.iterations;
      st2.termination_type = st2.termination_type == "skipped"
                                 ? is.termination_type
                                 : Worse(st2.termination_type, is.termination_type);
      st2.message +=
          t.name + ": " + is.termination_type + (is.message.empty() ? "" : " (" + is.message + ")") + "; ";
      if (is.termination_type != "failure") alignment[k] = T.ToMatrix();
    }
    st2.time_s = Seconds(t0);
    if (st2.termination_type != "skipped")
      summary.termination_type = Worse(summary.termination_type, st2.termination_type);
    summary.stages.push_back(st2);
  }
  for (size_t k = 0; k < problem.surfaces.size(); ++k) {
    const SurfaceTarget& t = problem.surfaces[k];
    internal::PiecewiseData::Surface sf;
    sf.target = static_cast<int>(k);
    sf.region = t.region;
    const Eigen::Index n = t.V.rows();
    const Eigen::Index stride =
        std::max<Eigen::Index>(1, static_cast<Eigen::Index>(std::ceil(n / options.max_surface_points)));
    sf.points.resize(3, (n + stride - 1) / stride);
    for (Eigen::Index v = 0, j = 0; v < n; v += stride, ++j)
      sf.points.col(j) =
          alignment[k].topLeftCorner<3, 3>() * t.V.row(v).transpose() + alignment[k].topRightCorner<3, 1>();
    d.surfaces.push_back(std::move(sf));
  }

  // ---- stage 3: piecewise
  if (options.piecewise) {
    StageReport st3;
    st3.name = "piecewise";
    t0 = Clock::now();
    const internal::PiecewiseReport pr =
        internal::RunPiecewise(&d, measured, use, options, 0, options.max_piecewise_iterations, &s);
    st3.iterations = pr.iterations;
    st3.termination_type = pr.termination_type;
    st3.message = pr.message + " (" + std::to_string(pr.solver_iterations) + " solver iterations)";
    FillResult(problem, d, s, measured, use, alignment, result, &st3);
    CheckBounds(m, *result, options, &st3, &summary.warnings);
    st3.time_s = Seconds(t0);
    summary.termination_type = Worse(summary.termination_type, st3.termination_type);
    summary.stages.push_back(st3);
  } else {
    CheckBounds(m, *result, options, &summary.stages.front(), &summary.warnings);
    summary.termination_type = Worse(summary.termination_type, summary.stages.front().termination_type);
  }
  int outliers = 0;
  for (uint8_t o : result->marker_outlier) outliers += o;
  summary.message = summary.stages.back().name + ": " + summary.stages.back().message;
  if (outliers) summary.message += "; " + std::to_string(outliers) + " markers flagged as outliers";
  summary.total_time_s = Seconds(t_start);
  return summary;
}

}  // namespace

RegistrationSummary Register(const RegistrationProblem& problem, const RegistrationOptions& options,
                             RegistrationResult* result) {
  internal::PiecewiseData d;
  internal::PiecewiseState s;
  return RegisterInternal(problem, options, result, &d, &s);
}

// Tracking budget per frame (outer loops, Ceres iterations per loop): the
// previous frame is a close start.
constexpr int kTrackOuterLoops = 4;
constexpr int kTrackSolverIterations = 15;
// The bones' pose priors, centred on the reference frame's fit, are this much
// tighter while tracking (0.05 rad, 12.5 mm): a rib left with one marker in a
// frame (the others missing or outliers) has a rotation the data do not fix,
// which the similarity-centred 0.2 rad prior let drift by 13 mm.
constexpr double kTrackPosePriorScale = 0.25;

RegistrationSummary Track(const RegistrationProblem& problem, const std::vector<MarkerFrame>& frames,
                          const RegistrationOptions& options, std::vector<RegistrationResult>* per_frame) {
  const auto t_start = Clock::now();
  if (!per_frame) {
    RegistrationSummary summary;
    summary.message = "no per_frame output";
    return summary;
  }
  per_frame->clear();
  internal::PiecewiseData d;
  internal::PiecewiseState s;
  RegistrationResult ref;
  RegistrationSummary summary = RegisterInternal(problem, options, &ref, &d, &s);
  if (summary.termination_type == "failure") return summary;
  if (problem.markers.empty()) {
    summary.termination_type = "failure";
    summary.message = "tracking needs labelled markers";
    return summary;
  }
  StageReport st;
  st.name = "tracking";
  st.termination_type = "converged";
  const auto t0 = Clock::now();
  const std::vector<Eigen::Matrix4d> alignment = ref.surface_alignment;
  // Frames after the reference: markers only (surfaces belong to the reference).
  d.surfaces.clear();
  d.fit_scale = false;  // bones keep their size: breathing is not a change of scale
  d.prior = s;
  d.pose_prior_scale = kTrackPosePriorScale;
  d.bones_only = options.track_bones_only;
  RegistrationOptions track_options = options;
  track_options.max_solver_iterations = std::min(options.max_solver_iterations, kTrackSolverIterations);
  const int max_outer = std::min(kTrackOuterLoops, options.max_piecewise_iterations);
  // The fast path's layout and symbolic factorisation, once for all frames.
  std::unique_ptr<internal::FrameSolver> solver;
  if (!options.track_with_ceres) solver = std::make_unique<internal::FrameSolver>(d, track_options, s);
  double worst_rms = 0;
  long solver_steps = 0, factorizations = 0;  // summed over the frames
  for (size_t f = 0; f < frames.size(); ++f) {
    const MarkerFrame& frame = frames[f];
    RegistrationResult r;
    if (frame.measured_m.size() != problem.markers.size()) {
      st.termination_type = "failure";
      st.message = "frame " + std::to_string(f) + ": wrong number of markers";
      break;
    }
    const std::vector<uint8_t> use = UsableMarkers(frame, problem.markers.size());
    if (std::accumulate(use.begin(), use.end(), 0) < 3) {
      summary.warnings.push_back("frame " + std::to_string(f) +
                                 ": fewer than 3 usable markers, previous pose kept");
    } else {
      // From the previous frame at the final stiffness (a frame that does
      // not change is then converged in one loop); at most kTrackOuterLoops.
      const internal::PiecewiseReport pr =
          solver ? solver->Solve(frame.measured_m, use, max_outer, &s)
                 : internal::RunPiecewise(&d, frame.measured_m, use, track_options,
                                          internal::kFinalStiffnessStep, max_outer, &s);
      st.iterations += pr.iterations;
      solver_steps += pr.solver_iterations;
      factorizations += pr.factorizations;
      if (pr.termination_type != "converged") {
        st.termination_type = Worse(st.termination_type, pr.termination_type);
        st.message = "frame " + std::to_string(f) + ": " + pr.message;
      }
    }
    StageReport fr;
    // No surface distances per frame: the surfaces belong to the reference
    // (and measuring them cost more than the frame's fit).
    FillResult(problem, d, s, frame.measured_m, use, alignment, &r, &fr, false, solver.get());
    if (fr.markers.count > 0 && fr.markers.rms_m > options.poor_fit_sigma * options.marker_sigma_m) {
      st.termination_type = Worse(st.termination_type, "poor_fit");
      st.message =
          Fmt("frame %.0f: inlier marker RMS %.2f mm", static_cast<double>(f), 1e3 * fr.markers.rms_m);
    }
    worst_rms = std::max(worst_rms, fr.markers.rms_m);
    st.markers = fr.markers;
    per_frame->push_back(std::move(r));
  }
  st.time_s = Seconds(t0);
  if (st.message.empty())
    st.message = Fmt("%.0f frames, worst inlier marker RMS %.2f mm", static_cast<double>(frames.size()),
                     1e3 * worst_rms) +
                 (solver ? Fmt("; %.2f Gauss-Newton steps and %.2f factorisations per frame",
                               static_cast<double>(solver_steps) / std::max<size_t>(1, frames.size()),
                               static_cast<double>(factorizations) / std::max<size_t>(1, frames.size()))
                         : std::string());
  summary.termination_type = Worse(summary.termination_type, st.termination_type);
  summary.stages.push_back(st);
  summary.message = "tracking: " + st.message;
  summary.total_time_s = Seconds(t_start);
  return summary;
}

}  // namespace respira::registration
