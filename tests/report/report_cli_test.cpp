// `respira report DIR`: exit codes and outputs of the command.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "apps/cli_test_util.h"
#include "report/run_fixture.h"

namespace fs = std::filesystem;

TEST(ReportCli, RebuildsTheReportOfARunDirectory) {
  const fs::path dir = fs::temp_directory_path() / "respira_report_cli_test";
  respira::report::testing::WriteSyntheticRun(dir);
  std::string out;
  EXPECT_EQ(respira::testing::RunRespira("report '" + dir.string() + "'", &out), 0) << out;
  EXPECT_NE(out.find("report written: " + (dir / "report" / "report.html").string()), std::string::npos)
      << out;
  EXPECT_NE(out.find("warning: calibrate: slow"), std::string::npos) << out;
  std::ifstream in(dir / "report" / "report.json");
  EXPECT_EQ(nlohmann::json::parse(in).at("subject_id"), "SYN01");

  // --quiet (apps/log.h, as every command): the summary on stdout and the
  // warnings, which need attention, on stderr; --log-json: one JSON object per
  // line on stdout, the summary last with the report's path.
  out.clear();
  EXPECT_EQ(respira::testing::RunRespira("report --quiet '" + dir.string() + "'", &out), 0) << out;
  EXPECT_NE(out.find("respira: warning: calibrate: slow"), std::string::npos) << out;  // on stderr
  EXPECT_NE(out.find("report written: "), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(respira::testing::RunRespira("report --log-json '" + dir.string() + "'", &out), 0) << out;
  std::istringstream lines(out);
  std::string line;
  nlohmann::json summary;
  int objects = 0;
  while (std::getline(lines, line)) {
    summary = nlohmann::json::parse(line);  // throws if not one object per line
    ++objects;
  }
  EXPECT_GT(objects, 1);
  EXPECT_EQ(summary.at("event"), "summary");
  EXPECT_EQ(summary.at("status"), "ok");
  EXPECT_EQ(summary.at("html_path"), (dir / "report" / "report.html").string());
}

TEST(ReportCli, MalformedFileExitsTwoNamingIt) {
  const fs::path dir = fs::temp_directory_path() / "respira_report_cli_bad";
  respira::report::testing::WriteSyntheticRun(dir);
  respira::report::testing::WriteText(dir / "calibrate/calibration.json", "{\"parameters\": 3}");
  std::string out;
  EXPECT_EQ(respira::testing::RunRespira("report '" + dir.string() + "'", &out), 2) << out;
  EXPECT_NE(out.find("calibration.json: /parameters"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(respira::testing::RunRespira("report '" + (dir / "missing").string() + "'", &out), 2) << out;
  EXPECT_NE(out.find("not a directory"), std::string::npos) << out;
}
