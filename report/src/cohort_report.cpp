// BuildCohortReport: the cohort table (issue 11, section 4). It reads, for
// every subject of a cohort directory (DIR/cohort.json, written by `respira
// fit --cohort`; or, without it, every DIR/<id>/fit.json), the subject's
// DIR/<id>/fit.json and DIR/<id>/report/report.json, and writes DIR/report/:
//   report.html      the tables (self-contained: inline CSS, no script, no fetch); ids:
//                    table-cohort-subjects, table-cohort-parameters, table-cohort-parameter-summary,
//                    table-cohort-regions, table-cohort-failures
//   report.json      "format": "respira-cohort-report", the same numbers (SI)
//   subjects.csv, parameters.csv, regions.csv   long tables, one row per subject (and parameter / region)
// A subject without a report, or whose fit failed, is a row of the failures
// table with its reason (fit.json's failed stage, else cohort.json's reason
// from its log), never an exception: one bad subject does not hide the others.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/report/report.h"
#include "svg_plot.h"
#include "table_text.h"

namespace respira::report {

namespace {

using internal::CsvNumber;
using internal::CsvText;
using internal::JsonNumber;

namespace fs = std::filesystem;
using Json = nlohmann::json;

constexpr size_t kMaxJsonBytes = size_t(64) << 20;

struct Subject {
  std::string id;
  std::string fit_status = "missing";  // fit.json's status
  std::string outcome;                 // cohort.json's outcome of the last cohort run ("" without it)
  std::string reason;                  // why it has no (complete) result; "" if it has one
  Json report;                         // report.json (null if absent or unreadable)
  double wall_time_s = NAN;            // sum of the stages' wall times
};

// The JSON object in `path`; null when absent; an unreadable or malformed file
// gives null and *problem.
Json ReadJson(const std::string& path, std::string* problem) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return nullptr;
  try {
    Json j = Json::parse(data_io::ReadFileToString(path, kMaxJsonBytes));
    if (!j.is_object()) {
      *problem = path + ": not a JSON object";
      return nullptr;
    }
    return j;
  } catch (const std::exception& e) {
    *problem = std::string(e.what()).find(path) == std::string::npos ? path + ": " + e.what() : e.what();
    return nullptr;
  }
}

double Number(const Json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return NAN;
  return j[key].get<double>();
}

std::string Text(const Json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_string()) return "";
  return j[key].get<std::string>();
}


std::string Td(const std::string& s, const char* cls = nullptr) {
  return std::string("<td") + (cls ? std::string(" class=\"") + cls + "\"" : "") + ">" + s + "</td>";
}
std::string Mm(double m) { return std::isfinite(m) ? FormatNumber(m * 1e3, 3) : "&ndash;"; }
std::string Val(double v) { return std::isfinite(v) ? FormatNumber(v, 4) : "&ndash;"; }

// The subjects' ids: cohort.json's list (with each outcome and reason), else
// every sub-directory holding a fit.json, in name order.
std::vector<Subject> ListSubjects(const std::string& dir) {
  std::vector<Subject> subjects;
  const std::string cohort_path = (fs::path(dir) / "cohort.json").string();
  std::string problem;
  const Json cohort = ReadJson(cohort_path, &problem);
  if (!problem.empty()) throw data_io::IoError(cohort_path, "", problem);
  if (!cohort.is_null()) {
    if (!cohort.contains("subjects") || !cohort["subjects"].is_array())
      throw data_io::IoError(cohort_path, "/subjects", "expected an array of subjects");
    for (size_t i = 0; i < cohort["subjects"].size(); ++i) {
      const Json& s = cohort["subjects"][i];
      Subject subject;
      subject.id = Text(s, "id");
      if (subject.id.empty() || subject.id.find('/') != std::string::npos || subject.id[0] == '.')
        throw data_io::IoError(cohort_path, "/subjects/" + std::to_string(i) + "/id",
                               "expected a subject id");
      subject.outcome = Text(s, "outcome");
      subject.reason = Text(s, "reason");
      subjects.push_back(std::move(subject));
    }
    return subjects;
  }
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec))
    if (entry.is_directory() && fs::exists(entry.path() / "fit.json")) {
      Subject subject;
      subject.id = entry.path().filename().string();
      subjects.push_back(std::move(subject));
    }
  if (ec) throw data_io::IoError(dir, "", "cannot list the cohort directory: " + ec.message());
  std::sort(subjects.begin(), subjects.end(), [](const Subject& a, const Subject& b) { return a.id < b.id; });
  if (subjects.empty())
    throw data_io::IoError(dir, "", "not a cohort directory: no cohort.json and no <id>/fit.json in it");
  return subjects;
}

void Collect(const std::string& dir, Subject* s, std::vector<std::string>* warnings) {
  const fs::path sub = fs::path(dir) / s->id;
  std::string problem;
  const Json fit = ReadJson((sub / "fit.json").string(), &problem);
  if (!problem.empty()) warnings->push_back(problem);
  if (fit.is_object()) {
    const std::string status = Text(fit, "status");
    s->fit_status = status.empty() ? "unknown" : status;
    if (fit.contains("stages") && fit["stages"].is_array()) {
      double total = 0;
      std::string failed;
      for (const Json& stage : fit["stages"]) {
        const double t = Number(stage, "wall_time_s");
        if (std::isfinite(t)) total += t;
        if (Text(stage, "status") == "failed" && failed.empty()) {
          failed = "stage " + Text(stage, "name") + " failed";
          const std::string message = Text(stage, "message");
          if (!message.empty()) failed += ": " + message;
        }
      }
      s->wall_time_s = total;
      if (!failed.empty()) s->reason = failed;  // the fit's own account wins over its log's last line
    }
  }
  problem.clear();
  s->report = ReadJson((sub / "report" / "report.json").string(), &problem);
  if (!problem.empty()) {
    warnings->push_back(problem);
    if (s->reason.empty()) s->reason = "unreadable report: " + problem;
  }
  if (s->reason.empty()) {
    if (fit.is_null())
      s->reason = "not run (no " + (sub / "fit.json").string() + ")";
    else if (s->fit_status != "completed")
      s->reason = "fit " + s->fit_status;
    else if (s->report.is_null())
      s->reason = "no report (run: respira report " + sub.string() + ")";
  }
}

bool HasResult(const Subject& s) { return s.fit_status == "completed" && s.report.is_object(); }

// A report.json's error statistics {mean_m, rms_m, max_m, p95_m} of one state.
Json States(const Json& e) {
  Json out = Json::object();
  for (const char* state : {"generic", "registered", "calibrated"}) {
    const Json st = e.is_object() && e.contains(state) ? e[state] : Json();
    out[state] = {{"mean_m", JsonNumber(Number(st, "mean_m"))},
                  {"rms_m", JsonNumber(Number(st, "rms_m"))},
                  {"max_m", JsonNumber(Number(st, "max_m"))},
                  {"p95_m", JsonNumber(Number(st, "p95_m"))}};
  }
  return out;
}

double Rms(const Json& states, const char* state) { return Number(states[state], "rms_m"); }

}  // namespace

ReportSummary BuildCohortReport(const std::string& cohort_dir, const ReportOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw data_io::IoError("report options", "", error);
  std::error_code ec;
  if (!fs::is_directory(cohort_dir, ec))
    throw data_io::IoError(cohort_dir, "", "no such directory (expected the --out of respira fit --cohort)");
  ReportSummary summary;
  std::vector<Subject> subjects = ListSubjects(cohort_dir);
  for (Subject& s : subjects) Collect(cohort_dir, &s, &summary.warnings);

  // ---- the long tables, as JSON rows
  Json subject_rows = Json::array(), parameter_rows = Json::array(), region_rows = Json::array(),
       failures = Json::array();
  std::vector<std::string> parameter_names;  // in first-seen order
  std::map<std::string, std::vector<double>> values_by_parameter;
  for (const Subject& s : subjects) {
    const bool ok = HasResult(s);
    const Json& r = s.report;
    const Json errors = r.is_object() && r.contains("errors") ? r["errors"] : Json();
    const Json markers =
        States(errors.is_object() && errors.contains("markers") ? errors["markers"] : Json());
    subject_rows.push_back(
        {{"id", s.id},
         {"fit_status", s.fit_status},
         {"cohort_outcome", s.outcome},
         {"has_report", r.is_object()},
         {"wall_time_s", JsonNumber(s.wall_time_s)},
         {"markers", markers},
         {"warnings",
          r.is_object() && r.contains("warnings") && r["warnings"].is_array() ? r["warnings"].size() : 0},
         {"reason", s.reason}});
    if (!ok) {
      failures.push_back({{"id", s.id}, {"fit_status", s.fit_status}, {"reason", s.reason}});
      continue;
    }
    if (r.contains("parameters") && r["parameters"].is_array())
      for (const Json& p : r["parameters"]) {
        const std::string name = Text(p, "name");
        if (name.empty()) continue;
        if (!values_by_parameter.count(name)) parameter_names.push_back(name);
        const double value = Number(p, "value");
        if (std::isfinite(value)) values_by_parameter[name].push_back(value);
        const bool has_ci = p.contains("ci95") && p["ci95"].is_array() && p["ci95"].size() == 2 &&
                            p["ci95"][0].is_number() && p["ci95"][1].is_number();
        Json row = {{"id", s.id},
                    {"name", name},
                    {"value", JsonNumber(value)},
                    {"standard_error", JsonNumber(Number(p, "standard_error"))},
                    {"ci95", has_ci ? p["ci95"] : Json(nullptr)},
                    {"identifiable", p.value("identifiable", false)},
                    {"at_bound", p.value("at_bound", false)}};
        if (p.contains("truth") && p["truth"].is_number()) row["truth"] = p["truth"];
        parameter_rows.push_back(std::move(row));
      }
    region_rows.push_back({{"id", s.id}, {"region", "all markers"}, {"errors", markers}});
    if (errors.is_object() && errors.contains("regions") && errors["regions"].is_array())
      for (const Json& reg : errors["regions"])
        region_rows.push_back({{"id", s.id}, {"region", Text(reg, "region")}, {"errors", States(reg)}});
  }
  // Across the subjects with a result: mean and sample standard deviation.
  Json parameter_summary = Json::array();
  for (const std::string& name : parameter_names) {
    const std::vector<double>& v = values_by_parameter[name];
    double mean = NAN, sd = NAN;
    if (!v.empty()) {
      // Shifted by the first value: identical values (the same fit on the
      // same files) give exactly that value and SD 0, which a plain mean
      // (x/3 + x/3 + x/3 != x in floating point) would not.
      const double shift = v[0];
      double d_mean = 0;
      for (double x : v) d_mean += (x - shift) / static_cast<double>(v.size());
      mean = shift + d_mean;
      if (v.size() > 1) {
        double ss = 0;
        for (double x : v) ss += (x - shift - d_mean) * (x - shift - d_mean);
        sd = std::sqrt(ss / static_cast<double>(v.size() - 1));
      }
    }
    parameter_summary.push_back(
        {{"name", name}, {"subjects", v.size()}, {"mean", JsonNumber(mean)}, {"sd", JsonNumber(sd)}});
  }
  const int with_result = static_cast<int>(subjects.size() - failures.size());

  const std::string out = (fs::path(cohort_dir) / "report").string();
  data_io::MakeDirectories(out);
  const Json j = {{"format", "respira-cohort-report"},
                  {"version", 1},
                  {"cohort_dir", cohort_dir},
                  {"subjects", subject_rows},
                  {"parameters", parameter_rows},
                  {"parameter_summary", parameter_summary},
                  {"regions", region_rows},
                  {"failures", failures},
                  {"warnings", summary.warnings}};
  data_io::WriteFileAtomically(out + "/report.json", j.dump(2) + "\n");

  // ---- CSV
  {
    std::ostringstream c;
    c << "id,fit_status,cohort_outcome,wall_time_s,markers_calibrated_rms_m,reason\n";
    for (const Json& s : subject_rows)
      c << CsvText(s["id"]) << "," << CsvText(s["fit_status"]) << "," << CsvText(s["cohort_outcome"]) << ","
        << CsvNumber(Number(s, "wall_time_s")) << "," << CsvNumber(Rms(s["markers"], "calibrated")) << ","
        << CsvText(s["reason"]) << "\n";
    data_io::WriteFileAtomically(out + "/subjects.csv", c.str());
  }
  {
    std::ostringstream c;
    c << "id,parameter,value,standard_error,ci95_lo,ci95_hi,identifiable,at_bound,truth\n";
    for (const Json& p : parameter_rows) {
      const bool ci = p["ci95"].is_array();
      c << CsvText(p["id"]) << "," << CsvText(p["name"]) << "," << CsvNumber(Number(p, "value")) << ","
        << CsvNumber(Number(p, "standard_error")) << "," << (ci ? CsvNumber(p["ci95"][0].get<double>()) : "") << ","
        << (ci ? CsvNumber(p["ci95"][1].get<double>()) : "") << "," << (p["identifiable"].get<bool>() ? 1 : 0)
        << "," << (p["at_bound"].get<bool>() ? 1 : 0) << "," << CsvNumber(Number(p, "truth")) << "\n";
    }
    data_io::WriteFileAtomically(out + "/parameters.csv", c.str());
  }
  {
    std::ostringstream c;
    c << "id,region,state,mean_m,rms_m,max_m,p95_m\n";
    for (const Json& r : region_rows)
      for (const char* state : {"generic", "registered", "calibrated"}) {
        const Json& e = r["errors"][state];
        c << CsvText(r["id"]) << "," << CsvText(r["region"]) << "," << state << ","
          << CsvNumber(Number(e, "mean_m")) << "," << CsvNumber(Number(e, "rms_m")) << "," << CsvNumber(Number(e, "max_m"))
          << "," << CsvNumber(Number(e, "p95_m")) << "\n";
      }
    data_io::WriteFileAtomically(out + "/regions.csv", c.str());
  }

  // ---- HTML
  const std::string title = options.title.empty() ? "Cohort report: " + cohort_dir : options.title;
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><link rel=\"icon\" href=\"data:,\">"
    << "<title>" << EscapeXml(title) << "</title><style>"
    << "body{font-family:sans-serif;margin:24px auto;max-width:1180px;color:#111}"
       "table{border-collapse:collapse;margin:8px 0 16px;font-size:13px}"
       "th,td{border:1px solid #ccc;padding:3px 8px}th{background:#f0f0f0}"
       "td.num{text-align:right;font-variant-numeric:tabular-nums}td.bad{color:#b00020;font-weight:bold}"
       "td.good{color:#006b3c}.note{color:#555;font-size:13px}"
    << "</style></head><body>\n<h1>" << EscapeXml(title) << "</h1>\n<p>" << subjects.size() << " subject(s), "
    << with_result << " with a result, " << failures.size() << " failed or incomplete.</p>\n";

  h << "<h2>Subjects</h2>\n<table id=\"table-cohort-subjects\"><tr><th>subject</th><th>fit</th><th>wall time "
       "(s)</th><th>marker RMS, calibrated (mm)</th><th>report</th><th>reason</th></tr>\n";
  for (size_t i = 0; i < subjects.size(); ++i) {
    const Subject& s = subjects[i];
    const Json& row = subject_rows[i];
    h << "<tr>" << Td(EscapeXml(s.id))
      << Td(EscapeXml(s.fit_status), s.fit_status == "completed" ? "good" : "bad")
      << Td(Val(s.wall_time_s), "num") << Td(Mm(Rms(row["markers"], "calibrated")), "num")
      << Td(s.report.is_object() ? "<a href=\"../" + EscapeXml(s.id) + "/report/report.html\">report</a>"
                                 : "")
      << Td(EscapeXml(s.reason)) << "</tr>\n";
  }
  h << "</table>\n";

  h << "<h2>Parameters</h2>\n<p class=\"note\">Value [95% interval]; <b>*</b> not identifiable from the "
       "data, "
       "<b>b</b> at a bound. Subjects with a result only.</p>\n<table id=\"table-cohort-parameters\"><tr>"
       "<th>subject</th>";
  for (const std::string& name : parameter_names) h << "<th>" << EscapeXml(name) << "</th>";
  h << "</tr>\n";
  for (const Subject& s : subjects) {
    if (!HasResult(s)) continue;
    h << "<tr>" << Td(EscapeXml(s.id));
    for (const std::string& name : parameter_names) {
      std::string cell = "&ndash;";
      for (const Json& p : parameter_rows)
        if (p["id"] == s.id && p["name"] == name) {
          cell = Val(Number(p, "value"));
          if (p["ci95"].is_array())
            cell += " [" + Val(p["ci95"][0].get<double>()) + ", " + Val(p["ci95"][1].get<double>()) + "]";
          if (!p["identifiable"].get<bool>()) cell += " *";
          if (p["at_bound"].get<bool>()) cell += " b";
        }
      h << Td(cell, "num");
    }
    h << "</tr>\n";
  }
  h << "</table>\n<table id=\"table-cohort-parameter-summary\"><tr><th>parameter</th><th>subjects</th>"
       "<th>mean</th><th>SD</th></tr>\n";
  for (const Json& p : parameter_summary)
    h << "<tr>" << Td(EscapeXml(p["name"])) << Td(std::to_string(p["subjects"].get<int>()), "num")
      << Td(Val(Number(p, "mean")), "num") << Td(Val(Number(p, "sd")), "num") << "</tr>\n";
  h << "</table>\n";

  h << "<h2>Errors per region</h2>\n<p class=\"note\">RMS distance (mm) between measured markers and the "
       "model, "
       "for the generic model (under the registration's similarity), after registration and after "
       "calibration.</p>\n<table "
       "id=\"table-cohort-regions\"><tr><th>subject</th><th>region</th><th>generic</th>"
       "<th>registered</th><th>calibrated</th></tr>\n";
  for (const Json& r : region_rows)
    h << "<tr>" << Td(EscapeXml(r["id"])) << Td(EscapeXml(r["region"]))
      << Td(Mm(Rms(r["errors"], "generic")), "num") << Td(Mm(Rms(r["errors"], "registered")), "num")
      << Td(Mm(Rms(r["errors"], "calibrated")), "num") << "</tr>\n";
  h << "</table>\n";

  h << "<h2>Failures</h2>\n<table "
       "id=\"table-cohort-failures\"><tr><th>subject</th><th>fit</th><th>reason</th>"
       "</tr>\n";
  for (const Json& f : failures)
    h << "<tr>" << Td(EscapeXml(f["id"])) << Td(EscapeXml(f["fit_status"]), "bad")
      << Td(EscapeXml(f["reason"])) << "</tr>\n";
  h << "</table>\n";
  if (!summary.warnings.empty()) {
    h << "<h2>Warnings</h2>\n<ul id=\"warnings\">";
    for (const std::string& w : summary.warnings) h << "<li>" << EscapeXml(w) << "</li>";
    h << "</ul>\n";
  }
  h << "</body></html>\n";
  summary.html_path = out + "/report.html";
  data_io::WriteFileAtomically(summary.html_path, h.str());
  summary.ok = true;
  for (const Json& f : failures)
    summary.warnings.push_back("subject " + f["id"].get<std::string>() + ": " +
                               f["reason"].get<std::string>());
  return summary;
}

}  // namespace respira::report
