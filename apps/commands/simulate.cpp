// respira simulate SCENE.json --out DIR: runs a scene file and writes
// DIR/monitors.csv, DIR/simulation.pvd (+ DIR/frames/), DIR/summary.json and
// DIR/.respira_manifest.json. `--check` validates and plans the run only.
//
// DIR is replaced as a whole (data_io::RunDirectory): the run is written into
// a staging directory beside DIR and swapped in at the end, completed,
// unstable or interrupted; until then an earlier run in DIR stays intact.
//
// Exit codes (exit_codes.h): 0 the run completed (or --check passed); 2 bad
// input (scene, options, a refused output directory, a run that would write
// more than --max-output-gb); 3 the run stopped early because it became
// unstable or a constraint failed (outputs up to the last good step and
// summary.json with stop_reason are written); 130 / 143 interrupted by SIGINT
// / SIGTERM (outputs written up to the last step, summary.json says
// "interrupted").
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "commands/commands.h"
#include "exit_codes.h"
#include "interrupt.h"
#include "log.h"
#include "respira/data_io/error.h"
#include "respira/data_io/run_directory.h"
#include "respira/data_io/scene.h"
#include "respira/data_io/simulation_output.h"
#include "respira/sim/simulator.h"
#include "version.h"

namespace respira::apps {

namespace {

struct SimulateArgs {
  std::string scene;
  std::string out;
  // Set only when given on the command line (has_*).
  double duration_s = 0, time_step_s = 0;
  int threads = 1;
  bool has_duration = false, has_time_step = false, has_threads = false;
  std::string integrator;
  bool check = false;
  bool force = false;
  double max_output_gb = 1.0;
};

std::string Seconds(double s) {
  std::ostringstream o;
  o.precision(4);
  o << s << " s";
  return o.str();
}

// The command as recorded in the run's manifest (what was asked, not argv).
std::string CommandLine(const SimulateArgs& a, const std::string& out) {
  std::ostringstream c;
  c.precision(17);
  c << "respira simulate '" << a.scene << "' --out '" << out << "'";
  if (a.has_duration) c << " --duration-s " << a.duration_s;
  if (a.has_time_step) c << " --time-step-s " << a.time_step_s;
  if (a.has_threads) c << " --threads " << a.threads;
  if (!a.integrator.empty()) c << " --integrator " << a.integrator;
  if (a.force) c << " --force";
  return c.str();
}

int RunSimulate(const SimulateArgs& a) {
  data_io::Scene scene = data_io::LoadScene(a.scene);
  sim::SimulationOptions options = scene.options;
  if (a.has_duration) options.duration_s = a.duration_s;
  if (a.has_time_step) options.time_step_s = a.time_step_s;
  if (a.has_threads) options.threads = a.threads;
  if (!a.integrator.empty() && !sim::IntegratorTypeFromString(a.integrator, &options.integrator))
    throw data_io::IoError("--integrator", "",
                           "expected symplectic_euler or velocity_verlet, got '" + a.integrator + "'");
  std::string error;
  if (!options.IsValid(&error)) throw data_io::IoError("command line", "", error);
  if (!(a.max_output_gb > 0)) throw data_io::IoError("--max-output-gb", "", "must be positive");
  const std::string out = a.out.empty() ? scene.output_directory : a.out;
  if (out.empty() && !a.check)
    throw data_io::IoError(a.scene, "/output/directory",
                           "no output directory: pass --out DIR or set \"output\": {\"directory\": ...}");
  // A run replaces DIR as a whole: with the scene inside DIR (a phantom's DIR
  // given as --out) the scene and its meshes would be deleted by the swap.
  if (!out.empty()) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path dir = fs::weakly_canonical(fs::absolute(out), ec);
    const fs::path scene_path = fs::weakly_canonical(fs::absolute(a.scene), ec);
    for (fs::path p = scene_path.parent_path(); !ec && !dir.empty(); p = p.parent_path()) {
      if (p == dir)
        throw data_io::IoError(out, "",
                               "holds the scene being run (" + a.scene +
                                   "), which the run would replace: write the run into a sub-directory, e.g. " +
                                   (fs::path(out) / "run").string());
      if (p == p.parent_path()) break;
    }
  }

  // The number of steps: the duration rounded to whole steps. A run of 0
  // steps is an error; a duration that is not a whole number of steps is run
  // to the nearest whole number, with a warning that says so (the time step
  // is often set for stability apart from the scene's duration, and refusing
  // would make both be edited together).
  const std::string duration_field =
      a.has_duration || a.has_time_step ? "--duration-s / --time-step-s" : "/simulation/duration_s";
  const int64_t total = std::llround(options.duration_s / options.time_step_s);
  if (total == 0 && options.duration_s > 0)
    throw data_io::IoError(a.has_duration || a.has_time_step ? "command line" : a.scene, duration_field,
                           "duration_s = " + Seconds(options.duration_s) +
                               " is less than half the time step of " + Seconds(options.time_step_s) +
                               ": the run would do 0 steps");
  std::vector<std::string> plan_warnings;
  const double run_time_s = static_cast<double>(total) * options.time_step_s;
  if (std::abs(run_time_s - options.duration_s) > 1e-9 * std::max(options.duration_s, options.time_step_s)) {
    char w[256];
    std::snprintf(
        w, sizeof w,
        "duration_s = %g s is not a whole number of time steps of %g s: running %lld steps, to t = %.9g s",
        options.duration_s, options.time_step_s, static_cast<long long>(total), run_time_s);
    plan_warnings.push_back(w);
  }

  const int monitor_every = options.monitor_every_n_steps;
  options.monitor_every_n_steps =
      data_io::SimulationOutput::ObserverInterval(monitor_every, scene.frame_every_n_steps);
  sim::Model<double>& model = scene.model;
  std::unique_ptr<sim::Simulator<double>> simulator_ptr;
  try {
    simulator_ptr = std::make_unique<sim::Simulator<double>>(&model, options);
  } catch (const std::invalid_argument& e) {
    throw data_io::IoError(a.scene, "", e.what());  // a model the scene describes cannot run
  }
  sim::Simulator<double>& simulator = *simulator_ptr;

  const double critical = simulator.EstimateCriticalTimeStep();
  Info("scene %s: %d nodes, %zu region(s), %zu compartment(s)\n", a.scene.c_str(), model.num_elements(),
       model.regions.size(), model.compartments.size());
  Info("time step %s (critical time step about %s), duration %s: %lld steps, %s, %d thread(s)\n",
       Seconds(options.time_step_s).c_str(), critical > 0 ? Seconds(critical).c_str() : "n/a",
       Seconds(options.duration_s).c_str(), static_cast<long long>(total),
       sim::IntegratorTypeToString(options.integrator), options.threads);
  const data_io::OutputProjection projected = data_io::SimulationOutput::Project(
      model, simulator.MonitorColumns().size(), total, monitor_every, scene.frame_every_n_steps);
  Info("projected output: %lld monitor rows (%s), %lld frame(s) of up to %s: about %s in all\n",
       static_cast<long long>(projected.monitor_rows), data_io::FormatBytes(projected.monitor_bytes).c_str(),
       static_cast<long long>(projected.frames), data_io::FormatBytes(projected.frame_bytes).c_str(),
       data_io::FormatBytes(projected.total_bytes).c_str());
  std::fflush(stdout);
  for (const std::string& w : plan_warnings) Warning("%s", w.c_str());
  const bool warned = critical > 0 && options.time_step_s > critical;
  if (warned)
    Warning(
        "time step %g s exceeds the explicit stability limit of about %g s "
        "(2 sqrt(m/k_eff)); the run may diverge (the guard will stop it); try --time-step-s %.2g",
        options.time_step_s, critical, 0.5 * critical);
  const double limit_bytes = a.max_output_gb * 1e9;
  if (projected.total_bytes > limit_bytes)
    throw data_io::IoError(
        a.has_duration || a.has_time_step ? "command line" : a.scene, duration_field,
        "the run would write about " + data_io::FormatBytes(projected.total_bytes) +
            ", more than --max-output-gb " + data_io::FormatBytes(limit_bytes) +
            " allows; write fewer frames or monitor rows (output.frame_every_n_steps, "
            "simulation.monitor_every_n_steps), shorten the run, or raise --max-output-gb");
  if (a.check) {
    if (!out.empty()) {
      const auto foreign = data_io::RunDirectory::Check(out, a.force);  // throws if it would be refused
      Info("output directory %s: %s\n", out.c_str(),
           foreign.empty() ? "accepted" : "accepted (--force: files respira did not write are kept)");
    }
    Summary("check passed: nothing was run or written\n");
    return kExitSuccess;
  }

  // Before the staging directory exists: a signal from here on ends in a
  // consistent run (at worst of 0 steps), never in a half-made directory.
  InterruptGuard interrupt;
  data_io::RunDirectory run_dir(
      out, {a.force, CommandLine(a, out), std::string(kVersion) + " (git " + kGitCommit + ")"});
  data_io::SimulationOutput output(run_dir.staging(), monitor_every, scene.frame_every_n_steps);
  output.SetFramePointsFloat32(scene.frame_points_float32);
  StageProgress progress(total, "steps");
  sim::SimulationSummary summary;
  summary = simulator.Run([&](const sim::Simulator<double>& s) {
    output.Observe(s);
    progress.Update(s.steps(), "t = " + Seconds(s.time_s()));
    return !interrupt.Requested();
  });
  progress.Finish(simulator.steps(), "t = " + Seconds(simulator.time_s()));
  // A signal that came during the last step: the run completed all the same.
  const bool interrupted =
      interrupt.Requested() && summary.termination_type == sim::TerminationType::kStoppedByObserver;
  if (interrupted) {
    summary.termination_type = sim::TerminationType::kInterrupted;
    summary.stop = sim::StopReason{summary.steps,
                                   summary.simulated_time_s,
                                   "",
                                   -1,
                                   std::string("interrupted by ") + interrupt.SignalName(),
                                   0.0,
                                   false};
    summary.message = std::string("interrupted by ") + interrupt.SignalName() + " after " +
                      std::to_string(summary.steps) + " steps";
  }
  summary.warnings.insert(summary.warnings.begin(), plan_warnings.begin(), plan_warnings.end());
  output.Finish(simulator, summary, a.scene);
  run_dir.Commit();

  for (const std::string& w : summary.warnings) {
    const bool printed = (warned && w.rfind("time_step_s", 0) == 0) ||
                         std::find(plan_warnings.begin(), plan_warnings.end(), w) != plan_warnings.end();
    if (!printed) Warning("%s", w.c_str());
  }
  const double ns_per_node_step = summary.steps > 0 && summary.nodes > 0
                                      ? 1e9 * summary.wall_time_s / (double(summary.steps) * summary.nodes)
                                      : 0;
  Summary("%s; stepping took %s (%.0f ns per node-step)\n", summary.message.c_str(),
          Seconds(summary.wall_time_s).c_str(), ns_per_node_step);
  // Compartments only: closed regions are in summary.json and monitors.csv.
  for (size_t c = 0; c < model.compartments.size(); ++c)
    Summary("final volume %s: %.9g m^3\n", model.compartments[c].name.c_str(),
            simulator.CompartmentVolume(static_cast<int>(c)));
  Console().SummaryField("output_directory", out);
  Console().SummaryField("termination_type", sim::TerminationTypeToString(summary.termination_type));
  Summary("outputs in %s:\n", out.c_str());
  Summary("  %s/monitors.csv  (%lld rows)\n", out.c_str(), static_cast<long long>(output.rows_written()));
  if (output.frames_written() > 0)
    Summary("  %s/simulation.pvd  (%d frames in %s/frames; open it in ParaView)\n", out.c_str(),
            output.frames_written(), out.c_str());
  Summary("  %s/summary.json\n", out.c_str());
  for (const std::string& k : run_dir.kept())
    Summary("  kept (not respira's): %s/%s\n", out.c_str(), k.c_str());
  std::fflush(stdout);

  if (interrupted) {
    std::fprintf(stderr, "respira: interrupted by %s; outputs written up to t = %g s\n",
                 interrupt.SignalName(), simulator.time_s());
    return interrupt.ExitCode();
  }
  if (!summary.IsSolutionUsable()) {
    std::fprintf(stderr, "respira: error: the run stopped early (%s): %s\n",
                 sim::TerminationTypeToString(summary.termination_type), summary.message.c_str());
    return kExitSimulationFailed;
  }
  return kExitSuccess;
}

}  // namespace

void AddSimulateCommand(CLI::App& app, CommandRunner& run) {
  auto args = std::make_shared<SimulateArgs>();
  auto* cmd =
      app.add_subcommand("simulate", "Run a scene file (see docs/SCENE_FORMAT.md) and write its outputs");
  cmd->footer(
      "Writes DIR/monitors.csv, DIR/simulation.pvd (+ DIR/frames/*.vtp), DIR/summary.json and\n"
      "DIR/.respira_manifest.json (the files respira wrote). DIR is replaced as a whole at the end of the "
      "run;\n"
      "a non-empty DIR with files respira did not write is refused unless --force (they are kept, never "
      "deleted).\n"
      "SIGINT / SIGTERM stop the run at the next step and write what was done (summary: interrupted).\n"
      "Exit codes: 0 completed; 2 bad input; 3 stopped early (unstable or constraint failure;\n"
      "summary.json has the stop_reason and a suggested time step); 130 / 143 interrupted (SIGINT / "
      "SIGTERM).");
  cmd->add_option("scene", args->scene, "Scene file (JSON)")->required();
  cmd->add_option("--out", args->out, "Output directory (default: the scene's output.directory)");
  auto* duration = cmd->add_option("--duration-s", args->duration_s, "Override simulation.duration_s (s)");
  auto* time_step =
      cmd->add_option("--time-step-s", args->time_step_s, "Override simulation.time_step_s (s)");
  auto* threads = cmd->add_option("--threads", args->threads,
                                  "Override simulation.threads (results do not depend on it)");
  cmd->add_option("--integrator", args->integrator, "Override simulation.integrator")
      ->check(CLI::IsMember({"symplectic_euler", "velocity_verlet"}));
  cmd->add_flag(
      "--check", args->check,
      "Validate the scene and print nodes, steps, the critical time step and the projected output size; "
      "run and write nothing");
  cmd->add_flag(
      "--force", args->force,
      "Write into an output directory holding files respira did not write (they are kept, never deleted)");
  cmd->add_option("--max-output-gb", args->max_output_gb,
                  "Refuse a run whose projected output exceeds this many GB (1e9 bytes)")
      ->capture_default_str();
  cmd->callback([args, duration, time_step, threads, &run] {
    args->has_duration = duration->count() > 0;
    args->has_time_step = time_step->count() > 0;
    args->has_threads = threads->count() > 0;
    run = [args] { return RunSimulate(*args); };
  });
}

}  // namespace respira::apps
