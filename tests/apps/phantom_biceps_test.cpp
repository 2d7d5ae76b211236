// `respira phantom biceps` then `respira simulate`, end to end, over the
// default cycle (2 s: 0.6 s contraction, 0.6 s relaxation, rest): the biceps
// keeps its volume, the elbow hinge holds, contraction flexes the forearm
// and lifts the hand, relaxation lowers them back under gravity, the hand's
// links stay near their rest length and the fixed bones do not move.
#include <gtest/gtest.h>

#include "apps/cli_test_util.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

namespace {

using Json = nlohmann::json;
using respira::testing::Csv;
using respira::testing::ReadCsv;
using respira::testing::RunRespira;

class BicepsPhantomCli : public respira::testing::CliTempDir {
 protected:
  BicepsPhantomCli() : CliTempDir("respira_biceps_") {}
};

Eigen::Vector3d Track(const Csv& csv, const std::string& name, size_t row) {
  return {csv.rows[row][csv.Col(name + ".x_m")], csv.rows[row][csv.Col(name + ".y_m")],
          csv.rows[row][csv.Col(name + ".z_m")]};
}

// Flexion angle (rad) of a point of the forearm about the hinge (x axis
// through the origin) from its rest position.
double Flexion(const Eigen::Vector3d& p, const Eigen::Vector3d& p0) {
  return std::atan2(p.y(), -p.z()) - std::atan2(p0.y(), -p0.z());
}

TEST_F(BicepsPhantomCli, ContractionFlexesTheElbowAndRelaxationLowersTheForearm) {
  std::string out;
  ASSERT_EQ(RunRespira("phantom biceps --out '" + dir_ + "'", &out), 0) << out;
  ASSERT_EQ(RunRespira("simulate '" + dir_ + "/scene.json' --out '" + dir_ + "/run'", &out), 0) << out;
  {
    std::ifstream in(dir_ + "/run/summary.json");
    const Json summary = Json::parse(in);
    EXPECT_EQ(summary["termination_type"], "completed");
    EXPECT_NEAR(summary["simulated_time_s"].get<double>(), 2.0, 1e-9);  // one period by default
  }
  const Csv csv = ReadCsv(dir_ + "/run/monitors.csv");
  ASSERT_GT(csv.rows.size(), 100u);
  const size_t n = csv.rows.size();
  const std::vector<double> t = csv.Column("time_s"), vol = csv.Column("biceps.volume_m3");
  for (double v : vol) ASSERT_NEAR(v / vol[0], 1.0, 1e-9);  // measured: 4e-15
  const Eigen::Vector3d wrist0 = Track(csv, "wrist", 0), elbow0 = Track(csv, "elbow_forearm", 0),
                        tip0 = Track(csv, "fingertip", 0), carpus0 = Track(csv, "carpus_base", 0),
                        tendon0 = Track(csv, "tendon", 0);
  size_t top = 0, tip_top = 0;
  double max_hinge_err = 0, max_axis_err = 0, max_carpus_link = 0, max_tendon_link = 0;
  double max_fixed_move = 0, max_elbow_angle_err = 0;
  // The hinge's own monitor: region_b (humerus) relative to region_a
  // (forearm) about +x, so minus the forearm's flexion.
  const std::vector<double> elbow_angle = csv.Column("elbow.angle_rad");
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d w = Track(csv, "wrist", i), e = Track(csv, "elbow_forearm", i);
    max_elbow_angle_err = std::max(max_elbow_angle_err, std::abs(elbow_angle[i] + Flexion(w, wrist0)));
    if (w.z() > Track(csv, "wrist", top).z()) top = i;
    if (csv.rows[i][csv.Col("fingertip.z_m")] > csv.rows[tip_top][csv.Col("fingertip.z_m")]) tip_top = i;
    // The hinge (at the origin, about x) holds: forearm points keep their
    // distance to the anchor and their x.
    max_hinge_err = std::max({max_hinge_err, std::abs(w.norm() - wrist0.norm()), std::abs(e.norm() - elbow0.norm())});
    max_axis_err = std::max({max_axis_err, std::abs(w.x() - wrist0.x()), std::abs(e.x() - elbow0.x())});
    // Links of zero rest length, bound at rest where their vertex lay: the
    // bound point moves with the forearm, R(theta) p0.
    const Eigen::AngleAxisd R(Flexion(w, wrist0), Eigen::Vector3d::UnitX());
    max_carpus_link = std::max(max_carpus_link, (Track(csv, "carpus_base", i) - R * carpus0).norm());
    max_tendon_link = std::max(max_tendon_link, (Track(csv, "tendon", i) - R * tendon0).norm());
    for (const char* bone : {"humerus", "scapula"})
      for (const char* c : {".centroid_x_m", ".centroid_y_m", ".centroid_z_m"})
        max_fixed_move =
            std::max(max_fixed_move, std::abs(csv.rows[i][csv.Col(std::string(bone) + c)] - csv.rows[0][csv.Col(std::string(bone) + c)]));
  }
  const double rise = Track(csv, "wrist", top).z() - wrist0.z();
  const double flexion_deg = Flexion(Track(csv, "wrist", top), wrist0) * 180.0 / M_PI;
  const double tip_rise = csv.rows[tip_top][csv.Col("fingertip.z_m")] - tip0.z();
  std::printf("wrist rise %.4f m at t = %.3f s (flexion %.1f deg), end %.2e m; fingertip rise %.4f m, end %.2e m; "
              "hinge %.2e m, axis %.2e m; links: carpus %.2e m, tendon %.2e m; fixed bones %.2e m\n",
              rise, t[top], flexion_deg, Track(csv, "wrist", n - 1).z() - wrist0.z(), tip_rise,
              csv.rows[n - 1][csv.Col("fingertip.z_m")] - tip0.z(), max_hinge_err, max_axis_err, max_carpus_link,
              max_tendon_link, max_fixed_move);
  // Measured (2-core Debian box, Release, defaults: 446 biceps nodes, 5e-5 s
  // step): wrist up 0.186 m at 0.77 s (flexion 70.8 deg), back to 1.0e-4 m
  // below rest at 2 s; fingertip up 0.246 m, back to 4.4e-4 m; hinge errors
  // 9e-11 m; carpus link stretch up to 2.8 mm, tendon link 0.13 mm; fixed
  // bones exactly still; biceps volume constant to 4e-15 relative; belly
  // radius (lateral vertex x) 18 -> 24 mm. Bounds below leave margins.
  EXPECT_GT(rise, 0.10);
  EXPECT_GT(flexion_deg, 40.0);
  EXPECT_LT(flexion_deg, 100.0);
  EXPECT_GT(t[top], 0.5);  // at the end of the contraction phase, 0.6 s
  EXPECT_LT(t[top], 1.0);
  EXPECT_LT(std::abs(Track(csv, "wrist", n - 1).z() - wrist0.z()), 0.02 * rise);  // back on relaxation
  EXPECT_GT(tip_rise, 0.8 * rise);  // the hand follows
  EXPECT_LT(std::abs(csv.rows[n - 1][csv.Col("fingertip.z_m")] - tip0.z()), 0.02 * rise);
  EXPECT_LT(max_hinge_err, 1e-6);
  EXPECT_LT(max_axis_err, 1e-6);
  EXPECT_LT(max_carpus_link, 0.005);
  EXPECT_LT(max_tendon_link, 0.005);
  EXPECT_EQ(max_fixed_move, 0.0);
  EXPECT_LT(max_elbow_angle_err, 1e-6) << "elbow.angle_rad against the wrist's flexion";
  EXPECT_EQ(std::count(csv.header.begin(), csv.header.end(), "humerus.volume_m3"), 0) << "rigid: constant";
  // The belly thickens while the muscle contracts (volume kept).
  const std::vector<double> belly = csv.Column("belly_lateral.x_m");
  EXPECT_GT(*std::max_element(belly.begin(), belly.end()), 1.1 * belly[0]);
}

TEST_F(BicepsPhantomCli, RejectsBadParametersNamingTheOption) {
  struct Case {
    std::string args, option;
  };
  for (const Case& c : {Case{"--posture sideways", "--posture"}, Case{"--period-s 1 --contraction-s 0.6", "--period-s"},
                        Case{"--mean-edge-m 0", "--mean-edge-m"}, Case{"--activation-peak 1.5", "--activation-peak"},
                        Case{"--tendon-k-N-per-m -1", "--tendon-k-N-per-m"},
                        Case{"--max-contraction 1", "--max-contraction"}}) {
    std::string out;
    EXPECT_EQ(RunRespira("phantom biceps --out '" + dir_ + "/x' " + c.args, &out), 2) << c.args << ": " << out;
    EXPECT_NE(out.find(c.option), std::string::npos) << c.args << ": " << out;
  }
}

}  // namespace
