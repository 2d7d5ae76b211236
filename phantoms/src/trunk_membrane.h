#pragma once
// Private to the trunk phantom: the diaphragm and the abdomen on the
// membrane law (TrunkOptions::tissue == kMembrane, issue 12 item 2), with
// every stiffness given per unit length or area so that the model does not
// change with the mesh. trunk.cpp calls these; the physics and the choice of
// the moduli are explained in trunk_membrane.cpp and trunk.h.
#include <Eigen/Core>
#include <vector>

#include "respira/phantoms/trunk.h"
#include "respira/sim/geometry.h"
#include "scene_json.h"

namespace respira::phantoms::internal {

// The scene's "membrane" object of a region (Et, nu, D).
Json TrunkMembrane(double youngs_modulus_times_thickness_N_per_m, double poisson_ratio, double bending_modulus_N_m);

// The stiffness of each contraction segment (N/m) that gives the dome the
// active tension `active_tension_N_per_m` per unit fibre strain: with the
// segments the loader will select (sim::FibresFromRims on the same mesh,
// rims and options), k = K A / sum_s L0_s^2, so that under a uniform fibre
// strain e the segments' energy 1/2 k sum (e L0)^2 equals the continuum's
// 1/2 K e^2 A (A: the dome's rest area). V, F: the dome's mesh as stored.
double ContractionSegmentStiffness(const Eigen::MatrixX3d& V, const sim::MatrixX3i& F, const std::vector<int>& rim_a,
                                   const std::vector<int>& rim_b, double min_abs_cos, double max_contraction,
                                   double active_tension_N_per_m);

// Each rim link's stiffness (N/m), in the order of `rim`: k_per_m times the
// vertex's share of the rim's length, half the length of the boundary edges
// of F that meet at it.
std::vector<double> RimLinkStiffnesses(const Eigen::MatrixX3d& V, const sim::MatrixX3i& F, const std::vector<int>& rim,
                                       double k_N_per_m2);

// The scene regions "diaphragm" (muscular) and "abdomen" (elastic) on the
// membrane law, in that order: dome_mesh is the dome's scene mesh (stored as
// scene->V("diaphragm")), (Va, Fa) the abdomen's mesh, which this stores;
// rim and apex_ring the fibres' rims; cavity_mass_kg the two regions' mass
// together, spread by area; damping, min_abs_cos and activation as for the
// shape-memory dome.
std::vector<Json> MembraneCavityRegions(const TrunkOptions& options, SceneAssembler* scene, const Json& dome_mesh,
                                        const sim::MatrixX3i& Fd, const Eigen::MatrixX3d& Va,
                                        const sim::MatrixX3i& Fa, const std::vector<int>& rim,
                                        const std::vector<int>& apex_ring, double cavity_mass_kg,
                                        double damping_N_s_per_m, double min_abs_cos,
                                        const PeriodicActivation& activation);

}  // namespace respira::phantoms::internal
