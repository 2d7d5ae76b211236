#pragma once
// Twin experiments for the registration (issue 9, section 5): a subject made
// from the generic trunk with a known similarity and a known deformation,
// sampled as skin markers and a diaphragm point set. Test code, not data.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include "apps/cli_test_util.h"
#include "respira/data_io/scene.h"
#include "respira/registration/registration.h"
#include "respira/registration/transform_estimation.h"
#include "respira/sim/contact.h"
#include "respira/sim/layer.h"

namespace respira::registration::testing {

// The generic trunk at 20 mm edges, made once per test program by the CLI.
inline const data_io::Scene& GenericTrunk() {
  static const data_io::Scene scene = [] {
    // Per process: ctest runs the tests of this program in parallel processes.
    const std::string dir = (std::filesystem::temp_directory_path() /
                             ("respira_registration_trunk_" + std::to_string(static_cast<long>(::getpid()))))
                                .string();
    std::filesystem::remove_all(dir);
    std::string out;
    const int rc = respira::testing::RunRespira("phantom trunk --mean-edge-m 0.02 --out '" + dir + "'", &out);
    EXPECT_EQ(rc, 0) << out;
    data_io::Scene scene = data_io::LoadScene(dir + "/scene.json");
    std::filesystem::remove_all(dir);
    return scene;
  }();
  return scene;
}

struct Subject {
  Similarity similarity;              // generic -> subject (the global part of the truth)
  Eigen::Matrix3Xd x;                 // truth positions of every element
  std::vector<Eigen::Matrix4d> pose;  // truth generic rest -> subject per rigid body
  std::vector<MarkerCorrespondence> markers;
  MarkerFrame frame;
  std::vector<uint8_t> outlier;  // the gross outliers planted
  Eigen::MatrixX3d dome;         // diaphragm points (noisy), subject frame
  Eigen::MatrixX3d dome_exact;   // the same points without noise
};

// A smooth warp: sum_k a_k exp(-|x - c_k|^2 / (2 L^2)), centres spread over
// the trunk's bounding box, amplitudes 10-20 mm, L = 150 mm.
struct Warp {
  std::vector<Eigen::Vector3d> centre, amplitude;
  double length_m = 0.15;
  Eigen::Vector3d operator()(const Eigen::Vector3d& x) const {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < centre.size(); ++k)
      d += amplitude[k] * std::exp(-(x - centre[k]).squaredNorm() / (2 * length_m * length_m));
    return d;
  }
};

inline Warp MakeWarp(const Eigen::Matrix3Xd& x, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Vector3d lo = x.rowwise().minCoeff(), hi = x.rowwise().maxCoeff();
  Warp w;
  for (int k = 0; k < 6; ++k) {
    Eigen::Vector3d c;
    for (int a = 0; a < 3; ++a) c(a) = lo(a) + (0.2 + 0.6 * u(rng)) * (hi(a) - lo(a));
    Eigen::Vector3d dir(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
    w.centre.push_back(c);
    w.amplitude.push_back((0.010 + 0.010 * u(rng)) * dir.normalized());
  }
  return w;
}

inline Similarity TruthSimilarity(double angle_deg, double shift_m) {
  Similarity S;
  S.scale = 1.04;
  S.R = Eigen::AngleAxisd(angle_deg * M_PI / 180, Eigen::Vector3d(0.3, -0.5, 0.8).normalized())
            .toRotationMatrix();
  S.t = shift_m * Eigen::Vector3d(0.6, -0.3, 0.74).normalized();
  return S;
}

struct SubjectOptions {
  bool warp = true;             // the smooth warp (else: rib rotations about their hinges)
  double rib_rotation_deg = 0;  // noise-free variant: |angle| of each rib about its joint
  double sigma_m = 1e-3;        // marker noise per axis
  double missing = 0.10, outliers = 0.05;
  int markers = 80;
  int dome_points = 3000;
  double dome_sigma_m = 0.5e-3;
  double angle_deg = 5, shift_m = 0.02;  // the truth similarity
  double warp_gain = 1.0;                // multiplies the warp's amplitudes (tracking frames)
  uint32_t seed = 1;
};

// Skin nodes used as markers: two on the skin over each rib (front and side),
// the rest by farthest-point sampling over the front and sides of the chest
// and abdomen (skin nodes facing no more than 40 degrees backwards).
inline std::vector<int> PickMarkerNodes(const sim::Model<double>& m, int count) {
  const int skin = m.FindRegion("skin");
  int layer = -1;
  for (size_t l = 0; l < m.layers.size(); ++l)
    if (m.layers[l].region == skin) layer = static_cast<int>(l);
  const sim::LayerBinding& B = m.layers[layer].binding;
  std::vector<int> body_of(m.num_elements(), -1);
  for (size_t b = 0; b < m.rigid_bodies.size(); ++b)
    for (sim::Index e : m.rigid_bodies[b].elements) body_of[e] = static_cast<int>(b);
  const Eigen::Vector3d centre = m.x.rowwise().mean();
  std::vector<int> cand;
  for (size_t i = 0; i < B.size(); ++i) {
    const Eigen::Vector3d p = m.x.col(B.nodes[i]);
    Eigen::Vector3d radial = p - centre;
    radial.z() = 0;
    if (radial.normalized().y() > -0.64) cand.push_back(static_cast<int>(i));
  }
  std::vector<int> picked;
  // Two per rib: the candidates bound to it farthest apart.
  for (size_t b = 0; b < m.rigid_bodies.size(); ++b) {
    if (m.regions[m.rigid_bodies[b].region].name.rfind("rib_", 0) != 0) continue;
    std::vector<int> on;
    for (int i : cand)
      if (body_of[B.corners[i][0]] == static_cast<int>(b)) on.push_back(i);
    if (on.empty()) continue;
    int a = on.front(), c = on.front();
    double best = -1;
    for (int i : on)
      for (int j : on) {
        const double d = (m.x.col(B.nodes[i]) - m.x.col(B.nodes[j])).norm();
        if (d > best) best = d, a = i, c = j;
      }
    picked.push_back(a);
    if (c != a) picked.push_back(c);
  }
  while (static_cast<int>(picked.size()) < count) {
    int best_i = -1;
    double best = -1;
    for (int i : cand) {
      double dmin = 1e9;
      for (int j : picked) dmin = std::min(dmin, (m.x.col(B.nodes[i]) - m.x.col(B.nodes[j])).norm());
      if (dmin > best) best = dmin, best_i = i;
    }
    picked.push_back(best_i);
  }
  std::vector<int> nodes;
  for (int i : picked) nodes.push_back(B.nodes[i]);
  return nodes;
}

// n points uniform by area on the triangles T of positions x (3 by n).
inline Eigen::Matrix3Xd SampleSurface(const Eigen::Matrix3Xd& x, const sim::Triangles& T, int n,
                                      std::mt19937* rng) {
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> cum(T.rows());
  double total = 0;
  for (Eigen::Index f = 0; f < T.rows(); ++f) {
    total += 0.5 * (x.col(T(f, 1)) - x.col(T(f, 0))).cross(x.col(T(f, 2)) - x.col(T(f, 0))).norm();
    cum[f] = total;
  }
  Eigen::Matrix3Xd P(3, n);
  for (int p = 0; p < n; ++p) {
    const int f = static_cast<int>(std::lower_bound(cum.begin(), cum.end(), u(*rng) * total) - cum.begin());
    double a = u(*rng), b = u(*rng);
    if (a + b > 1) a = 1 - a, b = 1 - b;
    P.col(p) = (1 - a - b) * x.col(T(f, 0)) + a * x.col(T(f, 1)) + b * x.col(T(f, 2));
  }
  return P;
}

inline Subject MakeSubject(const sim::Model<double>& m, const SubjectOptions& o) {
  Subject s;
  s.similarity = TruthSimilarity(o.angle_deg, o.shift_m);
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::Matrix3Xd y = m.x;  // the deformed subject in the generic frame
  std::vector<Eigen::Matrix4d> local(m.rigid_bodies.size(), Eigen::Matrix4d::Identity());
  std::vector<uint8_t> rigid(m.num_elements(), 0);
  for (const auto& b : m.rigid_bodies)
    for (sim::Index e : b.elements) rigid[e] = 1;
  if (o.warp) {
    Warp w = MakeWarp(m.x, 100);
    for (auto& a : w.amplitude) a *= o.warp_gain;
    for (Eigen::Index e = 0; e < y.cols(); ++e)
      if (!rigid[e]) y.col(e) = m.x.col(e) + w(m.x.col(e));
    for (size_t b = 0; b < m.rigid_bodies.size(); ++b) {
      const auto& B = m.rigid_bodies[b];
      Eigen::Matrix3Xd P(3, B.elements.size()), Q(3, B.elements.size());
      for (size_t i = 0; i < B.elements.size(); ++i) {
        P.col(i) = m.x.col(B.elements[i]);
        Q.col(i) = P.col(i) + w(P.col(i));
      }
      const Similarity T = EstimateSimilarityUmeyama(P, Q, Eigen::VectorXd(), false);
      local[b] = T.ToMatrix();
    }
  } else {
    // Each rib about its hinge, elevated by (0.5..1) * rib_rotation_deg, the
    // two ribs of a pair alike (so the costal links stay within their bounds).
    std::vector<double> level_angle(64, 0.0);
    for (double& a : level_angle) a = (0.5 + 0.5 * u(rng)) * o.rib_rotation_deg * M_PI / 180;
    for (const sim::Joint& j : m.joints) {
      const int b = j.body_a;
      if (b < 0 || m.regions[m.rigid_bodies[b].region].name.rfind("rib_", 0) != 0) continue;
      const auto& B = m.rigid_bodies[b];
      const Eigen::Vector3d anchor = B.centre_m + B.orientation * j.anchor_a_body_m;
      const Eigen::Vector3d axis = (B.orientation * j.axis_a_body).normalized();
      const int level = std::stoi(m.regions[m.rigid_bodies[b].region].name.substr(5));  // rib_R07 -> 7
      const double angle = level_angle[level];
      const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
      local[b].topLeftCorner<3, 3>() = R;
      local[b].topRightCorner<3, 1>() = anchor - R * anchor;
    }
  }
  for (size_t b = 0; b < m.rigid_bodies.size(); ++b)
    for (sim::Index e : m.rigid_bodies[b].elements)
      y.col(e) = local[b].topLeftCorner<3, 3>() * m.x.col(e) + local[b].topRightCorner<3, 1>();
  if (!o.warp) {  // layers follow the moved bones
    sim::Matrix3X<double> yy = y;
    for (const auto& L : m.layers) sim::PlaceLayer(yy, L.binding, L.nodes, &yy);
    y = yy;
  }
  s.x.resize(3, y.cols());
  for (Eigen::Index e = 0; e < y.cols(); ++e) s.x.col(e) = s.similarity.Apply(y.col(e));
  s.pose.resize(m.rigid_bodies.size());
  for (size_t b = 0; b < m.rigid_bodies.size(); ++b) s.pose[b] = s.similarity.ToMatrix() * local[b];
  // Markers.
  const int skin = m.FindRegion("skin");
  for (int v : PickMarkerNodes(m, o.markers)) {
    MarkerCorrespondence c;
    c.label = "M" + std::to_string(v);
    c.region = skin;
    c.corners = {v, v, v};
    s.markers.push_back(c);
    s.frame.measured_m.push_back(s.x.col(v) + o.sigma_m * Eigen::Vector3d(g(rng), g(rng), g(rng)));
    s.frame.valid.push_back(1);
    s.outlier.push_back(0);
  }
  const int n = static_cast<int>(s.markers.size());
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  const int n_missing = static_cast<int>(std::lround(o.missing * n));
  const int n_out = static_cast<int>(std::lround(o.outliers * n));
  for (int k = 0; k < n_missing; ++k) {
    s.frame.valid[order[k]] = 0;
    s.frame.measured_m[order[k]] = Eigen::Vector3d::Constant(NAN);
  }
  for (int k = n_missing; k < n_missing + n_out; ++k) {
    const Eigen::Vector3d dir = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    s.frame.measured_m[order[k]] += (0.020 + 0.030 * u(rng)) * dir;
    s.outlier[order[k]] = 1;
  }
  // Diaphragm points: uniform by area on the truth dome, independent of its vertices.
  s.dome_exact =
      SampleSurface(s.x, m.regions[m.FindRegion("diaphragm")].triangles, o.dome_points, &rng).transpose();
  s.dome.resize(o.dome_points, 3);
  for (int p = 0; p < o.dome_points; ++p)
    s.dome.row(p) = s.dome_exact.row(p) + o.dome_sigma_m * Eigen::RowVector3d(g(rng), g(rng), g(rng));
  return s;
}

inline RegistrationProblem MakeProblem(const sim::Model<double>& m, const Subject& s, bool with_dome) {
  RegistrationProblem p;
  p.model = &m;
  p.markers = s.markers;
  p.reference = s.frame;
  if (with_dome) {
    SurfaceTarget t;
    t.name = "dome";
    t.region = m.FindRegion("diaphragm");
    t.V = s.dome;
    t.align_rigidly_first = false;  // same frame as the markers (--surface-frame markers)
    p.surfaces.push_back(t);
  }
  return p;
}

// Errors of positions x against the truth, vertex by vertex.
struct Errors {
  double skin_near_rms_m = 0;              // skin vertices without a marker, within 40 mm of one
  double skin_rms_m = 0;                   // every skin vertex
  double rib_mean_m = 0, rib_worst_m = 0;  // mean vertex error per rib: averaged, worst
  double dome_mean_m = 0, dome_p95_m = 0;  // truth dome points to the diaphragm surface of x
  double joint_max_m = 0;
};

inline Errors Measure(const sim::Model<double>& m, const Subject& s, const Eigen::Matrix3Xd& x) {
  Errors E;
  const int skin = m.FindRegion("skin");
  std::vector<uint8_t> is_marker(m.num_elements(), 0);
  for (const auto& c : s.markers) is_marker[c.corners[0]] = 1;
  double sum2 = 0, sum2_all = 0;
  int n = 0, n_all = 0;
  for (sim::Index e : m.regions[skin].elements) {
    const double d = (x.col(e) - s.x.col(e)).norm();
    sum2_all += d * d;
    ++n_all;
    if (is_marker[e]) continue;
    bool near = false;
    for (const auto& c : s.markers)
      if ((s.x.col(c.corners[0]) - s.x.col(e)).norm() <= 0.04) near = true;
    if (!near) continue;
    sum2 += d * d;
    ++n;
  }
  E.skin_near_rms_m = std::sqrt(sum2 / std::max(1, n));
  E.skin_rms_m = std::sqrt(sum2_all / std::max(1, n_all));
  int ribs = 0;
  for (const auto& b : m.rigid_bodies) {
    if (m.regions[b.region].name.rfind("rib_", 0) != 0) continue;
    double sum = 0;
    for (sim::Index e : b.elements) sum += (x.col(e) - s.x.col(e)).norm();
    const double mean = sum / b.elements.size();
    E.rib_mean_m += mean;
    E.rib_worst_m = std::max(E.rib_worst_m, mean);
    ++ribs;
  }
  E.rib_mean_m /= std::max(1, ribs);
  sim::SurfaceSearch ss;
  ss.Build(sim::Matrix3X<double>(x), m.regions[m.FindRegion("diaphragm")].triangles);
  std::vector<double> d;
  for (Eigen::Index p = 0; p < s.dome_exact.rows(); ++p)
    d.push_back(ss.Closest(s.dome_exact.row(p).transpose()).distance_m);
  const ResidualStats st = ComputeResidualStats(d);
  E.dome_mean_m = st.mean_m;
  E.dome_p95_m = st.p95_m;
  return E;
}

inline void Print(const char* what, const Errors& E) {
  std::printf(
      "%-12s skin(near markers) %.2f mm rms, skin(all) %.2f mm rms, ribs %.2f mm mean / %.2f mm worst, "
      "dome %.2f mm mean / %.2f mm p95\n",
      what, 1e3 * E.skin_near_rms_m, 1e3 * E.skin_rms_m, 1e3 * E.rib_mean_m, 1e3 * E.rib_worst_m,
      1e3 * E.dome_mean_m, 1e3 * E.dome_p95_m);
}

}  // namespace respira::registration::testing
