#pragma once
// Rest shapes of the biceps example (the source paper's Figure 3), for
// `respira phantom biceps` and tests. Pure, deterministic functions.
// V: #V by 3 positions (m), F: #F by 3 corner indices, counter-clockwise seen
// from outside. The bones are box tubes (trunk_shapes.h, MakeBoxTube).
#include <vector>

#include <Eigen/Core>

#include "respira/sim/geometry.h"

namespace respira::phantoms {

using sim::MatrixX3i;

// A closed spindle (fusiform muscle) around the straight axis from
// proximal_m to distal_m: n_rings rings of n_around vertices at
// s = k / (n_rings - 1), k = 0..n_rings-1, along the axis, of radius
//   r(s) = end_radius_m + (belly_radius_m - end_radius_m) sin(pi s),
// each end closed by a flat fan to a centre vertex on the axis (the tendon
// attachment planes, perpendicular to the axis through proximal_m and
// distal_m). Vertex order: ring k, vertex j at index k n_around + j (angle
// 2 pi j / n_around from e1 = the unit component of +x, or of +y when the
// axis is within 25 degrees of x, perpendicular to the axis; e2 = axis x e1),
// then the proximal centre (n_rings n_around) and the distal centre
// (n_rings n_around + 1). #V = n_rings n_around + 2,
// #F = 2 n_around (n_rings - 1) + 2 n_around; outward orientation.
// *proximal_cap / *distal_cap (may be null): the vertices of each flat end
// (ring 0 or ring n_rings-1, then the centre), sorted.
// Preconditions (std::invalid_argument otherwise): n_rings >= 3,
// n_around >= 3, |distal - proximal| > 0, 0 < end_radius_m <= belly_radius_m,
// all finite.
void MakeSpindle(const Eigen::Vector3d& proximal_m, const Eigen::Vector3d& distal_m, double end_radius_m,
                 double belly_radius_m, int n_rings, int n_around, Eigen::MatrixX3d* V, MatrixX3i* F,
                 std::vector<int>* proximal_cap = nullptr, std::vector<int>* distal_cap = nullptr);

// Appends the mesh (V2, F2) to (*V, *F) (F2's indices shifted by the old #V):
// one region made of several closed components (a bone and its tuberosity).
void AppendMesh(const Eigen::MatrixX3d& V2, const MatrixX3i& F2, Eigen::MatrixX3d* V, MatrixX3i* F);

}  // namespace respira::phantoms
