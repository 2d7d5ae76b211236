// `respira import-mri` messages and outputs (issue 8 item 8 and "what ParaView
// and 3D Slicer users expect"), and `respira export --lps-mm`, end to end.
#include <cmath>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "apps/cli_test_util.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/nifti.h"
#include "respira/data_io/vtk_output.h"

namespace {

namespace fs = std::filesystem;
namespace rd = respira::data_io;
using json = nlohmann::json;

struct CliResult {
  int exit_code;
  std::string out;
};
CliResult Cli(const std::string& args) {
  CliResult r;
  r.exit_code = respira::testing::RunRespira(args, &r.out);
  return r;
}

constexpr int kAbdomen = 5, kLung = 14;

// A 2-phase label map, 2 mm voxels, 0.5 s per frame: an abdominal ball of
// 20 mm radius (label 5) whose centre rises 4 mm per phase, lung (14) above
// its equator beyond a 3 mm gap. Axis-aligned RAS affine, centred.
rd::Volume TwoPhaseLabels() {
  rd::Volume v;
  v.dims = {28, 28, 24, 2};
  v.voxel_size_m = Eigen::Vector3d::Constant(0.002);
  v.frame_interval_s = 0.5;
  v.T_ras_from_voxel = Eigen::Matrix4d::Identity();
  v.T_ras_from_voxel.topLeftCorner<3, 3>() *= 0.002;
  v.T_ras_from_voxel.topRightCorner<3, 1>() = Eigen::Vector3d(-0.027, -0.027, -0.023);
  v.datatype = 2;  // uint8
  for (int t = 0; t < 2; ++t)
    for (int k = 0; k < 24; ++k)
      for (int j = 0; j < 28; ++j)
        for (int i = 0; i < 28; ++i) {
          const Eigen::Vector3d p = (v.T_ras_from_voxel * Eigen::Vector4d(i, j, k, 1)).head<3>();
          const Eigen::Vector3d d = p - Eigen::Vector3d(0, 0, -0.008 + 0.004 * t);
          v.data.push_back(d.norm() < 0.020 ? kAbdomen : (d.norm() > 0.023 && d.z() > 0) ? kLung : 0);
        }
  return v;
}

class ImportMriCli : public respira::testing::CliTempDir {
 protected:
  ImportMriCli() : CliTempDir("respira_import_mri_cli_") {}
  void SetUp() override {
    CliTempDir::SetUp();
    fs::create_directories(dir_);
    image_ = Path("labels.nii.gz");
    rd::WriteNifti(image_, TwoPhaseLabels());
  }
  std::string Path(const std::string& f) const { return dir_ + "/" + f; }
  std::string image_;
};

TEST_F(ImportMriCli, PhasesFormAPvdSeriesInMetresStatingTheUnit) {
  const CliResult r = Cli("import-mri " + image_ + " --label-lung 14 --label-abdomen 5 --out " + Path("ras"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::vector<rd::PvdEntry> series = rd::ReadPvd(Path("ras/diaphragm.pvd"));
  ASSERT_EQ(series.size(), 2u);
  EXPECT_EQ(series[0].time_s, 0.0);
  EXPECT_EQ(series[1].time_s, 0.5);  // phase 1 x pixdim[4] = 0.5 s
  EXPECT_EQ(series[1].file, "diaphragm_phase01.vtp");
  for (const char* f : {"diaphragm_phase01.vtp", "diaphragm_phase01.ply"}) {
    const rd::Mesh m = rd::ReadMesh(Path(std::string("ras/") + f), rd::LengthUnit::kMillimetre);
    EXPECT_TRUE(m.unit_declared) << f;
    EXPECT_EQ(m.unit, rd::LengthUnit::kMetre) << f;
    // The dome of the phase-1 ball (centre z = -4 mm, radius 20 mm) tops out
    // near z = 16 mm, a voxel or so below.
    EXPECT_NEAR(m.V.col(2).maxCoeff(), 0.016, 0.0025) << f;
  }
  const json s = json::parse(rd::ReadFileToString(Path("ras/summary.json")));
  EXPECT_EQ(s["pvd"], "diaphragm.pvd");
  EXPECT_EQ(s["surfaces"]["frame"], "RAS");
  EXPECT_EQ(s["phases"][1]["time_s"], 0.5);
}

// --lps-mm: the same surfaces with x, y negated and in mm, each file saying so.
TEST_F(ImportMriCli, LpsMillimetresForSlicer) {
  ASSERT_EQ(Cli("import-mri " + image_ + " --label-lung 14 --label-abdomen 5 --out " + Path("ras")).exit_code, 0);
  const CliResult r = Cli("import-mri " + image_ + " --label-lung 14 --label-abdomen 5 --lps-mm --out " + Path("lps"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  for (const char* f : {"diaphragm_phase00.vtp", "diaphragm_phase00.ply"}) {
    const rd::Mesh ras = rd::ReadMesh(Path(std::string("ras/") + f));
    const rd::Mesh lps = rd::ReadMesh(Path(std::string("lps/") + f));
    EXPECT_EQ(lps.unit, rd::LengthUnit::kMillimetre) << f;
    ASSERT_EQ(lps.V.rows(), ras.V.rows());
    EXPECT_EQ(lps.F, ras.F);
    const Eigen::Vector3d flip(-1e3, -1e3, 1e3);
    // float32 in the PLY: about 1e-7 relative.
    EXPECT_LE((lps.V - ras.V * flip.asDiagonal()).cwiseAbs().maxCoeff(), 1e-5) << f;
  }
  const json s = json::parse(rd::ReadFileToString(Path("lps/summary.json")));
  EXPECT_EQ(s["surfaces"]["frame"], "LPS");
  EXPECT_EQ(s["surfaces"]["length_unit"], "mm");
}

TEST_F(ImportMriCli, AbsentLabelAndNonFiniteThresholdAreClearErrors) {
  CliResult r = Cli("import-mri " + image_ + " --label-lung 7 --label-abdomen 5 --out " + Path("x"));
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("--label-lung"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("label(s) 7 do not occur in the image"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("the labels it holds are 0, 5, 14"), std::string::npos) << r.out;
  r = Cli("import-mri " + image_ + " --label-lung 14 --label-abdomen 6 --out " + Path("x"));
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("--label-abdomen"), std::string::npos) << r.out;
  for (const char* t : {"nan", "inf", "-inf"}) {
    r = Cli("import-mri " + image_ + " --threshold " + t + " --out " + Path("x"));
    EXPECT_NE(r.exit_code, 0) << t;
    EXPECT_NE(r.out.find("--threshold"), std::string::npos) << t << ": " << r.out;
    EXPECT_EQ(r.out.find("give --label-lung"), std::string::npos) << t << ": " << r.out;
  }
  EXPECT_FALSE(fs::exists(Path("x/summary.json")));
}

// The real CT crop cuts the right dome at its top slice (see
// tests/data_io/vtk/diaphragm_test.cpp, RealRightDome): a warning says so; the
// synthetic image, whose domes lie inside the field of view, gets none.
TEST_F(ImportMriCli, DomeCutByTheFieldOfViewWarns) {
  const std::string real = std::string(RESPIRA_TEST_DATA_DIR) + "/thorax/example_seg.nii.gz";
  CliResult r = Cli("import-mri " + real + " --label-lung 14 --label-abdomen 5 --out " + Path("real"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("warning: phase 0: the dome's highest point"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("last slice"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("cut by the field of view"), std::string::npos) << r.out;
  const json s = json::parse(rd::ReadFileToString(Path("real/summary.json")));
  int cut = 0;  // (the file also warns of its unknown space unit)
  for (const auto& w : s["warnings"]) cut += w.get<std::string>().find("field of view") != std::string::npos;
  EXPECT_EQ(cut, 1) << s["warnings"];
  r = Cli("import-mri " + image_ + " --label-lung 14 --label-abdomen 5 --out " + Path("ras"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(r.out.find("field of view"), std::string::npos) << r.out;
}

// respira export RUN_DIR --lps-mm: every frame in LPS mm (x, y negated,
// x1000), arrays kept, the series' times kept; and a single mesh file.
TEST_F(ImportMriCli, ExportRunFramesAndAMeshInLpsMillimetres) {
  const json scene = json::parse(R"({
      "format": "respira-scene", "version": 1,
      "simulation": {"time_step_s": 1e-3, "duration_s": 0.004, "frame_every_n_steps": 2},
      "environment": {"gravity_m_per_s2": [0, 0, -9.81]},
      "regions": [
        {"name": "tet", "mass_kg": 0.01, "k_elasticity_N_per_m": 50, "closed": true,
         "mesh": {"units": "m", "vertices": [[0.1,0.2,0.3],[0.2,0.2,0.3],[0.1,0.3,0.3],[0.1,0.2,0.4]],
                  "triangles": [[0,2,1],[0,1,3],[0,3,2],[1,2,3]]}}]
    })");
  rd::WriteFileAtomically(Path("scene.json"), scene.dump());
  CliResult r = Cli("simulate " + Path("scene.json") + " --out " + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  r = Cli("export " + Path("run") + " --out " + Path("slicer"));
  EXPECT_EQ(r.exit_code, 2) << r.out;  // no conversion chosen
  r = Cli("export " + Path("run") + " --lps-mm --out " + Path("slicer"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto in = rd::ReadPvd(Path("run/simulation.pvd")), out = rd::ReadPvd(Path("slicer/simulation.pvd"));
  ASSERT_EQ(out.size(), 3u);
  ASSERT_EQ(in.size(), out.size());
  for (size_t i = 0; i < in.size(); ++i) {
    EXPECT_EQ(out[i].time_s, in[i].time_s);
    const rd::PolyDataFrame a = rd::ReadPolyDataFrame(Path("run/" + in[i].file));
    const rd::PolyDataFrame b = rd::ReadPolyDataFrame(Path("slicer/" + out[i].file));
    ASSERT_EQ(b.V_m.rows(), 4);
    for (int v = 0; v < 4; ++v) {
      EXPECT_DOUBLE_EQ(b.V_m(v, 0), -1e3 * a.V_m(v, 0));
      EXPECT_DOUBLE_EQ(b.V_m(v, 1), -1e3 * a.V_m(v, 1));
      EXPECT_DOUBLE_EQ(b.V_m(v, 2), 1e3 * a.V_m(v, 2));
    }
    EXPECT_EQ(b.F, a.F);
    ASSERT_EQ(b.cell_data.size(), 1u);
    EXPECT_EQ(b.cell_data[0].name, "region_id");
    bool units_mm = false, displacement_mm = false;
    for (const auto& f : b.field_strings) units_mm |= f.name == "units" && f.values == std::vector<std::string>{"mm"};
    for (const auto& p : b.point_data) displacement_mm |= p.name == "displacement_mm";
    EXPECT_TRUE(units_mm && displacement_mm);
  }
  // Frame 0 is the rest shape: vertex 1 (0.2, 0.2, 0.3) m RAS -> (-200, -200, 300) mm LPS.
  const rd::PolyDataFrame f0 = rd::ReadPolyDataFrame(Path("slicer/" + out[0].file));
  EXPECT_NEAR(f0.V_m(1, 0), -200.0, 1e-12);
  EXPECT_NEAR(f0.V_m(1, 1), -200.0, 1e-12);
  EXPECT_NEAR(f0.V_m(1, 2), 300.0, 1e-12);

  // A mesh file: read in its own unit, written in LPS mm, stating mm.
  rd::Mesh tet;
  tet.V.resize(4, 3);
  tet.V << 0.1, 0.2, 0.3, 0.2, 0.2, 0.3, 0.1, 0.3, 0.3, 0.1, 0.2, 0.4;
  tet.F.resize(4, 3);
  tet.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  rd::WriteMesh(Path("tet.obj"), tet);
  r = Cli("export " + Path("tet.obj") + " --lps-mm --out " + Path("mesh"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const rd::Mesh m = rd::ReadMesh(Path("mesh/tet.obj"));
  EXPECT_EQ(m.unit, rd::LengthUnit::kMillimetre);
  EXPECT_NEAR(m.V(1, 0), -200.0, 1e-12);
  EXPECT_NEAR(m.V(1, 1), -200.0, 1e-12);
  EXPECT_NEAR(m.V(1, 2), 300.0, 1e-12);
  EXPECT_EQ(m.F, tet.F);
}

}  // namespace
