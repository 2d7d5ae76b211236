// The templated step runs with ceres::Jet: exact derivatives through time.
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <random>

#include "respira/sim/step/forces.h"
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

TEST(JetSimulation, EightTangentsOfDampingMassAndGravityMatchCentralDifferences) {
  // Jet<double, 8> (the per-node passes' Jet helpers, jet_pack.h) through
  // the field forces (m g - c v), the integration (F / m, both integrators)
  // and the compartment's projection (grad V / m): tangents 0..3 seeded on
  // k, the damping and the mass of every element, and gravity's z; 4..7
  // stay zero.
  using J8 = ceres::Jet<double, 8>;
  const double k = 80.0, c = 0.002, g = -9.81;
  auto scene = [&](double kk, double cc, double mass_scale, double gz) {
    testing::SphereSpec spec;
    spec.k_N_per_m = kk;
    spec.incompressible = true;
    spec.damping_N_s_per_m = cc;
    Model<double> m = testing::ElasticSphere(spec);
    for (double& mi : m.mass_kg) mi *= mass_scale;
    m.gravity_m_per_s2 = Eigen::Vector3d(0, 0, gz);
    m.local_forces = Scene(kk).local_forces;
    return m;
  };
  for (IntegratorType integ : {IntegratorType::kSymplecticEuler, IntegratorType::kVelocityVerlet}) {
    Model<J8> mj = CastModel<J8>(scene(k, c, 1.0, g));
    mj.regions[0].memory.k_elasticity_N_per_m.v[0] = 1.0;
    for (J8& ci : mj.damping_N_s_per_m) ci.v[1] = 1.0;
    for (J8& mi : mj.mass_kg) mi.v[2] = mi.a;  // d/d(mass scale) at 1
    mj.gravity_m_per_s2(2).v[3] = 1.0;
    const Vec3<J8> pj = NodeAfter200Steps(mj, integ);
    const double hk = 1e-5 * k, hc = 1e-5 * c, hs = 1e-5, hg = 1e-5 * std::abs(g);
    const Vec3<double> d[4] = {
        (NodeAfter200Steps(scene(k + hk, c, 1, g), integ) - NodeAfter200Steps(scene(k - hk, c, 1, g), integ)) /
            (2 * hk),
        (NodeAfter200Steps(scene(k, c + hc, 1, g), integ) - NodeAfter200Steps(scene(k, c - hc, 1, g), integ)) /
            (2 * hc),
        (NodeAfter200Steps(scene(k, c, 1 + hs, g), integ) - NodeAfter200Steps(scene(k, c, 1 - hs, g), integ)) /
            (2 * hs),
        (NodeAfter200Steps(scene(k, c, 1, g + hg), integ) - NodeAfter200Steps(scene(k, c, 1, g - hg), integ)) /
            (2 * hg)};
    for (int s = 0; s < 4; ++s) {
      // Relative to the largest component: the node moves mostly along one axis.
      const double scale = d[s].cwiseAbs().maxCoeff();
      ASSERT_GT(scale, 1e-12) << "the node must depend on parameter " << s;
      for (int a = 0; a < 3; ++a)
        EXPECT_NEAR(pj(a).v[s] / scale, d[s](a) / scale, 1e-5)
            << IntegratorTypeToString(integ) << " tangent " << s << " axis " << a;
    }
    for (int s = 4; s < 8; ++s)
      for (int a = 0; a < 3; ++a) EXPECT_EQ(pj(a).v[s], 0.0);
  }
}

// Shape-memory forces of a cast sphere region on positions x (Jets), through
// the vectorised kernel (JetPack lanes) unless rest_tangent puts a tangent
// into the rest coordinates, which sends every node down the scalar path.
template <typename J>
Matrix3X<J> JetShapeMemoryForces(const Model<double>& m, const Matrix3X<J>& x, const J& k, double rest_tangent) {
  Model<J> mj = CastModel<J>(m);
  Region<J>& region = mj.regions[0];
  region.memory.k_elasticity_N_per_m = k;
  region.memory.alpha_m[0].v[0] = rest_tangent;
  Matrix3X<J> self = Matrix3X<J>::Zero(3, static_cast<Eigen::Index>(region.elements.size()));
  Matrix3X<J> ring = Matrix3X<J>::Zero(3, static_cast<Eigen::Index>(region.memory.ring.size()));
  Matrix3X<J> force = Matrix3X<J>::Zero(3, x.cols());
  const ShapeMemoryOrder order = MakeShapeMemoryOrder(region.memory, internal::kPackLanes);
  AddShapeMemoryForces(region, x, ParallelOptions{}, &self, &ring, &force, &order);
  return force;
}

TEST(JetSimulation, VectorisedShapeMemoryTangentsMatchCentralDifferencesAndTheScalarPath) {
  // Four tangents: three random directions of the positions and dk. The
  // Jets of the vectorised kernel (lanes of four nodes, tangents beside the
  // values) against central differences of the double forces, and against
  // the scalar Jet kernel.
  using J4 = ceres::Jet<double, 4>;
  testing::SphereSpec spec;
  spec.subdivisions = 3;  // 642 nodes, valences 5 and 6: full groups and a remainder
  const Model<double> m = testing::ElasticSphere(spec);
  const int n = m.num_elements();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Matrix3X<double> x = m.x, dir[3];
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) x(c, i) += 2e-3 * u(rng);  // deformed: forces of order k * 1 mm
  for (auto& d : dir) {
    d.resize(3, n);
    for (int i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) d(c, i) = u(rng);
  }
  Matrix3X<J4> xj(3, n);
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) {
      xj(c, i) = J4(x(c, i));
      for (int s = 0; s < 3; ++s) xj(c, i).v[s] = dir[s](c, i);
    }
  const double k = spec.k_N_per_m;
  const J4 kj(k, 3);
  const Matrix3X<J4> f = JetShapeMemoryForces(m, xj, kj, 0.0);
  const Matrix3X<J4> f_scalar = JetShapeMemoryForces(m, xj, kj, 1e-300);
  auto forces = [&](const Matrix3X<double>& xx, double kk) {
    Model<double> q = m;
    q.regions[0].memory.k_elasticity_N_per_m = kk;
    return testing::ElasticForces(q, xx);
  };
  const Matrix3X<double> f0 = forces(x, k);
  std::vector<Matrix3X<double>> fd;
  const double h = 1e-6;
  for (auto& d : dir) fd.push_back((forces(x + h * d, k) - forces(x - h * d, k)) / (2 * h));
  fd.push_back((forces(x, k * (1 + 1e-6)) - forces(x, k * (1 - 1e-6))) / (2e-6 * k));
  double value_scale = 0, value_error = 0, scalar_value_error = 0;
  std::vector<double> scale(4, 0.0), error(4, 0.0), scalar_error(4, 0.0);
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) {
      value_scale = std::max(value_scale, std::abs(f0(c, i)));
      value_error = std::max(value_error, std::abs(f(c, i).a - f0(c, i)));
      scalar_value_error = std::max(scalar_value_error, std::abs(f(c, i).a - f_scalar(c, i).a));
      for (int s = 0; s < 4; ++s) {
        scale[s] = std::max(scale[s], std::abs(fd[s](c, i)));
        error[s] = std::max(error[s], std::abs(f(c, i).v[s] - fd[s](c, i)));
        scalar_error[s] = std::max(scalar_error[s], std::abs(f(c, i).v[s] - f_scalar(c, i).v[s]));
      }
    }
  ASSERT_GT(value_scale, 1e-3) << "the sphere must be deformed";
  EXPECT_LT(value_error, 1e-12 * value_scale) << "value lanes are the double kernel's";
  EXPECT_LT(scalar_value_error, 1e-12 * value_scale);
  for (int s = 0; s < 4; ++s) {
    ASSERT_GT(scale[s], 1e-5) << "tangent " << s;
    EXPECT_LT(error[s], 1e-6 * scale[s]) << "tangent " << s << " against central differences";
    EXPECT_LT(scalar_error[s], 1e-12 * scale[s]) << "tangent " << s << " against the scalar Jet kernel";
  }
}

}  // namespace
}  // namespace respira::sim
