// Rigid regions: mass properties, free rotation (angular momentum, energy,
// torque-free precession), rigidity, joints and elastic links.
#include "respira/sim/rigid.h"

#include <gtest/gtest.h>

#include "sim_test_util.h"

namespace respira::sim {
namespace {

using testing::Box;

TEST(MassProperties, BoxMatchesAnalytic) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  const Eigen::Vector3d l(0.3, 0.2, 0.1), c(1.0, -2.0, 0.5);
  Box(l, c, &V, &F);
  const MassProperties p = ComputeMassProperties(V, F, 1000.0);
  EXPECT_NEAR(p.volume_m3, 0.006, 1e-15);
  EXPECT_NEAR(p.mass_kg, 6.0, 1e-12);
  EXPECT_NEAR((p.centre_of_mass_m - c).norm(), 0.0, 1e-14);
  const double m = 6.0;
  EXPECT_NEAR(p.inertia_kg_m2(0, 0), m * (0.04 + 0.01) / 12, 1e-12);
  EXPECT_NEAR(p.inertia_kg_m2(1, 1), m * (0.09 + 0.01) / 12, 1e-12);
  EXPECT_NEAR(p.inertia_kg_m2(2, 2), m * (0.09 + 0.04) / 12, 1e-12);
  EXPECT_NEAR(p.inertia_kg_m2(0, 1), 0.0, 1e-12);
  // The icosphere tends to the solid sphere: 2/5 m r^2.
  MakeIcosphere(4, 0.1, Eigen::Vector3d::Zero(), &V, &F);
  const MassProperties s = ComputeMassProperties(V, F, 1.0);
  EXPECT_NEAR(s.inertia_kg_m2(0, 0) / (0.4 * s.mass_kg * 0.01), 1.0, 0.01);
}

Model<double> FreeBox(const Eigen::Vector3d& l, const Eigen::Vector3d& omega, double mass = 2.0) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  Box(l, Eigen::Vector3d(0.1, 0.2, 0.3), &V, &F);
  ModelBuilder b;
  RegionParameters p;
  p.kind = RegionKind::kRigid;
  p.mass_kg = mass;
  b.AddRegion("bone", V, F, p);
  Model<double> m = b.Build();
  m.rigid_bodies[0].angular_velocity_rad_per_s = omega;
  return m;
}

TEST(RigidBody, FreeRotationConservesAngularMomentumAndEnergy) {
  // Spin near the intermediate axis: the hardest case (tumbling).
  Model<double> m = FreeBox({0.3, 0.2, 0.1}, {0.5, 4.0, 0.3});
  const RigidBody<double>& body = m.rigid_bodies[0];
  const Eigen::Vector3d L0 = body.AngularMomentum();
  const double E0 = 0.5 * body.angular_velocity_rad_per_s.dot(L0);
  SimulationOptions o;
  o.time_step_s = 1e-4;
  o.duration_s = 3.0;
  Simulator<double> s(&m, o);
  ASSERT_TRUE(s.Run().IsSolutionUsable());
  const Eigen::Vector3d L1 = m.rigid_bodies[0].AngularMomentum();
  EXPECT_LT((L1 - L0).norm(), 1e-12 * L0.norm());
  const double E1 = 0.5 * m.rigid_bodies[0].angular_velocity_rad_per_s.dot(L1);
  EXPECT_LT(std::abs(E1 - E0) / E0, 2e-3);  // first-order integrator: drift O(dt)
  // The body tumbled (the intermediate axis is unstable): not a trivial run.
  EXPECT_GT((m.rigid_bodies[0].orientation.toRotationMatrix() - Eigen::Matrix3d::Identity()).norm(), 0.5);
}

TEST(RigidBody, TorqueFreePrecessionRate) {
  // Axisymmetric body (I1 = I2 = I, I3): the symmetry axis precesses about L
  // at Omega = |L| / I.
  Model<double> m = FreeBox({0.2, 0.2, 0.05}, Eigen::Vector3d::Zero());
  RigidBody<double>& body = m.rigid_bodies[0];
  const double I = body.inertia_body_kg_m2(0, 0);
  ASSERT_NEAR(I, body.inertia_body_kg_m2(1, 1), 1e-15);
  body.angular_velocity_rad_per_s = Eigen::Vector3d(1.0, 0.0, 6.0);
  const Eigen::Vector3d L = body.AngularMomentum();
  const double Omega = L.norm() / I;
  const Eigen::Vector3d Lhat = L.normalized();
  SimulationOptions o;
  o.time_step_s = 1e-5;
  o.duration_s = 0.5;
  o.monitor_every_n_steps = 1;
  Simulator<double> s(&m, o);
  // Unwrapped angle of the symmetry axis's projection on the plane normal to L.
  const Eigen::Vector3d e1 = (Eigen::Vector3d::UnitZ() - Lhat.dot(Eigen::Vector3d::UnitZ()) * Lhat).normalized();
  const Eigen::Vector3d e2 = Lhat.cross(e1);
  double angle = 0, last = 0;
  s.Run([&](const Simulator<double>& sim) {
    const Eigen::Vector3d axis = sim.model().rigid_bodies[0].orientation * Eigen::Vector3d::UnitZ();
    const double a = std::atan2(axis.dot(e2), axis.dot(e1));
    double d = a - last;
    d -= 2 * M_PI * std::round(d / (2 * M_PI));
    angle += d;
    last = a;
    return true;
  });
  EXPECT_NEAR(angle / 0.5, Omega, 1e-3 * Omega);
}

TEST(RigidBody, PairwiseDistancesConstant) {
  Model<double> m = FreeBox({0.3, 0.2, 0.1}, {2.0, -1.0, 3.0});
  m.gravity_m_per_s2 = Eigen::Vector3d(0, 0, -9.81);
  m.rigid_bodies[0].velocity_m_per_s = Eigen::Vector3d(0.3, 0, 1);
  const Matrix3X<double> x0 = m.x;
  SimulationOptions o;
  o.time_step_s = 1e-4;
  o.duration_s = 1.0;
  Simulator<double> s(&m, o);
  ASSERT_TRUE(s.Run().IsSolutionUsable());
  double worst = 0;
  for (int i = 0; i < 8; ++i)
    for (int j = i + 1; j < 8; ++j)
      worst = std::max(worst, std::abs((m.x.col(i) - m.x.col(j)).norm() - (x0.col(i) - x0.col(j)).norm()));
  EXPECT_LT(worst, 1e-13);
  // Free fall of the centre: c(t) = c0 + v0 t + g t^2 / 2.
  EXPECT_NEAR(m.rigid_bodies[0].centre_m.z(), 0.3 + 1.0 - 0.5 * 9.81, 1e-3);
}

TEST(Joint, PendulumChainHoldsTo1e9) {
  // Two boxes hanging from the world by a ball joint and a hinge, released
  // from a tilted pose under gravity.
  Eigen::MatrixX3d V1, V2;
  MatrixX3i F1, F2;
  Box({0.02, 0.02, 0.2}, {0.0, 0.0, -0.1}, &V1, &F1);
  Box({0.02, 0.02, 0.2}, {0.0, 0.0, -0.3}, &V2, &F2);
  ModelBuilder b;
  RegionParameters p;
  p.kind = RegionKind::kRigid;
  p.mass_kg = 0.5;
  p.share_tolerance_m = 0;  // the boxes touch, but are separate bodies
  b.AddRegion("upper", V1, F1, p);
  b.AddRegion("lower", V2, F2, p);
  b.AddBallJoint("shoulder", "upper", "", Eigen::Vector3d::Zero());
  b.AddHingeJoint("elbow", "lower", "upper", Eigen::Vector3d(0, 0, -0.2), Eigen::Vector3d::UnitX());
  b.SetGravity({0, 0, -9.81});
  Model<double> m = b.Build();
  m.rigid_bodies[0].velocity_m_per_s = Eigen::Vector3d(0.5, 0.3, 0);
  m.rigid_bodies[1].angular_velocity_rad_per_s = Eigen::Vector3d(3, 1, 0);
  SimulationOptions o;
  o.time_step_s = 1e-4;
  o.duration_s = 1.0;
  o.constraints.max_sweeps = 500;
  o.monitor_every_n_steps = 50;
  Simulator<double> s(&m, o);
  double worst = 0, swing = 0;
  const SimulationSummary summary = s.Run([&](const Simulator<double>& sim) {
    worst = std::max(worst, JointError(sim.model()));
    swing = std::max(swing, std::abs(sim.model().rigid_bodies[1].centre_m.y()));
    return true;
  });
  ASSERT_TRUE(summary.IsSolutionUsable()) << summary.message;
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(swing, 0.01);  // it really moved (m)
  // The hinge keeps the lower body's x axis along the upper's.
  const Eigen::Vector3d ua = m.rigid_bodies[0].orientation * Eigen::Vector3d::UnitX();
  const Eigen::Vector3d ub = m.rigid_bodies[1].orientation * Eigen::Vector3d::UnitX();
  EXPECT_LT(ua.cross(ub).norm(), 1e-9);
}

TEST(ElasticLink, ReturnsToRestLength) {
  // A fixed bone and an elastic ball linked to it, pulled away and released
  // in a viscous medium.
  Eigen::MatrixX3d Vb, Vs;
  MatrixX3i Fb, Fs;
  Box({0.1, 0.1, 0.1}, {0, 0, 0}, &Vb, &Fb);
  MakeIcosphere(1, 0.02, Eigen::Vector3d(0.1, 0, 0), &Vs, &Fs);
  ModelBuilder b;
  RegionParameters bone;
  bone.kind = RegionKind::kRigid;
  bone.rigid_motion = RigidMotion::kFixed;
  b.AddRegion("bone", Vb, Fb, bone);
  RegionParameters ball;
  ball.mass_kg = 0.01;
  ball.k_elasticity_N_per_m = 20;
  ball.damping_N_s_per_m = 0.002;
  b.AddRegion("ball", Vs, Fs, ball);
  // The ball vertex nearest the bone.
  int nearest = 0;
  for (int i = 0; i < Vs.rows(); ++i)
    if (Vs(i, 0) < Vs(nearest, 0)) nearest = i;
  b.AddElasticLink("tendon", "ball", nearest, "bone", 5.0);
  Model<double> m = b.Build();
  ASSERT_EQ(m.links.size(), 1u);
  const double rest = m.links[0].rest_length_m;
  EXPECT_NEAR(rest, 0.03, 1e-12);  // vertex at x = 0.08, bone face at x = 0.05
  for (Index e : m.regions[1].elements) m.x(0, e) += 0.02;  // pull the ball away
  SimulationOptions o;
  o.time_step_s = 2e-4;
  o.duration_s = 4.0;
  Simulator<double> s(&m, o);
  ASSERT_TRUE(s.Run().IsSolutionUsable());
  const ElasticLink<double>& l = m.links[0];
  const Eigen::Vector3d q = l.barycentric(0) * m.x.col(l.corners[0]) + l.barycentric(1) * m.x.col(l.corners[1]) +
                            l.barycentric(2) * m.x.col(l.corners[2]);
  EXPECT_NEAR((m.x.col(l.element) - q).norm(), rest, 1e-6);
}

}  // namespace
}  // namespace respira::sim
