// The report's numbers against hand-computed values: the metric functions,
// then CollectReportData / BuildReport on a synthetic run directory with known
// errors (run_fixture.h), and bad input.
#include "respira/report/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "report/run_fixture.h"
#include "report_data.h"
#include "respira/data_io/error.h"
#include "respira/sim/geometry.h"

namespace fs = std::filesystem;
namespace rr = respira::report;
using rr::testing::FixtureTruth;

namespace {

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("respira_report_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

nlohmann::json ReadJson(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

constexpr double kTol = 1e-12;

}  // namespace

TEST(ErrorStats, MeanRmsMaxP95ByNearestRank) {
  // 16 zeros and 1..9 (mm): p95 = the ceil(0.95 * 25) = 24th smallest = 8 mm.
  std::vector<double> d(16, 0.0);
  for (int i = 1; i <= 9; ++i) d.push_back(1e-3 * i);
  d.push_back(NAN);  // not counted
  const rr::ErrorStats s = rr::ComputeErrorStats(d);
  EXPECT_EQ(s.count, 25);
  EXPECT_NEAR(s.mean_m, 1.8e-3, kTol);
  EXPECT_NEAR(s.rms_m, std::sqrt(285.0 / 25) * 1e-3, kTol);
  EXPECT_NEAR(s.max_m, 9e-3, kTol);
  EXPECT_NEAR(s.p95_m, 8e-3, kTol);
  EXPECT_FALSE(rr::ComputeErrorStats({}).available());
}

TEST(PointToSurface, PointsOutsideASphereAlongItsVertexDirections) {
  // A convex polyhedron inscribed in a sphere of radius R: the closest point
  // of p = (R + delta) v (v a unit vertex direction) is that vertex, so the
  // distance is delta exactly.
  respira::data_io::Mesh sphere;
  const double R = 0.05;
  respira::sim::MakeIcosphere(2, R, Eigen::Vector3d::Zero(), &sphere.V, &sphere.F);
  Eigen::MatrixX3d points(sphere.V.rows(), 3);
  std::vector<double> delta;
  for (Eigen::Index i = 0; i < sphere.V.rows(); ++i) {
    delta.push_back(1e-3 * (1 + i % 7));
    points.row(i) = (R + delta.back()) * sphere.V.row(i).normalized();
  }
  const std::vector<double> d = rr::PointToSurfaceDistances(points, sphere);
  ASSERT_EQ(d.size(), delta.size());
  for (size_t i = 0; i < d.size(); ++i) EXPECT_NEAR(d[i], delta[i], 1e-12) << "vertex " << i;
}

TEST(SurfaceComparison, HeightFieldAgainstAPlaneGivesTheHeights) {
  const double h = FixtureTruth::kHeightUnit;
  const rr::SurfaceComparison c = rr::CompareSurfaces(rr::testing::HeightField(0), rr::testing::Plane());
  // 16 border vertices at 0, the interior at 1..9 h.
  EXPECT_NEAR(c.stats.mean_m, 1.8 * h, kTol);
  EXPECT_NEAR(c.stats.rms_m, std::sqrt(11.4) * h, kTol);
  EXPECT_NEAR(c.stats.p95_m, 8 * h, kTol);
  // The plane's corners lie on the measured border (height 0): Hausdorff = the largest height.
  EXPECT_NEAR(c.hausdorff_m, 9 * h, kTol);
  // Swapped roles: the plane's 4 corners are on the height field.
  EXPECT_NEAR(rr::CompareSurfaces(rr::testing::Plane(), rr::testing::HeightField(0)).stats.max_m, 0.0, kTol);
}

TEST(Loop, CircleAreaAndLinearCompliance) {
  using T = FixtureTruth;
  std::vector<double> p, v, pl, vl;
  const int n = 200;
  for (int i = 0; i < n; ++i) {
    const double th = 2 * T::kPi * i / n;
    p.push_back(T::kP0 + T::kA * std::cos(th));
    v.push_back(T::kV0 + T::kB * std::sin(th));
    pl.push_back(100.0 + 10.0 * i);
    vl.push_back(2e-3 + 3e-7 * (pl.back() - 100.0));
  }
  // The inscribed 200-gon of the ellipse: n/2 a b sin(2 pi / n), within 0.02% of pi a b.
  EXPECT_NEAR(rr::LoopArea(p, v), 0.5 * n * T::kA * T::kB * std::sin(2 * T::kPi / n), 1e-12);
  EXPECT_NEAR(rr::LoopArea(p, v), T::kPi * T::kA * T::kB, 2e-4 * T::kPi * T::kA * T::kB);
  EXPECT_NEAR(rr::LoopArea(pl, vl), 0.0, 1e-15);
  EXPECT_NEAR(rr::ComplianceAtMidVolume(pl, vl), 3e-7, 1e-18);
  // The circle is symmetric about mid-volume: no slope.
  EXPECT_NEAR(rr::ComplianceAtMidVolume(p, v), 0.0, 1e-12);
  EXPECT_TRUE(std::isnan(rr::LoopArea({1, 2}, {3, 4})));
  // R^2 of 0.9 x the measured swing: 1 - 0.1^2.
  std::vector<double> s;
  for (double x : v) s.push_back(T::kV0 + 0.9 * (x - T::kV0));
  EXPECT_NEAR(rr::RSquared(v, s), 0.99, 1e-9);
  EXPECT_DOUBLE_EQ(rr::Interpolate({0, 1, 2}, {0, 10, 30}, 1.5), 20.0);
  EXPECT_TRUE(std::isnan(rr::Interpolate({0, 1}, {0, 1}, 1.5)));
}

TEST(CollectReportData, SyntheticRunGivesTheKnownErrors) {
  const fs::path dir = FreshDir("collect");
  rr::testing::WriteSyntheticRun(dir);
  const rr::ReportData d = rr::CollectReportData(dir.string(), rr::ReportOptions{});
  EXPECT_EQ(d.subject_id, "SYN01");
  EXPECT_EQ(d.status, "completed");
  EXPECT_EQ(d.title, "synthetic run");
  EXPECT_EQ(d.stages.size(), 5u);

  // Calibrated markers: offsets of 1, 2, 3 mm; A misses one of its 11 samples.
  ASSERT_EQ(d.per_marker.size(), 3u);
  const double expect_mean[3] = {1e-3, 2e-3, 3e-3};
  const int expect_count[3] = {10, 11, 11};
  for (int k = 0; k < 3; ++k) {
    const rr::MarkerRow& m = d.per_marker[static_cast<size_t>(k)];
    EXPECT_EQ(m.errors.calibrated.count, expect_count[k]) << m.label;
    EXPECT_NEAR(m.errors.calibrated.mean_m, expect_mean[k], kTol) << m.label;
    EXPECT_NEAR(m.errors.calibrated.max_m, expect_mean[k], kTol) << m.label;
    EXPECT_NEAR(m.errors.registered.mean_m, 5e-4 * (k + 1), kTol) << m.label;
    EXPECT_FALSE(m.errors.generic.available());  // not in the run's files
  }
  EXPECT_EQ(d.markers.calibrated.count, 32);
  EXPECT_NEAR(d.markers.calibrated.mean_m, 65.0 / 32 * 1e-3, kTol);
  EXPECT_NEAR(d.markers.calibrated.rms_m, std::sqrt(153.0 / 32) * 1e-3, kTol);
  EXPECT_NEAR(d.markers.calibrated.p95_m, 3e-3, kTol);
  EXPECT_NEAR(d.markers.generic.mean_m, 0.01, kTol);
  EXPECT_NEAR(d.markers.registered.mean_m, 0.001, kTol);
  // Marker error over time: 11 frames, NaN at A's gap.
  ASSERT_EQ(d.series.error_m.rows(), 11);
  EXPECT_TRUE(std::isnan(d.series.error_m(4, 0)));
  EXPECT_NEAR(d.series.error_m(7, 2), 3e-3, kTol);
  ASSERT_EQ(d.series.registered_rms_m.size(), 3u);
  EXPECT_DOUBLE_EQ(d.series.registered_rms_time_s[1], 0.5);
  EXPECT_DOUBLE_EQ(d.series.registered_rms_m[1], 0.0012);

  ASSERT_EQ(d.per_region.size(), 2u);
  EXPECT_EQ(d.per_region[0].region, "skin");
  EXPECT_NEAR(d.per_region[0].errors.calibrated.mean_m, 32.0 / 21 * 1e-3, kTol);
  EXPECT_NEAR(d.per_region[0].errors.generic.mean_m, 0.009, kTol);
  EXPECT_NEAR(d.per_region[0].errors.registered.mean_m, 0.00075, kTol);
  EXPECT_NEAR(d.per_region[1].errors.calibrated.mean_m, 3e-3, kTol);

  // Surfaces: generic, registered (reference phase), then calibrated per phase.
  ASSERT_EQ(d.surfaces.size(), 2u + FixtureTruth::kPhases);
  EXPECT_EQ(d.surfaces[0].state, "generic");
  EXPECT_NEAR(d.surfaces[0].stats.mean_m, 0.02, kTol);
  EXPECT_EQ(d.surfaces[1].state, "registered");
  EXPECT_NEAR(d.surfaces[1].hausdorff_m, 0.0045, kTol);
  for (int p = 0; p < FixtureTruth::kPhases; ++p) {
    const rr::SurfaceRow& s = d.surfaces[static_cast<size_t>(2 + p)];
    EXPECT_EQ(s.state, "calibrated");
    EXPECT_EQ(s.phase, p);
    EXPECT_NEAR(s.time_s, 0.4 * p, kTol);
    const double h = FixtureTruth::kHeightUnit;
    EXPECT_NEAR(s.stats.mean_m, (45.0 + 4.5 * p) / 25 * h, kTol) << "phase " << p;
    EXPECT_NEAR(s.stats.p95_m, (8.0 + 0.5 * p) * h, kTol) << "phase " << p;
    EXPECT_NEAR(s.hausdorff_m, (9.0 + 0.5 * p) * h, kTol) << "phase " << p;
  }

  // The registered subject's diaphragm against the reference dome.
  ASSERT_EQ(d.registered_diaphragm_distance_m.size(), 3u);
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(d.registered_diaphragm_distance_m[static_cast<size_t>(k)],
                (3 + k) * FixtureTruth::kHeightUnit, kTol);

  // The loop.
  using T = FixtureTruth;
  const rr::LoopData& L = d.loop;
  EXPECT_EQ(L.volume_column, "lungs.volume");
  EXPECT_EQ(L.simulated_volume_column, "lungs.volume");
  EXPECT_NEAR(L.hysteresis_area_measured_J,
              0.5 * T::kLoopSamples * T::kA * T::kB * std::sin(2 * T::kPi / T::kLoopSamples), 1e-12);
  EXPECT_NEAR(L.hysteresis_area_simulated_J, 0.0, 1e-12);
  EXPECT_NEAR(L.compliance_m3_per_Pa, T::kCompliance, 1e-9 * T::kCompliance);
  EXPECT_NEAR(L.tidal_volume_m3, 2 * 0.9 * T::kB, 1e-15);
  EXPECT_NEAR(L.tidal_volume_measured_m3, 2 * T::kB, 1e-15);
  EXPECT_NEAR(L.r_squared, 0.99, 1e-9);

  ASSERT_EQ(d.parameters.size(), 2u);
  EXPECT_DOUBLE_EQ(d.parameters[0].truth, 100.0);
  EXPECT_DOUBLE_EQ(d.parameters[0].ci95_hi, 109.9);
  EXPECT_TRUE(std::isnan(d.parameters[1].truth));
  EXPECT_TRUE(std::isnan(d.parameters[1].standard_error));

  // Warnings of every stage, and the report's own.
  auto has = [&](const std::string& w) {
    return std::find(d.warnings.begin(), d.warnings.end(), w) != d.warnings.end();
  };
  EXPECT_TRUE(has("import: an import warning"));
  EXPECT_TRUE(has("calibrate: slow"));
  EXPECT_TRUE(has("register: a registration warning"));
  EXPECT_TRUE(has("calibrate: parameter damping is not identifiable from these data"));
  EXPECT_FALSE(d.provenance.empty());
  ASSERT_EQ(d.inputs.size(), 1u);
  EXPECT_EQ(d.inputs[0].sha256, "00ff");
}

// Issue 12 item 3: with lung mechanics monitored, the loop pairs the lung
// volume with the pleural pressure (not the compartment's, listed first), in
// the measured file and the monitors; the areas are those of the pleural
// pressure: the measured ellipse's and 0 for the simulated straight line.
TEST(CollectReportData, LoopPrefersThePleuralPressure) {
  using T = FixtureTruth;
  const fs::path dir = FreshDir("collect_pleural");
  rr::testing::WriteSyntheticRun(dir);
  const std::string header = "time_s,lungs.volume_m3,abdomen_compartment.pressure_Pa,lungs.pleural_pressure_Pa";
  // Measured: the abdominal pressure in phase with the volume (no area), the
  // pleural one a quarter period off (the ellipse, area pi A B).
  rr::testing::WriteLoopCsv(dir / "inputs/vp.csv", header, [](double wt) {
    return std::vector<double>{T::kV0 + T::kB * std::sin(wt), T::kA * std::sin(wt), -T::kP0 + T::kA * std::cos(wt)};
  });
  // Simulated: the other way round.
  rr::testing::WriteLoopCsv(dir / "simulate/monitors.csv", header, [](double wt) {
    const double P = -T::kP0 + T::kSimAmplitude * std::sin(wt);
    return std::vector<double>{T::kV0 + T::kCompliance * (P + T::kP0), T::kA * std::cos(wt), P};
  });
  const rr::LoopData L = rr::CollectReportData(dir.string(), rr::ReportOptions{}).loop;
  EXPECT_EQ(L.pressure_column, "lungs.pleural_pressure");  // names without the unit suffix
  EXPECT_EQ(L.simulated_pressure_column, "lungs.pleural_pressure");
  EXPECT_NEAR(L.hysteresis_area_measured_J,
              0.5 * T::kLoopSamples * T::kA * T::kB * std::sin(2 * T::kPi / T::kLoopSamples), 1e-12);
  EXPECT_NEAR(L.hysteresis_area_simulated_J, 0.0, 1e-12);
  EXPECT_NEAR(L.compliance_m3_per_Pa, T::kCompliance, 1e-9 * T::kCompliance);
}

TEST(BuildReport, WritesJsonCsvAndVtkWithTheSameNumbers) {
  const fs::path dir = FreshDir("build");
  rr::testing::WriteSyntheticRun(dir);
  const rr::ReportSummary s = rr::BuildReport(dir.string(), rr::ReportOptions{});
  ASSERT_TRUE(s.ok);
  EXPECT_EQ(s.html_path, (dir / "report" / "report.html").string());
  const nlohmann::json j = ReadJson(dir / "report" / "report.json");
  EXPECT_EQ(j.at("format"), "respira-report");
  EXPECT_EQ(j.at("version"), 1);
  EXPECT_EQ(j.at("subject_id"), "SYN01");
  EXPECT_EQ(j.at("status"), "completed");
  ASSERT_EQ(j.at("parameters").size(), 2u);
  EXPECT_DOUBLE_EQ(j.at("parameters")[0].at("truth").get<double>(), 100.0);
  EXPECT_DOUBLE_EQ(j.at("parameters")[0].at("ci95")[0].get<double>(), 100.1);
  EXPECT_TRUE(j.at("parameters")[1].at("ci95").is_null());
  EXPECT_NEAR(j.at("errors").at("markers").at("calibrated").at("mean_m").get<double>(), 65.0 / 32 * 1e-3,
              kTol);
  EXPECT_TRUE(j.at("errors").at("markers").at("generic").contains("p95_m"));
  EXPECT_EQ(j.at("errors").at("regions").size(), 2u);
  ASSERT_EQ(j.at("errors").at("surfaces").size(), 5u);
  EXPECT_NEAR(j.at("errors").at("surfaces")[2].at("hausdorff_m").get<double>(), 9 * FixtureTruth::kHeightUnit,
              kTol);
  EXPECT_NEAR(j.at("loop").at("r_squared").get<double>(), 0.99, 1e-9);
  for (const char* k :
       {"hysteresis_area_measured", "hysteresis_area_simulated", "compliance_m3_per_Pa", "tidal_volume_m3"})
    EXPECT_TRUE(j.at("loop").at(k).is_number()) << k;
  EXPECT_EQ(j.at("stages").size(), 5u);
  EXPECT_FALSE(j.at("warnings").empty());
  for (const char* f :
       {"marker_errors.csv", "region_errors.csv", "surface_distances.csv", "marker_error_over_time.csv",
        "parameters.csv", "loop.csv", "diaphragm_measured_phase00.vtp", "registered_diaphragm_error.vtp",
        "registered_markers.vtp", "diaphragm_simulated_phase02.vtp"})
    EXPECT_TRUE(fs::exists(dir / "report" / f)) << f;
  // The CSV holds the same number as the JSON.
  std::ifstream csv(dir / "report" / "surface_distances.csv");
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header, "phase,time_s,state,count,mean_m,rms_m,max_m,p95_m,hausdorff_m");
  for (int i = 0; i < 3; ++i) std::getline(csv, line);
  // h = 1/1024 m: mean 1.8 h, RMS sqrt(11.4) h, max 9 h, p95 8 h, Hausdorff 9 h (%.9g).
  EXPECT_EQ(line, "0,0,calibrated,25,0.0017578125,0.0032972545,0.0087890625,0.0078125,0.0087890625");
}

TEST(BuildReport, RebuildLeavesNoFileOfAnEarlierBuildAndKeepsForeignFiles) {
  const fs::path dir = FreshDir("rebuild");
  rr::testing::WriteSyntheticRun(dir);
  ASSERT_TRUE(rr::BuildReport(dir.string(), rr::ReportOptions{}).ok);
  ASSERT_TRUE(fs::exists(dir / "report/diaphragm_measured_phase02.vtp"));
  rr::testing::WriteText(dir / "report/notes.txt", "mine");
  fs::remove(dir / "import/diaphragm_phase02.ply");
  // The fit's report stage records the report's warnings in fit.json: they are not taken up again.
  nlohmann::json fit = ReadJson(dir / "fit.json");
  fit["stages"].push_back(
      {{"name", "report"}, {"status", "completed"}, {"warnings", {"calibrate: slow", "old"}}});
  rr::testing::WriteJson(dir / "fit.json", fit);
  const rr::ReportSummary s = rr::BuildReport(dir.string(), rr::ReportOptions{});
  ASSERT_TRUE(s.ok);
  EXPECT_FALSE(fs::exists(dir / "report/diaphragm_measured_phase02.vtp"));
  EXPECT_TRUE(fs::exists(dir / "report/diaphragm_measured_phase01.vtp"));
  EXPECT_TRUE(fs::exists(dir / "report/notes.txt"));
  EXPECT_EQ(ReadJson(dir / "report/report.json").at("errors").at("surfaces").size(), 4u);
  std::set<std::string> unique(s.warnings.begin(), s.warnings.end());
  EXPECT_EQ(unique.size(), s.warnings.size());
  EXPECT_EQ(unique.count("report: old"), 0u);
}

TEST(BuildReport, EmptyDirectoryIsReportedNotFatal) {
  const fs::path dir = FreshDir("empty");
  const rr::ReportSummary s = rr::BuildReport(dir.string(), rr::ReportOptions{});
  EXPECT_TRUE(s.ok);
  EXPECT_GE(s.warnings.size(), 5u);  // fit.json, provenance, registration, markers, calibration, ...
  EXPECT_THROW(rr::BuildReport((dir / "absent").string(), rr::ReportOptions{}), respira::data_io::IoError);
}

TEST(BuildReport, MalformedFilesNameTheFileAndField) {
  const fs::path dir = FreshDir("malformed");
  auto expect_error = [&](const std::string& file, const std::string& field) {
    try {
      rr::BuildReport(dir.string(), rr::ReportOptions{});
      ADD_FAILURE() << "expected an IoError naming " << file;
    } catch (const respira::data_io::IoError& e) {
      EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  rr::testing::WriteSyntheticRun(dir);
  rr::testing::WriteText(dir / "fit.json", R"({"subject_id": 3})");
  expect_error("fit.json", "/subject_id");

  rr::testing::WriteSyntheticRun(dir);
  rr::testing::WriteText(dir / "register/registration.json", R"({"markers": {"inliers": {"mean_m": "x"}}})");
  expect_error("registration.json", "/markers/inliers/mean_m");

  rr::testing::WriteSyntheticRun(dir);
  rr::testing::WriteText(dir / "calibrate/calibration.json", R"({"parameters": [{"name": "k", "value": 1)");
  expect_error("calibration.json", "invalid JSON");

  rr::testing::WriteSyntheticRun(dir);
  rr::testing::WriteText(dir / "simulate/markers_simulated.csv", "time_s,A.x_m\n0,abc\n");
  expect_error("markers_simulated.csv", "");

  rr::testing::WriteSyntheticRun(dir);
  rr::testing::WriteText(dir / "import/diaphragm_phase01.ply",
                         "ply\nformat ascii 1.0\nelement vertex 99999999999\n");
  expect_error("diaphragm_phase01.ply", "");
}
