// respira report DIR [--cohort]: (re)builds DIR/report/ from a fit run
// directory (report.html, report.json, CSV tables, VTK files); with --cohort,
// DIR is a cohort directory and the per-subject reports become one table.
//
// Exit codes: 0 report written; 2 bad input (a malformed file of the run).
#include "respira/report/report.h"

#include <memory>

#include "commands/commands.h"
#include "exit_codes.h"
#include "log.h"

namespace respira::apps {

namespace {

struct ReportArgs {
  std::string dir;
  bool cohort = false;
};

// Output through the one console (apps/log.h): warnings, then the summary
// (text, --quiet) or one JSON summary event with html_path (--log-json).
int RunReport(const ReportArgs& a) {
  const report::ReportOptions options;
  const report::ReportSummary s =
      a.cohort ? report::BuildCohortReport(a.dir, options) : report::BuildReport(a.dir, options);
  for (const auto& w : s.warnings) Warning("%s", w.c_str());
  Summary("%s\n", s.BriefReport().c_str());
  Console().SummaryField("html_path", s.html_path);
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
  cmd->add_flag("--cohort", args->cohort,
                "DIR is a cohort: one table from every DIR/<id>/report/report.json");
  cmd->callback([args, &run] { run = [args] { return RunReport(*args); }; });
}

}  // namespace respira::apps
