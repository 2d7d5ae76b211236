#pragma once
// `respira fit --cohort SUBJECTS.csv --out DIR [--jobs N] [--slurm ...]`: the
// command-line side of pipeline/cohort.h. fit.cpp owns the `fit` command and
// calls these:
//
//   auto cohort = AddCohortOptions(cmd);              // when adding the options
//   ...
//   if (CohortRequested(*cohort)) return RunCohort(*cohort, out_dir);   // in the runner
//
// (fit's positional CONFIG must then be optional: one of CONFIG or --cohort.)
#include <CLI/CLI.hpp>
#include <memory>
#include <string>

namespace respira::apps {

struct CohortArgs {
  std::string csv;  // --cohort
  int jobs = 1;     // --jobs
  bool slurm = false;
  std::string slurm_time = "04:00:00";
  int slurm_cpus = 2;
  std::string slurm_mem, slurm_partition;
  bool no_submit = false;
};

// Adds --cohort, --jobs, --slurm, --slurm-time, --slurm-cpus, --slurm-mem,
// --slurm-partition and --no-submit to `fit`.
std::shared_ptr<CohortArgs> AddCohortOptions(CLI::App* fit);

bool CohortRequested(const CohortArgs& args);

// Runs (GNU parallel) or writes and submits (Slurm) the cohort into out_dir.
// Exit codes: 0 every subject completed (or the array was submitted / written);
// 2 bad input (the CSV, a missing GNU parallel); 4 some subject failed (see
// DIR/cohort.json and DIR/logs/<id>.log; a rerun runs only those).
int RunCohort(const CohortArgs& args, const std::string& out_dir);

}  // namespace respira::apps
