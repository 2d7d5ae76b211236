// The synthetic subject (pipeline/synthetic_subject.h): every file it writes
// is read back by respira's own readers (and by `respira import-mri`), the MRI
// agrees with the simulated volume curve, the placement lies on the generic
// model, and the same seed gives the same bytes.
#include "respira/pipeline/synthetic_subject.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "apps/cli_test_util.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/curve.h"
#include "respira/data_io/markers.h"
#include "respira/data_io/nifti.h"
#include "respira/data_io/scene.h"
#include "respira/registration/placement.h"

namespace respira::pipeline {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

std::string ProcessDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("respira_synthetic_subject_" + std::to_string(static_cast<long>(::getpid()))) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

// The default subject, written once per test process.
const SyntheticSubjectSummary& Subject() {
  static const SyntheticSubjectSummary s = WriteSyntheticSubject(SyntheticSubjectOptions(), ProcessDir("a"));
  return s;
}

Json ReadJson(const std::string& path) { return Json::parse(data_io::ReadFileToString(path)); }

TEST(SyntheticSubject, MarkersAreAC3dWithNoiseAndGaps) {
  const SyntheticSubjectSummary& s = Subject();
  const data_io::C3dReadResult r = data_io::ReadC3d(s.dir + "/markers.c3d");
  EXPECT_TRUE(r.warnings.empty());
  const data_io::MarkerTrajectories& m = r.markers;
  EXPECT_EQ(m.points(), 40);
  EXPECT_EQ(m.frames(), 51);  // 1 s at 50 Hz, both ends
  EXPECT_DOUBLE_EQ(m.rate_hz, 50);
  EXPECT_EQ(m.source_units, "mm");
  // Six markers with a run of 15% of the frames missing; frame 0 complete.
  EXPECT_EQ(m.MissingSamples(), 6 * 8);
  EXPECT_EQ(s.missing_samples, 6 * 8);
  for (int p = 0; p < m.points(); ++p) EXPECT_TRUE(m.valid(0, p)) << m.labels[p];
  // Markers move with the breath by millimetres, not more than 3 cm.
  double largest = 0;
  for (int p = 0; p < m.points(); ++p)
    for (int f = 1; f < m.frames(); ++f)
      if (m.valid(f, p)) largest = std::max(largest, (m.Position(f, p) - m.Position(0, p)).norm());
  EXPECT_GT(largest, 0.004);
  EXPECT_LT(largest, 0.03);
}

TEST(SyntheticSubject, PlacementLiesOnTheGenericModel) {
  const SyntheticSubjectSummary& s = Subject();
  const data_io::Scene generic = data_io::LoadScene(s.dir + "/generic/scene.json");
  const registration::PlacementMap map = registration::ReadPlacementMap(s.dir + "/placement.json");
  ASSERT_EQ(map.markers.size(), 40u);
  const registration::Placement placement = registration::ResolvePlacement(map, generic.model);
  // The markers were skin nodes of the 18 mm trunk: they lie within the
  // chordal error of the 20 mm skin.
  const double worst =
      *std::max_element(placement.projection_distance_m.begin(), placement.projection_distance_m.end());
  EXPECT_LT(worst, 0.004);
  const data_io::MarkerTrajectories m = data_io::ReadMarkers(s.dir + "/markers.c3d");
  for (const auto& e : map.markers) EXPECT_GE(m.PointIndex(e.label), 0) << e.label;
}

TEST(SyntheticSubject, MriIsAnObliqueAnisotropicLabelMapThatAgreesWithTheVolumeCurve) {
  const SyntheticSubjectSummary& s = Subject();
  const data_io::NiftiReadResult r = data_io::ReadNiftiWithInfo(s.dir + "/labels.nii.gz");
  EXPECT_EQ(r.header.datatype_name, "uint8");
  EXPECT_EQ(r.header.dims[3], 4);
  EXPECT_GT(r.header.sform_code, 0);
  EXPECT_GT(r.header.qform_code, 0);
  const data_io::Volume& v = r.volume;
  const Eigen::Matrix3d L = v.T_ras_from_voxel.topLeftCorner<3, 3>();
  EXPECT_NEAR(L.col(0).norm(), 3.5e-3, 1e-7);
  EXPECT_NEAR(L.col(2).norm(), 5e-3, 1e-7);
  EXPECT_GT(std::abs(L(1, 0)), 1e-4) << "oblique";
  const double voxel = std::abs(L.determinant());
  const data_io::Curve c = data_io::ReadCurveCsv(s.dir + "/vp.csv");
  const int t = c.Column("time_s"), vol = c.Column("lungs.volume_m3");
  ASSERT_GE(t, 0);
  ASSERT_GE(vol, 0);
  std::vector<double> lung_m3;
  for (int64_t f = 0; f < v.nt(); ++f) {
    int64_t lungs = 0, abdomen = 0;
    for (int64_t q = 0; q < v.VoxelsPerFrame(); ++q) {
      const float x = v.data[q + f * v.VoxelsPerFrame()];
      lungs += x == 1.0f;
      abdomen += x == 2.0f;
    }
    lung_m3.push_back(lungs * voxel);
    int row = 0;
    while (row + 1 < c.rows() && c.values(row, t) < s.phase_times_s[f] - 1e-9) ++row;
    // The lungs' voxel volume against the simulated lung volume at that phase
    // (3.5 x 3.5 x 5 mm voxels, 1% curve noise).
    EXPECT_NEAR(lung_m3.back() / c.values(row, vol), 1.0, 0.02) << "phase " << f;
    EXPECT_GT(abdomen * voxel, 0.005) << "phase " << f;
  }
  // Inspiration shows in the image: phase 2 (0.4 s, end of the contraction)
  // holds most of the tidal volume.
  EXPECT_GT(lung_m3[2] - lung_m3[0], 0.6 * s.tidal_volume_m3);
  EXPECT_LT(lung_m3[2] - lung_m3[0], 1.4 * s.tidal_volume_m3);
}

TEST(SyntheticSubject, ImportMriFindsADomePerPhase) {
  const SyntheticSubjectSummary& s = Subject();
  const std::string out = ProcessDir("import");
  std::string log;
  ASSERT_EQ(respira::testing::RunRespira("import-mri '" + s.dir +
                                             "/labels.nii.gz' --label-lung 1 --label-abdomen 2 "
                                             "--out '" +
                                             out + "' --force",
                                         &log),
            0)
      << log;
  int domes = 0;
  for (const auto& e : fs::directory_iterator(out))
    if (e.path().extension() == ".ply" && e.path().filename().string().find("diaphragm") != std::string::npos)
      ++domes;
  EXPECT_EQ(domes, 4) << log;
}

TEST(SyntheticSubject, FitConfigAndTruthNameTheFilesAndTheParameters) {
  const SyntheticSubjectSummary& s = Subject();
  const Json fit = ReadJson(s.fit_config);
  EXPECT_EQ(fit["format"], "respira-fit");
  for (const char* f : {"markers.c3d", "placement.json", "labels.nii.gz", "vp.csv", "generic/scene.json"})
    EXPECT_TRUE(fs::exists(s.dir + "/" + f)) << f;
  EXPECT_EQ(fit["calibration"]["scene"], "@register/subject/scene.json");
  const Json truth = ReadJson(s.truth);
  ASSERT_EQ(truth["parameters"].size(), 3u);
  EXPECT_EQ(truth["parameters"][0]["name"], "diaphragm_k");
  EXPECT_DOUBLE_EQ(truth["parameters"][2]["truth"].get<double>(), 1.25);  // damping 0.2 s / 0.16 s
  EXPECT_NEAR(truth["similarity"]["scale"].get<double>(), 1.05, 1e-12);
  EXPECT_NE(s.subject_nodes, s.generic_nodes) << "another discretisation than the fit's";
  EXPECT_GT(s.tidal_volume_m3, 2e-4);
  EXPECT_GT(s.peak_pressure_Pa, 20);
}

TEST(SyntheticSubject, SameSeedSameBytes) {
  const SyntheticSubjectSummary& a = Subject();
  SyntheticSubjectOptions o;
  const SyntheticSubjectSummary b = WriteSyntheticSubject(o, ProcessDir("b"));
  for (const char* f : {"markers.c3d", "labels.nii.gz", "vp.csv", "placement.json", "fit.json", "truth.json"})
    EXPECT_EQ(data_io::ReadFileToString(a.dir + "/" + f), data_io::ReadFileToString(b.dir + "/" + f)) << f;
}

TEST(SyntheticSubject, InvalidOptionsNameTheField) {
  SyntheticSubjectOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.subject_mesh_size_mm = o.fit_mesh_size_mm;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("subject_mesh_size_mm"), std::string::npos) << why;
  o = SyntheticSubjectOptions();
  o.markers = 300;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("markers"), std::string::npos) << why;
  o = SyntheticSubjectOptions();
  o.phase_times_s = {0.0, 0.5, 0.3};
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("phase_times_s"), std::string::npos) << why;
  EXPECT_THROW(WriteSyntheticSubject(o, ProcessDir("bad")), std::invalid_argument);
}

}  // namespace
}  // namespace respira::pipeline
