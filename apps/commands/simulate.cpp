// respira simulate SCENE.json --out DIR: runs a scene file and writes
// DIR/monitors.csv, DIR/simulation.pvd (+ DIR/frames/) and DIR/summary.json.
//
// Exit codes: 0 the run completed; 2 bad input (scene, options); 3 the run
// stopped early because it became unstable or a constraint failed (the
// outputs up to the last good step and summary.json with stop_reason are
// written); 130 interrupted by Ctrl-C (outputs written up to that point).
#include <csignal>
#include <cstdio>
#include <iostream>
#include <cmath>
#include <memory>
#include <sstream>

#include "commands/commands.h"
#include "progress.h"
#include "respira/data_io/error.h"
#include "respira/data_io/scene.h"
#include "respira/data_io/simulation_output.h"
#include "respira/sim/simulator.h"

namespace respira::apps {

namespace {

volatile std::sig_atomic_t g_interrupted = 0;

extern "C" void OnInterrupt(int) {
  g_interrupted = 1;
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends the process at once
}

struct SimulateArgs {
  std::string scene;
  std::string out;
  // Set only when given on the command line (has_*).
  double duration_s = 0, time_step_s = 0;
  int threads = 1;
  bool has_duration = false, has_time_step = false, has_threads = false;
  std::string integrator;
};

std::string Seconds(double s) {
  std::ostringstream o;
  o.precision(4);
  o << s << " s";
  return o.str();
}

int RunSimulate(const SimulateArgs& a) {
  data_io::Scene scene = data_io::LoadScene(a.scene);
  sim::SimulationOptions options = scene.options;
  if (a.has_duration) options.duration_s = a.duration_s;
  if (a.has_time_step) options.time_step_s = a.time_step_s;
  if (a.has_threads) options.threads = a.threads;
  if (!a.integrator.empty() && !sim::IntegratorTypeFromString(a.integrator, &options.integrator))
    throw data_io::IoError("--integrator", "", "expected symplectic_euler or velocity_verlet, got '" + a.integrator + "'");
  std::string error;
  if (!options.IsValid(&error)) throw data_io::IoError("command line", "", error);
  std::string out = a.out.empty() ? scene.output_directory : a.out;
  if (out.empty())
    throw data_io::IoError(a.scene, "/output/directory",
                           "no output directory: pass --out DIR or set \"output\": {\"directory\": ...}");

  const int monitor_every = options.monitor_every_n_steps;
  options.monitor_every_n_steps = data_io::SimulationOutput::ObserverInterval(monitor_every, scene.frame_every_n_steps);
  sim::Model<double>& model = scene.model;
  sim::Simulator<double> simulator(&model, options);
  const int64_t total = std::llround(options.duration_s / options.time_step_s);

  const double critical = simulator.EstimateCriticalTimeStep();
  std::printf("scene %s: %d nodes, %zu region(s), %zu compartment(s)\n", a.scene.c_str(), model.num_elements(),
              model.regions.size(), model.compartments.size());
  std::printf("time step %s (critical time step about %s), duration %s: %lld steps, %s, %d thread(s)\n",
              Seconds(options.time_step_s).c_str(), critical > 0 ? Seconds(critical).c_str() : "n/a",
              Seconds(options.duration_s).c_str(), static_cast<long long>(total),
              sim::IntegratorTypeToString(options.integrator), options.threads);
  std::fflush(stdout);
  const bool warned = critical > 0 && options.time_step_s > critical;
  if (warned)
    std::fprintf(stderr,
                 "respira: warning: time step %g s exceeds the explicit stability limit of about %g s "
                 "(2 sqrt(m/k_eff)); the run may diverge (the guard will stop it); try --time-step-s %.2g\n",
                 options.time_step_s, critical, 0.5 * critical);

  data_io::SimulationOutput output(out, monitor_every, scene.frame_every_n_steps);
  output.SetFramePointsFloat32(scene.frame_points_float32);
  Progress progress(total, "steps", Progress::StderrIsTerminal());
  g_interrupted = 0;
  auto previous = std::signal(SIGINT, OnInterrupt);
  if (previous == SIG_IGN) std::signal(SIGINT, SIG_IGN);  // e.g. started with nohup: keep ignoring it
  sim::SimulationSummary summary;
  try {
    summary = simulator.Run([&](const sim::Simulator<double>& s) {
      output.Observe(s);
      progress.Update(s.steps(), "t = " + Seconds(s.time_s()));
      return g_interrupted == 0;
    });
  } catch (...) {
    std::signal(SIGINT, previous);
    throw;
  }
  std::signal(SIGINT, previous);
  progress.Finish(simulator.steps(), "t = " + Seconds(simulator.time_s()));
  if (g_interrupted)
    summary.message = "interrupted (SIGINT) after " + std::to_string(summary.steps) + " steps";
  output.Finish(simulator, summary, a.scene);

  for (const std::string& w : summary.warnings)
    if (!(warned && w.rfind("time_step_s", 0) == 0)) std::fprintf(stderr, "respira: warning: %s\n", w.c_str());
  const double ns_per_node_step =
      summary.steps > 0 && summary.nodes > 0 ? 1e9 * summary.wall_time_s / (double(summary.steps) * summary.nodes) : 0;
  std::printf("%s; stepping took %s (%.0f ns per node-step)\n", summary.message.c_str(),
              Seconds(summary.wall_time_s).c_str(), ns_per_node_step);
  for (const auto& [name, volume] : summary.final_volumes_m3) std::printf("final volume %s: %.9g m^3\n", name.c_str(), volume);
  std::printf("outputs in %s:\n", output.directory().c_str());
  std::printf("  %s  (%lld rows)\n", output.monitors_path().c_str(), static_cast<long long>(output.rows_written()));
  if (output.frames_written() > 0)
    std::printf("  %s  (%d frames in %s/frames; open it in ParaView)\n", output.pvd_path().c_str(),
                output.frames_written(), output.directory().c_str());
  std::printf("  %s\n", output.summary_path().c_str());
  std::fflush(stdout);

  if (g_interrupted) {
    std::fprintf(stderr, "respira: interrupted; outputs written up to t = %g s\n", simulator.time_s());
    return 130;
  }
  if (!summary.IsSolutionUsable()) {
    std::fprintf(stderr, "respira: error: the run stopped early (%s): %s\n",
                 sim::TerminationTypeToString(summary.termination_type), summary.message.c_str());
    return 3;
  }
  return 0;
}

}  // namespace

void AddSimulateCommand(CLI::App& app, CommandRunner& run) {
  auto args = std::make_shared<SimulateArgs>();
  auto* cmd = app.add_subcommand("simulate", "Run a scene file (see docs/SCENE_FORMAT.md) and write its outputs");
  cmd->footer(
      "Writes DIR/monitors.csv, DIR/simulation.pvd (+ DIR/frames/*.vtp) and DIR/summary.json.\n"
      "Exit codes: 0 completed; 2 bad input; 3 stopped early (unstable or constraint failure;\n"
      "summary.json has the stop_reason and a suggested time step); 130 interrupted.");
  cmd->add_option("scene", args->scene, "Scene file (JSON)")->required();
  cmd->add_option("--out", args->out, "Output directory (default: the scene's output.directory)");
  auto* duration = cmd->add_option("--duration-s", args->duration_s, "Override simulation.duration_s (s)");
  auto* time_step = cmd->add_option("--time-step-s", args->time_step_s, "Override simulation.time_step_s (s)");
  auto* threads =
      cmd->add_option("--threads", args->threads, "Override simulation.threads (results do not depend on it)");
  cmd->add_option("--integrator", args->integrator, "Override simulation.integrator")
      ->check(CLI::IsMember({"symplectic_euler", "velocity_verlet"}));
  cmd->callback([args, duration, time_step, threads, &run] {
    args->has_duration = duration->count() > 0;
    args->has_time_step = time_step->count() > 0;
    args->has_threads = threads->count() > 0;
    run = [args] { return RunSimulate(*args); };
  });
}

}  // namespace respira::apps
