// The shared helpers of the phantom sub-commands and the registry of
// `respira phantom`.
#include "commands/phantom/phantom.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

#include "progress.h"
#include "respira/data_io/error.h"

namespace respira::apps {

namespace phantom {

phantoms::Posture PostureOption(const std::string& text) {
  phantoms::Posture posture;
  if (!phantoms::ParsePosture(text, &posture))
    throw data_io::IoError("--posture", "", "expected supine, upright or none, got '" + text + "'");
  return posture;
}

phantoms::ProgressCallback TerminalProgress(const std::string& label) {
  if (!Progress::StderrIsTerminal()) return {};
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

int RunPhantom(const std::string& dir, const std::function<phantoms::PhantomScene()>& write) {
  phantoms::PhantomScene scene;
  try {
    scene = write();
  } catch (const phantoms::OptionError& e) {
    std::string flag = "--" + e.option();
    std::replace(flag.begin(), flag.end(), '_', '-');
    throw data_io::IoError(flag, "", e.problem());
  }
  std::printf("wrote %s/scene.json (time step %g s, %g steps)\n", dir.c_str(), scene.time_step_s,
              scene.steps);
  std::printf("run it with: respira simulate %s/scene.json --out %s/run\n", dir.c_str(), dir.c_str());
  std::printf("%s\n", scene.summary.c_str());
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
}

}  // namespace respira::apps
