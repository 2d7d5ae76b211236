// `respira demo`, the README's main job: the synthetic subject fitted by
// `respira fit` on its written files; the recovered parameters against the
// truth, and the files a user is pointed at.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "pipeline/demo_fixture.h"
#include "respira/data_io/atomic_file.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

Json ReadJson(const std::string& path) { return Json::parse(respira::data_io::ReadFileToString(path)); }

TEST(Demo, RecoversTheSubjectsParameters) {
  const respira::testing::DemoRun& demo = respira::testing::Demo();
  std::printf("%s\n", demo.output.c_str());
  ASSERT_TRUE(demo.exit_code == 0 || demo.exit_code == 4) << demo.output;
  const Json fit = ReadJson(demo.run_dir() + "/fit.json");
  EXPECT_EQ(fit["status"], "completed");
  EXPECT_TRUE(fs::exists(demo.run_dir() + "/report/report.html"));
  EXPECT_NE(demo.output.find("report: " + demo.run_dir() + "/report/report.html"), std::string::npos);
  const Json truth = ReadJson(demo.subject() + "/truth.json");
  const Json calibration = ReadJson(demo.run_dir() + "/calibrate/calibration.json");
  // The bar: every parameter within 10% of the truth. Measured
  // (2026-12-15, seed 1, the 18 mm subject against the 20 mm fit):
  // diaphragm_k -4.9%, abdominal_wall_k +4.7%, damping +0.5%. (With a 16.5 mm
  // subject the damping came back +14.6%, +6.5% of it from the meshes alone;
  // seeds 2 and 3 give diaphragm_k +19% / -21%: the registered geometry's
  // error moves the stiffness, see the closing note of issue 11.)
  const double tolerance[] = {0.10, 0.10, 0.10};
  ASSERT_EQ(calibration["parameters"].size(), 3u);
  for (size_t j = 0; j < 3; ++j) {
    const Json& p = calibration["parameters"][j];
    EXPECT_EQ(p["name"], truth["parameters"][j]["name"]);
    EXPECT_NEAR(p["value"].get<double>() / truth["parameters"][j]["truth"].get<double>(), 1.0, tolerance[j])
        << p["name"];
    EXPECT_TRUE(p["identifiable"].get<bool>()) << p["name"];
  }
  // recovery.csv: a header and one row per parameter.
  const std::string table = respira::data_io::ReadFileToString(demo.dir + "/recovery.csv");
  EXPECT_EQ(std::count(table.begin(), table.end(), '\n'), 4) << table;
  EXPECT_NE(table.find("diaphragm_k,240,200,"), std::string::npos) << table;
}

}  // namespace
