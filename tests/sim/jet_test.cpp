// The templated step runs with ceres::Jet: exact derivatives through time.
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "sim_test_util.h"

namespace respira::sim {
namespace {

using Jet = ceres::Jet<double, 1>;

// A compressible, contact-free scene: an elastic sphere under gravity and a
// local push, in a viscous medium.
Model<double> Scene(double k) {
  testing::SphereSpec spec;
  spec.k_N_per_m = k;
  spec.damping_N_s_per_m = 0.002;
  Model<double> m = testing::ElasticSphere(spec);
  m.gravity_m_per_s2 = Eigen::Vector3d(0, 0, -9.81);
  LocalForce push;
  push.name = "push";
  push.elements = {0, 1, 2};
  push.force_N = Eigen::Vector3d(0.02, -0.01, 0.03);
  push.factor = PiecewiseLinear({{0.0, 0.0}, {0.05, 1.0}});
  m.local_forces.push_back(push);
  return m;
}

template <typename T>
Vec3<T> NodeAfter200Steps(Model<T> m, IntegratorType integrator) {
  SimulationOptions o;
  o.time_step_s = 5e-4;
  o.duration_s = 200 * o.time_step_s;
  o.integrator = integrator;
  o.guard.estimate_critical_time_step = false;
  Simulator<T> s(&m, o);
  const SimulationSummary summary = s.Run();
  EXPECT_EQ(summary.steps, 200);
  return m.x.col(5);
}

TEST(JetSimulation, DerivativeWrtStiffnessMatchesCentralDifferences) {
  const double k = 80.0;
  for (IntegratorType integ : {IntegratorType::kSymplecticEuler, IntegratorType::kVelocityVerlet}) {
    Model<Jet> mj = CastModel<Jet>(Scene(k));
    mj.regions[0].memory.k_elasticity_N_per_m = Jet(k, 0);
    const Vec3<Jet> pj = NodeAfter200Steps(mj, integ);
    const double h = 1e-5 * k;
    const Vec3<double> pp = NodeAfter200Steps(Scene(k + h), integ);
    const Vec3<double> pm = NodeAfter200Steps(Scene(k - h), integ);
    for (int c = 0; c < 3; ++c) {
      const double fd = (pp(c) - pm(c)) / (2 * h);
      ASSERT_GT(std::abs(fd), 1e-9) << "the node must depend on k";
      EXPECT_NEAR(pj(c).v[0] / fd, 1.0, 1e-6) << IntegratorTypeToString(integ) << " axis " << c;
      EXPECT_NEAR(pj(c).a, NodeAfter200Steps(Scene(k), integ)(c), 1e-15);
    }
  }
}

TEST(JetSimulation, IncompressibleDerivativeMatchesCentralDifferences) {
  // Through the cubic projection (one Newton step gives exact derivatives).
  const double k = 80.0;
  auto scene = [](double kk) {
    Model<double> m = Scene(kk);
    testing::SphereSpec spec;
    spec.k_N_per_m = kk;
    spec.incompressible = true;
    spec.damping_N_s_per_m = 0.002;
    Model<double> mi = testing::ElasticSphere(spec);
    mi.local_forces = m.local_forces;
    mi.gravity_m_per_s2 = m.gravity_m_per_s2;
    return mi;
  };
  Model<Jet> mj = CastModel<Jet>(scene(k));
  mj.regions[0].memory.k_elasticity_N_per_m = Jet(k, 0);
  const Vec3<Jet> pj = NodeAfter200Steps(mj, IntegratorType::kSymplecticEuler);
  const double h = 1e-5 * k;
  const Vec3<double> pp = NodeAfter200Steps(scene(k + h), IntegratorType::kSymplecticEuler);
  const Vec3<double> pm = NodeAfter200Steps(scene(k - h), IntegratorType::kSymplecticEuler);
  for (int c = 0; c < 3; ++c) {
    const double fd = (pp(c) - pm(c)) / (2 * h);
    EXPECT_NEAR(pj(c).v[0] / fd, 1.0, 1e-5) << "axis " << c;
  }
}

}  // namespace
}  // namespace respira::sim
