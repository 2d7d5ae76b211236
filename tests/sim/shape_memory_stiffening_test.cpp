// The strain-stiffened shape memory (shape_memory_stiffening.h): the kernel
// against its formula, the forces against central differences of the
// energy, no net force or torque, the linear law as e0 -> infinity, and the
// derivative with respect to e0 through a Jet.

// ceres/jet.h first, as in jet_test.cpp: the sim headers' Jet overloads need it.
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <random>

#include "respira/sim/shape_memory_stiffening.h"
#include "sim_test_util.h"

namespace respira::sim {
namespace {

using testing::ElasticForces;
using testing::ElasticSphere;
using testing::SphereSpec;

// 162 nodes, radius 0.05 m, k = 100 N/m, with stiffening strain e0.
Model<double> StiffSphere(double e0) {
  Model<double> m = ElasticSphere(SphereSpec{});
  m.regions[0].memory.stiffening_strain = e0;
  return m;
}

// Positions perturbed by N(0, sigma) per coordinate (seeded).
Matrix3X<double> Perturbed(const Model<double>& m, double sigma_m, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, sigma_m);
  Matrix3X<double> x = m.x;
  for (Eigen::Index i = 0; i < x.cols(); ++i) x.col(i) += Eigen::Vector3d(n(rng), n(rng), n(rng));
  return x;
}

// sum_i E_i from the formula in the header, with T_i from ShapeMemoryTarget.
template <typename T>
T StiffenedEnergy(const Region<T>& r, const Matrix3X<T>& x) {
  const ShapeMemory<T>& sm = r.memory;
  return testing::SumOverShapeMemoryNodes(r, x, [&](size_t l, const T& s) {
    const T l2 = T(sm.ring_radius_m[l] * sm.ring_radius_m[l]);
    return T(0.5) * sm.k_elasticity_N_per_m * (s + s * s / (T(2) * sm.stiffening_strain * sm.stiffening_strain * l2));
  });
}

TEST(ShapeMemoryStiffening, KernelFollowsItsFormula) {
  // k(e) = k (1 + (e/e0)^2), E = 1/2 k (s + s^2 / (2 e0^2 l^2)), s = |r|^2 = (e l)^2.
  const double k = 3.0, l = 2e-6, e0 = 0.25;
  for (double e : {0.0, 0.1, 0.25, 0.5, 1.0}) {
    const double s = e * l * e * l;
    EXPECT_NEAR(StiffenedShapeMemoryK(k, s, l, e0), k * (1 + (e / e0) * (e / e0)), 1e-12 * k) << e;
    EXPECT_NEAR(StiffenedShapeMemoryEnergy(k, s, l, e0), 0.5 * k * (s + s * s / (2 * e0 * e0 * l * l)),
                1e-12 * k * l * l)
        << e;
  }
  // d E / d s = 1/2 k(e): the stiffness is the energy's slope (central differences in s).
  const double s = 0.3 * l * 0.3 * l, h = 1e-6 * s;
  const double dE = (StiffenedShapeMemoryEnergy(k, s + h, l, e0) - StiffenedShapeMemoryEnergy(k, s - h, l, e0)) /
                    (2 * h);
  EXPECT_NEAR(dE, 0.5 * StiffenedShapeMemoryK(k, s, l, e0), 1e-7 * k);

  // One node: the stiffened residual and reactions are the linear ones, with
  // the stiffness k(e) of the node's strain.
  const Model<double> m = StiffSphere(e0);
  const ShapeMemory<double>& sm = m.regions[0].memory;
  const Matrix3X<double> x = Perturbed(m, 0.004, 5);
  const int node = 17, b = sm.ring_offset[node], n = sm.ring_offset[node + 1] - b;
  Eigen::Matrix3Xd Q(3, n), lin(3, n), stiff(3, n);
  for (int j = 0; j < n; ++j) Q.col(j) = x.col(sm.ring[b + j]);
  const Eigen::Vector3d P = x.col(m.regions[0].elements[node]);
  const Eigen::Vector3d r_lin = ShapeMemoryResidualAndReaction(Q, true, sm.alpha_m[node], sm.beta_m[node],
                                                               sm.gamma_m[node], P, k, lin);
  double k_of_e = 0;
  const Eigen::Vector3d r = StiffenedShapeMemoryResidualAndReaction(Q, true, sm.alpha_m[node], sm.beta_m[node],
                                                                    sm.gamma_m[node], P, k, e0,
                                                                    sm.ring_radius_m[node], stiff, &k_of_e);
  const double e = r.norm() / sm.ring_radius_m[node];
  ASSERT_GT(e, 0.05) << "a strain the stiffening acts on";
  EXPECT_LT((r - r_lin).norm(), 1e-15);
  EXPECT_NEAR(k_of_e, k * (1 + (e / e0) * (e / e0)), 1e-12 * k_of_e);
  EXPECT_LT((stiff - (k_of_e / k) * lin).norm(), 1e-12 * stiff.norm());
}

TEST(ShapeMemoryStiffening, RingRadiusIsTheRestRingsRmsDistanceFromItsCentroid) {
  const Model<double> m = StiffSphere(0.2);
  const ShapeMemory<double>& sm = m.regions[0].memory;
  ASSERT_EQ(sm.ring_radius_m.size(), m.regions[0].elements.size());
  for (size_t l = 0; l < sm.ring_radius_m.size(); l += 13) {
    const int b = sm.ring_offset[l], n = sm.ring_offset[l + 1] - b;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int j = 0; j < n; ++j) c += m.x_rest.col(sm.ring[b + j]) / n;
    double ss = 0;
    for (int j = 0; j < n; ++j) ss += (m.x_rest.col(sm.ring[b + j]) - c).squaredNorm() / n;
    EXPECT_NEAR(sm.ring_radius_m[l], std::sqrt(ss), 1e-15);
  }
  // 162 nodes on a 0.05 m sphere: edges about 0.015 m, rings of that radius.
  EXPECT_GT(sm.ring_radius_m[0], 0.008);
  EXPECT_LT(sm.ring_radius_m[0], 0.02);
}

TEST(ShapeMemoryStiffening, ForceIsMinusEnergyGradient) {
  const unsigned seed = 31;
  const Model<double> m = StiffSphere(0.1);
  const Matrix3X<double> x = Perturbed(m, 0.003, seed);
  const Matrix3X<double> f = ElasticForces(m, x);
  const Matrix3X<double> f_linear = ElasticForces(StiffSphere(0.0), x);
  ASSERT_GT((f - f_linear).norm(), 0.1 * f_linear.norm()) << "the stiffening must matter at this strain";
  std::mt19937 rng(seed);
  const double h = 1e-7;
  for (int probe = 0; probe < 30; ++probe) {
    const int i = std::uniform_int_distribution<int>(0, static_cast<int>(x.cols()) - 1)(rng);
    const int k = probe % 3;
    Matrix3X<double> xp = x, xm = x;
    xp(k, i) += h;
    xm(k, i) -= h;
    const double dE = (StiffenedEnergy(m.regions[0], xp) - StiffenedEnergy(m.regions[0], xm)) / (2 * h);
    EXPECT_NEAR(f(k, i), -dE, 1e-6 * (1 + std::abs(dE))) << "seed " << seed << " node " << i << " axis " << k;
  }
}

TEST(ShapeMemoryStiffening, NoNetForceOrTorqueAndLinearLawInTheLimit) {
  const Model<double> m = StiffSphere(0.1);
  const Matrix3X<double> x = Perturbed(m, 0.005, 8);
  const Matrix3X<double> f = ElasticForces(m, x);
  const testing::NetForceTorque net = testing::NetForceAndTorque(x, f);
  const double scale = f.cwiseAbs().maxCoeff();
  ASSERT_GT(scale, 1e-3);
  EXPECT_LT(net.force.norm(), 1e-12 * scale * x.cols());
  EXPECT_LT(net.torque.norm(), 1e-12 * scale * 0.05 * x.cols());
  // e0 = 1e6: k(e) - k ~ k e^2 / e0^2 ~ 1e-12 k.
  const Matrix3X<double> f_big = ElasticForces(StiffSphere(1e6), x);
  const Matrix3X<double> f_linear = ElasticForces(StiffSphere(0.0), x);
  EXPECT_LT((f_big - f_linear).norm(), 1e-9 * f_linear.norm());
}

TEST(ShapeMemoryStiffening, JetDerivativeInE0MatchesCentralDifferences) {
  // The force's derivative with respect to e0, carried by a Jet through the
  // step's force pass, against central differences of double runs.
  using Jet = ceres::Jet<double, 1>;
  const double e0 = 0.1, h = 1e-6 * e0;
  const Model<double> m = StiffSphere(e0);
  const Matrix3X<double> x = Perturbed(m, 0.003, 21);
  Model<Jet> mj = CastModel<Jet>(m);
  mj.regions[0].memory.stiffening_strain = Jet(e0, 0);
  mj.gravity_m_per_s2.setZero();
  StepWorkspace<Jet> ws;
  ws.force.setZero(3, x.cols());
  ws.memory_self.assign(1, Matrix3X<Jet>::Zero(3, mj.regions[0].elements.size()));
  ws.memory_ring.assign(1, Matrix3X<Jet>::Zero(3, mj.regions[0].memory.ring.size()));
  const Matrix3X<Jet> xj = x.cast<Jet>();
  const Matrix3X<Jet> v0 = Matrix3X<Jet>::Zero(3, x.cols());
  ComputeForces(mj, xj, v0, 0.0, ParallelOptions{}, false, &ws);
  // Only the shape memory acts here (no gravity, no loads, damping off).
  const Matrix3X<double> d = (ElasticForces(StiffSphere(e0 + h), x) - ElasticForces(StiffSphere(e0 - h), x)) / (2 * h);
  Matrix3X<double> dj(3, x.cols());
  for (Eigen::Index i = 0; i < x.cols(); ++i)
    for (int k = 0; k < 3; ++k) dj(k, i) = ws.force(k, i).v[0];
  ASSERT_GT(d.norm(), 1e-3);
  EXPECT_LT((dj - d).norm() / d.norm(), 1e-6);
}

}  // namespace
}  // namespace respira::sim
