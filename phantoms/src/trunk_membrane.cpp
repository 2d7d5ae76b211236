// The trunk's membrane tissue: see trunk_membrane.h.
#include "trunk_membrane.h"

#include <algorithm>
#include <map>
#include <utility>

#include "respira/sim/muscle.h"

namespace respira::phantoms::internal {

Json TrunkMembrane(double youngs_modulus_times_thickness_N_per_m, double poisson_ratio, double bending_modulus_N_m) {
  return O{{"youngs_modulus_times_thickness_N_per_m", youngs_modulus_times_thickness_N_per_m},
           {"poisson_ratio", poisson_ratio},
           {"bending_modulus_N_m", bending_modulus_N_m}};
}

double ContractionSegmentStiffness(const Eigen::MatrixX3d& V, const sim::MatrixX3i& F, const std::vector<int>& rim_a,
                                   const std::vector<int>& rim_b, double min_abs_cos, double max_contraction,
                                   double active_tension_N_per_m) {
  const sim::Matrix3X<double> X = V.transpose();
  std::vector<sim::Index> elements(static_cast<size_t>(V.rows()));
  for (size_t i = 0; i < elements.size(); ++i) elements[i] = static_cast<sim::Index>(i);
  const sim::Triangles T = F.cast<sim::Index>();
  const std::vector<sim::Index> a(rim_a.begin(), rim_a.end()), b(rim_b.begin(), rim_b.end());
  sim::FibreOptions options;
  options.min_abs_cos = min_abs_cos;
  options.max_contraction = max_contraction;
  const sim::ContractionFibres fibres = sim::FibresFromRims(X, elements, T, a, b, options);
  double sum_L2 = 0;
  for (double L0 : fibres.rest_length_m) sum_L2 += L0 * L0;
  Require(sum_L2 > 0, "mean_edge_m", "the dome has no contraction segment");
  return active_tension_N_per_m * sim::MeshArea(V, F) / sum_L2;
}

std::vector<double> RimLengthShares(const Eigen::MatrixX3d& V, const sim::MatrixX3i& F, const std::vector<int>& rim) {
  // Boundary edges: those of one triangle only.
  std::map<std::pair<int, int>, int> count;
  for (Eigen::Index t = 0; t < F.rows(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int i = F(t, k), j = F(t, (k + 1) % 3);
      ++count[{std::min(i, j), std::max(i, j)}];
    }
  std::map<int, double> share;
  for (const auto& [edge, n] : count)
    if (n == 1) {
      const double half = 0.5 * (V.row(edge.first) - V.row(edge.second)).norm();
      share[edge.first] += half;
      share[edge.second] += half;
    }
  std::vector<double> out;
  out.reserve(rim.size());
  for (int v : rim) out.push_back(share.count(v) ? share.at(v) : 0.0);
  return out;
}

}  // namespace respira::phantoms::internal
