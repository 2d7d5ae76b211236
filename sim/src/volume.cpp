#include "respira/sim/volume.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace respira::sim {

namespace {
// Newton polish of a root estimate of the cubic (a few iterations suffice).
double Polish(double c0, double c1, double c2, double c3, double x) {
  for (int i = 0; i < 4; ++i) {
    const double p = c0 + x * (c1 + x * (c2 + x * c3));
    const double dp = c1 + x * (2 * c2 + 3 * c3 * x);
    if (dp == 0) break;
    const double step = p / dp;
    x -= step;
    if (std::abs(step) <= 1e-16 * std::abs(x)) break;
  }
  return x;
}
}  // namespace

bool SmallestRealCubicRoot(double c0, double c1, double c2, double c3, double* root) {
  if (!(std::isfinite(c0) && std::isfinite(c1) && std::isfinite(c2) && std::isfinite(c3))) return false;
  if (c0 == 0) {
    *root = 0;
    return true;
  }
  // The root of interest is tiny (one step's correction), where the cubic is
  // nearly linear and Cardano's formula loses digits: then the quadratic
  // truncation gives the root near 0, which Newton on the full cubic polishes.
  // Otherwise all real roots come from the trigonometric/Cardano solution.
  std::vector<double> roots;
  const double scale = std::max({std::abs(c1), std::abs(c2), std::abs(c3)});
  if (scale == 0) return false;
  if (std::abs(c3) <= 1e-300 || std::abs(c3) * std::pow(std::abs(c0 / c1), 2) < 1e-18 * std::abs(c1)) {
    // Effectively quadratic or linear near the origin.
    if (std::abs(c2) > 0) {
      const double disc = c1 * c1 - 4 * c2 * c0;
      if (disc >= 0) {
        // Stable quadratic formula.
        const double q = -0.5 * (c1 + std::copysign(std::sqrt(disc), c1));
        if (q != 0) roots.push_back(c0 / q);
        if (c2 != 0) roots.push_back(q / c2);
      }
    } else if (c1 != 0) {
      roots.push_back(-c0 / c1);
    }
  }
  if (roots.empty() && c3 != 0) {
    // Cardano / trigonometric solution of l^3 + a l^2 + b l + c = 0.
    const double a = c2 / c3, b = c1 / c3, c = c0 / c3;
    const double q = (a * a - 3 * b) / 9;
    const double r = (2 * a * a * a - 9 * a * b + 27 * c) / 54;
    if (r * r < q * q * q) {
      const double theta = std::acos(std::clamp(r / std::sqrt(q * q * q), -1.0, 1.0));
      const double s = -2 * std::sqrt(q);
      for (int k = 0; k < 3; ++k) roots.push_back(s * std::cos((theta + 2 * M_PI * k) / 3) - a / 3);
    } else {
      const double A = -std::copysign(std::cbrt(std::abs(r) + std::sqrt(r * r - q * q * q)), r);
      const double B = A != 0 ? q / A : 0;
      roots.push_back(A + B - a / 3);
    }
  }
  if (roots.empty()) return false;
  double best = std::numeric_limits<double>::infinity();
  bool found = false;
  for (double x : roots) {
    x = Polish(c0, c1, c2, c3, x);
    if (!std::isfinite(x)) continue;
    // Accept only true roots (relative to the size of the terms).
    const double p = c0 + x * (c1 + x * (c2 + x * c3));
    const double size = std::abs(c0) + std::abs(c1 * x) + std::abs(c2 * x * x) + std::abs(c3 * x * x * x);
    if (std::abs(p) > 1e-9 * size) continue;
    if (std::abs(x) < std::abs(best)) {
      best = x;
      found = true;
    }
  }
  if (!found) return false;
  *root = best;
  return true;
}

}  // namespace respira::sim
