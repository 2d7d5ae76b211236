// BuildCohortReport (report/src/cohort_report.cpp): three subjects, two with
// a report.json and one whose fit failed; the table's numbers are the
// subjects' own, the failure carries its reason, and across-subject means and
// standard deviations are checked by hand.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "respira/data_io/error.h"
#include "respira/report/report.h"
#include "test_files.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using respira::testing::ReadText;
using respira::testing::WriteText;

Json Stats(double rms_mm) {
  return {{"mean_m", 0.8e-3 * rms_mm},
          {"rms_m", 1e-3 * rms_mm},
          {"max_m", 2e-3 * rms_mm},
          {"p95_m", 1.8e-3 * rms_mm}};
}

// A report.json as the report module writes it (the keys the cohort reads).
Json SubjectReport(const std::string& id, double k, double k_lo, double k_hi, double rms_calibrated_mm) {
  return {{"format", "respira-report"},
          {"version", 1},
          {"subject_id", id},
          {"status", "completed"},
          {"parameters",
           {{{"name", "abdomen_k_N_per_m"},
             {"value", k},
             {"standard_error", (k_hi - k_lo) / 3.92},
             {"ci95", {k_lo, k_hi}},
             {"identifiable", true},
             {"at_bound", false},
             {"truth", 5.0}},
            {{"name", "diaphragm_k_N_per_m"},
             {"value", 2 * k},
             {"standard_error", nullptr},
             {"ci95", nullptr},
             {"identifiable", false},
             {"at_bound", true}}}},
          {"errors",
           {{"markers",
             {{"generic", Stats(12)}, {"registered", Stats(3)}, {"calibrated", Stats(rms_calibrated_mm)}}},
            {"regions",
             {{{"region", "skin"},
               {"generic", Stats(11)},
               {"registered", Stats(2.5)},
               {"calibrated", Stats(rms_calibrated_mm)}}}}}},
          {"warnings", Json::array({"a warning"})}};
}

Json Fit(const std::string& status, const Json& stages) {
  return {{"format", "respira-fit-run"}, {"version", 1}, {"status", status}, {"stages", stages}};
}

class CohortReport : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() / ("respira_cohort_report_" + std::to_string(::getpid()))).string();
    fs::remove_all(dir_);
    const Json done = Json::array({{{"name", "register"}, {"status", "completed"}, {"wall_time_s", 2.0}},
                                   {{"name", "calibrate"}, {"status", "completed"}, {"wall_time_s", 10.5}}});
    WriteText(dir_ + "/S01/fit.json", Fit("completed", done).dump());
    WriteText(dir_ + "/S01/report/report.json", SubjectReport("S01", 4.0, 3.5, 4.5, 1.5).dump());
    WriteText(dir_ + "/S02/fit.json", Fit("failed", Json::array({{{"name", "register"},
                                                              {"status", "failed"},
                                                              {"wall_time_s", 1.0},
                                                              {"message", "the fit is poor (3 markers)"}}}))
                                      .dump());
    WriteText(dir_ + "/S03/fit.json", Fit("completed", done).dump());
    WriteText(dir_ + "/S03/report/report.json", SubjectReport("S03", 6.0, 5.0, 7.0, 2.5).dump());
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string dir_;
};

TEST_F(CohortReport, OneTableOfParametersErrorsAndFailures) {
  const respira::report::ReportSummary s = respira::report::BuildCohortReport(dir_, {});
  ASSERT_TRUE(s.ok);
  EXPECT_EQ(s.html_path, dir_ + "/report/report.html");
  const Json j = Json::parse(ReadText(dir_ + "/report/report.json"));
  EXPECT_EQ(j["format"], "respira-cohort-report");
  ASSERT_EQ(j["subjects"].size(), 3u);  // no cohort.json: the sub-directories with a fit.json, by name
  EXPECT_EQ(j["subjects"][0]["id"], "S01");
  EXPECT_DOUBLE_EQ(j["subjects"][0]["wall_time_s"].get<double>(), 12.5);
  EXPECT_DOUBLE_EQ(j["subjects"][2]["markers"]["calibrated"]["rms_m"].get<double>(), 2.5e-3);

  // Parameters: two per subject with a result, intervals carried over.
  ASSERT_EQ(j["parameters"].size(), 4u);
  EXPECT_EQ(j["parameters"][0]["id"], "S01");
  EXPECT_EQ(j["parameters"][0]["ci95"], Json::array({3.5, 4.5}));
  EXPECT_DOUBLE_EQ(j["parameters"][0]["truth"].get<double>(), 5.0);
  EXPECT_TRUE(j["parameters"][1]["ci95"].is_null());
  EXPECT_FALSE(j["parameters"][1]["identifiable"].get<bool>());
  // Across S01 and S03: k = 4 and 6 -> mean 5, sample SD sqrt(2).
  ASSERT_EQ(j["parameter_summary"].size(), 2u);
  EXPECT_EQ(j["parameter_summary"][0]["subjects"], 2);
  EXPECT_DOUBLE_EQ(j["parameter_summary"][0]["mean"].get<double>(), 5.0);
  EXPECT_NEAR(j["parameter_summary"][0]["sd"].get<double>(), std::sqrt(2.0), 1e-12);
  EXPECT_DOUBLE_EQ(j["parameter_summary"][1]["mean"].get<double>(), 10.0);

  // Errors per region: "all markers" and skin for each subject with a result.
  ASSERT_EQ(j["regions"].size(), 4u);
  EXPECT_EQ(j["regions"][1]["region"], "skin");
  EXPECT_DOUBLE_EQ(j["regions"][1]["errors"]["registered"]["rms_m"].get<double>(), 2.5e-3);
  EXPECT_DOUBLE_EQ(j["regions"][3]["errors"]["calibrated"]["rms_m"].get<double>(), 2.5e-3);

  // The failure, with the failed stage's message.
  ASSERT_EQ(j["failures"].size(), 1u);
  EXPECT_EQ(j["failures"][0]["id"], "S02");
  EXPECT_EQ(j["failures"][0]["reason"], "stage register failed: the fit is poor (3 markers)");

  // CSV and HTML carry the same rows.
  const std::string params = ReadText(dir_ + "/report/parameters.csv");
  EXPECT_NE(params.find("S03,abdomen_k_N_per_m,6,"), std::string::npos) << params;
  EXPECT_NE(params.find(",5,7,1,0,5\n"), std::string::npos) << params;
  const std::string regions = ReadText(dir_ + "/report/regions.csv");
  EXPECT_NE(regions.find("S01,skin,calibrated,0.0012,0.0015,0.003,0.0027"), std::string::npos) << regions;
  EXPECT_NE(ReadText(dir_ + "/report/subjects.csv").find("S02,failed,,1,,stage register failed"),
            std::string::npos);
  const std::string html = ReadText(s.html_path);
  for (const char* id : {"table-cohort-subjects", "table-cohort-parameters", "table-cohort-parameter-summary",
                         "table-cohort-regions", "table-cohort-failures"})
    EXPECT_NE(html.find(std::string("id=\"") + id + "\""), std::string::npos) << id;
  EXPECT_NE(html.find("4 [3.5, 4.5]"), std::string::npos);
  EXPECT_NE(html.find("8 * b"), std::string::npos);  // S01's diaphragm k: not identifiable, at a bound
  EXPECT_EQ(html.find("<script"), std::string::npos);
}

TEST_F(CohortReport, CohortJsonListsTheSubjectsAndGivesTheReasonsOfThoseNotRun) {
  const Json cohort = {
      {"format", "respira-cohort"},
      {"version", 1},
      {"subjects",
       {{{"id", "S01"}, {"outcome", "already_completed"}, {"reason", ""}},
        {{"id", "S04"}, {"outcome", "failed"}, {"reason", "respira: error: S04.json: no such file"}}}}};
  WriteText(dir_ + "/cohort.json", cohort.dump());
  WriteText(dir_ + "/S03/report/report.json", "{\"format\": ");  // truncated: S03 is not listed, so not read
  const respira::report::ReportSummary s = respira::report::BuildCohortReport(dir_, {});
  const Json j = Json::parse(ReadText(dir_ + "/report/report.json"));
  ASSERT_EQ(j["subjects"].size(), 2u);
  EXPECT_EQ(j["subjects"][1]["cohort_outcome"], "failed");
  ASSERT_EQ(j["failures"].size(), 1u);
  EXPECT_EQ(j["failures"][0]["reason"], "respira: error: S04.json: no such file");
  EXPECT_EQ(j["failures"][0]["fit_status"], "missing");

  // A subject's unreadable report is its failure and a warning, not an exception.
  WriteText(dir_ + "/S01/report/report.json", "{\"format\": ");
  const respira::report::ReportSummary t = respira::report::BuildCohortReport(dir_, {});
  const Json k = Json::parse(ReadText(dir_ + "/report/report.json"));
  ASSERT_EQ(k["failures"].size(), 2u);
  EXPECT_EQ(k["failures"][0]["reason"].get<std::string>().rfind("unreadable report: ", 0), 0u);
  EXPECT_FALSE(k["warnings"].empty());

  // A malformed cohort.json, or a directory that is no cohort, is an error naming the file.
  WriteText(dir_ + "/cohort.json", "{\"subjects\": 3}");
  EXPECT_THROW(respira::report::BuildCohortReport(dir_, {}), respira::data_io::IoError);
  EXPECT_THROW(respira::report::BuildCohortReport(dir_ + "/nope", {}), respira::data_io::IoError);
  fs::create_directories(dir_ + "/empty");
  try {
    respira::report::BuildCohortReport(dir_ + "/empty", {});
    FAIL();
  } catch (const respira::data_io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("not a cohort directory"), std::string::npos) << e.what();
  }
}

}  // namespace
