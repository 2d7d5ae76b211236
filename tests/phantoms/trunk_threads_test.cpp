// The trunk (rigid ribs and joints, compartments, lungs, layers, contacts)
// gives bitwise the same state and monitors with 1, 2 and 3 threads: the
// simulator's pool (sim/internal/thread_pool.h) cuts every loop in a fixed
// partition and every reduction is in fixed blocks.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "respira/data_io/scene.h"
#include "respira/phantoms/trunk.h"
#include "respira/sim/simulator.h"

namespace respira {
namespace {

TEST(TrunkThreads, BitwiseIdenticalWithOneTwoAndThreeThreads) {
  phantoms::TrunkOptions trunk;
  trunk.mean_edge_m = 0.02;  // the coarse trunk: 300 steps in well under a second per run
  const data_io::Scene scene = phantoms::MakeTrunkPhantom(trunk).scene.Load();
  std::vector<sim::Matrix3X<double>> x, v;
  std::vector<std::vector<std::vector<double>>> monitors;
  for (int threads : {1, 2, 3}) {
    sim::Model<double> m = scene.model;
    sim::SimulationOptions o = scene.options;
    o.duration_s = 300 * o.time_step_s;
    o.threads = threads;
    o.parallel_min_items = 16;  // every loop of this mesh on the pool
    o.guard.estimate_critical_time_step = false;
    sim::Simulator<double> s(&m, o);
    std::vector<std::vector<double>> rows;
    const sim::SimulationSummary summary = s.Run([&](const sim::Simulator<double>& sim) {
      rows.push_back(sim.SampleMonitors());
      return true;
    });
    ASSERT_EQ(summary.termination_type, sim::TerminationType::kCompleted) << summary.message;
    ASSERT_EQ(summary.steps, 300);
    x.push_back(m.x);
    v.push_back(m.v);
    monitors.push_back(rows);
  }
  ASSERT_GT(x[0].cols(), 1000);
  for (size_t i = 1; i < x.size(); ++i) {
    EXPECT_EQ(0, std::memcmp(x[0].data(), x[i].data(), sizeof(double) * x[0].size()))
        << "positions differ between 1 and " << i + 1 << " threads";
    EXPECT_EQ(0, std::memcmp(v[0].data(), v[i].data(), sizeof(double) * v[0].size()))
        << "velocities differ between 1 and " << i + 1 << " threads";
    EXPECT_EQ(monitors[0], monitors[i]) << i + 1 << " threads";
  }
  // The run moved the model: the comparison is not of a state at rest.
  EXPECT_GT((x[0] - scene.model.x).cwiseAbs().maxCoeff(), 1e-5);
}

}  // namespace
}  // namespace respira
