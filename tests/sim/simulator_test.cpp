// Run-level behaviour: determinism across thread counts, shared elements,
// monitors, the stability guard and option validation.
#include "respira/sim/simulator.h"

#include <gtest/gtest.h>

#include "sim_test_util.h"

namespace respira::sim {
namespace {

using testing::ElasticSphere;
using testing::SphereSpec;

Model<double> PushedIncompressibleSphere() {
  SphereSpec spec;
  spec.subdivisions = 3;  // 642 nodes
  spec.incompressible = true;
  spec.damping_N_s_per_m = 0.002;
  Model<double> m = ElasticSphere(spec);
  m.gravity_m_per_s2 = Eigen::Vector3d(0, 0, -9.81);
  LocalForce push;
  push.name = "push";
  for (Index i = 0; i < m.num_elements(); ++i)
    if (m.x(0, i) > 0.045) push.elements.push_back(i);
  push.force_N = Eigen::Vector3d(-0.03, 0, 0);
  push.factor = PiecewiseLinear({{0.0, 0.0}, {0.05, 1.0}});
  m.local_forces.push_back(push);
  return m;
}

TEST(Simulator, BitwiseIdenticalForAnyThreadCount) {
  std::vector<Matrix3X<double>> results;
  std::vector<std::vector<double>> monitors;
  for (int threads : {1, 2, 3}) {
    Model<double> m = PushedIncompressibleSphere();
    SimulationOptions o;
    o.time_step_s = 2e-4;
    o.duration_s = 0.04;
    o.threads = threads;
    o.parallel_min_items = 16;  // force the parallel paths on this small mesh
    Simulator<double> s(&m, o);
    ASSERT_TRUE(s.Run().IsSolutionUsable());
    results.push_back(m.x);
    monitors.push_back(s.SampleMonitors());
  }
  for (size_t i = 1; i < results.size(); ++i) {
    EXPECT_EQ(0, std::memcmp(results[0].data(), results[i].data(), sizeof(double) * results[0].size()))
        << "positions differ between 1 and " << i + 1 << " threads";
    EXPECT_EQ(monitors[0], monitors[i]);
  }
}

TEST(Simulator, SharedElementsMoveAsOne) {
  // Two open hemispheres sharing their equator: one closed body.
  Eigen::MatrixX3d V, Vn, Vs;
  MatrixX3i F, Fn, Fs;
  MakeIcosphere(2, 0.05, Eigen::Vector3d::Zero(), &V, &F);
  // Split faces by the sign of their centroid's z.
  std::vector<int> north, south;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const double z = (V(F(f, 0), 2) + V(F(f, 1), 2) + V(F(f, 2), 2)) / 3;
    (z >= 0 ? north : south).push_back(static_cast<int>(f));
  }
  auto sub = [&](const std::vector<int>& faces, Eigen::MatrixX3d* Vo, MatrixX3i* Fo) {
    MatrixX3i Fsub(faces.size(), 3);
    for (size_t i = 0; i < faces.size(); ++i) Fsub.row(i) = F.row(faces[i]);
    testing::CutMesh(V, Fsub, [](const Eigen::RowVector3d&) { return true; }, Vo, Fo);
  };
  sub(north, &Vn, &Fn);
  sub(south, &Vs, &Fs);
  ModelBuilder b;
  RegionParameters p;
  p.mass_kg = 0.05;
  p.k_elasticity_N_per_m = 50;
  p.damping_N_s_per_m = 0.002;
  b.AddRegion("north", Vn, Fn, p);
  b.AddRegion("south", Vs, Fs, p);
  b.AddCompartment("ball", {"north", "south"});
  Model<double> m = b.Build();
  EXPECT_EQ(m.num_elements(), V.rows());  // the seam's vertices were merged
  // Shared elements belong to both regions.
  std::vector<int> count(m.num_elements(), 0);
  for (const auto& r : m.regions)
    for (Index e : r.elements) ++count[e];
  const int shared = static_cast<int>(std::count(count.begin(), count.end(), 2));
  EXPECT_GT(shared, 10);
  m.gravity_m_per_s2 = Eigen::Vector3d(0, 0, -9.81);
  LocalForce push{"push", {m.regions[0].elements[0]}, Eigen::Vector3d(0.05, 0, 0)};
  m.local_forces.push_back(push);
  SimulationOptions o;
  o.time_step_s = 5e-4;
  o.duration_s = 0.2;
  Simulator<double> s(&m, o);
  ASSERT_TRUE(s.Run().IsSolutionUsable());
  // The seam stays closed: the compartment volume is kept, so no gap opened.
  EXPECT_NEAR(ValueOf(s.CompartmentVolume(0)) / m.compartments[0].target_volume_m3, 1.0, 1e-9);
  // Both halves fell together: their centroids moved by the same amount in z.
  const auto mon = s.SampleMonitors();
  const auto& cols = s.MonitorColumns();
  auto col = [&](const std::string& n) { return mon[std::find(cols.begin(), cols.end(), n) - cols.begin()]; };
  const double fall = -0.5 * 9.81 * 0.04;  // free fall over 0.2 s, with some damping
  EXPECT_LT(col("north.centroid_z_m"), 0.5 * fall);
  EXPECT_LT(col("south.centroid_z_m"), 0.5 * fall);
}

TEST(Simulator, MonitorColumnsCarryUnits) {
  Model<double> m = PushedIncompressibleSphere();
  m.tracked.push_back({"tip", 0});
  Simulator<double> s(&m, SimulationOptions{});
  const auto& c = s.MonitorColumns();
  const std::vector<std::string> expected = {"time_s",         "sphere.kinetic_energy_J", "sphere.centroid_x_m",
                                             "sphere.centroid_y_m", "sphere.centroid_z_m", "sphere.volume_m3",
                                             "sphere.pressure_Pa",  "sphere.residual_m3",  "tip.x_m",
                                             "tip.y_m",             "tip.z_m"};
  EXPECT_EQ(c, expected);
  EXPECT_EQ(s.SampleMonitors().size(), c.size());
}

TEST(Simulator, StabilityGuardStopsWithReason) {
  SphereSpec spec;
  spec.k_N_per_m = 1e5;  // far too stiff for the step below
  Model<double> m = ElasticSphere(spec);
  m.x.col(0) *= 1.2;  // a deformed start
  SimulationOptions o;
  o.time_step_s = 5e-3;
  o.duration_s = 1.0;
  Simulator<double> s(&m, o);
  int observed = 0;
  const SimulationSummary summary = s.Run([&](const Simulator<double>&) {
    ++observed;
    return true;
  });
  EXPECT_EQ(summary.termination_type, TerminationType::kUnstable);
  EXPECT_FALSE(summary.IsSolutionUsable());
  EXPECT_FALSE(summary.warnings.empty()) << "the time step should have been flagged before the run";
  EXPECT_GT(summary.critical_time_step_s, 0.0);
  EXPECT_LT(summary.critical_time_step_s, o.time_step_s);
  EXPECT_EQ(summary.stop.region, "sphere");
  EXPECT_GE(summary.stop.step, 0);
  EXPECT_GT(summary.stop.suggested_time_step_s, 0.0);
  EXPECT_LT(summary.stop.suggested_time_step_s, summary.critical_time_step_s);
  EXPECT_GE(observed, 1);  // at t = 0, and at the last good step if it was not just sampled
  EXPECT_EQ(summary.steps, summary.stop.step);  // the failed step is not counted
  EXPECT_TRUE(m.x.allFinite());
}

TEST(Simulator, CriticalTimeStepOfOscillator) {
  // One mass on a LAF: 2 sqrt(m / k).
  Model<double> m = testing::PointMass(2.0, Eigen::Vector3d(0.01, 0, 0), Eigen::Vector3d::Zero());
  LinearActuator<double> a;
  a.element = 0;
  a.k_N_per_m = 50.0;
  m.actuators.push_back(a);
  Simulator<double> s(&m, SimulationOptions{});
  EXPECT_NEAR(s.EstimateCriticalTimeStep(), 2 * std::sqrt(2.0 / 50.0), 1e-6);
}

TEST(SimulationOptions, Validation) {
  std::string e;
  SimulationOptions o;
  EXPECT_TRUE(o.IsValid(&e));
  o.time_step_s = -1;
  EXPECT_FALSE(o.IsValid(&e));
  EXPECT_NE(e.find("time_step_s"), std::string::npos);
  o = SimulationOptions{};
  o.threads = 0;
  EXPECT_FALSE(o.IsValid(&e));
  Model<double> m = ElasticSphere(SphereSpec{});
  o.threads = 0;
  EXPECT_THROW(Simulator<double>(&m, o), std::invalid_argument);
}

TEST(ModelBuilder, RejectsBadSurfaces) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  MakeIcosphere(1, 0.05, Eigen::Vector3d::Zero(), &V, &F);
  RegionParameters p;
  p.require_closed = true;
  {
    ModelBuilder b;  // an open surface where a closed one is required
    Eigen::MatrixX3d Vo;
    MatrixX3i Fo;
    testing::CutMesh(V, F, [](const Eigen::RowVector3d& q) { return q.z() > -0.01; }, &Vo, &Fo);
    try {
      b.AddRegion("skin", Vo, Fo, p);
      FAIL();
    } catch (const ModelError& e) {
      EXPECT_NE(std::string(e.what()).find("region 'skin': a closed surface is required"), std::string::npos)
          << e.what();
    }
  }
  {
    ModelBuilder b;  // index out of range
    MatrixX3i Fb = F;
    Fb(3, 1) = 1000;
    EXPECT_THROW(b.AddRegion("x", V, Fb, p), ModelError);
  }
  {
    ModelBuilder b;  // one flipped triangle
    MatrixX3i Fb = F;
    std::swap(Fb(0, 1), Fb(0, 2));
    try {
      b.AddRegion("x", V, Fb, RegionParameters{});
      FAIL();
    } catch (const ModelError& e) {
      EXPECT_NE(std::string(e.what()).find("not consistently oriented"), std::string::npos);
    }
  }
  {
    ModelBuilder b;  // non-manifold: a fin on an edge
    Eigen::MatrixX3d Vb(V.rows() + 1, 3);
    Vb << V, Eigen::RowVector3d(1, 1, 1);
    MatrixX3i Fb(F.rows() + 1, 3);
    Fb << F, Eigen::RowVector3i(F(0, 0), F(0, 1), static_cast<int>(V.rows()));
    try {
      b.AddRegion("x", Vb, Fb, RegionParameters{});
      FAIL();
    } catch (const ModelError& e) {
      EXPECT_NE(std::string(e.what()).find("non-manifold"), std::string::npos) << e.what();
    }
  }
  {
    ModelBuilder b;  // inward-oriented compartment
    MatrixX3i Fb = F;
    Fb.col(1).swap(Fb.col(2));
    b.AddRegion("x", V, Fb, RegionParameters{});
    b.AddCompartment("c", {"x"});
    EXPECT_THROW(b.Build(), ModelError);
  }
}

}  // namespace
}  // namespace respira::sim
