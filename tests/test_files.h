#pragma once
// Whole-file text helpers shared by the tests (tests/ is on every test
// executable's include path).
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace respira::testing {

// The whole content of `path`, or "" when it cannot be read (the assertion
// on the content then fails and names what was expected).
inline std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Writes `text` to `path`, creating its parent directories.
inline void WriteText(const std::string& path, const std::string& text) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  std::ofstream(path, std::ios::binary) << text;
}

}  // namespace respira::testing
