// `respira phantom rbc` then `respira simulate`, end to end: the optical
// tweezers staircase stretches the cell along x and narrows it along y at
// constant volume, and each plateau has settled.
#include <gtest/gtest.h>

#include "apps/cli_test_util.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

using respira::testing::Csv;
using respira::testing::ReadCsv;
using respira::testing::RunRespira;

class RbcPhantomCli : public respira::testing::CliTempDir {
 protected:
  RbcPhantomCli() : CliTempDir("respira_rbc_") {}
};

TEST_F(RbcPhantomCli, StaircaseStretchesAxiallyNarrowsTransverselyAtConstantVolume) {
  std::string out;
  ASSERT_EQ(RunRespira("phantom rbc --out '" + dir_ + "'", &out), 0) << out;
  ASSERT_EQ(RunRespira("simulate '" + dir_ + "/scene.json' --out '" + dir_ + "/run'", &out), 0) << out;

  std::ifstream pin(dir_ + "/protocol.json");
  const Json protocol = Json::parse(pin);
  const Json scene = Json::parse(std::ifstream(dir_ + "/scene.json"));
  const std::string description = scene.at("description").get<std::string>();
  EXPECT_NE(description.find("metres"), std::string::npos);
  EXPECT_NE(description.find("2e-10 N"), std::string::npos);

  const Csv csv = ReadCsv(dir_ + "/run/monitors.csv");
  ASSERT_GT(csv.rows.size(), 100u);
  const size_t t = csv.Col("time_s");
  const size_t xp = csv.Col(protocol["axial_diameter"]["plus"]), xm = csv.Col(protocol["axial_diameter"]["minus"]);
  const size_t yp = csv.Col(protocol["transverse_diameter"]["plus"]),
               ym = csv.Col(protocol["transverse_diameter"]["minus"]);
  const size_t vol = csv.Col(protocol["volume_column"]);
  auto axial = [&](const std::vector<double>& r) { return r[xp] - r[xm]; };
  auto transverse = [&](const std::vector<double>& r) { return r[yp] - r[ym]; };
  // The last monitor row at or before time_s.
  auto row_at = [&](double time_s) -> const std::vector<double>& {
    size_t best = 0;
    for (size_t i = 0; i < csv.rows.size(); ++i)
      if (csv.rows[i][t] <= time_s + 1e-12) best = i;
    return csv.rows[best];
  };

  // The volume is kept to 1e-9 relative at every sample.
  const double v0 = csv.rows.front()[vol];
  ASSERT_GT(v0, 80e-18);  // ~90 um^3 for a 7.8 um Evans-Fung cell
  for (const auto& r : csv.rows) EXPECT_NEAR(r[vol] / v0, 1.0, 1e-9) << "t = " << r[t];

  const Json& levels = protocol.at("levels");
  ASSERT_EQ(levels.size(), 5u);
  ASSERT_EQ(levels[0]["force_pN"].get<double>(), 0.0);
  double prev_axial = 0, prev_transverse = 0, prev_force = -1;
  for (size_t k = 0; k < levels.size(); ++k) {
    SCOPED_TRACE(k);
    const double force = levels[k]["force_N"];
    const double start = levels[k]["plateau_start_s"], end = levels[k]["plateau_end_s"];
    ASSERT_GT(force, prev_force);
    ASSERT_GT(end, start);
    const auto& r = row_at(end);
    EXPECT_GT(r[t], end - 0.01);  // a sample near the end of the plateau
    const double ax = axial(r), tr = transverse(r);
    if (k == 0) {
      EXPECT_NEAR(ax, 7.8e-6, 0.01 * 7.8e-6);
      EXPECT_NEAR(tr, 7.8e-6, 0.01 * 7.8e-6);
    } else {
      EXPECT_GT(ax, prev_axial + 0.05e-6);       // at least 50 nm more per 50 pN step
      EXPECT_LT(tr, prev_transverse - 0.005e-6);
    }
    // Settled: the diameters moved less than 5 nm over the last 0.05 s.
    const auto& before = row_at(end - 0.05);
    EXPECT_NEAR(axial(before), ax, 5e-9);
    EXPECT_NEAR(transverse(before), tr, 5e-9);
    prev_axial = ax;
    prev_transverse = tr;
    prev_force = force;
  }
}

}  // namespace
