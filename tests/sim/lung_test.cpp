// Lungs with their own pressure (sim/include/respira/sim/lung.h): the law's
// kernels, the pleural forces and their pass-back through a layer's binding,
// a balloon held by LAFs against a pressure step (first-order RC response),
// and exact Jet derivatives through a run.
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "respira/sim/lung.h"
#include "sim_test_util.h"

namespace respira::sim {
namespace {

TEST(LungLaw, LinearAndCurveRecoilAndPleuralPressure) {
  LungMechanics<double> lung;
  lung.compliance_m3_per_Pa = 2e-6;
  lung.relaxation_volume_m3 = 2e-3;
  lung.resistance_Pa_s_per_m3 = 2e5;
  // 0.5 L above V0 at C_L = 2e-6 m^3/Pa: P_L = 250 Pa; Q = 0.5 L/s: P_alv = -100 Pa.
  const LungState<double> s = LungStateFrom(lung, 2.5e-3, 5e-4);
  EXPECT_NEAR(s.alveolar_pressure_Pa, -100.0, 1e-9);
  EXPECT_NEAR(s.pleural_pressure_Pa, -350.0, 1e-9);
  EXPECT_NEAR(LungFlowM3PerS(2.5e-3, 2.4e-3, 1e-3), 0.1, 1e-12);
  EXPECT_EQ(LungFlowM3PerS(2.5e-3, 2.4e-3, 0.0), 0.0);
  // A curve: (2 L, 0), (3 L, 200 Pa), (4 L, 600 Pa); inside and extrapolated.
  lung.curve_volume_m3 = {2e-3, 3e-3, 4e-3};
  lung.curve_pressure_Pa = {0.0, 200.0, 600.0};
  EXPECT_NEAR(LungRecoilPressurePa(lung, 2.5e-3), 100.0, 1e-9);
  EXPECT_NEAR(LungRecoilPressurePa(lung, 3.5e-3), 400.0, 1e-9);
  EXPECT_NEAR(LungRecoilPressurePa(lung, 1.5e-3), -100.0, 1e-9);
  EXPECT_NEAR(LungRecoilPressurePa(lung, 5e-3), 1000.0, 1e-9);
  // The slope is the segment's, in a Jet too.
  using Jet = ceres::Jet<double, 1>;
  LungMechanics<Jet> lj;
  lj.curve_volume_m3 = lung.curve_volume_m3;
  lj.curve_pressure_Pa = lung.curve_pressure_Pa;
  EXPECT_NEAR(LungRecoilPressurePa(lj, Jet(3.5e-3, 0)).v[0], 4e5, 1e-6);
}

// A linear lung law: C_L, V0, R.
LungMechanics<double> LinearLaw(double compliance_m3_per_Pa, double relaxation_volume_m3,
                                double resistance_Pa_s_per_m3 = 0.0) {
  LungMechanics<double> law;
  law.compliance_m3_per_Pa = compliance_m3_per_Pa;
  law.relaxation_volume_m3 = relaxation_volume_m3;
  law.resistance_Pa_s_per_m3 = resistance_Pa_s_per_m3;
  return law;
}

// An icosphere (radius r, 162 nodes) as an elastic region with no shape
// memory, each node held by a LAF of stiffness k to its rest position, in a
// viscous medium c per node; optionally a lung layer inside it.
struct Balloon {
  double radius_m = 0.05;
  double mass_kg = 0.81;  // 5 g per node
  double k_N_per_m = 100.0;
  double damping_N_s_per_m = 1e-3;
  bool layer = false;     // the lung is a layer 4 mm inside (else the balloon itself)
};

ModelBuilder BalloonBuilder(const Balloon& spec) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  MakeIcosphere(2, spec.radius_m, Eigen::Vector3d::Zero(), &V, &F);
  ModelBuilder b;
  RegionParameters p;
  p.mass_kg = spec.mass_kg;
  p.k_elasticity_N_per_m = 0.0;
  p.damping_N_s_per_m = spec.damping_N_s_per_m;
  p.require_closed = true;
  b.AddRegion("wall", V, F, p);
  for (Index e : b.RegionElements(0)) {
    LinearActuator<double> a;
    a.name = "hold";
    a.element = e;
    a.k_N_per_m = spec.k_N_per_m;
    a.target_point_m = b.Position(e);
    b.AddActuator(a);
  }
  if (spec.layer) {
    Eigen::MatrixX3d Vl;
    MatrixX3i Fl;
    MakeIcosphere(2, spec.radius_m - 0.004, Eigen::Vector3d::Zero(), &Vl, &Fl);
    // Rotated, so that lung nodes do not sit on the wall's vertices.
    Vl = Vl * Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix().transpose();
    b.AddLayerRegion("lung", Vl, Fl, {"wall"});
  }
  return b;
}

// S = |B^T g|^2 = sum over the wall elements of |G_e|^2, G the pleural force
// per pascal passed to them: the wall's compliance for the lung volume is
// C_w = S / k (each node moves G_e P / k).
Matrix3X<double> PassedGradient(const Model<double>& m) {
  Matrix3X<double> G = Matrix3X<double>::Zero(3, m.num_elements());
  Matrix3X<double> g;
  LungVolumeAndGradient(m.x, m.lungs[0], &g);
  AddPleuralForces(m.lungs[0], m.lungs[0].layer >= 0 ? &m.layers[m.lungs[0].layer].binding : nullptr, g, 1.0, &G);
  return G;
}
double PassedGradientSquared(const Model<double>& m) { return PassedGradient(m).squaredNorm(); }

// grad V of region 0's closed surface per element.
Matrix3X<double> WallVolumeGradient(const Model<double>& m) {
  Matrix3X<double> g = Matrix3X<double>::Zero(3, m.num_elements());
  const Triangles& F = m.regions[0].triangles;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    Vec3<double> ga, gb, gc;
    FaceVolumeGradient<double>(m.x.col(F(f, 0)), m.x.col(F(f, 1)), m.x.col(F(f, 2)), &ga, &gb, &gc);
    g.col(F(f, 0)) += ga;
    g.col(F(f, 1)) += gb;
    g.col(F(f, 2)) += gc;
  }
  return g;
}

TEST(LungForces, VolumeGradientMatchesFiniteDifferences) {
  Balloon spec;
  ModelBuilder b = BalloonBuilder(spec);
  b.AddLungMechanics("wall", LinearLaw(1e-7, 5e-4));
  Model<double> m = b.Build();
  // Perturb the shape so that the gradient is not radial.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1e-3, 1e-3);
  for (int i = 0; i < m.num_elements(); ++i)
    for (int k = 0; k < 3; ++k) m.x(k, i) += u(rng);
  Matrix3X<double> g;
  const double V = LungVolumeAndGradient(m.x, m.lungs[0], &g);
  EXPECT_NEAR(V, SurfaceVolume(m.x, m.regions[0].triangles), 1e-18);
  const double h = 1e-7;
  for (int j : {0, 17, 100}) {
    for (int k = 0; k < 3; ++k) {
      Matrix3X<double> xp = m.x, xm = m.x, scratch;
      xp(k, m.lungs[0].nodes[j]) += h;
      xm(k, m.lungs[0].nodes[j]) -= h;
      const double fd = (LungVolumeAndGradient(xp, m.lungs[0], &scratch) -
                         LungVolumeAndGradient(xm, m.lungs[0], &scratch)) / (2 * h);
      // Round-off of V / h is about 1e-16 * 5e-4 / 1e-7 = 5e-13 m^2.
      EXPECT_NEAR(g(k, j), fd, 1e-6 * g.col(j).norm()) << "node " << j << " axis " << k;
    }
  }
  // A closed surface: the pleural forces have no net force.
  EXPECT_LT(g.rowwise().sum().norm(), 1e-14 * g.colwise().norm().sum());
}

TEST(LungForces, PassedBackThroughBindingWeightsSumToTheLayerForces) {
  Balloon spec;
  spec.layer = true;
  ModelBuilder b = BalloonBuilder(spec);
  b.AddLungMechanics("lung", LinearLaw(1e-7, 3e-4));
  const Model<double> m = b.Build();
  ASSERT_EQ(m.lungs[0].layer, 0);
  const LayerBinding& binding = m.layers[0].binding;
  // Any per-node forces (not a gradient): the passed-back sum is the sum.
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  Matrix3X<double> f(3, static_cast<Eigen::Index>(m.lungs[0].nodes.size()));
  for (Eigen::Index j = 0; j < f.cols(); ++j)
    for (int k = 0; k < 3; ++k) f(k, j) = n01(rng);
  Matrix3X<double> passed = Matrix3X<double>::Zero(3, m.num_elements());
  AddPleuralForces(m.lungs[0], &binding, f, -490.0, &passed);
  const Eigen::Vector3d on_layer = -490.0 * f.rowwise().sum();
  EXPECT_LT((passed.rowwise().sum() - on_layer).norm(), 1e-11 * 490.0 * f.colwise().norm().sum());
  // Only the followed wall's elements receive forces.
  for (Index e : m.lungs[0].nodes) EXPECT_EQ(passed.col(e).norm(), 0.0);
  // The pleural forces themselves: no net force on the wall either, and the
  // wall is pulled inwards (P_pl < 0) all round.
  Matrix3X<double> g;
  LungVolumeAndGradient(m.x, m.lungs[0], &g);
  passed.setZero();
  AddPleuralForces(m.lungs[0], &binding, g, -490.0, &passed);
  double total = 0.0;
  for (Index e : m.regions[0].elements) {
    total += passed.col(e).norm();
    EXPECT_LT(passed.col(e).dot(m.x.col(e)), 0.0) << "element " << e;
  }
  EXPECT_GT(total, 0.0);
  EXPECT_LT(passed.rowwise().sum().norm(), 1e-12 * total);
}

struct RcRun {
  std::vector<double> t_s, volume_m3, pleural_Pa, flow_m3_per_s;
  double rest_volume_m3 = 0, c_total_m3_per_Pa = 0, tau_s = 0;
  double applied_Pa = 0;  // the suction as a pressure on the lung
  SimulationSummary summary;
};

// The balloon's lung at rest has V = V0 (no pleural pressure); at t = 0 an
// inflating pressure load p_app < 0 is applied to the wall (a pleural
// suction from outside). Linear theory: C_w dP_pl ... the wall moves
// G_e (P_pl - p_app) / k, so dV = (P_pl - p_app) C_w with C_w = S / k; the
// lung: P_pl = -R Q - dV / C_L. Hence R_tot Q = -p_app - dV / C_total,
// C_total = 1 / (1 / C_w + 1 / C_L), and dV(t) = -p_app C_total (1 - exp(-t / tau)),
// tau = R_tot C_total with R_tot = R + c / S (the medium's damping on the
// same mode: force c v_e, v_e = G_e Q / S).
RcRun RunBalloon(bool layer) {
  Balloon spec;
  spec.layer = layer;
  ModelBuilder b = BalloonBuilder(spec);
  RcRun out;
  const std::string lung_region = layer ? "lung" : "wall";
  {
    // S and V0 from the model at rest.
    LungMechanics<double> probe;
    probe.compliance_m3_per_Pa = 1;
    probe.relaxation_volume_m3 = 0;
    ModelBuilder pb = b;
    pb.AddLungMechanics(lung_region, probe);
    const Model<double> pm = pb.Build();
    const Matrix3X<double> G = PassedGradient(pm);
    const double S = G.squaredNorm();
    // The suction acts on the wall's volume, the lung's law on the lung's:
    // for the lung it is a pressure p_app X / S, X = G . grad V_wall (X = S
    // when the lung is the wall itself).
    const double X = (G.array() * WallVolumeGradient(pm).array()).sum();
    const double c_wall = S / spec.k_N_per_m;
    const double c_lung = c_wall;  // equal: the lung takes half of the load
    out.c_total_m3_per_Pa = 1.0 / (1.0 / c_wall + 1.0 / c_lung);
    const double tau = 0.1;
    const double R = tau / out.c_total_m3_per_Pa - spec.damping_N_s_per_m / S;
    out.tau_s = tau;
    out.rest_volume_m3 = SurfaceVolume(pm.x, pm.regions[pm.lungs[0].region].triangles);
    LungMechanics<double> law;
    law.compliance_m3_per_Pa = c_lung;
    law.relaxation_volume_m3 = out.rest_volume_m3;
    law.resistance_Pa_s_per_m3 = R;
    b.AddLungMechanics(lung_region, law);
    // dV = 0.4% of the balloon's volume.
    out.applied_Pa = -0.004 * SurfaceVolume(pm.x, pm.regions[0].triangles) / out.c_total_m3_per_Pa;
    b.AddPressureLoad("suction", "wall", out.applied_Pa * S / X);
  }
  Model<double> m = b.Build();
  SimulationOptions o;
  o.time_step_s = 1e-4;
  o.duration_s = 1.0;
  o.monitor_every_n_steps = 100;
  Simulator<double> sim(&m, o);
  out.summary = sim.Run([&](const Simulator<double>& s) {
    const LungState<double> st = s.LungStateNow(0);
    out.t_s.push_back(s.time_s());
    out.volume_m3.push_back(st.volume_m3);
    out.pleural_Pa.push_back(st.pleural_pressure_Pa);
    out.flow_m3_per_s.push_back(st.flow_m3_per_s);
    return true;
  });
  return out;
}

void ExpectRcResponse(const RcRun& r, const char* what) {
  ASSERT_EQ(r.summary.termination_type, TerminationType::kCompleted) << what << ": " << r.summary.message;
  EXPECT_TRUE(r.summary.warnings.empty()) << what << ": " << r.summary.warnings.front();
  const double dv_inf = -r.applied_Pa * r.c_total_m3_per_Pa;
  for (size_t i = 0; i < r.t_s.size(); ++i) {
    const double t = r.t_s[i];
    const double expected = dv_inf * (1.0 - std::exp(-t / r.tau_s));
    const double dv = r.volume_m3[i] - r.rest_volume_m3;
    // To 3% of the final step (inertia, 0.25% of tau; the geometry's
    // nonlinearity at 0.4% volume change; the layer's normal not differentiated).
    EXPECT_NEAR(dv, expected, 0.03 * dv_inf) << what << " at t = " << t << " s";
  }
  // The final volume (10 tau): V0 + C_total (-p_app) to 2%, and at rest.
  EXPECT_NEAR((r.volume_m3.back() - r.rest_volume_m3) / dv_inf, 1.0, 0.02) << what;
  EXPECT_LT(std::abs(r.flow_m3_per_s.back()), 1e-3 * dv_inf / r.tau_s) << what;
  // The pleural pressure at equilibrium: -dV / C_L = p_app / 2 (C_L = C_w).
  EXPECT_NEAR(r.pleural_Pa.back() / (0.5 * r.applied_Pa), 1.0, 0.02) << what;
  // The time constant from the curve: at t = tau, 1 - 1/e of the step, to 3%.
  for (size_t i = 0; i < r.t_s.size(); ++i)
    if (std::abs(r.t_s[i] - r.tau_s) < 1e-9)
      EXPECT_NEAR((r.volume_m3[i] - r.rest_volume_m3) / dv_inf, 1.0 - std::exp(-1.0), 0.03 * (1 - std::exp(-1.0)))
          << what;
}

TEST(LungBalloon, PressureStepFollowsFirstOrderLawOnItsOwnNodes) { ExpectRcResponse(RunBalloon(false), "own nodes"); }

TEST(LungBalloon, PressureStepFollowsFirstOrderLawThroughLayerBinding) {
  ExpectRcResponse(RunBalloon(true), "layer");
}

TEST(LungBalloon, TimeStepLimitWarnsForAnExplicitResistance) {
  Balloon spec;
  ModelBuilder b = BalloonBuilder(spec);
  b.AddLungMechanics("wall", LinearLaw(1e-7, 5.2e-4, 3e6));
  Model<double> m = b.Build();
  SimulationOptions o;
  o.time_step_s = 1e-4;
  o.duration_s = 0.0;
  Simulator<double> sim(&m, o);
  // mu = sum |G_e|^2 / m_e (no rigid body here).
  const Matrix3X<double> G = PassedGradient(m);
  double mu = 0.0;
  for (int e = 0; e < m.num_elements(); ++e) mu += G.col(e).squaredNorm() / m.mass_kg[e];
  EXPECT_NEAR(sim.LungMobility(0) / mu, 1.0, 1e-12);
  std::string which;
  const double limit = sim.LungTimeStepLimit(0, &which);
  EXPECT_NEAR(limit, std::min(2.0 / (3e6 * sim.LungMobility(0)), 2.0 * std::sqrt(1e-7 / sim.LungMobility(0))),
              1e-12);
  o.time_step_s = 1.5 * limit;
  Simulator<double> fast(&m, o);
  const SimulationSummary s = fast.Run();
  ASSERT_FALSE(s.warnings.empty());
  EXPECT_NE(s.warnings.back().find("lung 'wall'"), std::string::npos) << s.warnings.back();
}

TEST(LungBalloon, JetDerivativesMatchCentralDifferences) {
  using Jet = ceres::Jet<double, 2>;
  Balloon spec;
  spec.layer = true;
  auto model = [&](double C, double R) {
    ModelBuilder b = BalloonBuilder(spec);
    LungMechanics<double> law;
    law.compliance_m3_per_Pa = C;
    law.relaxation_volume_m3 = 3.0e-4;  // below the rest volume: the lung pulls from the start
    law.resistance_Pa_s_per_m3 = R;
    b.AddLungMechanics("lung", law);
    return b.Build();
  };
  auto run = [&](auto m) {
    using T = typename decltype(m.x)::Scalar;
    SimulationOptions o;
    o.time_step_s = 1e-4;
    o.duration_s = 0.05;
    o.guard.estimate_critical_time_step = false;
    Simulator<T> s(&m, o);
    s.Run();
    return s.LungStateNow(0);
  };
  const double C = 3e-8, R = 3e6;
  Model<Jet> mj = CastModel<Jet>(model(C, R));
  mj.lungs[0].compliance_m3_per_Pa = Jet(C, 0);
  mj.lungs[0].resistance_Pa_s_per_m3 = Jet(R, 1);
  const LungState<Jet> sj = run(mj);
  const double hc = 1e-5 * C, hr = 1e-5 * R;
  const LungState<double> cp = run(model(C + hc, R)), cm = run(model(C - hc, R));
  const LungState<double> rp = run(model(C, R + hr)), rm = run(model(C, R - hr));
  const double dv_dc = (cp.volume_m3 - cm.volume_m3) / (2 * hc);
  const double dv_dr = (rp.volume_m3 - rm.volume_m3) / (2 * hr);
  const double dp_dc = (cp.pleural_pressure_Pa - cm.pleural_pressure_Pa) / (2 * hc);
  const double dp_dr = (rp.pleural_pressure_Pa - rm.pleural_pressure_Pa) / (2 * hr);
  ASSERT_GT(std::abs(dv_dc), 0.0);
  ASSERT_GT(std::abs(dv_dr), 0.0);
  EXPECT_NEAR(sj.volume_m3.v[0] / dv_dc, 1.0, 1e-4);
  EXPECT_NEAR(sj.volume_m3.v[1] / dv_dr, 1.0, 1e-4);
  EXPECT_NEAR(sj.pleural_pressure_Pa.v[0] / dp_dc, 1.0, 1e-4);
  EXPECT_NEAR(sj.pleural_pressure_Pa.v[1] / dp_dr, 1.0, 1e-4);
  EXPECT_NEAR(sj.volume_m3.a, run(model(C, R)).volume_m3, 1e-18);
}

TEST(LungBuilder, RefusesOpenRegionsAndFallingCurves) {
  Balloon spec;
  LungMechanics<double> law;
  law.compliance_m3_per_Pa = 1e-7;
  law.relaxation_volume_m3 = 5e-4;
  {
    ModelBuilder b = BalloonBuilder(spec);
    b.AddLungMechanics("nothing", law);
    EXPECT_THROW(b.Build(), ModelError);
  }
  LungMechanics<double> curve;
  curve.curve_volume_m3 = {1e-4, 2e-4};
  curve.curve_pressure_Pa = {100.0, 50.0};
  ModelBuilder b = BalloonBuilder(spec);
  try {
    b.AddLungMechanics("wall", curve);
    FAIL() << "a falling recoil curve was accepted";
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("must increase"), std::string::npos) << e.what();
  }
  law.compliance_m3_per_Pa = 0;
  EXPECT_THROW(b.AddLungMechanics("wall", law), ModelError);
}

TEST(LungBuilder, RestPleuralPressureSetsTheRelaxationVolume) {
  Balloon spec;
  ModelBuilder b = BalloonBuilder(spec);
  LungMechanics<double> law;
  law.compliance_m3_per_Pa = 1e-7;
  law.resistance_Pa_s_per_m3 = 1e5;
  b.AddLungMechanics("wall", law, "", -490.0);
  const Model<double> m = b.Build();
  const double v = SurfaceVolume(m.x, m.regions[0].triangles);
  EXPECT_NEAR(m.lungs[0].relaxation_volume_m3, v - 1e-7 * 490.0, 1e-15);
  SimulationOptions o;
  o.duration_s = 0;
  Model<double> mm = m;
  Simulator<double> s(&mm, o);
  EXPECT_NEAR(s.LungStateNow(0).pleural_pressure_Pa, -490.0, 1e-9);
  // The monitors: the lung's columns, and no second volume column for its region.
  const auto& cols = s.MonitorColumns();
  EXPECT_EQ(std::count(cols.begin(), cols.end(), "wall.volume_m3"), 1);
  EXPECT_EQ(std::count(cols.begin(), cols.end(), "wall.pleural_pressure_Pa"), 1);
  EXPECT_EQ(std::count(cols.begin(), cols.end(), "wall.transdiaphragmatic_pressure_Pa"), 0);
}

}  // namespace
}  // namespace respira::sim
