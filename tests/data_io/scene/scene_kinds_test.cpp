// Scene files with every region kind and the coupling items: rigid regions
// (free, fixed, driven), muscular regions with their contraction, layers,
// joints, elastic links, contacts. Each key is checked in the model it
// builds; each bad value fails with the file and the JSON pointer; the
// shipped complex_object.json example runs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "respira/data_io/error.h"
#include "respira/data_io/scene.h"
#include "respira/sim/simulator.h"
#include "respira/sim/volume.h"
#include "scene_test_util.h"

namespace respira::data_io {
namespace {

using Json = nlohmann::json;
using testing::Icosphere;
using testing::InlineMesh;
using testing::SubMesh;

Mesh Translated(Mesh m, const Eigen::RowVector3d& d) {
  m.V.rowwise() += d;
  return m;
}

// A 162-node sphere (r = 50 mm) cut at x = -15 mm and x = +15 mm into a
// muscle (left), a bone band (centre, fixed rigid) and a tissue (right) that
// close one compartment; a skin layer (r = 60 mm) following the three; a free
// rigid ball (r = 10 mm) at x = 0.2 m hinged to the world and linked to the
// tissue; a contact of the skin against a closed elastic ball below.
class SceneKindsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const Mesh sphere = Icosphere(2, 0.05, LengthUnit::kMetre);
    auto cx = [](const Eigen::RowVector3d& c) { return c.x(); };
    const Mesh left = SubMesh(sphere, [&](const Eigen::RowVector3d& c) { return cx(c) < -0.015; });
    const Mesh centre = SubMesh(sphere, [&](const Eigen::RowVector3d& c) { return std::fabs(cx(c)) <= 0.015; });
    const Mesh right = SubMesh(sphere, [&](const Eigen::RowVector3d& c) { return cx(c) > 0.015; });
    left_vertices_ = left.V.rows();
    scene_ = Json::parse(R"({
      "format": "respira-scene", "version": 1,
      "simulation": {"time_step_s": 2e-4, "duration_s": 0.01},
      "regions": [
        {"name": "muscle", "kind": "muscular", "mass_kg": 0.03, "k_elasticity_N_per_m": 500,
         "contraction": {"k_N_per_m": 200, "direction": [2, 0, 0], "min_abs_cos": 0.7, "max_contraction": 0.25,
                         "activation": {"periodic": {"period_s": 0.2, "contraction_s": 0.05,
                                                     "relaxation_s": 0.05, "start_s": 0.01, "peak": 0.8}}}},
        {"name": "bone", "kind": "rigid", "mass_kg": 0.05, "rigid": {"motion": "fixed"}},
        {"name": "tissue", "kind": "elastic", "mass_kg": 0.03, "k_elasticity_N_per_m": 500},
        {"name": "skin", "kind": "layer", "layer": {"follows": ["muscle", "bone", "tissue"], "offset_m": 0.005}},
        {"name": "knob", "kind": "rigid", "mass_kg": 0.01, "closed": true},
        {"name": "crank", "kind": "rigid", "mass_kg": 0.01,
         "rigid": {"motion": "driven", "drive": {"axis": [0, 0, 3], "pivot_m": [0, 0.2, 0],
                                                 "angle_events_rad": [[0, 0], [1, 0.5]],
                                                 "translation_m": [0, 0, 0.01], "translation_events": [[0, 0], [2, 1]]}}},
        {"name": "floor", "mass_kg": 0.02, "k_elasticity_N_per_m": 100, "closed": true}
      ],
      "compartments": [{"name": "body", "regions": ["muscle", "bone", "tissue"]}],
      "joints": [
        {"name": "pin", "type": "hinge", "region_a": "knob", "anchor_m": [0.19, 0, 0], "axis": [0, 2, 0]},
        {"name": "ball", "type": "ball", "region_a": "knob", "region_b": "crank", "anchor_m": [0.2, 0.1, 0]}
      ],
      "links": [
        {"name": "tendon", "region_a": "knob", "vertex_a": 0, "region_b": "tissue", "k_N_per_m": 30},
        {"name": "strap", "region_a": "muscle", "vertex_a": 1, "region_b": "floor", "k_N_per_m": 5, "rest_length_m": 0.02}
      ],
      "contacts": [{"name": "touch", "region_a": "skin", "region_b": "floor", "margin_m": 0.001}]
    })");
    scene_["regions"][0]["mesh"] = InlineMesh(left);
    scene_["regions"][1]["mesh"] = InlineMesh(centre);
    scene_["regions"][2]["mesh"] = InlineMesh(right);
    scene_["regions"][3]["mesh"] = InlineMesh(Icosphere(1, 0.06, LengthUnit::kMetre));
    scene_["regions"][4]["mesh"] = InlineMesh(Translated(Icosphere(1, 0.01, LengthUnit::kMetre), {0.2, 0, 0}));
    scene_["regions"][5]["mesh"] = InlineMesh(Translated(Icosphere(0, 0.01, LengthUnit::kMetre), {0.2, 0.2, 0}));
    scene_["regions"][6]["mesh"] = InlineMesh(Translated(Icosphere(1, 0.02, LengthUnit::kMetre), {0, 0, -0.2}));
  }

  Scene Parse(const Json& j) const { return ParseScene(j.dump(), "scene.json", ""); }
  std::string Error(const Json& j) const {
    try {
      Parse(j);
    } catch (const IoError& e) {
      EXPECT_EQ(e.file(), "scene.json");
      return e.what();
    }
    return "";
  }

  Json scene_;
  Eigen::Index left_vertices_ = 0;
};

TEST_F(SceneKindsTest, KindsAndRigidMotions) {
  const sim::Model<double> m = Parse(scene_).model;
  ASSERT_EQ(m.regions.size(), 7u);
  const sim::RegionKind kinds[] = {sim::RegionKind::kMuscular, sim::RegionKind::kRigid, sim::RegionKind::kElastic,
                                   sim::RegionKind::kLayer,    sim::RegionKind::kRigid, sim::RegionKind::kRigid,
                                   sim::RegionKind::kElastic};
  for (size_t r = 0; r < 7; ++r) EXPECT_EQ(m.regions[r].kind, kinds[r]) << r;
  // The three pieces share their seams: 162 sphere nodes, then the others.
  EXPECT_EQ(m.regions[0].elements.size(), static_cast<size_t>(left_vertices_));
  EXPECT_EQ(m.num_elements(), 162 + 42 + 42 + 12 + 42);  // sphere, skin, knob, crank, floor
  ASSERT_EQ(m.rigid_bodies.size(), 3u);
  EXPECT_EQ(m.rigid_bodies[0].name, "bone");
  EXPECT_EQ(m.rigid_bodies[0].motion, sim::RigidMotion::kFixed);
  EXPECT_EQ(m.rigid_bodies[1].motion, sim::RigidMotion::kFree);  // the default
  EXPECT_NEAR(m.rigid_bodies[1].mass_kg, 0.01, 1e-15);
  EXPECT_NEAR((m.rigid_bodies[1].rest_centre_m - Eigen::Vector3d(0.2, 0, 0)).norm(), 0, 1e-12);
  const sim::RigidBody<double>& crank = m.rigid_bodies[2];
  EXPECT_EQ(crank.motion, sim::RigidMotion::kDriven);
  EXPECT_EQ(crank.drive_axis, Eigen::Vector3d(0, 0, 1));  // normalised
  EXPECT_EQ(crank.drive_pivot_m, Eigen::Vector3d(0, 0.2, 0));
  EXPECT_DOUBLE_EQ(crank.drive_angle_rad(0.5), 0.25);
  EXPECT_DOUBLE_EQ(crank.drive_angle_rad(3.0), 0.5);
  EXPECT_EQ(crank.drive_translation_m, Eigen::Vector3d(0, 0, 0.01));
  EXPECT_DOUBLE_EQ(crank.drive_translation_factor(1.0), 0.5);
  ASSERT_EQ(m.compartments.size(), 1u);
}

TEST_F(SceneKindsTest, MuscleContractionAndActivation) {
  const sim::Model<double> m = Parse(scene_).model;
  ASSERT_EQ(m.muscles.size(), 1u);
  const sim::MuscleContraction<double>& mc = m.muscles[0];
  EXPECT_EQ(mc.region, "muscle");
  EXPECT_DOUBLE_EQ(mc.k_N_per_m, 200);
  EXPECT_DOUBLE_EQ(m.regions[0].memory.k_elasticity_N_per_m, 500);
  ASSERT_GT(mc.fibres.size(), 0u);
  EXPECT_DOUBLE_EQ(mc.fibres.max_contraction, 0.25);
  for (size_t s = 0; s < mc.fibres.size(); ++s) {
    const Eigen::Vector3d d = m.x.col(mc.fibres.segments[s].first) - m.x.col(mc.fibres.segments[s].second);
    EXPECT_GE(std::fabs(d.normalized().x()), 0.7 - 1e-12);  // min_abs_cos against x
    EXPECT_NEAR(mc.fibres.contracted_length_m[s], 0.75 * mc.fibres.rest_length_m[s], 1e-15);
  }
  // Periodic twitch from 0.01 s: peak (1 - cos(pi s / Tc)) / 2 rising, then falling, then rest.
  const sim::Activation& a = mc.activation;
  EXPECT_EQ(a.kind(), sim::Activation::Kind::kPeriodic);
  EXPECT_DOUBLE_EQ(a(0.005), 0.0);
  EXPECT_NEAR(a(0.01 + 0.025), 0.4, 1e-12);
  EXPECT_NEAR(a(0.01 + 0.05), 0.8, 1e-12);
  EXPECT_NEAR(a(0.01 + 0.075), 0.4, 1e-12);
  EXPECT_NEAR(a(0.01 + 0.15), 0.0, 1e-12);
  EXPECT_NEAR(a(0.01 + 0.2 + 0.025), 0.4, 1e-12);  // next period

  // Events instead, with rims instead of a direction.
  Json j = scene_;
  Json& c = j["regions"][0]["contraction"];
  c.erase("direction");
  c.erase("min_abs_cos");
  int leftmost = 0, rightmost = 0;
  const Json& V = j["regions"][0]["mesh"]["vertices"];
  for (int v = 0; v < static_cast<int>(V.size()); ++v) {
    if (V[v][0].get<double>() < V[leftmost][0].get<double>()) leftmost = v;
    if (V[v][0].get<double>() > V[rightmost][0].get<double>()) rightmost = v;
  }
  c["rims"] = {{"a", {leftmost}}, {"b", {rightmost}}};
  c["activation"] = Json::parse(R"({"events": [[0, 0], [0.1, 1], [0.3, 0.5]]})");
  const sim::Model<double> m2 = Parse(j).model;
  ASSERT_EQ(m2.muscles.size(), 1u);
  EXPECT_GT(m2.muscles[0].fibres.size(), 0u);
  EXPECT_EQ(m2.muscles[0].activation.kind(), sim::Activation::Kind::kEvents);
  EXPECT_DOUBLE_EQ(m2.muscles[0].activation(0.05), 0.5);
  EXPECT_DOUBLE_EQ(m2.muscles[0].activation(0.2), 0.75);
  EXPECT_DOUBLE_EQ(m2.muscles[0].activation(9.0), 0.5);
}

TEST_F(SceneKindsTest, LayerJointsLinksContacts) {
  const sim::Model<double> m = Parse(scene_).model;
  // Layer: its 42 nodes at 5 mm outside the union of the three pieces.
  ASSERT_EQ(m.layers.size(), 1u);
  EXPECT_EQ(m.layers[0].region, 3);
  EXPECT_EQ(m.layers[0].nodes.size(), 42u);
  const sim::LayerBinding& b = m.layers[0].binding;
  EXPECT_EQ(b.followed.rows(), 320);  // all sphere triangles
  ASSERT_EQ(b.offset_m.size(), 42u);
  for (double o : b.offset_m) EXPECT_DOUBLE_EQ(o, 0.005);
  // Without offset_m each node keeps its distance: about 10 mm here.
  Json j = scene_;
  j["regions"][3]["layer"].erase("offset_m");
  const sim::Model<double> m2 = Parse(j).model;
  for (double o : m2.layers[0].binding.offset_m) EXPECT_NEAR(o, 0.01, 0.003);

  ASSERT_EQ(m.joints.size(), 2u);
  const sim::Joint& pin = m.joints[0];
  EXPECT_EQ(pin.name, "pin");
  EXPECT_EQ(pin.type, sim::JointType::kHinge);
  EXPECT_EQ(pin.body_a, 1);
  EXPECT_EQ(pin.body_b, -1);  // the world
  const Eigen::Vector3d knob_c = m.rigid_bodies[1].rest_centre_m;
  EXPECT_NEAR((pin.anchor_a_body_m - (Eigen::Vector3d(0.19, 0, 0) - knob_c)).norm(), 0, 1e-15);
  EXPECT_EQ(pin.anchor_b_body_m, Eigen::Vector3d(0.19, 0, 0));
  EXPECT_EQ(pin.axis_a_body, Eigen::Vector3d(0, 1, 0));
  const sim::Joint& ball = m.joints[1];
  EXPECT_EQ(ball.type, sim::JointType::kBall);
  EXPECT_EQ(ball.body_b, 2);
  EXPECT_NEAR((ball.anchor_b_body_m - (Eigen::Vector3d(0.2, 0.1, 0) - m.rigid_bodies[2].rest_centre_m)).norm(), 0,
              1e-15);

  ASSERT_EQ(m.links.size(), 2u);
  EXPECT_EQ(m.links[0].name, "tendon");
  EXPECT_EQ(m.links[0].element, m.regions[4].elements[0]);
  EXPECT_DOUBLE_EQ(m.links[0].k_N_per_m, 30);
  // Rest length at rest: the knob's vertex 0 to the tissue's surface, > 0.1 m away.
  EXPECT_GT(m.links[0].rest_length_m, 0.1);
  EXPECT_DOUBLE_EQ(m.links[1].rest_length_m, 0.02);
  EXPECT_EQ(m.links[1].element, m.regions[0].elements[1]);

  ASSERT_EQ(m.contacts.size(), 1u);
  EXPECT_EQ(m.contacts[0].name, "touch");
  EXPECT_EQ(m.contacts[0].elements.size(), 42u);
  EXPECT_EQ(m.contacts[0].surface.rows(), 80);
  EXPECT_DOUBLE_EQ(m.contacts[0].margin_m, 0.001);
}

TEST_F(SceneKindsTest, ErrorsNameThePointer) {
  auto expect = [&](const Json& j, const std::string& text) {
    const std::string e = Error(j);
    EXPECT_NE(e.find(text), std::string::npos) << "got: " << e << "\nwanted: " << text;
  };
  Json j = scene_;
  j["regions"][2]["kind"] = "bony";
  expect(j, "scene.json: /regions/2/kind: unknown region kind \"bony\"");
  j = scene_;
  j["joints"][0].erase("axis");
  expect(j, "scene.json: /joints/0: missing required key \"axis\"");
  j = scene_;
  j["joints"][1]["axis"] = {0, 0, 1};
  expect(j, "scene.json: /joints/1/axis: a ball joint has no axis");
  j = scene_;
  j["joints"][0]["axis"] = {0, 0, 0};
  expect(j, "scene.json: /joints/0/axis: the hinge axis is zero");
  j = scene_;
  j["joints"][0]["type"] = "slider";
  expect(j, "scene.json: /joints/0/type: unknown joint type \"slider\"");
  j = scene_;
  j["joints"][1]["region_b"] = "tissue";
  expect(j, "scene.json: /joints/1/region_b: a joint connects rigid regions; \"tissue\" is elastic");
  j = scene_;
  j["regions"][3]["layer"]["follows"][1] = "spleen";
  expect(j, "scene.json: /regions/3/layer/follows/1: a layer follows no region named \"spleen\"");
  j = scene_;
  j["regions"][3]["layer"]["follows"][1] = "skin";
  expect(j, "scene.json: /regions/3/layer/follows/1: a layer cannot follow itself");
  j = scene_;
  j["regions"][3].erase("layer");
  expect(j, "scene.json: /regions/3: missing required key \"layer\"");
  j = scene_;
  j["regions"][0]["contraction"]["activation"] = Json::parse(R"({"events": [[0, 0], [0.1, 1.5]]})");
  expect(j, "scene.json: /regions/0/contraction/activation/events/1/1: an activation must lie in [0, 1], got 1.5");
  j = scene_;
  j["regions"][0]["contraction"]["activation"]["periodic"]["relaxation_s"] = 0.2;
  expect(j, "scene.json: /regions/0/contraction/activation/periodic: contraction_s + relaxation_s (0.25 s) exceeds period_s (0.2 s)");
  j = scene_;
  j["regions"][0]["contraction"]["activation"]["periodic"]["peak"] = -0.1;
  expect(j, "scene.json: /regions/0/contraction/activation/periodic/peak: expected a number in [0, 1]");
  j = scene_;
  j["regions"][0]["contraction"]["activation"] = Json::object();
  expect(j, "scene.json: /regions/0/contraction/activation: give exactly one of \"events\" and \"periodic\"");
  j = scene_;
  j["regions"][0]["contraction"]["speed"] = 1;
  expect(j, "scene.json: /regions/0/contraction/speed: unknown key \"speed\"");
  j = scene_;
  j["regions"][0]["contraction"]["rims"] = {{"a", {0}}, {"b", {100000}}};
  j["regions"][0]["contraction"].erase("direction");
  expect(j, "scene.json: /regions/0/contraction/rims/b/0: integer 100000 out of range");
  j = scene_;
  j["regions"][2]["contraction"] = j["regions"][0]["contraction"];
  expect(j, "scene.json: /regions/2/contraction: \"contraction\" applies to muscular regions, not elastic");
  j = scene_;
  j["regions"][2]["rigid"] = {{"motion", "fixed"}};
  expect(j, "scene.json: /regions/2/rigid: \"rigid\" applies to rigid regions, not elastic");
  j = scene_;
  j["regions"][1]["rigid"]["motion"] = "wobbly";
  expect(j, "scene.json: /regions/1/rigid/motion: unknown rigid motion \"wobbly\"");
  j = scene_;
  j["regions"][1]["rigid"]["motion"] = "free";  // an open band has no inertia
  expect(j, "scene.json: /regions/1/mesh: inline mesh: a closed manifold surface is required");
  j = scene_;
  j["regions"][5]["rigid"]["drive"].erase("axis");
  expect(j, "scene.json: /regions/5/rigid/drive: \"angle_events_rad\" and \"axis\" go together");
  j = scene_;
  j["contacts"][0]["region_b"] = "tissue";
  expect(j, "scene.json: /contacts/0/region_b: a contact needs region_b to be a closed surface");
  j = scene_;
  j["links"][0]["vertex_a"] = 42;
  expect(j, "scene.json: /links/0/vertex_a: integer 42 out of range 0..41");
  j = scene_;
  j["links"][1]["name"] = "tendon";
  expect(j, "scene.json: /links/1: another item is already named \"tendon\"");
  // A builder error found late (in Build) is mapped back to the muscle's contraction.
  j = scene_;
  j["regions"][0]["contraction"]["direction"] = {0.3, 0.7, 0.1};
  j["regions"][0]["contraction"]["min_abs_cos"] = 1.0;
  expect(j, "scene.json: /regions/0/contraction: muscle 'muscle': no mesh edge follows the contraction direction");
}

// Lungs with their own pressure (lung_mechanics): the keys land in the
// model's lung law, V0 from a rest pleural pressure, monitors appear, and bad
// values name their pointer.
TEST_F(SceneKindsTest, LungMechanics) {
  Json j = scene_;
  j["lung_mechanics"] = Json::parse(R"([{"region": "skin", "compliance_m3_per_Pa": 2e-7,
      "rest_pleural_pressure_Pa": -490, "balanced_pleural_pressure_Pa": -490,
      "resistance_Pa_s_per_m3": 2e5, "abdominal_compartment": "body"}])");
  const Scene scene = Parse(j);
  ASSERT_EQ(scene.model.lungs.size(), 1u);
  const sim::LungMechanics<double>& lung = scene.model.lungs[0];
  EXPECT_EQ(lung.name, "skin");
  EXPECT_EQ(lung.layer, 0);
  EXPECT_EQ(lung.compliance_m3_per_Pa, 2e-7);
  EXPECT_EQ(lung.resistance_Pa_s_per_m3, 2e5);
  EXPECT_EQ(lung.balanced_pleural_pressure_Pa, -490.0);
  EXPECT_EQ(lung.abdominal_compartment, 0);
  const int skin = scene.model.FindRegion("skin");
  const double v_rest = sim::SurfaceVolume(scene.model.x, scene.model.regions[skin].triangles);
  EXPECT_NEAR(lung.relaxation_volume_m3, v_rest - 2e-7 * 490, 1e-15);
  sim::Model<double> model = scene.model;
  sim::Simulator<double> sim(&model, scene.options);
  const auto& cols = sim.MonitorColumns();
  for (const char* c : {"skin.volume_m3", "skin.flow_m3_per_s", "skin.alveolar_pressure_Pa", "skin.pleural_pressure_Pa",
                        "skin.transdiaphragmatic_pressure_Pa"})
    EXPECT_EQ(std::count(cols.begin(), cols.end(), c), 1) << c;
  const std::vector<double> row = sim.SampleMonitors();
  const size_t pl = std::find(cols.begin(), cols.end(), "skin.pleural_pressure_Pa") - cols.begin();
  EXPECT_NEAR(row[pl], -490.0, 1e-9);
  // A curve instead of C_L and V0.
  j["lung_mechanics"][0] = Json::parse(R"({"region": "skin", "recoil_curve": [[5e-4, 0], [9e-4, 400], [2e-3, 3000]],
      "resistance_Pa_s_per_m3": 0})");
  EXPECT_EQ(Parse(j).model.lungs[0].curve_pressure_Pa.size(), 3u);

  auto expect = [&](const Json& bad, const std::string& text) {
    const std::string e = Error(bad);
    EXPECT_NE(e.find(text), std::string::npos) << "got: " << e << "\nwanted: " << text;
  };
  Json b = j;
  b["lung_mechanics"][0]["recoil_curve"][2][1] = 100;
  expect(b, "scene.json: /lung_mechanics/0/recoil_curve/2/1: pressures must increase with volume");
  b = j;
  b["lung_mechanics"][0]["compliance_m3_per_Pa"] = 1e-6;
  expect(b, "scene.json: /lung_mechanics/0/compliance_m3_per_Pa: not allowed with recoil_curve");
  b = j;
  b["lung_mechanics"][0] = Json::parse(R"({"region": "skin", "compliance_m3_per_Pa": 2e-6, "resistance_Pa_s_per_m3": 1})");
  expect(b, "scene.json: /lung_mechanics/0: exactly one of relaxation_volume_m3 and rest_pleural_pressure_Pa");
  b["lung_mechanics"][0]["relaxation_volume_m3"] = 1e-3;
  b["lung_mechanics"][0]["abdominal_compartment"] = "belly";
  expect(b, "scene.json: /lung_mechanics/0/abdominal_compartment: no compartment named \"belly\"");
  b["lung_mechanics"][0].erase("abdominal_compartment");
  b["lung_mechanics"][0]["region"] = "tissue";
  expect(b, "scene.json: /lung_mechanics/0/region: a lung needs a closed surface");
  b["lung_mechanics"][0]["region"] = "skin";
  b["lung_mechanics"][0]["compliance_m3_per_Pa"] = -1;
  expect(b, "scene.json: /lung_mechanics/0/compliance_m3_per_Pa:");
  b["lung_mechanics"][0]["compliance_m3_per_Pa"] = 1e-6;
  b["lung_mechanics"][0]["volume_L"] = 3;
  expect(b, "scene.json: /lung_mechanics/0/volume_L: unknown key");
}

// The shipped example: Figure 2 in miniature runs 0.2 s (one contraction and
// relaxation) without the stability guard firing, the compartment volume is
// held, the muscle's left tip moves right (+x) while it contracts and the
// tissue's right tip bulges out (+x).
TEST(SceneKindsExample, ComplexObjectSimulates) {
  const std::filesystem::path path = std::filesystem::path(RESPIRA_TEST_DATA_DIR) / ".." / ".." / "examples" /
                                     "scenes" / "complex_object.json";
  Scene s = LoadScene(path.string());
  sim::Model<double>& m = s.model;
  ASSERT_EQ(m.regions.size(), 4u);
  EXPECT_EQ(m.regions[0].kind, sim::RegionKind::kMuscular);
  EXPECT_EQ(m.regions[1].kind, sim::RegionKind::kRigid);
  EXPECT_EQ(m.regions[2].kind, sim::RegionKind::kElastic);
  EXPECT_EQ(m.regions[3].kind, sim::RegionKind::kLayer);
  ASSERT_EQ(m.muscles.size(), 1u);
  const sim::PeriodicActivation& p = m.muscles[0].activation.periodic();
  EXPECT_EQ(p.contraction_s, p.relaxation_s);  // equal phase durations
  ASSERT_EQ(m.compartments.size(), 1u);
  ASSERT_EQ(m.tracked.size(), 2u);
  const sim::Index tip = m.tracked[0].element, far_tip = m.tracked[1].element;
  const double tip_x0 = m.x(0, tip), far_x0 = m.x(0, far_tip);
  const double v0 = m.compartments[0].target_volume_m3;

  s.options.duration_s = 0.2;
  sim::Simulator<double> simulator(&m, s.options);
  double max_tip_dx = 0, max_far_dx = 0;
  const sim::SimulationSummary summary = simulator.Run([&](const sim::Simulator<double>& sm) {
    max_tip_dx = std::max(max_tip_dx, sm.model().x(0, tip) - tip_x0);
    max_far_dx = std::max(max_far_dx, sm.model().x(0, far_tip) - far_x0);
    return true;
  });
  ASSERT_EQ(summary.termination_type, sim::TerminationType::kCompleted) << summary.FullReport();
  EXPECT_EQ(summary.steps, 1000);
  // Contraction pulls the muscle's tip towards the bone (about 3.7 mm at the
  // peak), and the volume it pushes out bulges the tissue's tip (about 2 mm).
  EXPECT_GT(max_tip_dx, 1e-3);
  EXPECT_GT(max_far_dx, 1e-3);
  EXPECT_NEAR(simulator.CompartmentVolume(0), v0, 1e-9 * v0);
}

}  // namespace
}  // namespace respira::data_io
