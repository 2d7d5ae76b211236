#pragma once
// Each sub-command of `respira` lives in its own file and registers itself
// here. Add<Name>Command adds the sub-command and its options to `app`, and
// sets `run` (when that sub-command is chosen) to the function that executes it
// and returns the process exit code. Errors are thrown (data_io::IoError or
// std::exception) and turned into a message plus a non-zero exit by main().
#include <functional>

#include <CLI/CLI.hpp>

namespace respira::apps {

using CommandRunner = std::function<int()>;

void AddSimulateCommand(CLI::App& app, CommandRunner& run);   // simulate.cpp
void AddPhantomCommand(CLI::App& app, CommandRunner& run);    // phantom/phantom.cpp
void AddInfoCommand(CLI::App& app, CommandRunner& run);       // info.cpp
void AddImportMriCommand(CLI::App& app, CommandRunner& run);  // import_mri.cpp
void AddCalibrateCommand(CLI::App& app, CommandRunner& run);  // calibrate.cpp
void AddExportCommand(CLI::App& app, CommandRunner& run);     // export.cpp
void AddRegisterCommand(CLI::App& app, CommandRunner& run);   // register.cpp
void AddReportCommand(CLI::App& app, CommandRunner& run);     // report.cpp
void AddFitCommand(CLI::App& app, CommandRunner& run);        // fit.cpp
void AddDemoCommand(CLI::App& app, CommandRunner& run);       // demo.cpp
void AddRestShapeCommand(CLI::App& app, CommandRunner& run);  // rest_shape.cpp

}  // namespace respira::apps
