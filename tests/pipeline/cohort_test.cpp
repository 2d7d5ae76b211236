// Cohorts (pipeline/cohort.h): the CSV reader's errors, a three-subject cohort
// run with GNU parallel (one subject made to fail, then rerun alone), and the
// Slurm job array script (bash -n, its #SBATCH lines, one task run by hand).
// The fits are a stand-in script that writes fit.json the way `respira fit`
// does, so the scheduling is tested apart from the fitting.
#include "respira/pipeline/cohort.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "respira/data_io/error.h"
#include "test_files.h"

namespace {

namespace fs = std::filesystem;
namespace pl = respira::pipeline;
using Json = nlohmann::json;
using respira::testing::ReadText;
using respira::testing::WriteText;

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream s(text);
  std::string line;
  while (std::getline(s, line))
    if (!line.empty()) lines.push_back(line);
  return lines;
}

int Shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Stands in for `respira fit CONFIG --out DIR`: records that it ran, fails
// (exit 2, fit.json "failed", an error line) for a config holding "fail".
constexpr char kStandIn[] = R"(#!/bin/sh
config="$1"
[ "$2" = "--out" ] || { echo "respira: error: expected --out, got $2" >&2; exit 2; }
dir="$3"
echo "$(basename "$dir") $4" >> "$(dirname "$dir")/runs.txt"
mkdir -p "$dir"
if grep -q fail "$config"; then
  echo "fitting $config"
  echo "respira: error: $config: /subject/markers: made to fail" >&2
  echo '{"format":"respira-fit-run","version":1,"status":"failed"}' > "$dir/fit.json"
  exit 2
fi
echo '{"format":"respira-fit-run","version":1,"status":"completed"}' > "$dir/fit.json"
)";

class Cohort : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        (fs::temp_directory_path() /
         ("respira_cohort_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
          "_" + std::to_string(::getpid())))
            .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_ + "/configs");
    WriteText(dir_ + "/fit.sh", kStandIn);
    fs::permissions(dir_ + "/fit.sh", fs::perms::owner_all);
    for (const char* id : {"S01", "S02", "S03"}) WriteText(dir_ + "/configs/" + id + ".json", "{}\n");
    WriteText(dir_ + "/configs/S02.json", "{\"fail\": true}\n");
    WriteText(dir_ + "/subjects.csv",
          "id,config\nS01,configs/S01.json\nS02,configs/S02.json\nS03,configs/S03.json\n");
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  pl::CohortPlan Plan() const {
    pl::CohortPlan plan = pl::ReadCohort(dir_ + "/subjects.csv");
    plan.command = {dir_ + "/fit.sh"};
    plan.extra_arguments = {"--quiet"};
    return plan;
  }
  // The message of the IoError ReadCohort throws for a CSV of `text`.
  std::string CsvError(const std::string& text) {
    WriteText(dir_ + "/bad.csv", text);
    try {
      pl::ReadCohort(dir_ + "/bad.csv");
    } catch (const respira::data_io::IoError& e) {
      return e.what();
    }
    return "(no error)";
  }
  std::string dir_;
};

TEST_F(Cohort, ReadsSubjectsWithConfigsRelativeToTheCsv) {
  WriteText(dir_ + "/s.csv",
        "# a study\nconfig , id\n\nconfigs/S01.json,S01\r\n" + dir_ + "/configs/S03.json,b-2.x\n");
  const pl::CohortPlan plan = pl::ReadCohort(dir_ + "/s.csv");
  ASSERT_EQ(plan.subjects.size(), 2u);
  EXPECT_EQ(plan.subjects[0].id, "S01");
  EXPECT_EQ(plan.subjects[0].config, dir_ + "/configs/S01.json");
  EXPECT_EQ(plan.subjects[0].line, 4);
  EXPECT_EQ(plan.subjects[1].id, "b-2.x");
  EXPECT_EQ(plan.subjects[1].config, dir_ + "/configs/S03.json");
}

TEST_F(Cohort, RefusesBadCsvNamingFileAndLine) {
  const std::string bad = dir_ + "/bad.csv";
  EXPECT_EQ(CsvError("id,config\nS01,configs/S01.json\nS01,configs/S03.json\n"),
            bad + ": line 3, column id: duplicate id 'S01' (first on line 2)");
  EXPECT_EQ(CsvError("id,config\nS01,configs/nope.json\n"),
            bad + ": line 2, column config: no such file: " + dir_ + "/configs/nope.json");
  EXPECT_EQ(CsvError("id,config\n../x,configs/S01.json\n"),
            bad + ": line 2, column id: id '../x' must start with a letter or digit");
  EXPECT_EQ(CsvError("id,config\nS 1,configs/S01.json\n"),
            bad +
                ": line 2, column id: id 'S 1' may hold only letters, digits, '.', '_' and '-' (it names a "
                "directory)");
  EXPECT_EQ(CsvError("id,config\nlogs,configs/S01.json\n"),
            bad + ": line 2, column id: id 'logs' is reserved (DIR/logs/ is the cohort's own)");
  EXPECT_EQ(CsvError("id,config\nS01\n"), bad + ": line 2: 1 cells, the header has 2");
  EXPECT_EQ(CsvError("id,config,age\n"),
            bad + ": line 1, column 3: unexpected column 'age' (the header is: id,config)");
  EXPECT_EQ(CsvError("subject\n"),
            bad + ": line 1, column 1: unexpected column 'subject' (the header is: id,config)");
  EXPECT_EQ(CsvError("id,config\n"), bad + ": no subjects (only a header)");
  EXPECT_EQ(CsvError(""), bad + ": empty: expected a header id,config and one row per subject");
  EXPECT_EQ(CsvError("id,config\n\"S01\",configs/S01.json\n"),
            bad + ": line 2: quoted cells are not supported (no commas or quotes in ids and paths)");
  EXPECT_THROW(pl::ReadCohort(dir_ + "/missing.csv"), respira::data_io::IoError);
}

TEST_F(Cohort, GnuParallelRunsAllAFailureStopsNoOtherAndARerunRunsOnlyIt) {
  pl::CohortRunOptions options;
  options.jobs = 2;
  const std::string out = dir_ + "/out";
  const pl::CohortRunSummary first = pl::RunCohortLocal(Plan(), out, options);
  ASSERT_EQ(first.subjects.size(), 3u);
  EXPECT_EQ(first.completed, 2);
  EXPECT_EQ(first.failed, 1);
  EXPECT_EQ(first.already_completed, 0);
  EXPECT_EQ(first.subjects[0].outcome, pl::SubjectOutcome::kCompleted);
  EXPECT_EQ(first.subjects[1].outcome, pl::SubjectOutcome::kFailed);
  EXPECT_EQ(first.subjects[1].exit_code, 2);
  EXPECT_EQ(first.subjects[1].fit_status, "failed");
  EXPECT_EQ(first.subjects[1].reason,
            "respira: error: " + dir_ + "/configs/S02.json: /subject/markers: made to fail");
  EXPECT_EQ(first.subjects[2].outcome, pl::SubjectOutcome::kCompleted);
  EXPECT_FALSE(first.IsSolutionUsable());
  EXPECT_EQ(first.BriefReport(), "3 subject(s): 2 completed now, 0 already completed, 1 failed (S02)");
  // GNU parallel's joblog: a header and one row per subject, S02's exit value 2.
  const std::vector<std::string> joblog = Lines(ReadText(out + "/joblog.tsv"));
  ASSERT_EQ(joblog.size(), 4u);
  EXPECT_EQ(joblog[0].rfind("Seq\tHost\tStarttime\tJobRuntime", 0), 0u);
  int failed_rows = 0;
  for (size_t i = 1; i < joblog.size(); ++i) {
    std::stringstream row(joblog[i]);
    std::vector<std::string> cells;
    std::string cell;
    while (std::getline(row, cell, '\t')) cells.push_back(cell);
    ASSERT_GE(cells.size(), 9u);
    failed_rows += cells[6] != "0";
    if (cells[0] == "2") {
      EXPECT_EQ(cells[6], "2");
    }
  }
  EXPECT_EQ(failed_rows, 1);
  // Each subject ran once, with the extra argument, its output in its own log.
  std::vector<std::string> runs = Lines(ReadText(out + "/runs.txt"));
  std::sort(runs.begin(), runs.end());
  EXPECT_EQ(runs, (std::vector<std::string>{"S01 --quiet", "S02 --quiet", "S03 --quiet"}));
  EXPECT_NE(ReadText(out + "/logs/S02.log").find("fitting " + dir_ + "/configs/S02.json"), std::string::npos);
  const Json cohort = Json::parse(ReadText(out + "/cohort.json"));
  EXPECT_EQ(cohort["format"], "respira-cohort");
  ASSERT_EQ(cohort["subjects"].size(), 3u);
  EXPECT_EQ(cohort["subjects"][1]["outcome"], "failed");
  EXPECT_EQ(cohort["subjects"][1]["reason"], first.subjects[1].reason);

  // Fix S02 and resubmit: only S02 runs (S01, S03 are completed).
  WriteText(dir_ + "/configs/S02.json", "{}\n");
  const pl::CohortRunSummary second = pl::RunCohortLocal(Plan(), out, options);
  EXPECT_EQ(second.completed, 1);
  EXPECT_EQ(second.already_completed, 2);
  EXPECT_EQ(second.failed, 0);
  EXPECT_EQ(second.subjects[1].outcome, pl::SubjectOutcome::kCompleted);
  EXPECT_EQ(second.subjects[0].outcome, pl::SubjectOutcome::kAlreadyCompleted);
  EXPECT_TRUE(second.IsSolutionUsable());
  const std::vector<std::string> rerun_log = Lines(ReadText(out + "/joblog.tsv"));
  ASSERT_EQ(rerun_log.size(), 2u);
  EXPECT_NE(rerun_log[1].find("/S02"), std::string::npos);
  EXPECT_EQ(Lines(ReadText(out + "/runs.txt")).size(), 4u);

  // Everything completed: a third run starts nothing.
  const pl::CohortRunSummary third = pl::RunCohortLocal(Plan(), out, options);
  EXPECT_EQ(third.already_completed, 3);
  EXPECT_EQ(third.joblog, "");
  EXPECT_EQ(Lines(ReadText(out + "/runs.txt")).size(), 4u);
}

TEST_F(Cohort, AnIncompleteFitIsRerun) {
  const std::string out = dir_ + "/out";
  WriteText(dir_ + "/configs/S02.json", "{}\n");
  for (const char* id : {"S01", "S02", "S03"})
    WriteText(out + "/" + id + "/fit.json",
          std::string("{\"status\": \"") + (id[2] == '1' ? "incomplete" : "completed") + "\"}");
  EXPECT_EQ(pl::SubjectFitStatus(out, "S01"), "incomplete");
  EXPECT_EQ(pl::SubjectFitStatus(out, "S04"), "missing");
  const pl::CohortRunSummary s = pl::RunCohortLocal(Plan(), out, pl::CohortRunOptions{});
  EXPECT_EQ(s.completed, 1);
  EXPECT_EQ(s.already_completed, 2);
  EXPECT_EQ(Lines(ReadText(out + "/runs.txt")), (std::vector<std::string>{"S01 --quiet"}));
}

TEST_F(Cohort, NoGnuParallelIsAClearError) {
  pl::CohortRunOptions options;
  options.parallel_program = "respira-no-such-parallel";
  try {
    pl::RunCohortLocal(Plan(), dir_ + "/out", options);
    FAIL() << "expected an IoError";
  } catch (const respira::data_io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("GNU parallel was not found on PATH"), std::string::npos)
        << e.what();
  }
  options = pl::CohortRunOptions{};
  options.jobs = 0;
  EXPECT_THROW(pl::RunCohortLocal(Plan(), dir_ + "/out", options), respira::data_io::IoError);
}

TEST_F(Cohort, SlurmScriptIsAJobArrayOfPlainFits) {
  const std::string out = dir_ + "/out";
  WriteText(out + "/S01/fit.json", "{\"status\": \"completed\"}");  // only S02 and S03 are pending
  pl::SlurmOptions options;
  options.time = "02:30:00";
  options.cpus_per_task = 4;
  options.memory = "8G";
  const pl::SlurmScript script = pl::WriteSlurmScript(Plan(), out, options);
  ASSERT_EQ(script.path, out + "/cohort.sbatch");
  EXPECT_EQ(script.ids, (std::vector<std::string>{"S02", "S03"}));
  EXPECT_EQ(script.submit_command, "sbatch '" + out + "/cohort.sbatch'");
  EXPECT_EQ(Shell("bash -n '" + script.path + "'"), 0);
  std::vector<std::string> sbatch;
  for (const std::string& line : Lines(ReadText(script.path)))
    if (line.rfind("#SBATCH ", 0) == 0) sbatch.push_back(line.substr(8));
  EXPECT_EQ(sbatch, (std::vector<std::string>{"--job-name=respira-cohort", "--array=0-1", "--time=02:30:00",
                                              "--cpus-per-task=4", "--ntasks=1", "--mem=8G",
                                              "--output=" + out + "/logs/slurm-%A_%a.log"}));
  // Task 1 of the array, run as Slurm would: the stand-in fit of S03.
  EXPECT_EQ(Shell("SLURM_ARRAY_TASK_ID=1 SLURM_CPUS_PER_TASK=4 bash '" + script.path + "' > /dev/null"), 0);
  EXPECT_EQ(Lines(ReadText(out + "/runs.txt")), (std::vector<std::string>{"S03 --quiet"}));
  EXPECT_EQ(pl::SubjectFitStatus(out, "S03"), "completed");
  // Outside Slurm the script refuses to run.
  EXPECT_NE(Shell("bash '" + script.path + "' > /dev/null 2>&1"), 0);
  const Json cohort = Json::parse(ReadText(out + "/cohort.json"));
  EXPECT_EQ(cohort["scheduler"], "slurm");
  EXPECT_EQ(cohort["subjects"][0]["outcome"], "already_completed");
  EXPECT_EQ(cohort["subjects"][1]["outcome"], "queued");

  // Resubmitting: S02 only.
  const pl::SlurmScript again = pl::WriteSlurmScript(Plan(), out, options);
  EXPECT_EQ(again.ids, (std::vector<std::string>{"S02"}));
  EXPECT_NE(ReadText(again.path).find("#SBATCH --array=0-0\n"), std::string::npos);
  options.time = "2h";
  EXPECT_THROW(pl::WriteSlurmScript(Plan(), out, options), respira::data_io::IoError);
}

}  // namespace
