// The step's shortcuts (issue 13) change no result: per-node passes over the
// elements that can move only, and layers that nothing reads placed only in
// sampled steps. Each is compared bitwise with the step that does every pass
// and places every layer in every step (Step() with sampled = true).
#include <gtest/gtest.h>

#include <cstring>

#include "respira/sim/builder.h"
#include "respira/sim/geometry.h"
#include "respira/sim/simulator.h"

namespace respira::sim {
namespace {

// An organ (elastic + incompressible, a few fixed nodes, pushed at the top)
// under a skin layer 4 mm outside it.
Model<double> OrganUnderSkin() {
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
  b.AddLayerRegion("skin", Vl, Fl, {"organ"}, 0.004);
  b.SetGravity({0, 0, -9.81});
  Model<double> m = b.Build();
  std::vector<Index> bottom;
  for (Index e : m.regions[0].elements)
    if (m.x(2, e) < -0.048) bottom.push_back(e);
  for (Index e : bottom) m.fixed[e] = 1;
  LocalForce push{"push", {}, Eigen::Vector3d(0, 0, -0.002)};
  for (Index e : m.regions[0].elements)
    if (m.x(2, e) > 0.04) push.elements.push_back(e);
  m.local_forces.push_back(push);
  return m;
}

bool Same(const Matrix3X<double>& a, const Matrix3X<double>& b) {
  return a.cols() == b.cols() && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

TEST(StepPasses, LazyLayersAreBitwiseThoseOfEveryStepPlacement) {
  SimulationOptions o;
  o.time_step_s = 2e-4;
  o.duration_s = 40 * o.time_step_s;
  o.monitor_every_n_steps = 7;
  // Reference: every step sampled (all passes, every layer placed).
  Model<double> m_ref = OrganUnderSkin();
  Simulator<double> ref(&m_ref, o);
  std::vector<Matrix3X<double>> x_ref, v_ref;
  x_ref.push_back(m_ref.x);
  v_ref.push_back(m_ref.v);
  for (int k = 1; k <= 40; ++k) {
    ASSERT_TRUE(ref.Step());
    if (k % 7 == 0 || k == 40) {
      x_ref.push_back(m_ref.x);
      v_ref.push_back(m_ref.v);
    }
  }
  // Run samples every 7 steps: the skin is placed in those steps only.
  Model<double> m = OrganUnderSkin();
  Simulator<double> s(&m, o);
  size_t sample = 0;
  const SimulationSummary summary = s.Run([&](const Simulator<double>& sim) {
    EXPECT_LT(sample, x_ref.size());
    if (sample >= x_ref.size()) return false;
    EXPECT_TRUE(Same(sim.model().x, x_ref[sample])) << "positions differ at step " << sim.steps();
    EXPECT_TRUE(Same(sim.model().v, v_ref[sample])) << "velocities differ at step " << sim.steps();
    ++sample;
    return true;
  });
  ASSERT_EQ(summary.termination_type, TerminationType::kCompleted);
  EXPECT_EQ(sample, x_ref.size());  // steps 0, 7, ..., 35 and 40
  // The skin does move (so the comparison tests its placement).
  const std::vector<Index>& skin = m.layers.at(0).nodes;
  double moved = 0;
  for (Index e : skin) moved = std::max(moved, (m.x.col(e) - x_ref[0].col(e)).norm());
  EXPECT_GT(moved, 1e-6);
}

TEST(StepPasses, UnsampledStepsLeaveLazyLayersInPlaceAndSampledOnesCatchUp) {
  SimulationOptions o;
  o.time_step_s = 2e-4;
  Model<double> m_ref = OrganUnderSkin();
  Model<double> m = OrganUnderSkin();
  Simulator<double> ref(&m_ref, o), s(&m, o);
  ASSERT_TRUE(ref.Step());
  ASSERT_TRUE(s.Step(false));  // the first step is a full one: placed anyway
  ASSERT_TRUE(Same(m.x, m_ref.x));
  const std::vector<Index>& skin = m.layers.at(0).nodes;
  const Eigen::Vector3d skin_before = m.x.col(skin[0]);
  for (int k = 0; k < 5; ++k) {
    ASSERT_TRUE(ref.Step());
    ASSERT_TRUE(s.Step(false));
  }
  EXPECT_EQ(m.x.col(skin[0]), skin_before);        // not placed
  EXPECT_NE(m_ref.x.col(skin[0]), skin_before);    // placed every step
  ASSERT_TRUE(ref.Step());
  ASSERT_TRUE(s.Step(true));
  EXPECT_TRUE(Same(m.x, m_ref.x));
  EXPECT_TRUE(Same(m.v, m_ref.v));  // the skin's velocity of this one step
}

}  // namespace
}  // namespace respira::sim
