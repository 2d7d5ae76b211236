// Monitor data with "relative": true (docs/CALIBRATION_FORMAT.md): a curve
// whose level is arbitrary is fitted by its shape. The sphere phantom pushed
// sideways; its top's height measured with a constant 5 mm offset (a marker
// in another frame, a spirometer's volume that starts at 0).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "apps/cli_test_util.h"
#include "respira/calibration/calibration.h"

namespace respira::calibration {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

std::string Dir(const std::string& name) {
  const fs::path d = fs::path(RESPIRA_BINARY_DIR) / "tests" / "calibration_tmp" /
                     (name + "_" + std::to_string(static_cast<long>(::getpid())));
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

// Writes the sphere phantom and a configuration fitting its stiffness k to
// `top.z_m` at times t (values y), relative or not; returns its path.
std::string Config(const std::string& dir, const std::vector<double>& t, const std::vector<double>& y,
                   bool relative, double start) {
  if (!fs::exists(dir + "/sphere/scene.json")) {
    std::string out;
    EXPECT_EQ(respira::testing::RunRespira("phantom sphere --nodes 162 --out '" + dir + "/sphere'", &out), 0)
        << out;
  }
  std::ostringstream csv;
  csv.precision(17);
  csv << "time_s,top.z_m\n";
  for (size_t i = 0; i < t.size(); ++i) csv << t[i] << "," << y[i] << "\n";
  std::ofstream(dir + "/top.csv") << csv.str();
  Json data = {{"kind", "monitor"}, {"file", "top.csv"}, {"columns", {{"top.z_m", 1}}}, {"sigma", 1e-5}};
  if (relative) data["relative"] = true;
  const Json c = {{"format", "respira-calibration"},
                  {"version", 1},
                  {"scene", dir + "/sphere/scene.json"},
                  {"simulation", {{"duration_s", 0.1}, {"time_step_s", 0.001}}},
                  {"parameters",
                   {{{"name", "k"},
                     {"pointers", {"/regions/name=sphere/k_elasticity_N_per_m"}},
                     {"start", start},
                     {"lower", 200},
                     {"upper", 3000}}}},
                  {"data", {data}},
                  {"solver", {{"max_iterations", 20}}}};
  std::ofstream(dir + "/fit.json") << c.dump(1);
  return dir + "/fit.json";
}

TEST(CalibrationRelative, AConstantOffsetIsProfiledOutAndTheStiffnessRecovered) {
  const std::string dir = Dir("relative");
  std::vector<double> t;
  for (int i = 0; i <= 20; ++i) t.push_back(0.005 * i);
  // The truth's curve: residuals * sigma against zero data at k = 1000.
  Eigen::VectorXd r;
  {
    Calibration truth(LoadCalibrationConfig(Config(dir, t, std::vector<double>(t.size(), 0.0), false, 1000)));
    ASSERT_TRUE(truth.Residuals({1000}, Derivatives::kCentral, &r, nullptr));
  }
  std::vector<double> y(t.size());
  for (size_t i = 0; i < t.size(); ++i) y[i] = r(i) * 1e-5 + 0.005;  // 5 mm offset
  ASSERT_GT(r.maxCoeff() - r.minCoeff(), 10) << "the top moves by more than 10 sigma";
  // Absolute: the offset is 500 sigma at every row, even at the truth.
  {
    Calibration absolute(LoadCalibrationConfig(Config(dir, t, y, false, 1500)));
    Eigen::VectorXd ra;
    ASSERT_TRUE(absolute.Residuals({1000}, Derivatives::kCentral, &ra, nullptr));
    EXPECT_GT(ra.cwiseAbs().minCoeff(), 400);
  }
  // Relative: zero residuals at the truth, exact derivatives as central
  // differences, and the fit from 1.5x the truth finds it.
  Calibration fit(LoadCalibrationConfig(Config(dir, t, y, true, 1500)));
  Eigen::VectorXd r0, re, rc;
  Eigen::MatrixXd J, Jc;
  ASSERT_TRUE(fit.Residuals({1000}, Derivatives::kCentral, &r0, nullptr));
  EXPECT_LT(r0.cwiseAbs().maxCoeff(), 1e-6);
  ASSERT_TRUE(fit.Residuals({1300}, Derivatives::kExact, &re, &J));
  ASSERT_TRUE(fit.Residuals({1300}, Derivatives::kCentral, &rc, &Jc));
  EXPECT_LT((J - Jc).norm() / Jc.norm(), 1e-3)
      << "central differences carry their own error (measured 1.1e-4)";
  EXPECT_NEAR(re.sum(), 0.0, 1e-6 * re.cwiseAbs().sum()) << "the shifted residuals have zero mean";
  const CalibrationSummary s = fit.Solve();
  EXPECT_TRUE(s.converged) << s.message;
  EXPECT_NEAR(s.parameters[0].value / 1000, 1.0, 1e-3);
}

}  // namespace
}  // namespace respira::calibration
