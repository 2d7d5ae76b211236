// Muscular regions: activation functions, contraction fibres, the contraction
// LAF (-dE/dX, no net force or torque, zero when inactive, Jets), and an
// isolated incompressible spindle that shortens and thickens when activated.
#include "respira/sim/muscle.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "respira/sim/volume.h"
#include "sim_test_util.h"

namespace respira::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------- meshes

// Open tube around z: `rings` rings of `around` nodes, radius r, ring spacing
// h, node (k, q) = k * around + q. Outward triangles.
void Tube(int around, int rings, double r, double h, Eigen::MatrixX3d* V, MatrixX3i* F) {
  V->resize(around * rings, 3);
  for (int k = 0; k < rings; ++k)
    for (int q = 0; q < around; ++q) {
      const double a = 2 * kPi * q / around;
      V->row(k * around + q) << r * std::cos(a), r * std::sin(a), k * h;
    }
  F->resize(2 * around * (rings - 1), 3);
  int f = 0;
  for (int k = 0; k + 1 < rings; ++k)
    for (int q = 0; q < around; ++q) {
      const int a = k * around + q, b = k * around + (q + 1) % around;
      const int c = a + around, d = b + around;
      F->row(f++) << a, b, d;
      F->row(f++) << a, d, c;
    }
}

Matrix3X<double> Positions(const Eigen::MatrixX3d& V) { return V.transpose(); }

std::vector<Index> AllNodes(Eigen::Index n) {
  std::vector<Index> e(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) e[i] = static_cast<Index>(i);
  return e;
}

// Spindle: icosphere (642 nodes) of radius 1 cm scaled 1 x 1 x 3 (6 cm long).
void Spindle(Eigen::MatrixX3d* V, MatrixX3i* F) {
  MakeIcosphere(3, 0.01, Eigen::Vector3d::Zero(), V, F);
  V->col(2) *= 3.0;
}

// The tendon caps: nodes within 10% of the length from each tip.
void Caps(const Matrix3X<double>& X, const std::vector<Index>& elements, std::vector<Index>* top,
          std::vector<Index>* bottom) {
  double zmax = -1e9, zmin = 1e9;
  for (Index e : elements) {
    zmax = std::max(zmax, X(2, e));
    zmin = std::min(zmin, X(2, e));
  }
  const double band = 0.1 * (zmax - zmin);
  for (Index e : elements) {
    if (X(2, e) > zmax - band) top->push_back(e);
    if (X(2, e) < zmin + band) bottom->push_back(e);
  }
}

ContractionFibres SpindleFibres(const Matrix3X<double>& X, const MatrixX3i& F) {
  const std::vector<Index> nodes = AllNodes(X.cols());
  std::vector<Index> top, bottom;
  Caps(X, nodes, &top, &bottom);
  return FibresFromRims(X, nodes, F, bottom, top);
}

// ---------------------------------------------------------------- activation

TEST(MuscleActivation, PeriodicKeyValues) {
  PeriodicActivation p;
  p.period_s = 4.0;
  p.contraction_s = 1.0;
  p.relaxation_s = 1.5;
  p.start_s = 0.5;
  p.peak = 0.8;
  const Activation a = Activation::Periodic(p);
  std::string error;
  ASSERT_TRUE(a.IsValid(&error)) << error;
  EXPECT_EQ(a.kind(), Activation::Kind::kPeriodic);
  EXPECT_DOUBLE_EQ(a(-1.0), 0.0);
  EXPECT_DOUBLE_EQ(a(0.0), 0.0);
  EXPECT_DOUBLE_EQ(a(0.5), 0.0);
  EXPECT_NEAR(a(1.0), 0.4, 1e-15);             // half-way up: peak / 2
  EXPECT_NEAR(a(0.75), 0.8 * (1 - std::cos(kPi / 4)) / 2, 1e-15);
  EXPECT_NEAR(a(1.5), 0.8, 1e-15);             // peak at start + Tc
  EXPECT_NEAR(a(2.25), 0.4, 1e-15);            // half-way down
  EXPECT_NEAR(a(3.0), 0.0, 1e-15);             // relaxed at start + Tc + Tr
  EXPECT_DOUBLE_EQ(a(3.5), 0.0);               // rest
  EXPECT_DOUBLE_EQ(a(4.4), 0.0);
  EXPECT_NEAR(a(5.5), 0.8, 1e-14);             // next period
  for (double t = 0; t < 12; t += 0.01) {
    EXPECT_GE(a(t), 0.0);
    EXPECT_LE(a(t), 0.8 + 1e-15);
  }
}

TEST(MuscleActivation, PeriodicIsC1) {
  PeriodicActivation p;
  p.period_s = 3.0;
  p.contraction_s = 0.7;
  p.relaxation_s = 1.3;
  p.start_s = 0.2;
  p.peak = 1.0;
  const Activation a = Activation::Periodic(p);
  // At each phase boundary the value and both one-sided slopes agree (and the
  // slope is zero there); a C0 ramp would show a slope jump of ~peak/T.
  const double h = 1e-6;
  for (double t0 : {p.start_s, p.start_s + p.contraction_s, p.start_s + p.contraction_s + p.relaxation_s,
                    p.start_s + p.period_s, p.start_s + p.period_s + p.contraction_s}) {
    const double left = (a(t0) - a(t0 - h)) / h, right = (a(t0 + h) - a(t0)) / h;
    EXPECT_NEAR(a(t0 + h), a(t0 - h), 1e-10) << "t0 = " << t0;
    EXPECT_NEAR(left, right, 1e-4) << "t0 = " << t0;
    EXPECT_NEAR(right, 0.0, 1e-4) << "t0 = " << t0;
  }
  // Everywhere: no step larger than the maximal slope allows, and the slope
  // changes by no more than the maximal curvature allows (C1 with bounded a'').
  const double dt = 1e-4;
  const double max_slope = kPi / (2 * std::min(p.contraction_s, p.relaxation_s));
  const double max_curv = kPi * kPi / (2 * std::pow(std::min(p.contraction_s, p.relaxation_s), 2));
  double prev_slope = 0.0;
  for (double t = -0.5; t < 8.0; t += dt) {
    const double slope = (a(t + dt) - a(t)) / dt;
    EXPECT_LE(std::abs(slope), max_slope * (1 + 1e-6)) << "t = " << t;
    EXPECT_LE(std::abs(slope - prev_slope), max_curv * dt * 1.01 + 1e-9) << "t = " << t;
    prev_slope = slope;
  }
}

// Simpson's rule on [t0, t1] with 2000 intervals.
double Integral(const Activation& a, double t0, double t1) {
  const int n = 2000;
  const double h = (t1 - t0) / n;
  double s = a(t0) + a(t1);
  for (int i = 1; i < n; ++i) s += (i % 2 ? 4 : 2) * a(t0 + i * h);
  return s * h / 3;
}

TEST(MuscleActivation, EqualPhaseDurationsGiveEqualAreas) {
  PeriodicActivation p;
  p.period_s = 2.0;
  p.contraction_s = 0.8;
  p.relaxation_s = 0.8;
  p.start_s = 0.1;
  p.peak = 0.6;
  const Activation a = Activation::Periodic(p);
  const double up = Integral(a, 0.1, 0.9), down = Integral(a, 0.9, 1.7);
  EXPECT_NEAR(up, down, 1e-12);
  EXPECT_NEAR(up, 0.6 * 0.8 / 2, 1e-12);
  EXPECT_NEAR(Integral(a, 1.7, 2.1), 0.0, 1e-15);  // rest
  // Unequal phases: areas peak Tc / 2 and peak Tr / 2.
  p.contraction_s = 0.5;
  p.relaxation_s = 1.5;
  const Activation b = Activation::Periodic(p);
  EXPECT_NEAR(Integral(b, 0.1, 0.6), 0.6 * 0.5 / 2, 1e-12);
  EXPECT_NEAR(Integral(b, 0.6, 2.1), 0.6 * 1.5 / 2, 1e-12);
}

TEST(MuscleActivation, Periodicity) {
  PeriodicActivation p;
  p.period_s = 4.2;
  p.contraction_s = 1.1;
  p.relaxation_s = 2.0;
  p.start_s = 0.3;
  p.peak = 1.0;
  const Activation a = Activation::Periodic(p);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.3, 4.5);
  int active = 0;
  for (int i = 0; i < 200; ++i) {
    const double t = u(rng);
    active += a(t) > 0.01;
    for (int k = 1; k <= 5; ++k) EXPECT_NEAR(a(t + k * p.period_s), a(t), 1e-12) << t << " + " << k;
  }
  EXPECT_GT(active, 50);  // the samples hit the active phases
}

TEST(MuscleActivation, EventsAndValidation) {
  const Activation none;
  EXPECT_EQ(none(3.0), 0.0);
  EXPECT_TRUE(none.IsValid(nullptr));
  const Activation e = Activation::Events(PiecewiseLinear({{0.0, 0.0}, {1.0, 1.0}, {2.0, 0.25}}));
  EXPECT_TRUE(e.IsValid(nullptr));
  EXPECT_EQ(e.kind(), Activation::Kind::kEvents);
  EXPECT_NEAR(e(0.5), 0.5, 1e-15);
  EXPECT_NEAR(e(1.5), 0.625, 1e-15);
  EXPECT_NEAR(e(9.0), 0.25, 1e-15);
  EXPECT_EQ(Activation::Constant()(0.0), 1.0);
  std::string error;
  EXPECT_FALSE(Activation::Events(PiecewiseLinear({{0.0, 1.5}})).IsValid(&error));
  EXPECT_NE(error.find("outside [0, 1]"), std::string::npos) << error;
  EXPECT_FALSE(Activation::Events(PiecewiseLinear({{1.0, 0.5}, {0.0, 0.5}})).IsValid(&error));
  auto periodic_ok = [](auto edit) {
    PeriodicActivation p;
    edit(p);
    return Activation::Periodic(p).IsValid(nullptr);
  };
  EXPECT_TRUE(periodic_ok([](PeriodicActivation&) {}));
  EXPECT_FALSE(periodic_ok([](PeriodicActivation& p) { p.period_s = 0; }));
  EXPECT_FALSE(periodic_ok([](PeriodicActivation& p) { p.contraction_s = 0; }));
  EXPECT_FALSE(periodic_ok([](PeriodicActivation& p) { p.relaxation_s = -1; }));
  EXPECT_FALSE(periodic_ok([](PeriodicActivation& p) { p.contraction_s = p.relaxation_s = 2.5; }));
  EXPECT_FALSE(periodic_ok([](PeriodicActivation& p) { p.peak = 1.2; }));
  EXPECT_FALSE(periodic_ok([](PeriodicActivation& p) { p.start_s = std::nan(""); }));
  // Contraction and relaxation may fill the whole period.
  EXPECT_TRUE(periodic_ok([](PeriodicActivation& p) { p.contraction_s = p.relaxation_s = 2.0; }));
}

TEST(MuscleActivation, MaxValue) {
  EXPECT_EQ(Activation().MaxValue(), 0.0);
  // The largest event value, wherever it lies (here neither first nor last).
  EXPECT_EQ(Activation::Events(PiecewiseLinear({{0.0, 0.1}, {1.0, 0.7}, {2.0, 0.25}})).MaxValue(), 0.7);
  EXPECT_EQ(Activation::Constant(0.4).MaxValue(), 0.4);
  PeriodicActivation p;
  p.peak = 0.6;
  const Activation a = Activation::Periodic(p);
  EXPECT_EQ(a.MaxValue(), 0.6);
  EXPECT_EQ(a(0.0), 0.0);                  // at rest at t = 0 ...
  EXPECT_NEAR(a(p.contraction_s), 0.6, 1e-15);  // ... the peak is reached at the end of the contraction
}

// The periodic twitch on Jets: the derivative with respect to each of its
// five numbers matches central differences of the double activation, at
// times in every phase and cycle (the third cycle: ds/dperiod = -2), also
// next to the joints, where a is C1 and the derivative has no jump.
TEST(Activation, JetDerivativesOfEveryPeriodicNumberMatchCentralDifferences) {
  using Jet = ceres::Jet<double, 5>;
  const PeriodicActivation p{2.0, 0.7, 0.5, 0.3, 0.8};
  auto at = [&](int j, double delta) {
    PeriodicActivation q = p;
    double* field[5] = {&q.period_s, &q.contraction_s, &q.relaxation_s, &q.start_s, &q.peak};
    *field[j] += delta;
    return Activation::Periodic(q);
  };
  const PeriodicActivationT<Jet> pj{Jet(p.period_s, 0), Jet(p.contraction_s, 1), Jet(p.relaxation_s, 2),
                                    Jet(p.start_s, 3), Jet(p.peak, 4)};
  const ActivationT<Jet> aj = ActivationT<Jet>::Periodic(pj);
  int checked = 0;
  for (double t : {0.35, 0.6, 0.999, 1.01, 1.2, 1.49, 1.51, 2.0, 2.29, 2.31, 4.32, 4.9, 5.2}) {
    const Jet a = aj(t);
    EXPECT_EQ(a.a, Activation::Periodic(p)(t)) << "t = " << t << ": the value is the double path's";
    for (int j = 0; j < 5; ++j) {
      const double h = 1e-6;
      const double central = (at(j, h)(t) - at(j, -h)(t)) / (2 * h);
      EXPECT_NEAR(a.v[j], central, 1e-6 * std::max(1.0, std::abs(central))) << "t = " << t << ", number " << j;
      checked += std::abs(central) > 1e-3;
    }
  }
  EXPECT_GE(checked, 25) << "most derivatives are not zero";
  // Before the start and at rest: 0 with zero derivative.
  EXPECT_EQ(aj(0.1).a, 0.0);
  EXPECT_EQ(aj(0.1).v.norm(), 0.0);
  EXPECT_EQ(aj(1.9).v.norm(), 0.0);
}

// Event values of Jet scalar: the activation is linear in them.
TEST(Activation, JetEventValuesCarryTheirDerivatives) {
  using Jet = ceres::Jet<double, 2>;
  const ActivationT<Jet> a =
      ActivationT<Jet>::Events(PiecewiseLinearT<Jet>({{0.0, Jet(0.2, 0)}, {1.0, Jet(0.6, 1)}}));
  const Jet v = a(0.25);
  EXPECT_NEAR(v.a, 0.3, 1e-15);
  EXPECT_NEAR(v.v[0], 0.75, 1e-15);
  EXPECT_NEAR(v.v[1], 0.25, 1e-15);
  EXPECT_EQ(a.MaxValue().v[1], 1.0);  // the largest event, with its derivative
  EXPECT_EQ(a(-1.0).v.norm(), 0.0);
}

// ---------------------------------------------------------------- fibres

std::set<std::pair<Index, Index>> LongitudinalTubeEdges(int around, int rings) {
  std::set<std::pair<Index, Index>> s;
  for (int k = 0; k + 1 < rings; ++k)
    for (int q = 0; q < around; ++q) s.insert({k * around + q, (k + 1) * around + q});
  return s;
}

TEST(MuscleFibres, ConstantDirectionOnTubeSelectsLongitudinalEdges) {
  // Ring spacing = arc between nodes: diagonals are at 45 degrees (|cos| ~ 0.7).
  const int around = 16, rings = 9;
  const double r = 0.01, h = 2 * kPi * r / around;
  Eigen::MatrixX3d V;
  MatrixX3i F;
  Tube(around, rings, r, h, &V, &F);
  const Matrix3X<double> X = Positions(V);
  const ContractionFibres f = FibresFromDirection(X, F, Eigen::Vector3d(0, 0, -2.0));
  const std::set<std::pair<Index, Index>> got(f.segments.begin(), f.segments.end());
  EXPECT_EQ(got, LongitudinalTubeEdges(around, rings));
  EXPECT_EQ(f.size(), static_cast<size_t>(around * (rings - 1)));
  EXPECT_TRUE(std::is_sorted(f.segments.begin(), f.segments.end()));
  std::string error;
  EXPECT_TRUE(f.IsValid(static_cast<Index>(X.cols()), &error)) << error;
  for (size_t s = 0; s < f.size(); ++s) {
    EXPECT_NEAR(f.rest_length_m[s], h, 1e-15);
    EXPECT_NEAR(f.contracted_length_m[s], 0.7 * h, 1e-15);
  }
  // A looser threshold takes the diagonals too (cos 45 deg = 0.707).
  FibreOptions loose;
  loose.min_abs_cos = 0.6;
  EXPECT_EQ(FibresFromDirection(X, F, Eigen::Vector3d::UnitZ(), loose).size(),
            static_cast<size_t>(2 * around * (rings - 1)));
  // A direction field equal to the constant gives the same fibres; so does
  // one with random signs (fibres are axial).
  Matrix3X<double> dir(3, X.cols());
  for (Eigen::Index i = 0; i < X.cols(); ++i) dir.col(i) = Eigen::Vector3d(0, 0, (i % 3 == 0) ? -1.0 : 0.5);
  const ContractionFibres g = FibresFromDirectionField(X, AllNodes(X.cols()), F, dir);
  EXPECT_EQ(g.segments, f.segments);
}

TEST(MuscleFibres, RimsOnTubeSelectLongitudinalEdges) {
  const int around = 12, rings = 7;
  const double r = 0.01, h = 2 * kPi * r / around;
  Eigen::MatrixX3d V;
  MatrixX3i F;
  Tube(around, rings, r, h, &V, &F);
  const Matrix3X<double> X = Positions(V);
  std::vector<Index> a, b;
  for (int q = 0; q < around; ++q) {
    a.push_back(q);
    b.push_back((rings - 1) * around + q);
  }
  const std::vector<Index> nodes = AllNodes(X.cols());
  const Matrix3X<double> dir = RimDirectionField(X, nodes, F, a, b);
  for (Eigen::Index i = 0; i < X.cols(); ++i) EXPECT_NEAR(std::abs(dir(2, i)), 1.0, 1e-12) << i;
  const ContractionFibres f = FibresFromRims(X, nodes, F, a, b);
  const std::set<std::pair<Index, Index>> got(f.segments.begin(), f.segments.end());
  EXPECT_EQ(got, LongitudinalTubeEdges(around, rings));
}

TEST(MuscleFibres, RimsOnSpindleCoverTheCapsAConstantDirectionDoesNot) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  Spindle(&V, &F);
  const Matrix3X<double> X = Positions(V);
  const std::vector<Index> nodes = AllNodes(X.cols());
  std::vector<Index> top, bottom;
  Caps(X, nodes, &top, &bottom);
  ASSERT_GT(top.size(), 3u);
  ASSERT_EQ(top.size(), bottom.size());
  const ContractionFibres by_rims = FibresFromRims(X, nodes, F, bottom, top);
  const ContractionFibres by_axis = FibresFromDirection(X, F, Eigen::Vector3d::UnitZ());
  auto uncovered = [&](const ContractionFibres& f) {
    std::vector<int> count(X.cols(), 0);
    for (const auto& [i, j] : f.segments) ++count[i], ++count[j];
    return static_cast<int>(std::count(count.begin(), count.end(), 0));
  };
  // Following the surface, every node of the spindle contracts; a constant
  // direction leaves the flat-ish caps near the tips without fibres.
  EXPECT_EQ(uncovered(by_rims), 0);
  EXPECT_GT(uncovered(by_axis), 10);
  // Both run along the spindle's axis overall.
  EXPECT_GT(std::abs(FibreAxis(X, by_rims).z()), 0.999);
  EXPECT_GT(std::abs(FibreAxis(X, by_axis).z()), 0.999);
  // Every rim fibre is within acos(0.8) of the meridian through its midpoint
  // (the tangent of the surface in the plane through the z axis).
  for (const auto& [i, j] : by_rims.segments) {
    const Eigen::Vector3d e = (X.col(j) - X.col(i)).normalized();
    const Eigen::Vector3d m = 0.5 * (X.col(i) + X.col(j));
    const Eigen::Vector3d radial = Eigen::Vector3d(m.x(), m.y(), 0).normalized();
    const Eigen::Vector3d hoop = Eigen::Vector3d::UnitZ().cross(radial);
    // Angle to the meridian plane: the hoop component is at most 0.6 (+ slack
    // for the chord vs. tangent and the averaging of the two ends).
    EXPECT_LT(std::abs(e.dot(hoop)), 0.7) << i << "-" << j;
  }
  EXPECT_GT(by_rims.size(), by_axis.size());
}

TEST(MuscleFibres, ValidationAndErrors) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  Tube(8, 3, 0.01, 0.005, &V, &F);
  const Matrix3X<double> X = Positions(V);
  const std::vector<Index> nodes = AllNodes(X.cols());
  ContractionFibres f = FibresFromDirection(X, F, Eigen::Vector3d::UnitZ());
  ASSERT_GT(f.size(), 0u);
  std::string error;
  EXPECT_TRUE(f.IsValid(static_cast<Index>(X.cols()), &error));
  EXPECT_FALSE(f.IsValid(3, &error));  // indices out of range
  ContractionFibres g = f;
  g.rest_length_m.pop_back();
  EXPECT_FALSE(g.IsValid(static_cast<Index>(X.cols()), &error));
  g = f;
  g.segments[0].second = g.segments[0].first;
  EXPECT_FALSE(g.IsValid(static_cast<Index>(X.cols()), &error));
  g = f;
  g.contracted_length_m[0] *= 0.5;
  EXPECT_FALSE(g.IsValid(static_cast<Index>(X.cols()), &error));
  g = f;
  g.rest_length_m[0] = -1;
  EXPECT_FALSE(g.IsValid(static_cast<Index>(X.cols()), &error));
  EXPECT_THROW(FibresFromDirection(X, F, Eigen::Vector3d::Zero()), std::invalid_argument);
  FibreOptions bad;
  bad.max_contraction = 1.0;
  EXPECT_THROW(FibresFromDirection(X, F, Eigen::Vector3d::UnitZ(), bad), std::invalid_argument);
  EXPECT_THROW(FibresFromDirectionField(X, nodes, F, Matrix3X<double>::Zero(3, 2)), std::invalid_argument);
  EXPECT_THROW(RimDirectionField(X, nodes, F, {}, {0}), std::invalid_argument);
  EXPECT_THROW(RimDirectionField(X, nodes, F, {0}, {999}), std::invalid_argument);
  const std::vector<Index> half(nodes.begin(), nodes.begin() + 8);  // triangles leave the region
  EXPECT_THROW(FibresFromDirectionField(X, half, F, Matrix3X<double>::Ones(3, 8)), std::invalid_argument);
}

TEST(MuscleFibres, ExtentAlongAxis) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  Tube(16, 5, 0.01, 0.004, &V, &F);
  const Matrix3X<double> X = Positions(V);
  const std::vector<Index> nodes = AllNodes(X.cols());
  EXPECT_NEAR(ExtentAlongAxis(X, nodes, Eigen::Vector3d(0, 0, 5)), 0.016, 1e-15);
  EXPECT_NEAR(ExtentAlongAxis(X, nodes, Eigen::Vector3d::UnitX()), 0.02, 1e-15);
  EXPECT_EQ(ExtentAlongAxis(X, {}, Eigen::Vector3d::UnitX()), 0.0);
  const ContractionFibres f = FibresFromDirection(X, F, Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(FibreAxis(X, f).z(), 1.0, 1e-12);
  EXPECT_EQ(FibreAxis(X, ContractionFibres{}).norm(), 0.0);
}

// ---------------------------------------------------------------- forces

// Spindle fibres and positions perturbed by up to 1 mm.
struct ForceScene {
  Matrix3X<double> X, x;
  ContractionFibres fibres;
};
ForceScene MakeForceScene() {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  Spindle(&V, &F);
  ForceScene s;
  s.X = Positions(V);
  s.fibres = SpindleFibres(s.X, F);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1e-3, 1e-3);
  s.x = s.X;
  for (Eigen::Index i = 0; i < s.x.size(); ++i) s.x.data()[i] += u(rng);
  return s;
}

TEST(MuscleForce, IsMinusEnergyGradient) {
  const ForceScene s = MakeForceScene();
  const double k = 7.0;
  Matrix3X<double> f = Matrix3X<double>::Zero(3, s.x.cols());
  AddContractionForces(s.x, s.fibres, k, &f);
  Matrix3X<double> x = s.x;
  const double h = 1e-7;
  double max_err = 0, max_f = 0;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double x0 = x.data()[i];
    x.data()[i] = x0 + h;
    const double ep = ContractionEnergy(x, s.fibres, k);
    x.data()[i] = x0 - h;
    const double em = ContractionEnergy(x, s.fibres, k);
    x.data()[i] = x0;
    max_err = std::max(max_err, std::abs(-(ep - em) / (2 * h) - f.data()[i]));
    max_f = std::max(max_f, std::abs(f.data()[i]));
  }
  ASSERT_GT(max_f, 1e-3);
  EXPECT_LT(max_err, 1e-6 * max_f) << "max |F| = " << max_f;
}

TEST(MuscleForce, NoNetForceOrTorque) {
  const ForceScene s = MakeForceScene();
  Matrix3X<double> f = Matrix3X<double>::Zero(3, s.x.cols());
  AddContractionForces(s.x, s.fibres, 11.0, &f);
  Eigen::Vector3d net = Eigen::Vector3d::Zero(), torque = Eigen::Vector3d::Zero();
  double scale = 0;
  for (Eigen::Index i = 0; i < f.cols(); ++i) {
    net += f.col(i);
    torque += Eigen::Vector3d(s.x.col(i)).cross(Eigen::Vector3d(f.col(i)));
    scale = std::max(scale, f.col(i).norm());
  }
  ASSERT_GT(scale, 1e-3);
  EXPECT_LT(net.norm(), 1e-12 * scale * f.cols());
  EXPECT_LT(torque.norm(), 1e-12 * scale * 0.03 * f.cols());
}

TEST(MuscleForce, ContractileAtRestAndZeroWhenInactive) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  Spindle(&V, &F);
  MuscleContraction<double> m;
  m.region = "spindle";
  m.fibres = SpindleFibres(Positions(V), F);
  m.k_N_per_m = 4.0;
  m.activation = Activation::Events(PiecewiseLinear({{1.0, 0.0}, {2.0, 1.0}}));
  const Matrix3X<double> X = Positions(V);
  Matrix3X<double> f = Matrix3X<double>::Zero(3, X.cols());
  AddMuscleContractionForces(m, X, 0.5, &f);  // before the activation starts
  EXPECT_EQ(f.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(ContractionStiffness(m, 0.5), 0.0);
  EXPECT_EQ(ContractionStiffness(m, 1.5), 2.0);
  // Half activation at rest: every segment pulls its ends together with
  // k a c_max L0 (one segment alone, so the sum over the mesh does not hide it).
  for (size_t s : {size_t(0), m.fibres.size() / 2, m.fibres.size() - 1}) {
    ContractionFibres one;
    one.segments = {m.fibres.segments[s]};
    one.rest_length_m = {m.fibres.rest_length_m[s]};
    one.contracted_length_m = {m.fibres.contracted_length_m[s]};
    MuscleContraction<double> single = m;
    single.fibres = one;
    f.setZero();
    AddMuscleContractionForces(single, X, 1.5, &f);
    const auto [i, j] = one.segments[0];
    const Eigen::Vector3d u = (X.col(i) - X.col(j)).normalized();
    EXPECT_NEAR(f.col(i).dot(u), -2.0 * 0.3 * one.rest_length_m[0], 1e-15);
    EXPECT_NEAR((f.col(i) - f.col(i).dot(u) * u).norm(), 0.0, 1e-15);
    EXPECT_EQ(Eigen::Vector3d(f.col(j)), Eigen::Vector3d(-f.col(i)));
  }
  // At the contracted length the force vanishes: a segment scaled by 0.7.
  Matrix3X<double> x = X;
  const auto [i, j] = m.fibres.segments[0];
  x.col(i) = X.col(j) + 0.7 * (X.col(i) - X.col(j));
  ContractionFibres one{{m.fibres.segments[0]}, {m.fibres.rest_length_m[0]}, {m.fibres.contracted_length_m[0]}, 0.3};
  f.setZero();
  AddContractionForces(x, one, 4.0, &f);
  EXPECT_LT(f.cwiseAbs().maxCoeff(), 1e-15);
}

TEST(MuscleForce, JetsCarryTheStiffnessDerivative) {
  using Jet = ceres::Jet<double, 1>;
  const ForceScene s = MakeForceScene();
  const MuscleContraction<double> m{"spindle", s.fibres, 3.0, Activation::Constant(0.5)};
  MuscleContraction<Jet> mj = CastMuscleContraction<Jet>(m);
  mj.k_N_per_m.v[0] = 1.0;  // d/dk
  const Matrix3X<Jet> xj = s.x.cast<Jet>();
  Matrix3X<Jet> fj = Matrix3X<Jet>::Constant(3, s.x.cols(), Jet(0.0));
  AddMuscleContractionForces(mj, xj, 1.0, &fj);
  Matrix3X<double> f = Matrix3X<double>::Zero(3, s.x.cols());
  AddMuscleContractionForces(m, s.x, 1.0, &f);
  // F is linear in k: dF/dk = F / k, and k(t) = 0.5 k.
  for (Eigen::Index i = 0; i < f.size(); ++i) {
    EXPECT_NEAR(fj.data()[i].a, f.data()[i], 1e-15);
    EXPECT_NEAR(fj.data()[i].v[0], f.data()[i] / 3.0, 1e-14);
  }
  // At k = 0 the value is 0 but the derivative is not.
  mj.k_N_per_m = Jet(0.0, 0);
  fj.setConstant(Jet(0.0));
  AddMuscleContractionForces(mj, xj, 1.0, &fj);
  double max_v = 0;
  for (Eigen::Index i = 0; i < fj.size(); ++i) {
    EXPECT_EQ(fj.data()[i].a, 0.0);
    max_v = std::max(max_v, std::abs(fj.data()[i].v[0]));
  }
  EXPECT_GT(max_v, 1e-4);
}

// ---------------------------------------------------------------- a whole muscle

// An isolated incompressible spindle muscle, 6 cm by 2 cm, 642 nodes:
// shape memory 50 N/m, contraction 1 N/m per segment (max_contraction 0.3),
// in a viscous medium. Activation: ramp to 1 over 50 ms, hold until 0.25 s
// (settled: a stiffer medium gives the same length), back to 0 at 0.3 s;
// the shape memory brings it back by 0.8 s.
struct MuscleScene {
  Model<double> model;
  MuscleContraction<double> muscle;
};
MuscleScene MakeMuscleScene() {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  Spindle(&V, &F);
  ModelBuilder b;
  RegionParameters p;
  p.kind = RegionKind::kMuscular;
  p.mass_kg = 0.0126;  // 1000 kg/m^3 times 4/3 pi (1 cm)^2 (3 cm)
  p.k_elasticity_N_per_m = 50.0;
  p.damping_N_s_per_m = 0.001;
  p.require_closed = true;
  const int r = b.AddRegion("biceps", V, F, p);
  b.AddCompartment("biceps", {"biceps"});
  MuscleScene s;
  s.model = b.Build();
  const std::vector<Index>& elements = b.RegionElements(r);
  std::vector<Index> top, bottom;
  Caps(s.model.x, elements, &top, &bottom);
  s.muscle.region = "biceps";
  s.muscle.fibres = FibresFromRims(s.model.x, elements, s.model.regions[r].triangles, bottom, top);
  s.muscle.k_N_per_m = 1.0;
  s.muscle.activation = Activation::Events(PiecewiseLinear({{0.0, 0.0}, {0.05, 1.0}, {0.25, 1.0}, {0.3, 0.0}}));
  return s;
}

struct Shape {
  double length_m, width_x_m, width_y_m, volume_m3;
  Eigen::Vector3d centroid_m;
};
Shape Measure(const Model<double>& m, const Eigen::Vector3d& axis) {
  const std::vector<Index>& e = m.regions[0].elements;
  Shape s;
  s.length_m = ExtentAlongAxis(m.x, e, axis);
  s.width_x_m = ExtentAlongAxis(m.x, e, Eigen::Vector3d::UnitX());
  s.width_y_m = ExtentAlongAxis(m.x, e, Eigen::Vector3d::UnitY());
  s.volume_m3 = SurfaceVolume(m.x, m.regions[0].triangles);
  s.centroid_m = m.x.rowwise().mean();
  return s;
}

void ExpectContractsAndRelaxes(const Shape& rest, const Shape& contracted, const Shape& relaxed) {
  EXPECT_LT(contracted.length_m, 0.95 * rest.length_m);  // >= 5% shorter along the fibres
  EXPECT_GT(contracted.width_x_m, 1.02 * rest.width_x_m);  // and thicker across them
  EXPECT_GT(contracted.width_y_m, 1.02 * rest.width_y_m);
  EXPECT_LT(std::abs(contracted.volume_m3 - rest.volume_m3), 1e-9 * rest.volume_m3);
  EXPECT_LT(std::abs(relaxed.volume_m3 - rest.volume_m3), 1e-9 * rest.volume_m3);
  EXPECT_NEAR(relaxed.length_m, rest.length_m, 0.02 * rest.length_m);  // back after relaxation
  // No net force: the centre of mass (uniform masses by symmetry) stays put.
  EXPECT_LT((contracted.centroid_m - rest.centroid_m).norm(), 1e-6);
}

// Until Model<T>::muscles is wired into the step, the contraction enters the
// real Simulator as two Linear Actuator Forces per segment with constant
// stiffness k and moving targets: for end i, target'_i = P_i - a(t) (P_i -
// target_i) gives -k (P_i - target'_i) = -k a(t) (P_i - target_i), exactly the
// contraction LAF; the actuator on j is its reaction (F_j = -F_i).
std::vector<LinearActuator<double>> ContractionAsActuators(const MuscleContraction<double>& m) {
  std::vector<LinearActuator<double>> out;
  for (size_t s = 0; s < m.fibres.size(); ++s) {
    const auto [i, j] = m.fibres.segments[s];
    const double Lc = m.fibres.contracted_length_m[s];
    const Activation activation = m.activation;
    for (int end = 0; end < 2; ++end) {
      const Index self = end == 0 ? i : j, other = end == 0 ? j : i;
      LinearActuator<double> a;
      a.name = m.region + ".contraction";
      a.element = self;
      a.k_N_per_m = m.k_N_per_m;
      a.target_kind = LinearActuator<double>::TargetKind::kFunction;
      a.target_function = [self, other, Lc, activation](const Matrix3X<double>& x, double t_s) {
        const Eigen::Vector3d d = x.col(self) - x.col(other);
        const double L = d.norm();
        return Eigen::Vector3d(x.col(self) - (L > 0 ? activation(t_s) * (L - Lc) / L : 0.0) * d);
      };
      out.push_back(std::move(a));
    }
  }
  return out;
}

TEST(MuscleStep, ActuatorFormMatchesTheKernel) {
  const ForceScene s = MakeForceScene();
  const MuscleContraction<double> m{"spindle", s.fibres, 3.0, Activation::Constant(0.4)};
  Matrix3X<double> f = Matrix3X<double>::Zero(3, s.x.cols()), g = f;
  AddMuscleContractionForces(m, s.x, 1.0, &f);
  for (const LinearActuator<double>& a : ContractionAsActuators(m))
    g.col(a.element) -= a.k_N_per_m * (s.x.col(a.element) - a.target_function(s.x, 1.0));
  EXPECT_LT((f - g).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(MuscleStep, IncompressibleSpindleShortensAndThickens) {
  MuscleScene scene = MakeMuscleScene();
  Model<double>& m = scene.model;
  for (auto& a : ContractionAsActuators(scene.muscle)) m.actuators.push_back(std::move(a));
  const Eigen::Vector3d axis = FibreAxis(m.x, scene.muscle.fibres);
  ASSERT_GT(std::abs(axis.z()), 0.999);
  const Shape rest = Measure(m, axis);
  SimulationOptions o;
  o.time_step_s = 2e-4;
  Simulator<double> sim(&m, o);
  for (int step = 0; step < 1250; ++step) ASSERT_TRUE(sim.Step()) << sim.stop_reason().what;
  const Shape contracted = Measure(m, axis);  // t = 0.25 s
  for (int step = 0; step < 2750; ++step) ASSERT_TRUE(sim.Step()) << sim.stop_reason().what;
  const Shape relaxed = Measure(m, axis);  // t = 0.8 s
  ExpectContractsAndRelaxes(rest, contracted, relaxed);
  std::cout << "spindle: " << scene.muscle.fibres.size() << " fibre segments; length " << rest.length_m
            << " -> " << contracted.length_m << " m (" << 100 * (1 - contracted.length_m / rest.length_m)
            << "% shorter), width " << rest.width_x_m << " -> " << contracted.width_x_m << " m, relaxed "
            << relaxed.length_m << " m, volume error "
            << std::abs(contracted.volume_m3 - rest.volume_m3) / rest.volume_m3 << "\n";
}

#if defined(RESPIRA_SIM_HAS_MUSCLES)
// The same, through Simulator once Model<T>::muscles is wired into the step.
TEST(MuscleEndToEnd, IncompressibleSpindleShortensAndThickens) {
  MuscleScene scene = MakeMuscleScene();
  Model<double>& m = scene.model;
  m.muscles.push_back(scene.muscle);
  const Eigen::Vector3d axis = FibreAxis(m.x, scene.muscle.fibres);
  const Shape rest = Measure(m, axis);
  SimulationOptions o;
  o.time_step_s = 2e-4;
  o.duration_s = 0.8;
  o.monitor_every_n_steps = 50;
  Simulator<double> sim(&m, o);
  Shape contracted{};
  bool seen = false;
  const SimulationSummary summary = sim.Run([&](const Simulator<double>& s) {
    if (s.steps() == 1250) {
      contracted = Measure(s.model(), axis);
      seen = true;
    }
    return true;
  });
  ASSERT_TRUE(summary.IsSolutionUsable()) << summary.FullReport();
  ASSERT_TRUE(seen);
  ExpectContractsAndRelaxes(rest, contracted, Measure(m, axis));
}
#endif

}  // namespace
}  // namespace respira::sim
