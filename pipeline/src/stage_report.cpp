// The report stage (stage_report.h).
#include "stage_report.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"

#if __has_include("respira/report/report.h")
#include "respira/report/report.h"
#define RESPIRA_PIPELINE_HAS_REPORT 1
#else
#define RESPIRA_PIPELINE_HAS_REPORT 0
#endif

namespace respira::pipeline {

namespace fs = std::filesystem;

bool RunReportStage(const std::string& run_dir, const std::string& title, const std::string& hash, bool rerun,
                    FitSummary* summary,
                    const std::function<void(const std::string&, const std::string&)>& emit,
                    const std::function<bool()>& stop_requested) {
  const fs::path dir = fs::path(run_dir) / "report";
  const fs::path record = dir / ".stage.json";
  std::error_code ec;
  StageResult s;
  s.name = "report";
  s.inputs_sha256 = hash;
  if (!rerun && fs::exists(record, ec)) {
    std::ifstream in(record);
    nlohmann::json r;
    try {
      r = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception&) {
      r = nlohmann::json::object();
    }
    const std::string status = r.value("status", "");
    if ((status == "completed" || status == "skipped") && r.value("inputs_sha256", "") == hash) {
      s.status = status;
      s.resumed = true;
      s.wall_time_s = r.value("wall_time_s", 0.0);
      s.message = r.value("message", "");
      summary->stages.push_back(s);
      emit("stage", "skipped: completed by an earlier run with the same inputs");
      return true;
    }
  }
  if (stop_requested && stop_requested()) return false;
  emit("stage", "started");
  const auto t0 = std::chrono::steady_clock::now();
  fs::remove(record, ec);  // a rebuilt report is complete only once its record is back
#if RESPIRA_PIPELINE_HAS_REPORT
  report::ReportOptions options;
  options.title = title;
  try {
    const report::ReportSummary r = report::BuildReport(run_dir, options);
    s.status = r.ok ? "completed" : "failed";
    s.message = r.html_path;
    s.warnings = r.warnings;
  } catch (const data_io::IoError& e) {
    s.status = "failed";
    s.message = e.what();
  }
#else
  (void)title;
  s.status = "skipped";
  s.message = "the report module is not built into this program";
#endif
  s.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  data_io::MakeDirectories(dir.string());
  const nlohmann::ordered_json r{{"format", "respira-fit-stage"},
                                 {"version", 1},
                                 {"stage", "report"},
                                 {"status", s.status},
                                 {"inputs_sha256", hash},
                                 {"wall_time_s", s.wall_time_s},
                                 {"poor", false},
                                 {"message", s.message},
                                 {"warnings", s.warnings}};
  data_io::WriteFileAtomically(record.string(), r.dump(2) + "\n");
  summary->stages.push_back(s);
  for (const auto& w : s.warnings) emit("warning", w);
  emit("stage", s.status + (s.message.empty() ? "" : ": " + s.message));
  return s.status != "failed";
}

}  // namespace respira::pipeline
