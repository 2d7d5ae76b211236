// The fixed-structure tracking solver (registration/src/track_solver.h): its
// gradient against central differences of its cost, on the 20 mm trunk twin,
// full (sparse) and bones only (dense), at a state away from the fit with
// some markers in Huber's linear zone, some missing and some flagged.
#include "track_solver.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "twin.h"

namespace respira::registration::testing {
namespace {

struct TrackCase {
  internal::PiecewiseData d;
  internal::PiecewiseState s;
  std::vector<Eigen::Vector3d> measured;
  std::vector<uint8_t> valid;
};

TrackCase MakeTrackCase(bool bones_only, uint32_t seed) {
  const sim::Model<double>& m = GenericTrunk().model;
  const Subject subject = MakeSubject(m, SubjectOptions());
  TrackCase u;
  u.d.model = &m;
  u.d.ex = internal::BuildExpressions(m, subject.similarity, RegistrationOptions().graph_spacing_m);
  u.d.markers = subject.markers;
  u.d.fit_scale = false;
  u.d.bones_only = bones_only;
  u.d.pose_prior_scale = 0.25;
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  u.s.ds = 0.01;
  u.s.poses.resize(6 * m.rigid_bodies.size());
  for (size_t k = 0; k < u.s.poses.size(); ++k) u.s.poses[k] = (k % 6 < 3 ? 2e-3 : 1e-3) * g(rng);
  u.s.nodes.resize(3 * u.d.ex.num_nodes);
  for (double& v : u.s.nodes) v = 1e-3 * g(rng);
  u.d.prior = u.s;  // priors centred off the evaluation point, so that they add to the gradient
  for (double& v : u.d.prior.poses) v += 0.01 * g(rng);
  for (double& v : u.d.prior.nodes) v += 1e-3 * g(rng);
  u.measured = subject.frame.measured_m;
  u.valid = subject.frame.valid;
  u.s.outlier.assign(u.measured.size(), 0);
  for (size_t i = 0; i < u.measured.size(); i += 9) u.s.outlier[i] = 1;
  return u;
}

void CheckGradient(bool bones_only) {
  TrackCase u = MakeTrackCase(bones_only, 7);
  RegistrationOptions o;
  internal::FrameSolver solver(u.d, o, u.s);
  Eigen::VectorXd grad;
  const double cost = solver.Cost(u.measured, u.valid, u.s, &grad);
  ASSERT_EQ(grad.size(), solver.num_unknowns());
  const int nb = static_cast<int>(u.s.poses.size());
  EXPECT_EQ(solver.num_unknowns(), bones_only ? nb : nb + static_cast<int>(u.s.nodes.size()));
  double worst = 0;
  int checked = 0;
  for (int k = 0; k < solver.num_unknowns(); k += (k < nb ? 1 : 5)) {
    const bool pose = k < nb;
    double& v = pose ? u.s.poses[k] : u.s.nodes[k - nb];
    const double h = 1e-7, v0 = v;
    v = v0 + h;
    const double cp = solver.Cost(u.measured, u.valid, u.s, nullptr);
    v = v0 - h;
    const double cm = solver.Cost(u.measured, u.valid, u.s, nullptr);
    v = v0;
    const double fd = (cp - cm) / (2 * h);
    const double err = std::abs(fd - grad(k)) / std::max(1.0, std::abs(grad(k)));
    worst = std::max(worst, err);
    EXPECT_LE(err, 1e-4) << "unknown " << k << ": analytic " << grad(k) << ", central difference " << fd;
    ++checked;
  }
  std::printf("%s: cost %.6g, %d of %d unknowns checked, worst relative gradient error %.2e\n",
              bones_only ? "bones only" : "full", cost, checked, solver.num_unknowns(), worst);
  EXPECT_GT(cost, 0);
}

// Bones only, one frame solved from the similarity (no piecewise fit, the
// soft tissue held undeformed, the priors centred there): far from the
// fit, the bones stretch many links past their dead zone. Converged to a
// stationary point of the cost (the gradient 1e-5 of the start's) in a
// few factorisations (main's solver before the line search and the
// links' low-rank updates: no convergence in 4 x 25 steps, cost 867
// against 641). The full problem from this start takes more than the
// 4 x 25 steps with either solver; tracking starts from the previous
// frame's fit (Twin.Tracking*).
void CheckSolve(bool bones_only, int max_factorizations) {
  TrackCase u = MakeTrackCase(bones_only, 7);
  u.d.prior = internal::PiecewiseState();
  u.s.ds = 0;
  std::fill(u.s.poses.begin(), u.s.poses.end(), 0.0);
  std::fill(u.s.nodes.begin(), u.s.nodes.end(), 0.0);
  std::fill(u.s.outlier.begin(), u.s.outlier.end(), 0);
  RegistrationOptions o;
  internal::FrameSolver solver(u.d, o, u.s);
  Eigen::VectorXd g0, g1;
  solver.Cost(u.measured, u.valid, u.s, &g0);
  const internal::PiecewiseReport rep = solver.Solve(u.measured, u.valid, 4, &u.s);
  const double cost = solver.Cost(u.measured, u.valid, u.s, &g1);
  std::printf("%s: %s, %d outer loops, %d Gauss-Newton steps, %d factorisations, cost %.6g, |g| %.3g -> %.3g\n",
              bones_only ? "bones only" : "full", rep.termination_type.c_str(), rep.iterations,
              rep.solver_iterations, rep.factorizations, cost, g0.norm(), g1.norm());
  EXPECT_EQ(rep.termination_type, "converged") << rep.message;
  EXPECT_LE(g1.norm(), 1e-5 * g0.norm());
  EXPECT_LE(rep.factorizations, max_factorizations);
}

TEST(TrackSolver, GradientMatchesCentralDifferences) { CheckGradient(false); }
TEST(TrackSolver, BonesOnlyGradientMatchesCentralDifferences) { CheckGradient(true); }
TEST(TrackSolver, BonesOnlyFarFromTheFitConvergesToAStationaryPoint) { CheckSolve(true, 40); }

}  // namespace
}  // namespace respira::registration::testing
