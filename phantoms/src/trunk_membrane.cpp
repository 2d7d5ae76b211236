// The trunk's membrane tissue: see trunk_membrane.h.
//
// Why the default moduli (TrunkOptions, --tissue membrane):
//  - abdominal wall Et 1500 N/m: transverse Young's modulus about 50 kPa at
//    physiological strains (Foerstemann et al. 2011, J Biomech, "Forces and
//    deformations of the abdominal wall": 50 kPa transverse, 20 kPa
//    longitudinal at about 6% strain) times a 20-30 mm wall; the brief's
//    50-100 kPa times 15-20 mm gives 750-2000 N/m.
//  - dome Et 1000 N/m: E 0.3 MPa times t 3.3 mm, below the brief's 0.5-1
//    MPa: the passive canine costal muscle is much softer along its fibres
//    (about 60 g/cm = 59 N/m at 0.7 strain, Boriek et al. 2000, J Appl
//    Physiol 89: 2187) and much stiffer across them, and the central tendon
//    is hardly stretched at all; one isotropic modulus stands for the three.
//    Measured at 20 mm (rim 5e4 N/m^2): tidal 0.55 L at Et 1000 with the
//    active tension 1000 N/m, 0.54 L at Et 1500 with 1200 N/m.
//  - nu 0.45 (nearly incompressible soft tissue) for both.
//  - D 1e-3 N m for both, far below a solid plate's E t^3 / (12 (1 - nu^2))
//    (0.06 N m for the wall): the wall's muscle layers and fasciae slide on
//    each other. It only keeps the constant-strain triangles from folding
//    at the mesh scale where the membrane is compressed (a membrane alone
//    has no bending resistance). Raising the wall's D to 0.04 N m changed
//    the breath by under 4% (20 mm).
//  - the active tension 900 N/m per unit fibre strain at full activation:
//    at the target shortening of 30% the dome's active tension is 270 N/m,
//    82 kPa over 3.3 mm, a fraction of the 200-300 kPa of a maximal
//    contraction, as quiet breathing needs; tuned for a tidal volume of
//    about 0.5 L.
//  - the rim's attachment 2e4 N/m per metre of rim: tuned (no literature
//    value); stiffer (5e4) lifts the lowest rib less (5.0 against 5.5 mm at
//    20 mm), the breath is otherwise the same within 5%.
// No shape memory: the membrane alone keeps the meshes regular (no fold
// seen at 20, 14 and 10 mm), so none is added.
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

std::vector<double> RimLinkStiffnesses(const Eigen::MatrixX3d& V, const sim::MatrixX3i& F, const std::vector<int>& rim,
                                       double k_N_per_m2) {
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
  for (int v : rim) out.push_back(k_N_per_m2 * (share.count(v) ? share.at(v) : 0.0));
  return out;
}

std::vector<Json> MembraneCavityRegions(const TrunkOptions& a, SceneAssembler* scene, const Json& dome_mesh,
                                        const sim::MatrixX3i& Fd, const Eigen::MatrixX3d& Va,
                                        const sim::MatrixX3i& Fa, const std::vector<int>& rim,
                                        const std::vector<int>& apex_ring, double cavity_mass_kg,
                                        double damping_N_s_per_m, double min_abs_cos,
                                        const PeriodicActivation& activation) {
  // Every stiffness per unit area or length, on the mesh as stored (float32).
  const Eigen::MatrixX3d& Vd = scene->V("diaphragm");
  const double k_segment = ContractionSegmentStiffness(Vd, Fd, rim, apex_ring, min_abs_cos, a.max_contraction,
                                                       a.diaphragm_active_tension_N_per_m);
  // The cavity's mass (wall and contents) spread evenly over its area: the
  // liver and the stomach lie under the dome and move with it, as the other
  // contents move with the abdominal wall, and the medium's damping is
  // already even per node. (The dome's own 0.3 kg alone made its in-plane
  // waves the explicit step's limit: 0.62 against 1.07 ms at 20 mm.)
  const Json abdomen_mesh = scene->Mesh("abdomen", Va, Fa);
  const double dome_area_m2 = sim::MeshArea(Vd, Fd), abdomen_area_m2 = sim::MeshArea(scene->V("abdomen"), Fa);
  const double dome_kg = cavity_mass_kg * dome_area_m2 / (dome_area_m2 + abdomen_area_m2);
  Json dome = MuscularRegion("diaphragm", dome_mesh, dome_kg, 0.0, damping_N_s_per_m, false,
                             FibreRims(rim, apex_ring), k_segment, min_abs_cos, a.max_contraction, activation);
  dome["membrane"] = TrunkMembrane(a.diaphragm_youngs_modulus_times_thickness_N_per_m, a.membrane_poisson_ratio,
                                   a.diaphragm_bending_modulus_N_m);
  Json abdomen =
      ElasticRegion("abdomen", abdomen_mesh, cavity_mass_kg - dome_kg, 0.0, damping_N_s_per_m);
  abdomen["membrane"] = TrunkMembrane(a.abdomen_youngs_modulus_times_thickness_N_per_m, a.membrane_poisson_ratio,
                                      a.abdomen_bending_modulus_N_m);
  return {dome, abdomen};
}

}  // namespace respira::phantoms::internal
