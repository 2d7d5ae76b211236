// WriteSubjectScene: a fake registration result with a known truth (the 20 mm
// generic trunk moved by a known similarity, its soft regions and layers also
// by a smooth warp) is written as a subject scene, which must keep the generic
// arrays, names and vertex order, re-derive the geometry (joint anchors,
// explicit vertex lists for coordinate selections) and simulate a breath that
// looks like the generic one scaled by s^3 (issue 9, section 3.3).
#include "respira/registration/subject_scene.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "apps/cli_test_util.h"
#include "respira/data_io/error.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/scene.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using respira::registration::SubjectSceneReport;
using respira::registration::WriteSubjectScene;
using respira::testing::ReadCsv;
using respira::testing::RunRespira;

constexpr double kPi = 3.14159265358979323846;

Json ReadJson(const std::string& path) {
  std::ifstream in(path);
  return Json::parse(in);
}

// Generic -> subject similarity: scale 1.1, 10 degrees about an oblique axis, 50 mm.
Eigen::Matrix4d KnownSimilarity() {
  Eigen::Matrix4d S = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(10.0 * kPi / 180.0, Eigen::Vector3d(0.2, 0.3, 1.0).normalized()).toRotationMatrix();
  S.topLeftCorner<3, 3>() = 1.1 * R;
  S.topRightCorner<3, 1>() = Eigen::Vector3d(0.03, -0.02, 0.035);  // 50 mm
  return S;
}

// A smooth warp of the generic rest shape: two Gaussian radial basis
// functions of 6 mm amplitude and 150 mm length.
Eigen::Vector3d Warp(const Eigen::Vector3d& p) {
  const Eigen::Vector3d c1(0.05, 0.05, -0.05), c2(-0.08, -0.02, 0.1);
  const double L = 0.15;
  return 0.006 * std::exp(-(p - c1).squaredNorm() / (L * L)) * Eigen::Vector3d(0.6, 0.8, 0.0) +
         0.006 * std::exp(-(p - c2).squaredNorm() / (L * L)) * Eigen::Vector3d(0.0, -0.6, 0.8);
}

// The fake registration result: bones by the similarity alone, every other
// element (soft regions, layers) by the similarity after the warp.
respira::sim::Matrix3X<double> FakeSubject(const respira::sim::Model<double>& m, const Eigen::Matrix4d& S) {
  std::vector<uint8_t> bone(static_cast<size_t>(m.num_elements()), 0);
  for (const auto& b : m.rigid_bodies)
    for (auto e : b.elements) bone[static_cast<size_t>(e)] = 1;
  respira::sim::Matrix3X<double> x(3, m.num_elements());
  for (respira::sim::Index e = 0; e < m.num_elements(); ++e) {
    const Eigen::Vector3d p = m.x.col(e);
    const Eigen::Vector3d q = bone[static_cast<size_t>(e)] ? p : Eigen::Vector3d(p + Warp(p));
    x.col(e) = S.topLeftCorner<3, 3>() * q + S.topRightCorner<3, 1>();
  }
  return x;
}

// One 20 mm trunk for the whole suite (phantom + its breath take a while).
class SubjectScene : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(
        (fs::temp_directory_path() / ("respira_subject_" + std::to_string(::getpid()))).string());
    fs::remove_all(*dir_);
    std::string out;
    ASSERT_EQ(RunRespira("phantom trunk --mean-edge-m 0.02 --out '" + *dir_ + "/generic'", &out), 0) << out;
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
  }
  static std::string Generic() { return *dir_ + "/generic/scene.json"; }
  static std::string* dir_;
};
std::string* SubjectScene::dir_ = nullptr;

TEST_F(SubjectScene, KeepsArraysNamesAndVertexOrderAndRederivesGeometry) {
  const respira::data_io::Scene generic = respira::data_io::LoadScene(Generic());
  const Eigen::Matrix4d S = KnownSimilarity();
  const auto x = FakeSubject(generic.model, S);
  const SubjectSceneReport report = WriteSubjectScene(Generic(), x, S, *dir_ + "/subject");
  ASSERT_TRUE(report.IsUsable()) << report.problems.front();

  const Json g = ReadJson(Generic()), s = ReadJson(report.scene_path);
  for (const char* array : {"regions", "compartments", "loads", "constraints", "joints", "links"}) {
    ASSERT_EQ(s[array].size(), g[array].size()) << array;
    for (size_t i = 0; i < g[array].size(); ++i) {
      if (g[array][i].contains("name")) {
        EXPECT_EQ(s[array][i]["name"], g[array][i]["name"]) << array << i;
      }
    }
  }
  // Parameters are untouched (only the mesh object differs in the trunk's regions).
  for (size_t r = 0; r < g["regions"].size(); ++r) {
    Json a = g["regions"][r], b = s["regions"][r];
    a.erase("mesh");
    b.erase("mesh");
    EXPECT_EQ(a, b) << r;
  }
  // Every mesh: same vertex count and order (vertex i = x of element i of the region), metres.
  for (size_t r = 0; r < generic.model.regions.size(); ++r) {
    const auto& region = generic.model.regions[r];
    EXPECT_EQ(s["regions"][r]["mesh"], Json({{"file", region.name + ".ply"}, {"units", "m"}}));
    const respira::data_io::Mesh mesh =
        respira::data_io::ReadMesh(*dir_ + "/subject/" + region.name + ".ply");
    ASSERT_EQ(mesh.V.rows(), static_cast<Eigen::Index>(region.elements.size())) << region.name;
    double worst = 0;
    for (size_t i = 0; i < region.elements.size(); ++i)
      worst = std::max(
          worst, (mesh.V.row(static_cast<Eigen::Index>(i)).transpose() - x.col(region.elements[i])).norm());
    EXPECT_LT(worst, 1e-7) << region.name;  // PLY stores float32: 0.1 um
  }
  // Bones moved by S alone: each bone's fitted transform is S, so joint
  // anchors are S(anchor) and hinge axes R axis.
  const Eigen::Matrix3d R = S.topLeftCorner<3, 3>() / 1.1;
  for (size_t j = 0; j < g["joints"].size(); ++j) {
    const Eigen::Vector3d a(g["joints"][j]["anchor_m"][0], g["joints"][j]["anchor_m"][1],
                            g["joints"][j]["anchor_m"][2]);
    const Eigen::Vector3d b(s["joints"][j]["anchor_m"][0], s["joints"][j]["anchor_m"][1],
                            s["joints"][j]["anchor_m"][2]);
    EXPECT_LT((b - (S.topLeftCorner<3, 3>() * a + S.topRightCorner<3, 1>())).norm(), 1e-9) << j;
    const Eigen::Vector3d ga(g["joints"][j]["axis"][0], g["joints"][j]["axis"][1], g["joints"][j]["axis"][2]);
    const Eigen::Vector3d sa(s["joints"][j]["axis"][0], s["joints"][j]["axis"][1], s["joints"][j]["axis"][2]);
    EXPECT_LT((sa - R * ga.normalized()).norm(), 1e-9) << j;
  }
  for (size_t r = 0; r < report.region_transform.size(); ++r)
    if (generic.model.regions[r].kind == respira::sim::RegionKind::kRigid) {
      EXPECT_LT((report.region_transform[r] - S).norm(), 1e-9) << generic.model.regions[r].name;
      EXPECT_LT(report.region_transform_rms_m[r], 1e-9);
    }
  // The pelvic floor (below_z_m) is now an explicit vertex list and selects
  // the same elements as in the generic scene; the nearest_to_m monitor is a vertex.
  const Json& floor = s["constraints"][0]["elements"];
  EXPECT_FALSE(floor.contains("below_z_m"));
  EXPECT_EQ(floor["region"], "abdomen");
  ASSERT_TRUE(floor.contains("vertices"));
  const respira::data_io::Scene subject = respira::data_io::LoadScene(report.scene_path);
  ASSERT_EQ(subject.model.num_elements(), generic.model.num_elements());
  EXPECT_EQ(subject.model.fixed, generic.model.fixed);
  ASSERT_EQ(subject.model.tracked.size(), generic.model.tracked.size());
  for (size_t t = 0; t < generic.model.tracked.size(); ++t)
    EXPECT_EQ(subject.model.tracked[t].element, generic.model.tracked[t].element)
        << generic.model.tracked[t].name;
  EXPECT_FALSE(s["monitors"]["track"][1].contains("nearest_to_m"));
  // Target volumes are the subject's: the compartment is the warped cavity,
  // close to s^3 times the generic one (the warp changes it by a few %).
  const double ratio =
      subject.model.compartments[0].target_volume_m3 / generic.model.compartments[0].target_volume_m3;
  EXPECT_NEAR(ratio, 1.331, 0.1);
}

TEST_F(SubjectScene, SimulatesABreathLikeTheGenericScaled) {
  const respira::data_io::Scene generic = respira::data_io::LoadScene(Generic());
  const Eigen::Matrix4d S = KnownSimilarity();
  const SubjectSceneReport report =
      WriteSubjectScene(Generic(), FakeSubject(generic.model, S), S, *dir_ + "/breath");
  ASSERT_TRUE(report.IsUsable()) << report.problems.front();
  std::string out;
  ASSERT_EQ(RunRespira("simulate '" + Generic() + "' --out '" + *dir_ + "/generic_run'", &out), 0) << out;
  ASSERT_EQ(RunRespira("simulate '" + report.scene_path + "' --out '" + *dir_ + "/subject_run'", &out), 0)
      << out;
  EXPECT_EQ(ReadJson(*dir_ + "/subject_run/summary.json")["termination_type"], "completed");
  const auto g = ReadCsv(*dir_ + "/generic_run/monitors.csv"),
             m = ReadCsv(*dir_ + "/subject_run/monitors.csv");
  // Directions of the subject frame: down = R (0, 0, -1), anterior = R (0, 1, 0).
  const Eigen::Matrix3d R = S.topLeftCorner<3, 3>() / 1.1;
  const Eigen::Vector3d down = R * Eigen::Vector3d(0, 0, -1), anterior = R * Eigen::Vector3d(0, 1, 0);
  auto max_along = [&](const respira::testing::Csv& csv, const std::string& name, const Eigen::Vector3d& d) {
    const auto x = csv.Column(name + ".x_m"), y = csv.Column(name + ".y_m"), z = csv.Column(name + ".z_m");
    double best = -1e9;
    for (size_t i = 0; i < x.size(); ++i)
      best = std::max(best, (Eigen::Vector3d(x[i] - x[0], y[i] - y[0], z[i] - z[0])).dot(d));
    return best;
  };
  const double apex_down = max_along(m, "apex", down);
  EXPECT_GT(apex_down, 0.010);
  EXPECT_LT(apex_down, 0.030);
  EXPECT_GT(max_along(m, "abdomen_front", anterior), 0.0005);
  auto tidal = [](const respira::testing::Csv& csv) {
    const auto v = csv.Column("lungs.volume_m3");
    return *std::max_element(v.begin(), v.end()) - v.front();
  };
  const double expected = tidal(g) * std::pow(1.1, 3);
  std::printf("apex down %.1f mm, tidal volume %.3f L (generic %.3f L x 1.1^3 = %.3f L)\n", 1e3 * apex_down,
              1e3 * tidal(m), 1e3 * tidal(g), 1e3 * expected);
  EXPECT_NEAR(tidal(m), expected, 0.3 * expected);
}

TEST_F(SubjectScene, BadPositionsNameTheScene) {
  respira::sim::Matrix3X<double> x(3, 5);
  x.setZero();
  try {
    WriteSubjectScene(Generic(), x, Eigen::Matrix4d::Identity(), *dir_ + "/bad");
    FAIL() << "no error";
  } catch (const respira::data_io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("5 elements"), std::string::npos) << e.what();
  }
  const respira::data_io::Scene generic = respira::data_io::LoadScene(Generic());
  auto x_nan = generic.model.x;
  x_nan(1, 7) = NAN;
  EXPECT_THROW(WriteSubjectScene(Generic(), x_nan, Eigen::Matrix4d::Identity(), *dir_ + "/bad"),
               respira::data_io::IoError);
}

// A flipped region is reported (inverted triangles), not silently written as usable.
TEST_F(SubjectScene, InvertedTrianglesAreProblems) {
  const respira::data_io::Scene generic = respira::data_io::LoadScene(Generic());
  auto x = generic.model.x;
  const int d = generic.model.FindRegion("diaphragm");
  // Mirror the dome left-right (x -> -x): its near-horizontal triangles turn upside down.
  for (auto e : generic.model.regions[static_cast<size_t>(d)].elements) x(0, e) = -x(0, e);
  const SubjectSceneReport report =
      WriteSubjectScene(Generic(), x, Eigen::Matrix4d::Identity(), *dir_ + "/flip");
  ASSERT_FALSE(report.IsUsable());
  bool found = false;
  for (const std::string& p : report.problems) found = found || p.find("'diaphragm'") != std::string::npos;
  EXPECT_TRUE(found);
}

}  // namespace
