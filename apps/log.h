#pragma once
// The one place where `respira` commands write to the console. Every command
// takes --quiet and --log-json (AddLogOptions adds them to every sub-command),
// and prints only through Console() (or the printf-style Info / Warning /
// Summary below), so the three modes hold for all of them:
//
//   text (default)  what a user reads: progress on stderr (a bar on a
//                   terminal), information and the final summary on stdout,
//                   warnings on stderr ("respira: warning: ...");
//   --quiet         no progress and no information: only the final summary on
//                   stdout, and warnings and errors on stderr (a batch log
//                   keeps what needs attention);
//   --log-json      one JSON object per line on stdout and nothing else there:
//                     {"event":"stage","stage":"simulate","message":"..."}
//                     {"event":"progress","stage":"simulate","fraction":0.5,"message":"t = 0.5 s"}
//                     {"event":"warning","stage":"simulate","message":"..."}
//                     {"event":"summary","stage":"simulate","status":"ok"|"error","exit_code":0,
//                      "message":"<the text summary>", ...command-specific fields}
//                   The summary is always the last line, exactly one per run
//                   (main() writes it, also when the command failed; errors
//                   then go to stderr as well, as in the other modes).
//
// "stage" is the command ("simulate", "phantom trunk", set once the command line
// is parsed) unless a command names its own stages (set_stage).
//
// Console() is the process's one logger: console output is process-wide by
// nature (one stdout), and threading a logger through every command's helpers
// would change every signature for no gain. Library code never prints; it
// reports through callbacks, which the commands turn into these calls.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

namespace respira::apps {

enum class LogMode { kText, kQuiet, kJson };

class Log {
 public:
  explicit Log(std::FILE* out = stdout, std::FILE* err = stderr) : out_(out), err_(err) {}

  LogMode mode() const { return mode_; }
  void set_mode(LogMode mode) { mode_ = mode; }
  const std::string& stage() const { return stage_; }
  void set_stage(std::string stage) { stage_ = std::move(stage); }

  // Information while the command runs (text: stdout; quiet: dropped; JSON: a
  // "stage" event). A trailing newline is the caller's (text is written as is).
  void Info(const std::string& text);
  // A warning (text, quiet: "respira: warning: TEXT" on stderr; JSON: a
  // "warning" event).
  void Warning(const std::string& text);
  // Part of the final summary (text, quiet: stdout; JSON: collected into the
  // summary event's "message").
  void Summary(const std::string& text);
  // A machine-readable field of the JSON summary event (ignored otherwise).
  void SummaryField(const std::string& key, nlohmann::json value);
  // JSON only: a "progress" event (fraction in [0, 1]). Text progress is
  // StageProgress's (or the caller's own) and is drawn only if ShowsProgress().
  void ProgressEvent(double fraction, const std::string& message);
  bool ShowsProgress() const { return mode_ == LogMode::kText; }
  // Ends the run. JSON: writes the one summary event (status "ok" for exit
  // code 0, else "error" with `error` when given). Other modes: nothing.
  void Finish(int exit_code, const std::string& error = "");

 private:
  void Event(const char* event, nlohmann::json fields);

  std::FILE* out_;
  std::FILE* err_;
  LogMode mode_ = LogMode::kText;
  std::string stage_ = "respira";
  std::string summary_text_;
  nlohmann::json summary_fields_ = nlohmann::json::object();
  bool finished_ = false;
};

// The process's logger (see above).
Log& Console();

// printf-style shorthands for Console().Info / Warning / Summary.
void Info(const char* format, ...) __attribute__((format(printf, 1, 2)));
void Warning(const char* format, ...) __attribute__((format(printf, 1, 2)));
void Summary(const char* format, ...) __attribute__((format(printf, 1, 2)));

// Adds --quiet and --log-json to `app` and to every sub-command under it (call
// it after all commands are added). A command that declares them itself keeps
// its own.
void AddLogOptions(CLI::App& app);
// After parsing: Console()'s stage becomes the command chosen ("simulate",
// "phantom trunk").
void SetStageFromCommandLine(CLI::App& app);

class Progress;

// Progress of `total` work units (steps) in the console's mode: apps::Progress
// on stderr in text mode, a "progress" event at every 10% and at least every
// 30 s in JSON mode, nothing when quiet.
class StageProgress {
 public:
  StageProgress(int64_t total, std::string label);
  ~StageProgress();
  void Update(int64_t done, const std::string& detail = "");
  void Finish(int64_t done, const std::string& detail = "");

 private:
  void Json(int64_t done, const std::string& detail, bool force);

  int64_t total_;
  std::unique_ptr<Progress> text_;
  int last_decile_ = -1;
  std::chrono::steady_clock::time_point last_event_;
};

}  // namespace respira::apps
