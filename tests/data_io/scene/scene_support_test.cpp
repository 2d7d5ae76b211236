// The scene keys of the rest shape's loads: a plane obstacle in `contacts`
// (a table) and a compartment's `contents_density_kg_per_m3`; bad values
// name their JSON pointer.
#include <gtest/gtest.h>

#include "respira/data_io/error.h"
#include "respira/data_io/scene.h"
#include "scene_test_util.h"

namespace respira::data_io {
namespace {

using Json = nlohmann::json;

Json SupportScene() {
  Json s = Json::parse(R"({
    "format": "respira-scene", "version": 1,
    "simulation": {"time_step_s": 2e-4, "duration_s": 0.01},
    "environment": {"gravity_m_per_s2": [0, -9.81, 0]},
    "regions": [{"name": "belly", "mass_kg": 0.1, "k_elasticity_N_per_m": 100}],
    "compartments": [{"name": "belly", "regions": ["belly"], "contents_density_kg_per_m3": 1000}],
    "contacts": [{"name": "table", "region_a": "belly", "plane": {"point_m": [0, -0.05, 0], "normal": [0, 2, 0]},
                  "margin_m": 0.001}]
  })");
  s["regions"][0]["mesh"] = testing::InlineMesh(testing::Icosphere(1, 0.05, LengthUnit::kMetre));
  return s;
}

TEST(SceneSupport, PlaneObstacleAndContentsDensity) {
  const Scene scene = ParseScene(SupportScene().dump(), "scene.json", "");
  const sim::Model<double>& m = scene.model;
  ASSERT_EQ(m.planes.size(), 1u);
  EXPECT_EQ(m.planes[0].name, "table");
  EXPECT_EQ(m.planes[0].elements.size(), 42u);  // every node of the 42-node sphere
  EXPECT_EQ(m.planes[0].unit_normal, Eigen::Vector3d(0, 1, 0));  // normalised
  EXPECT_EQ(m.planes[0].point_m, Eigen::Vector3d(0, -0.05, 0));
  EXPECT_EQ(m.planes[0].margin_m, 0.001);
  EXPECT_TRUE(m.contacts.empty());
  ASSERT_EQ(m.compartments.size(), 1u);
  EXPECT_EQ(m.compartments[0].contents_density_kg_per_m3, 1000.0);
}

TEST(SceneSupport, ErrorsNameThePointer) {
  auto expect_error = [](const Json& s, const std::string& pointer) {
    try {
      ParseScene(s.dump(), "scene.json", "");
      ADD_FAILURE() << "no error for " << pointer;
    } catch (const IoError& e) {
      EXPECT_EQ(e.field(), pointer) << e.what();
    }
  };
  Json s = SupportScene();
  s["contacts"][0]["plane"]["normal"] = {0, 0, 0};
  expect_error(s, "/contacts/0/plane/normal");
  s = SupportScene();
  s["contacts"][0]["region_b"] = "belly";
  expect_error(s, "/contacts/0/region_b");
  s = SupportScene();
  s["contacts"][0]["plane"]["up"] = 1;
  expect_error(s, "/contacts/0/plane/up");
  s = SupportScene();
  s["compartments"][0]["contents_density_kg_per_m3"] = -1;
  expect_error(s, "/compartments/0/contents_density_kg_per_m3");
}

}  // namespace
}  // namespace respira::data_io
