#pragma once
// Calibration of scene parameters against measured curves with Ceres, with
// exact derivatives through the simulation (ceres::Jet) and an honest
// uncertainty.
//
//   calibration::CalibrationConfig config = calibration::LoadCalibrationConfig("fit.json");
//   calibration::Calibration fit(config);       // every check before any simulation
//   calibration::CalibrationSummary s = fit.Solve([](const auto& it) { ...progress... });
//   std::cout << s.FullReport();
//   fit.WriteFittedScene(s.Values(), "out/fitted_scene.json");
//
// What a fit may change. Each parameter's pointers select numbers of the
// scene JSON. The scene loader (data_io::ParseScene) is the one source of
// truth for what a number does: the constructor builds the model at three
// values of each parameter and finds which Model<T> fields move (element
// masses and damping, shape-memory, contraction, link and LAF stiffnesses,
// rigid masses and inertias, gravity). They must move affinely
// (field = a + b p, checked with the third build), each field by one
// parameter only, and nothing else may move (geometry, activation timing,
// rest lengths, loads, simulation settings): those are errors naming the
// parameter. A run then sets the fields on a copy of the model built once
// (no re-parse, no rebuild), in double or in ceres::Jet.
//
// One forward simulation per iterate serves every data item (a cache keyed
// on the parameter vector). Jacobians (derivatives "exact") come from runs on
// ceres::Jet<double, 4>, in chunks of 4 parameters. The time step is fixed for
// the whole fit: min(configured, 0.8 x the critical step at the stiffest
// corner of the bounds). An unstable iterate makes the cost function fail
// (Ceres then shortens its step).
//
// Where the step is not differentiable (contact active sets, the number of
// constraint sweeps, the guard), the Jet derivative is that of the branch
// taken by the value part: derivatives are exact almost everywhere and
// one-sided at a switch.
#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "respira/calibration/config.h"

namespace respira::calibration {

struct ParameterResult {
  std::string name;
  double start = 0.0, value = 0.0;
  double lower = 0.0, upper = 0.0;
  double standard_error = 0.0;            // NaN when not identifiable
  double ci95_lo = 0.0, ci95_hi = 0.0;    // NaN when not identifiable
  double bootstrap_standard_error = 0.0;  // NaN when the data hold fewer than 2 cycles
  bool identifiable = false;
  bool at_bound = false;
  std::string note;  // why not identifiable
};

struct DataItemResult {
  std::string name;
  DataKind kind = DataKind::kMonitor;
  std::string unit;  // of rms and rows (monitor, markers, surface: "m"); "sigma" for loops
  int residuals = 0;
  double cost_before = 0.0, cost_after = 0.0;  // 1/2 sum r^2, r in sigma units
  double rms = 0.0;                            // in `unit`
  double r_squared = 0.0;
  // monitor: [time_s, measured, simulated]; loop: [x_measured, y_measured,
  // x_simulated, y_simulated] (closest point on the simulated loop);
  // markers: [time_s, marker (index in the placement's matched markers),
  // measured x, y, z, simulated x, y, z]; surface: [x, y, z, signed distance]
  // (measured point and its distance to the simulated region, m).
  std::vector<std::vector<double>> rows;
  // loop only: areas (x unit * y unit) and tidal (y) ranges.
  double area_measured = 0.0, area_simulated = 0.0;
  double range_measured = 0.0, range_simulated = 0.0;
};

struct IterationReport {
  int iteration = 0;
  double cost = 0.0;
  double step_norm = 0.0;
  double trust_region_radius = 0.0;
  bool successful = false;
};

struct CalibrationSummary {
  std::string termination_type;  // Ceres': CONVERGENCE, NO_CONVERGENCE, FAILURE, USER_SUCCESS, USER_FAILURE; INTERRUPTED
  std::string message;
  bool converged = false;  // termination_type == CONVERGENCE (see IsSolutionUsable)
  int iterations = 0;
  int double_simulations = 0;
  int jet_simulations = 0;  // one per chunk of 4 parameters
  double double_simulation_wall_s = 0.0, jet_simulation_wall_s = 0.0;
  double wall_time_s = 0.0;
  double time_step_s = 0.0;  // the fixed step of the fit
  double configured_time_step_s = 0.0;
  double critical_time_step_s = 0.0;  // at the stiffest corner of the bounds
  Derivatives derivatives = Derivatives::kExact;
  bool interrupted = false;  // stop_requested ended the solve: nothing below is an estimate
  double initial_cost = 0.0, final_cost = 0.0;
  double reduced_chi_square = 0.0;  // 2 cost / (residuals - parameters)
  int residuals = 0;
  bool covariance_ok = false;   // false: rank-deficient (see each parameter's note)
  int bootstrap_resamples = 0;  // 0: not done (fewer than 2 cycles in every item)
  int bootstrap_blocks = 0;
  std::vector<ParameterResult> parameters;
  Eigen::MatrixXd correlation;  // NaN rows/columns for unidentifiable parameters
  std::vector<DataItemResult> data;

  std::vector<double> Values() const;
  // A converged fit whose every parameter is identifiable.
  bool IsSolutionUsable() const;
  std::string BriefReport() const;
  std::string FullReport() const;  // the one-screen summary
};

class Calibration {
 public:
  // Loads the scene, resolves the pointers, checks the data against the
  // simulation's monitors and the duration. Throws data_io::IoError.
  explicit Calibration(const CalibrationConfig& config);
  ~Calibration();
  Calibration(const Calibration&) = delete;
  Calibration& operator=(const Calibration&) = delete;

  // stop_requested is polled between solver iterations and every 64 steps of
  // every simulation; when it turns true, Solve returns at once with
  // interrupted = true (termination_type "INTERRUPTED") and no estimates.
  CalibrationSummary Solve(const std::function<void(const IterationReport&)>& progress = {},
                           const std::function<bool()>& stop_requested = {});

  // ---- for tests and the command line
  int num_parameters() const;
  int num_residuals() const;
  double time_step_s() const;
  double critical_time_step_s() const;
  // The whitened residual vector (all data items) at parameter values p and,
  // if jacobian != nullptr, its derivative d r / d p (rows = residuals) by
  // `derivatives`. Returns false if the simulation is unstable.
  bool Residuals(const std::vector<double>& p, Derivatives derivatives, Eigen::VectorXd* residuals,
                 Eigen::MatrixXd* jacobian);
  // The scene JSON with the parameters set to p ("output" dropped), ready for
  // `respira simulate`. Mesh paths are made relative to `scene_dir`, the
  // directory the JSON will be written to (so a run directory moved as a whole
  // keeps working), or absolute when scene_dir is empty.
  std::string FittedSceneJson(const std::vector<double>& p, const std::string& scene_dir = "") const;
  // Simulates the scene at p for the configured duration with the fit's
  // time step and writes monitors.csv, frames and summary.json to dir.
  // Returns whether the run completed.
  bool WriteRun(const std::vector<double>& p, const std::string& dir) const;

  const CalibrationConfig& config() const;

  struct Impl;  // opaque (calibration.cpp)

 private:
  std::unique_ptr<Impl> impl_;
};

// calibration.json for a solved fit (see docs/CALIBRATION_FORMAT.md).
std::string CalibrationJson(const CalibrationConfig& config, const CalibrationSummary& summary);

}  // namespace respira::calibration
