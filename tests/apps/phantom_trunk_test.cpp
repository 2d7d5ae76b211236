// `respira phantom trunk` then `respira simulate`, end to end, on a coarse
// trunk (mean edge 20 mm) over the contraction phase and part of the
// relaxation: the run completes with the guard on, the abdominal compartment
// keeps its volume, and the diaphragm's contraction shows the breathing
// motions measured for these parameters (see the report in the commit).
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

class TrunkPhantomCli : public respira::testing::CliTempDir {
 protected:
  TrunkPhantomCli() : CliTempDir("respira_trunk_") {}
};

TEST_F(TrunkPhantomCli, WritesTheDocumentedParts) {
  std::string out;
  ASSERT_EQ(RunRespira("phantom trunk --out '" + dir_ + "' --mean-edge-m 0.02 --ribs 5", &out), 0) << out;
  std::ifstream in(dir_ + "/scene.json");
  const Json scene = Json::parse(in);
  EXPECT_DOUBLE_EQ(scene["simulation"]["duration_s"].get<double>(), 4.0);  // one breath
  int ribs = 0, hinges = 0;
  std::vector<std::string> names;
  for (const auto& r : scene["regions"]) {
    const std::string name = r["name"];
    names.push_back(name);
    if (name.rfind("rib_", 0) == 0) {
      ++ribs;
      EXPECT_EQ(r["kind"], "rigid");
      EXPECT_EQ(r["rigid"]["motion"], "free");
    }
  }
  for (const auto& j : scene["joints"]) hinges += j["type"] == "hinge";
  EXPECT_EQ(ribs, 10);
  EXPECT_EQ(hinges, 10);
  for (const char* part : {"spine", "sternum", "diaphragm", "abdomen", "lungs", "skin"})
    EXPECT_NE(std::find(names.begin(), names.end(), part), names.end()) << part;
  ASSERT_EQ(scene["compartments"].size(), 1u);
  EXPECT_EQ(scene["compartments"][0]["name"], "abdomen_compartment");
  EXPECT_EQ(scene["compartments"][0]["regions"], Json::array({"diaphragm", "abdomen"}));
  // Bad parameters are rejected with exit code 2.
  std::string bad;
  EXPECT_EQ(RunRespira("phantom trunk --out '" + dir_ + "/x' --ribs 1", &bad), 2) << bad;
  EXPECT_EQ(RunRespira("phantom trunk --out '" + dir_ + "/x' --posture sideways", &bad), 2) << bad;
}

TEST_F(TrunkPhantomCli, ContractionLowersTheDomePushesTheAbdomenOutRaisesTheRibsAndFillsTheLungs) {
  std::string out;
  ASSERT_EQ(RunRespira("phantom trunk --out '" + dir_ + "' --mean-edge-m 0.02", &out), 0) << out;
  ASSERT_EQ(RunRespira("simulate '" + dir_ + "/scene.json' --out '" + dir_ + "/run'", &out), 0)
      << out;
  const Csv csv = ReadCsv(dir_ + "/run/monitors.csv");
  ASSERT_GT(csv.rows.size(), 10u);
  const std::vector<double> t = csv.Column("time_s"), vol = csv.Column("abdomen_compartment.volume_m3"),
                            apex = csv.Column("apex.z_m"), front = csv.Column("abdomen_front.y_m"),
                            rib = csv.Column("lowest_rib_end.z_m"), lungs = csv.Column("lungs.volume_m3");
  for (double v : vol) EXPECT_NEAR(v / vol[0], 1.0, 1e-9);
  EXPECT_NEAR(t.back(), 4.0, 1e-9);  // one breath by default
  // Measured on this coarse trunk (2562 cavity nodes; see the phantom's
  // comment): apex down 15.2 mm at ~2 s and back to 0.3 mm, abdominal wall
  // out by 19 mm, lowest rib end up by 5.4 mm, lung volume up by 0.66 L.
  // The bounds below leave margins around those numbers.
  const double apex_min = *std::min_element(apex.begin(), apex.end());
  const double descent = apex[0] - apex_min;
  EXPECT_GT(descent, 0.010);
  EXPECT_LT(descent, 0.030);
  EXPECT_LT(std::abs(apex.back() - apex[0]), 0.05 * descent);  // back on relaxation
  EXPECT_GT(*std::max_element(front.begin(), front.end()) - front[0], 0.010);  // abdomen out (anterior, +y)
  EXPECT_GT(*std::max_element(rib.begin(), rib.end()) - rib[0], 0.003);       // anterior rib end up
  const double tidal_m3 = *std::max_element(lungs.begin(), lungs.end()) - lungs[0];
  EXPECT_GT(tidal_m3, 0.3e-3);
  EXPECT_LT(tidal_m3, 0.8e-3);
  std::ifstream sin(dir_ + "/run/summary.json");
  const Json summary = Json::parse(sin);
  EXPECT_EQ(summary["termination_type"], "completed");
}

}  // namespace
