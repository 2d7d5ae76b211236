// Monitor columns of a scene: a joint's angle (hinge: signed about its axis;
// ball: total) against a driven rotation of known angle, and the constant
// volumes of rigid regions, left out unless "monitors": {"rigid_volumes": true}.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "respira/data_io/error.h"
#include "respira/data_io/scene.h"
#include "respira/sim/simulator.h"
#include "respira/sim/volume.h"
#include "scene_test_util.h"

namespace respira::data_io {
namespace {

using Json = nlohmann::json;

Mesh Translated(Mesh m, const Eigen::RowVector3d& d) {
  m.V.rowwise() += d;
  return m;
}

// A fixed "upper" bone and a "lower" bone driven about +x through the origin
// by angle(t) = 5 t rad (0.5 rad at 0.1 s), hinged to each other there (the
// elbow) and held to the world by a ball joint (the wrist, for the test).
Json TwoBones() {
  Json j = Json::parse(R"({
    "format": "respira-scene", "version": 1,
    "simulation": {"time_step_s": 1e-3, "duration_s": 0.1, "monitor_every_n_steps": 10},
    "regions": [
      {"name": "upper", "kind": "rigid", "mass_kg": 0.1, "rigid": {"motion": "fixed"}, "closed": true},
      {"name": "lower", "kind": "rigid", "mass_kg": 0.1, "closed": true,
       "rigid": {"motion": "driven", "drive": {"axis": [1, 0, 0], "pivot_m": [0, 0, 0],
                                               "angle_events_rad": [[0, 0], [0.1, 0.5]]}}}
    ],
    "joints": [
      {"name": "elbow", "type": "hinge", "region_a": "upper", "region_b": "lower", "anchor_m": [0, 0, 0],
       "axis": [1, 0, 0]},
      {"name": "wrist", "type": "ball", "region_a": "lower", "anchor_m": [0, 0, 0]}
    ]
  })");
  j["regions"][0]["mesh"] =
      testing::InlineMesh(Translated(testing::Icosphere(1, 0.02, LengthUnit::kMetre), {0, 0, 0.05}));
  j["regions"][1]["mesh"] =
      testing::InlineMesh(Translated(testing::Icosphere(1, 0.02, LengthUnit::kMetre), {0, 0, -0.05}));
  return j;
}

struct Samples {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  std::vector<double> Column(const std::string& name) const {
    const size_t c = std::find(columns.begin(), columns.end(), name) - columns.begin();
    EXPECT_LT(c, columns.size()) << "no column " << name;
    std::vector<double> v;
    for (const auto& r : rows) v.push_back(c < r.size() ? r[c] : NAN);
    return v;
  }
  bool Has(const std::string& name) const { return std::count(columns.begin(), columns.end(), name) > 0; }
};

Samples RunScene(const Json& j) {
  Scene scene = ParseScene(j.dump(), "bones.json", "");
  sim::Simulator<double> s(&scene.model, scene.options);
  Samples out;
  out.columns = s.MonitorColumns();
  s.Run([&](const sim::Simulator<double>& sim) {
    out.rows.push_back(sim.SampleMonitors());
    EXPECT_EQ(out.rows.back().size(), out.columns.size());
    return true;
  });
  return out;
}

TEST(SceneMonitors, JointAnglesFollowTheDrivenRotation) {
  const Samples m = RunScene(TwoBones());
  const auto t = m.Column("time_s"), elbow = m.Column("elbow.angle_rad"), wrist = m.Column("wrist.angle_rad");
  ASSERT_EQ(t.size(), 11u);  // t = 0, 0.01, ..., 0.1
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_NEAR(elbow[i], 5 * t[i], 1e-9) << "t = " << t[i];  // lower about +x relative to upper
    EXPECT_NEAR(wrist[i], 5 * t[i], 1e-9) << "t = " << t[i];  // the ball joint's total angle
  }
  EXPECT_NEAR(elbow.back(), 0.5, 1e-9);
  // A hinge angle is signed: the other way round it is negative.
  Json j = TwoBones();
  j["joints"][0]["axis"] = {-1, 0, 0};
  EXPECT_NEAR(RunScene(j).Column("elbow.angle_rad").back(), -0.5, 1e-9);
}

TEST(SceneMonitors, RigidVolumesOnlyWhenAsked) {
  const Samples plain = RunScene(TwoBones());
  EXPECT_FALSE(plain.Has("upper.volume_m3"));
  EXPECT_FALSE(plain.Has("lower.volume_m3"));
  EXPECT_TRUE(plain.Has("upper.centroid_z_m"));
  Json j = TwoBones();
  j["monitors"] = {{"rigid_volumes", true}};
  const Samples asked = RunScene(j);
  ASSERT_TRUE(asked.Has("lower.volume_m3"));
  // The volume of the 42-vertex icosphere of radius 20 mm, constant while it turns.
  Eigen::MatrixX3d V;
  sim::MatrixX3i F;
  sim::MakeIcosphere(1, 0.02, Eigen::Vector3d::Zero(), &V, &F);
  const double v0 = sim::SurfaceVolume(sim::Matrix3X<double>(V.transpose()), F);
  for (double v : asked.Column("lower.volume_m3")) EXPECT_NEAR(v, v0, 1e-12 * v0);
  j["monitors"] = {{"rigid_volumes", "yes"}};
  EXPECT_THROW(ParseScene(j.dump(), "bones.json", ""), IoError);
}

}  // namespace
}  // namespace respira::data_io
