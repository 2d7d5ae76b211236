#pragma once
// Cohorts: many `respira fit` runs, one per subject, through an existing
// scheduler rather than a loop of respira's own (issue 11, section 4).
//
//   CohortPlan plan = ReadCohort("subjects.csv");          // id,config per row
//   plan.command = {"/usr/bin/respira", "fit"};
//   CohortRunOptions options;  options.jobs = 2;
//   CohortRunSummary s = RunCohortLocal(plan, "out/cohort", options);  // GNU parallel
//   std::cout << s.BriefReport();
//   // or, on a cluster: a Slurm job array, one task per subject
//   SlurmScript script = WriteSlurmScript(plan, "out/cohort", SlurmOptions{});
//
// Each subject's fit writes DIR/<id>/ (its own run directory, FIT_CONTRACT.md)
// and its console output goes to DIR/logs/<id>.log. A subject that fails does
// not stop the others. Running the cohort again reruns only the subjects whose
// DIR/<id>/fit.json is missing or not "completed"; each of those fits resumes
// itself from its first unfinished stage. DIR/cohort.json lists the subjects
// and the outcome of the last run (respira report --cohort reads it).
#include <string>
#include <vector>

namespace respira::pipeline {

// One subject of a cohort: a row of the cohort CSV.
struct CohortSubject {
  std::string id;      // [A-Za-z0-9][A-Za-z0-9._-]*, at most 64 characters: a directory name
  std::string config;  // the subject's fit configuration, absolute (CSV paths are relative to the CSV)
  int line = 0;        // its line in the CSV (1-based), for messages
};

struct CohortPlan {
  std::string file;  // the CSV it was read from ("" when built in code)
  std::vector<CohortSubject> subjects;
  // The program and leading arguments run for each subject, followed by
  // `CONFIG --out DIR/<id>` and `extra_arguments`. The command line sets it to
  // {<this respira>, "fit"}; tests use a stand-in script.
  std::vector<std::string> command;
  std::vector<std::string> extra_arguments;  // e.g. {"--quiet"}

  bool IsValid(std::string* error) const;
};

// Reads a cohort CSV: a header naming the columns `id` and `config` (in any
// order, no others), then one row per subject. Blank lines and lines starting
// with '#' are skipped; cells are trimmed of spaces; no quoting (a comma in a
// path is refused). Throws data_io::IoError naming the file and line for a
// missing or unreadable file, a bad header, a wrong number of cells, a bad or
// duplicate id, a config that does not exist, or no subjects at all.
CohortPlan ReadCohort(const std::string& csv_path);

// What DIR/<id>/fit.json says: "completed", "incomplete", "failed", or
// "missing" (no fit.json, or one that cannot be read).
std::string SubjectFitStatus(const std::string& out_dir, const std::string& id);

// The subjects to run: those whose fit status is not "completed".
std::vector<CohortSubject> PendingSubjects(const CohortPlan& plan, const std::string& out_dir);

struct CohortRunOptions {
  int jobs = 1;                               // subjects run at once (GNU parallel --jobs)
  std::string parallel_program = "parallel";  // looked up on PATH unless it contains a '/'

  bool IsValid(std::string* error) const;
};

enum class SubjectOutcome {
  kCompleted,         // ran now and its fit.json says completed
  kAlreadyCompleted,  // not run: completed by an earlier run
  kFailed,            // ran now and failed (non-zero exit, or fit.json not completed)
};
const char* SubjectOutcomeToString(SubjectOutcome outcome);

struct SubjectRun {
  std::string id;
  SubjectOutcome outcome = SubjectOutcome::kFailed;
  int exit_code = -1;      // -1 when not run (or killed by a signal)
  std::string fit_status;  // SubjectFitStatus after the run
  std::string log;         // DIR/logs/<id>.log
  std::string reason;      // for a failure: the last error line of its log, or why
  double wall_time_s = 0;  // from GNU parallel's joblog
};

struct CohortRunSummary {
  std::vector<SubjectRun> subjects;  // in the plan's order
  int completed = 0, already_completed = 0, failed = 0;
  std::string joblog;  // DIR/joblog.tsv of this run ("" if nothing ran)

  // "3 subjects: 1 completed now, 1 already completed, 1 failed (S03: ...)".
  std::string BriefReport() const;
  // One line per subject.
  std::string FullReport() const;
  bool IsSolutionUsable() const { return failed == 0; }
};

// Runs the pending subjects through GNU parallel:
//   parallel --will-cite --jobs N --joblog DIR/joblog.tsv --colsep '\t'
//            COMMAND {2} --out {3} EXTRA > {4} 2>&1 :::: DIR/tasks.tsv
// and writes DIR/cohort.json. Throws data_io::IoError when GNU parallel is not
// found ("install it: apt-get install parallel"), for an invalid plan or
// options, or when DIR cannot be written; a subject's failure is not an
// exception but its outcome.
CohortRunSummary RunCohortLocal(const CohortPlan& plan, const std::string& out_dir,
                                const CohortRunOptions& options);

struct SlurmOptions {
  std::string time = "04:00:00";  // --time per task (HH:MM:SS or D-HH:MM:SS)
  int cpus_per_task = 2;          // --cpus-per-task (also OMP_NUM_THREADS)
  std::string memory;             // --mem, e.g. "8G"; "" leaves Slurm's default
  std::string partition;          // --partition; "" leaves Slurm's default
  std::string job_name = "respira-cohort";

  bool IsValid(std::string* error) const;
};

struct SlurmScript {
  std::string path;              // DIR/cohort.sbatch ("" when nothing is pending)
  std::vector<std::string> ids;  // the subjects of the array, task i = ids[i]
  std::string submit_command;    // "sbatch DIR/cohort.sbatch"
};

// Writes DIR/cohort.sbatch: a job array (#SBATCH --array=0-(n-1)) over the
// pending subjects, with --time, --cpus-per-task, --output DIR/logs/<job>_<task>.log
// per task, and each task a plain `COMMAND CONFIG --out DIR/<id> EXTRA`. Also
// writes DIR/cohort.json. Nothing is written (path "") when every subject is
// completed. Does not submit it.
SlurmScript WriteSlurmScript(const CohortPlan& plan, const std::string& out_dir, const SlurmOptions& options);

// The path of `program` found on PATH ("" if none): a name with a '/' is
// checked as is.
std::string FindProgram(const std::string& program);

}  // namespace respira::pipeline
