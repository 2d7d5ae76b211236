#include "respira/phantoms/rbc_shapes.h"

#include <algorithm>
#include <cmath>

namespace respira::phantoms {

using sim::MakeIcosphere;

namespace {
double EvansFungFactor(double r2) {
  return kEvansFungC[0] + kEvansFungC[1] * r2 + kEvansFungC[2] * r2 * r2;
}
}  // namespace

double EvansFungHalfThickness(double rho_m, double diameter_m) {
  const double x = 2.0 * rho_m / diameter_m;
  const double x2 = x * x;
  if (!(x2 < 1.0)) return 0.0;
  return 0.5 * diameter_m * std::sqrt(1.0 - x2) * EvansFungFactor(x2);
}

void MakeEvansFungCell(int subdivisions, double diameter_m, Eigen::MatrixX3d* V, MatrixX3i* F) {
  MakeIcosphere(subdivisions, 1.0, Eigen::Vector3d::Zero(), V, F);
  const double half = 0.5 * diameter_m;
  for (Eigen::Index i = 0; i < V->rows(); ++i) {
    const double x = (*V)(i, 0), y = (*V)(i, 1), z = (*V)(i, 2);
    // The unit sphere gives r^2 <= 1 up to rounding; clamp so that the
    // factor is evaluated on its domain.
    const double r2 = std::min(1.0, x * x + y * y);
    (*V)(i, 0) = half * x;
    (*V)(i, 1) = half * y;
    (*V)(i, 2) = half * z * EvansFungFactor(r2);
  }
}

}  // namespace respira::phantoms
