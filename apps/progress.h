#pragma once
// Progress reporting of long runs on stderr. On a terminal: one line redrawn
// in place ("\r") at most ~10 times a second, with a bar, the simulated time
// and an estimate of the time left. Otherwise (a log file, CI): a plain line
// at every 10% of the work and at least every 30 s, so logs stay short.
// Header-only (apps/CMakeLists.txt compiles main.cpp and commands/*.cpp).
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <memory>
#include <string>

#include <unistd.h>

#include "log.h"

namespace respira::apps {

class Progress {
 public:
  // total: the number of work units (steps); label: what is counted.
  // interactive: redraw in place (usually isatty(fileno(stderr))).
  Progress(int64_t total, std::string label, bool interactive, std::FILE* out = stderr);
  // `done` units finished; `detail` is appended (e.g. "t = 0.52 s").
  void Update(int64_t done, const std::string& detail = "");
  // Ends the line (terminal) or prints the final plain line.
  void Finish(int64_t done, const std::string& detail = "");

  // True when stderr is a terminal (and TERM is not "dumb").
  static bool StderrIsTerminal();

 private:
  std::string Line(int64_t done, const std::string& detail, bool bar) const;

  int64_t total_;
  std::string label_;
  bool interactive_;
  std::FILE* out_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
  int last_decile_ = -1;
  bool finished_ = false;
};

namespace progress_detail {

inline std::string FormatDuration(double s) {
  char buf[32];
  if (s < 60)
    std::snprintf(buf, sizeof buf, "%.0f s", s);
  else if (s < 3600)
    std::snprintf(buf, sizeof buf, "%d min %02d s", static_cast<int>(s / 60), static_cast<int>(s) % 60);
  else
    std::snprintf(buf, sizeof buf, "%d h %02d min", static_cast<int>(s / 3600), static_cast<int>(s / 60) % 60);
  return buf;
}

}  // namespace progress_detail

inline Progress::Progress(int64_t total, std::string label, bool interactive, std::FILE* out)
    : total_(std::max<int64_t>(total, 0)),
      label_(std::move(label)),
      interactive_(interactive),
      out_(out),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

inline bool Progress::StderrIsTerminal() {
  const char* term = std::getenv("TERM");
  return ::isatty(STDERR_FILENO) == 1 && !(term && std::strcmp(term, "dumb") == 0);
}

inline std::string Progress::Line(int64_t done, const std::string& detail, bool bar) const {
  const double fraction = total_ > 0 ? std::clamp(static_cast<double>(done) / total_, 0.0, 1.0) : 1.0;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::string s;
  if (bar) {
    const int width = 30, filled = static_cast<int>(fraction * width);
    s = "[" + std::string(filled, '#') + std::string(width - filled, '-') + "] ";
  }
  char buf[96];
  std::snprintf(buf, sizeof buf, "%3.0f%% %lld/%lld %s", 100 * fraction, static_cast<long long>(done),
                static_cast<long long>(total_), label_.c_str());
  s += buf;
  if (!detail.empty()) s += ", " + detail;
  if (done > 0 && done < total_ && elapsed > 0.5)
    s += ", about " + progress_detail::FormatDuration(elapsed * (1 - fraction) / fraction) + " left";
  else if (done >= total_)
    s += ", " + progress_detail::FormatDuration(elapsed);
  return s;
}

inline void Progress::Update(int64_t done, const std::string& detail) {
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_print_).count();
  if (interactive_) {
    if (since < 0.1 && done < total_) return;
    std::fprintf(out_, "\r%s\033[K", Line(done, detail, true).c_str());
    std::fflush(out_);
    last_print_ = now;
    return;
  }
  const int decile = total_ > 0 ? static_cast<int>(10 * done / total_) : 10;
  if (decile > last_decile_ || since >= 30) {
    std::fprintf(out_, "%s\n", Line(done, detail, false).c_str());
    std::fflush(out_);
    last_decile_ = decile;
    last_print_ = now;
  }
}

inline void Progress::Finish(int64_t done, const std::string& detail) {
  if (finished_) return;
  finished_ = true;
  if (interactive_) {
    std::fprintf(out_, "\r%s\033[K\n", Line(done, detail, true).c_str());
  } else if (last_decile_ < 10 || done < total_) {
    std::fprintf(out_, "%s\n", Line(done, detail, false).c_str());
  }
  std::fflush(out_);
}

// A progress callback for a long read reporting (bytes done, bytes in all),
// such as data_io::NiftiReadOptions::progress: a bar in MiB on a terminal for
// reads of at least min_bytes, nothing otherwise (logs and pipes stay clean).
// The bar is finished when the read reports its last byte. Nothing with
// --quiet or --log-json (log.h).
inline std::function<void(uint64_t, uint64_t)> TerminalByteProgress(std::string label,
                                                                    uint64_t min_bytes = uint64_t(32) << 20) {
  if (!Console().ShowsProgress() || !Progress::StderrIsTerminal()) return {};
  auto bar = std::make_shared<std::unique_ptr<Progress>>();
  return [bar, label = std::move(label), min_bytes](uint64_t done, uint64_t total) {
    if (total < min_bytes) return;
    constexpr double kMiB = 1024.0 * 1024.0;
    const auto mib = [&](uint64_t b) { return static_cast<int64_t>(std::ceil(static_cast<double>(b) / kMiB)); };
    if (!*bar) *bar = std::make_unique<Progress>(mib(total), "MiB " + label, /*interactive=*/true);
    if (done >= total) (*bar)->Finish(mib(done));
    else (*bar)->Update(mib(done));
  };
}

}  // namespace respira::apps
