#include "respira/pipeline/cohort.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"

namespace respira::pipeline {

namespace fs = std::filesystem;
using data_io::IoError;
using Json = nlohmann::json;

namespace {

std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

std::vector<std::string> SplitCommas(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream s(line);
  std::string cell;
  while (std::getline(s, cell, ',')) cells.push_back(Trim(cell));
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

// Why `id` cannot name a subject's directory, or "" if it can.
std::string IdProblem(const std::string& id) {
  if (id.empty()) return "empty id";
  if (id.size() > 64) return "id longer than 64 characters";
  if (id == "report" || id == "logs")
    return "id '" + id + "' is reserved (DIR/" + id + "/ is the cohort's own)";
  if (!std::isalnum(static_cast<unsigned char>(id[0])))
    return "id '" + id + "' must start with a letter or digit";
  for (char c : id)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != '-')
      return "id '" + id + "' may hold only letters, digits, '.', '_' and '-' (it names a directory)";
  return "";
}

// A path written into tasks.tsv and the Slurm script: one line, no tabs.
bool PrintablePath(const std::string& p) {
  return !p.empty() && p.find_first_of("\t\n\r") == std::string::npos;
}

// POSIX shell single quoting.
std::string ShellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string Absolute(const std::string& p) {
  std::error_code ec;
  const fs::path a = fs::absolute(p, ec);
  return (ec ? fs::path(p) : a).lexically_normal().string();
}

std::string SubjectDir(const std::string& out_dir, const std::string& id) {
  return (fs::path(out_dir) / id).string();
}
std::string LogPath(const std::string& out_dir, const std::string& id) {
  return (fs::path(out_dir) / "logs" / (id + ".log")).string();
}

// The last line of a subject's log that says "error", else its last non-empty
// line: the reason a failure is reported with.
std::string FailureReason(const std::string& log) {
  std::ifstream in(log);
  std::string line, last, last_error;
  while (std::getline(in, line)) {
    line = Trim(line);
    if (line.empty()) continue;
    last = line;
    std::string lower = line;
    std::transform(lower.begin(), lower.end(), lower.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    if (lower.find("error") != std::string::npos) last_error = line;
  }
  return !last_error.empty() ? last_error : last;
}

// Runs argv (no shell), its stdout and stderr appended to `log`; returns the
// exit code, or -1 if it could not be started or did not exit normally.
int RunProgram(const std::vector<std::string>& argv, const std::string& log) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      ::dup2(fd, STDOUT_FILENO);
      ::dup2(fd, STDERR_FILENO);
      ::close(fd);
    }
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct JoblogRow {
  int exit_code = -1;
  double runtime_s = 0;
};

// GNU parallel's --joblog: a header, then Seq Host Starttime JobRuntime Send
// Receive Exitval Signal Command, tab-separated; Seq is the 1-based input line.
std::map<int, JoblogRow> ReadJoblog(const std::string& path) {
  std::map<int, JoblogRow> rows;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, '\t')) cells.push_back(cell);
    if (cells.size() < 8) continue;
    JoblogRow r;
    try {
      r.runtime_s = std::stod(cells[3]);
      const int exit_value = std::stoi(cells[6]), signal = std::stoi(cells[7]);
      r.exit_code = signal != 0 ? -1 : exit_value;
      rows[std::stoi(cells[0])] = r;
    } catch (const std::exception&) {
      continue;  // a torn line of a killed parallel: that subject counts as not run
    }
  }
  return rows;
}

Json SubjectJson(const CohortSubject& s, const std::string& out_dir) {
  return {{"id", s.id},
          {"config", s.config},
          {"dir", SubjectDir(out_dir, s.id)},
          {"log", LogPath(out_dir, s.id)}};
}

void WriteCohortJson(const CohortPlan& plan, const std::string& out_dir, const std::string& scheduler,
                     const Json& subjects) {
  const Json j = {{"format", "respira-cohort"},
                  {"version", 1},
                  {"file", plan.file},
                  {"scheduler", scheduler},
                  {"subjects", subjects}};
  data_io::WriteFileAtomically((fs::path(out_dir) / "cohort.json").string(), j.dump(2) + "\n");
}

void Validate(const CohortPlan& plan) {
  std::string error;
  if (!plan.IsValid(&error)) throw IoError(plan.file.empty() ? "cohort" : plan.file, "", error);
}

}  // namespace

bool CohortPlan::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (subjects.empty()) return fail("no subjects");
  if (command.empty() || command[0].empty()) return fail("no command to run for each subject");
  std::set<std::string> ids;
  for (const CohortSubject& s : subjects) {
    const std::string p = IdProblem(s.id);
    if (!p.empty()) return fail(p);
    if (!ids.insert(s.id).second) return fail("duplicate id '" + s.id + "'");
    if (!PrintablePath(s.config))
      return fail("subject " + s.id + ": config path empty or with a tab or newline");
  }
  for (const std::string& a : extra_arguments)
    if (a.find_first_of("\n\r") != std::string::npos) return fail("an extra argument holds a newline");
  return true;
}

bool CohortRunOptions::IsValid(std::string* error) const {
  if (jobs < 1 || jobs > 4096) {
    if (error) *error = "jobs must be in [1, 4096], got " + std::to_string(jobs);
    return false;
  }
  return true;
}

bool SlurmOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  // [D-]HH:MM:SS or MM:SS or minutes, as sbatch --time takes them.
  if (time.empty() || time.find_first_not_of("0123456789:-") != std::string::npos)
    return fail("time must look like HH:MM:SS or D-HH:MM:SS, got '" + time + "'");
  if (cpus_per_task < 1 || cpus_per_task > 1024) return fail("cpus_per_task must be in [1, 1024]");
  auto plain = [](const std::string& s) {
    return std::all_of(s.begin(), s.end(), [](unsigned char c) {
      return std::isalnum(c) || c == '_' || c == '-' || c == '.' || c == ',';
    });
  };
  if (!plain(memory) || !plain(partition) || job_name.empty() || !plain(job_name))
    return fail("memory, partition and job_name may hold only letters, digits, '_', '-', '.' and ','");
  return true;
}

CohortPlan ReadCohort(const std::string& csv_path) {
  std::ifstream in(csv_path);
  if (!in) throw IoError(csv_path, "", "cannot open the cohort file");
  CohortPlan plan;
  plan.file = csv_path;
  const fs::path base = fs::path(Absolute(csv_path)).parent_path();
  std::string line;
  int line_no = 0, id_col = -1, config_col = -1;
  size_t columns = 0;
  std::map<std::string, int> seen;
  auto where = [&] { return "line " + std::to_string(line_no); };
  while (std::getline(in, line)) {
    ++line_no;
    if (line_no == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // a spreadsheet's BOM
    const std::string trimmed = Trim(line);
    if (trimmed.empty() || trimmed[0] == '#') continue;
    if (line.find('"') != std::string::npos)
      throw IoError(csv_path, where(),
                    "quoted cells are not supported (no commas or quotes in ids and paths)");
    const std::vector<std::string> cells = SplitCommas(trimmed);
    if (id_col < 0) {  // the header
      for (size_t c = 0; c < cells.size(); ++c) {
        if (cells[c] == "id" && id_col < 0)
          id_col = static_cast<int>(c);
        else if (cells[c] == "config" && config_col < 0)
          config_col = static_cast<int>(c);
        else
          throw IoError(csv_path, where() + ", column " + std::to_string(c + 1),
                        "unexpected column '" + cells[c] + "' (the header is: id,config)");
      }
      if (id_col < 0 || config_col < 0)
        throw IoError(csv_path, where(),
                      "the header must name the columns id and config, got '" + trimmed + "'");
      columns = cells.size();
      continue;
    }
    if (cells.size() != columns)
      throw IoError(csv_path, where(),
                    std::to_string(cells.size()) + " cells, the header has " + std::to_string(columns));
    CohortSubject s;
    s.id = cells[id_col];
    s.line = line_no;
    const std::string problem = IdProblem(s.id);
    if (!problem.empty()) throw IoError(csv_path, where() + ", column id", problem);
    if (const auto it = seen.find(s.id); it != seen.end())
      throw IoError(csv_path, where() + ", column id",
                    "duplicate id '" + s.id + "' (first on line " + std::to_string(it->second) + ")");
    seen[s.id] = line_no;
    const std::string config = cells[config_col];
    if (config.empty()) throw IoError(csv_path, where() + ", column config", "empty config path");
    s.config =
        (fs::path(config).is_absolute() ? fs::path(config) : base / config).lexically_normal().string();
    std::error_code ec;
    if (!fs::is_regular_file(s.config, ec))
      throw IoError(csv_path, where() + ", column config", "no such file: " + s.config);
    if (!PrintablePath(s.config)) throw IoError(csv_path, where() + ", column config", "a tab in the path");
    plan.subjects.push_back(std::move(s));
  }
  if (in.bad()) throw IoError(csv_path, where(), "read error");
  if (id_col < 0) throw IoError(csv_path, "", "empty: expected a header id,config and one row per subject");
  if (plan.subjects.empty()) throw IoError(csv_path, "", "no subjects (only a header)");
  return plan;
}

std::string SubjectFitStatus(const std::string& out_dir, const std::string& id) {
  const fs::path fit = fs::path(out_dir) / id / "fit.json";
  std::ifstream in(fit);
  if (!in) return "missing";
  const Json j = Json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || !j.contains("status") || !j["status"].is_string()) return "missing";
  return j["status"].get<std::string>();
}

std::vector<CohortSubject> PendingSubjects(const CohortPlan& plan, const std::string& out_dir) {
  std::vector<CohortSubject> pending;
  for (const CohortSubject& s : plan.subjects)
    if (SubjectFitStatus(out_dir, s.id) != "completed") pending.push_back(s);
  return pending;
}

const char* SubjectOutcomeToString(SubjectOutcome outcome) {
  switch (outcome) {
    case SubjectOutcome::kCompleted:
      return "completed";
    case SubjectOutcome::kAlreadyCompleted:
      return "already_completed";
    case SubjectOutcome::kFailed:
      return "failed";
  }
  return "unknown";
}

std::string FindProgram(const std::string& program) {
  auto executable = [](const std::string& p) {
    struct stat st;
    return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(p.c_str(), X_OK) == 0;
  };
  if (program.empty()) return "";
  if (program.find('/') != std::string::npos) return executable(program) ? Absolute(program) : "";
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "/usr/local/bin:/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const std::string candidate = (fs::path(dir.empty() ? "." : dir) / program).string();
    if (executable(candidate)) return Absolute(candidate);
  }
  return "";
}

std::string CohortRunSummary::BriefReport() const {
  std::ostringstream o;
  o << subjects.size() << " subject(s): " << completed << " completed now, " << already_completed
    << " already completed, " << failed << " failed";
  std::string names;
  for (const SubjectRun& s : subjects)
    if (s.outcome == SubjectOutcome::kFailed) names += (names.empty() ? "" : ", ") + s.id;
  if (!names.empty()) o << " (" << names << ")";
  return o.str();
}

std::string CohortRunSummary::FullReport() const {
  std::ostringstream o;
  o << BriefReport() << "\n";
  for (const SubjectRun& s : subjects) {
    o << "  " << s.id << ": " << SubjectOutcomeToString(s.outcome);
    if (s.outcome != SubjectOutcome::kAlreadyCompleted)
      o << " (exit " << s.exit_code << ", fit " << s.fit_status << ")";
    if (!s.reason.empty()) o << ": " << s.reason;
    if (s.outcome == SubjectOutcome::kFailed) o << " [log: " << s.log << "]";
    o << "\n";
  }
  return o.str();
}

CohortRunSummary RunCohortLocal(const CohortPlan& plan, const std::string& out_dir_in,
                                const CohortRunOptions& options) {
  Validate(plan);
  std::string error;
  if (!options.IsValid(&error)) throw IoError("--jobs", "", error);
  const std::string parallel = FindProgram(options.parallel_program);
  if (parallel.empty())
    throw IoError(
        options.parallel_program, "",
        "GNU parallel was not found on PATH; install it (Debian: apt-get install parallel) or run the "
        "cohort on Slurm (--slurm)");
  const std::string out_dir = Absolute(out_dir_in);
  data_io::MakeDirectories((fs::path(out_dir) / "logs").string());

  const std::vector<CohortSubject> pending = PendingSubjects(plan, out_dir);
  CohortRunSummary summary;
  std::map<std::string, JoblogRow> ran;
  if (!pending.empty()) {
    // One task per line: id, config, subject directory, log (tab-separated;
    // paths hold no tabs or newlines, checked above).
    std::string tasks;
    for (const CohortSubject& s : pending)
      tasks +=
          s.id + "\t" + s.config + "\t" + SubjectDir(out_dir, s.id) + "\t" + LogPath(out_dir, s.id) + "\n";
    const std::string tasks_path = (fs::path(out_dir) / "tasks.tsv").string();
    data_io::WriteFileAtomically(tasks_path, tasks);
    for (const CohortSubject& s : pending) {  // each log holds only this run
      std::error_code ec;
      fs::remove(LogPath(out_dir, s.id), ec);
    }
    // GNU parallel quotes the {n} replacements itself; the command's own words
    // are quoted here.
    std::string command;
    for (const std::string& w : plan.command) command += ShellQuote(w) + " ";
    command += "{2} --out {3}";
    for (const std::string& w : plan.extra_arguments) command += " " + ShellQuote(w);
    command += " > {4} 2>&1";
    summary.joblog = (fs::path(out_dir) / "joblog.tsv").string();
    std::error_code ec;
    fs::remove(summary.joblog, ec);  // the joblog of this run only (parallel appends otherwise)
    const std::vector<std::string> argv = {
        parallel,   "--will-cite",  "--jobs",   std::to_string(options.jobs),
        "--joblog", summary.joblog, "--colsep", "\t",
        command,    "::::",         tasks_path};
    const int rc = RunProgram(argv, (fs::path(out_dir) / "logs" / "parallel.log").string());
    // parallel exits with the number of failed jobs (1-100), 101 for more;
    // 255 or a signal for its own errors.
    if (rc < 0 || rc == 255)
      throw IoError(parallel, "", "GNU parallel failed (see " + out_dir + "/logs/parallel.log)");
    const std::map<int, JoblogRow> rows = ReadJoblog(summary.joblog);
    for (size_t i = 0; i < pending.size(); ++i) {
      const auto it = rows.find(static_cast<int>(i) + 1);
      ran[pending[i].id] = it != rows.end() ? it->second : JoblogRow{};
    }
  }

  Json subjects = Json::array();
  for (const CohortSubject& s : plan.subjects) {
    SubjectRun r;
    r.id = s.id;
    r.log = LogPath(out_dir, s.id);
    r.fit_status = SubjectFitStatus(out_dir, s.id);
    const auto it = ran.find(s.id);
    if (it == ran.end()) {
      r.outcome = SubjectOutcome::kAlreadyCompleted;
      ++summary.already_completed;
    } else {
      r.exit_code = it->second.exit_code;
      r.wall_time_s = it->second.runtime_s;
      if (r.exit_code == 0 && r.fit_status == "completed") {
        r.outcome = SubjectOutcome::kCompleted;
        ++summary.completed;
      } else {
        r.outcome = SubjectOutcome::kFailed;
        ++summary.failed;
        r.reason = FailureReason(r.log);
        if (r.reason.empty())
          r.reason = r.exit_code == 0 ? "exited 0 but fit.json is " + r.fit_status
                                      : "exit code " + std::to_string(r.exit_code) + ", no output";
      }
    }
    Json j = SubjectJson(s, out_dir);
    j["outcome"] = SubjectOutcomeToString(r.outcome);
    j["exit_code"] = r.exit_code;
    j["fit_status"] = r.fit_status;
    j["reason"] = r.reason;
    j["wall_time_s"] = r.wall_time_s;
    subjects.push_back(std::move(j));
    summary.subjects.push_back(std::move(r));
  }
  WriteCohortJson(plan, out_dir, "gnu-parallel", subjects);
  return summary;
}

SlurmScript WriteSlurmScript(const CohortPlan& plan, const std::string& out_dir_in,
                             const SlurmOptions& options) {
  Validate(plan);
  std::string error;
  if (!options.IsValid(&error)) throw IoError("slurm options", "", error);
  const std::string out_dir = Absolute(out_dir_in);
  if (!PrintablePath(out_dir)) throw IoError(out_dir, "", "the output directory path holds a tab or newline");
  data_io::MakeDirectories((fs::path(out_dir) / "logs").string());
  const std::vector<CohortSubject> pending = PendingSubjects(plan, out_dir);

  SlurmScript script;
  Json subjects = Json::array();
  std::set<std::string> queued;
  for (const CohortSubject& s : pending) {
    script.ids.push_back(s.id);
    queued.insert(s.id);
  }
  for (const CohortSubject& s : plan.subjects) {
    Json j = SubjectJson(s, out_dir);
    j["outcome"] = queued.count(s.id) ? "queued" : "already_completed";
    j["fit_status"] = SubjectFitStatus(out_dir, s.id);
    subjects.push_back(std::move(j));
  }
  WriteCohortJson(plan, out_dir, "slurm", subjects);
  if (pending.empty()) return script;

  std::ostringstream o;
  o << "#!/bin/bash\n"
    << "# A respira cohort: one Slurm array task per subject, each a plain `respira fit`.\n"
    << "# Written by respira fit --cohort " << (plan.file.empty() ? "" : plan.file)
    << " --slurm; submit with\n"
    << "#   sbatch " << ShellQuote((fs::path(out_dir) / "cohort.sbatch").string()) << "\n"
    << "# Rerunning that command rewrites this file for the subjects not yet completed.\n"
    << "#SBATCH --job-name=" << options.job_name << "\n"
    << "#SBATCH --array=0-" << pending.size() - 1 << "\n"
    << "#SBATCH --time=" << options.time << "\n"
    << "#SBATCH --cpus-per-task=" << options.cpus_per_task << "\n"
    << "#SBATCH --ntasks=1\n";
  if (!options.memory.empty()) o << "#SBATCH --mem=" << options.memory << "\n";
  if (!options.partition.empty()) o << "#SBATCH --partition=" << options.partition << "\n";
  // sbatch does not expand variables in #SBATCH lines, only its own %A (job) and %a (task).
  o << "#SBATCH --output=" << (fs::path(out_dir) / "logs" / "slurm-%A_%a.log").string() << "\n"
    << "set -euo pipefail\n"
    << "ids=(";
  for (const CohortSubject& s : pending) o << " " << ShellQuote(s.id);
  o << " )\nconfigs=(";
  for (const CohortSubject& s : pending) o << " " << ShellQuote(s.config);
  o << " )\n"
    << "task=${SLURM_ARRAY_TASK_ID:?run this script with sbatch (a job array task)}\n"
    << "id=${ids[$task]}\n"
    << "export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-" << options.cpus_per_task << "}\n"
    << "echo \"respira cohort task $task: subject $id on $(hostname)\"\n"
    << "exec";
  for (const std::string& w : plan.command) o << " " << ShellQuote(w);
  o << " \"${configs[$task]}\" --out " << ShellQuote(out_dir) << "/\"$id\"";
  for (const std::string& w : plan.extra_arguments) o << " " << ShellQuote(w);
  o << "\n";
  script.path = (fs::path(out_dir) / "cohort.sbatch").string();
  data_io::WriteFileAtomically(script.path, o.str());
  ::chmod(script.path.c_str(), 0755);
  script.submit_command = "sbatch " + ShellQuote(script.path);
  return script;
}

}  // namespace respira::pipeline
