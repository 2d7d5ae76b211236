// RunFit end to end on the 20 mm trunk twin (fit_test_util.h): the stages'
// outputs against the truth (the rigid motion, the calibrated factor 1), the
// provenance hashes against sha256sum, resume (a second run reruns nothing;
// a changed curve reruns from calibrate) and an interrupted run that resumes.
#include "respira/pipeline/fit.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "pipeline/fit_test_util.h"
#include "respira/data_io/mesh_io.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using respira::pipeline::FitConfig;
using respira::pipeline::FitOptions;
using respira::pipeline::FitSummary;

Json ReadJson(const std::string& path) {
  std::ifstream in(path);
  return Json::parse(in);
}

fs::file_time_type RecordTime(const std::string& run, const std::string& stage) {
  return fs::last_write_time(run + "/" + stage + "/.stage.json");
}

class FitPipeline : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ =
        new std::string((fs::temp_directory_path() / ("respira_fit_" + std::to_string(::getpid()))).string());
    fs::remove_all(*dir_);
    config_ = new std::string(respira::testing::MakeFitTwin(*dir_ + "/subject"));
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
    delete config_;
  }
  static FitSummary Fit(const std::string& run, const std::function<bool()>& stop = {},
                        std::vector<std::string>* events = nullptr) {
    FitOptions o;
    o.out_dir = run;
    o.threads = 1;
    o.stop_requested = stop;
    return respira::pipeline::RunFit(respira::pipeline::LoadFitConfig(*config_), o,
                                     [events](const respira::pipeline::ProgressEvent& e) {
                                       if (events && e.event == "stage")
                                         events->push_back(e.stage + ": " + e.message);
                                     });
  }
  static std::string* dir_;
  static std::string* config_;
};
std::string* FitPipeline::dir_ = nullptr;
std::string* FitPipeline::config_ = nullptr;

TEST_F(FitPipeline, EndToEndThenResumeThenRerunFromAChangedInput) {
  const std::string run = *dir_ + "/run";
  const FitSummary s = Fit(run);
  std::printf("%s", s.FullReport().c_str());
  ASSERT_EQ(s.status, "completed") << s.message;
  ASSERT_EQ(s.stages.size(), 6u);
  for (const char* name : {"import", "register", "calibrate", "simulate"}) {
    ASSERT_NE(s.Stage(name), nullptr) << name;
    EXPECT_EQ(s.Stage(name)->status, "completed") << name << ": " << s.Stage(name)->message;
    EXPECT_FALSE(s.Stage(name)->resumed) << name;
  }
  EXPECT_EQ(s.Stage("rest_shape")->status, "skipped");

  // import: the four phases' domes, 4 mm lower at phase 1 than at phase 0.
  const Json imp = ReadJson(run + "/import/summary.json");
  ASSERT_EQ(imp["phases"].size(), 4u);
  const double apex0 = imp["phases"][0]["apex_height_m"], apex2 = imp["phases"][2]["apex_height_m"];
  EXPECT_NEAR(apex0 - apex2, 0.008, 0.002);

  // register: the rigid motion recovered (scale 1, translation within 1 mm).
  const Json reg = ReadJson(run + "/register/registration.json");
  const Eigen::Matrix4d S = respira::testing::FitTwinTruth();
  EXPECT_NEAR(reg["similarity"]["scale"].get<double>(), 1.0, 2e-3);
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(reg["similarity"]["matrix"][i][3].get<double>(), S(i, 3), 1e-3) << i;
  EXPECT_TRUE(fs::exists(run + "/register/subject/scene.json"));

  // calibrate: the factor's truth is 1 (the subject's breath is the generic's).
  // Within 10% (the demo's bar, issue 11): the subject scene is fitted to a
  // dome voxelised at 4 mm, not to the truth's, so its breath differs a little
  // (measured 2026-12-15: 0.913, the cost 22109 -> 421 in 4 iterations).
  const Json cal = ReadJson(run + "/calibrate/calibration.json");
  ASSERT_EQ(cal["parameters"].size(), 1u);
  const double k = cal["parameters"][0]["value"];
  std::printf("calibrated diaphragm_k factor %.4f (truth 1, start 1.4)\n", k);
  EXPECT_NEAR(k, 1.0, 0.10);
  EXPECT_LT(cal["final_cost"].get<double>(), 0.1 * cal["initial_cost"].get<double>());
  EXPECT_TRUE(fs::exists(run + "/calibrate/fitted_scene.json"));

  // simulate: monitors, the placed markers over time, the dome at each MRI phase.
  const Json sum = ReadJson(run + "/simulate/summary.json");
  EXPECT_EQ(sum["termination_type"], "completed");
  std::ifstream csv(run + "/simulate/markers_simulated.csv");
  std::string header, row;
  std::getline(csv, header);
  const int markers = static_cast<int>(ReadJson(*dir_ + "/subject/placement.json")["markers"].size());
  EXPECT_EQ(std::count(header.begin(), header.end(), ','), 3 * markers);
  EXPECT_EQ(header.rfind("time_s,M100.x_m,M100.y_m,M100.z_m,", 0), 0u) << header.substr(0, 80);
  int rows = 0;
  while (std::getline(csv, row)) ++rows;
  // A row per monitors.csv row (the scene's monitor interval), from t = 0 to 0.3 s.
  std::ifstream monitors(run + "/simulate/monitors.csv");
  const int monitor_rows = static_cast<int>(std::count(std::istreambuf_iterator<char>(monitors),
                                                       std::istreambuf_iterator<char>(), '\n')) -
                           1;
  EXPECT_EQ(rows, monitor_rows);
  EXPECT_GE(rows, 31);
  for (int p = 0; p < 4; ++p) {
    const std::string ply = run + "/simulate/phase_0" + std::to_string(p) + "_diaphragm.ply";
    ASSERT_TRUE(fs::exists(ply)) << ply;
  }
  // The simulated dome descends from phase 0 to phase 2 (the contraction's peak at 0.2 s).
  const auto d0 = respira::data_io::ReadMesh(run + "/simulate/phase_00_diaphragm.ply");
  const auto d2 = respira::data_io::ReadMesh(run + "/simulate/phase_02_diaphragm.ply");
  const double drop = d0.V.col(2).maxCoeff() - d2.V.col(2).maxCoeff();
  std::printf("simulated dome apex drop from phase 0 to phase 2: %.2f mm\n", 1e3 * drop);
  EXPECT_GT(drop, 0.002);

  // fit.json: the clock and the stages; provenance.json: every input's hash is sha256sum's.
  const Json fit = ReadJson(run + "/fit.json");
  EXPECT_EQ(fit["status"], "completed");
  EXPECT_EQ(fit["subject_id"], "TWIN");
  EXPECT_EQ(fit["clock"]["method"], "acquisition_time");
  EXPECT_EQ(fit["clock"]["phase_times_s"], Json({0.0, 0.1, 0.2, 0.25}));
  EXPECT_DOUBLE_EQ(fit["clock"]["marker_time_offset_s"].get<double>(), 0.0);
  const Json prov = ReadJson(run + "/provenance.json");
  ASSERT_EQ(prov["inputs"].size(), 5u);  // markers, placement, labels, volume, scene
  for (const auto& in : prov["inputs"]) {
    const std::string path = in["path"];
    EXPECT_EQ(in["sha256"].get<std::string>(), respira::testing::Sha256Sum(path)) << path;
    EXPECT_EQ(in["size_bytes"].get<uint64_t>(), fs::file_size(path)) << path;
  }
  EXPECT_EQ(prov["config"], ReadJson(*config_));
  EXPECT_EQ(prov["stages"].size(), 6u);
  EXPECT_GT(prov["machine"]["cores"].get<int>(), 0);

  // A second run reruns nothing: every stage resumed, no record rewritten.
  std::map<std::string, fs::file_time_type> before;
  for (const auto& name : respira::pipeline::FitStageNames()) before[name] = RecordTime(run, name);
  const FitSummary again = Fit(run);
  ASSERT_EQ(again.status, "completed") << again.message;
  for (const auto& st : again.stages) EXPECT_TRUE(st.resumed) << st.name;
  for (const auto& name : respira::pipeline::FitStageNames())
    EXPECT_EQ(RecordTime(run, name), before[name]) << name;

  // A changed curve (the calibration's data) reruns from calibrate on.
  {
    // The same curve, its volumes 1e-9 relatively larger (other bytes, the same fit).
    std::ifstream in(*dir_ + "/subject/volume.csv");
    std::string line, text;
    std::getline(in, line);
    text = line + "\n";
    while (std::getline(in, line)) {
      const size_t comma = line.find(',');
      char buf[128];
      std::snprintf(buf, sizeof buf, "%s,%.17g\n", line.substr(0, comma).c_str(),
                    std::stod(line.substr(comma + 1)) * (1 + 1e-9));
      text += buf;
    }
    respira::testing::WriteTextFile(*dir_ + "/subject/volume.csv", text);
  }
  const FitSummary changed = Fit(run);
  ASSERT_EQ(changed.status, "completed") << changed.message;
  for (const char* name : {"import", "register", "rest_shape"}) {
    EXPECT_TRUE(changed.Stage(name)->resumed) << name;
    EXPECT_EQ(RecordTime(run, name), before[name]) << name;
  }
  for (const char* name : {"calibrate", "simulate", "report"}) {
    EXPECT_FALSE(changed.Stage(name)->resumed) << name;
    EXPECT_NE(RecordTime(run, name), before[name]) << name;
  }
}

// Stopped after the registration (as SIGINT/SIGTERM would stop `respira fit`):
// fit.json says incomplete, no later stage has a folder, and a rerun resumes.
TEST_F(FitPipeline, AnInterruptedRunResumes) {
  const std::string run2 = *dir_ + "/interrupted";
  // The stop is asked for once register has completed (its completion event).
  FitOptions o;
  o.out_dir = run2;
  o.threads = 1;
  bool stop = false;
  o.stop_requested = [&stop] { return stop; };
  const FitSummary first = respira::pipeline::RunFit(
      respira::pipeline::LoadFitConfig(*config_), o, [&stop](const respira::pipeline::ProgressEvent& ev) {
        if (ev.event == "stage" && ev.stage == "register" && ev.message.rfind("completed", 0) == 0)
          stop = true;
      });
  EXPECT_EQ(first.status, "incomplete") << first.message;
  EXPECT_EQ(ReadJson(run2 + "/fit.json")["status"], "incomplete");
  EXPECT_TRUE(fs::exists(run2 + "/register/.stage.json"));
  EXPECT_FALSE(fs::exists(run2 + "/calibrate"));
  EXPECT_FALSE(fs::exists(run2 + "/simulate"));
  const fs::file_time_type registered_at = RecordTime(run2, "register");
  const FitSummary resumed = Fit(run2);
  ASSERT_EQ(resumed.status, "completed") << resumed.message;
  EXPECT_TRUE(resumed.Stage("import")->resumed);
  EXPECT_TRUE(resumed.Stage("register")->resumed);
  EXPECT_EQ(RecordTime(run2, "register"), registered_at);
  EXPECT_FALSE(resumed.Stage("calibrate")->resumed);
  EXPECT_EQ(ReadJson(run2 + "/fit.json")["status"], "completed");
}

}  // namespace
