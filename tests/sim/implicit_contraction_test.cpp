// SimulationOptions::implicit_contraction (step/implicit_contraction.h): one
// node on a contraction LAF at ten times the explicit critical step follows
// the implicit-Euler recurrence of the oscillator and converges to its
// target, where the explicit scheme diverges; with damping it matches the
// recurrence with the damper explicit; with full lumping it is the explicit
// step with the inertia m + h^2 k (undamped, stable); Jets carry the exact
// derivative; and the critical-step estimate leaves the implicit LAFs out.
#include <gtest/gtest.h>

#include <ceres/jet.h>

#include <cmath>
#include <string>

#include "respira/sim/muscle.h"
#include "respira/sim/simulator.h"

namespace respira::sim {
namespace {

// Element 0 fixed at the origin, element 1 (mass m, damping c) free at
// (L0, 0, 0), one contraction segment (0, 1) with k, fully active from t = 0,
// contracted length Lc = 0.7 L0. Along x the LAF is F = -k (x - Lc): a
// linear oscillator about Lc, and the segment keeps its direction (the
// motion stays on the x axis), so the target P* = (Lc, 0, 0) is exact.
constexpr double kMass = 0.5, kLength = 0.02, kK = 360.0, kLc = 0.7 * kLength;

template <typename T>
Model<T> OneNodeOnAnLaf(const T& k, double damping) {
  Model<T> model;
  model.x.resize(3, 2);
  model.x.col(0).setZero();
  model.x.col(1) = Vec3<T>(T(kLength), T(0), T(0));
  model.v.setZero(3, 2);
  model.x_rest = Matrix3X<double>::Zero(3, 2);
  model.x_rest(0, 1) = kLength;
  model.mass_kg = {T(1.0), T(kMass)};
  model.damping_N_s_per_m = {T(0.0), T(damping)};
  model.fixed = {1, 0};
  model.gravity_m_per_s2.setZero();
  MuscleContraction<T> mc;
  mc.region = "muscle";
  mc.fibres.segments = {{0, 1}};
  mc.fibres.max_contraction = T(0.3);
  mc.fibres.rest_length_m = {kLength};
  mc.fibres.contracted_length_m = {T(kLc)};
  mc.k_N_per_m = k;
  mc.activation = ActivationT<T>::Constant(T(1));
  model.muscles.push_back(mc);
  return model;
}

SimulationOptions Options(double dt, bool implicit, double lumping = 0.0) {
  SimulationOptions o;
  o.time_step_s = dt;
  o.implicit_contraction = implicit;
  o.implicit_contraction_lumping = lumping;
  o.guard.enabled = false;  // the explicit run must be free to diverge
  o.guard.estimate_critical_time_step = false;
  return o;
}

const double kCritical = 2 * std::sqrt(kMass / kK);  // explicit limit 2 sqrt(m/k)

TEST(ImplicitContraction, OneNodeFollowsTheImplicitEulerRecurrenceAtTenTimesTheCriticalStep) {
  const double h = 10 * kCritical, s = h * h * kK / kMass;  // s = 400
  // Backward Euler on m e'' = -k e from e_0 = E, v_0 = 0: e_n = E r^n cos(n theta)
  // with r = sqrt(m / (m + h^2 k)) = cos(theta) (the roots of
  // (m + h^2 k) l^2 - 2 m l + m = 0 are r e^(+-i theta)).
  const double E = kLength - kLc, r = 1 / std::sqrt(1 + s), theta = std::acos(r);
  Model<double> model = OneNodeOnAnLaf(kK, 0.0);
  Simulator<double> sim(&model, Options(h, true));
  double previous = E;
  for (int n = 1; n <= 12; ++n) {
    ASSERT_TRUE(sim.Step());
    const double e = model.x(0, 1) - kLc;
    EXPECT_NEAR(e, E * std::pow(r, n) * std::cos(n * theta), 1e-12 * E) << "step " << n;
    EXPECT_EQ(model.x(1, 1), 0.0);
    EXPECT_EQ(model.x(2, 1), 0.0);
    // Converges: the distance to the target shrinks at every step (checked
    // while it is well above round-off), and the swing past the target is at
    // most E / (1 + s) = 0.25% of the start.
    if (n <= 6) {
      EXPECT_LT(std::abs(e), std::abs(previous)) << "step " << n;
    }
    EXPECT_LE(std::abs(e), E / (1 + s) * (1 + 1e-12)) << "step " << n;
    previous = e;
  }
  EXPECT_LT(std::abs(model.x(0, 1) - kLc), 1e-15);

  // The explicit scheme at the same step diverges (|e| grows each step by
  // about s - 2 = 398).
  Model<double> explicit_model = OneNodeOnAnLaf(kK, 0.0);
  Simulator<double> explicit_sim(&explicit_model, Options(h, false));
  for (int n = 0; n < 3; ++n) explicit_sim.Step();
  EXPECT_GT(std::abs(explicit_model.x(0, 1) - kLc), 1e6 * E);
}

TEST(ImplicitContraction, WithDampingMatchesTheRecurrenceWithAnExplicitDamper) {
  // v' = (v + h/m (-c v - k e)) / (1 + h^2 k / m),  e' = e + h v'.
  const double h = 3 * kCritical, c = 2.0;
  Model<double> model = OneNodeOnAnLaf(kK, c);
  Simulator<double> sim(&model, Options(h, true));
  double e = kLength - kLc, v = 0.0;
  for (int n = 1; n <= 200; ++n) {
    ASSERT_TRUE(sim.Step());
    v = (v + h / kMass * (-c * v - kK * e)) / (1 + h * h * kK / kMass);
    e += h * v;
    ASSERT_NEAR(model.x(0, 1) - kLc, e, 1e-12 * kLength) << "step " << n;
    ASSERT_NEAR(model.v(0, 1), v, 1e-12 * kLength / h) << "step " << n;
  }
  EXPECT_LT(std::abs(e), 1e-9 * kLength);  // at rest on the target
}

TEST(ImplicitContraction, FullLumpingIsTheExplicitStepWithTheInertiaMPlusH2K) {
  // lumping 1: v' = v + h F / (m + h^2 k), e' = e + h v': no numerical
  // damping, stable at 10x the critical step; with c = 0 the quantity
  // (m + h^2 k) v^2 + k e (e - h v) is invariant (the discrete energy of
  // symplectic Euler with mass m + h^2 k).
  const double h = 10 * kCritical, m_eff = kMass + h * h * kK;
  Model<double> model = OneNodeOnAnLaf(kK, 0.0);
  Simulator<double> sim(&model, Options(h, true, 1.0));
  double e = kLength - kLc, v = 0.0;
  const double E = kLength - kLc, invariant = kK * E * E;
  for (int n = 1; n <= 500; ++n) {
    ASSERT_TRUE(sim.Step());
    v += h * (-kK * e) / m_eff;
    e += h * v;
    ASSERT_NEAR(model.x(0, 1) - kLc, e, 1e-12 * kLength) << "step " << n;
    const double en = model.x(0, 1) - kLc, vn = model.v(0, 1);
    ASSERT_NEAR(m_eff * vn * vn + kK * en * (en - h * vn), invariant, 1e-9 * invariant) << "step " << n;
  }
}

TEST(ImplicitContraction, VelocityVerletTakesTheSameKickWithAHalfFirstKick) {
  // The model's v is the half-step velocity: a first kick of h/2, then h,
  // each v' = v + tau F w - h^2 K w v with w = 1 / (m + h^2 k).
  const double h = 10 * kCritical, w = 1 / (kMass + h * h * kK);
  Model<double> model = OneNodeOnAnLaf(kK, 0.0);
  SimulationOptions o = Options(h, true);
  o.integrator = IntegratorType::kVelocityVerlet;
  Simulator<double> sim(&model, o);
  double e = kLength - kLc, v = 0.0;
  for (int n = 1; n <= 8; ++n) {
    ASSERT_TRUE(sim.Step());
    v += (n == 1 ? 0.5 * h : h) * (-kK * e) * w - h * h * kK * w * v;
    e += h * v;
    ASSERT_NEAR(model.x(0, 1) - kLc, e, 1e-12 * kLength) << "step " << n;
  }
  EXPECT_LT(std::abs(e), 1e-9 * kLength);  // converged, as backward Euler
}

TEST(ImplicitContraction, BadLumpingIsRefused) {
  SimulationOptions o;
  o.implicit_contraction_lumping = 1.5;
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("implicit_contraction_lumping"), std::string::npos) << error;
}

TEST(ImplicitContraction, JetDerivativeWithRespectToKIsExact) {
  // d x_n / dk from a Jet run against central differences of double runs.
  using J = ceres::Jet<double, 1>;
  const double h = 10 * kCritical, dk = 1e-4 * kK;
  J k(kK, 0);
  Model<J> jm = OneNodeOnAnLaf<J>(k, 0.5);
  Simulator<J> js(&jm, Options(h, true));
  Model<double> plus = OneNodeOnAnLaf(kK + dk, 0.5), minus = OneNodeOnAnLaf(kK - dk, 0.5);
  Simulator<double> sp(&plus, Options(h, true)), sm(&minus, Options(h, true));
  Model<double> value = OneNodeOnAnLaf(kK, 0.5);
  Simulator<double> sv(&value, Options(h, true));
  for (int n = 1; n <= 3; ++n) {
    ASSERT_TRUE(js.Step());
    ASSERT_TRUE(sp.Step());
    ASSERT_TRUE(sm.Step());
    ASSERT_TRUE(sv.Step());
    EXPECT_NEAR(jm.x(0, 1).a, value.x(0, 1), 1e-15 * kLength) << "step " << n;  // the same values
    const double central = (plus.x(0, 1) - minus.x(0, 1)) / (2 * dk);
    EXPECT_NEAR(jm.x(0, 1).v[0], central, 1e-6 * std::abs(central) + 1e-15) << "step " << n;
    EXPECT_NE(jm.x(0, 1).v[0], 0.0);
  }
}

TEST(ImplicitContraction, CriticalStepLeavesTheImplicitLafsOut) {
  // With an LAF k_laf = 40 N/m on the node as well, the explicit estimate is
  // 2 sqrt(m / (k_laf + k)); with the contraction implicit, 2 sqrt(m / k_laf).
  constexpr double kLaf = 40.0;
  auto with_laf = [&] {
    Model<double> m = OneNodeOnAnLaf(kK, 0.0);
    LinearActuator<double> laf;
    laf.element = 1;
    laf.target_point_m = Eigen::Vector3d(kLength, 0, 0);
    laf.k_N_per_m = kLaf;
    m.actuators.push_back(laf);
    return m;
  };
  Model<double> a = with_laf(), b = with_laf();
  Simulator<double> explicit_sim(&a, Options(1e-3, false)), implicit_sim(&b, Options(1e-3, true));
  const double explicit_limit = 2 * std::sqrt(kMass / (kLaf + kK)), implicit_limit = 2 * std::sqrt(kMass / kLaf);
  EXPECT_NEAR(explicit_sim.EstimateCriticalTimeStep(), explicit_limit, 1e-6 * explicit_limit);
  EXPECT_NEAR(implicit_sim.EstimateCriticalTimeStep(), implicit_limit, 1e-6 * implicit_limit);
  // And the implicit run is stable at 1.9x the explicit limit (0.95 of the
  // implicit one), and settles between the two targets: x = (k Lc + k_laf L0) / (k + k_laf).
  Model<double> c = with_laf();
  SimulationOptions o = Options(0.95 * implicit_limit, true);
  c.damping_N_s_per_m[1] = 1.0;
  Simulator<double> s(&c, o);
  for (int n = 0; n < 2000; ++n) ASSERT_TRUE(s.Step());
  EXPECT_NEAR(c.x(0, 1), (kK * kLc + kLaf * kLength) / (kK + kLaf), 1e-9);
}

}  // namespace
}  // namespace respira::sim
