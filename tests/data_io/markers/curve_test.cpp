// Curve CSV: unit spellings, conversion to SI, the simulator's monitors.csv
// header, and bad input.
#include <cmath>
#include <filesystem>
#include <functional>

#include <gtest/gtest.h>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/curve.h"
#include "respira/data_io/error.h"

namespace rd = respira::data_io;

namespace {
std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const rd::IoError& e) {
    return e.what();
  }
  return "<no error>";
}
}  // namespace

TEST(CurveRead, UnderscoreUnitsToSi) {
  const rd::Curve c = rd::ParseCurveCsv(
      "time_s,volume_L,pressure_cmH2O,flow_L_per_s\n"
      "0,0.5,5,0.25\n"
      "0.5,1.25,10,-0.5\n",
      "c.csv");
  EXPECT_EQ(c.names, (std::vector<std::string>{"time", "volume", "pressure", "flow"}));
  EXPECT_EQ(c.si_units, (std::vector<std::string>{"s", "m3", "Pa", "m3_per_s"}));
  ASSERT_EQ(c.rows(), 2);
  EXPECT_DOUBLE_EQ(c.values(1, 0), 0.5);
  EXPECT_DOUBLE_EQ(c.values(0, 1), 0.5e-3);
  EXPECT_DOUBLE_EQ(c.values(1, 1), 1.25e-3);
  EXPECT_DOUBLE_EQ(c.values(0, 2), 5 * 98.0665);
  EXPECT_DOUBLE_EQ(c.values(1, 2), 980.665);
  EXPECT_DOUBLE_EQ(c.values(1, 3), -0.5e-3);
  EXPECT_EQ(c.Column("pressure"), 2);
  EXPECT_EQ(c.Column("pressure_cmH2O"), 2);
  EXPECT_EQ(c.Column("nope"), -1);
}

TEST(CurveRead, BracketUnitsToSi) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("respira_curve_" + std::to_string(::getpid()) + ".csv")).string();
  rd::WriteFileAtomically(path,
                          "# spirometer export\n"
                          "time (ms), volume [mL], pressure [kPa], pleural (mmHg), v2 (m^3), p2 [cm H2O]\n"
                          "250, 1500, 0.5, -3, 2e-3, 1\r\n"
                          "\n"
                          "500, 1750.5, 1, -4.5, 0.001, 2\r\n");
  const rd::Curve c = rd::ReadCurveCsv(path);
  EXPECT_EQ(c.names, (std::vector<std::string>{"time", "volume", "pressure", "pleural", "v2", "p2"}));
  EXPECT_EQ(c.si_units, (std::vector<std::string>{"s", "m3", "Pa", "Pa", "m3", "Pa"}));
  EXPECT_EQ(c.file_units[1], "mL");
  ASSERT_EQ(c.rows(), 2);
  EXPECT_DOUBLE_EQ(c.values(0, 0), 0.25);
  EXPECT_DOUBLE_EQ(c.values(1, 1), 1.7505e-3);
  EXPECT_DOUBLE_EQ(c.values(0, 2), 500.0);
  EXPECT_DOUBLE_EQ(c.values(1, 3), -4.5 * 133.322);
  EXPECT_DOUBLE_EQ(c.values(0, 4), 2e-3);
  EXPECT_DOUBLE_EQ(c.values(1, 5), 2 * 98.0665);
  std::filesystem::remove(path);
}

TEST(CurveRead, SimulatorMonitorsHeader) {
  const rd::Curve c = rd::ParseCurveCsv(
      "step,time_s,sphere.volume_m3,sphere.pressure_Pa,sphere.kinetic_energy_J,sphere.centroid_x_m,"
      "spring.k_N_per_m,body.accel_m_per_s2\n"
      "0,0,1e-3,101325,0,0.5,200,-9.81\n",
      "monitors.csv");
  EXPECT_EQ(c.names, (std::vector<std::string>{"step", "time", "sphere.volume", "sphere.pressure",
                                               "sphere.kinetic_energy", "sphere.centroid_x", "spring.k",
                                               "body.accel"}));
  EXPECT_EQ(c.si_units, (std::vector<std::string>{"1", "s", "m3", "Pa", "J", "m", "N_per_m", "m_per_s2"}));
  EXPECT_DOUBLE_EQ(c.values(0, 3), 101325.0);
  EXPECT_DOUBLE_EQ(c.values(0, 7), -9.81);
  EXPECT_EQ(c.Column("sphere.centroid_x"), 5);
}

TEST(CurveRead, BadInputNamesFileLineColumn) {
  EXPECT_NE(ErrorOf([] { rd::ParseCurveCsv("", "c.csv"); }).find("c.csv: empty file"), std::string::npos);
  EXPECT_NE(ErrorOf([] { rd::ParseCurveCsv("time_s,volume_gallons\n", "c.csv"); })
                .find("c.csv: line 1, column 2: no known unit in 'volume_gallons'"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { rd::ParseCurveCsv("time_s,volume_L\n0,1\n1,abc\n", "c.csv"); })
                .find("c.csv: line 3, column 2 (volume): 'abc' is not a number"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { rd::ParseCurveCsv("time_s,volume_L\n0,1\n1\n", "c.csv"); })
                .find("c.csv: line 3: has 1 cells, the header has 2 (ragged row)"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { rd::ParseCurveCsv("time_s,volume_L\n0,\n", "c.csv"); }).find("line 2, column 2 (volume): empty cell"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { rd::ReadCurveCsv("/nonexistent/c.csv"); }).find("no such file"), std::string::npos);
}
