// `respira phantom trunk --tissue membrane` then `respira simulate` (issue 12
// item 2): the diaphragm and the abdomen on the membrane law with physical
// moduli, the contraction and the rim links per unit area and length, no
// spring anchored in space. The same moduli give the same breath at 20, 14
// and 10 mm meshes (tidal volume within 3%), and the breath is physiological.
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

class TrunkMembraneCli : public respira::testing::CliTempDir {
 protected:
  TrunkMembraneCli() : CliTempDir("respira_trunk_membrane_") {}
};

Json ReadJson(const std::string& path) {
  std::ifstream in(path);
  return Json::parse(in);
}

struct Breath {
  double tidal_m3 = 0, end_m3 = 0, descent_m = 0, apex_back_m = 0, front_out_m = 0, front_back_m = 0,
         lowest_rib_up_m = 0, max_volume_error = 0, max_pressure_Pa = 0;
};

Breath Measure(const std::string& run) {
  const Csv csv = ReadCsv(run + "/monitors.csv");
  const std::vector<double> vol = csv.Column("abdomen_compartment.volume_m3"),
                            p = csv.Column("abdomen_compartment.pressure_Pa"), apex = csv.Column("apex.z_m"),
                            front = csv.Column("abdomen_front.y_m"), rib = csv.Column("lowest_rib_end.z_m"),
                            lungs = csv.Column("lungs.volume_m3");
  Breath b;
  b.tidal_m3 = *std::max_element(lungs.begin(), lungs.end()) - lungs[0];
  b.end_m3 = lungs.back() - lungs[0];
  b.descent_m = apex[0] - *std::min_element(apex.begin(), apex.end());
  b.apex_back_m = apex.back() - apex[0];
  b.front_out_m = *std::max_element(front.begin(), front.end()) - front[0];
  b.front_back_m = front.back() - front[0];
  b.lowest_rib_up_m = *std::max_element(rib.begin(), rib.end()) - rib[0];
  for (double v : vol) b.max_volume_error = std::max(b.max_volume_error, std::abs(v / vol[0] - 1));
  b.max_pressure_Pa = *std::max_element(p.begin(), p.end());
  return b;
}

// The scene: no LAF load and no link to the mediastinum (nothing anchored
// in space), both regions with a membrane and no shape memory, and rim links
// whose stiffnesses add up to the stiffness per metre times the rim's length
// (the dome's rim is the ellipse of semi-axes a_d = 0.14, b_d = 0.09 m for
// the default 0.32 x 0.22 m trunk; Ramanujan's perimeter 0.7311 m; the
// inscribed polygon of 20 mm edges is 0.14% shorter).
TEST_F(TrunkMembraneCli, SceneHasMembranesAndNoSpringAnchoredInSpace) {
  std::string out;
  ASSERT_EQ(RunRespira("phantom trunk --tissue membrane --mean-edge-m 0.02 --rim-link-k-N-per-m2 1e4 --out '" +
                           dir_ + "'",
                       &out),
            0)
      << out;
  const Json scene = ReadJson(dir_ + "/scene.json");
  EXPECT_FALSE(scene.contains("loads"));
  double rim_k = 0;
  int rim_links = 0;
  for (const Json& l : scene["links"]) {
    EXPECT_NE(l["region_b"], "mediastinum") << l["name"];
    if (l["name"].get<std::string>().rfind("rim_", 0) == 0) {
      rim_k += l["k_N_per_m"].get<double>();
      ++rim_links;
    }
  }
  EXPECT_GT(rim_links, 30);
  const double a = 0.14, b = 0.09, h = std::pow((a - b) / (a + b), 2);
  const double perimeter = M_PI * (a + b) * (1 + 3 * h / (10 + std::sqrt(4 - 3 * h)));
  EXPECT_NEAR(rim_k / (1e4 * perimeter), 1.0, 0.01) << rim_k;
  for (const Json& r : scene["regions"]) {
    const std::string name = r["name"];
    if (name != "diaphragm" && name != "abdomen") continue;
    EXPECT_DOUBLE_EQ(r["k_elasticity_N_per_m"].get<double>(), 0.0) << name;
    ASSERT_TRUE(r.contains("membrane")) << name;
    EXPECT_DOUBLE_EQ(r["membrane"]["poisson_ratio"].get<double>(), 0.45) << name;
  }
  EXPECT_EQ(RunRespira("phantom trunk --tissue rubber --out '" + dir_ + "/x'", &out), 2) << out;
  EXPECT_NE(out.find("--tissue"), std::string::npos) << out;
  EXPECT_EQ(RunRespira("phantom trunk --tissue membrane --membrane-poisson-ratio 0.7 --out '" + dir_ + "/x'", &out),
            2)
      << out;
  EXPECT_NE(out.find("--membrane-poisson-ratio"), std::string::npos) << out;
}

// One breath at 20, 14 and 10 mm with the same moduli (about 20 s of CPU
// in all). Measured (2026-12-21): tidal volume 0.546, 0.554, 0.548 L; apex
// descent 23.1, 22.2, 22.7 mm; anterior wall out 17.1, 16.6, 16.6 mm
// (docs/PHYSIOLOGY.md, "The trunk on the membrane law").
TEST_F(TrunkMembraneCli, SameModuliGiveTheSameBreathAt20And14And10MmMeshes) {
  std::vector<Breath> breaths;
  for (const char* edge : {"0.02", "0.014", "0.01"}) {
    const std::string d = dir_ + "/e" + edge;
    std::string out;
    ASSERT_EQ(RunRespira("phantom trunk --tissue membrane --mean-edge-m " + std::string(edge) + " --out '" + d + "'",
                         &out),
              0)
        << out;
    ASSERT_EQ(RunRespira("simulate '" + d + "/scene.json' --out '" + d + "/run' --threads 1", &out), 0) << out;
    const Json summary = ReadJson(d + "/run/summary.json");
    EXPECT_EQ(summary["termination_type"], "completed") << edge;
    // The automatic step stays inside the explicit limit (membrane waves).
    EXPECT_LT(summary["time_step_s"].get<double>(), summary["critical_time_step_s"].get<double>()) << edge;
    const Breath b = Measure(d + "/run");
    EXPECT_LT(b.max_volume_error, 1e-9) << edge;
    EXPECT_GT(b.descent_m, 0.010) << edge;  // apex descent 10-30 mm
    EXPECT_LT(b.descent_m, 0.030) << edge;
    EXPECT_LT(std::abs(b.apex_back_m), 0.05 * b.descent_m) << edge;  // back on relaxation, by its own elasticity
    EXPECT_GT(b.front_out_m, 0.002) << edge;                          // anterior abdominal wall out
    EXPECT_LT(std::abs(b.front_back_m), 0.1 * b.front_out_m) << edge;  // and back
    EXPECT_GT(b.lowest_rib_up_m, 0.003) << edge;
    EXPECT_GT(b.tidal_m3, 0.4e-3) << edge;  // about 0.5 L
    EXPECT_LT(b.tidal_m3, 0.7e-3) << edge;
    EXPECT_LT(std::abs(b.end_m3), 0.05 * b.tidal_m3) << edge;  // back at end-expiration
    EXPECT_GT(b.max_pressure_Pa, 100.0) << edge;
    breaths.push_back(b);
  }
  for (size_t i = 1; i < breaths.size(); ++i) {
    EXPECT_NEAR(breaths[i].tidal_m3 / breaths[0].tidal_m3, 1.0, 0.03) << i;
    EXPECT_NEAR(breaths[i].descent_m / breaths[0].descent_m, 1.0, 0.05) << i;
    EXPECT_NEAR(breaths[i].front_out_m / breaths[0].front_out_m, 1.0, 0.05) << i;
  }
}

}  // namespace
