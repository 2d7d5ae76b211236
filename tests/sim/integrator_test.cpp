// Integrators against closed-form solutions: free fall in a viscous medium,
// the LAF oscillator (period and orders of convergence) and the damped
// oscillator.
#include <cmath>

#include <gtest/gtest.h>

#include "sim_test_util.h"

namespace respira::sim {
namespace {

using testing::PointMass;

Model<double> Oscillator(double m, double k, double x0, double c = 0.0) {
  Model<double> model = PointMass(m, Eigen::Vector3d(x0, 0, 0), Eigen::Vector3d::Zero(), c);
  LinearActuator<double> laf;
  laf.name = "spring";
  laf.element = 0;
  laf.k_N_per_m = k;
  laf.target_point_m.setZero();
  model.actuators.push_back(laf);
  return model;
}

double RunTo(Model<double>* model, IntegratorType integrator, double dt, double t_end,
             std::vector<std::pair<double, double>>* samples = nullptr) {
  SimulationOptions o;
  o.time_step_s = dt;
  o.duration_s = t_end;
  o.integrator = integrator;
  o.monitor_every_n_steps = 1;
  o.guard.estimate_critical_time_step = false;
  Simulator<double> s(model, o);
  s.Run([&](const Simulator<double>& sim) {
    if (samples) samples->emplace_back(sim.time_s(), sim.model().x(0, 0));
    return true;
  });
  return model->x(0, 0);
}

TEST(Integrator, FreeFallInViscousMediumMatchesClosedForm) {
  // m dv/dt = m g - c v, v(0) = 0:  z(t) = (m g / c) (t - (m / c)(1 - exp(-c t / m))).
  const double m = 0.5, c = 0.8, g = -9.81, T = 2.0;
  const double tau = m / c;
  const double exact = (m * g / c) * (T - tau * (1 - std::exp(-T / tau)));
  for (IntegratorType integ : {IntegratorType::kSymplecticEuler, IntegratorType::kVelocityVerlet}) {
    for (double dt : {1e-2, 1e-3, 1e-4}) {
      Model<double> model = PointMass(m, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), c);
      model.gravity_m_per_s2 = Eigen::Vector3d(0, 0, g);
      SimulationOptions o;
      o.time_step_s = dt;
      o.duration_s = T;
      o.integrator = integ;
      o.guard.estimate_critical_time_step = false;
      Simulator<double> s(&model, o);
      s.Run();
      // |error| <= C dt with C = |g| T (a bound on the first-order term
      // g T dt / 2 of symplectic Euler, with a factor 2 of margin).
      const double C = std::abs(g) * T;
      EXPECT_LE(std::abs(model.x(2, 0) - exact), C * dt)
          << IntegratorTypeToString(integ) << " dt=" << dt;
      EXPECT_NEAR(model.x(0, 0), 0.0, 1e-15);
    }
  }
}

TEST(Integrator, LafOscillatorPeriod) {
  // F = -k (P - target): period 2 pi sqrt(m / k).
  const double m = 2.0, k = 50.0;
  const double period = 2 * M_PI * std::sqrt(m / k);
  for (IntegratorType integ : {IntegratorType::kSymplecticEuler, IntegratorType::kVelocityVerlet}) {
    Model<double> model = Oscillator(m, k, 0.01);
    std::vector<std::pair<double, double>> xs;
    RunTo(&model, integ, 1e-4, 3.1 * period, &xs);
    // Downward zero crossings, linearly interpolated.
    std::vector<double> crossings;
    for (size_t i = 1; i < xs.size(); ++i)
      if (xs[i - 1].second > 0 && xs[i].second <= 0) {
        const double f = xs[i - 1].second / (xs[i - 1].second - xs[i].second);
        crossings.push_back(xs[i - 1].first + f * (xs[i].first - xs[i - 1].first));
      }
    ASSERT_GE(crossings.size(), 3u);
    const double measured = (crossings[2] - crossings[0]) / 2;
    EXPECT_NEAR(measured / period, 1.0, 1e-5) << IntegratorTypeToString(integ);
  }
}

double OrderOfConvergence(IntegratorType integ) {
  const double m = 1.0, k = 25.0, x0 = 0.02, T = 1.7;
  const double w = std::sqrt(k / m);
  const double exact = x0 * std::cos(w * T);
  std::vector<double> errors;
  for (double dt : {1e-3, 5e-4, 2.5e-4}) {
    Model<double> model = Oscillator(m, k, x0);
    errors.push_back(std::abs(RunTo(&model, integ, dt, T) - exact));
  }
  const double p1 = std::log2(errors[0] / errors[1]);
  const double p2 = std::log2(errors[1] / errors[2]);
  EXPECT_NEAR(p1, p2, 0.1) << "orders disagree between refinements";
  return 0.5 * (p1 + p2);
}

TEST(Integrator, SymplecticEulerIsFirstOrder) {
  EXPECT_NEAR(OrderOfConvergence(IntegratorType::kSymplecticEuler), 1.0, 0.1);
}

TEST(Integrator, VelocityVerletIsSecondOrder) {
  EXPECT_NEAR(OrderOfConvergence(IntegratorType::kVelocityVerlet), 2.0, 0.1);
}

TEST(Integrator, DampedOscillatorDecaysAsAnalytic) {
  // m x'' + c x' + k x = 0, x(0) = x0, x'(0) = 0 (underdamped).
  const double m = 1.0, k = 40.0, c = 0.8, x0 = 0.01;
  const double w0 = std::sqrt(k / m), zeta = c / (2 * std::sqrt(k * m));
  const double wd = w0 * std::sqrt(1 - zeta * zeta);
  auto exact = [&](double t) {
    return x0 * std::exp(-zeta * w0 * t) * (std::cos(wd * t) + zeta * w0 / wd * std::sin(wd * t));
  };
  for (IntegratorType integ : {IntegratorType::kSymplecticEuler, IntegratorType::kVelocityVerlet}) {
    Model<double> model = Oscillator(m, k, x0, c);
    std::vector<std::pair<double, double>> xs;
    RunTo(&model, integ, 1e-4, 5.0, &xs);
    double max_err = 0;
    for (const auto& [t, x] : xs) max_err = std::max(max_err, std::abs(x - exact(t)));
    // 1e-3 of the amplitude for the first-order scheme, 1e-6 for the second.
    const double tol = integ == IntegratorType::kSymplecticEuler ? 1e-3 * x0 : 1e-6 * x0;
    EXPECT_LT(max_err, tol) << IntegratorTypeToString(integ);
    // The envelope after 5 s: exp(-zeta w0 t) = exp(-2) of the start.
    EXPECT_NEAR(std::abs(exact(5.0)), std::abs(xs.back().second), tol);
  }
}

}  // namespace
}  // namespace respira::sim
