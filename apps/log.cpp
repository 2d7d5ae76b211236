#include "log.h"

#include <cstdarg>
#include <vector>

#include "progress.h"

namespace respira::apps {

namespace {

std::string VFormat(const char* format, va_list args) {
  va_list copy;
  va_copy(copy, args);
  const int n = std::vsnprintf(nullptr, 0, format, copy);
  va_end(copy);
  if (n <= 0) return "";
  std::string s(static_cast<size_t>(n) + 1, '\0');
  std::vsnprintf(s.data(), s.size(), format, args);
  s.resize(static_cast<size_t>(n));
  return s;
}

// A JSON message is one line of text: the trailing newline of a printf-style
// call is the text layout's, not part of the message.
std::string Trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  return s;
}

void SetMode(LogMode mode, const char* flag) {
  Log& log = Console();
  if (log.mode() != LogMode::kText && log.mode() != mode)
    throw CLI::ValidationError(flag, "--quiet and --log-json exclude each other");
  log.set_mode(mode);
}

void AddTo(CLI::App* app) {
  // A command that declares the flags itself keeps its own (and its sub-commands get none from here).
  if (app->get_option_no_throw("--quiet") || app->get_option_no_throw("--log-json")) return;
  app->add_flag_callback(
      "--quiet", [] { SetMode(LogMode::kQuiet, "--quiet"); },
      "No progress or information: only the final summary (stdout), warnings and errors (stderr)");
  app->add_flag_callback(
      "--log-json", [] { SetMode(LogMode::kJson, "--log-json"); },
      "One JSON object per line on stdout: {\"event\": stage|progress|warning|summary, \"stage\", "
      "\"message\", ...}");
  for (CLI::App* sub : app->get_subcommands({})) {
    AddTo(sub);
  }
}

}  // namespace

Log& Console() {
  static Log log;
  return log;
}

void Log::Event(const char* event, nlohmann::json fields) {
  // event and stage first, for people reading the log; then the fields.
  nlohmann::ordered_json j;
  j["event"] = event;
  j["stage"] = stage_;
  for (auto it = fields.begin(); it != fields.end(); ++it) j[it.key()] = it.value();
  // One object per line even for invalid UTF-8 in a message (a file name):
  // replaced, never an exception halfway through a run.
  const std::string line = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  std::fprintf(out_, "%s\n", line.c_str());
  std::fflush(out_);
}

void Log::Info(const std::string& text) {
  if (mode_ == LogMode::kQuiet) return;
  if (mode_ == LogMode::kJson) return Event("stage", {{"message", Trimmed(text)}});
  std::fputs(text.c_str(), out_);
  std::fflush(out_);
}

void Log::Warning(const std::string& text) {
  if (mode_ == LogMode::kJson) return Event("warning", {{"message", Trimmed(text)}});
  std::fprintf(err_, "respira: warning: %s\n", Trimmed(text).c_str());
  std::fflush(err_);
}

void Log::Summary(const std::string& text) {
  if (mode_ == LogMode::kJson) {
    summary_text_ += text;
    return;
  }
  std::fputs(text.c_str(), out_);
  std::fflush(out_);
}

void Log::SummaryField(const std::string& key, nlohmann::json value) {
  summary_fields_[key] = std::move(value);
}

void Log::ProgressEvent(double fraction, const std::string& message) {
  if (mode_ != LogMode::kJson) return;
  Event("progress", {{"fraction", fraction}, {"message", Trimmed(message)}});
}

void Log::Finish(int exit_code, const std::string& error) {
  if (mode_ != LogMode::kJson || finished_) return;
  finished_ = true;
  nlohmann::json fields = summary_fields_;
  fields["status"] = exit_code == 0 ? "ok" : "error";
  fields["exit_code"] = exit_code;
  fields["message"] = Trimmed(summary_text_);
  if (!error.empty()) fields["error"] = error;
  Event("summary", std::move(fields));
}

void Info(const char* format, ...) {
  va_list args;
  va_start(args, format);
  const std::string s = VFormat(format, args);
  va_end(args);
  Console().Info(s);
}

void Warning(const char* format, ...) {
  va_list args;
  va_start(args, format);
  const std::string s = VFormat(format, args);
  va_end(args);
  Console().Warning(s);
}

void Summary(const char* format, ...) {
  va_list args;
  va_start(args, format);
  const std::string s = VFormat(format, args);
  va_end(args);
  Console().Summary(s);
}

void AddLogOptions(CLI::App& app) { AddTo(&app); }

void SetStageFromCommandLine(CLI::App& app) {
  // The chosen commands, outermost first: "phantom trunk". (Not a preparse
  // callback: a command may use its own, and CLI11 keeps one per command.)
  std::string stage;
  for (CLI::App* a = &app; !a->get_subcommands().empty();) {
    a = a->get_subcommands().front();
    stage += (stage.empty() ? "" : " ") + a->get_name();
  }
  if (!stage.empty()) Console().set_stage(stage);
}

StageProgress::StageProgress(int64_t total, std::string label)
    : total_(total), last_event_(std::chrono::steady_clock::now()) {
  if (Console().ShowsProgress())
    text_ = std::make_unique<Progress>(total, std::move(label), Progress::StderrIsTerminal());
}

StageProgress::~StageProgress() = default;

void StageProgress::Json(int64_t done, const std::string& detail, bool force) {
  if (Console().mode() != LogMode::kJson) return;
  const double fraction = total_ > 0 ? std::clamp(static_cast<double>(done) / total_, 0.0, 1.0) : 1.0;
  const int decile = static_cast<int>(10 * fraction);
  const auto now = std::chrono::steady_clock::now();
  if (!force && decile <= last_decile_ && now - last_event_ < std::chrono::seconds(30)) return;
  last_decile_ = decile;
  last_event_ = now;
  Console().ProgressEvent(fraction, detail);
}

void StageProgress::Update(int64_t done, const std::string& detail) {
  if (text_) text_->Update(done, detail);
  Json(done, detail, false);
}

void StageProgress::Finish(int64_t done, const std::string& detail) {
  if (text_) text_->Finish(done, detail);
  if (last_decile_ < 10 || done < total_) Json(done, detail, true);
}

}  // namespace respira::apps
