// `respira register`, end to end: a twin (the 20 mm generic trunk's skin
// vertices moved by a known similarity, written as CSV markers with the
// data_io writer, and a placement map of those vertices) is registered and
// the similarity recovered; bad inputs exit 2 naming the file and the item.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "apps/cli_test_util.h"
#include "respira/data_io/markers.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/scene.h"
#include "respira/data_io/vtk_output.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using respira::testing::RunRespira;

constexpr double kPi = 3.14159265358979323846;

class RegisterCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(
        (fs::temp_directory_path() / ("respira_register_" + std::to_string(::getpid()))).string());
    fs::remove_all(*dir_);
    std::string out;
    ASSERT_EQ(RunRespira("phantom trunk --mean-edge-m 0.02 --out '" + *dir_ + "/generic'", &out), 0) << out;
    scene_ = new respira::data_io::Scene(respira::data_io::LoadScene(*dir_ + "/generic/scene.json"));
    // Markers on every 25th skin vertex of the front and the sides (y > -0.05 m).
    const auto& m = scene_->model;
    const auto& skin = m.regions[static_cast<size_t>(m.FindRegion("skin"))];
    for (size_t i = 0; i < skin.elements.size(); i += 25)
      if (m.x(1, skin.elements[i]) > -0.05) vertices_->push_back(static_cast<int>(i));
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
    delete scene_;
  }
  static std::string Generic() { return *dir_ + "/generic/scene.json"; }
  std::string Path(const std::string& name) const { return *dir_ + "/" + name; }
  static Eigen::Matrix4d Truth() {
    Eigen::Matrix4d S = Eigen::Matrix4d::Identity();
    S.topLeftCorner<3, 3>() =
        1.05 * Eigen::AngleAxisd(5 * kPi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    S.topRightCorner<3, 1>() = Eigen::Vector3d(0.02, 0.01, -0.01);
    return S;
  }
  // Markers M00, M01, ... at the placed skin vertices moved by S, 3 frames,
  // lengths multiplied by `unit_factor` (1000: millimetres written as metres).
  // noise_m: Gaussian noise per axis (seeded).
  // missing_every: every n-th sample missing (0: none). A .trc path is written as TRC in millimetres.
  static void WriteMarkers(const std::string& path, double unit_factor = 1.0, double noise_m = 0.0,
                           int missing_every = 0) {
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0.0, 1.0);
    const auto& m = scene_->model;
    const auto& skin = m.regions[static_cast<size_t>(m.FindRegion("skin"))];
    respira::data_io::MarkerTrajectories t;
    for (size_t k = 0; k < vertices_->size(); ++k) t.labels.push_back(Label(k));
    t.rate_hz = 100;
    t.Resize(3, static_cast<int>(vertices_->size()));
    const Eigen::Matrix4d S = Truth();
    for (int f = 0; f < 3; ++f)
      for (size_t k = 0; k < vertices_->size(); ++k) {
        const Eigen::Vector3d p = m.x.col(skin.elements[static_cast<size_t>((*vertices_)[k])]);
        const Eigen::Vector3d n(noise(rng), noise(rng), noise(rng));
        if (missing_every > 0 && (f * 7 + static_cast<int>(k)) % missing_every == 0) continue;
        t.Set(f, static_cast<int>(k),
              unit_factor * (S.topLeftCorner<3, 3>() * p + S.topRightCorner<3, 1>() + noise_m * n));
      }
    if (path.size() > 4 && path.substr(path.size() - 4) == ".trc")
      respira::data_io::WriteTrc(path, t);
    else
      respira::data_io::WriteMarkerCsv(path, t);
  }
  static std::string Label(size_t k) { return (k < 10 ? "M0" : "M") + std::to_string(k); }
  // A placement map of the first n markers (all if n < 0), optionally with a bad entry appended.
  static void WriteMap(const std::string& path, int n = -1, const std::string& extra = "") {
    std::ofstream o(path);
    o << R"({"format": "respira-marker-placement", "version": 1, "markers": [)";
    const size_t count = n < 0 ? vertices_->size() : static_cast<size_t>(n);
    for (size_t k = 0; k < count; ++k)
      o << (k ? ",\n" : "") << R"({"label": ")" << Label(k) << R"(", "region": "skin", "vertex": )"
        << (*vertices_)[k] << "}";
    if (!extra.empty()) o << (count ? ",\n" : "") << extra;
    o << "]}\n";
  }
  static std::string* dir_;
  static respira::data_io::Scene* scene_;
  static std::vector<int>* vertices_;
};
std::string* RegisterCli::dir_ = nullptr;
respira::data_io::Scene* RegisterCli::scene_ = nullptr;
std::vector<int>* RegisterCli::vertices_ = new std::vector<int>();

TEST_F(RegisterCli, RecoversAKnownSimilarityAndWritesTheSubjectScene) {
  ASSERT_GE(vertices_->size(), 20u);
  WriteMarkers(Path("markers.csv"));
  WriteMap(Path("map.json"));
  std::string out;
  const int rc = RunRespira("register --model '" + Generic() + "' --markers '" + Path("markers.csv") +
                                "' --placement '" + Path("map.json") + "' --out '" + Path("twin") + "'",
                            &out);
  ASSERT_EQ(rc, 0) << out;
  std::ifstream in(Path("twin/registration.json"));
  const Json r = Json::parse(in);
  EXPECT_EQ(r["termination_type"], "converged");
  EXPECT_NEAR(r["similarity"]["scale"].get<double>(), 1.05, 1e-3);
  const Eigen::Matrix4d S = Truth();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r["similarity"]["matrix"][i][3].get<double>(), S(i, 3), 1e-3) << i;
  EXPECT_LT(r["markers"]["inliers"]["rms_m"].get<double>(), 0.5e-3);
  EXPECT_EQ(r["markers"]["each"].size(), vertices_->size());
  EXPECT_EQ(r["inputs"]["frame"], 0);
  EXPECT_TRUE(r["subject_scene"]["usable"].get<bool>());
  // The subject scene loads, with the generic's element count, and its skin is the truth's.
  const auto subject = respira::data_io::LoadScene(Path("twin/subject/scene.json"));
  ASSERT_EQ(subject.model.num_elements(), scene_->model.num_elements());
  const auto& skin = scene_->model.regions[static_cast<size_t>(scene_->model.FindRegion("skin"))];
  double sum2 = 0;
  for (auto e : skin.elements) {
    const Eigen::Vector3d truth = S.topLeftCorner<3, 3>() * scene_->model.x.col(e) + S.topRightCorner<3, 1>();
    sum2 += (subject.model.x_rest.col(e) - truth).squaredNorm();
  }
  const double skin_rms = std::sqrt(sum2 / static_cast<double>(skin.elements.size()));
  std::printf("skin vertex RMS error %.3f mm\n", 1e3 * skin_rms);
  EXPECT_LT(skin_rms, 2e-3);
  const auto residuals = respira::data_io::ReadPolyDataFrame(Path("twin/residuals.vtp"));
  EXPECT_EQ(residuals.V_m.rows(), static_cast<Eigen::Index>(vertices_->size()));
}

// The same twin as TRC (millimetres) with 1 mm noise and 10% missing samples.
TEST_F(RegisterCli, NoisyTrcTwin) {
  WriteMarkers(Path("noisy.trc"), 1.0, 1e-3, 10);
  WriteMap(Path("map.json"));
  std::string out;
  ASSERT_EQ(
      RunRespira("register --model '" + Generic() + "' --markers '" + Path("noisy.trc") + "' --placement '" +
                     Path("map.json") + "' --accept-poor-fit --out '" + Path("noisy") + "'",
                 &out),
      0)
      << out;
  std::ifstream in(Path("noisy/registration.json"));
  const Json r = Json::parse(in);
  EXPECT_NEAR(r["similarity"]["scale"].get<double>(), 1.05, 0.01);
  // Frame 0 misses every 10th marker; the default frame is the first with the most usable markers.
  EXPECT_EQ(r["inputs"]["frame"], 0);
  EXPECT_LE(r["markers"]["inliers"]["rms_m"].get<double>(), 2 * std::sqrt(3.0) * 1e-3);
  const Eigen::Matrix4d S = Truth();
  const auto subject = respira::data_io::LoadScene(Path("noisy/subject/scene.json"));
  const auto& skin = scene_->model.regions[static_cast<size_t>(scene_->model.FindRegion("skin"))];
  double sum2 = 0;
  for (int v : *vertices_) {
    const auto e = skin.elements[static_cast<size_t>(v)];
    const Eigen::Vector3d truth = S.topLeftCorner<3, 3>() * scene_->model.x.col(e) + S.topRightCorner<3, 1>();
    sum2 += (subject.model.x_rest.col(e) - truth).squaredNorm();
  }
  const double rms = std::sqrt(sum2 / static_cast<double>(vertices_->size()));
  std::printf("skin error at the markers' vertices: %.2f mm RMS (1 mm noise per axis)\n", 1e3 * rms);
  EXPECT_LT(rms, 3e-3);
}

// The truth's diaphragm as a surface in the markers' frame, and tracking of
// the three (identical) frames.
TEST_F(RegisterCli, SurfacesAndTracking) {
  WriteMarkers(Path("markers.csv"));
  WriteMap(Path("map.json"));
  const auto& m = scene_->model;
  const auto& dome = m.regions[static_cast<size_t>(m.FindRegion("diaphragm"))];
  std::map<int, int> local;
  for (size_t i = 0; i < dome.elements.size(); ++i) local.emplace(dome.elements[i], static_cast<int>(i));
  respira::data_io::Mesh mesh;
  mesh.V.resize(static_cast<Eigen::Index>(dome.elements.size()), 3);
  const Eigen::Matrix4d S = Truth();
  for (size_t i = 0; i < dome.elements.size(); ++i)
    mesh.V.row(static_cast<Eigen::Index>(i)) =
        (S.topLeftCorner<3, 3>() * m.x.col(dome.elements[i]) + S.topRightCorner<3, 1>()).transpose();
  mesh.F.resize(dome.triangles.rows(), 3);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) mesh.F(f, k) = local.at(dome.triangles(f, k));
  respira::data_io::WriteMesh(Path("dome.ply"), mesh);
  std::string out;
  // --accept-poor-fit: Track gives each frame a fixed budget (4 outer loops)
  // and reports no_convergence when a frame uses it all, which these three
  // identical frames do (a known defect, 2026-12-15); the poses are checked below.
  const int rc = RunRespira("register --model '" + Generic() + "' --markers '" + Path("markers.csv") +
                                "' --placement '" + Path("map.json") + "' --surface '" + Path("dome.ply") +
                                "' --surface-region diaphragm --surface-frame markers --track --accept-poor-fit --out '" +
                                Path("track") + "'",
                            &out);
  ASSERT_EQ(rc, 0) << out;
  std::ifstream in(Path("track/registration.json"));
  const Json r = Json::parse(in);
  ASSERT_EQ(r["surfaces"].size(), 1u);
  EXPECT_EQ(r["surfaces"][0]["region"], "diaphragm");
  EXPECT_LT(r["surfaces"][0]["measured_to_model"]["rms_m"].get<double>(), 0.5e-3);
  const auto d = respira::data_io::ReadPolyDataFrame(Path("track/subject/dome_distance.vtp"));
  EXPECT_EQ(d.V_m.rows(), mesh.V.rows());
  ASSERT_EQ(d.point_data.size(), 1u);
  EXPECT_EQ(d.point_data[0].name, "distance_m");
  EXPECT_LT(d.point_data[0].values.maxCoeff(), 2e-3);
  // tracking.csv: one row per frame; the spine (fixed bone) pose is the similarity's translation part.
  const auto csv = respira::testing::ReadCsv(Path("track/tracking.csv"));
  ASSERT_EQ(csv.rows.size(), 3u);
  EXPECT_EQ(csv.header.front(), "time_s");
  EXPECT_EQ(csv.header.back(), "marker_rms_m");
  for (double rms : csv.Column("marker_rms_m")) EXPECT_LT(rms, 0.5e-3);
  const auto times = csv.Column("time_s");
  EXPECT_NEAR(times[2] - times[0], 0.02, 1e-12);
  EXPECT_EQ(respira::data_io::ReadPvd(Path("track/skin.pvd")).size(), 3u);
  // Every frame is the truth: the spine's pose is the similarity (5 degrees about z; t).
  for (size_t f = 0; f < 3; ++f) {
    EXPECT_NEAR(csv.Column("spine.rz_rad")[f], 5 * kPi / 180, 0.1 * kPi / 180) << f;
    EXPECT_NEAR(std::hypot(csv.Column("spine.rx_rad")[f], csv.Column("spine.ry_rad")[f]), 0.0,
                0.1 * kPi / 180);
    EXPECT_NEAR(csv.Column("spine.tx_m")[f], S(0, 3), 1e-3) << f;
    EXPECT_NEAR(csv.Column("spine.tz_m")[f], S(2, 3), 1e-3) << f;
  }
}

// Hemispheric markers 6 mm off the skin along its outward normal: with
// --marker-radius-mm 6 the registered skin is the truth's; without, it is
// pushed out by about the radius.
TEST_F(RegisterCli, MarkerRadiusOffsetsAlongTheSkinNormal) {
  const auto& m = scene_->model;
  const auto& skin = m.regions[static_cast<size_t>(m.FindRegion("skin"))];
  std::map<int, Eigen::Vector3d> normal;  // area-weighted vertex normals (outward)
  for (Eigen::Index f = 0; f < skin.triangles.rows(); ++f) {
    const Eigen::Vector3d a = m.x.col(skin.triangles(f, 0)), b = m.x.col(skin.triangles(f, 1)),
                          c = m.x.col(skin.triangles(f, 2));
    for (int k = 0; k < 3; ++k) {
      auto it = normal.emplace(skin.triangles(f, k), Eigen::Vector3d::Zero()).first;
      it->second += (b - a).cross(c - a);
    }
  }
  const Eigen::Matrix4d S = Truth();
  const Eigen::Matrix3d R = S.topLeftCorner<3, 3>() / 1.05;
  respira::data_io::MarkerTrajectories t;
  for (size_t k = 0; k < vertices_->size(); ++k) t.labels.push_back(Label(k));
  t.rate_hz = 100;
  t.Resize(1, static_cast<int>(vertices_->size()));
  for (size_t k = 0; k < vertices_->size(); ++k) {
    const auto e = skin.elements[static_cast<size_t>((*vertices_)[k])];
    const Eigen::Vector3d p = S.topLeftCorner<3, 3>() * m.x.col(e) + S.topRightCorner<3, 1>();
    t.Set(0, static_cast<int>(k), p + 0.006 * (R * normal.at(e).normalized()));
  }
  respira::data_io::WriteMarkerCsv(Path("radius.csv"), t);
  WriteMap(Path("map.json"));
  auto skin_error = [&](const std::string& extra, const std::string& out_dir) {
    std::string out;
    EXPECT_EQ(RunRespira("register --model '" + Generic() + "' --markers '" + Path("radius.csv") +
                             "' --placement '" + Path("map.json") + "' --accept-poor-fit " + extra +
                             " --out '" + Path(out_dir) + "'",
                         &out),
              0)
        << out;
    const auto subject = respira::data_io::LoadScene(Path(out_dir + "/subject/scene.json"));
    double sum = 0;
    for (int v : *vertices_) {
      const auto e = skin.elements[static_cast<size_t>(v)];
      sum += (subject.model.x_rest.col(e) - (S.topLeftCorner<3, 3>() * m.x.col(e) + S.topRightCorner<3, 1>()))
                 .norm();
    }
    return sum / static_cast<double>(vertices_->size());
  };
  const double with = skin_error("--marker-radius-mm 6", "radius"), without = skin_error("", "no_radius");
  std::printf("mean skin error under the markers: %.2f mm with the radius, %.2f mm without\n", 1e3 * with,
              1e3 * without);
  EXPECT_LT(with, 1e-3);
  EXPECT_GT(without, 4e-3);
}

// Markers on bones cannot follow noise: 1 mm noise on 4 vertices of each of
// 8 ribs with 0.05 mm stated is a poor fit: exit 4, unless accepted.
TEST_F(RegisterCli, PoorFitExits4UnlessAccepted) {
  const auto& m = scene_->model;
  respira::data_io::MarkerTrajectories t;
  std::ostringstream map;
  map << R"({"format": "respira-marker-placement", "version": 1, "markers": [)";
  std::vector<Eigen::Vector3d> points;
  for (const char* rib :
       {"rib_R03", "rib_L03", "rib_R05", "rib_L05", "rib_R07", "rib_L07", "rib_R09", "rib_L09"}) {
    const auto& r = m.regions[static_cast<size_t>(m.FindRegion(rib))];
    for (size_t v = 0; v < r.elements.size(); v += r.elements.size() / 4) {
      const std::string label = std::string(rib) + "_" + std::to_string(v);
      map << (t.labels.empty() ? "" : ",") << R"({"label": ")" << label << R"(", "region": ")" << rib
          << R"(", "vertex": )" << v << "}";
      t.labels.push_back(label);
      points.push_back(m.x.col(r.elements[v]));
    }
  }
  map << "]}";
  std::ofstream(Path("rib_map.json")) << map.str();
  t.rate_hz = 100;
  t.Resize(1, static_cast<int>(points.size()));
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1e-3);
  for (size_t k = 0; k < points.size(); ++k)
    t.Set(0, static_cast<int>(k), points[k] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  respira::data_io::WriteMarkerCsv(Path("rib_markers.csv"), t);
  const std::string args = "register --model '" + Generic() + "' --markers '" + Path("rib_markers.csv") +
                           "' --placement '" + Path("rib_map.json") + "' --marker-sigma-mm 0.05 --out '" +
                           Path("poor") + "'";
  std::string out;
  EXPECT_EQ(RunRespira(args, &out), 4) << out;
  EXPECT_NE(out.find("--accept-poor-fit"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(Path("poor/registration.json")));
  std::ifstream in(Path("poor/registration.json"));
  EXPECT_NE(Json::parse(in)["termination_type"], "converged");
  std::string accepted;
  EXPECT_EQ(RunRespira(args + " --accept-poor-fit", &accepted), 0) << accepted;
}

TEST_F(RegisterCli, BadInputsExit2NamingTheFileAndItem) {
  WriteMarkers(Path("markers.csv"));
  auto run = [&](const std::string& map_extra, int n, const std::string& more = "") {
    WriteMap(Path("bad_map.json"), n, map_extra);
    std::string out;
    const int rc =
        RunRespira("register --model '" + Generic() + "' --markers '" + Path("markers.csv") +
                       "' --placement '" + Path("bad_map.json") + "' --out '" + Path("bad") + "' " + more,
                   &out);
    return std::make_pair(rc, out);
  };
  auto expect = [](const std::pair<int, std::string>& r, const std::vector<std::string>& fragments) {
    EXPECT_EQ(r.first, 2) << r.second;
    for (const auto& f : fragments) EXPECT_NE(r.second.find(f), std::string::npos) << f << "\n" << r.second;
  };
  expect(run(R"({"label": "X1", "region": "skn", "vertex": 1})", 5),
         {"bad_map.json: /markers/5/region: no region named \"skn\""});
  expect(run(R"({"label": "X1", "region": "skin", "vertex": 99999})", 5),
         {"bad_map.json: /markers/5/vertex: vertex 99999 out of range"});
  // Labels the file does not have: listed, and with fewer than 3 left, an error naming both files.
  expect(
      run(R"({"label": "NOPE1", "region": "skin", "vertex": 1}, {"label": "NOPE2", "region": "skin", "vertex": 2})",
          2),
      {"bad_map.json: /markers: only 2 of its 4 labels are in", "markers.csv"});
  expect(run("", 2), {"only 2 of its 2 labels", "at least 3"});
  // A surface without triangles.
  {
    std::ofstream o(Path("points.off"));
    o << "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n";
  }
  expect(run("", -1, "--surface '" + Path("points.off") + "' --surface-region diaphragm"), {"points.off"});
  expect(run("", -1, "--surface '" + Path("points.off") + "' --surface-region lung"),
         {"no region named \"lung\""});
  // Millimetres written as metres: the scale (1000) is refused as a unit mismatch.
  WriteMarkers(Path("markers_mm.csv"), 1000.0);
  WriteMap(Path("map.json"));
  std::string out;
  const int rc = RunRespira("register --model '" + Generic() + "' --markers '" + Path("markers_mm.csv") +
                                "' --placement '" + Path("map.json") + "' --out '" + Path("mm") + "'",
                            &out);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("markers_mm.csv"), std::string::npos) << out;
  EXPECT_NE(out.find("unit"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(Path("mm/registration.json")));
  // A frame out of range, and a bad option.
  expect(run("", -1, "--frame 7"), {"markers.csv: --frame: frame 7 out of range"});
  expect(run("", -1, "--marker-sigma-mm -1"), {"--marker-sigma-mm"});
}

}  // namespace
