// `respira fit --cohort` and `respira report --cohort` end to end with the real
// fit command: subjects whose configs are refused fail with the fit's own
// message (file and JSON pointer) as their reason, without stopping the
// others; --slurm --no-submit writes a job array of plain `respira fit` runs.
// (The scheduling with completing fits, reruns and the joblog is tested in
// tests/pipeline/cohort_test.cpp with a stand-in fit.)
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "apps/cli_test_util.h"
#include "test_files.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using respira::testing::ReadText;

class CohortCli : public respira::testing::CliTempDir {
 protected:
  CohortCli() : CliTempDir("respira_cohort_cli_") {}
  void SetUp() override {
    CliTempDir::SetUp();
    fs::create_directories(dir_ + "/study");
    std::ofstream(dir_ + "/study/S01.json") << "{\"format\": \"respira-fitt\", \"version\": 1}\n";
    std::ofstream(dir_ + "/study/S02.json") << "{\"format\": \"respira-fit\", \"version\": 7}\n";
    std::ofstream(dir_ + "/study/S03.json")
        << "{\"format\": \"respira-fit\", \"version\": 1, \"subjekt\": {}}\n";
    std::ofstream(dir_ + "/study/subjects.csv") << "id,config\nS01,S01.json\nS02,S02.json\nS03,S03.json\n";
  }
  int Respira(const std::string& args, std::string* out) { return respira::testing::RunRespira(args, out); }
};

TEST_F(CohortCli, FailuresDoNotStopTheOthersAndCarryTheFitsMessage) {
  std::string out;
  const int rc =
      Respira("fit --cohort '" + dir_ + "/study/subjects.csv' --out '" + dir_ + "/run' --jobs 2", &out);
  EXPECT_EQ(rc, 4) << out;
  EXPECT_NE(out.find("3 subject(s): 0 completed now, 0 already completed, 3 failed (S01, S02, S03)"),
            std::string::npos)
      << out;
  const Json cohort = Json::parse(ReadText(dir_ + "/run/cohort.json"));
  ASSERT_EQ(cohort["subjects"].size(), 3u);
  for (const Json& s : cohort["subjects"]) {
    EXPECT_EQ(s["outcome"], "failed");
    EXPECT_EQ(s["exit_code"], 2);
    const std::string reason = s["reason"];
    EXPECT_EQ(
        reason.rfind("respira: error: " + dir_ + "/study/" + s["id"].get<std::string>() + ".json: /", 0), 0u)
        << reason;
  }
  EXPECT_NE(cohort["subjects"][0]["reason"].get<std::string>().find("/format"), std::string::npos);
  EXPECT_NE(cohort["subjects"][1]["reason"].get<std::string>().find("/version"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir_ + "/run/logs/S02.log"));
  const std::string joblog =
      ReadText(dir_ + "/run/joblog.tsv");  // GNU parallel's: a header and one row per subject
  EXPECT_EQ(std::count(joblog.begin(), joblog.end(), '\n'), 4) << joblog;

  // The cohort table lists the three failures with their reasons.
  std::string report;
  EXPECT_EQ(Respira("report --cohort '" + dir_ + "/run'", &report), 0) << report;
  const Json table = Json::parse(ReadText(dir_ + "/run/report/report.json"));
  ASSERT_EQ(table["failures"].size(), 3u);
  EXPECT_EQ(table["failures"][2]["reason"], cohort["subjects"][2]["reason"]);

  // The JSON log of a cohort: one summary with the counts.
  std::string json;
  Respira("fit --cohort '" + dir_ + "/study/subjects.csv' --out '" + dir_ + "/run' --log-json 2>/dev/null",
          &json);
  std::stringstream lines(json);
  std::string line, last;
  while (std::getline(lines, line))
    if (!line.empty()) last = line;
  const Json summary = Json::parse(last, nullptr, false);
  ASSERT_TRUE(summary.is_object()) << json;
  EXPECT_EQ(summary["event"], "summary");
  EXPECT_EQ(summary["failed"], 3);
  EXPECT_EQ(summary["exit_code"], 4);
}

TEST_F(CohortCli, SlurmWritesAJobArrayOfPlainFits) {
  std::string out;
  EXPECT_EQ(Respira("fit --cohort '" + dir_ + "/study/subjects.csv' --out '" + dir_ +
                        "/run' --slurm --no-submit --slurm-time 01:00:00 --slurm-cpus 3",
                    &out),
            0)
      << out;
  const std::string script = dir_ + "/run/cohort.sbatch";
  EXPECT_NE(out.find("sbatch '" + script + "'"), std::string::npos) << out;
  const std::string text = ReadText(script);
  EXPECT_NE(text.find("#SBATCH --array=0-2\n"), std::string::npos);
  EXPECT_NE(text.find("#SBATCH --time=01:00:00\n"), std::string::npos);
  EXPECT_NE(text.find("#SBATCH --cpus-per-task=3\n"), std::string::npos);
  EXPECT_NE(text.find("'" + std::string(RESPIRA_CLI) + "' 'fit' \"${configs[$task]}\" --out '" + dir_ +
                      "/run'/\"$id\" '--quiet'"),
            std::string::npos)
      << text;
  std::string syntax;
  EXPECT_EQ(std::system(("bash -n '" + script + "'").c_str()), 0);

  // Neither CONFIG nor --cohort, or both: usage errors.
  EXPECT_EQ(Respira("fit --out '" + dir_ + "/x'", &syntax), 2);
  EXPECT_NE(syntax.find("--cohort"), std::string::npos) << syntax;
  EXPECT_EQ(Respira("fit '" + dir_ + "/study/S01.json' --cohort '" + dir_ + "/study/subjects.csv' --out x",
                    &syntax),
            2);
  EXPECT_NE(syntax.find("not both"), std::string::npos) << syntax;
}

}  // namespace
