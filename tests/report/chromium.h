#pragma once
// Headless Chromium for the report tests (issue 11, section 2): the rendered
// DOM (--dump-dom), a screenshot with the console log, and the console errors
// in that log. Shared by the report's page test and the demo's report check.
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace respira::testing::chromium {

namespace fs = std::filesystem;

inline std::string FindChromium() {
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"})
    if (fs::exists(p)) return p;
  return "";
}

struct ShellRun {
  int status = -1;
  std::string out;
};

// Runs a shell command, capturing its stdout.
inline ShellRun Shell(const std::string& command) {
  ShellRun r;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 65536> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) r.out.append(buf.data(), n);
  r.status = pclose(pipe);
  return r;
}

inline std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

class Chromium {
 public:
  Chromium(std::string binary, fs::path work) : binary_(std::move(binary)), work_(std::move(work)) {}
  std::string Flags() const {
    return " --headless --no-sandbox --disable-gpu --disable-dev-shm-usage --no-first-run "
           "--user-data-dir=" +
           (work_ / "profile").string() + " ";
  }
  ShellRun DumpDom(const fs::path& html) const {
    return Shell("timeout 120 " + binary_ + Flags() + "--dump-dom file://" + html.string() + " 2>/dev/null");
  }
  // Screenshot; returns the console log (stderr).
  std::string Screenshot(const fs::path& html, const fs::path& png) const {
    const fs::path log = work_ / "chromium_stderr.txt";
    Shell("timeout 120 " + binary_ + Flags() + "--enable-logging=stderr --v=0 --screenshot=" + png.string() +
          " --window-size=1280,4000 file://" + html.string() + " >/dev/null 2>" + log.string());
    return ReadAll(log);
  }

 private:
  std::string binary_;
  fs::path work_;
};

// Console errors in Chromium's log: an uncaught exception, or a console
// message at error level.
inline std::vector<std::string> ConsoleErrors(const std::string& log) {
  std::vector<std::string> errors;
  std::istringstream in(log);
  std::string line;
  while (std::getline(in, line))
    if (line.find("Uncaught") != std::string::npos || line.find("ERROR:CONSOLE") != std::string::npos ||
        (line.find(":CONSOLE") != std::string::npos && line.find("rror") != std::string::npos))
      errors.push_back(line);
  return errors;
}

inline size_t Count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + what.size())) ++n;
  return n;
}

// The element with id="id" and its content up to the matching close of `tag` (no nesting of that tag).
inline std::string Element(const std::string& dom, const std::string& tag, const std::string& id) {
  const size_t open = dom.find("<" + tag + " id=\"" + id + "\"");
  if (open == std::string::npos) return "";
  const size_t close = dom.find("</" + tag + ">", open);
  return close == std::string::npos ? "" : dom.substr(open, close - open);
}


}  // namespace respira::testing::chromium
