// Placeholder: the real command is written with its data_io area.
#include <iostream>

#include "commands/commands.h"

namespace respira::apps {

void AddImportMriCommand(CLI::App& app, CommandRunner& run) {
  auto* cmd = app.add_subcommand("import-mri", "(not yet available)");
  cmd->callback([&run] {
    run = [] {
      std::cerr << "respira: import-mri is not available yet\n";
      return 2;
    };
  });
}

}  // namespace respira::apps
