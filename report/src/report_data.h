#pragma once
// Everything the report shows, as a value type (ReportData); the function that
// fills it from a run directory (CollectReportData); the one that writes it
// (WriteReport); and the pure metric functions they use (errors, point to
// surface distances, the volume/pressure loop). Private to the report module;
// the tests include it directly.
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "respira/data_io/mesh.h"
#include "respira/report/report.h"

namespace respira::report {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- metrics (pure functions) ----------------------------------------------

// Statistics of non-negative distances (m). count == 0: not available (every
// number NaN). p95 by nearest rank, as registration::ComputeResidualStats.
struct ErrorStats {
  double mean_m = kNaN, rms_m = kNaN, max_m = kNaN, p95_m = kNaN;
  int count = 0;
  bool available() const { return count > 0; }
};
ErrorStats ComputeErrorStats(const std::vector<double>& distances_m);

// Unsigned distance (m) of each row of `points` (#P by 3) to the triangle
// surface `surface` (sim::SurfaceSearch: exact closest point).
std::vector<double> PointToSurfaceDistances(const Eigen::MatrixX3d& points, const data_io::Mesh& surface);

// Distances of `measured`'s vertices to `model`'s surface, their statistics,
// and the symmetric Hausdorff distance (max of both directions, the model side
// by its vertices), all in metres; meshes in metres.
struct SurfaceComparison {
  std::vector<double> measured_to_model_m;  // per vertex of `measured`
  std::vector<double> model_to_measured_m;  // per vertex of `model`
  ErrorStats stats;                         // of measured_to_model_m
  double hausdorff_m = kNaN;
};
SurfaceComparison CompareSurfaces(const data_io::Mesh& measured, const data_io::Mesh& model);

// Area enclosed by the closed polygon (x_i, y_i) (shoelace formula, absolute
// value), in units of x times y: for pressure (Pa) and volume (m3), joules.
// The samples of one breath, in time order; the last joins the first.
double LoopArea(const std::vector<double>& x, const std::vector<double>& y);

// dV/dP at mid-volume: the least-squares slope of V on P over the samples
// whose volume lies within a quarter of the tidal volume of mid-volume
// (Vmin + Vmax) / 2; NaN when fewer than two such samples or no spread in P.
double ComplianceAtMidVolume(const std::vector<double>& pressure_Pa, const std::vector<double>& volume_m3);

// Coefficient of determination of `model` against `measured` (same length):
// 1 - sum (m - s)^2 / sum (m - mean m)^2 over the finite pairs; NaN if < 2.
double RSquared(const std::vector<double>& measured, const std::vector<double>& model);

// Linear interpolation of (t, y) (t ascending) at `at`; NaN outside [t0, tN].
double Interpolate(const std::vector<double>& t, const std::vector<double>& y, double at);

// ---- the report's contents ---------------------------------------------------

struct StageRecord {
  std::string name;
  std::string status;  // completed | failed | skipped | incomplete | missing
  double wall_time_s = kNaN;
  std::string message;
};

// One error for the three model states, side by side.
struct StateErrors {
  ErrorStats generic;     // the generic model under the registration's similarity
  ErrorStats registered;  // after the registration (its final stage), at the reference frame
  ErrorStats calibrated;  // the fitted scene simulated over the cycle, every marker frame pooled
};

struct MarkerRow {
  std::string label, region;
  StateErrors errors;
};

struct RegionRow {
  std::string region;
  StateErrors errors;
};

struct SurfaceRow {
  int phase = 0;
  double time_s = kNaN;  // simulation clock
  std::string state;     // generic | registered | calibrated
  ErrorStats stats;      // measured surface vertices -> model surface
  double hausdorff_m = kNaN;
};

// The colour-mapped dome of one phase: the measured surface (subject frame, m)
// with each vertex's distance to the simulated surface.
struct PhaseSurface {
  int phase = 0;
  double time_s = kNaN;
  data_io::Mesh measured;
  data_io::Mesh simulated;
  std::vector<double> distance_m;           // per measured vertex
  std::vector<double> simulated_distance_m; // per simulated vertex, to the measured surface
};

// Marker error over time (calibrated model against the marker file).
struct MarkerSeries {
  std::vector<double> time_s;    // marker file clock
  std::vector<std::string> labels;
  Eigen::MatrixXd error_m;       // #times by #labels, NaN where not measured or not simulated
  std::vector<double> registered_rms_time_s, registered_rms_m;  // tracking.csv, when tracked
};

struct LoopData {
  std::string volume_column, pressure_column;  // measured file's columns
  std::string simulated_volume_column, simulated_pressure_column;
  std::vector<double> measured_time_s, measured_pressure_Pa, measured_volume_m3;
  std::vector<double> simulated_time_s, simulated_pressure_Pa, simulated_volume_m3;
  double hysteresis_area_measured_J = kNaN, hysteresis_area_simulated_J = kNaN;
  double compliance_m3_per_Pa = kNaN, compliance_measured_m3_per_Pa = kNaN;
  double tidal_volume_m3 = kNaN, tidal_volume_measured_m3 = kNaN;
  double r_squared = kNaN;  // simulated volume against measured, at the measured times
  bool available() const { return !measured_volume_m3.empty() || !simulated_volume_m3.empty(); }
};

struct ParameterRow {
  std::string name;
  double value = kNaN, standard_error = kNaN, ci95_lo = kNaN, ci95_hi = kNaN;
  double lower = kNaN, upper = kNaN, truth = kNaN;
  bool identifiable = false, at_bound = false;
  std::string note;
};

struct ReportData {
  std::string run_dir;
  std::string title;
  std::string subject_id;
  std::string status;  // fit.json's status, "unknown" without fit.json
  std::string clock_method;
  std::vector<double> phase_times_s;  // simulation clock
  double marker_time_offset_s = 0.0;
  std::vector<StageRecord> stages;
  std::vector<std::string> warnings;

  StateErrors markers;  // all markers pooled
  std::vector<MarkerRow> per_marker;
  std::vector<RegionRow> per_region;
  std::vector<SurfaceRow> surfaces;
  std::vector<PhaseSurface> phase_surfaces;
  MarkerSeries series;
  LoopData loop;
  std::vector<ParameterRow> parameters;

  // provenance.json, flattened for display: (key, value) pairs, and its inputs.
  std::vector<std::pair<std::string, std::string>> provenance;
  struct Input {
    std::string path, sha256;
    double size_bytes = kNaN;
  };
  std::vector<Input> inputs;
};

// Reads the run directory's files (see report.h) and computes the errors.
// A missing file is a warning (its part is left out); a malformed one throws
// data_io::IoError naming the file and field.
ReportData CollectReportData(const std::string& run_dir, const ReportOptions& options);

// Writes report.html, report.json, the CSV tables and VTK files into
// `report_dir` (created); returns the path of report.html.
std::string WriteReport(const std::string& report_dir, const ReportData& data);

// The page itself (one self-contained HTML file, inline SVG figures).
std::string ReportHtml(const ReportData& data);

}  // namespace respira::report
