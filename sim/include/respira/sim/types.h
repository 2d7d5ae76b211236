#pragma once
// Basic types of the simulator. Everything in sim/ is in SI units: metres,
// kilograms, seconds, newtons, pascals. The scalar type T is double for
// ordinary runs and ceres::Jet<double, N> when derivatives are wanted; sim/
// never includes Ceres: it only relies on T behaving like a number (and, for
// ValueOf below, on Jet's public member `a`).
#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products

namespace respira::sim {

template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
// 3 by #elements, one column per element (x, y, z contiguous per element).
template <typename T>
using Matrix3X = Eigen::Matrix<T, 3, Eigen::Dynamic>;
using Index = int32_t;
// #F by 3 triangle corner indices into the model's elements, counter-clockwise
// seen from outside (outward normals).
using Triangles = Eigen::Matrix<Index, Eigen::Dynamic, 3, Eigen::RowMajor>;

// The plain double value of a scalar: identity for double, the real part for
// ceres::Jet (and, recursively, nested Jets). Used where control flow must not
// depend on derivatives (stability guard, root choice, reporting).
inline double ValueOf(double x) { return x; }
template <typename T>
auto ValueOf(const T& x) -> decltype(ValueOf(x.a)) {
  return ValueOf(x.a);
}

// Numeric helpers that find the right overload for double and for Jet
// (ceres::sqrt etc. are found by argument-dependent lookup).
template <typename T>
T Sqrt(const T& x) {
  using std::sqrt;
  return sqrt(x);
}
template <typename T>
bool IsFiniteValue(const T& x) {
  return std::isfinite(ValueOf(x));
}

// The four kinds of region of the paper (Promayon et al., section 2.2).
enum class RegionKind { kRigid, kElastic, kMuscular, kLayer };
const char* RegionKindToString(RegionKind k);          // "rigid", "elastic", "muscular", "layer"
bool RegionKindFromString(const std::string& s, RegionKind* k);

enum class IntegratorType { kSymplecticEuler, kVelocityVerlet };
const char* IntegratorTypeToString(IntegratorType t);  // "symplectic_euler", "velocity_verlet"
bool IntegratorTypeFromString(const std::string& s, IntegratorType* t);

}  // namespace respira::sim
