// Rest shape of a loaded observation: see respira/sim/rest_shape.h.
#include "respira/sim/rest_shape.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>

namespace respira::sim {

namespace {

// Loads frozen at their t = 0 value (the settling run's clock moves on, the
// observation's loads do not), muscles off.
void HoldLoadsAtStart(Model<double>* m) {
  for (auto& f : m->local_forces) f.factor = PiecewiseLinear::Constant(f.factor(0.0));
  for (auto& p : m->pressure_loads) p.factor = PiecewiseLinear::Constant(p.factor(0.0));
  for (auto& d : m->imposed_displacements) d.factor = PiecewiseLinear::Constant(d.factor(0.0));
  m->muscles.clear();
}

// Elements whose position the model derives (rigid bodies, layers) or holds
// (fixed): a start position is not theirs to take.
std::vector<uint8_t> DerivedElements(const Model<double>& m) {
  std::vector<uint8_t> derived(m.fixed.begin(), m.fixed.end());
  for (const auto& b : m.rigid_bodies)
    for (Index e : b.elements) derived[e] = 1;
  for (const auto& l : m.layers)
    for (Index e : l.nodes) derived[e] = 1;
  for (const auto& d : m.imposed_displacements)
    for (Index e : d.elements) derived[e] = 1;
  return derived;
}

double MaxDistance(const Matrix3X<double>& a, const Matrix3X<double>& b) {
  return a.cols() == 0 ? 0.0 : (a - b).colwise().norm().maxCoeff();
}

}  // namespace

EquilibriumSummary SettleToEquilibrium(Model<double>* model, const EquilibriumOptions& options) {
  if (!(options.damping_rate_per_s > 0) || !(options.speed_tolerance_m_per_s > 0) || !(options.max_time_s > 0) ||
      !(options.check_every_s > 0))
    throw std::invalid_argument(
        "SettleToEquilibrium: damping_rate_per_s, speed_tolerance_m_per_s, max_time_s and check_every_s must be > 0");
  HoldLoadsAtStart(model);
  for (size_t e = 0; e < model->mass_kg.size(); ++e)
    model->damping_N_s_per_m[e] += options.damping_rate_per_s * model->mass_kg[e];
  model->v.setZero();
  SimulationOptions so = options.simulation;
  so.duration_s = options.max_time_s;
  so.guard.estimate_critical_time_step = false;
  Simulator<double> simulator(model, so);
  const int64_t every = std::max<int64_t>(1, std::llround(options.check_every_s / so.time_step_s));
  const int64_t max_steps = std::max<int64_t>(1, std::llround(options.max_time_s / so.time_step_s));
  EquilibriumSummary s;
  for (int64_t k = 1; k <= max_steps; ++k) {
    const bool check = k % every == 0 || k == max_steps;
    if (!simulator.Step(check)) {
      const StopReason& r = simulator.stop_reason();
      s.steps = simulator.steps();
      s.time_s = simulator.time_s();
      s.failed = true;
      s.message = "the settling run failed at t = " + std::to_string(r.time_s) + " s: " + r.what +
                  (r.region.empty() ? "" : " (region " + r.region + ")");
      return s;
    }
    if (!check) continue;
    s.max_speed_m_per_s = model->v.cols() ? model->v.colwise().norm().maxCoeff() : 0.0;
    if (s.max_speed_m_per_s < options.speed_tolerance_m_per_s) {
      s.converged = true;
      break;
    }
  }
  s.steps = simulator.steps();
  s.time_s = simulator.time_s();
  std::ostringstream msg;
  msg << (s.converged ? "settled" : "not settled") << " after " << s.time_s << " s (max speed "
      << s.max_speed_m_per_s << " m/s)";
  s.message = msg.str();
  return s;
}

Matrix3X<double> LoadedEquilibrium(const RestShapeProblem& problem, const Matrix3X<double>& rest_m,
                                   const Matrix3X<double>& start_m, const EquilibriumOptions& options,
                                   EquilibriumSummary* summary) {
  Model<double> m = problem.build(rest_m);
  if (m.x.cols() != rest_m.cols() || start_m.cols() != rest_m.cols())
    throw std::invalid_argument("LoadedEquilibrium: the model has " + std::to_string(m.x.cols()) +
                                " elements, the rest shape " + std::to_string(rest_m.cols()) + " and the start " +
                                std::to_string(start_m.cols()));
  const std::vector<uint8_t> derived = DerivedElements(m);
  for (Index e = 0; e < m.num_elements(); ++e)
    if (!derived[e]) m.x.col(e) = start_m.col(e);
  const EquilibriumSummary s = SettleToEquilibrium(&m, options);
  if (summary) *summary = s;
  return m.x;
}

RestShapeSummary SolveRestShape(const RestShapeProblem& problem, const RestShapeOptions& options,
                                Matrix3X<double>* rest_m, Matrix3X<double>* equilibrium_m) {
  if (!problem.build) throw std::invalid_argument("SolveRestShape: no build function");
  if (!(options.tolerance_m > 0) || options.max_iterations < 1)
    throw std::invalid_argument("SolveRestShape: tolerance_m must be > 0 and max_iterations >= 1");
  const Matrix3X<double>& obs = problem.observed_m;
  RestShapeSummary summary;
  Matrix3X<double> X = obs, best_X = obs, best_eq;
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < options.max_iterations; ++k) {
    EquilibriumSummary es;
    // Started from the observation: once X is close, so is the equilibrium.
    Matrix3X<double> eq = LoadedEquilibrium(problem, X, obs, options.equilibrium, &es);
    if (options.align_free_rigid_motion) {
      const Eigen::Matrix4d T = Eigen::umeyama(eq, obs, false);
      eq = (T.topLeftCorner<3, 3>() * eq).colwise() + T.topRightCorner<3, 1>();
    }
    summary.iterations = k + 1;
    summary.equilibrium_time_s += es.time_s;
    if (!es.converged) summary.unsettled_iterations++;
    if (es.failed)
      throw std::invalid_argument("SolveRestShape: iteration " + std::to_string(k) + ": " + es.message);
    const double r = MaxDistance(eq, obs);
    summary.residual_m.push_back(r);
    if (k == 0) summary.initial_sag_m = r;
    if (r < best) best = r, best_X = X, best_eq = eq;
    if (r < options.tolerance_m) {
      summary.converged = true;
      break;
    }
    X += obs - eq;
  }
  summary.max_correction_m = MaxDistance(best_X, obs);
  std::ostringstream msg;
  msg << (summary.converged ? "converged" : "did not converge") << " in " << summary.iterations
      << " iterations: max |x_eq - x_obs| " << best * 1e3 << " mm (tolerance " << options.tolerance_m * 1e3
      << " mm), sag of the observation taken as rest " << summary.initial_sag_m * 1e3
      << " mm, max rest-shape correction " << summary.max_correction_m * 1e3 << " mm";
  summary.message = msg.str();
  if (rest_m) *rest_m = best_X;
  if (equilibrium_m) *equilibrium_m = best_eq;
  return summary;
}

}  // namespace respira::sim
