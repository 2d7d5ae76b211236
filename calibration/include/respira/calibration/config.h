#pragma once
// A calibration configuration (`respira-calibration`, version 1): which scene
// numbers a fit may change, against which measurements, and how to solve.
// The format, with a table of every key, is docs/CALIBRATION_FORMAT.md:
//
//   {"format": "respira-calibration", "version": 1,
//    "scene": "subject/scene.json",
//    "simulation": {"duration_s": 4.0, "time_step_s": 0.001},
//    "parameters": [{"name": "diaphragm_k",
//                    "pointers": ["/regions/name=diaphragm/contraction/k_N_per_m"],
//                    "start": 150, "lower": 50, "upper": 300}],
//    "data": [{"kind": "monitor", "file": "volume.csv", "columns": {"lungs.volume_m3": 1}, "sigma": 2e-5}],
//    "solver": {"derivatives": "exact", "max_iterations": 30, "loss": "none"},
//    "alignment": {"warm_up_cycles": 0, "time_offset_s": 0}}
//
// Parameters are named by RFC 6901 JSON pointers into the scene, extended by
// two array segments: `name=X` (the element whose "name" is X) and `*` (every
// index at which the rest of the pointer exists). Relative paths are relative
// to the configuration file. Units are SI; every key names its unit.
//
// Errors (bad JSON, unknown key, wrong type, bounds that exclude the start,
// non-positive sigma, unreadable data file) throw data_io::IoError naming the
// configuration (or data) file and the JSON pointer of the offending item.
#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "respira/data_io/markers.h"
#include "respira/registration/placement.h"

namespace respira::calibration {

// How a parameter acts on the numbers its pointers select.
enum class ParameterMode {
  kValue,   // every selected number is set to the parameter
  kFactor,  // every selected number is multiplied by the parameter
};
// The solver works on u, the parameter p = f(u):
enum class Transform {
  kLog,       // p = exp(u), for positive quantities (the default)
  kLogit,     // p = lower + (upper - lower) / (1 + exp(-u)), strictly inside the bounds
  kIdentity,  // p = u, bounded (timing parameters that may be 0)
};
enum class Derivatives {
  kExact,    // the simulation run on ceres::Jet (forward-mode, through every step)
  kCentral,  // central differences: 2 n double runs per Jacobian
  kForward,  // forward differences: n double runs per Jacobian
};
enum class Loss { kNone, kHuber, kCauchy };
enum class DataKind {
  kMonitor,  // a monitors.csv combination against a measured curve
  kLoop,     // a measured closed (x, y) curve against the simulated last cycle
  kMarkers,  // marker trajectories against the placement map's skin points
  kSurface,  // a measured surface against a simulated region at one time
};
// What a parameter sets: scene numbers (by pointer), or the offset between
// the data's clock and the simulation's (alignment.time_offset_s fitted).
enum class ParameterTarget { kScene, kTimeOffset };

const char* ParameterModeToString(ParameterMode m);
const char* TransformToString(Transform t);
const char* DerivativesToString(Derivatives d);
const char* LossToString(Loss l);
const char* DataKindToString(DataKind k);

struct ParameterSpec {
  std::string name;
  std::vector<std::string> pointers;  // extended JSON pointers into the scene
  std::string pointer_field;          // where this parameter is in the configuration, for messages
  ParameterMode mode = ParameterMode::kValue;
  double start = 0.0, lower = 0.0, upper = 0.0;  // in the unit of the pointed numbers (factor: 1)
  Transform transform = Transform::kLog;
  ParameterTarget target = ParameterTarget::kScene;  // kTimeOffset: no pointers, identity, in s
};

// A measured curve. `monitor`: y(t) = sum_k c_k column_k(t) against the
// measured values at the measured times (simulation interpolated linearly in
// time). `loop`: the measured closed curve (x, y) against the simulated
// closed curve over the last cycle (distance in sigma units). `markers`: each
// measured sample of a placed marker against its model point, per axis.
// `surface`: each measured point's signed distance to the simulated region.
struct DataItem {
  DataKind kind = DataKind::kMonitor;
  std::string name;   // "data[i]" unless given
  std::string file;   // resolved path
  std::string field;  // JSON pointer of the item in the configuration
  // monitor
  std::vector<std::pair<std::string, double>> columns;  // monitors.csv column -> coefficient
  double sigma = 0.0;                                   // in the unit of the columns
  // Per-row sigma ("sigma": "<file column>", e.g. published error bars), in
  // the unit of the columns; empty: `sigma` for every row.
  Eigen::VectorXd sigma_per_row;
  // Fit the curve's shape, not its level: the simulated curve is shifted by
  // the mean of measured - simulated (a free offset, profiled out). For
  // curves whose zero is arbitrary, as a spirometer's volume, or a lung
  // volume whose rest value a registered model knows only to within the tidal
  // volume.
  bool relative = false;
  Eigen::VectorXd time_s;                               // measured times (data clock)
  Eigen::VectorXd measured;                             // measured values of the combination, SI
  // loop
  std::string x_column, y_column;
  double sigma_x = 0.0, sigma_y = 0.0;
  Eigen::VectorXd x_measured, y_measured;
  // markers and surface
  double sigma_m = 0.0;  // per axis (markers) / per point (surface), m
  // markers: the trajectories (metres, scene frame; data clock) and the map
  // (tied to the model by Calibration, registration::ResolvePlacement)
  data_io::MarkerTrajectories markers;
  registration::PlacementMap placement;
  // surface: measured points (#P by 3, metres, scene frame), the region and
  // the data time they were taken at
  Eigen::MatrixX3d points_m;
  std::string region;
  double surface_time_s = 0.0;
};

struct SolverSettings {
  Derivatives derivatives = Derivatives::kExact;
  int max_iterations = 30;
  Loss loss = Loss::kNone;
  double loss_scale = 1.0;            // in sigma units
  double function_tolerance = 1e-10;  // Ceres' relative cost decrease
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-8;
  int bootstrap_resamples = 200;  // block bootstrap over breathing cycles
  unsigned bootstrap_seed = 1;
  int threads = 1;  // simulation threads (results do not depend on it)
};

struct Alignment {
  int warm_up_cycles = 0;      // cycles simulated before the data's time 0
  double time_offset_s = 0.0;  // simulation time = data time + warm-up + offset (fixed)
  // `"time_offset_s": {"start", "lower", "upper"}`: the offset is fitted, as
  // the last entry of CalibrationConfig::parameters (target kTimeOffset,
  // named "time_offset_s"); time_offset_s above is then 0.
  bool fit_time_offset = false;
};

struct CalibrationConfig {
  std::string source;        // the configuration file
  std::string scene_path;    // resolved
  double duration_s = 0.0;   // simulated duration including the warm-up, s
  double time_step_s = 0.0;  // requested; the fit may use a smaller one (calibration.h)
  std::vector<ParameterSpec> parameters;
  std::vector<DataItem> data;
  SolverSettings solver;
  Alignment alignment;
};

// Reads and checks a configuration file and the data files it names (the
// checks that need the scene are made by Calibration's constructor).
CalibrationConfig LoadCalibrationConfig(const std::string& path);
// The same from memory; relative paths against base_dir.
CalibrationConfig ParseCalibrationConfig(const std::string& json_text, const std::string& name,
                                         const std::string& base_dir);

}  // namespace respira::calibration
