// The cohort options of `respira fit` (cohort.h): GNU parallel on a
// workstation, a Slurm job array on a cluster (pipeline/cohort.h).
#include "commands/cohort.h"

#include <sys/wait.h>
#include <unistd.h>

#include <climits>
#include <cstdio>

#include "exit_codes.h"
#include "log.h"
#include "respira/data_io/error.h"
#include "respira/pipeline/cohort.h"

namespace respira::apps {

namespace {

// This program, so that every subject runs the same respira as the cohort.
std::string ThisProgram() {
  char buf[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0)
    throw data_io::IoError("/proc/self/exe", "", "cannot find the respira program to run per subject");
  return std::string(buf, static_cast<size_t>(n));
}

// Runs `command` through the shell, its output (stdout and stderr) in *output.
int Capture(const std::string& command, std::string* output) {
  FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) output->append(buf, n);
  const int status = ::pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

std::shared_ptr<CohortArgs> AddCohortOptions(CLI::App* fit) {
  auto a = std::make_shared<CohortArgs>();
  fit->add_option(
      "--cohort", a->csv,
      "Fit a cohort: a CSV with columns id,config (one row per subject; configs relative to the CSV). "
      "Each subject is a plain `respira fit CONFIG --out DIR/<id>`; its output goes to DIR/logs/<id>.log. "
      "A rerun fits only the subjects whose DIR/<id>/fit.json is not completed");
  fit->add_option("--jobs", a->jobs, "With --cohort: subjects fitted at once (GNU parallel --jobs)")
      ->capture_default_str();
  fit->add_flag(
      "--slurm", a->slurm,
      "With --cohort: write DIR/cohort.sbatch, a Slurm job array (one task per subject), and submit it "
      "with sbatch if it is on PATH");
  fit->add_option("--slurm-time", a->slurm_time, "With --slurm: time limit per task (sbatch --time)")
      ->capture_default_str();
  fit->add_option("--slurm-cpus", a->slurm_cpus, "With --slurm: CPUs per task (sbatch --cpus-per-task)")
      ->capture_default_str();
  fit->add_option("--slurm-mem", a->slurm_mem, "With --slurm: memory per task, e.g. 8G (sbatch --mem)");
  fit->add_option("--slurm-partition", a->slurm_partition,
                  "With --slurm: the partition (sbatch --partition)");
  fit->add_flag("--no-submit", a->no_submit, "With --slurm: write the script only; print the sbatch command");
  return a;
}

bool CohortRequested(const CohortArgs& args) { return !args.csv.empty(); }

int RunCohort(const CohortArgs& a, const std::string& out_dir) {
  if (out_dir.empty()) throw data_io::IoError("--out", "", "a cohort needs an output directory");
  pipeline::CohortPlan plan = pipeline::ReadCohort(a.csv);
  plan.command = {ThisProgram(), "fit"};
  plan.extra_arguments = {"--quiet"};  // each subject's log: its summary, warnings and errors
  const size_t pending = pipeline::PendingSubjects(plan, out_dir).size();
  Info("cohort %s: %zu subject(s), %zu to fit (the others are completed)\n", a.csv.c_str(),
       plan.subjects.size(), pending);

  if (a.slurm) {
    pipeline::SlurmOptions options;
    options.time = a.slurm_time;
    options.cpus_per_task = a.slurm_cpus;
    options.memory = a.slurm_mem;
    options.partition = a.slurm_partition;
    const pipeline::SlurmScript script = pipeline::WriteSlurmScript(plan, out_dir, options);
    Console().SummaryField("subjects", plan.subjects.size());
    Console().SummaryField("pending", script.ids.size());
    if (script.path.empty()) {
      Summary("every subject of %s is completed in %s: nothing to submit\n", a.csv.c_str(), out_dir.c_str());
      return kExitSuccess;
    }
    Console().SummaryField("script", script.path);
    Summary("wrote %s: a Slurm job array of %zu task(s)\n", script.path.c_str(), script.ids.size());
    if (a.no_submit || pipeline::FindProgram("sbatch").empty()) {
      Summary("%s; submit it with:\n  %s\n",
              a.no_submit ? "not submitted (--no-submit)" : "sbatch is not on PATH",
              script.submit_command.c_str());
      return kExitSuccess;
    }
    std::string output;
    const int rc = Capture(script.submit_command, &output);
    if (rc != 0) throw data_io::IoError("sbatch", "", "submitting " + script.path + " failed: " + output);
    Summary("%s", output.c_str());  // "Submitted batch job N"
    Summary(
        "when the array is done: respira report --cohort %s; resubmit with the same command to refit the "
        "failed or incomplete subjects\n",
        out_dir.c_str());
    return kExitSuccess;
  }

  pipeline::CohortRunOptions options;
  options.jobs = a.jobs;
  if (pending > 0)
    Info("fitting %zu subject(s) with GNU parallel, %d at a time; logs in %s/logs/\n", pending, a.jobs,
         out_dir.c_str());
  const pipeline::CohortRunSummary s = pipeline::RunCohortLocal(plan, out_dir, options);
  Console().SummaryField("completed", s.completed);
  Console().SummaryField("already_completed", s.already_completed);
  Console().SummaryField("failed", s.failed);
  Summary("%s", s.FullReport().c_str());
  Summary("cohort table: respira report --cohort %s\n", out_dir.c_str());
  if (!s.IsSolutionUsable()) {
    Summary("rerun the same command to refit only the failed subject(s)\n");
    return kExitFitPoor;
  }
  return kExitSuccess;
}

}  // namespace respira::apps
