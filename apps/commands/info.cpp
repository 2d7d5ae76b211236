// Placeholder: the real command is written with its data_io area.
#include <iostream>

#include "commands/commands.h"

namespace respira::apps {

void AddInfoCommand(CLI::App& app, CommandRunner& run) {
  auto* cmd = app.add_subcommand("info", "(not yet available)");
  cmd->callback([&run] {
    run = [] {
      std::cerr << "respira: info is not available yet\n";
      return 2;
    };
  });
}

}  // namespace respira::apps
