// Layer and contact regions inside a whole simulation (the kernels have their
// own tests in layer_test.cpp and contact_test.cpp).
#include <gtest/gtest.h>

#include "respira/sim/contact.h"
#include "sim_test_util.h"

namespace respira::sim {
namespace {

TEST(LayerRegion, FollowsDeformingRegionAtItsOffset) {
  Eigen::MatrixX3d V, Vl;
  MatrixX3i F, Fl;
  MakeIcosphere(3, 0.05, Eigen::Vector3d::Zero(), &V, &F);
  MakeIcosphere(2, 0.055, Eigen::Vector3d::Zero(), &Vl, &Fl);
  ModelBuilder b;
  RegionParameters p;
  p.mass_kg = 0.1;
  p.k_elasticity_N_per_m = 100;
  p.damping_N_s_per_m = 0.002;
  b.AddRegion("organ", V, F, p);
  b.AddCompartment("organ", {"organ"});
  const double offset = 0.004;  // m, outward
  b.AddLayerRegion("skin", Vl, Fl, {"organ"}, offset);
  Model<double> m = b.Build();
  LocalForce push{"push", {}, Eigen::Vector3d(0, 0, -0.002)};
  for (Index e : m.regions[0].elements)
    if (m.x(2, e) > 0.04) push.elements.push_back(e);
  m.local_forces.push_back(push);
  SimulationOptions o;
  o.time_step_s = 2e-4;
  o.duration_s = 0.3;
  Simulator<double> s(&m, o);
  ASSERT_TRUE(s.Run().IsSolutionUsable());
  // The layer's enclosed volume is a monitor.
  const auto& cols = s.MonitorColumns();
  EXPECT_NE(std::find(cols.begin(), cols.end(), "skin.volume_m3"), cols.end());
  // Distance of each layer node to the followed surface = offset, within
  // max(1% of the offset, 5% of the mean edge).
  SurfaceSearch search;
  search.Build(m.x, m.regions[0].triangles);
  double mean_edge = 0;
  for (int f = 0; f < F.rows(); ++f) mean_edge += (V.row(F(f, 0)) - V.row(F(f, 1))).norm();
  mean_edge /= F.rows();
  const double tol = std::max(0.01 * offset, 0.05 * mean_edge);
  double worst = 0;
  for (Index e : m.regions[1].elements) worst = std::max(worst, std::abs(search.SignedDistance(m.x.col(e)) - offset));
  EXPECT_LT(worst, tol);
  // ... and the organ did deform (so the layer had to follow).
  double top = -1;
  for (Index e : push.elements) top = std::max(top, m.x(2, e));
  EXPECT_LT(top, 0.05 - 0.001);
}

TEST(ContactRegion, FallingBallStaysOutOfTheFloor) {
  Eigen::MatrixX3d Vb, Vf;
  MatrixX3i Fb, Ff;
  MakeIcosphere(2, 0.02, Eigen::Vector3d(0, 0, 0.03), &Vb, &Fb);
  // A fixed slab below z = 0: 0.2 x 0.2 x 0.02 m.
  testing::Box({0.2, 0.2, 0.02}, {0.0, 0.0, -0.01}, &Vf, &Ff);
  ModelBuilder b;
  RegionParameters floor;
  floor.kind = RegionKind::kRigid;
  floor.rigid_motion = RigidMotion::kFixed;
  b.AddRegion("floor", Vf, Ff, floor);
  RegionParameters ball;
  ball.mass_kg = 0.01;
  ball.k_elasticity_N_per_m = 20;
  ball.damping_N_s_per_m = 0.0005;
  b.AddRegion("ball", Vb, Fb, ball);
  b.AddCompartment("ball", {"ball"});
  b.AddContact("ball_on_floor", "ball", "floor", 1e-4);
  b.SetGravity({0, 0, -9.81});
  Model<double> m = b.Build();
  SimulationOptions o;
  o.time_step_s = 2e-4;
  o.duration_s = 0.3;
  o.monitor_every_n_steps = 5;
  Simulator<double> s(&m, o);
  double lowest = 1, worst_inside = 0;
  SurfaceSearch floor_search;
  floor_search.Build(m.x, m.regions[0].triangles);
  const SimulationSummary summary = s.Run([&](const Simulator<double>& sim) {
    for (Index e : sim.model().regions[1].elements) {
      lowest = std::min(lowest, sim.model().x(2, e));
      worst_inside = std::min(worst_inside, floor_search.SignedDistance(sim.model().x.col(e)));
    }
    return true;
  });
  ASSERT_TRUE(summary.IsSolutionUsable()) << summary.message;
  EXPECT_LT(lowest, 0.0015);   // it reached the floor (free fall alone would take it far below)
  EXPECT_GE(worst_inside, 0.0);  // and no element ever lay inside it
  EXPECT_NEAR(ValueOf(s.CompartmentVolume(0)) / m.compartments[0].target_volume_m3, 1.0, 1e-6);
}

}  // namespace
}  // namespace respira::sim
