// The shared helpers of the phantom sub-commands and the registry of
// `respira phantom`.
#include "commands/phantom/phantom.h"

#include <algorithm>
#include <cstdio>
#include <memory>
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
  auto progress = std::make_shared<Progress>(100, label, true);
  return [progress](double fraction, const std::string& stage) {
    const auto done = static_cast<int64_t>(std::clamp(fraction, 0.0, 1.0) * 100);
    if (done >= 100)
      progress->Finish(done, stage);
    else
      progress->Update(done, stage);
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
