// `respira phantom trunk` then `respira simulate`, end to end: the scene has
// the documented parts; the default trunk's breath (issue 3's inequalities:
// dome down 10-30 mm and back within 5%, abdomen out, rib ends up,
// compartment volume to 1e-9, tidal volume 0.3-0.8 L) with the guard on;
// and the volume/pressure loop of a slow breath grows with the viscosity.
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
  // Deterministic: the same parameters give the same files, byte for byte.
  std::string again;
  ASSERT_EQ(RunRespira("phantom trunk --out '" + dir_ + "/again' --mean-edge-m 0.02 --ribs 5", &again), 0) << again;
  auto bytes = [](const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  };
  for (const char* file : {"scene.json", "diaphragm.ply", "abdomen.ply", "lungs.ply", "skin.ply", "rib_L03.ply"})
    EXPECT_EQ(bytes(dir_ + "/" + file), bytes(dir_ + "/again/" + file)) << file;
  // The abdominal wall: posterior part fixed, the rest held by LAFs.
  ASSERT_EQ(scene["loads"].size(), 1u);
  EXPECT_EQ(scene["loads"][0]["type"], "laf");
  EXPECT_EQ(scene["constraints"][1]["name"], "posterior_abdominal_wall");
  // Bad parameters are rejected with exit code 2.
  std::string bad;
  EXPECT_EQ(RunRespira("phantom trunk --out '" + dir_ + "/x' --ribs 1", &bad), 2) << bad;
  EXPECT_EQ(RunRespira("phantom trunk --out '" + dir_ + "/x' --posture sideways", &bad), 2) << bad;
  bad.clear();
  EXPECT_EQ(RunRespira("phantom trunk --out '" + dir_ + "/x' --wall-k-N-per-m -1", &bad), 2) << bad;
  EXPECT_NE(bad.find("--wall-k-N-per-m"), std::string::npos) << bad;
  bad.clear();
  EXPECT_EQ(RunRespira("phantom trunk --out '" + dir_ + "/x' --mean-edge-m 1e-5", &bad), 2) << bad;
  EXPECT_NE(bad.find("--mean-edge-m"), std::string::npos) << bad;
  bad.clear();
  EXPECT_EQ(RunRespira("phantom trunk --out '" + dir_ + "/x' --width-m 0.05", &bad), 2) << bad;
  EXPECT_NE(bad.find("--width-m: must be in [0.15, 0.6] m"), std::string::npos) << bad;
}

// The mean edge (m) of a mesh, as `respira info --json` reports it.
double MeanEdge(const std::string& mesh) {
  std::string out;
  if (RunRespira("info '" + mesh + "' --json", &out) != 0) return NAN;
  return Json::parse(out)["mean_edge_length_m"].get<double>();
}

// The default trunk (no options: mean edge <= 10 mm, 1 ms step, one 4 s
// breath), end to end. Measured (2026-12-13, 14.1k nodes): apex down 20.0 mm
// at 1.5 s and back to 0.17 mm (0.9%); anterior abdominal wall out 3.5 mm
// and back; anterior end of the lowest rib up 10.4 mm, of the middle rib
// 3.8 mm; tidal volume 0.50 L, 0.03 L above rest at 4 s; compartment
// pressure up to 85 Pa; compartment volume constant to 2e-15.
TEST_F(TrunkPhantomCli, DefaultBreathLowersTheDomePushesTheAbdomenOutRaisesTheRibsAndFillsTheLungs) {
  std::string out;
  ASSERT_EQ(RunRespira("phantom trunk --out '" + dir_ + "'", &out), 0) << out;
  for (const char* part : {"diaphragm", "abdomen", "lungs", "skin"}) {
    const double edge = MeanEdge(dir_ + "/" + part + ".ply");
    EXPECT_LE(edge, 0.010) << part;
    EXPECT_GT(edge, 0.008) << part;  // and not much finer than asked
  }
  ASSERT_EQ(RunRespira("simulate '" + dir_ + "/scene.json' --out '" + dir_ + "/run'", &out), 0) << out;
  std::ifstream sin(dir_ + "/run/summary.json");
  const Json summary = Json::parse(sin);
  EXPECT_EQ(summary["termination_type"], "completed");
  EXPECT_DOUBLE_EQ(summary["time_step_s"].get<double>(), 1e-3);
  const Csv csv = ReadCsv(dir_ + "/run/monitors.csv");
  ASSERT_GT(csv.rows.size(), 10u);
  const std::vector<double> t = csv.Column("time_s"), vol = csv.Column("abdomen_compartment.volume_m3"),
                            p = csv.Column("abdomen_compartment.pressure_Pa"), apex = csv.Column("apex.z_m"),
                            front = csv.Column("abdomen_front.y_m"), rib = csv.Column("lowest_rib_end.z_m"),
                            mid_rib = csv.Column("rib_end.z_m"), lungs = csv.Column("lungs.volume_m3");
  for (double v : vol) EXPECT_NEAR(v / vol[0], 1.0, 1e-9);
  EXPECT_NEAR(t.back(), 4.0, 1e-9);  // one breath by default
  const double descent = apex[0] - *std::min_element(apex.begin(), apex.end());
  EXPECT_GT(descent, 0.010);
  EXPECT_LT(descent, 0.030);
  EXPECT_LT(std::abs(apex.back() - apex[0]), 0.05 * descent);  // back on relaxation
  const double out_m = *std::max_element(front.begin(), front.end()) - front[0];
  EXPECT_GT(out_m, 0.002);                                   // abdomen out (anterior, +y)
  EXPECT_LT(std::abs(front.back() - front[0]), 0.1 * out_m);  // and back
  EXPECT_GT(*std::max_element(rib.begin(), rib.end()) - rib[0], 0.005);          // anterior rib ends up
  EXPECT_GT(*std::max_element(mid_rib.begin(), mid_rib.end()) - mid_rib[0], 0.002);
  const double tidal_m3 = *std::max_element(lungs.begin(), lungs.end()) - lungs[0];
  EXPECT_GT(tidal_m3, 0.3e-3);
  EXPECT_LT(tidal_m3, 0.8e-3);
  EXPECT_LT(std::abs(lungs.back() - lungs[0]), 0.15 * tidal_m3);
  EXPECT_GT(*std::max_element(p.begin(), p.end()), 20.0);  // the abdomen is compressed on inspiration
}

// The volume/pressure loop of a slow (quasi-static: 8 s period, 3 s
// contraction, 3 s relaxation) breath, area = closed integral of p dV with
// V the lung volume and p the compartment pressure, grows with the medium's
// viscosity (c_i = m_i / tau: tau 0.8, 0.2, 0.05 s). Coarse trunk (20 mm).
// Measured (2026-12-13): 0.98, 2.36 and 5.00 mJ.
TEST_F(TrunkPhantomCli, SlowCycleLoopAreaGrowsWithViscosity) {
  std::vector<double> area;
  for (const char* tau : {"0.8", "0.2", "0.05"}) {
    const std::string d = dir_ + "/tau_" + tau;
    std::string out;
    ASSERT_EQ(RunRespira("phantom trunk --out '" + d + "' --mean-edge-m 0.02 --period-s 8 --contraction-s 3 "
                         "--relaxation-s 3 --duration-s 8 --damping-time-s " + tau, &out), 0) << out;
    ASSERT_EQ(RunRespira("simulate '" + d + "/scene.json' --out '" + d + "/run'", &out), 0) << out;
    const Csv csv = ReadCsv(d + "/run/monitors.csv");
    const std::vector<double> V = csv.Column("lungs.volume_m3"), p = csv.Column("abdomen_compartment.pressure_Pa");
    ASSERT_GT(V.size(), 100u);
    double a = 0.5 * (p.back() + p[0]) * (V[0] - V.back());  // closes the loop
    for (size_t i = 0; i + 1 < V.size(); ++i) a += 0.5 * (p[i] + p[i + 1]) * (V[i + 1] - V[i]);
    area.push_back(a);
  }
  EXPECT_GT(area[0], 0.0);
  EXPECT_GT(area[1], 1.5 * area[0]) << area[0] << " " << area[1];
  EXPECT_GT(area[2], 1.5 * area[1]) << area[1] << " " << area[2];
}

// Issue 12 item 3: the trunk with --lung-mechanics (20 mm mesh, one 4 s
// breath, end-expiratory lungs of 2.81 L) runs stably; the pleural pressure starts at the rest value
// (-5 cmH2O), falls on inspiration (more negative) by a swing of the order
// of the textbook 2.5-5 cmH2O and comes back; the flow is positive while the
// lungs fill; the transdiaphragmatic pressure rises with the contraction.
// Measured values: docs/PHYSIOLOGY.md.
TEST_F(TrunkPhantomCli, LungMechanicsGiveANegativePleuralPressureThatSwingsOnInspiration) {
  std::string out;
  ASSERT_EQ(RunRespira("phantom trunk --lung-mechanics --mean-edge-m 0.02 --out '" + dir_ + "'", &out), 0) << out;
  ASSERT_EQ(RunRespira("simulate '" + dir_ + "/scene.json' --out '" + dir_ + "/run'", &out), 0) << out;
  std::ifstream sin(dir_ + "/run/summary.json");
  const Json summary = Json::parse(sin);
  EXPECT_EQ(summary["termination_type"], "completed");
  const Csv csv = ReadCsv(dir_ + "/run/monitors.csv");
  const std::vector<double> t = csv.Column("time_s"), V = csv.Column("lungs.volume_m3"),
                            ppl = csv.Column("lungs.pleural_pressure_Pa"), q = csv.Column("lungs.flow_m3_per_s"),
                            palv = csv.Column("lungs.alveolar_pressure_Pa"),
                            pdi = csv.Column("lungs.transdiaphragmatic_pressure_Pa");
  ASSERT_GT(t.size(), 100u);
  EXPECT_NEAR(t.back(), 4.0, 1e-9);
  const double cmH2O = 98.0665;
  EXPECT_NEAR(ppl[0], -5 * cmH2O, 1e-6);
  const size_t i_max = std::max_element(V.begin(), V.end()) - V.begin();
  const double tidal = V[i_max] - V[0];
  EXPECT_GT(tidal, 0.1e-3);
  const double most_negative = *std::min_element(ppl.begin(), ppl.end());
  const double swing = ppl[0] - most_negative;
  EXPECT_GT(swing, 0.5 * cmH2O);  // inspiration makes it more negative
  EXPECT_LT(swing, 15 * cmH2O);   // of the order of quiet breathing's 2.5-5 cmH2O
  for (double p : ppl) EXPECT_LT(p, 0.0);  // never above atmospheric in quiet breathing
  EXPECT_LT(std::abs(ppl.back() - ppl[0]), 0.3 * swing);  // back at the end of the breath
  // Filling: positive flow before the volume peak, alveolar pressure below the mouth's.
  const size_t i_fill = i_max / 2;
  EXPECT_GT(q[i_fill], 0.0);
  EXPECT_LT(palv[i_fill], 0.0);
  EXPECT_GT(*std::max_element(pdi.begin(), pdi.end()), pdi[0] + 0.5 * cmH2O);
}

// Issue 12 item 4: with bucket-handle hinge axes (the lowest rib's turned
// 90 degrees from lateral to antero-posterior, graded as (i / (N - 1))^2 up
// the cage) and a zone of apposition (the dome's lateral part linked to the
// lower ribs), the lower rib cage's transverse diameter (lower_rib_R.x_m -
// lower_rib_L.x_m, the lowest ribs' lateral points) grows by the quiet
// breathing's 2-5 mm on the 20 mm trunk and comes back; with the pump-handle
// default it hardly moves. Measured (2026-12-21): 3.43 mm (back to
// -0.03 mm) against 0.03 mm.
TEST_F(TrunkPhantomCli, BucketHandleRibsAndTheZoneOfAppositionWidenTheLowerRibCage) {
  std::vector<double> widening, back;
  for (const char* ribs : {"", " --bucket-handle-deg 90 --apposition-link-k-N-per-m 5"}) {
    const std::string d = dir_ + "/ribs" + std::to_string(widening.size());
    std::string out;
    ASSERT_EQ(RunRespira("phantom trunk --mean-edge-m 0.02 --out '" + d + "'" + ribs, &out), 0) << out;
    ASSERT_EQ(RunRespira("simulate '" + d + "/scene.json' --out '" + d + "/run'", &out), 0) << out;
    const Csv csv = ReadCsv(d + "/run/monitors.csv");
    const std::vector<double> right = csv.Column("lower_rib_R.x_m"), left = csv.Column("lower_rib_L.x_m");
    ASSERT_GT(right.size(), 100u);
    double widest = 0;
    for (size_t i = 0; i < right.size(); ++i) widest = std::max(widest, (right[i] - left[i]) - (right[0] - left[0]));
    widening.push_back(widest);
    back.push_back((right.back() - left.back()) - (right[0] - left[0]));
  }
  EXPECT_LT(widening[0], 0.5e-3);  // pump handle: the lateral points hardly move
  EXPECT_GT(widening[1], 2e-3);
  EXPECT_LT(widening[1], 5e-3);
  EXPECT_LT(std::abs(back[1]), 0.1 * widening[1]);
}

}  // namespace
