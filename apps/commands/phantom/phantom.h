#pragma once
// respira phantom <model> --out DIR: writes a ready-to-run scene
// (DIR/scene.json and its meshes) for tests, benchmarks and demos.
//
// The phantoms themselves live in the phantoms library
// (phantoms/include/respira/phantoms/); the files here only parse options.
// Adding a phantom = one function `void AddXxxPhantom(CLI::App& phantom,
// CommandRunner& run)` that adds its sub-command and options (declared
// below), plus one line in kPhantoms (phantom.cpp).
#include <functional>
#include <string>

#include "commands/commands.h"
#include "respira/phantoms/phantom.h"

namespace respira::apps::phantom {

// Parses --posture (supine, upright or none); throws data_io::IoError naming
// --posture otherwise.
phantoms::Posture PostureOption(const std::string& text);

// A progress callback that draws on a terminal (apps/progress.h), or an empty
// one when stderr is not a terminal.
phantoms::ProgressCallback TerminalProgress(const std::string& label);

// Writes a phantom into `dir` by the output-directory policy of every respira
// run (data_io::RunDirectory): write(staging) (a phantoms::Write*Phantom call)
// fills a staging directory that replaces `dir` as a whole at the end, with a
// manifest; a non-empty `dir` holding files respira did not write is refused
// unless --force (added to every phantom sub-command by AddPhantomCommand),
// and a respira run inside it (`simulate ... --out DIR/run`) is kept. Turns an
// OptionError into a data_io::IoError that names the command-line flag of the
// option (mean_edge_m -> --mean-edge-m), and prints what was written. Returns 0.
int RunPhantom(const std::string& dir,
               const std::function<phantoms::PhantomScene(const std::string&)>& write);

// The phantoms, one file each.
void AddSpherePhantom(CLI::App& phantom, CommandRunner& run);         // sphere.cpp
void AddRbcPhantom(CLI::App& phantom, CommandRunner& run);            // rbc.cpp
void AddTrunkPhantom(CLI::App& phantom, CommandRunner& run);          // trunk.cpp
void AddComplexObjectPhantom(CLI::App& phantom, CommandRunner& run);  // complex_object.cpp
void AddBicepsPhantom(CLI::App& phantom, CommandRunner& run);         // biceps.cpp

}  // namespace respira::apps::phantom
