// Simulator::EstimateCriticalTimeStep with muscles: each contraction LAF
// counts at its peak activation, not at its activation at the current time.
#include <gtest/gtest.h>

#include <cmath>

#include "respira/sim/muscle.h"
#include "respira/sim/simulator.h"

namespace respira::sim {
namespace {

// Element 0 fixed at the origin, element 1 (mass m) free at (L, 0, 0), held by
// a LAF k_laf towards its rest position, and one muscle segment (0, 1) of
// peak stiffness k_muscle with a periodic activation that is 0 at t = 0.
// Along x the stiffness on element 1 is k_laf + a k_muscle (the contraction
// LAF's axial stiffness is k a); across it, k_laf + a k_muscle (1 - Lc / L),
// smaller. So the estimate is 2 sqrt(m / (k_laf + peak k_muscle)).
struct MuscleNode {
  static constexpr double kMass = 0.5, kLength = 0.02, kLaf = 40.0, kMuscle = 360.0, kPeak = 0.75;
  Model<double> model;
  MuscleNode() {
    model.x.resize(3, 2);
    model.x.col(0).setZero();
    model.x.col(1) = Eigen::Vector3d(kLength, 0, 0);
    model.v.setZero(3, 2);
    model.x_rest = model.x;
    model.mass_kg = {1.0, kMass};
    model.damping_N_s_per_m = {0.0, 0.0};
    model.fixed = {1, 0};
    LinearActuator<double> laf;
    laf.element = 1;
    laf.target_point_m = Eigen::Vector3d(kLength, 0, 0);
    laf.k_N_per_m = kLaf;
    model.actuators.push_back(laf);
  }
  void AddMuscle() {
    MuscleContraction<double> mc;
    mc.region = "muscle";
    mc.fibres.segments = {{0, 1}};
    mc.fibres.max_contraction = 0.3;
    mc.fibres.rest_length_m = {kLength};
    mc.fibres.contracted_length_m = {(1 - 0.3) * kLength};
    mc.k_N_per_m = kMuscle;
    PeriodicActivation p;
    p.peak = kPeak;
    mc.activation = Activation::Periodic(p);
    model.muscles.push_back(mc);
  }
};

TEST(CriticalTimeStep, MuscleCountsAtItsPeakActivation) {
  MuscleNode without;
  Simulator<double> s0(&without.model, SimulationOptions{});
  const double laf_only = s0.EstimateCriticalTimeStep();
  EXPECT_NEAR(laf_only, 2 * std::sqrt(MuscleNode::kMass / MuscleNode::kLaf), 1e-6);

  MuscleNode with;
  with.AddMuscle();
  ASSERT_EQ(with.model.muscles[0].activation(0.0), 0.0);  // no stiffness at t = 0 from a(t)
  Simulator<double> s1(&with.model, SimulationOptions{});
  const double estimate = s1.EstimateCriticalTimeStep();
  const double expected =
      2 * std::sqrt(MuscleNode::kMass / (MuscleNode::kLaf + MuscleNode::kPeak * MuscleNode::kMuscle));
  EXPECT_NEAR(estimate, expected, 1e-6 * expected);
  EXPECT_LT(estimate, 0.6 * laf_only);  // 2 sqrt(m/k) drops by sqrt(40 / 310) ~ 0.36
}

TEST(CriticalTimeStep, ActiveMuscleIsNotCountedTwice) {
  // At the peak time a(t) = peak already: the estimate is the same.
  MuscleNode with;
  with.AddMuscle();
  SimulationOptions o;
  o.time_step_s = 1e-3;
  o.duration_s = 1.0;  // the default contraction_s: a = peak at its end
  o.guard.estimate_critical_time_step = false;
  Simulator<double> s(&with.model, o);
  s.Run();
  ASSERT_NEAR(with.model.muscles[0].activation(s.time_s()), MuscleNode::kPeak, 1e-12);
  const double expected =
      2 * std::sqrt(MuscleNode::kMass / (MuscleNode::kLaf + MuscleNode::kPeak * MuscleNode::kMuscle));
  EXPECT_NEAR(s.EstimateCriticalTimeStep(), expected, 1e-3 * expected);
}

}  // namespace
}  // namespace respira::sim
