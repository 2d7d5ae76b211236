// The trunk with the diaphragm's contraction LAFs integrated implicitly
// (SimulationOptions::implicit_contraction, sim/step/implicit_contraction.h):
// a 2x stiffer diaphragm completes one breath at the default 1 ms step,
// where the explicit scheme diverges, and the breath of the default
// diaphragm is that of the explicit scheme within a few per cent.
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

Breath RunTrunk(double diaphragm_k_N_per_m, bool implicit, double mean_edge_m, double time_step_s = 1e-3) {
  TrunkOptions o;
  o.mean_edge_m = mean_edge_m;
  o.diaphragm_k_N_per_m = diaphragm_k_N_per_m;
  o.time_step_s = time_step_s;
  const TrunkPhantom trunk = MakeTrunkPhantom(o);
  data_io::Scene scene = trunk.scene.Load();
  scene.options.implicit_contraction = implicit;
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
  std::printf("k %.0f %s edge %.0f mm dt %.2f ms: %s at %.3f s, critical %.3f ms, apex down %.2f mm, back to %.3f mm\n",
              diaphragm_k_N_per_m, implicit ? "implicit" : "explicit", 1e3 * mean_edge_m, 1e3 * time_step_s,
              sim::TerminationTypeToString(b.termination), b.simulated_s, 1e3 * b.critical_s, 1e3 * b.descent_m,
              1e3 * b.return_m);
  return b;
}

TEST(TrunkImplicitContraction, TwiceStifferDiaphragmCompletesABreathAtTheDefaultStep) {
  const Breath implicit = RunTrunk(400.0, true, 0.01);
  EXPECT_EQ(implicit.termination, sim::TerminationType::kCompleted);
  EXPECT_NEAR(implicit.simulated_s, 4.0, 1e-9);
  EXPECT_GT(implicit.critical_s, 2e-3);  // the LAFs no longer set it
  EXPECT_GT(implicit.descent_m, 0.010);
  EXPECT_LT(implicit.return_m, 0.05 * implicit.descent_m);
  const Breath explicit_run = RunTrunk(400.0, false, 0.01);
  EXPECT_EQ(explicit_run.termination, sim::TerminationType::kUnstable);
  EXPECT_LT(explicit_run.critical_s, 1e-3);
}

TEST(TrunkImplicitContraction, DefaultDiaphragmBreathesAsWithTheExplicitScheme) {
  const Breath e = RunTrunk(200.0, false, 0.01), i = RunTrunk(200.0, true, 0.01);
  ASSERT_EQ(e.termination, sim::TerminationType::kCompleted);
  ASSERT_EQ(i.termination, sim::TerminationType::kCompleted);
  EXPECT_NEAR(i.descent_m / e.descent_m, 1.0, 0.05);
}

}  // namespace
}  // namespace respira::phantoms
