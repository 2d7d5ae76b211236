// The trunk with the diaphragm's contraction LAFs integrated implicitly
// (SimulationOptions::implicit_contraction, sim/step/implicit_contraction.h):
// a 2x stiffer diaphragm completes one breath at the default 1 ms step,
// where the explicit scheme diverges, and the breath of the default
// diaphragm is that of the explicit scheme within 4% (target held) and 0.1%
// (lumped).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "respira/data_io/scene.h"
#include "respira/phantoms/trunk.h"
#include "respira/sim/simulator.h"

namespace respira::phantoms {
namespace {

struct Breath {
  sim::TerminationType termination = sim::TerminationType::kCompleted;
  double simulated_s = 0.0;
  double critical_s = 0.0;
  double descent_m = 0.0;  // apex: highest minus lowest z
  double return_m = 0.0;   // |z(end) - z(0)|
};

Breath RunTrunk(double diaphragm_k_N_per_m, bool implicit, double lumping, double mean_edge_m = 0.01,
               double time_step_s = 1e-3) {
  TrunkOptions o;
  o.mean_edge_m = mean_edge_m;
  o.diaphragm_k_N_per_m = diaphragm_k_N_per_m;
  o.time_step_s = time_step_s;
  const TrunkPhantom trunk = MakeTrunkPhantom(o);
  data_io::Scene scene = trunk.scene.Load();
  scene.options.implicit_contraction = implicit;
  scene.options.implicit_contraction_lumping = lumping;
  scene.options.threads = 1;
  const TrunkLandmark& apex = trunk.anatomy.Landmark("dome_apex");
  const int element = scene.model.regions[scene.model.FindRegion(apex.region)].elements[apex.vertex];
  sim::Simulator<double> simulator(&scene.model, scene.options);
  std::vector<double> z;
  const sim::SimulationSummary summary = simulator.Run([&](const sim::Simulator<double>& s) {
    z.push_back(s.model().x(2, element));
    return true;
  });
  Breath b;
  b.termination = summary.termination_type;
  b.simulated_s = summary.simulated_time_s;
  b.critical_s = summary.critical_time_step_s;
  b.descent_m = z.front() - *std::min_element(z.begin(), z.end());
  b.return_m = std::abs(z.back() - z.front());
  std::printf("k %.0f %s (lumping %.1f) edge %.0f mm dt %.2f ms: %s at %.3f s, critical %.3f ms, apex down %.2f mm, "
              "back to %.3f mm\n",
              diaphragm_k_N_per_m, implicit ? "implicit" : "explicit", lumping, 1e3 * mean_edge_m, 1e3 * time_step_s,
              sim::TerminationTypeToString(b.termination), b.simulated_s, 1e3 * b.critical_s, 1e3 * b.descent_m,
              1e3 * b.return_m);
  return b;
}

// Measured (2026-12-21, default mesh, 14.1k nodes, 1 ms): k = 400 N/m
// explicit: unstable at 0.87 s (critical step 0.75 ms); implicit: completed,
// apex down 21.65 mm (lumping 0) and 23.03 mm (lumping 1), critical step
// without the LAFs 9.0 ms. Default k = 200: explicit apex down 20.01 mm,
// back to 0.171 mm; implicit 19.29 mm, back to 0.079 mm (lumping 0) and
// 20.01 mm, back to 0.171 mm (lumping 1).
TEST(TrunkImplicitContraction, TwiceStifferDiaphragmCompletesABreathAtTheDefaultStep) {
  for (double lumping : {0.0, 1.0}) {
    const Breath implicit = RunTrunk(400.0, true, lumping);
    EXPECT_EQ(implicit.termination, sim::TerminationType::kCompleted) << lumping;
    EXPECT_NEAR(implicit.simulated_s, 4.0, 1e-9) << lumping;
    EXPECT_GT(implicit.critical_s, 8e-3) << lumping;  // the LAFs no longer set it
    EXPECT_GT(implicit.descent_m, 0.020) << lumping;  // deeper than the default's 20 mm
    EXPECT_LT(implicit.descent_m, 0.030) << lumping;
    EXPECT_LT(implicit.return_m, 0.05 * implicit.descent_m) << lumping;
  }
  const Breath explicit_run = RunTrunk(400.0, false, 0.0);
  EXPECT_EQ(explicit_run.termination, sim::TerminationType::kUnstable);
  EXPECT_LT(explicit_run.critical_s, 1e-3);
}

TEST(TrunkImplicitContraction, DefaultDiaphragmBreathesAsWithTheExplicitScheme) {
  const Breath e = RunTrunk(200.0, false, 0.0), held = RunTrunk(200.0, true, 0.0), lumped = RunTrunk(200.0, true, 1.0);
  ASSERT_EQ(e.termination, sim::TerminationType::kCompleted);
  ASSERT_EQ(held.termination, sim::TerminationType::kCompleted);
  ASSERT_EQ(lumped.termination, sim::TerminationType::kCompleted);
  // Backward Euler damps the LAF mode: a slightly shallower breath (-3.6%).
  EXPECT_NEAR(held.descent_m / e.descent_m, 0.964, 0.01);
  EXPECT_LT(held.return_m, 0.05 * held.descent_m);
  // Lumped: the explicit breath to 0.1% (the added inertia h^2 K hardly
  // matters on a 4 s breath).
  EXPECT_NEAR(lumped.descent_m / e.descent_m, 1.0, 1e-3);
  EXPECT_NEAR(lumped.return_m, e.return_m, 1e-4);
}

}  // namespace
}  // namespace respira::phantoms
