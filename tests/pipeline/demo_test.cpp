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
#include "report/chromium.h"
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

  // The report of this same run (ctest runs each TEST in its own process, so
  // the report checks live in the demo's test to reuse its one run).
  const Json report = ReadJson(demo.run_dir() + "/report/report.json");
  EXPECT_EQ(report["status"], "completed");
  // The demo puts the truth beside each estimate.
  ASSERT_EQ(report["parameters"].size(), 3u);
  for (size_t j = 0; j < 3; ++j)
    EXPECT_DOUBLE_EQ(report["parameters"][j]["truth"].get<double>(),
                     truth["parameters"][j]["truth"].get<double>());
  const Json& markers = report["errors"]["markers"];
  // Registration brings the markers from the similarity's fit to within the
  // noise (1 mm per axis); the calibrated breath, pooled over every frame,
  // stays within a few mm (the registration's error plus the noise).
  EXPECT_LT(markers["registered"]["rms_m"].get<double>(), 0.2 * markers["generic"]["rms_m"].get<double>());
  EXPECT_LT(markers["registered"]["rms_m"].get<double>(), 2e-3);
  EXPECT_LT(markers["calibrated"]["rms_m"].get<double>(), 5e-3);
  EXPECT_GT(markers["calibrated"]["count"].get<int>(), 1000);
  // Per marker, all three states side by side; the generic per-marker errors
  // (the report's own, from the placement on the generic scene under the
  // similarity) agree with the similarity stage's statistics.
  const Json& per_marker = report["errors"]["per_marker"];
  ASSERT_EQ(per_marker.size(), 40u);
  double sum2 = 0;
  for (const Json& m : per_marker) {
    ASSERT_EQ(m["generic"]["count"], 1) << m.dump();
    EXPECT_EQ(m["registered"]["count"], 1) << m.dump();
    EXPECT_GT(m["calibrated"]["count"].get<int>(), 0) << m.dump();
    sum2 += std::pow(m["generic"]["mean_m"].get<double>(), 2);
  }
  EXPECT_NEAR(std::sqrt(sum2 / 40) / markers["generic"]["rms_m"].get<double>(), 1.0, 0.05);
  int phases = 0;
  for (const Json& s : report["errors"]["surfaces"])
    if (s["state"] == "calibrated") {
      ++phases;
      EXPECT_LT(s["mean_m"].get<double>(), 5e-3) << s.dump();
    }
  EXPECT_EQ(phases, 4);
  EXPECT_GT(report["loop"]["r_squared"].get<double>(), 0.7);
  EXPECT_NEAR(report["loop"]["tidal_volume_m3"].get<double>() / report["loop"]["tidal_volume_measured_m3"].get<double>(),
              1.0, 0.15);

  namespace ch = respira::testing::chromium;
  const std::string chromium = ch::FindChromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed (scripts/setup.sh installs it)";
  const ch::Chromium c(chromium, demo.dir);
  const std::string html = demo.run_dir() + "/report/report.html";
  const ch::ShellRun dom = c.DumpDom(html);
  ASSERT_EQ(dom.status, 0) << dom.out;
  EXPECT_EQ(ch::Count(ch::Element(dom.out, "svg", "fig-marker-error-time"), "class=\"series\""), 40u)
      << "one line per marker";
  EXPECT_EQ(ch::Count(ch::Element(dom.out, "svg", "fig-surface-distance"), "class=\"phase-map\""), 4u);
  EXPECT_NE(ch::Element(dom.out, "svg", "fig-vp-loop").find("class=\"series\""), std::string::npos);
  EXPECT_EQ(ch::Count(ch::Element(dom.out, "svg", "fig-parameters"), "class=\"errorbar\""), 3u);
  for (const char* id : {"table-summary", "table-markers", "table-regions", "table-surfaces", "table-loop",
                         "table-parameters", "table-stages", "table-provenance"})
    EXPECT_NE(dom.out.find(std::string("<table id=\"") + id + "\""), std::string::npos) << id;
  const std::string log = c.Screenshot(html, demo.dir + "/report.png");
  EXPECT_TRUE(ch::ConsoleErrors(log).empty()) << log;
  EXPECT_GT(fs::file_size(demo.dir + "/report.png"), 10000u) << "the screenshot looks blank";
}

}  // namespace
