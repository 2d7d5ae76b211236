// C3D writer: files read back by ReadC3d (positions to float precision, gaps,
// labels, rate, start time, unit) and refused input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"

namespace rd = respira::data_io;

namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("respira_c3d_write_" + std::to_string(static_cast<long>(::getpid())) + "_" + name))
      .string();
}

// 41 markers (labels of different lengths) on a breathing chest over 3 s at
// 50 Hz, 10% of the samples missing, starting at 0.4 s.
rd::MarkerTrajectories Recording() {
  rd::MarkerTrajectories m;
  const int points = 41, frames = 150;
  for (int p = 0; p < points; ++p)
    m.labels.push_back(p % 7 == 0 ? "STERNUM_" + std::to_string(p) : "M" + std::to_string(p));
  m.rate_hz = 50;
  m.start_time_s = 0.4;
  m.first_frame = 21;
  m.Resize(frames, points);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (int f = 0; f < frames; ++f)
    for (int p = 0; p < points; ++p) {
      if (u(rng) < 0.1) continue;
      const double a = 2 * M_PI * p / points, t = f / m.rate_hz;
      m.Set(f, p,
            Eigen::Vector3d(0.15 * std::cos(a), 0.11 * std::sin(a) + 0.005 * std::sin(2 * M_PI * t / 4),
                            0.4 - 0.01 * p));
    }
  return m;
}

TEST(C3dWrite, ReadBackToAMicrometreWithGapsLabelsRateAndStartTime) {
  const rd::MarkerTrajectories m = Recording();
  const std::string path = TempPath("a.c3d");
  rd::WriteC3d(path, m);
  const rd::C3dReadResult r = rd::ReadC3d(path);
  std::filesystem::remove(path);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  EXPECT_EQ(r.processor_type, 84);
  EXPECT_EQ(r.markers.labels, m.labels);
  EXPECT_DOUBLE_EQ(r.markers.rate_hz, 50);
  EXPECT_EQ(r.markers.first_frame, 21);
  EXPECT_NEAR(r.markers.start_time_s, 0.4, 1e-12);
  EXPECT_EQ(r.markers.source_units, "mm");
  ASSERT_EQ(r.markers.frames(), m.frames());
  ASSERT_EQ(r.markers.points(), m.points());
  EXPECT_EQ(r.markers.MissingSamples(), m.MissingSamples());
  EXPECT_GT(m.MissingSamples(), 0.05 * m.frames() * m.points());
  double worst = 0;
  for (int f = 0; f < m.frames(); ++f)
    for (int p = 0; p < m.points(); ++p) {
      ASSERT_EQ(r.markers.valid(f, p), m.valid(f, p)) << f << " " << p;
      if (m.valid(f, p)) worst = std::max(worst, (r.markers.Position(f, p) - m.Position(f, p)).norm());
    }
  EXPECT_LT(worst, 1e-6);
  const rd::C3dParameter* units = nullptr;
  for (const auto& p : r.parameters)
    if (p.group == "POINT" && p.name == "UNITS") units = &p;
  ASSERT_NE(units, nullptr);
  EXPECT_EQ(units->strings.at(0), "mm");
}

TEST(C3dWrite, MetreFilesReadBackInMetres) {
  const rd::MarkerTrajectories m = Recording();
  rd::C3dWriteOptions o;
  o.unit = rd::LengthUnit::kMetre;
  const rd::MarkerTrajectories r = rd::ParseC3d(rd::SerializeC3d(m, "m.c3d", o), "m.c3d");
  EXPECT_EQ(r.source_units, "m");
  for (int p = 0; p < m.points(); ++p) {
    if (!m.valid(0, p)) continue;
    EXPECT_LT((r.Position(0, p) - m.Position(0, p)).norm(), 1e-7);
  }
}

TEST(C3dWrite, RefusesWhatAC3dCannotHold) {
  auto error_of = [](const rd::MarkerTrajectories& m) {
    try {
      rd::SerializeC3d(m, "out.c3d");
    } catch (const rd::IoError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  rd::MarkerTrajectories m = Recording();
  m.rate_hz = 0;
  EXPECT_NE(error_of(m).find("out.c3d: POINT:RATE"), std::string::npos) << error_of(m);
  m = Recording();
  m.positions_m(3, 0) = NAN;
  m.valid(3, 0) = true;
  EXPECT_NE(error_of(m).find("not a finite float"), std::string::npos) << error_of(m);
  m = Recording();
  m.labels[2] = "";
  EXPECT_NE(error_of(m).find("POINT:LABELS"), std::string::npos) << error_of(m);
  rd::MarkerTrajectories big;
  big.rate_hz = 100;
  for (int p = 0; p < 300; ++p) big.labels.push_back("M" + std::to_string(p));
  big.Resize(2, 300);
  EXPECT_NE(error_of(big).find("POINT:USED"), std::string::npos) << error_of(big);
}

}  // namespace
