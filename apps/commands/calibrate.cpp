// respira calibrate CONFIG.json --out DIR: fits scene parameters to measured
// curves (docs/CALIBRATION_FORMAT.md) and writes DIR/calibration.json,
// DIR/fitted_scene.json and DIR/run/ (the fitted simulation).
//
// Exit codes (plain numbers until the shared exit-code header lands):
// 0 converged and every parameter identifiable; 2 bad input; 4 not converged,
// or a parameter not identifiable, or the fitted run unstable; 130 / 143
// interrupted by SIGINT / SIGTERM (within a few simulation steps; nothing is
// written, an earlier DIR stays as it was).
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands/commands.h"
#include "interrupt.h"
#include "log.h"
#include "respira/calibration/calibration.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"

namespace respira::apps {

namespace {

struct CalibrateArgs {
  std::string config;
  std::string out;
  std::string derivatives;
  int max_iterations = -1;
  int threads = 0;
};

int RunCalibrate(const CalibrateArgs& a) {
  calibration::CalibrationConfig config = calibration::LoadCalibrationConfig(a.config);
  if (a.derivatives == "exact") config.solver.derivatives = calibration::Derivatives::kExact;
  if (a.derivatives == "central") config.solver.derivatives = calibration::Derivatives::kCentral;
  if (a.derivatives == "forward") config.solver.derivatives = calibration::Derivatives::kForward;
  if (a.max_iterations >= 0) config.solver.max_iterations = a.max_iterations;
  if (a.threads > 0) config.solver.threads = a.threads;
  calibration::Calibration fit(config);
  Info("calibration %s: %d parameter(s), %d residual(s), scene %s\n", a.config.c_str(), fit.num_parameters(),
       fit.num_residuals(), config.scene_path.c_str());
  Info(
      "time step %.4g s for the whole fit (configured %.4g s, critical at the stiffest bounds %.4g s), "
      "derivatives %s\n",
      fit.time_step_s(), config.time_step_s, fit.critical_time_step_s(),
      calibration::DerivativesToString(config.solver.derivatives));
  std::fflush(stdout);
  // The guard covers the solve only: a signal during the writing below ends
  // the process at once (every output is written atomically).
  calibration::CalibrationSummary s;
  {
    InterruptGuard interrupt;
    s = fit.Solve(
        [](const calibration::IterationReport& it) {
          Info("  iteration %3d  cost %-12.6g step %-10.3g radius %-10.3g %s\n", it.iteration, it.cost,
               it.step_norm, it.trust_region_radius, it.successful ? "" : "(rejected)");
          std::fflush(stdout);
        },
        [&interrupt] { return interrupt.Requested(); });
    if (s.interrupted) {
      std::fprintf(stderr, "respira: calibration interrupted by %s; nothing written to %s\n",
                   interrupt.SignalName(), a.out.c_str());
      return interrupt.ExitCode();
    }
  }
  std::filesystem::create_directories(a.out);
  data_io::WriteFileAtomically(a.out + "/calibration.json", calibration::CalibrationJson(config, s));
  data_io::WriteFileAtomically(a.out + "/fitted_scene.json", fit.FittedSceneJson(s.Values(), a.out));
  const bool run_ok = fit.WriteRun(s.Values(), a.out + "/run");
  Summary("%s", s.FullReport().c_str());
  Summary("outputs in %s: calibration.json, fitted_scene.json, run/\n", a.out.c_str());
  if (!s.converged) {
    std::fprintf(stderr, "respira: the fit did not converge (%s): %s\n", s.termination_type.c_str(),
                 s.message.c_str());
    return 4;
  }
  if (!s.IsSolutionUsable()) {
    std::fprintf(stderr,
                 "respira: some parameters are not identifiable from these data (see calibration.json)\n");
    return 4;
  }
  if (!run_ok) {
    std::fprintf(stderr, "respira: the fitted simulation stopped early (see %s/run/summary.json)\n",
                 a.out.c_str());
    return 4;
  }
  return 0;
}

}  // namespace

void AddCalibrateCommand(CLI::App& app, CommandRunner& run) {
  auto args = std::make_shared<CalibrateArgs>();
  auto* cmd =
      app.add_subcommand("calibrate", "Fit scene parameters to measured curves (docs/CALIBRATION_FORMAT.md)");
  cmd->footer(
      "Writes DIR/calibration.json, DIR/fitted_scene.json and DIR/run/.\n"
      "Exit codes: 0 converged, every parameter identifiable; 2 bad input; 4 not converged or poor.");
  cmd->add_option("config", args->config, "Calibration configuration (JSON)")->required();
  cmd->add_option("--out", args->out, "Output directory")->required();
  cmd->add_option("--derivatives", args->derivatives, "Override solver.derivatives")
      ->check(CLI::IsMember({"exact", "central", "forward"}));
  cmd->add_option("--max-iterations", args->max_iterations, "Override solver.max_iterations");
  cmd->add_option("--threads", args->threads, "Override solver.threads");
  cmd->callback([args, &run] { run = [args] { return RunCalibrate(*args); }; });
}

}  // namespace respira::apps
