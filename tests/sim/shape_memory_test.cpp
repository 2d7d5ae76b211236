// Conformance of the shape-memory force: zero at rest and under rigid
// motions, no net force or torque, forces equal to -dE/dX, and return to the
// rest shape.
#include "respira/sim/shape_memory.h"

#include <gtest/gtest.h>

#include "sim_test_util.h"

namespace respira::sim {
namespace {

using testing::ElasticForces;
using testing::ElasticSphere;
using testing::RandomRotation;
using testing::SphereSpec;

// A sphere and an open dome (which has boundary nodes), both 0.05 m.
std::vector<Model<double>> Bodies() {
  std::vector<Model<double>> out;
  out.push_back(ElasticSphere(SphereSpec{}));
  Eigen::MatrixX3d V, Vo;
  MatrixX3i F, Fo;
  MakeIcosphere(2, 0.05, Eigen::Vector3d::Zero(), &V, &F);
  testing::CutMesh(V, F, [](const Eigen::RowVector3d& p) { return p.z() > -0.01; }, &Vo, &Fo);
  ModelBuilder b;
  RegionParameters p;
  p.k_elasticity_N_per_m = 100.0;
  b.AddRegion("dome", Vo, Fo, p);
  out.push_back(b.Build());
  return out;
}

TEST(ShapeMemory, ZeroForceAtRest) {
  for (const Model<double>& m : Bodies()) {
    const Matrix3X<double> f = ElasticForces(m, m.x);
    EXPECT_LT(f.cwiseAbs().maxCoeff(), 1e-12) << m.regions[0].name;
  }
}

TEST(ShapeMemory, ZeroForceUnderRandomRigidMotions) {
  const unsigned seed = 12345;
  std::mt19937 rng(seed);
  for (const Model<double>& m : Bodies()) {
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::Matrix3d R = RandomRotation(&rng);
      std::uniform_real_distribution<double> u(-1, 1);
      const Eigen::Vector3d t(u(rng), u(rng), u(rng));
      const Matrix3X<double> x = (R * m.x).colwise() + t;
      const Matrix3X<double> f = ElasticForces(m, x);
      // 100 N/m times round-off of positions of order 1 m.
      EXPECT_LT(f.cwiseAbs().maxCoeff(), 1e-10) << "seed " << seed << " trial " << trial << " "
                                               << m.regions[0].name;
    }
  }
}

TEST(ShapeMemory, NotScaleInvariant) {
  // The rest size is part of the memory: a uniformly scaled body is pulled back.
  const Model<double> m = ElasticSphere(SphereSpec{});
  const Matrix3X<double> f = ElasticForces(m, 1.1 * m.x);
  double radial = 0;
  for (Eigen::Index i = 0; i < m.x.cols(); ++i) radial += f.col(i).dot(m.x.col(i).normalized());
  EXPECT_LT(radial / m.x.cols(), -1e-3);  // inward on average, N
}

TEST(ShapeMemory, NoNetForceOrTorqueOnRandomDeformations) {
  const unsigned seed = 777;
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 0.005);  // 10% of the radius
  for (const Model<double>& m : Bodies()) {
    for (int trial = 0; trial < 5; ++trial) {
      Matrix3X<double> x = m.x;
      for (Eigen::Index i = 0; i < x.cols(); ++i) x.col(i) += Eigen::Vector3d(n(rng), n(rng), n(rng));
      const Matrix3X<double> f = ElasticForces(m, x);
      const testing::NetForceTorque net = testing::NetForceAndTorque(x, f);
      const double scale = f.cwiseAbs().maxCoeff();
      ASSERT_GT(scale, 1e-3);
      EXPECT_LT(net.force.norm(), 1e-12 * scale * x.cols()) << "seed " << seed << " trial " << trial;
      EXPECT_LT(net.torque.norm(), 1e-12 * scale * 0.05 * x.cols()) << "seed " << seed << " trial " << trial;
    }
  }
}

TEST(ShapeMemory, ForceIsMinusEnergyGradient) {
  const unsigned seed = 99;
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 0.003);
  for (const Model<double>& m : Bodies()) {
    Matrix3X<double> x = m.x;
    for (Eigen::Index i = 0; i < x.cols(); ++i) x.col(i) += Eigen::Vector3d(n(rng), n(rng), n(rng));
    const Matrix3X<double> f = ElasticForces(m, x);
    const double h = 1e-7;
    for (int probe = 0; probe < 20; ++probe) {
      const int i = std::uniform_int_distribution<int>(0, static_cast<int>(x.cols()) - 1)(rng);
      const int k = probe % 3;
      Matrix3X<double> xp = x, xm = x;
      xp(k, i) += h;
      xm(k, i) -= h;
      const double dE = (testing::ShapeMemoryEnergy(m.regions[0], xp) -
                         testing::ShapeMemoryEnergy(m.regions[0], xm)) / (2 * h);
      EXPECT_NEAR(f(k, i), -dE, 1e-6 * (1 + std::abs(dE))) << "seed " << seed << " node " << i << " axis " << k;
    }
  }
}

TEST(ShapeMemory, SqueezedSphereReturnsToRestShape) {
  // 162 nodes, radius 0.05 m, 0.1 kg, k = 100 N/m, in a viscous medium.
  SphereSpec spec;
  spec.damping_N_s_per_m = 0.004;
  Model<double> m = ElasticSphere(spec);
  const Matrix3X<double> rest = m.x;
  for (Eigen::Index i = 0; i < m.x.cols(); ++i) m.x.col(i) = Eigen::Vector3d(1.1, 1.1, 0.8).cwiseProduct(m.x.col(i));
  SimulationOptions o;
  o.time_step_s = 5e-4;
  o.duration_s = 10.0;  // 20,000 steps
  Simulator<double> s(&m, o);
  const SimulationSummary summary = s.Run();
  ASSERT_TRUE(summary.IsSolutionUsable()) << summary.message;
  double rms, max_err;
  RigidAlignmentError(m.x.transpose(), rest.transpose(), &rms, &max_err);
  EXPECT_LT(max_err, 1e-6 * spec.radius_m) << "after " << summary.steps << " steps";
}

}  // namespace
}  // namespace respira::sim
