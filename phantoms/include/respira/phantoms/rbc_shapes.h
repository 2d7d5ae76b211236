#pragma once
// Parametric rest shapes built from the icosphere (geometry.h), for phantoms
// and tests. V: #V by 3 positions (m), F: #F by 3 corner indices,
// counter-clockwise seen from outside.
#include <Eigen/Core>

#include "respira/sim/geometry.h"

namespace respira::phantoms {

using sim::MatrixX3i;

// Evans & Fung (1972, Microvasc. Res. 4:335) mean shape of the human red
// blood cell: with x = 2 rho / D (rho: distance to the axis of symmetry, z),
// the full thickness is
//   T(rho) = sqrt(1 - x^2) (C0 + C2 x^2 + C4 x^4),
//   C0 = 0.81 um, C2 = 7.83 um, C4 = -4.39 um at D = 7.82 um,
// scaled with D here (C_k = D * kEvansFungC[k]). Published values of that
// shape: volume ~94 um^3, area ~135 um^2, thickness 0.81 um at the centre and
// ~2.57 um at its maximum (x ~ 0.70).
//
// Note: the widely quoted coefficients 0.0518, 2.0026, -4.491 belong to the
// other normalisation z = +-D sqrt(1 - 4 rho^2/D^2)
// (a0 + a1 rho^2/D^2 + a2 rho^4/D^4); written with x and D/2 as below they
// become 2 a0, a1 / 2, a2 / 8 = kEvansFungC.
inline constexpr double kEvansFungDiameter_m = 7.82e-6;
inline constexpr double kEvansFungC[3] = {0.81 / 7.82, 7.83 / 7.82, -4.39 / 7.82};

// Half thickness h(rho) = (D/2) sqrt(1 - x^2) (c0 + c1 x^2 + c2 x^4) in m,
// x = 2 rho / D; 0 for rho >= D/2. Precondition: diameter_m > 0.
double EvansFungHalfThickness(double rho_m, double diameter_m);

// The Evans-Fung cell as a closed, oriented triangle mesh: the unit
// icosphere of `subdivisions` (10 * 4^s + 2 nodes) mapped by
//   (x, y, z) -> ((D/2) x, (D/2) y, (D/2) z (c0 + c1 r^2 + c2 r^4)),
//   r^2 = x^2 + y^2,
// so a node at height z = +-sqrt(1 - r^2) lands on +-h(rho). The map has a
// positive Jacobian (c0 + c1 r^2 + c2 r^4 > 0 on [0, 1]), so the icosphere's
// orientation is kept. Centred at the origin, axis of symmetry z. For
// subdivisions >= 1 there are nodes on the +-x and +-y axes (rim, exactly
// D/2 from the axis) and on the z axis (centre of the dimples).
// Preconditions: subdivisions >= 0, diameter_m > 0.
void MakeEvansFungCell(int subdivisions, double diameter_m, Eigen::MatrixX3d* V, MatrixX3i* F);

}  // namespace respira::phantoms
