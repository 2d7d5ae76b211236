// respira: command line for simulation, data import and (later) fit-to-subject
// calibration. See `respira --help` and README.md; exit codes: exit_codes.h.
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "commands/commands.h"
#include "exit_codes.h"
#include "log.h"
#include "respira/data_io/error.h"
#include "version.h"

namespace {

using respira::apps::kExitBadInput;

// The sub-command chosen deepest on the command line (the app itself if none).
CLI::App* DeepestChosen(CLI::App* app) {
  while (!app->get_subcommands().empty()) app = app->get_subcommands().front();
  return app;
}

// For a command that needs a sub-command and did not get a known one
// (`respira phantom foo`, `respira foo`): "unknown phantom 'foo'; expected
// one of sphere, rbc, ...". Empty when the error is of another kind.
std::string UnknownSubcommandMessage(CLI::App* app) {
  CLI::App* chosen = DeepestChosen(app);
  const std::vector<CLI::App*> children = chosen->get_subcommands([](CLI::App*) { return true; });
  if (children.empty()) return "";
  std::string expected;
  for (const CLI::App* c : children) expected += (expected.empty() ? "" : ", ") + c->get_name();
  const std::string what = chosen == app ? "command" : chosen->get_name();
  const std::vector<std::string> extra = chosen->remaining();
  if (extra.empty()) return "missing " + what + "; expected one of " + expected;
  return "unknown " + what + " '" + extra.front() + "'; expected one of " + expected;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"respira: discrete trunk simulator, imaging import and calibration"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("respira ") + respira::apps::kVersion + " (git " +
                                        respira::apps::kGitCommit + ")");
  app.footer(
      "Exit codes: 0 success; 1 internal error; 2 bad input or usage; 3 unstable or failed simulation;\n"
      "4 a fit that did not converge or is poor; 130 / 143 interrupted by SIGINT / SIGTERM.");
  respira::apps::CommandRunner run;
  respira::apps::AddSimulateCommand(app, run);
  respira::apps::AddPhantomCommand(app, run);
  respira::apps::AddInfoCommand(app, run);
  respira::apps::AddImportMriCommand(app, run);
  respira::apps::AddCalibrateCommand(app, run);
  respira::apps::AddExportCommand(app, run);
  respira::apps::AddRegisterCommand(app, run);
  respira::apps::AddReportCommand(app, run);
  respira::apps::AddFitCommand(app, run);
  respira::apps::AddDemoCommand(app, run);
  respira::apps::AddRestShapeCommand(app, run);
  respira::apps::AddLogOptions(app);  // after every command: --quiet, --log-json on each
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);  // 0
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // CLI11's own codes (104-109, ...) would hide that this is a usage error.
    const std::string unknown = UnknownSubcommandMessage(&app);
    if (!unknown.empty() &&
        (dynamic_cast<const CLI::RequiredError*>(&e) || dynamic_cast<const CLI::ExtrasError*>(&e))) {
      std::cerr << "respira: error: " << unknown << "\n";
    } else {
      app.exit(e);
    }
    std::cerr << "run 'respira --help' (or 'respira COMMAND --help') for the usage\n";
    return kExitBadInput;
  }
  respira::apps::SetStageFromCommandLine(app);
  // The JSON log ends with one summary event, whatever the outcome.
  respira::apps::Log& log = respira::apps::Console();
  try {
    const int code = run ? run() : kExitBadInput;
    log.Finish(code);
    return code;
  } catch (const respira::data_io::IoError& e) {
    std::cerr << "respira: error: " << e.what() << "\n";
    log.Finish(kExitBadInput, e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "respira: error: " << e.what() << "\n";
    log.Finish(respira::apps::kExitInternalError, e.what());
    return respira::apps::kExitInternalError;
  }
}
