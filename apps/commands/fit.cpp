// respira fit CONFIG --out DIR [--restart] [--force] [--threads N]: the
// fit-to-subject pipeline (respira/pipeline/fit.h; docs/FIT_FORMAT.md): import,
// register, rest_shape, calibrate, simulate, report, each a stage with its own
// folder under DIR; a rerun resumes from the first stage whose inputs changed
// or that did not complete.
//
// Exit codes (exit_codes.h): 0 completed; 2 bad input (config, files, a
// refused DIR); 3 a stage failed (a registration refused as poor, a
// simulation stopped early); 4 completed, but a fit is poor or did not
// converge; 130 / 143 interrupted (SIGINT / SIGTERM): fit.json says
// "incomplete" and a rerun resumes.
#include "respira/pipeline/fit.h"

#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "commands/cohort.h"
#include "commands/commands.h"
#include "exit_codes.h"
#include "interrupt.h"
#include "log.h"
#include "respira/data_io/error.h"
#include "respira/pipeline/fit_config.h"
#include "version.h"

namespace respira::apps {

namespace {

struct FitArgs {
  std::string config;
  std::string out;
  bool restart = false;
  bool force = false;
  int threads = 1;
};

int RunFitCommand(const FitArgs& a) {
  const pipeline::FitConfig config = pipeline::LoadFitConfig(a.config);
  InterruptGuard interrupt;
  pipeline::FitOptions o;
  o.out_dir = a.out;
  o.restart = a.restart;
  o.force = a.force;
  o.threads = a.threads;
  o.stop_requested = [&interrupt] { return interrupt.Requested(); };
  o.program_version = kVersion;
  o.git_commit = kGitCommit;
  o.command_line = "respira fit '" + a.config + "' --out '" + a.out + "'" + (a.restart ? " --restart" : "") +
                   (a.force ? " --force" : "") + " --threads " + std::to_string(a.threads);
  // Library code reports through the callback; the console (log.h) writes it
  // as text, drops it (--quiet) or makes one JSON object per line (--log-json).
  const pipeline::FitSummary s = pipeline::RunFit(config, o, [](const pipeline::ProgressEvent& e) {
    Console().set_stage("fit " + e.stage);
    if (e.event == "warning") {
      Console().Warning(e.stage + ": " + e.message);
    } else if (e.event == "progress" && e.fraction >= 0 && Console().mode() == LogMode::kJson) {
      Console().ProgressEvent(e.fraction, e.message);
    } else {
      // JSON lines carry the stage in their own field.
      Console().Info(Console().mode() == LogMode::kJson ? e.message : "fit: " + e.stage + ": " + e.message + "\n");
    }
  });
  Console().set_stage("fit");
  Console().Summary(s.FullReport());
  Console().SummaryField("fit_status", s.status);
  Console().SummaryField("run_dir", s.run_dir);
  Console().SummaryField("wall_time_s", s.wall_time_s);
  if (s.status == "incomplete") {
    std::cerr << "respira: fit interrupted"
              << (interrupt.Requested() ? std::string(" by ") + interrupt.SignalName() : "")
              << "; rerun the same command to resume\n";
    return interrupt.Requested() ? interrupt.ExitCode() : kExitInternalError;
  }
  if (s.status == "failed") {
    std::cerr << "respira: error: " << s.message << "\n";
    return kExitSimulationFailed;
  }
  if (s.poor()) {
    std::cerr << "respira: the fit completed, but a stage is poor or did not converge (see fit.json)\n";
    return kExitFitPoor;
  }
  return kExitSuccess;
}

}  // namespace

void AddFitCommand(CLI::App& app, CommandRunner& run) {
  auto a = std::make_shared<FitArgs>();
  auto* cmd = app.add_subcommand("fit",
                                 "Fit the generic model to a subject's files (docs/FIT_FORMAT.md): import, "
                                 "register, calibrate, simulate, "
                                 "report, resumable");
  cmd->footer(
      "Writes DIR/fit.json, DIR/provenance.json and a folder per stage. A rerun on the same DIR resumes.\n"
      "Exit codes: 0 completed; 2 bad input; 3 a stage failed; 4 a poor or non-converged fit;\n"
      "130 / 143 interrupted (a rerun resumes).");
  cmd->add_option("config", a->config, "Fit configuration (JSON, docs/FIT_FORMAT.md); or --cohort");
  cmd->add_option("--out", a->out, "Output directory (resumed when it holds an earlier run of this fit)")
      ->required();
  cmd->add_flag("--restart", a->restart, "Rerun every stage (ignore completed stages)");
  cmd->add_flag("--force", a->force,
                "Write into a directory holding files respira did not write (they are kept, never deleted)");
  cmd->add_option("--threads", a->threads, "Threads (registration, calibration, simulation)")
      ->capture_default_str();
  const std::shared_ptr<CohortArgs> cohort = AddCohortOptions(cmd);
  cmd->callback([a, cohort, &run] {
    if (CohortRequested(*cohort)) {
      if (!a->config.empty())
        throw CLI::ValidationError("fit", "give either CONFIG or --cohort SUBJECTS.csv, not both");
      run = [a, cohort] { return RunCohort(*cohort, a->out); };
      return;
    }
    if (a->config.empty()) throw CLI::RequiredError("config (or --cohort SUBJECTS.csv)");
    run = [a] { return RunFitCommand(*a); };
  });
}

}  // namespace respira::apps
