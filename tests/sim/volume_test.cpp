// Incompressibility by exact projection, and the pressure it reports.
#include "respira/sim/volume.h"

#include <iostream>

#include <gtest/gtest.h>

#include "sim_test_util.h"

namespace respira::sim {
namespace {

using testing::ElasticSphere;
using testing::SphereSpec;

TEST(Volume, SphereVolumeAndGradient) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  MakeIcosphere(3, 0.1, Eigen::Vector3d(0.3, -0.2, 1.0), &V, &F);
  Matrix3X<double> X = V.transpose();
  Triangles T = F.cast<Index>();
  const double vol = SurfaceVolume(X, T);
  // An inscribed polyhedron: slightly below 4/3 pi r^3, and translation-free.
  EXPECT_NEAR(vol, 4.0 / 3.0 * M_PI * 1e-3, 0.01 * 4.0 / 3.0 * M_PI * 1e-3);
  EXPECT_LT(vol, 4.0 / 3.0 * M_PI * 1e-3);
  // grad V by finite differences on a few coordinates.
  Matrix3X<double> G = Matrix3X<double>::Zero(3, X.cols());
  for (Eigen::Index f = 0; f < T.rows(); ++f) {
    Vec3<double> ga, gb, gc;
    FaceVolumeGradient<double>(X.col(T(f, 0)), X.col(T(f, 1)), X.col(T(f, 2)), &ga, &gb, &gc);
    G.col(T(f, 0)) += ga;
    G.col(T(f, 1)) += gb;
    G.col(T(f, 2)) += gc;
  }
  for (int i : {0, 17, 300}) {
    for (int k = 0; k < 3; ++k) {
      Matrix3X<double> Xp = X, Xm = X;
      Xp(k, i) += 1e-6;
      Xm(k, i) -= 1e-6;
      EXPECT_NEAR(G(k, i), (SurfaceVolume(Xp, T) - SurfaceVolume(Xm, T)) / 2e-6, 1e-10);
    }
  }
}

TEST(Volume, CubicRootOfSmallestMagnitude) {
  double r;
  // (l - 1)(l + 0.5)(l - 3) = l^3 - 3.5 l^2 + l + 1.5
  ASSERT_TRUE(SmallestRealCubicRoot(1.5, 1.0, -3.5, 1.0, &r));
  EXPECT_NEAR(r, -0.5, 1e-14);
  // Nearly linear: tiny root near -c0/c1.
  ASSERT_TRUE(SmallestRealCubicRoot(1e-12, 1.0, 0.3, 0.01, &r));
  EXPECT_NEAR(r, -1e-12, 1e-24);
  // Quadratic with no real root: l^2 + 1 = 0.
  EXPECT_FALSE(SmallestRealCubicRoot(1.0, 0.0, 1.0, 0.0, &r));
}

TEST(Incompressibility, PushedSphereKeepsVolumeEveryStep) {
  SphereSpec spec;
  spec.subdivisions = 3;  // 642 nodes
  spec.incompressible = true;
  spec.damping_N_s_per_m = 0.002;
  Model<double> m = ElasticSphere(spec);
  // The south pole rests on a support (fixed elements); push a patch around
  // the north pole inwards with a ramp, hold, then release.
  for (Index i = 0; i < m.num_elements(); ++i)
    if (m.x(2, i) < -0.045) m.fixed[i] = 1;
  LocalForce push;
  push.name = "push";
  for (Index i = 0; i < m.num_elements(); ++i)
    if (m.x(2, i) > 0.04) push.elements.push_back(i);
  ASSERT_GT(push.elements.size(), 5u);
  push.force_N = Eigen::Vector3d(0, 0, -0.002);
  push.factor = PiecewiseLinear({{0.0, 0.0}, {0.2, 1.0}, {0.4, 1.0}, {0.5, 0.0}});
  m.local_forces.push_back(push);
  const double v0 = m.compartments[0].target_volume_m3;
  SimulationOptions o;
  o.time_step_s = 2e-4;
  o.duration_s = 0.6;
  o.monitor_every_n_steps = 1;
  Simulator<double> s(&m, o);
  double worst = 0, max_depth = 0;
  const SimulationSummary summary = s.Run([&](const Simulator<double>& sim) {
    worst = std::max(worst, std::abs(ValueOf(sim.CompartmentVolume(0)) - v0) / v0);
    // Dent depth: how far the pushed patch is below the rest radius.
    double top = -1;
    for (Index e : push.elements) top = std::max(top, sim.model().x(2, e));
    max_depth = std::max(max_depth, 0.05 - top);
    return true;
  });
  ASSERT_TRUE(summary.IsSolutionUsable()) << summary.message;
  EXPECT_EQ(summary.steps, 3000);
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(max_depth, 0.001);  // the push really deformed the sphere (m)
  EXPECT_LT(max_depth, 0.05);   // ... without pushing the cap through
  std::cout << "max dent depth " << max_depth << " m, worst relative volume error " << worst << "\n";
}

TEST(Incompressibility, ReportedPressureEqualsAppliedPressure) {
  // Gravity off; F_i = -p grad_i V on every node: once at rest the constraint
  // must push back with exactly p.
  SphereSpec spec;
  spec.incompressible = true;
  spec.damping_N_s_per_m = 0.01;
  ModelBuilder b;
  Eigen::MatrixX3d V;
  MatrixX3i F;
  MakeIcosphere(2, spec.radius_m, Eigen::Vector3d::Zero(), &V, &F);
  RegionParameters p;
  p.mass_kg = spec.mass_kg;
  p.k_elasticity_N_per_m = spec.k_N_per_m;
  p.damping_N_s_per_m = spec.damping_N_s_per_m;
  b.AddRegion("sphere", V, F, p);
  b.AddCompartment("sphere", {"sphere"});
  const double pressure = 2000.0;  // Pa
  b.AddPressureLoad("outside", "sphere", pressure);
  Model<double> m = b.Build();
  SimulationOptions o;
  o.time_step_s = 5e-4;
  o.duration_s = 5.0;
  o.monitor_every_n_steps = 100;
  Simulator<double> s(&m, o);
  const double pv = pressure * m.compartments[0].target_volume_m3;
  double ke = 1, reported = 0;
  s.Run([&](const Simulator<double>& sim) {
    ke = ValueOf(sim.KineticEnergy(0));
    reported = ValueOf(sim.CompartmentPressures()[0]);
    return !(sim.steps() > 0 && ke < 1e-12 * pv);
  });
  EXPECT_LT(ke, 1e-12 * pv);
  EXPECT_NEAR(reported / pressure, 1.0, 0.01);
}

}  // namespace
}  // namespace respira::sim
