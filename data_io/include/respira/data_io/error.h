#pragma once
// The one error type of data_io. Every reader and writer reports bad input by
// throwing IoError, whose message names the file, the field (a JSON path, a
// header field, a line number) and what is wrong, e.g.
//   "scene.json: /regions/0/k_elasticity_N_per_m: expected a number, got string"
// Callers (the CLI) print what() and exit non-zero; nothing crashes.
#include <stdexcept>
#include <string>

namespace respira::data_io {

class IoError : public std::runtime_error {
 public:
  IoError(std::string file, std::string field, const std::string& problem)
      : std::runtime_error(Compose(file, field, problem)),
        file_(std::move(file)),
        field_(std::move(field)) {}

  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }

 private:
  static std::string Compose(const std::string& file, const std::string& field,
                             const std::string& problem) {
    std::string s = file.empty() ? std::string("<input>") : file;
    if (!field.empty()) s += ": " + field;
    return s + ": " + problem;
  }
  std::string file_;
  std::string field_;
};

}  // namespace respira::data_io
