// Scene files: a valid scene's contents, shared elements, the shipped
// examples, and every promised error message (file + JSON pointer + problem).
#include "respira/data_io/scene.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numeric>

#include "respira/data_io/error.h"
#include "respira/data_io/mesh_io.h"
#include "respira/sim/simulator.h"
#include "scene_test_util.h"

namespace respira::data_io {
namespace {

using Json = nlohmann::json;
using testing::Icosphere;
using testing::InlineMesh;
using testing::ScratchDir;

// A ball (162-node icosphere, r = 50 mm, written as an OFF file in mm) and an
// open square plate (inline, in m) away from it.
class SceneTest : public ::testing::Test {
 protected:
  void SetUp() override {
    WriteMesh(dir_ / "ball.off", Icosphere(2, 0.05, LengthUnit::kMillimetre));
    scene_ = Json::parse(R"({
      "format": "respira-scene", "version": 1,
      "description": "test scene",
      "simulation": {"time_step_s": 2e-4, "duration_s": 0.01, "integrator": "velocity_verlet", "threads": 2,
                     "monitor_every_n_steps": 5, "frame_every_n_steps": 25},
      "environment": {"gravity_m_per_s2": [0, 0, -9.81]},
      "regions": [
        {"name": "ball", "kind": "elastic", "mesh": {"file": "ball.off", "units": "mm"},
         "mass_kg": 0.2, "k_elasticity_N_per_m": 150, "damping_N_s_per_m": 0.003, "closed": true},
        {"name": "plate", "mesh": {"vertices": [[0.1,0,0],[0.2,0,0],[0.2,0.1,0],[0.1,0.1,0]],
                                    "triangles": [[0,1,2],[0,2,3]], "units": "m"},
         "mass_kg": 0.04, "k_elasticity_N_per_m": 10}
      ],
      "compartments": [{"name": "ball", "regions": ["ball"], "tolerance_relative": 1e-11}],
      "loads": [
        {"type": "local_force", "name": "push", "elements": {"region": "ball", "vertices": [1, 0, 1]},
         "force_N": [0.5, 0, 0], "events": [[0, 0], [0.01, 1]]},
        {"type": "local_force", "name": "spread", "elements": {"region": "ball", "above_z_m": 0.045},
         "total_force_N": [0, 0, -1]},
        {"type": "pressure", "name": "squeeze", "region": "ball", "pressure_Pa": 20}
      ],
      "constraints": [
        {"type": "fixed", "name": "clamp", "elements": {"region": "plate", "within_box": {"min_m": [0.05, -1, -1], "max_m": [0.15, 1, 1]}}},
        {"type": "imposed_displacement", "name": "lift", "elements": {"region": "plate", "within_sphere": {"centre_m": [0.2, 0.1, 0], "radius_m": 0.001}},
         "displacement_m": [0, 0, 0.01], "events": [[0, 0], [1, 1]]}
      ],
      "monitors": {"track": [{"name": "v5", "region": "ball", "vertex": 5},
                             {"name": "corner", "nearest_to_m": [0.21, 0.11, 0.0]}]},
      "output": {"directory": "run"}
    })");
  }

  Scene Parse(const Json& j) const { return ParseScene(j.dump(), "scene.json", dir_.path()); }
  // The message of the IoError thrown by parsing j ("" if none).
  std::string Error(const Json& j) const {
    try {
      Parse(j);
    } catch (const IoError& e) {
      EXPECT_EQ(e.file(), "scene.json");
      return e.what();
    }
    return "";
  }
  std::string ErrorText(const std::string& text) const {
    try {
      ParseScene(text, "scene.json", dir_.path());
    } catch (const IoError& e) {
      return e.what();
    }
    return "";
  }

  ScratchDir dir_{"scene_load"};
  Json scene_;
};

TEST_F(SceneTest, ValidSceneBuildsTheModel) {
  const Scene s = Parse(scene_);
  const sim::Model<double>& m = s.model;
  ASSERT_EQ(m.regions.size(), 2u);
  EXPECT_EQ(m.num_elements(), 162 + 4);
  EXPECT_EQ(m.regions[0].elements.size(), 162u);
  EXPECT_TRUE(m.regions[0].closed);
  EXPECT_FALSE(m.regions[1].closed);
  // mm -> m: every ball vertex is 0.05 m from the centre (float-free OFF text).
  for (sim::Index e : m.regions[0].elements) EXPECT_NEAR(m.x.col(e).norm(), 0.05, 1e-12);
  EXPECT_DOUBLE_EQ(m.x(0, 162), 0.1);
  // Masses: each region's total, spread over its elements.
  double ball = 0, plate = 0;
  for (sim::Index e : m.regions[0].elements) ball += m.mass_kg[e];
  for (sim::Index e : m.regions[1].elements) plate += m.mass_kg[e];
  EXPECT_NEAR(ball, 0.2, 1e-14);
  EXPECT_NEAR(plate, 0.04, 1e-15);
  EXPECT_DOUBLE_EQ(m.regions[0].memory.k_elasticity_N_per_m, 150);
  EXPECT_DOUBLE_EQ(m.regions[1].memory.k_elasticity_N_per_m, 10);
  EXPECT_DOUBLE_EQ(m.damping_N_s_per_m[0], 0.003);
  EXPECT_DOUBLE_EQ(m.damping_N_s_per_m[162], 0.0);
  EXPECT_EQ(m.gravity_m_per_s2, Eigen::Vector3d(0, 0, -9.81));
  // Options.
  EXPECT_DOUBLE_EQ(s.options.time_step_s, 2e-4);
  EXPECT_DOUBLE_EQ(s.options.duration_s, 0.01);
  EXPECT_EQ(s.options.integrator, sim::IntegratorType::kVelocityVerlet);
  EXPECT_EQ(s.options.threads, 2);
  EXPECT_EQ(s.options.monitor_every_n_steps, 5);
  EXPECT_EQ(s.frame_every_n_steps, 25);
  EXPECT_EQ(s.source, "scene.json");
  EXPECT_EQ(std::filesystem::path(s.output_directory), std::filesystem::path(dir_.path()) / "run");
  // Compartment: rest volume of the ball, tolerance relative.
  ASSERT_EQ(m.compartments.size(), 1u);
  const double v = m.compartments[0].target_volume_m3;
  EXPECT_NEAR(v, 4.0 / 3 * M_PI * 0.05 * 0.05 * 0.05, 0.05 * v);  // inscribed polyhedron
  EXPECT_NEAR(m.compartments[0].tolerance_m3, 1e-11 * v, 1e-25);
  // Loads: vertex indices map to the ball's elements (here the same numbers), deduplicated.
  ASSERT_EQ(m.local_forces.size(), 2u);
  EXPECT_EQ(m.local_forces[0].name, "push");
  EXPECT_EQ(m.local_forces[0].elements, (std::vector<sim::Index>{0, 1}));
  EXPECT_EQ(m.local_forces[0].force_N, Eigen::Vector3d(0.5, 0, 0));
  EXPECT_DOUBLE_EQ(m.local_forces[0].factor(0.005), 0.5);
  EXPECT_DOUBLE_EQ(m.local_forces[0].factor(-1), 0.0);
  // total_force_N is shared equally by the selected elements (z >= 45 mm).
  const auto& spread = m.local_forces[1];
  int above = 0;
  for (sim::Index e : m.regions[0].elements) above += m.x(2, e) >= 0.045;
  ASSERT_GT(above, 1);
  EXPECT_EQ(static_cast<int>(spread.elements.size()), above);
  EXPECT_DOUBLE_EQ(spread.force_N.z() * above, -1.0);
  EXPECT_DOUBLE_EQ(spread.factor(123.0), 1.0);  // no events: always on
  ASSERT_EQ(m.pressure_loads.size(), 1u);
  EXPECT_DOUBLE_EQ(m.pressure_loads[0].pressure_Pa, 20);
  EXPECT_EQ(m.pressure_loads[0].triangles.rows(), 320);
  // Constraints: the box holds the plate's two vertices at x = 0.1 m.
  EXPECT_EQ(std::accumulate(m.fixed.begin(), m.fixed.end(), 0), 2);
  EXPECT_TRUE(m.fixed[162] && m.fixed[165]);
  ASSERT_EQ(m.imposed_displacements.size(), 1u);
  EXPECT_EQ(m.imposed_displacements[0].elements, (std::vector<sim::Index>{164}));
  EXPECT_EQ(m.imposed_displacements[0].displacement_m, Eigen::Vector3d(0, 0, 0.01));
  // Monitors.
  ASSERT_EQ(m.tracked.size(), 2u);
  EXPECT_EQ(m.tracked[0].element, 5);
  EXPECT_EQ(m.tracked[1].element, 164);
}

TEST_F(SceneTest, LoadSceneResolvesPathsAgainstTheSceneDirectory) {
  std::ofstream(dir_ / "scene.json") << scene_.dump(2);
  // Load through a path from elsewhere: the mesh is found next to the scene.
  const Scene s = LoadScene(dir_ / "scene.json");
  EXPECT_EQ(s.model.num_elements(), 166);
  EXPECT_EQ(s.source, dir_ / "scene.json");
}

TEST_F(SceneTest, SharedElementsBetweenRegions) {
  // Two open hemispheres with a common equator, one from a file (mm) and one
  // inline (m): the seam's vertices become shared elements and the two
  // regions close one compartment, which keeps its volume under a push.
  const Mesh sphere = Icosphere(2, 0.05, LengthUnit::kMetre);
  Mesh north = testing::SubMesh(sphere, [](const Eigen::RowVector3d& c) { return c.z() >= 0; });
  const Mesh south = testing::SubMesh(sphere, [](const Eigen::RowVector3d& c) { return c.z() < 0; });
  north.V *= 1000;
  north.unit = LengthUnit::kMillimetre;
  WriteMesh(dir_ / "north.obj", north);
  Json j = Json::parse(R"({
      "format": "respira-scene", "version": 1,
      "simulation": {"time_step_s": 5e-4, "duration_s": 0.05},
      "regions": [
        {"name": "north", "mesh": {"file": "north.obj", "units": "mm"}, "mass_kg": 0.05, "k_elasticity_N_per_m": 50},
        {"name": "south", "mesh": null, "mass_kg": 0.05, "k_elasticity_N_per_m": 50}],
      "compartments": [{"name": "ball", "regions": ["north", "south"]}],
      "loads": [{"type": "local_force", "elements": {"region": "north", "vertices": [0]}, "force_N": [0.05, 0, 0]}]
    })");
  j["regions"][1]["mesh"] = InlineMesh(south);
  Scene s = Parse(j);
  EXPECT_EQ(s.model.num_elements(), 162);  // the equator was merged
  std::vector<int> count(162, 0);
  for (const auto& r : s.model.regions)
    for (sim::Index e : r.elements) ++count[e];
  const int shared = static_cast<int>(std::count(count.begin(), count.end(), 2));
  EXPECT_EQ(static_cast<size_t>(shared), north.V.rows() + south.V.rows() - 162);
  EXPECT_GT(shared, 10);
  ASSERT_EQ(s.model.compartments.size(), 1u);
  EXPECT_EQ(s.model.compartments[0].triangles.rows(), 320);
  sim::Simulator<double> simulator(&s.model, s.options);
  ASSERT_TRUE(simulator.Run().IsSolutionUsable());
  EXPECT_NEAR(simulator.CompartmentVolume(0) / s.model.compartments[0].target_volume_m3, 1.0, 1e-9);
  EXPECT_GT(s.model.x(0, s.model.local_forces[0].elements[0]) - s.model.x_rest(0, s.model.local_forces[0].elements[0]), 0);
}

TEST(SceneExamples, EveryShippedExampleLoads) {
  const std::filesystem::path dir = std::filesystem::path(RESPIRA_TEST_DATA_DIR) / ".." / ".." / "examples" / "scenes";
  int loaded = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".json") continue;
    SCOPED_TRACE(entry.path().string());
    const Scene s = LoadScene(entry.path().string());
    EXPECT_GT(s.model.num_elements(), 0);
    std::string error;
    EXPECT_TRUE(s.options.IsValid(&error)) << error;
    ++loaded;
  }
  EXPECT_GE(loaded, 2);
}

// ---- errors: file, JSON pointer and problem in one message

TEST_F(SceneTest, WrongTypeNamesThePointer) {
  scene_["regions"][0]["k_elasticity_N_per_m"] = "stiff";
  EXPECT_EQ(Error(scene_), "scene.json: /regions/0/k_elasticity_N_per_m: expected a number, got string");
}

TEST_F(SceneTest, StiffeningStrainReachesTheShapeMemoryOfElasticRegionsOnly) {
  EXPECT_EQ(Parse(scene_).model.regions[0].memory.stiffening_strain, 0.0) << "absent: the linear law";
  Json j = scene_;
  j["regions"][0]["stiffening_strain"] = 0.2;
  const Scene s = Parse(j);
  EXPECT_EQ(s.model.regions[0].memory.stiffening_strain, 0.2);
  EXPECT_EQ(s.model.regions[1].memory.stiffening_strain, 0.0);
  ASSERT_EQ(s.model.regions[0].memory.ring_radius_m.size(), s.model.regions[0].elements.size());
  j["regions"][0]["stiffening_strain"] = 0;
  EXPECT_EQ(Error(j).rfind("scene.json: /regions/0/stiffening_strain: ", 0), 0u) << Error(j);
  j["regions"][0]["stiffening_strain"] = 0.2;
  j["regions"][0]["kind"] = "rigid";
  j["regions"][0].erase("k_elasticity_N_per_m");
  EXPECT_EQ(Error(j), "scene.json: /regions/0/stiffening_strain: stiffening_strain applies to elastic and muscular "
                      "regions, not rigid");
}

TEST_F(SceneTest, ImplicitContractionKeysReachTheOptions) {
  const Scene plain = Parse(scene_);
  EXPECT_FALSE(plain.options.implicit_contraction) << "absent: explicit";
  EXPECT_EQ(plain.options.implicit_contraction_lumping, 0.0);
  Json j = scene_;
  j["simulation"]["implicit_contraction"] = true;
  j["simulation"]["implicit_contraction_lumping"] = 0.25;
  const Scene s = Parse(j);
  EXPECT_TRUE(s.options.implicit_contraction);
  EXPECT_EQ(s.options.implicit_contraction_lumping, 0.25);
  j["simulation"]["implicit_contraction_lumping"] = 1.5;
  EXPECT_EQ(Error(j), "scene.json: /simulation/implicit_contraction_lumping: expected a number in [0, 1], got 1.5");
}

TEST_F(SceneTest, UnknownKeysAreRejectedAnywhere) {
  Json top = scene_;
  top["gravity"] = 1;
  EXPECT_EQ(Error(top).rfind("scene.json: /gravity: unknown key \"gravity\" (allowed here: format, version", 0), 0u)
      << Error(top);
  Json nested = scene_;
  nested["regions"][0]["mesh"]["unit"] = "mm";  // a typo of "units"
  EXPECT_EQ(Error(nested), "scene.json: /regions/0/mesh/unit: unknown key \"unit\" (allowed here: file, units)");
  Json deep = scene_;
  deep["loads"][0]["elements"]["radius_m"] = 0.01;
  EXPECT_NE(Error(deep).find("/loads/0/elements/radius_m: unknown key"), std::string::npos) << Error(deep);
  Json comment = scene_;
  comment["regions"][0]["comment"] = "comments are allowed in every object";
  EXPECT_EQ(Error(comment), "");
}

TEST_F(SceneTest, MissingRequiredKey) {
  scene_["regions"][1].erase("mass_kg");
  EXPECT_EQ(Error(scene_), "scene.json: /regions/1: missing required key \"mass_kg\"");
  Json no_sim = scene_;
  no_sim.erase("simulation");
  EXPECT_EQ(Error(no_sim), "scene.json: (top level): missing required key \"simulation\"");
}

TEST_F(SceneTest, MissingMeshFile) {
  scene_["regions"][0]["mesh"]["file"] = "nowhere.stl";
  const std::string e = Error(scene_);
  EXPECT_EQ(e.rfind("scene.json: /regions/0/mesh/file: ", 0), 0u) << e;
  EXPECT_NE(e.find("nowhere.stl: no such file"), std::string::npos) << e;
}

TEST_F(SceneTest, NonFiniteNumbers) {
  // JSON has no NaN literal; an overflowing number is the way to write one.
  const std::string text = scene_.dump();
  std::string bad = text;
  const std::string key = "\"duration_s\":0.01";
  ASSERT_NE(bad.find(key), std::string::npos);
  bad.replace(bad.find(key), key.size(), "\"duration_s\":1e999");
  const std::string e = ErrorText(bad);
  EXPECT_TRUE(e == "scene.json: /simulation/duration_s: expected a finite number" ||
              e.rfind("scene.json: invalid JSON", 0) == 0)
      << e;
  // NaN in a mesh file is reported with the mesh file, under the scene pointer.
  std::ofstream(dir_ / "nan.obj") << "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n";
  scene_["regions"][1]["mesh"] = {{"file", "nan.obj"}, {"units", "m"}};
  const std::string m = Error(scene_);
  EXPECT_EQ(m.rfind("scene.json: /regions/1/mesh/file: ", 0), 0u) << m;
  EXPECT_NE(m.find("nan.obj"), std::string::npos) << m;
}

TEST_F(SceneTest, OpenSurfaceWhereClosedIsRequired) {
  scene_["regions"][1]["closed"] = true;
  const std::string e = Error(scene_);
  EXPECT_EQ(e.rfind("scene.json: /regions/1/mesh: inline mesh: a closed manifold surface is required, but it is open: "
                    "4 boundary edges",
                    0),
            0u)
      << e;
  EXPECT_NE(e.find("(required because the region has \"closed\": true)"), std::string::npos) << e;
}

TEST_F(SceneTest, CompartmentOnOpenRegion) {
  scene_["compartments"][0]["regions"] = {"plate"};
  const std::string e = Error(scene_);
  EXPECT_EQ(e.rfind("scene.json: /regions/1/mesh: inline mesh: a closed manifold surface is required", 0), 0u) << e;
  EXPECT_NE(e.find("(required because it is the contour of compartment \"ball\")"), std::string::npos) << e;
}

TEST_F(SceneTest, NonManifoldSurface) {
  // Three triangles on one edge (0-1), plus a tetrahedron's worth of faces.
  scene_["regions"][1]["mesh"] = Json::parse(R"({"vertices": [[0.3,0,0],[0.4,0,0],[0.3,0.1,0],[0.3,-0.1,0],[0.3,0,0.1]],
      "triangles": [[0,1,2],[1,0,3],[0,1,4]], "units": "m"})");
  scene_["regions"][1]["closed"] = true;
  const std::string e = Error(scene_);
  EXPECT_EQ(e.rfind("scene.json: /regions/1/mesh: inline mesh: a closed manifold surface is required", 0), 0u) << e;
  EXPECT_NE(e.find("1 non-manifold edges (used by 3 or more triangles), e.g. edge 0-1"), std::string::npos) << e;
}

TEST_F(SceneTest, ModelErrorsAreWrappedWithThePointer) {
  // Rejected by sim::ModelBuilder::AddRegion: a degenerate triangle.
  Json degenerate = scene_;
  degenerate["regions"][1]["mesh"]["triangles"][1] = {0, 2, 2};
  const std::string e = Error(degenerate);
  // (the builder's own wording follows the prefix: "1 triangle(s) repeat a vertex")
  EXPECT_EQ(e.rfind("scene.json: /regions/1: region 'plate': 1 triangle", 0), 0u) << e;
  // Rejected by sim::ModelBuilder::Build (mapped back from the region's
  // name): a share tolerance so large that the plate's corners merge.
  Json merge = scene_;
  merge["regions"][1]["share_tolerance_m"] = 0.5;
  merge["constraints"] = Json::array();
  merge["monitors"] = Json::object();
  const std::string m = Error(merge);
  EXPECT_EQ(m, "scene.json: /regions/1: region 'plate': merging coincident vertices made triangles degenerate");
  // Rejected by sim::ModelBuilder::Build: two hemispheres of different
  // spheres do not close a compartment.
  const Mesh a = testing::SubMesh(Icosphere(2, 0.05, LengthUnit::kMetre),
                                  [](const Eigen::RowVector3d& c) { return c.z() >= 0; });
  const Mesh b = testing::SubMesh(Icosphere(2, 0.04, LengthUnit::kMetre),
                                  [](const Eigen::RowVector3d& c) { return c.z() < 0; });
  Json two = scene_;
  two["regions"][0]["mesh"] = InlineMesh(a);
  two["regions"][0].erase("closed");
  two["regions"][1]["mesh"] = InlineMesh(b);
  two["loads"] = Json::array();
  two["constraints"] = Json::array();
  two["monitors"] = Json::object();
  two["compartments"][0]["regions"] = {"ball", "plate"};
  const std::string c = Error(two);
  EXPECT_EQ(c.rfind("scene.json: /compartments/0: compartment 'ball': its regions do not form a closed", 0), 0u)
      << c;
}

TEST_F(SceneTest, BadEventsAndSelections) {
  Json events = scene_;
  events["loads"][0]["events"] = {{0.0, 0.0}, {0.5, 1.0}, {0.2, 0.0}};
  EXPECT_EQ(Error(events), "scene.json: /loads/0/events/2/0: event times must not decrease (0.2 s after 0.5 s)");
  Json region = scene_;
  region["loads"][0]["elements"]["region"] = "nope";
  EXPECT_EQ(Error(region), "scene.json: /loads/0/elements/region: no region named \"nope\"");
  Json empty = scene_;
  empty["constraints"][0]["elements"] = {{"above_z_m", 1.0}};
  EXPECT_EQ(Error(empty), "scene.json: /constraints/0/elements: the selection contains no element");
  Json index = scene_;
  index["monitors"]["track"][0]["vertex"] = 162;
  EXPECT_EQ(Error(index), "scene.json: /monitors/track/0/vertex: integer 162 out of range 0..161");
  Json both = scene_;
  both["loads"][1]["force_N"] = {0, 0, 1};
  EXPECT_EQ(Error(both), "scene.json: /loads/1: give exactly one of \"force_N\" (on each element) and "
                         "\"total_force_N\" (shared equally)");
  Json type = scene_;
  type["loads"][2]["type"] = "wind";
  EXPECT_EQ(Error(type), "scene.json: /loads/2/type: unknown load type \"wind\" (expected local_force, pressure or laf)");
  Json vec = scene_;
  vec["environment"]["gravity_m_per_s2"] = {0, -9.81};
  EXPECT_EQ(Error(vec), "scene.json: /environment/gravity_m_per_s2: expected an array of 3 numbers, got 2 element(s)");
  Json name = scene_;
  name["regions"][1]["name"] = "a,b";
  EXPECT_EQ(Error(name), "scene.json: /regions/1/name: invalid name \"a,b\": use letters, digits, '_' and '-' only");
}

TEST_F(SceneTest, FormatVersionSyntaxAndDuplicates) {
  Json version = scene_;
  version["version"] = 2;
  EXPECT_EQ(Error(version), "scene.json: /version: unsupported version 2 (this respira reads version 1)");
  Json format = scene_;
  format["format"] = "camitk-pml";
  EXPECT_EQ(Error(format), "scene.json: /format: expected \"respira-scene\", got \"camitk-pml\"");
  const std::string syntax = ErrorText("{\"format\": \"respira-scene\",\n \"version\": 1,,}");
  EXPECT_EQ(syntax.rfind("scene.json: invalid JSON: parse error at line 2, column 15", 0), 0u) << syntax;
  const std::string dup = ErrorText(R"({"format": "respira-scene", "version": 1, "version": 1})");
  EXPECT_EQ(dup, "scene.json: duplicate key \"version\" in an object (which one is meant?)");
  Json dt = scene_;
  dt["simulation"]["time_step_s"] = -1e-3;
  EXPECT_EQ(Error(dt), "scene.json: /simulation/time_step_s: expected a positive number, got -0.001");
}

TEST(SceneLoad, MissingSceneFile) {
  try {
    LoadScene("/nonexistent/dir/scene.json");
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/dir/scene.json: no such file");
  }
}

}  // namespace
}  // namespace respira::data_io

namespace respira::data_io {
namespace {

// A `laf` load: one LAF per selected element towards its rest position (or
// target_m), k per element or shared; on a lone plate node (the other three
// fixed) it gives the analytic oscillator x(t) = x0 cos(sqrt(k/m) t).
TEST(SceneLaf, BuildsOneActuatorPerElementTowardsItsRestPosition) {
  const char* text = R"({
    "format": "respira-scene", "version": 1,
    "simulation": {"time_step_s": 1e-5, "duration_s": 0.01},
    "regions": [{"name": "plate", "mesh": {"vertices": [[0,0,0],[1,0,0],[1,1,0],[0,1,0]],
                                            "triangles": [[0,1,2],[0,2,3]], "units": "m"},
                 "mass_kg": 0.4, "k_elasticity_N_per_m": 0}],
    "loads": [{"type": "laf", "name": "tone", "elements": {"region": "plate"}, "total_k_N_per_m": 40},
              {"type": "laf", "name": "pull", "elements": {"region": "plate", "vertices": [2]},
               "k_N_per_m": 0, "target_m": [1, 1, 1]}],
    "constraints": [{"type": "fixed", "elements": {"region": "plate", "vertices": [0, 1, 3]}}]
  })";
  Scene s = ParseScene(text, "scene.json", "");
  ASSERT_EQ(s.model.actuators.size(), 5u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(s.model.actuators[i].name, "tone");
    EXPECT_DOUBLE_EQ(s.model.actuators[i].k_N_per_m, 10.0);  // 40 shared by 4
    EXPECT_EQ(s.model.actuators[i].target_point_m, s.model.x.col(s.model.actuators[i].element));
  }
  EXPECT_EQ(s.model.actuators[4].target_point_m, Eigen::Vector3d(1, 1, 1));
  // Displace node 2 by 1 mm along z and let it swing: k = 10 N/m, m its
  // lumped share of the plate (a third of its two triangles' area: 0.4/3 kg).
  const sim::Index e = s.model.regions[0].elements[2];
  EXPECT_NEAR(s.model.mass_kg[e], 0.4 / 3, 1e-15);
  s.model.x(2, e) += 1e-3;
  s.options.integrator = sim::IntegratorType::kVelocityVerlet;
  sim::Simulator<double> simulator(&s.model, s.options);
  const double omega = std::sqrt(10.0 / s.model.mass_kg[e]);
  for (int step = 0; step < 1000; ++step) ASSERT_TRUE(simulator.Step());
  EXPECT_NEAR(s.model.x(2, e), 1e-3 * std::cos(omega * 0.01), 1e-8);
}

TEST_F(SceneTest, LafLoadWithBadStiffnessNamesTheField) {
  auto error = [&](const char* load) {
    Json j = scene_;
    j["loads"] = Json::array({Json::parse(load)});
    return Error(j);
  };
  EXPECT_NE(error(R"({"type": "laf", "elements": {"region": "ball"}, "k_N_per_m": -1})").find("/loads/0/k_N_per_m"),
            std::string::npos);
  EXPECT_NE(error(R"({"type": "laf", "elements": {"region": "ball"}})").find("exactly one of"), std::string::npos);
  EXPECT_NE(error(R"({"type": "spring", "elements": {"region": "ball"}})").find("or laf"), std::string::npos);
}

}  // namespace
}  // namespace respira::data_io

namespace respira::data_io {
namespace {

// "membrane": the moduli reach the model as given, the shape memory becomes
// optional, and bad moduli or a membrane on a rigid region name the field.
TEST_F(SceneTest, MembraneModuliReachTheModel) {
  Json j = scene_;
  j["regions"][0].erase("k_elasticity_N_per_m");
  j["regions"][0]["membrane"] = {{"youngs_modulus_times_thickness_N_per_m", 500.0},
                                 {"poisson_ratio", 0.45},
                                 {"bending_modulus_N_m", 2e-3}};
  const Scene s = Parse(j);
  const sim::Region<double>& ball = s.model.regions[0];
  EXPECT_EQ(ball.memory.k_elasticity_N_per_m, 0.0);
  EXPECT_EQ(ball.membrane.youngs_modulus_times_thickness_N_per_m, 500.0);
  EXPECT_EQ(ball.membrane.poisson_ratio, 0.45);
  EXPECT_EQ(ball.membrane.bending_modulus_N_m, 2e-3);
  EXPECT_EQ(ball.membrane.rest_area_m2.size(), static_cast<size_t>(ball.triangles.rows()));
  EXPECT_TRUE(s.model.regions[1].membrane.empty());

  Json bad = j;
  bad["regions"][0]["membrane"]["poisson_ratio"] = 0.7;
  EXPECT_NE(Error(bad).find("/regions/0/membrane/poisson_ratio: expected a Poisson ratio in (-1, 0.5]"),
            std::string::npos)
      << Error(bad);
  bad = j;
  bad["regions"][0]["membrane"].erase("youngs_modulus_times_thickness_N_per_m");
  EXPECT_NE(Error(bad).find("/regions/0/membrane: missing required key \"youngs_modulus_times_thickness_N_per_m\""),
            std::string::npos)
      << Error(bad);
  bad = j;
  bad["regions"][0]["membrane"]["bending_modulus_Nm"] = 1.0;
  EXPECT_NE(Error(bad).find("/regions/0/membrane/bending_modulus_Nm: unknown key"), std::string::npos) << Error(bad);
  bad = scene_;
  bad["regions"][0].erase("k_elasticity_N_per_m");
  EXPECT_NE(Error(bad).find("/regions/0: missing required key \"k_elasticity_N_per_m\""), std::string::npos)
      << Error(bad);
}

}  // namespace
}  // namespace respira::data_io
