// LoadFitConfig: a valid configuration's values, and every kind of bad input
// refused with the file and the JSON pointer of the offending item.
#include "respira/pipeline/fit_config.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "respira/data_io/error.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using respira::pipeline::FitConfig;
using respira::pipeline::LoadFitConfig;

class FitConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() / ("respira_fit_config_" + std::to_string(::getpid()))).string();
    fs::create_directories(dir_ + "/sub");
    for (const char* f :
         {"markers.csv", "placement.json", "labels.nii", "vp.csv", "sub/scene.json", "dome.ply"})
      std::ofstream(dir_ + "/" + f) << "x";
  }
  void TearDown() override { fs::remove_all(dir_); }
  Json Valid() const {
    return {{"format", "respira-fit"},
            {"version", 1},
            {"subject",
             {{"id", "S01"},
              {"markers",
               {{"file", "markers.csv"}, {"placement", "placement.json"}, {"frame", "end-expiration"}}},
              {"mri",
               {{"file", "labels.nii"},
                {"label_lung", {1}},
                {"label_abdomen", {2, 3}},
                {"threshold", nullptr},
                {"phase_times_s", {0.0, 1.0, 2.0}},
                {"reference_phase", 1}}},
              {"surfaces", {{{"file", "dome.ply"}, {"region", "diaphragm"}, {"frame", "markers"}}}},
              {"curves", {{{"file", "vp.csv"}}}}}},
            {"model", {{"scene", "sub/scene.json"}}},
            {"registration", {{"marker_sigma_mm", 2.0}, {"accept_poor_fit", true}}},
            {"calibration", {{"scene", "@register/subject/scene.json"}, {"data", {{{"file", "vp.csv"}}}}}},
            {"simulation", {{"duration_s", 4.0}, {"time_step_s", 0.001}}}};
  }
  // The message of the IoError that loading `j` throws ("" if none).
  std::string Error(const Json& j) const {
    std::ofstream(dir_ + "/fit.json") << j.dump();
    try {
      LoadFitConfig(dir_ + "/fit.json");
    } catch (const respira::data_io::IoError& e) {
      return e.what();
    }
    return "";
  }
  // Expects an error naming the file and `pointer`, containing `text`.
  void ExpectError(const Json& j, const std::string& pointer, const std::string& text) const {
    const std::string e = Error(j);
    EXPECT_NE(e.find(dir_ + "/fit.json"), std::string::npos) << e;
    EXPECT_NE(e.find(": " + pointer + ": "), std::string::npos) << "pointer " << pointer << " in: " << e;
    EXPECT_NE(e.find(text), std::string::npos) << e;
  }
  std::string dir_;
};

TEST_F(FitConfigTest, ReadsEveryKeyAndResolvesPathsAgainstTheConfig) {
  std::ofstream(dir_ + "/fit.json") << Valid().dump();
  const FitConfig c = LoadFitConfig(dir_ + "/fit.json");
  EXPECT_EQ(c.subject_id, "S01");
  EXPECT_EQ(c.markers.file, dir_ + "/markers.csv");
  EXPECT_EQ(c.markers.placement, dir_ + "/placement.json");
  EXPECT_EQ(c.markers.frame, "end-expiration");
  EXPECT_EQ(c.mri.file, dir_ + "/labels.nii");
  EXPECT_EQ(c.mri.label_abdomen, (std::vector<int>{2, 3}));
  EXPECT_FALSE(c.mri.threshold.has_value());
  EXPECT_EQ(c.mri.phase_times_s, (std::vector<double>{0.0, 1.0, 2.0}));
  EXPECT_EQ(c.mri.reference_phase, 1);
  ASSERT_EQ(c.surfaces.size(), 1u);
  EXPECT_TRUE(c.surfaces[0].in_marker_frame);
  EXPECT_EQ(c.model.scene, dir_ + "/sub/scene.json");
  EXPECT_DOUBLE_EQ(c.registration_marker_sigma_mm, 2.0);
  EXPECT_TRUE(c.accept_poor_fit);
  EXPECT_DOUBLE_EQ(c.simulation.duration_s, 4.0);
  EXPECT_EQ(c.report_title, "S01");  // defaults to the id
  // Inputs: markers, placement, MRI, surface, curve, scene, the calibration's vp.csv (not @register/...).
  EXPECT_EQ(c.InputFiles().size(), 7u);
  const Json body = respira::pipeline::ResolveCalibrationBody(c, "/runs/S01");
  EXPECT_EQ(body["scene"], "/runs/S01/register/subject/scene.json");
  EXPECT_EQ(body["data"][0]["file"], dir_ + "/vp.csv");
}

TEST_F(FitConfigTest, EachErrorNamesTheFileAndThePointer) {
  Json j = Valid();
  j["subject"]["markerz"] = 1;
  ExpectError(j, "/subject/markerz", "unknown key \"markerz\"");
  j = Valid();
  j["subject"]["id"] = 7;
  ExpectError(j, "/subject/id", "expected a string");
  j = Valid();
  j["subject"]["markers"]["file"] = "nowhere.c3d";
  ExpectError(j, "/subject/markers/file", "no such file");
  j = Valid();
  j.erase("model");
  ExpectError(j, "(top level)", "missing required key \"model\"");
  j = Valid();
  j["format"] = "respira-scene";
  ExpectError(j, "/format", "expected \"respira-fit\"");
  j = Valid();
  j["version"] = 2;
  ExpectError(j, "/version", "unsupported version 2 (this respira reads version 1)");
  j = Valid();
  j["subject"]["mri"]["label_lung"] = Json::array();
  ExpectError(j, "/subject/mri/label_lung", "at least one label");
  j = Valid();
  j["subject"]["mri"]["phase_times_s"] = {0.0, 2.0, 1.0};
  ExpectError(j, "/subject/mri/phase_times_s/2", "must increase");
  j = Valid();
  j["subject"]["mri"]["reference_phase"] = 3;
  ExpectError(j, "/subject/mri/reference_phase", "only 3 phase time(s)");
  j = Valid();
  j["subject"]["surfaces"][0]["frame"] = "ct";
  ExpectError(j, "/subject/surfaces/0/frame", "expected \"mri\" or \"markers\"");
  j = Valid();
  j["model"]["phantom"] = "trunk";
  ExpectError(j, "/model", "exactly one of");
  j = Valid();
  j["model"] = {{"phantom", "trunk"}, {"options", {{"mesh_size_mm", -1}}}};
  ExpectError(j, "/model/options/mesh_size_mm", "positive");
  j = Valid();
  j["registration"]["marker_sigma_mm"] = "1";
  ExpectError(j, "/registration/marker_sigma_mm", "expected a number");
  j = Valid();
  j["calibration"]["scene"] = "@simulate/fitted.json";
  ExpectError(j, "/calibration/scene", "does not name an earlier stage");
  j = Valid();
  j["calibration"]["data"][0]["file"] = "missing.csv";
  ExpectError(j, "/calibration/data/0/file", "no such file");
  j = Valid();
  j["simulation"]["time_step_s"] = 0;
  ExpectError(j, "/simulation/time_step_s", "positive");
  // Not JSON, a duplicate key, a missing file.
  std::ofstream(dir_ + "/fit.json") << R"({"format": "respira-fit", "format": "x"})";
  EXPECT_THROW(LoadFitConfig(dir_ + "/fit.json"), respira::data_io::IoError);
  try {
    LoadFitConfig(dir_ + "/absent.json");
    ADD_FAILURE() << "no error for a missing file";
  } catch (const respira::data_io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("absent.json"), std::string::npos) << e.what();
  }
}

}  // namespace
