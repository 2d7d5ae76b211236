// respira report DIR [--cohort]: (re)builds DIR/report/ from a fit run
// directory (report.html, report.json, CSV tables, VTK files); with --cohort,
// DIR is a cohort directory and the per-subject reports become one table.
//
// Exit codes: 0 report written; 2 bad input (a malformed file of the run).
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "commands/commands.h"
#include "exit_codes.h"
#include "respira/report/report.h"

namespace respira::apps {

namespace {

struct ReportArgs {
  std::string dir;
  bool cohort = false;
  bool quiet = false;
  bool log_json = false;
};

int RunReport(const ReportArgs& a) {
  report::ReportOptions options;
  options.quiet = a.quiet;
  const report::ReportSummary s =
      a.cohort ? report::BuildCohortReport(a.dir, options) : report::BuildReport(a.dir, options);
  if (a.log_json) {
    for (const auto& w : s.warnings)
      std::printf("%s\n", nlohmann::json{{"event", "warning"}, {"stage", "report"}, {"message", w}}.dump().c_str());
    std::printf("%s\n", nlohmann::json{{"event", "summary"}, {"stage", "report"}, {"message", s.BriefReport()},
                                       {"html_path", s.html_path}, {"ok", s.ok}}
                            .dump()
                            .c_str());
  } else {
    if (!a.quiet)
      for (const auto& w : s.warnings) std::printf("warning: %s\n", w.c_str());
    std::printf("%s\n", s.BriefReport().c_str());
  }
  return s.ok ? kExitSuccess : kExitBadInput;
}

}  // namespace

void AddReportCommand(CLI::App& app, CommandRunner& run) {
  auto args = std::make_shared<ReportArgs>();
  auto* cmd = app.add_subcommand("report", "Build the error report of a fit run directory (DIR/report/)");
  cmd->footer(
      "Writes DIR/report/report.html (self-contained), report.json, CSV tables and VTK files.\n"
      "Exit codes: 0 report written; 2 bad input.");
  cmd->add_option("dir", args->dir, "Run directory of `respira fit` (or a cohort directory with --cohort)")
      ->required();
  cmd->add_flag("--cohort", args->cohort, "DIR is a cohort: one table from every DIR/<id>/report/report.json");
  cmd->add_flag("--quiet", args->quiet, "Only errors and the final summary");
  cmd->add_flag("--log-json", args->log_json, "One JSON object per line on stdout");
  cmd->callback([args, &run] { run = [args] { return RunReport(*args); }; });
}

}  // namespace respira::apps
