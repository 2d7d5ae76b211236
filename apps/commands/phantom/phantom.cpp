// The shared helpers of the phantom sub-commands and the registry of
// `respira phantom`.
#include "commands/phantom/phantom.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

#include "log.h"
#include "progress.h"
#include "respira/data_io/error.h"
#include "respira/data_io/run_directory.h"
#include "version.h"

namespace respira::apps {

namespace phantom {

namespace {

// The options every phantom sub-command shares (AddPhantomCommand adds them),
// filled by CLI11 while parsing; one process parses one command line.
struct SharedOptions {
  std::string model;  // the sub-command, e.g. "sphere"
  bool force = false;
};
SharedOptions& Shared() {
  static SharedOptions shared;
  return shared;
}

}  // namespace

phantoms::Posture PostureOption(const std::string& text) {
  phantoms::Posture posture;
  if (!phantoms::ParsePosture(text, &posture))
    throw data_io::IoError("--posture", "", "expected supine, upright or none, got '" + text + "'");
  return posture;
}

phantoms::ProgressCallback TerminalProgress(const std::string& label) {
  if (Console().mode() == LogMode::kJson)
    return [](double fraction, const std::string& stage) { Console().ProgressEvent(fraction, stage); };
  if (!Console().ShowsProgress() || !Progress::StderrIsTerminal()) return {};
  // One line redrawn at every stage, with the time spent so far. (Not
  // apps::Progress: its rate limit would hide a stage that follows another
  // within 0.1 s, and its estimate of the time left assumes even work, which
  // the stages are not: loading a 655k-node scene is most of 40 s.)
  const auto start = std::chrono::steady_clock::now();
  return [label, start](double fraction, const std::string& stage) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::fprintf(stderr, "\r%s: %3.0f%% %s (%.0f s)\033[K%s", label.c_str(),
                 100 * std::clamp(fraction, 0.0, 1.0), stage.c_str(), elapsed, fraction >= 1 ? "\n" : "");
    std::fflush(stderr);
  };
}

int RunPhantom(const std::string& dir,
               const std::function<phantoms::PhantomScene(const std::string&)>& write) {
  const SharedOptions& shared = Shared();
  data_io::RunDirectory run_dir(dir,
                                {shared.force, "respira phantom " + shared.model + " --out '" + dir + "'",
                                 std::string(kVersion) + " (git " + kGitCommit + ")"});
  phantoms::PhantomScene scene;
  try {
    scene = write(run_dir.staging());
  } catch (const phantoms::OptionError& e) {
    std::string flag = "--" + e.option();
    std::replace(flag.begin(), flag.end(), '_', '-');
    throw data_io::IoError(flag, "", e.problem());
  }
  run_dir.Commit();
  Summary("wrote %s/scene.json (time step %g s, %g steps)\n", dir.c_str(), scene.time_step_s, scene.steps);
  for (const std::string& kept : run_dir.kept())
    Summary("kept %s/%s (not written by this command)\n", dir.c_str(), kept.c_str());
  Summary("run it with: respira simulate %s/scene.json --out %s/run\n", dir.c_str(), dir.c_str());
  Summary("%s\n", scene.summary.c_str());
  return 0;
}

}  // namespace phantom

namespace {

using PhantomRegistrar = void (*)(CLI::App& phantom, CommandRunner& run);
constexpr PhantomRegistrar kPhantoms[] = {
    phantom::AddSpherePhantom,        phantom::AddRbcPhantom,    phantom::AddTrunkPhantom,
    phantom::AddComplexObjectPhantom, phantom::AddBicepsPhantom,
};

}  // namespace

void AddPhantomCommand(CLI::App& app, CommandRunner& run) {
  auto* cmd = app.add_subcommand(
      "phantom",
      "Write a synthetic scene (scene.json + meshes) for tests and demos: sphere, rbc, trunk, "
      "complex-object, biceps");
  cmd->require_subcommand(1);
  for (PhantomRegistrar add : kPhantoms) add(*cmd, run);
  // One place for what every phantom shares: --force, and the name for the manifest.
  for (CLI::App* model : cmd->get_subcommands({})) {
    model->add_flag("--force", phantom::Shared().force,
                    "Write into a non-empty --out holding files respira did not write (they are kept, never "
                    "deleted); without it such a directory is refused. An earlier phantom there is replaced "
                    "as a whole; a respira run inside it (e.g. DIR/run) is kept");
    model->preparse_callback([model](std::size_t) { phantom::Shared().model = model->get_name(); });
  }
}

}  // namespace respira::apps
