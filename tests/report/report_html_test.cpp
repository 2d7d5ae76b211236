// report.html in headless Chromium (issue 11, section 2): every figure and
// table is in the rendered DOM, the screenshot is not blank, and no console
// error is logged. A page with a deliberate script error checks that the
// console check can fail. Skipped only if Chromium is not installed.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <sstream>
#include <string>

#include "report/chromium.h"
#include "report/run_fixture.h"
#include "respira/report/report.h"

namespace fs = std::filesystem;
namespace rr = respira::report;

using namespace respira::testing::chromium;

TEST(ReportHtml, RendersEveryFigureAndTableInHeadlessChromium) {
  const std::string chromium = FindChromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed (scripts/setup.sh installs it)";
  const fs::path dir = fs::temp_directory_path() / "respira_report_html_test";
  respira::report::testing::WriteSyntheticRun(dir);
  const rr::ReportSummary s = rr::BuildReport(dir.string(), rr::ReportOptions{});
  ASSERT_TRUE(s.ok);
  const std::string html = ReadAll(s.html_path);
  // Self-contained: nothing fetched from anywhere.
  EXPECT_FALSE(std::regex_search(html, std::regex(R"((src|href)\s*=\s*"(https?:|//))")));
  EXPECT_EQ(html.find("<script"), std::string::npos);

  const Chromium c(chromium, dir);
  const ShellRun dom = c.DumpDom(s.html_path);
  ASSERT_EQ(dom.status, 0) << dom.out;
  // Each figure is an <svg> with its data drawn.
  const std::string markers = Element(dom.out, "svg", "fig-marker-error-time");
  EXPECT_EQ(Count(markers, "class=\"series\""), 3u + 1u) << "one line per marker, and the tracked RMS";
  EXPECT_EQ(Count(markers, "class=\"band\""), 3u) << "the three phases shaded";
  const std::string surfaces = Element(dom.out, "svg", "fig-surface-distance");
  EXPECT_EQ(Count(surfaces, "class=\"phase-map\""), 3u);
  EXPECT_EQ(Count(surfaces, "<polygon"), 3u * 32u) << "every triangle of the three domes";
  EXPECT_EQ(Count(surfaces, "class=\"colourbar\""), 1u);
  const std::string loop = Element(dom.out, "svg", "fig-vp-loop");
  EXPECT_EQ(Count(loop, "<circle"), 200u + 1u) << "200 measured samples and the legend's symbol";
  EXPECT_NE(loop.find("<path class=\"series\""), std::string::npos);
  const std::string params = Element(dom.out, "svg", "fig-parameters");
  EXPECT_EQ(Count(params, "class=\"errorbar\""), 1u) << "k_lungs has an interval, damping none";
  EXPECT_NE(params.find("truth"), std::string::npos);
  for (const char* id :
       {"table-summary", "table-markers", "table-regions", "table-per-marker", "table-surfaces", "table-loop",
        "table-parameters", "table-stages", "table-provenance", "table-inputs"})
    EXPECT_NE(dom.out.find(std::string("<table id=\"") + id + "\""), std::string::npos) << id;
  EXPECT_EQ(Count(Element(dom.out, "table", "table-per-marker"), "<tr>"), 2u + 3u);
  EXPECT_EQ(Count(Element(dom.out, "table", "table-stages"), "<tr>"), 1u + 5u);
  EXPECT_EQ(Count(Element(dom.out, "ul", "warnings"), "<li>"), s.warnings.size());

  const fs::path png = dir / "report.png";
  const std::string log = c.Screenshot(s.html_path, png);
  EXPECT_TRUE(ConsoleErrors(log).empty()) << ConsoleErrors(log).front();
  const cv::Mat image = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty()) << png;
  EXPECT_EQ(image.cols, 1280);
  EXPECT_EQ(image.rows, 4000);
  int non_white = 0, viridis = 0;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);  // BGR
      if (p[0] < 240 || p[1] < 240 || p[2] < 240) ++non_white;
      if (p[0] > 60 && p[2] < 100 && p[1] < 60) ++viridis;  // the map's dark purple end
    }
  const double fraction = static_cast<double>(non_white) / (image.rows * image.cols);
  EXPECT_GT(fraction, 0.03) << "the page looks blank";
  EXPECT_GT(viridis, 1000) << "the colour-mapped domes are not drawn";
}

TEST(ReportHtml, ConsoleCheckCatchesAScriptError) {
  const std::string chromium = FindChromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed (scripts/setup.sh installs it)";
  const fs::path dir = fs::temp_directory_path() / "respira_report_html_negative";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path page = dir / "bad.html";
  std::ofstream(page)
      << "<!DOCTYPE html><html><body><p>x</p><script>undefinedFunction();</script></body></html>";
  const std::string log = Chromium(chromium, dir).Screenshot(page, dir / "bad.png");
  EXPECT_FALSE(ConsoleErrors(log).empty()) << log;
}
