// `respira info --json` against the reference readers' values (nibabel for
// NIfTI, ezc3d for C3D) recorded in tests/data/*/truth.json.
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "apps/cli_test_util.h"
#include <nlohmann/json.hpp>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/mesh_io.h"

namespace {

using nlohmann::json;

struct CliRun {
  int exit_code;
  std::string out;
};

CliRun RunCli(const std::string& args) {
  CliRun r;
  r.exit_code = respira::testing::RunRespira(args, &r.out);
  return r;
}

json Truth(const std::string& folder) {
  std::ifstream in(std::string(RESPIRA_TEST_DATA_DIR) + "/" + folder + "/truth.json");
  return json::parse(in);
}

TEST(InfoCli, NiftiMatchesNibabel) {
  const json truth = Truth("nifti");
  for (auto it = truth.begin(); it != truth.end(); ++it) {
    const std::string path = std::string(RESPIRA_TEST_DATA_DIR) + "/nifti/" + it.key();
    const CliRun r = RunCli("info --json " + path);
    const json& t = it.value();
    if (t.contains("error")) {  // nibabel refuses it: so must respira, naming the file
      EXPECT_NE(r.exit_code, 0) << it.key();
      EXPECT_NE(r.out.find(it.key()), std::string::npos) << r.out;
      continue;
    }
    ASSERT_EQ(r.exit_code, 0) << it.key() << ": " << r.out;
    const json j = json::parse(r.out);
    SCOPED_TRACE(it.key());
    EXPECT_EQ(j["format"], t["format"]);
    EXPECT_EQ(j["shape"], t["shape"]);
    EXPECT_EQ(j["datatype"], t["datatype"]);
    EXPECT_EQ(j["affine_source"], t["affine_source"]);
    EXPECT_EQ(j["nan_count"], t["nan_count"]);
    const double sum = t["scaled_sum"];
    EXPECT_NEAR(j["scaled_sum"].get<double>(), sum, 1e-9 * std::max(1.0, std::abs(sum)));
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(j["voxel_size_m"][k].get<double>(), t["voxel_size_m"][k].get<double>(), 1e-12);
    if (t.contains("affine_ras_m")) {
      for (int k = 0; k < 16; ++k) {
        EXPECT_NEAR(j["affine_ras_m"][k].get<double>(), t["affine_ras_m"][k].get<double>(), 1e-9) << "entry " << k;
      }
    }
  }
}

TEST(InfoCli, C3dMatchesEzc3d) {
  const json truth = Truth("c3d");
  for (auto it = truth.begin(); it != truth.end(); ++it) {
    const std::string path = std::string(RESPIRA_TEST_DATA_DIR) + "/c3d/" + it.key();
    const CliRun r = RunCli("info --json " + path);
    ASSERT_EQ(r.exit_code, 0) << it.key() << ": " << r.out;
    const json j = json::parse(r.out);
    const json& t = it.value();
    SCOPED_TRACE(it.key());
    EXPECT_EQ(j["format"], "c3d");
    EXPECT_EQ(j["points"], t["points"]);
    EXPECT_EQ(j["frames"], t["frames"]);
    EXPECT_EQ(j["labels"], t["labels"]);
    EXPECT_EQ(j["missing_samples"], t["missing_samples"]);
    EXPECT_DOUBLE_EQ(j["rate_hz"].get<double>(), t["rate_hz"].get<double>());
    EXPECT_NEAR(j["valid_sum_m"].get<double>(), t["valid_sum_m"].get<double>(),
                1e-9 * std::abs(t["valid_sum_m"].get<double>()));
    for (auto p = t["first_frame_m"].begin(); p != t["first_frame_m"].end(); ++p) {
      if (p.value().is_null()) {
        EXPECT_TRUE(j["first_frame_m"][p.key()].is_null()) << p.key();
      } else {
        for (int k = 0; k < 3; ++k)
          EXPECT_NEAR(j["first_frame_m"][p.key()][k].get<double>(), p.value()[k].get<double>(), 1e-9) << p.key();
      }
    }
  }
}

TEST(InfoCli, BadInputGivesClearErrors) {
  CliRun r = RunCli("info /nonexistent/scan.nii.gz");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("/nonexistent/scan.nii.gz"), std::string::npos) << r.out;
  // A parameter block count overlapping the data: read, with the warning
  // (issue 9: as ezc3d and Vicon read such files).
  r = RunCli("info --json " + std::string(RESPIRA_TEST_DATA_DIR) + "/c3d/read_NOTworking2.c3d");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("overlapping the point data"), std::string::npos) << r.out;
  r = RunCli("info " + std::string(RESPIRA_TEST_DATA_DIR) + "/c3d/PROVENANCE.md");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("unknown file type"), std::string::npos) << r.out;
  r = RunCli("info " + std::string(RESPIRA_TEST_DATA_DIR) + "/nifti/malformed/crash-1.nii");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("crash-1.nii"), std::string::npos) << r.out;
}

class InfoFiles : public respira::testing::CliTempDir {
 protected:
  InfoFiles() : CliTempDir("respira_info_files_") {}
  void SetUp() override {
    CliTempDir::SetUp();
    std::filesystem::create_directories(dir_);
  }
  std::string Path(const std::string& f) const { return dir_ + "/" + f; }
};

// A cube of edge 100 (mm or m): 1e-3 m^3 when the unit is mm.
respira::data_io::Mesh Cube100() {
  respira::data_io::Mesh m;
  m.V.resize(8, 3);
  for (int i = 0; i < 8; ++i) m.V.row(i) << 100.0 * (i & 1), 100.0 * ((i >> 1) & 1), 100.0 * ((i >> 2) & 1);
  m.F.resize(12, 3);
  m.F << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5;
  return m;
}

// issue 8 item 6: a PLY in mm that says so ("comment ... unit: mm") reports
// its volume in m^3 correctly whatever --units says; a file that states no
// unit takes --units (default m, with a warning).
TEST_F(InfoFiles, MeshHonoursTheFilesUnitAndUnitsOption) {
  using namespace respira::data_io;
  Mesh mm = Cube100();
  mm.unit = LengthUnit::kMillimetre;
  WriteMesh(Path("cube_mm.ply"), mm);
  for (const std::string opt : {"", " --units m", " --units mm"}) {
    const CliRun r = RunCli("info --json " + Path("cube_mm.ply") + opt);
    ASSERT_EQ(r.exit_code, 0) << r.out;
    const json j = json::parse(r.out);
    EXPECT_EQ(j["units"], "mm");
    EXPECT_EQ(j["units_source"], "file");
    EXPECT_NEAR(j["volume_m3"].get<double>(), 1e-3, 1e-12) << opt;
    EXPECT_NEAR(j["area_m2"].get<double>(), 0.06, 1e-12) << opt;
    EXPECT_EQ(j["warnings"].size(), opt == " --units m" ? 1u : 0u) << opt;
  }
  // The same vertices in a PLY with no unit comment (another tool's).
  const std::string bytes = SerializeMesh(mm, MeshFormat::kPlyAscii);
  const size_t c = bytes.find("comment");
  WriteFileAtomically(Path("bare.ply"), bytes.substr(0, c) + bytes.substr(bytes.find('\n', c) + 1));
  CliRun r = RunCli("info --json " + Path("bare.ply") + " --units mm");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  json j = json::parse(r.out);
  EXPECT_EQ(j["units_source"], "--units");
  EXPECT_NEAR(j["volume_m3"].get<double>(), 1e-3, 1e-12);
  r = RunCli("info --json " + Path("bare.ply"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  j = json::parse(r.out);
  EXPECT_EQ(j["units_source"], "assumed");
  EXPECT_NEAR(j["volume_m3"].get<double>(), 1e6, 1e-3);
  EXPECT_EQ(j["warnings"].size(), 1u);
  r = RunCli("info " + Path("bare.ply") + " --units inch");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--units"), std::string::npos) << r.out;
}

// issue 8 "respira info reads scene JSON files, .pvd, summary.json and
// monitors.csv": a small run, then info on each of its files.
TEST_F(InfoFiles, SceneSummaryPvdAndMonitors) {
  // A tetrahedron (4 nodes) and a fixed triangle... as two regions.
  const json scene = json::parse(R"({
      "format": "respira-scene", "version": 1,
      "simulation": {"time_step_s": 1e-3, "duration_s": 0.01, "monitor_every_n_steps": 2, "frame_every_n_steps": 5},
      "environment": {"gravity_m_per_s2": [0, 0, -9.81]},
      "regions": [
        {"name": "tet", "mass_kg": 0.01, "k_elasticity_N_per_m": 50, "closed": true,
         "mesh": {"units": "m", "vertices": [[0,0,0],[0.1,0,0],[0,0.1,0],[0,0,0.1]],
                  "triangles": [[0,2,1],[0,1,3],[0,3,2],[1,2,3]]}},
        {"name": "plate", "kind": "rigid", "mass_kg": 0.01, "rigid": {"motion": "fixed"},
         "mesh": {"units": "m", "vertices": [[1,0,0],[1.1,0,0],[1,0.1,0]], "triangles": [[0,1,2]]}}]
    })");
  respira::data_io::WriteFileAtomically(Path("scene.json"), scene.dump(2));
  CliRun r = RunCli("info --json " + Path("scene.json"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  json j = json::parse(r.out);
  EXPECT_EQ(j["format"], "respira-scene");
  EXPECT_EQ(j["nodes"], 7);
  ASSERT_EQ(j["regions"].size(), 2u);
  EXPECT_EQ(j["regions"][0]["name"], "tet");
  EXPECT_EQ(j["regions"][0]["kind"], "elastic");
  EXPECT_EQ(j["regions"][0]["nodes"], 4);
  EXPECT_EQ(j["regions"][0]["triangles"], 4);
  EXPECT_EQ(j["regions"][1]["kind"], "rigid");
  EXPECT_EQ(j["steps"], 10);
  EXPECT_DOUBLE_EQ(j["duration_s"].get<double>(), 0.01);
  r = RunCli("info " + Path("scene.json"));  // text
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("respira-scene"), std::string::npos) << r.out;

  r = RunCli("simulate " + Path("scene.json") + " --out " + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  r = RunCli("info --json " + Path("run/summary.json"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  j = json::parse(r.out);
  EXPECT_EQ(j["format"], "respira-simulation-summary");
  EXPECT_EQ(j["steps"], 10);
  EXPECT_EQ(j["termination_type"], "completed");

  r = RunCli("info --json " + Path("run/simulation.pvd"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  j = json::parse(r.out);
  EXPECT_EQ(j["format"], "pvd");
  EXPECT_EQ(j["frames"], 3);  // steps 0, 5, 10
  ASSERT_EQ(j["times_s"].size(), 3u);
  EXPECT_NEAR(j["times_s"][1].get<double>(), 0.005, 1e-15);
  EXPECT_NEAR(j["last_time_s"].get<double>(), 0.01, 1e-15);

  // monitors.csv, which info read as a marker file before (and refused).
  r = RunCli("info --json " + Path("run/monitors.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  j = json::parse(r.out);
  EXPECT_EQ(j["format"], "respira-monitors");
  EXPECT_EQ(j["rows"], 6);  // steps 0, 2, ..., 10
  EXPECT_EQ(j["columns"][0], "time_s");
  EXPECT_NEAR(j["last_time_s"].get<double>(), 0.01, 1e-15);
  const auto csv = respira::testing::ReadCsv(Path("run/monitors.csv"));
  const std::string col = csv.header.back();
  EXPECT_EQ(j["last_row"][col].get<double>(), csv.rows.back().back());

  // Not a respira JSON: the message says what it expected.
  respira::data_io::WriteFileAtomically(Path("other.json"), R"({"format": "geojson"})");
  r = RunCli("info " + Path("other.json"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("other.json: /format"), std::string::npos) << r.out;
}

}  // namespace
