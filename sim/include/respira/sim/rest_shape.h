#pragma once
// The unloaded rest shape of an observed, loaded geometry (issue 12 item 1).
//
// A geometry from imaging is a loaded shape: the body lies on a table under
// gravity. Given the observed positions x_obs and a way to build the model
// at any rest shape X (with its loads: gravity, a support), the rest shape
// is the X whose static equilibrium x_eq(X) under those loads is x_obs. It
// is found by the backward-displacement fixed point of cardiac mechanics
// (Sellier 2011, "An iterative method for the inverse elasto-static
// problem", J Fluids Struct 27; Bols et al. 2013, "A computational method
// to assess the in vivo stresses and unloaded configuration of patient-
// specific blood vessels", J Comput Appl Math 246):
//
//   X_0 = x_obs,   X_{k+1} = X_k + (x_obs - x_eq(X_k)),
//
// stopped when max_e |x_eq,e - x_obs,e| < tolerance_m.
//
// Every rest-dependent quantity (shape-memory coding, membrane rest data,
// link rest lengths, layer offsets, compartment target volumes, rigid
// bodies' mass properties) is recomputed by the problem's `build` from X,
// which is why the rest shape is a preprocessing step on Model<double> and
// not templated: the builder that derives those quantities is double-only,
// and nothing downstream differentiates through the rest shape.
//
// The equilibrium (SettleToEquilibrium) is the dynamic simulation with an
// extra mass-proportional damping c_e = damping_rate_per_s m_e, run until
// every element's speed is below speed_tolerance_m_per_s. Loads are held at
// their t = 0 value and muscles are off (the rest shape is that of the
// relaxed body).
#include <functional>
#include <string>
#include <vector>

#include "respira/sim/model.h"
#include "respira/sim/simulator.h"

namespace respira::sim {

struct EquilibriumOptions {
  // The run's options (time step, threads, guard); duration_s is ignored.
  SimulationOptions simulation;
  double damping_rate_per_s = 30.0;         // extra damping c = rate * m, 1/s
  double speed_tolerance_m_per_s = 1e-6;    // settled when every |v| is below this
  double max_time_s = 30.0;                 // give up after this simulated time
  double check_every_s = 0.01;              // speed check interval
};

struct EquilibriumSummary {
  bool converged = false;
  bool failed = false;                       // the run stopped (unstable, constraint failure): see message
  double time_s = 0.0;                       // simulated time to settle
  int64_t steps = 0;
  double max_speed_m_per_s = 0.0;            // at the end
  std::string message;
};

// Settles `model` (in place: x, v, rigid poses) to its static equilibrium
// under its loads at t = 0, muscles off. Starts from model->x as it is.
EquilibriumSummary SettleToEquilibrium(Model<double>* model, const EquilibriumOptions& options);

struct RestShapeProblem {
  // Observed (loaded) positions, m, one column per element of the model
  // that `build` returns.
  Matrix3X<double> observed_m;
  // The model whose rest shape is `rest_m` (same elements, same order), with
  // every rest-dependent quantity derived from it and the loads of the
  // observation (gravity, support). Throws on a bad geometry.
  std::function<Model<double>(const Matrix3X<double>& rest_m)> build;
};

struct RestShapeOptions {
  double tolerance_m = 1e-5;   // stop when max |x_eq - x_obs| < tolerance_m
  int max_iterations = 30;
  // Supports that leave rigid motions free (a body lying on a frictionless
  // table may slide and turn on it) make the equilibrium unique only up to
  // them: with this on, each equilibrium is first moved by the rigid motion
  // that best fits it to the observation (Umeyama without scale), and the
  // residual and the update are taken from the aligned equilibrium. Off for
  // bodies held in place (a fixed spine).
  bool align_free_rigid_motion = false;
  EquilibriumOptions equilibrium;
};

struct RestShapeSummary {
  bool converged = false;
  int iterations = 0;                 // equilibria computed
  std::vector<double> residual_m;     // max |x_eq - x_obs| after each iteration
  double initial_sag_m = 0.0;         // max |x_eq(x_obs) - x_obs|: the sag if the observation were the rest
  double max_correction_m = 0.0;      // max |X - x_obs| of the result
  double equilibrium_time_s = 0.0;    // simulated settling time, summed
  int unsettled_iterations = 0;       // equilibria that reached max_time_s before settling
  std::string message;
  double final_residual_m() const { return residual_m.empty() ? 0.0 : residual_m.back(); }
};

// The rest shape of problem.observed_m (RestShape above). *rest_m: the last
// iterate (the best found if not converged). *equilibrium_m (optional): its
// loaded equilibrium. Throws std::invalid_argument on a size mismatch or a
// failed equilibrium (an unstable run), naming the iteration.
RestShapeSummary SolveRestShape(const RestShapeProblem& problem, const RestShapeOptions& options,
                                Matrix3X<double>* rest_m, Matrix3X<double>* equilibrium_m = nullptr);

// The loaded equilibrium of the model built at rest_m, started from start_m
// (m, per element; elements placed by a rigid body or a layer, and fixed
// ones, start where the model puts them).
Matrix3X<double> LoadedEquilibrium(const RestShapeProblem& problem, const Matrix3X<double>& rest_m,
                                   const Matrix3X<double>& start_m, const EquilibriumOptions& options,
                                   EquilibriumSummary* summary = nullptr);

}  // namespace respira::sim
