#pragma once
// Helpers shared by the command-line tests: run the built respira program and
// read the monitors.csv it writes.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#ifndef RESPIRA_CLI
#error "the CLI tests need RESPIRA_CLI (the path of the respira program)"
#endif

namespace respira::testing {

// Runs `respira ARGS`, appends its stdout and stderr to *output, returns the
// exit code (-1 if it did not exit normally).
inline int RunRespira(const std::string& args, std::string* output) {
  const std::string cmd = std::string("'") + RESPIRA_CLI + "' " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) output->append(buf, n);
  const int status = ::pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// All columns of a monitors.csv by header name.
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  size_t Col(const std::string& name) const {
    const size_t c = std::find(header.begin(), header.end(), name) - header.begin();
    if (c == header.size()) ADD_FAILURE() << "no column " << name;
    return c;
  }
  std::vector<double> Column(const std::string& name) const {
    const size_t c = Col(name);
    std::vector<double> v;
    for (const auto& r : rows) v.push_back(c < r.size() ? r[c] : NAN);
    return v;
  }
};

inline Csv ReadCsv(const std::string& path) {
  Csv csv;
  std::ifstream in(path);
  std::string line, cell;
  std::getline(in, line);
  std::stringstream h(line);
  while (std::getline(h, cell, ',')) csv.header.push_back(cell);
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::vector<double> row;
    while (std::getline(s, cell, ',')) row.push_back(std::stod(cell));
    csv.rows.push_back(row);
  }
  return csv;
}

// A fixture owning a fresh temporary directory (dir_), removed afterwards.
// prefix names it, e.g. "respira_trunk_" + the process id.
class CliTempDir : public ::testing::Test {
 protected:
  explicit CliTempDir(const std::string& prefix) : prefix_(prefix) {}
  void SetUp() override {
    dir_ = (std::filesystem::temp_directory_path() / (prefix_ + std::to_string(::getpid()))).string();
    std::filesystem::remove_all(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::string prefix_;
  std::string dir_;
};

}  // namespace respira::testing
