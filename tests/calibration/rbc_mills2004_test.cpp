// The red blood cell fitted to Mills et al. 2004 (issue 10, section 4):
// examples/calibration/rbc_mills2004.json run as a user would, with
// `respira calibrate`. Its scene and data are what
// examples/calibration/rbc_mills2004.sh writes from the published table
// (tests/data/rbc/mills2004_korali.txt); the fit must follow the table's 13
// axial and transverse diameters within their error bars.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "apps/cli_test_util.h"
#include "respira/calibration/calibration.h"
#include "respira/data_io/error.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

const fs::path kExamples = fs::path(RESPIRA_TEST_DATA_DIR) / ".." / ".." / "examples" / "calibration";

std::string TempDir(const std::string& name) {
  const fs::path d = fs::path(RESPIRA_BINARY_DIR) / "tests" / "calibration_tmp" /
                     (name + "_" + std::to_string(static_cast<long>(::getpid())));
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The table: per force level, the mean diameter and its error bar (m).
struct Level {
  double force_pN, mean_m[2], lo_m[2], hi_m[2];  // [0] axial, [1] transverse
};
std::vector<Level> Table() {
  std::ifstream in(fs::path(RESPIRA_TEST_DATA_DIR) / "rbc" / "mills2004_korali.txt");
  std::vector<Level> t;
  double f, dt, da, dt_lo, dt_hi, da_lo, da_hi;
  while (in >> f >> dt >> da >> dt_lo >> dt_hi >> da_lo >> da_hi)
    t.push_back({f, {da * 1e-6, dt * 1e-6}, {da_lo * 1e-6, dt_lo * 1e-6}, {da_hi * 1e-6, dt_hi * 1e-6}});
  return t;
}

TEST(RbcMills2004, ExampleFilesAreWhatItsScriptWrites) {
  // The committed scene and data are reproducible: the script's output now
  // is byte for byte what is committed.
  const std::string dir = TempDir("rbc_script");
  std::string out;
  const std::string cmd = "sh '" + (kExamples / "rbc_mills2004.sh").string() + "' '" + RESPIRA_CLI + "' '" + dir +
                          "' 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  for (const char* f : {"rbc_mills2004/scene.json", "rbc_mills2004/cell.ply", "rbc_mills2004/protocol.json",
                        "rbc_mills2004_axial.csv", "rbc_mills2004_transverse.csv"})
    EXPECT_EQ(Slurp(fs::path(dir) / f), Slurp(kExamples / f)) << f << " differs from the script's output";
  // The staircase is the table's 13 levels, on 4 um beads.
  const Json protocol = Json::parse(Slurp(kExamples / "rbc_mills2004" / "protocol.json"));
  const std::vector<Level> table = Table();
  ASSERT_EQ(table.size(), 13u);
  ASSERT_EQ(protocol.at("levels").size(), 13u);
  for (size_t k = 0; k < table.size(); ++k)
    EXPECT_DOUBLE_EQ(protocol["levels"][k]["force_pN"].get<double>(), table[k].force_pN) << k;
  EXPECT_DOUBLE_EQ(protocol.at("bead_diameter_m").get<double>(), 4e-6);
}

TEST(RbcMills2004, SigmaColumnGivesEachRowItsErrorBarAndRejectsNonPositiveOnes) {
  // The example's configuration with its data copied beside it, one sigma
  // per row from the file's sigma_m column.
  const std::string dir = TempDir("rbc_sigma");
  Json c = Json::parse(Slurp(kExamples / "rbc_mills2004.json"));
  c["scene"] = (kExamples / "rbc_mills2004" / "scene.json").string();
  const std::string axial = Slurp(kExamples / "rbc_mills2004_axial.csv");
  std::ofstream(dir + "/rbc_mills2004_axial.csv") << axial;
  std::ofstream(dir + "/rbc_mills2004_transverse.csv") << Slurp(kExamples / "rbc_mills2004_transverse.csv");
  std::ofstream(dir + "/fit.json") << c.dump(1);
  const respira::calibration::CalibrationConfig config =
      respira::calibration::LoadCalibrationConfig(dir + "/fit.json");
  ASSERT_EQ(config.data[0].sigma_per_row.size(), 13);
  const std::vector<Level> table = Table();
  for (int k = 0; k < 13; ++k)
    EXPECT_NEAR(config.data[0].sigma_per_row(k), 0.5 * (table[k].hi_m[0] - table[k].lo_m[0]), 1e-12) << k;
  // A zero sigma in data row 4 (text line 5) is an error naming the item.
  std::string bad = axial;
  size_t line = 0;
  for (int i = 0; i < 4; ++i) line = bad.find('\n', line) + 1;
  const size_t comma = bad.rfind(',', bad.find('\n', line));
  bad.replace(comma + 1, bad.find('\n', line) - comma - 1, "0");
  std::ofstream(dir + "/rbc_mills2004_axial.csv") << bad;
  try {
    respira::calibration::LoadCalibrationConfig(dir + "/fit.json");
    ADD_FAILURE() << "a zero sigma was accepted";
  } catch (const respira::data_io::IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("fit.json: /data/0/sigma: "), std::string::npos) << what;
    EXPECT_NE(what.find("rbc_mills2004_axial.csv: row 4: sigma must be positive and finite"), std::string::npos)
        << what;
  }
}

// The bar is an RMS diameter error <= 0.6 um over the table with
// every diameter inside its error bar. A shape memory alone cannot reach it:
// the linear law misses the axial curve (k alone: RMS 1.56 um, 8 of 13
// outside), and even strain-stiffened (k(e) = k (1 + (e/e0)^2): axial RMS
// 0.30 um) the cell hardly narrows (7.74 -> 7.3 um at 193 pN against the
// measured 4.26 um; transverse RMS 2.1 um), since nothing in it holds the
// membrane's area. The membrane law (sim/membrane.h) has in-plane shear and
// area elasticity: with Poisson ratio 0.5 and a weak shape memory keeping the
// mesh regular, its one modulus Et fits both diameters (examples/calibration/
// README.md).
TEST(RbcMills2004, FitFollowsBothDiametersWithinTheirErrorBars) {
  const std::string dir = TempDir("rbc_fit");
  std::string out;
  const int rc = respira::testing::RunRespira(
      "calibrate '" + (kExamples / "rbc_mills2004.json").string() + "' --out '" + dir + "/fit' --quiet", &out);
  ASSERT_EQ(rc, 0) << out;
  const Json c = Json::parse(Slurp(fs::path(dir) / "fit" / "calibration.json"));
  EXPECT_TRUE(c.at("converged").get<bool>()) << c.at("message");
  ASSERT_EQ(c.at("parameters").size(), 1u);
  const Json& et = c["parameters"][0];
  EXPECT_TRUE(et.at("identifiable").get<bool>());
  EXPECT_FALSE(et.at("at_bound").get<bool>());
  // Measured: Et = 7.13e-6 N/m (standard error 1.1e-6), i.e. a shear modulus
  // Et / (2 (1 + nu)) = 2.4 uN/m, within the range reported for red cells
  // (about 2-12 uN/m; Mills et al. 2004: 5.3 uN/m with a hyperelastic law).
  EXPECT_NEAR(et["value"].get<double>(), 7.13e-6, 0.1e-6);
  EXPECT_LE(et["ci95"][0].get<double>(), 7.13e-6);
  EXPECT_GE(et["ci95"][1].get<double>(), 7.13e-6);

  // Both items: rows [time_s, measured, simulated], one per force level.
  const std::vector<Level> table = Table();
  const Json& data = c.at("data");
  ASSERT_EQ(data.size(), 2u);
  const char* name[2] = {"axial", "transverse"};
  double ss_all = 0;
  for (int item = 0; item < 2; ++item) {
    const Json& rows = data[item].at("rows");
    ASSERT_EQ(rows.size(), table.size());
    double ss = 0;
    for (size_t k = 0; k < table.size(); ++k) {
      const double measured = rows[k][1], simulated = rows[k][2];
      EXPECT_NEAR(measured, table[k].mean_m[item], 1e-15);
      EXPECT_GE(simulated, table[k].lo_m[item]) << name[item] << " at " << table[k].force_pN << " pN";
      EXPECT_LE(simulated, table[k].hi_m[item]) << name[item] << " at " << table[k].force_pN << " pN";
      ss += (simulated - measured) * (simulated - measured);
    }
    ss_all += ss;
    EXPECT_LE(std::sqrt(ss / table.size()), 0.6e-6) << name[item] << " RMS (measured 0.37 / 0.35 um)";
  }
  EXPECT_LE(std::sqrt(ss_all / (2 * table.size())), 0.6e-6) << "RMS over the table (measured 0.36 um)";

  // Each plateau has settled where the data read it: the fitted run's
  // diameters move less than 10 nm (1% of the smallest error bar) over the
  // last 0.05 s of every plateau.
  const respira::testing::Csv run = respira::testing::ReadCsv(dir + "/fit/run/monitors.csv");
  const size_t t = run.Col("time_s"), xp = run.Col("x_plus.x_m"), xm = run.Col("x_minus.x_m"),
               yp = run.Col("y_plus.y_m"), ym = run.Col("y_minus.y_m");
  auto row_at = [&](double time_s) -> const std::vector<double>& {
    size_t best = 0;
    for (size_t i = 0; i < run.rows.size(); ++i)
      if (run.rows[i][t] <= time_s + 1e-9) best = i;
    return run.rows[best];
  };
  const Json protocol = Json::parse(Slurp(kExamples / "rbc_mills2004" / "protocol.json"));
  for (const Json& level : protocol.at("levels")) {
    const double end = level.at("plateau_end_s");
    const auto& a = row_at(end - 0.05);
    const auto& b = row_at(end);
    EXPECT_NEAR(b[xp] - b[xm], a[xp] - a[xm], 10e-9) << "axial, " << level["force_pN"] << " pN";
    EXPECT_NEAR(b[yp] - b[ym], a[yp] - a[ym], 10e-9) << "transverse, " << level["force_pN"] << " pN";
  }
}

}  // namespace
