// Placement maps (docs/PLACEMENT_FORMAT.md) and the reference frame choice,
// on a small model with a known geometry: a fixed rigid "rib" sphere above an
// elastic "belly" sphere (icospheres of 162 nodes).
#include "respira/registration/placement.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "respira/data_io/error.h"
#include "respira/sim/builder.h"
#include "respira/sim/geometry.h"

namespace {

using respira::data_io::IoError;
using respira::data_io::MarkerTrajectories;
using namespace respira::registration;

constexpr double kPi = 3.14159265358979323846;

respira::sim::Model<double> TwoSpheres() {
  respira::sim::ModelBuilder b;
  Eigen::MatrixX3d V;
  respira::sim::MatrixX3i F;
  respira::sim::RegionParameters rib;
  rib.kind = respira::sim::RegionKind::kRigid;
  rib.rigid_motion = respira::sim::RigidMotion::kFixed;
  respira::sim::MakeIcosphere(2, 0.03, Eigen::Vector3d(0, 0, 0.1), &V, &F);
  b.AddRegion("rib", V, F, rib);
  respira::sim::RegionParameters belly;
  belly.k_elasticity_N_per_m = 10;
  respira::sim::MakeIcosphere(2, 0.05, Eigen::Vector3d(0, 0, -0.1), &V, &F);
  b.AddRegion("belly", V, F, belly);
  return b.Build();
}

// Expects an IoError whose message contains every fragment.
template <typename F>
void ExpectError(F f, const std::vector<std::string>& fragments) {
  try {
    f();
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    for (const std::string& s : fragments)
      EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << e.what();
  }
}

std::string Map(const std::string& markers) {
  return R"({"format": "respira-marker-placement", "version": 1, "markers": [)" + markers + "]}";
}

std::string Vec(const Eigen::Vector3d& v) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "[%.17g, %.17g, %.17g]", v.x(), v.y(), v.z());
  return buf;
}

TEST(Placement, PointsAreProjectedOntoTheRegionAndVerticesAreVertices) {
  const auto model = TwoSpheres();
  const auto& rib = model.regions[0];
  const auto& belly = model.regions[1];
  // 20 mm out from belly vertex 0 along its radius: its closest point is that
  // vertex (every vertex of the icosphere lies on the sphere).
  const Eigen::Vector3d c(0, 0, -0.1), v0 = model.x.col(belly.elements[0]);
  const PlacementMap map = ParsePlacementMap(
      Map(R"({"label": "STRN", "region": "belly", "point_m": )" + Vec(c + 1.4 * (v0 - c)) + R"(},
             {"label": "T8", "region": "rib", "vertex": 5, "comment": "any"})"),
      "map.json");
  ASSERT_EQ(map.markers.size(), 2u);
  const Placement p = ResolvePlacement(map, model);
  ASSERT_EQ(p.markers.size(), 2u);
  EXPECT_LT((CorrespondencePoint(p.markers[0], model.x) - v0).norm(), 1e-12);
  EXPECT_NEAR(p.projection_distance_m[0], 0.02, 1e-12);
  EXPECT_EQ(p.markers[0].region, 1);
  EXPECT_NEAR(p.markers[0].barycentric.sum(), 1.0, 1e-12);
  EXPECT_EQ(p.markers[1].corners[0], rib.elements[5]);
  EXPECT_EQ(p.markers[1].corners[2], rib.elements[5]);
  EXPECT_EQ(CorrespondencePoint(p.markers[1], model.x), model.x.col(rib.elements[5]));
  EXPECT_EQ(p.projection_distance_m[1], 0.0);
  // A point 1 mm off the middle of a face projects into that face, barycentric.
  const Eigen::Vector3d a = model.x.col(rib.triangles(7, 0)), b = model.x.col(rib.triangles(7, 1)),
                        d = model.x.col(rib.triangles(7, 2));
  const Eigen::Vector3d n = (b - a).cross(d - a).normalized();
  const Placement q = ResolvePlacement(
      ParsePlacementMap(
          Map(R"({"label": "A", "region": "rib", "point_m": )" + Vec((a + b + d) / 3 + 1e-3 * n) + "}"),
          "m.json"),
      model);
  EXPECT_LT((CorrespondencePoint(q.markers[0], model.x) - (a + b + d) / 3).norm(), 1e-12);
  EXPECT_NEAR(q.projection_distance_m[0], 1e-3, 1e-12);
  EXPECT_NEAR(q.markers[0].barycentric.minCoeff(), 1.0 / 3, 1e-9);
}

TEST(Placement, BadMapsNameTheFileAndPointer) {
  const auto model = TwoSpheres();
  auto resolve = [&](const std::string& markers) {
    return ResolvePlacement(ParsePlacementMap(Map(markers), "map.json"), model);
  };
  ExpectError([&] { resolve(R"({"label": "A", "region": "skn", "vertex": 1})"); },
              {"map.json: /markers/0/region: no region named \"skn\"", "rib, belly"});
  ExpectError(
      [&] {
        resolve(
            R"({"label": "A", "region": "rib", "vertex": 1}, {"label": "B", "region": "rib", "vertex": 162})");
      },
      {"map.json: /markers/1/vertex: vertex 162 out of range", "162 vertices"});
  ExpectError([&] { resolve(R"({"label": "A", "region": "rib", "vertex": 1, "point_m": [0, 0, 0]})"); },
              {"map.json: /markers/0: give exactly one of"});
  ExpectError([&] { resolve(R"({"label": "A", "region": "rib"})"); }, {"/markers/0: give exactly one of"});
  ExpectError([&] { resolve(R"({"label": "A", "region": "rib", "vertx": 1})"); },
              {"map.json: /markers/0/vertx: unknown key \"vertx\""});
  ExpectError(
      [&] {
        resolve(
            R"({"label": "A", "region": "rib", "vertex": 1}, {"label": "A", "region": "rib", "vertex": 2})");
      },
      {"/markers/1/label: label \"A\" is already placed by /markers/0"});
  ExpectError([&] { resolve(R"({"label": "", "region": "rib", "vertex": 1})"); }, {"/markers/0/label"});
  ExpectError([&] { resolve(R"({"label": "A", "region": "rib", "vertex": -1})"); }, {"/markers/0/vertex"});
  ExpectError([&] { resolve(R"({"label": "A", "region": "rib", "point_m": [0, 0, "x"]})"); },
              {"/markers/0/point_m/2"});
  // A point given in millimetres is far from the model: a unit hint.
  ExpectError([&] { resolve(R"({"label": "A", "region": "belly", "point_m": [0, 0, -100]})"); },
              {"/markers/0/point_m: the point is", "mm from region \"belly\"", "metres"});
  ExpectError(
      [&] { ParsePlacementMap(R"({"format": "respira-scene", "version": 1, "markers": []})", "m.json"); },
      {"m.json: /format: expected \"respira-marker-placement\""});
  ExpectError(
      [&] {
        ParsePlacementMap(R"({"format": "respira-marker-placement", "version": 2, "markers": []})", "m.json");
      },
      {"m.json: /version: unsupported version 2"});
  ExpectError([&] { ParsePlacementMap(R"({"format": "respira-marker-placement", "version": 1})", "m.json"); },
              {"missing required key \"markers\""});
  ExpectError(
      [&] {
        ParsePlacementMap(
            R"({"format": "respira-marker-placement", "version": 1, "version": 1, "markers": []})", "m.json");
      },
      {"m.json: duplicate key \"version\""});
  ExpectError([&] { ParsePlacementMap("{\"format\": ", "m.json"); }, {"m.json: invalid JSON"});
  ExpectError([&] { ReadPlacementMap("/nonexistent/map.json"); }, {"/nonexistent/map.json"});
}

TEST(Placement, WriteThenReadGivesTheSameCorrespondences) {
  const auto model = TwoSpheres();
  const Placement p = ResolvePlacement(
      ParsePlacementMap(Map(R"({"label": "A", "region": "belly", "point_m": [0.01, 0.02, -0.06]},
                               {"label": "B", "region": "rib", "vertex": 17},
                               {"label": "C", "region": "belly", "point_m": [-0.04, 0.0, -0.1]})"),
                        "map.json"),
      model);
  const std::string path =
      (std::filesystem::temp_directory_path() / ("placement_" + std::to_string(::getpid()) + ".json"))
          .string();
  WritePlacementMap(path, p.markers, model, "round trip");
  const Placement q = ResolvePlacement(ReadPlacementMap(path), model);
  std::filesystem::remove(path);
  ASSERT_EQ(q.markers.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(q.markers[i].label, p.markers[i].label);
    EXPECT_EQ(q.markers[i].region, p.markers[i].region);
    EXPECT_LT(
        (CorrespondencePoint(q.markers[i], model.x) - CorrespondencePoint(p.markers[i], model.x)).norm(),
        1e-12);
    EXPECT_LT(q.projection_distance_m[i], 1e-12);  // written on the surface
  }
  EXPECT_EQ(q.markers[1].corners, p.markers[1].corners);  // a vertex stays a vertex
  EXPECT_NE(SerializePlacementMap(p.markers, model).find("\"vertex\": 17"), std::string::npos);
}

// Markers: A, B, C on the rib (chest wall), D, E, F on the belly; the file
// also has X (not placed) and lacks G (placed).
struct Recording {
  MarkerTrajectories m;
  Placement placement;
};
Recording Breathing(const respira::sim::Model<double>& model) {
  Recording r;
  r.placement = ResolvePlacement(
      ParsePlacementMap(
          Map(R"({"label": "A", "region": "rib", "vertex": 0}, {"label": "B", "region": "rib", "vertex": 3},
                               {"label": "C", "region": "rib", "vertex": 9}, {"label": "D", "region": "belly", "vertex": 0},
                               {"label": "E", "region": "belly", "vertex": 4}, {"label": "F", "region": "belly", "vertex": 8},
                               {"label": "G", "region": "belly", "vertex": 11})"),
          "map.json"),
      model);
  r.m.labels = {"X", "A", "B", "C", "D", "E", "F"};
  r.m.rate_hz = 10;
  const int frames = 10;
  r.m.Resize(frames, 7);
  for (int f = 0; f < frames; ++f) {
    // The chest is smallest at frame 3, the belly at frame 7.
    const double chest = 1.0 + 0.05 * (1 - std::cos(2 * kPi * (f - 3) / frames));
    const double belly = 1.0 + 0.05 * (1 - std::cos(2 * kPi * (f - 7) / frames));
    r.m.Set(f, 0, Eigen::Vector3d(1, 1, 1));
    for (int i = 0; i < 6; ++i) {
      const Eigen::Vector3d p = CorrespondencePoint(r.placement.markers[static_cast<size_t>(i)], model.x);
      const Eigen::Vector3d c = i < 3 ? Eigen::Vector3d(0, 0, 0.1) : Eigen::Vector3d(0, 0, -0.1);
      r.m.Set(f, i + 1, c + (i < 3 ? chest : belly) * (p - c));
    }
  }
  return r;
}

TEST(Placement, LabelsAreMatchedAndTheRestListed) {
  const auto model = TwoSpheres();
  const Recording r = Breathing(model);
  const MarkerMatch match = MatchMarkers(r.placement, r.m, "trial.trc");
  ASSERT_EQ(match.markers.size(), 6u);
  EXPECT_EQ(match.point, (std::vector<int>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(match.missing_from_file, std::vector<std::string>{"G"});
  EXPECT_EQ(match.unplaced, std::vector<std::string>{"X"});
  MarkerTrajectories few = r.m;
  few.labels = {"X", "A", "B", "Y", "Z", "W", "V"};
  ExpectError([&] { MatchMarkers(r.placement, few, "trial.trc"); },
              {"map.json: /markers: only 2 of its 7 labels are in trial.trc", "at least 3"});
}

TEST(Placement, ReferenceFrames) {
  const auto model = TwoSpheres();
  Recording r = Breathing(model);
  // Frame 0 misses two markers, frame 1 one of them: the default is frame 2,
  // the first with all six.
  r.m.valid(0, 1) = false;
  r.m.positions_m(0, 3) = NAN;
  r.m.valid(0, 2) = false;
  r.m.positions_m(1, 6) = NAN;
  r.m.valid(1, 2) = false;
  const MarkerMatch match = MatchMarkers(r.placement, r.m, "trial.trc");
  EXPECT_EQ(UsableMarkers(match, r.m, 0), 4);
  EXPECT_EQ(UsableMarkers(match, r.m, 1), 5);
  EXPECT_EQ(SelectReferenceFrame(match, r.m, model, "", "trial.trc"), 2);
  EXPECT_EQ(SelectReferenceFrame(match, r.m, model, "5", "trial.trc"), 5);
  // Smallest chest-wall spread (A, B, C on the rigid rib), not the belly's;
  // over the chest markers measured in every frame (here none is missing).
  const Recording full = Breathing(model);
  EXPECT_EQ(SelectReferenceFrame(MatchMarkers(full.placement, full.m, "t.trc"), full.m, model, "end-expiration",
                                 "t.trc"),
            3);
  const MarkerFrame frame = ExtractFrame(match, r.m, 0);
  ASSERT_EQ(frame.measured_m.size(), 6u);
  EXPECT_EQ(frame.valid, (std::vector<uint8_t>{0, 0, 1, 1, 1, 1}));
  EXPECT_TRUE(std::isnan(frame.measured_m[0].x()));
  EXPECT_EQ(frame.measured_m[2], r.m.Position(0, 3));
  ExpectError([&] { SelectReferenceFrame(match, r.m, model, "10", "trial.trc"); },
              {"trial.trc: --frame: frame 10 out of range", "10 frames"});
  ExpectError([&] { SelectReferenceFrame(match, r.m, model, "2x", "trial.trc"); },
              {"--frame", "end-expiration"});
  // A frame with fewer than 3 usable markers cannot be registered.
  for (int p = 1; p <= 4; ++p) r.m.valid(6, p) = false;
  ExpectError([&] { SelectReferenceFrame(match, r.m, model, "6", "trial.trc"); },
              {"trial.trc: --frame: frame 6 has 2 usable placed marker(s)", "at least 3"});
}

}  // namespace
