// A three-subject cohort of real `respira fit` runs through GNU parallel
// (issue 11, section 4): every subject completes, `report --cohort` gathers
// their parameters into one table, and a resubmission starts nothing (each
// fit.json says completed). The scheduling corner cases (failures, reruns of
// only the failed subject, the joblog, Slurm) are in cohort_test.cpp with a
// stand-in fit.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "apps/cli_test_util.h"
#include "pipeline/fit_test_util.h"
#include "respira/data_io/atomic_file.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

Json ReadJson(const std::string& path) { return Json::parse(respira::data_io::ReadFileToString(path)); }

TEST(CohortRealFits, ThreeSubjectsCompleteAndAreGatheredIntoOneTable) {
  if (std::system("command -v parallel >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "GNU parallel is not installed (scripts/setup.sh installs it)";
  const std::string dir =
      (fs::temp_directory_path() / ("respira_cohort_real_" + std::to_string(static_cast<long>(::getpid()))))
          .string();
  fs::remove_all(dir);
  // One twin subject's files; three subjects fit them (each its own run).
  const std::string config = respira::testing::MakeFitTwin(dir + "/twin");
  std::ofstream(dir + "/subjects.csv") << "id,config\nS01," << config << "\nS02," << config << "\nS03," << config
                                       << "\n";
  std::string out;
  ASSERT_EQ(respira::testing::RunRespira(
                "fit --cohort '" + dir + "/subjects.csv' --out '" + dir + "/study' --jobs 2", &out),
            0)
      << out;
  EXPECT_NE(out.find("3 subject(s): 3 completed now, 0 already completed, 0 failed"), std::string::npos) << out;
  const Json cohort = ReadJson(dir + "/study/cohort.json");
  ASSERT_EQ(cohort["subjects"].size(), 3u);
  for (const Json& s : cohort["subjects"]) {
    EXPECT_EQ(s["outcome"], "completed") << s.dump();
    EXPECT_EQ(ReadJson(dir + "/study/" + s["id"].get<std::string>() + "/fit.json")["status"], "completed");
  }
  // One table: the same fit on the same files gives the same parameter for
  // every subject (runs are deterministic), so the cohort's SD is 0.
  ASSERT_EQ(respira::testing::RunRespira("report --cohort '" + dir + "/study'", &out), 0) << out;
  const Json table = ReadJson(dir + "/study/report/report.json");
  EXPECT_EQ(table["subjects"].size(), 3u);
  EXPECT_TRUE(table["failures"].empty()) << table["failures"].dump();
  ASSERT_EQ(table["parameter_summary"].size(), 1u) << table.dump();
  EXPECT_EQ(table["parameter_summary"][0]["subjects"], 3);
  EXPECT_EQ(table["parameter_summary"][0]["sd"].get<double>(), 0.0);
  // Resubmitting starts nothing.
  ASSERT_EQ(respira::testing::RunRespira(
                "fit --cohort '" + dir + "/subjects.csv' --out '" + dir + "/study' --jobs 2", &out),
            0)
      << out;
  EXPECT_NE(out.find("3 subject(s): 0 completed now, 3 already completed, 0 failed"), std::string::npos) << out;
  fs::remove_all(dir);
}

}  // namespace
