// `respira phantom complex-object` then `respira simulate`, end to end, over
// one activation period (contraction, relaxation, rest): the compartment
// keeps its volume, the muscle shortens along its fibres and comes back, the
// remote tissue bulges out and comes back, the skin stays at its offset and
// the bone does not move. Thresholds come from the measured run stated below.
#include <gtest/gtest.h>

#include "apps/cli_test_util.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace {

using Json = nlohmann::json;

using respira::testing::Csv;
using respira::testing::ReadCsv;
using respira::testing::RunRespira;

class ComplexObjectPhantomCli : public respira::testing::CliTempDir {
 protected:
  ComplexObjectPhantomCli() : CliTempDir("respira_complex_object_") {}
};

size_t ArgMax(const std::vector<double>& v) { return std::max_element(v.begin(), v.end()) - v.begin(); }

TEST_F(ComplexObjectPhantomCli, ContractionShortensTheMuscleAndBulgesTheRemoteTissueThenBothComeBack) {
  std::string out;
  ASSERT_EQ(RunRespira("phantom complex-object --out '" + dir_ + "'", &out), 0) << out;
  {
    std::ifstream in(dir_ + "/scene.json");
    const Json scene = Json::parse(in);
    EXPECT_DOUBLE_EQ(scene["simulation"]["duration_s"].get<double>(), 1.0);  // one period by default
    ASSERT_EQ(scene["regions"].size(), 4u);
    EXPECT_EQ(scene["regions"][0]["kind"], "muscular");
    EXPECT_EQ(scene["regions"][1]["kind"], "rigid");
    EXPECT_EQ(scene["regions"][2]["kind"], "elastic");
    EXPECT_EQ(scene["regions"][3]["kind"], "layer");
    const Json& act = scene["regions"][0]["contraction"]["activation"]["periodic"];
    EXPECT_EQ(act["contraction_s"], act["relaxation_s"]);  // equal phases
    EXPECT_EQ(scene["compartments"][0]["regions"], Json::array({"muscle", "bone", "tissue"}));
  }
  ASSERT_EQ(RunRespira("simulate '" + dir_ + "/scene.json' --out '" + dir_ + "/run'", &out), 0) << out;
  const Csv csv = ReadCsv(dir_ + "/run/monitors.csv");
  ASSERT_GT(csv.rows.size(), 100u);
  const std::vector<double> t = csv.Column("time_s"), vol = csv.Column("body.volume_m3"),
                            muscle = csv.Column("muscle_tip.x_m"), tissue = csv.Column("tissue_tip.x_m"),
                            skin_r = csv.Column("skin_right.x_m"), skin_l = csv.Column("skin_left.x_m"),
                            bone_x = csv.Column("bone_top.x_m"), bone_z = csv.Column("bone_top.z_m"),
                            skin_v = csv.Column("skin.volume_m3");
  EXPECT_NEAR(t.back(), 1.0, 1e-9);  // one period
  for (double v : vol) ASSERT_NEAR(v / vol[0], 1.0, 1e-9);  // measured: 2.4e-15

  // Measured with the defaults (642 nodes, 1e-4 s step; activation rises
  // over 0-0.25 s, falls over 0.25-0.5 s, rests until 1 s): muscle_tip moves
  // +x (towards the bone) by 8.45 mm, most at 0.284 s (after a first 0.21 mm
  // outward as the fibres' pull bunches the cap), is still 5.12 mm in at
  // 0.5 s, 0.47 mm at 0.6 s, 0.012 mm at 0.75 s and 3e-5 mm at 1 s;
  // tissue_tip moves out by 5.61 mm, most at 0.288 s, back to 3.50, 0.47,
  // 0.012 and 3e-5 mm at the same times. The bounds leave margins.
  const size_t peak_m = ArgMax(muscle), peak_t = ArgMax(tissue);
  const double shortening = muscle[peak_m] - muscle[0];  // +x: towards the centre
  const double bulge = tissue[peak_t] - tissue[0];       // +x: outward, on the far side of the bone
  EXPECT_GT(shortening, 0.006);
  EXPECT_LT(shortening, 0.011);
  EXPECT_GT(bulge, 0.004);
  EXPECT_LT(bulge, 0.0075);
  // The extremes follow the activation's peak (0.25 s) closely.
  EXPECT_GT(t[peak_m], 0.2);
  EXPECT_LT(t[peak_m], 0.4);
  EXPECT_GT(t[peak_t], 0.2);
  EXPECT_LT(t[peak_t], 0.4);
  // Back after relaxation: within 1% of the excursion a quarter of a period
  // after the relaxation phase ends, and within 0.1% at the period's end.
  const size_t i075 = std::find_if(t.begin(), t.end(), [](double s) { return s >= 0.75 - 1e-9; }) - t.begin();
  ASSERT_LT(i075, t.size());
  EXPECT_LT(std::abs(muscle[i075] - muscle[0]), 0.01 * shortening);
  EXPECT_LT(std::abs(tissue[i075] - tissue[0]), 0.01 * bulge);
  EXPECT_LT(std::abs(muscle.back() - muscle[0]), 0.001 * shortening);
  EXPECT_LT(std::abs(tissue.back() - tissue[0]), 0.001 * bulge);
  // The skin stays at its offset (5 mm) outside both tips, within 1% of the
  // offset (measured: 3e-8 m), and encloses the body: its volume changes by
  // less than 0.5% (measured: -0.11% .. +0.01%) although the body deforms.
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_NEAR(skin_r[i] - tissue[i], 0.005, 5e-5) << "t = " << t[i];
    EXPECT_NEAR(muscle[i] - skin_l[i], 0.005, 5e-5) << "t = " << t[i];
    EXPECT_NEAR(skin_v[i] / skin_v[0], 1.0, 0.005) << "t = " << t[i];
    EXPECT_GT(skin_v[i], vol[i]);
  }
  // The bone is fixed.
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_EQ(bone_x[i], bone_x[0]);
    EXPECT_EQ(bone_z[i], bone_z[0]);
  }
  std::ifstream sin(dir_ + "/run/summary.json");
  const Json summary = Json::parse(sin);
  EXPECT_EQ(summary["termination_type"], "completed");
}

TEST_F(ComplexObjectPhantomCli, PostureSetsGravity) {
  for (const auto& [posture, g] : std::vector<std::pair<std::string, Json>>{
           {"none", Json::array({0.0, 0.0, 0.0})},
           {"supine", Json::array({0.0, -9.81, 0.0})},
           {"upright", Json::array({0.0, 0.0, -9.81})}}) {
    std::string out;
    const std::string d = dir_ + "/" + posture;
    ASSERT_EQ(RunRespira("phantom complex-object --nodes 162 --posture " + posture + " --out '" + d + "'", &out), 0)
        << out;
    std::ifstream in(d + "/scene.json");
    const Json scene = Json::parse(in);
    EXPECT_EQ(scene["environment"]["gravity_m_per_s2"], g) << posture;
  }
}

TEST_F(ComplexObjectPhantomCli, BadParametersNameTheOption) {
  const std::string base = "phantom complex-object --out '" + dir_ + "/x' ";
  for (const auto& [args, option] : std::vector<std::pair<std::string, std::string>>{
           {"--nodes 100", "--nodes"},
           {"--posture sideways", "--posture"},
           {"--max-contraction 1.5", "--max-contraction"},
           {"--bone-length-m 0.2", "--bone-length-m"},
           {"--length-m -1", "--length-m"},
           {"--contraction-s 0.6", "--period-s"},
           {"--relaxation-s -0.1", "--relaxation-s"},
           {"--muscle-k-N-per-m nan", "--muscle-k-N-per-m"}}) {
    std::string out;
    EXPECT_EQ(RunRespira(base + args, &out), 2) << args << ": " << out;
    EXPECT_NE(out.find(option), std::string::npos) << args << ": " << out;
  }
}

}  // namespace
