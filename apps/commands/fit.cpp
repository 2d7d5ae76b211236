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

#include "commands/commands.h"
#include "exit_codes.h"
#include "interrupt.h"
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
  bool quiet = false;
  bool log_json = false;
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
  // Library code reports through the callback; text or one JSON object per line here.
  const pipeline::FitSummary s = pipeline::RunFit(config, o, [&a](const pipeline::ProgressEvent& e) {
    if (a.log_json) {
      nlohmann::json j{{"event", e.event}, {"stage", e.stage}, {"message", e.message}};
      if (e.fraction >= 0) j["fraction"] = e.fraction;
      std::cout << j.dump() << std::endl;
    } else if (e.event == "warning") {
      std::cerr << "respira: warning: " << e.stage << ": " << e.message << "\n";
    } else if (!a.quiet) {
      std::cout << "fit: " << e.stage << ": " << e.message << std::endl;
    }
  });
  if (a.log_json) {
    nlohmann::json j{{"event", "summary"},
                     {"status", s.status},
                     {"message", s.message},
                     {"run_dir", s.run_dir},
                     {"wall_time_s", s.wall_time_s}};
    std::cout << j.dump() << std::endl;
  } else {
    std::cout << s.FullReport();
  }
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
  cmd->add_option("config", a->config, "Fit configuration (JSON, docs/FIT_FORMAT.md)")->required();
  cmd->add_option("--out", a->out, "Output directory (resumed when it holds an earlier run of this fit)")
      ->required();
  cmd->add_flag("--restart", a->restart, "Rerun every stage (ignore completed stages)");
  cmd->add_flag("--force", a->force,
                "Write into a directory holding files respira did not write (they are kept, never deleted)");
  cmd->add_option("--threads", a->threads, "Threads (registration, calibration, simulation)")
      ->capture_default_str();
  cmd->add_flag("--quiet", a->quiet, "No progress; only errors and the final summary");
  cmd->add_flag("--log-json", a->log_json,
                "One JSON object per line on stdout (stage, progress, warning, summary)");
  cmd->callback([a, &run] { run = [a] { return RunFitCommand(*a); }; });
}

}  // namespace respira::apps
