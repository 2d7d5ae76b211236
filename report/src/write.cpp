// WriteReport: ReportData -> report.html, report.json, CSV tables, VTK files.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "report_data.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/vtk_output.h"
#include "table_text.h"

namespace respira::report {

namespace {

using internal::CsvNumber;
using internal::CsvText;
using internal::JsonNumber;

using Json = nlohmann::json;


Json StatsJson(const ErrorStats& s) {
  return {{"count", s.count},
          {"mean_m", JsonNumber(s.mean_m)},
          {"rms_m", JsonNumber(s.rms_m)},
          {"max_m", JsonNumber(s.max_m)},
          {"p95_m", JsonNumber(s.p95_m)}};
}

Json StatesJson(const StateErrors& e) {
  return {{"generic", StatsJson(e.generic)},
          {"registered", StatsJson(e.registered)},
          {"calibrated", StatsJson(e.calibrated)}};
}

Json ReportJson(const ReportData& d) {
  Json j;
  j["format"] = "respira-report";
  j["version"] = 1;
  j["subject_id"] = d.subject_id;
  j["status"] = d.status;
  j["title"] = d.title;
  j["clock"] = {{"method", d.clock_method}, {"marker_time_offset_s", d.marker_time_offset_s}};
  Json params = Json::array();
  for (const auto& p : d.parameters) {
    Json q{{"name", p.name},
           {"value", JsonNumber(p.value)},
           {"standard_error", JsonNumber(p.standard_error)},
           {"ci95", std::isfinite(p.ci95_lo) ? Json::array({p.ci95_lo, p.ci95_hi}) : Json(nullptr)},
           {"identifiable", p.identifiable},
           {"at_bound", p.at_bound},
           {"lower", JsonNumber(p.lower)},
           {"upper", JsonNumber(p.upper)}};
    if (std::isfinite(p.truth)) {
      q["truth"] = p.truth;
      q["relative_error"] = JsonNumber(p.truth != 0 ? (p.value - p.truth) / p.truth : NAN);
    }
    params.push_back(q);
  }
  j["parameters"] = params;
  Json markers = StatesJson(d.markers);
  markers["note"] =
      "generic, registered: the registration's reference frame; calibrated: every marker frame of the cycle "
      "pooled";
  Json each = Json::array();
  for (const auto& m : d.per_marker) {
    Json e = StatesJson(m.errors);
    e["label"] = m.label;
    e["region"] = m.region;
    each.push_back(e);
  }
  Json regions = Json::array();
  for (const auto& r : d.per_region) {
    Json e = StatesJson(r.errors);
    e["region"] = r.region;
    regions.push_back(e);
  }
  Json surfaces = Json::array();
  for (const auto& s : d.surfaces)
    surfaces.push_back({{"phase", s.phase},
                        {"time_s", JsonNumber(s.time_s)},
                        {"state", s.state},
                        {"count", s.stats.count},
                        {"mean_m", JsonNumber(s.stats.mean_m)},
                        {"rms_m", JsonNumber(s.stats.rms_m)},
                        {"max_m", JsonNumber(s.stats.max_m)},
                        {"p95_m", JsonNumber(s.stats.p95_m)},
                        {"hausdorff_m", JsonNumber(s.hausdorff_m)}});
  j["errors"] = {{"markers", markers}, {"per_marker", each}, {"regions", regions}, {"surfaces", surfaces}};
  const LoopData& L = d.loop;
  j["loop"] = {{"hysteresis_area_measured", JsonNumber(L.hysteresis_area_measured_J)},
               {"hysteresis_area_simulated", JsonNumber(L.hysteresis_area_simulated_J)},
               {"hysteresis_area_unit", "J (Pa m3)"},
               {"compliance_m3_per_Pa", JsonNumber(L.compliance_m3_per_Pa)},
               {"compliance_measured_m3_per_Pa", JsonNumber(L.compliance_measured_m3_per_Pa)},
               {"tidal_volume_m3", JsonNumber(L.tidal_volume_m3)},
               {"tidal_volume_measured_m3", JsonNumber(L.tidal_volume_measured_m3)},
               {"r_squared", JsonNumber(L.r_squared)},
               {"columns",
                {{"measured_volume", L.volume_column},
                 {"measured_pressure", L.pressure_column},
                 {"simulated_volume", L.simulated_volume_column},
                 {"simulated_pressure", L.simulated_pressure_column}}}};
  j["warnings"] = d.warnings;
  j["stages"] = Json::array();
  for (const auto& s : d.stages)
    j["stages"].push_back({{"name", s.name}, {"status", s.status}, {"wall_time_s", JsonNumber(s.wall_time_s)}});
  return j;
}

void StatsCells(std::ostringstream& o, const ErrorStats& s) {
  o << "," << s.count << "," << CsvNumber(s.mean_m) << "," << CsvNumber(s.rms_m) << "," << CsvNumber(s.max_m) << ","
    << CsvNumber(s.p95_m);
}

void WriteCsvTables(const std::string& dir, const ReportData& d) {
  const char* stats_header = "count,mean_m,rms_m,max_m,p95_m";
  {
    std::ostringstream o;
    o << "label,region,state," << stats_header << "\n";
    auto rows = [&](const std::string& label, const std::string& region, const StateErrors& e) {
      for (const auto& [state, s] : {std::pair<const char*, const ErrorStats*>{"generic", &e.generic},
                                     {"registered", &e.registered},
                                     {"calibrated", &e.calibrated}}) {
        o << CsvText(label) << "," << CsvText(region) << "," << state;
        StatsCells(o, *s);
        o << "\n";
      }
    };
    rows("(all)", "", d.markers);
    for (const auto& m : d.per_marker) rows(m.label, m.region, m.errors);
    data_io::WriteFileAtomically(dir + "/marker_errors.csv", o.str());
  }
  {
    std::ostringstream o;
    o << "region,state," << stats_header << "\n";
    for (const auto& r : d.per_region)
      for (const auto& [state, s] : {std::pair<const char*, const ErrorStats*>{"generic", &r.errors.generic},
                                     {"registered", &r.errors.registered},
                                     {"calibrated", &r.errors.calibrated}}) {
        o << CsvText(r.region) << "," << state;
        StatsCells(o, *s);
        o << "\n";
      }
    data_io::WriteFileAtomically(dir + "/region_errors.csv", o.str());
  }
  {
    std::ostringstream o;
    o << "phase,time_s,state," << stats_header << ",hausdorff_m\n";
    for (const auto& s : d.surfaces) {
      o << s.phase << "," << CsvNumber(s.time_s) << "," << s.state;
      StatsCells(o, s.stats);
      o << "," << CsvNumber(s.hausdorff_m) << "\n";
    }
    data_io::WriteFileAtomically(dir + "/surface_distances.csv", o.str());
  }
  {
    std::ostringstream o;
    o << "time_s";
    for (const auto& l : d.series.labels) o << "," << CsvText(l + ".error_m");
    o << "\n";
    for (Eigen::Index r = 0; r < d.series.error_m.rows(); ++r) {
      o << CsvNumber(d.series.time_s[static_cast<size_t>(r)]);
      for (Eigen::Index c = 0; c < d.series.error_m.cols(); ++c) o << "," << CsvNumber(d.series.error_m(r, c));
      o << "\n";
    }
    data_io::WriteFileAtomically(dir + "/marker_error_over_time.csv", o.str());
  }
  {
    std::ostringstream o;
    o << "name,value,standard_error,ci95_lo,ci95_hi,lower,upper,identifiable,at_bound,truth\n";
    for (const auto& p : d.parameters)
      o << CsvText(p.name) << "," << CsvNumber(p.value) << "," << CsvNumber(p.standard_error) << "," << CsvNumber(p.ci95_lo)
        << "," << CsvNumber(p.ci95_hi) << "," << CsvNumber(p.lower) << "," << CsvNumber(p.upper) << ","
        << (p.identifiable ? 1 : 0) << "," << (p.at_bound ? 1 : 0) << "," << CsvNumber(p.truth) << "\n";
    data_io::WriteFileAtomically(dir + "/parameters.csv", o.str());
  }
  {
    const LoopData& L = d.loop;
    std::ostringstream o;
    o << "quantity,measured,simulated,unit\n"
      << "hysteresis_area," << CsvNumber(L.hysteresis_area_measured_J) << ","
      << CsvNumber(L.hysteresis_area_simulated_J) << ",J\n"
      << "compliance_at_mid_volume," << CsvNumber(L.compliance_measured_m3_per_Pa) << ","
      << CsvNumber(L.compliance_m3_per_Pa) << ",m3_per_Pa\n"
      << "tidal_volume," << CsvNumber(L.tidal_volume_measured_m3) << "," << CsvNumber(L.tidal_volume_m3) << ",m3\n"
      << "r_squared_volume,," << CsvNumber(L.r_squared) << ",1\n";
    data_io::WriteFileAtomically(dir + "/loop.csv", o.str());
  }
}

// The diaphragm per phase with its point-to-surface distance: the measured
// dome (subject frame) with distance_m to the simulated surface, and the
// simulated dome with distance_m to the measured one.
// The registered subject: its diaphragm with distance_m to the measured
// reference dome, and the measured markers with residual_m (measured - model)
// and distance_m.
void WriteVtk(const std::string& dir, const ReportData& d) {
  auto column = [](const std::vector<double>& v) {
    Eigen::MatrixXd m(static_cast<Eigen::Index>(v.size()), 1);
    for (size_t i = 0; i < v.size(); ++i) m(static_cast<Eigen::Index>(i), 0) = v[i];
    return m;
  };
  if (d.registered_diaphragm.V.rows() > 0)
    data_io::WritePolyDataFrame(dir + "/registered_diaphragm_error.vtp", d.registered_diaphragm.V,
                                d.registered_diaphragm.F,
                                {{"distance_m", column(d.registered_diaphragm_distance_m)}});
  std::vector<const MarkerRow*> placed;
  for (const auto& m : d.per_marker)
    if (m.measured_m.allFinite() && m.model_m.allFinite()) placed.push_back(&m);
  if (!placed.empty()) {
    Eigen::MatrixX3d P(static_cast<Eigen::Index>(placed.size()), 3);
    Eigen::MatrixXd residual(P.rows(), 3), distance(P.rows(), 1);
    for (size_t i = 0; i < placed.size(); ++i) {
      const auto r = static_cast<Eigen::Index>(i);
      P.row(r) = placed[i]->measured_m.transpose();
      residual.row(r) = (placed[i]->measured_m - placed[i]->model_m).transpose();
      distance(r, 0) = residual.row(r).norm();
    }
    data_io::WritePolyDataFrame(dir + "/registered_markers.vtp", P,
                                Eigen::Matrix<int, Eigen::Dynamic, 3>(0, 3),
                                {{"residual_m", residual}, {"distance_m", distance}});
  }
  for (const auto& ps : d.phase_surfaces) {
    char name[64];
    std::snprintf(name, sizeof name, "/diaphragm_measured_phase%02d.vtp", ps.phase);
    data_io::WritePolyDataFrame(dir + name, ps.measured.V, ps.measured.F,
                                {{"distance_m", column(ps.distance_m)}});
    std::snprintf(name, sizeof name, "/diaphragm_simulated_phase%02d.vtp", ps.phase);
    data_io::WritePolyDataFrame(dir + name, ps.simulated.V, ps.simulated.F,
                                {{"distance_m", column(ps.simulated_distance_m)}});
  }
}

// Removes the per-phase and registered-subject VTK files of an earlier
// report, so a rebuild with fewer phases leaves none of the old ones behind
// (only file names this writer makes; nothing else in the folder is touched).
void RemoveEarlierVtk(const std::string& dir) {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    const bool ours =
        e.path().extension() == ".vtp" &&
        (name.rfind("diaphragm_measured_phase", 0) == 0 || name.rfind("diaphragm_simulated_phase", 0) == 0 ||
         name == "registered_diaphragm_error.vtp" || name == "registered_markers.vtp");
    if (ours) std::filesystem::remove(e.path(), ec);
  }
}

}  // namespace

std::string WriteReport(const std::string& report_dir, const ReportData& data) {
  data_io::MakeDirectories(report_dir);
  RemoveEarlierVtk(report_dir);
  WriteCsvTables(report_dir, data);
  WriteVtk(report_dir, data);
  data_io::WriteFileAtomically(report_dir + "/report.json", ReportJson(data).dump(2) + "\n");
  // The page last: its presence means the report is complete.
  const std::string html_path = report_dir + "/report.html";
  data_io::WriteFileAtomically(html_path, ReportHtml(data));
  return html_path;
}

}  // namespace respira::report
