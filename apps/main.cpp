// respira: command line for simulation, data import and (later) fit-to-subject
// calibration. See `respira --help` and README.md.
#include <exception>
#include <iostream>

#include "commands/commands.h"
#include "respira/data_io/error.h"

int main(int argc, char** argv) {
  CLI::App app{"respira: discrete trunk simulator, imaging import and calibration"};
  app.require_subcommand(1);
  respira::apps::CommandRunner run;
  respira::apps::AddSimulateCommand(app, run);
  respira::apps::AddPhantomCommand(app, run);
  respira::apps::AddInfoCommand(app, run);
  respira::apps::AddImportMriCommand(app, run);
  respira::apps::AddRegisterCommand(app, run);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    return run ? run() : 2;
  } catch (const respira::data_io::IoError& e) {
    std::cerr << "respira: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "respira: error: " << e.what() << "\n";
    return 1;
  }
}
