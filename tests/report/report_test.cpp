// BuildReport on run directories the tests write.
#include "respira/report/report.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "respira/data_io/error.h"

namespace fs = std::filesystem;
namespace rr = respira::report;

namespace {

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("respira_report_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void WriteText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

}  // namespace

TEST(BuildReport, MinimalRunDirectoryGivesReportJsonWithContractKeys) {
  const fs::path dir = FreshDir("minimal");
  WriteText(dir / "fit.json",
            R"({"format":"respira-fit-run","version":1,"subject_id":"S01","status":"completed",
                "stages":[{"name":"import","status":"completed","wall_time_s":1.5,"message":""}]})");
  const rr::ReportSummary s = rr::BuildReport(dir.string(), rr::ReportOptions{});
  ASSERT_TRUE(s.ok);
  EXPECT_EQ(s.html_path, (dir / "report" / "report.html").string());
  EXPECT_TRUE(fs::exists(s.html_path));
  std::ifstream in(dir / "report" / "report.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("format"), "respira-report");
  EXPECT_EQ(j.at("version"), 1);
  EXPECT_EQ(j.at("subject_id"), "S01");
  EXPECT_EQ(j.at("status"), "completed");
  ASSERT_EQ(j.at("stages").size(), 1u);
  EXPECT_DOUBLE_EQ(j.at("stages")[0].at("wall_time_s").get<double>(), 1.5);
  for (const char* key : {"parameters", "errors", "loop", "warnings"}) EXPECT_TRUE(j.contains(key)) << key;
}

TEST(BuildReport, MalformedFitJsonNamesTheFileAndField) {
  const fs::path dir = FreshDir("malformed");
  WriteText(dir / "fit.json", R"({"subject_id": 3})");
  try {
    rr::BuildReport(dir.string(), rr::ReportOptions{});
    FAIL() << "expected IoError";
  } catch (const respira::data_io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("fit.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("/subject_id"), std::string::npos) << e.what();
  }
}
