// The rest shape of a loaded observation (rest_shape.h) and the plane
// obstacle it rests on (contact.h): from a known rest shape the loaded
// equilibrium is computed; the backward-displacement fixed point must give
// the rest shape back within 0.1 mm (hanging; on a table, off its contact
// patch, within 0.4 mm: see there), and the recovered model's equilibrium
// must match the observation within 0.1 mm.
#include <gtest/gtest.h>

#include <algorithm>

#include "respira/sim/builder.h"
#include "respira/sim/geometry.h"
#include "respira/sim/rest_shape.h"

namespace respira::sim {
namespace {

constexpr double kRadius = 0.05;

struct Ball {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  bool on_table = false;  // else: it hangs from its clamped top cap
};

Ball MakeBall(bool on_table) {
  Ball b;
  MakeIcosphere(2, kRadius, Eigen::Vector3d::Zero(), &b.V, &b.F);  // 162 nodes
  // Oblate (half as tall as wide): on the table it lies on its flat side,
  // and rolling lifts its centre, so gravity holds its orientation (a round
  // ball could roll freely, and its rest shape would be recovered only up to
  // that roll).
  b.V.col(1) *= 0.5;
  b.on_table = on_table;
  return b;
}

// An elastic shell: a membrane (Et 1e4 N/m, nu 0.3, D 1e-3 N m) plus shape
// memory (k 200 N/m), 2 kg under gravity -y, hanging from its top cap (a
// shell in tension: standing on a clamped bottom cap it buckles and snaps
// through to another equilibrium; standing free on the table too).
Model<double> BuildBall(const Ball& ball, const Matrix3X<double>& rest_m) {
  ModelBuilder b;
  RegionParameters p;
  p.mass_kg = 2.0;
  p.k_elasticity_N_per_m = 200.0;
  // Bending (D) and shape memory make the rest shape unique: a membrane
  // alone resists only changes of its metric, so every isometric bending of
  // the rest shape would have the same equilibrium.
  p.membrane = MembraneParameters{1e4, 0.3, 1e-3};
  p.require_closed = true;
  b.AddRegion("ball", rest_m.transpose(), ball.F, p);
  b.SetGravity({0, -9.81, 0});
  // Held by its top cap (like a supine trunk by its spine), and on the table
  // the lower wall is pushed up by the plane: the table carries part of the
  // weight, the cap the rest.
  if (ball.on_table)
    b.AddPlaneObstacle("table", "ball", Eigen::Vector3d(0, -0.5 * kRadius, 0), Eigen::Vector3d::UnitY());
  std::vector<Index> cap;
  for (Index e = 0; e < static_cast<Index>(rest_m.cols()); ++e)
    if (ball.V(e, 1) > 0.4 * kRadius) cap.push_back(e);  // by the reference mesh: the same nodes every build
  b.Fix(cap);
  return b.Build();
}

RestShapeOptions Options() {
  RestShapeOptions o;
  o.tolerance_m = 1e-5;
  o.max_iterations = 40;
  o.equilibrium.simulation.time_step_s = 2e-4;
  o.equilibrium.simulation.threads = 1;
  o.equilibrium.damping_rate_per_s = 30.0;
  o.equilibrium.speed_tolerance_m_per_s = 1e-8;
  o.equilibrium.max_time_s = 20.0;
  return o;
}

void CheckRecovery(bool on_table) {
  const Ball ball = MakeBall(on_table);
  const Matrix3X<double> rest_true = ball.V.transpose();
  RestShapeProblem problem;
  problem.build = [&](const Matrix3X<double>& rest) { return BuildBall(ball, rest); };
  RestShapeOptions options = Options();

  EquilibriumSummary es;
  problem.observed_m = LoadedEquilibrium(problem, rest_true, rest_true, options.equilibrium, &es);
  ASSERT_TRUE(es.converged) << es.message;
  const double sag = (problem.observed_m - rest_true).colwise().norm().maxCoeff();
  // A real load: the observation is millimetres away from the rest shape.
  EXPECT_GT(sag, 1e-3);
  if (on_table) {  // the table carries: nodes lie on it, none behind it
    const double bottom = -0.5 * kRadius;
    EXPECT_GE(problem.observed_m.row(1).minCoeff(), bottom - 1e-12);
    EXPECT_GE((problem.observed_m.row(1).array() < bottom + 1e-9).count(), 3);
  }

  Matrix3X<double> rest, eq;
  const RestShapeSummary s = SolveRestShape(problem, options, &rest, &eq);
  ASSERT_TRUE(s.converged) << s.message;
  EXPECT_LT(s.final_residual_m(), 1e-5);
  const Eigen::VectorXd error = (rest - rest_true).colwise().norm().transpose();
  if (!on_table) {
    EXPECT_LT(error.maxCoeff(), 1e-4) << s.message << "; forward displacement " << sag;
  } else {
    // The observation does not tell how far the contact patch's rest shape
    // reached behind the table (any farther reach gives the same flat patch,
    // pressed harder): the fixed point starts from the flat patch and keeps
    // it there, and the patch's neighbours follow it a little. Measured
    // (2026-12-21): 0.24 mm off the patch (nodes more than 1 cm above the
    // table), 1.23 mm on it, for a forward displacement of 2.4 mm; the
    // recovered equilibrium matches the observation within 0.01 mm all the same.
    const double bottom = -0.5 * kRadius;
    double off_patch = 0.0, on_patch = 0.0;
    for (Index e = 0; e < static_cast<Index>(error.size()); ++e) {
      if (problem.observed_m(1, e) > bottom + 0.01) off_patch = std::max(off_patch, error(e));
      else on_patch = std::max(on_patch, error(e));
    }
    EXPECT_LT(off_patch, 4e-4) << s.message << "; forward displacement " << sag;
    EXPECT_LT(on_patch, 2e-3) << s.message << "; forward displacement " << sag;
  }
  // The recovered model's equilibrium, computed afresh from its own rest
  // shape, reproduces the observation.
  const Matrix3X<double> again = LoadedEquilibrium(problem, rest, rest, options.equilibrium, &es);
  ASSERT_TRUE(es.converged) << es.message;
  const Matrix3X<double> d2 = again - problem.observed_m;
  EXPECT_LT(d2.colwise().norm().maxCoeff(), 1e-4);
}

TEST(RestShape, HangingShellRecoversItsRestShape) { CheckRecovery(false); }

TEST(RestShape, ShellOnATableRecoversItsRestShape) { CheckRecovery(true); }

TEST(PlaneObstacle, HoldsAFallingBallOnTheTable) {
  const Ball ball = MakeBall(true);
  Model<double> m = BuildBall(ball, ball.V.transpose());
  std::fill(m.fixed.begin(), m.fixed.end(), 0);  // let go of the cap
  m.x.row(1).array() += 0.01;  // dropped from 1 cm
  for (auto& c : m.damping_N_s_per_m) c = 0.5 / 162 * 30;
  SimulationOptions o;
  o.time_step_s = 2e-4;
  o.duration_s = 1.0;
  Simulator<double> sim(&m, o);
  const SimulationSummary s = sim.Run();
  ASSERT_TRUE(s.IsSolutionUsable()) << s.FullReport();
  // No node behind the plane y = -R / 2; the ball rests on it (lowest node on it).
  EXPECT_GE(m.x.row(1).minCoeff(), -0.5 * kRadius - 1e-12);
  EXPECT_NEAR(m.x.row(1).minCoeff(), -0.5 * kRadius, 1e-9);
}

}  // namespace
}  // namespace respira::sim
