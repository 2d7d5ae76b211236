// The stability guard tells a geometric fold of a layer (its nodes are placed
// from the surface they follow, not integrated: a smaller time step does not
// help) from a time-step instability of the integrated elements.
#include <gtest/gtest.h>

#include "respira/sim/builder.h"
#include "respira/sim/simulator.h"
#include "sim_test_util.h"

namespace respira::sim {
namespace {

// A 162-node elastic sphere (R = 5 cm, edges about 1.5 cm) with a layer of
// one tiny triangle (edges 0.2 mm) 1 mm outside its north pole. Every
// sphere node starts at `speed_m_per_s` along +x.
Model<double> SphereWithTinyLayer(double k_N_per_m, double speed_m_per_s) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  const double R = 0.05;
  MakeIcosphere(2, R, Eigen::Vector3d::Zero(), &V, &F);
  ModelBuilder b;
  RegionParameters p;
  p.mass_kg = 0.1;
  p.k_elasticity_N_per_m = k_N_per_m;
  p.require_closed = true;
  b.AddRegion("sphere", V, F, p);
  Eigen::MatrixX3d L(3, 3);
  const double h = R + 1e-3, a = 2e-4;
  L << 0, 0, h, a, 0, h, 0, a, h;
  MatrixX3i T(1, 3);
  T << 0, 1, 2;
  b.AddLayerRegion("skin", L, T, {"sphere"});
  Model<double> m = b.Build();
  for (Index e : b.RegionElements(0)) m.v(0, e) = speed_m_per_s;
  return m;
}

TEST(StabilityGuard, LayerJumpIsAGeometricFoldWithNoTimeStepSuggested) {
  // 1 m/s at 1 ms: the sphere's nodes move 1 mm a step (well within half of
  // their 15 mm edges), its layer nodes as much, 5 x their 0.2 mm edges.
  Model<double> m = SphereWithTinyLayer(1.0, 1.0);
  SimulationOptions o;
  o.time_step_s = 1e-3;
  o.duration_s = 0.01;
  Simulator<double> s(&m, o);
  const SimulationSummary summary = s.Run();
  ASSERT_EQ(summary.termination_type, TerminationType::kUnstable) << summary.message;
  EXPECT_TRUE(summary.stop.geometric_fold);
  EXPECT_EQ(summary.stop.step, 0);
  EXPECT_EQ(summary.stop.region, "skin");
  EXPECT_EQ(summary.stop.suggested_time_step_s, 0.0);
  EXPECT_NE(summary.stop.what.find("geometric fold of layer 'skin' (following 'sphere')"), std::string::npos)
      << summary.stop.what;
  EXPECT_NE(summary.stop.what.find("layer node moved 0.001"), std::string::npos) << summary.stop.what;
  EXPECT_EQ(summary.message.find("try time_step_s"), std::string::npos) << summary.message;
  EXPECT_GT(summary.critical_time_step_s, o.time_step_s);  // the step is stable: not the cause
}

TEST(StabilityGuard, IntegratedElementTooFastStaysATimeStepInstability) {
  // Far too stiff for the step: the sphere itself diverges (the layer follows
  // it, but the integrated elements come first).
  Model<double> m = SphereWithTinyLayer(1e5, 0.0);
  m.x.col(0) *= 1.2;  // a deformed start
  SimulationOptions o;
  o.time_step_s = 5e-3;
  o.duration_s = 1.0;
  Simulator<double> s(&m, o);
  const SimulationSummary summary = s.Run();
  ASSERT_EQ(summary.termination_type, TerminationType::kUnstable) << summary.message;
  EXPECT_FALSE(summary.stop.geometric_fold);
  EXPECT_EQ(summary.stop.region, "sphere");
  EXPECT_EQ(summary.stop.what.find("fold"), std::string::npos) << summary.stop.what;
  EXPECT_GT(summary.stop.suggested_time_step_s, 0.0);
  EXPECT_LT(summary.stop.suggested_time_step_s, summary.critical_time_step_s);
  EXPECT_NE(summary.message.find("try time_step_s <= "), std::string::npos) << summary.message;
}

}  // namespace
}  // namespace respira::sim
