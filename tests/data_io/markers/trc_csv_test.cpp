// TRC and marker CSV: hand-written files with known numbers, round trips
// through the writers (also of a real C3D recording), and bad input.
#include <cmath>
#include <filesystem>
#include <functional>
#include <unistd.h>
#include <string>

#include <gtest/gtest.h>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"

namespace rd = respira::data_io;

namespace {

std::filesystem::path TempDir() {
  return std::filesystem::temp_directory_path() / ("respira_markers_" + std::to_string(::getpid()));
}

std::string TempPath(const std::string& leaf) {
  std::filesystem::create_directories(TempDir());
  return (TempDir() / leaf).string();
}

// Removes the temporary directory when the test ends.
struct TempCleanup {
  ~TempCleanup() {
    std::error_code ec;
    std::filesystem::remove_all(TempDir(), ec);
  }
};

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const rd::IoError& e) {
    return e.what();
  }
  return "<no error>";
}

// OpenSim layout: tab-separated, names on line 4 followed by two empty cells,
// an empty line after X1.., empty fields for a missing sample.
const char* kTrc =
    "PathFileType\t4\t(X/Y/Z)\twalk.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
    "50.00\t50.00\t3\t2\tmm\t50.00\t10\t3\n"
    "Frame#\tTime\tSTER\t\t\tXIPH\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
    "\n"
    "10\t0.18\t100.5\t-20\t1500\t110\t-25\t1400\n"
    "11\t0.20\t101.5\t-21\t1501\t\t\t\n"
    "12\t0.22\t102.5\t-22\t1502\t112\t-27\t1402\n";

void ExpectSame(const rd::MarkerTrajectories& a, const rd::MarkerTrajectories& b, double tol_m) {
  ASSERT_EQ(a.labels, b.labels);
  ASSERT_EQ(a.frames(), b.frames());
  EXPECT_NEAR(a.rate_hz, b.rate_hz, 1e-9 * a.rate_hz);
  EXPECT_NEAR(a.start_time_s, b.start_time_s, 1e-12);
  ASSERT_TRUE(a.valid == b.valid);
  for (int f = 0; f < a.frames(); ++f)
    for (int p = 0; p < a.points(); ++p)
      if (a.valid(f, p)) {
        ASSERT_LE((a.Position(f, p) - b.Position(f, p)).cwiseAbs().maxCoeff(), tol_m) << f << " " << p;
      } else {
        ASSERT_TRUE(b.Position(f, p).array().isNaN().all());
      }
}

}  // namespace

TEST(TrcRead, HandWrittenFile) {
  std::vector<std::string> warnings;
  const rd::MarkerTrajectories m = rd::ParseTrc(kTrc, "walk.trc", &warnings);
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(m.labels, (std::vector<std::string>{"STER", "XIPH"}));
  EXPECT_EQ(m.frames(), 3);
  EXPECT_EQ(m.rate_hz, 50.0);
  EXPECT_EQ(m.first_frame, 10);
  EXPECT_DOUBLE_EQ(m.start_time_s, 0.18);
  EXPECT_EQ(m.source_units, "mm");
  EXPECT_DOUBLE_EQ(m.positions_m(0, 0), 0.1005);
  EXPECT_DOUBLE_EQ(m.positions_m(2, 5), 1.402);
  EXPECT_FALSE(m.valid(1, 1));
  EXPECT_TRUE(std::isnan(m.positions_m(1, 3)));
  EXPECT_EQ(m.MissingSamples(), 1);
  EXPECT_NEAR(m.ValidSumM(), (100.5 - 20 + 1500 + 110 - 25 + 1400 + 101.5 - 21 + 1501 + 102.5 - 22 + 1502 + 112 - 27 +
                              1402) * 1e-3, 1e-12);
}

TEST(TrcRead, NumFramesMismatchWarnsAndUnitsConvert) {
  std::string t = kTrc;
  t.replace(t.find("50.00\t50.00\t3\t2\tmm"), 18, "50.00\t50.00\t9\t2\tcm");
  std::vector<std::string> warnings;
  const rd::MarkerTrajectories m = rd::ParseTrc(t, "w.trc", &warnings);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("NumFrames is 9"), std::string::npos);
  EXPECT_DOUBLE_EQ(m.positions_m(0, 0), 1.005);
}

TEST(TrcRead, BadInputNamesLineAndColumn) {
  std::string t = kTrc;
  t.replace(t.find("101.5"), 5, "10x.5");
  EXPECT_NE(ErrorOf([&] { rd::ParseTrc(t, "w.trc"); }).find("w.trc: line 8, column 3: '10x.5' is not a number"),
            std::string::npos);
  t = kTrc;
  t.replace(t.find("\tmm\t"), 4, "\tft\t");
  EXPECT_NE(ErrorOf([&] { rd::ParseTrc(t, "w.trc"); }).find("unknown length unit 'ft'"), std::string::npos);
  t = kTrc;
  t.replace(t.find("XIPH"), 4, "    ");
  EXPECT_NE(ErrorOf([&] { rd::ParseTrc(t, "w.trc"); }).find("line 4: names 1 markers but NumMarkers is 2"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { rd::ParseTrc("hello\n", "w.trc"); }).find("not a TRC file"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { rd::ParseTrc(std::string(kTrc).substr(0, 60), "w.trc"); }).find("truncated"),
            std::string::npos);
  t = std::string(kTrc) + "13\t0.24\t1\t2\t3\t4\t5\t6\t7\n";
  EXPECT_NE(ErrorOf([&] { rd::ParseTrc(t, "w.trc"); }).find("line 10, column 9"), std::string::npos);
}

TEST(TrcWrite, RoundTripInMillimetresAndMetres) {
  TempCleanup cleanup;
  const rd::MarkerTrajectories m = rd::ParseTrc(kTrc, "walk.trc");
  for (rd::LengthUnit u : {rd::LengthUnit::kMillimetre, rd::LengthUnit::kMetre}) {
    const std::string path = TempPath("rt.trc");
    rd::WriteTrc(path, m, u);
    const rd::MarkerTrajectories back = rd::ReadTrc(path);
    ExpectSame(m, back, 1e-15);
    EXPECT_EQ(back.first_frame, 10);
    EXPECT_EQ(back.source_units, rd::LengthUnitToString(u));
  }
}

TEST(TrcWrite, RoundTripOfARealC3dRecording) {
  TempCleanup cleanup;
  const rd::MarkerTrajectories m =
      rd::ReadC3d(std::string(RESPIRA_TEST_DATA_DIR) + "/c3d/Vicon.c3d").markers;
  const std::string path = TempPath("vicon.trc");
  rd::WriteTrc(path, m);
  const rd::MarkerTrajectories back = rd::ReadTrc(path);
  ExpectSame(m, back, 1e-15);
  EXPECT_EQ(back.MissingSamples(), 305);
  EXPECT_NEAR(back.ValidSumM(), m.ValidSumM(), 1e-9 * m.ValidSumM());
}

TEST(MarkerCsvRead, HandWrittenFileWithMixedUnits) {
  const std::string csv =
      "time_s,STER.x_m,STER.y_m,STER.z_m,\"T1,top\".x_mm,\"T1,top\".y_mm,\"T1,top\".z_mm\n"
      "1.00,0.1,0.2,1.5,100,200,1400\n"
      "1.01,0.11,0.21,1.51,,,\n"
      "1.02,0.12,0.22,1.52,NaN,201,1402\n";
  const rd::MarkerTrajectories m = rd::ParseMarkerCsv(csv, "m.csv");
  EXPECT_EQ(m.labels, (std::vector<std::string>{"STER", "T1,top"}));
  EXPECT_EQ(m.frames(), 3);
  EXPECT_NEAR(m.rate_hz, 100.0, 1e-9);
  EXPECT_DOUBLE_EQ(m.start_time_s, 1.0);
  EXPECT_DOUBLE_EQ(m.positions_m(0, 5), 1.4);
  EXPECT_DOUBLE_EQ(m.positions_m(2, 2), 1.52);
  EXPECT_FALSE(m.valid(1, 1));
  EXPECT_FALSE(m.valid(2, 1));  // one NaN coordinate makes the sample missing
  EXPECT_EQ(m.MissingSamples(), 2);
}

TEST(MarkerCsvRead, BadInput) {
  EXPECT_NE(ErrorOf([] { rd::ParseMarkerCsv("", "m.csv"); }).find("m.csv: empty file"), std::string::npos);
  EXPECT_NE(ErrorOf([] { rd::ParseMarkerCsv("t,a.x_m,a.y_m,a.z_m\n", "m.csv"); }).find("expected time_s"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { rd::ParseMarkerCsv("time_s,a.x_m,a.y_m,a.z_in\n", "m.csv"); }).find("line 1, column 4"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { rd::ParseMarkerCsv("time_s,a.x_m,a.z_m,a.y_m\n", "m.csv"); }).find("column 3"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { rd::ParseMarkerCsv("time_s,a.x_m,a.y_m,a.z_m\n0,1,2,3\n0.1,1,2\n", "m.csv"); })
                .find("line 3: has 3 cells"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { rd::ParseMarkerCsv("time_s,a.x_m,a.y_m,a.z_m\n0,1,2,3\n0.1,1,two,3\n", "m.csv"); })
                .find("line 3, column 3: 'two' is not a number"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { rd::ParseMarkerCsv("time_s,a.x_m,a.y_m,a.z_m\n0,1,2,3\n0.1,1,2,3\n0.3,1,2,3\n", "m.csv"); })
                .find("uniformly sampled"),
            std::string::npos);
}

TEST(MarkerCsvWrite, RoundTripOfARealC3dRecording) {
  TempCleanup cleanup;
  const rd::MarkerTrajectories m =
      rd::ReadC3d(std::string(RESPIRA_TEST_DATA_DIR) + "/c3d/Qualisys.c3d").markers;
  for (rd::LengthUnit u : {rd::LengthUnit::kMetre, rd::LengthUnit::kMillimetre}) {
    const std::string path = TempPath("qualisys.csv");
    rd::WriteMarkerCsv(path, m, u);
    EXPECT_FALSE(std::filesystem::exists(path + ".tmp-" + std::to_string(::getpid())));
    const rd::MarkerTrajectories back = rd::ReadMarkers(path);
    ExpectSame(m, back, 1e-15);
    EXPECT_EQ(back.first_frame, 1);  // CSV has no frame numbers
  }
  // Missing samples survive as empty cells.
  rd::MarkerTrajectories v = rd::ReadC3d(std::string(RESPIRA_TEST_DATA_DIR) + "/c3d/Vicon.c3d").markers;
  const rd::MarkerTrajectories back = rd::ParseMarkerCsv(rd::SerializeMarkerCsv(v), "v.csv");
  ExpectSame(v, back, 0.0);
  EXPECT_EQ(back.MissingSamples(), 305);
}
