#pragma once
// One `respira demo` run per test process, shared by the tests that read it
// (the demo's own recovery test, the report's checks): written to a
// per-process temporary directory (ctest runs each TEST in its own process,
// so concurrent runs never share a directory).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "apps/cli_test_util.h"

namespace respira::testing {

struct DemoRun {
  std::string dir;     // DIR of `respira demo --out DIR`
  std::string output;  // its stdout and stderr
  int exit_code = -1;
  std::string subject() const { return dir + "/subject"; }
  std::string run_dir() const { return dir + "/fit"; }  // the `respira fit` run directory
};

inline const DemoRun& Demo() {
  static const DemoRun run = [] {
    DemoRun r;
    r.dir = (std::filesystem::temp_directory_path() /
             ("respira_demo_" + std::to_string(static_cast<long>(::getpid()))))
                .string();
    std::filesystem::remove_all(r.dir);
    r.exit_code = RunRespira("demo --out '" + r.dir + "' --quiet", &r.output);
    return r;
  }();
  return run;
}

}  // namespace respira::testing
