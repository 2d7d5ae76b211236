// The diaphragm dome: synthetic 4D phantoms of known analytic shape
// (anisotropic voxels, oblique affine, several phases), the real
// TotalSegmentator CT label map, intensity mode and bad input.
#include "respira/data_io/diaphragm.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/mesh_checks.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/nifti.h"

namespace respira::data_io {
namespace {

constexpr double kPi = 3.14159265358979323846;
const std::array<int64_t, 3> kDims{96, 96, 48};  // 144 x 144 x 144 mm
constexpr double kSmallestVoxel = 0.0015;
constexpr double kRadius = 0.045;  // sphere of the dome (abdomen inside)
constexpr double kGap = 0.003;     // muscle between the labels: 1-2 voxels
constexpr int kAbdomen = 5, kLung = 14;

// 1.5 x 1.5 x 3 mm voxels rotated 20 degrees about an oblique axis, centred.
Eigen::Matrix4d ObliqueAffine() {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(20.0 * kPi / 180.0, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
  const Eigen::Matrix3d L = R * Eigen::Vector3d(0.0015, 0.0015, 0.003).asDiagonal();
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = L;
  T.topRightCorner<3, 1>() = -L * Eigen::Vector3d(0.5 * (kDims[0] - 1), 0.5 * (kDims[1] - 1), 0.5 * (kDims[2] - 1));
  return T;
}

// Dome centre per phase: the dome rises 6 mm per phase.
Eigen::Vector3d Centre(int phase) { return Eigen::Vector3d(0.004, -0.002, -0.015 + 0.006 * phase); }

// One 3D frame per phase; voxel value = f(phase, world position).
Volume MakeSeries(int phases, const std::function<float(int, const Eigen::Vector3d&)>& f) {
  Volume v;
  v.dims = {kDims[0], kDims[1], kDims[2], phases};
  v.T_ras_from_voxel = ObliqueAffine();
  v.voxel_size_m = Eigen::Vector3d(0.0015, 0.0015, 0.003);
  v.frame_interval_s = 0.5;
  v.data.resize(static_cast<size_t>(kDims[0] * kDims[1] * kDims[2] * phases));
  size_t at = 0;
  for (int t = 0; t < phases; ++t)
    for (int64_t k = 0; k < kDims[2]; ++k)
      for (int64_t j = 0; j < kDims[1]; ++j)
        for (int64_t i = 0; i < kDims[0]; ++i)
          v.data[at++] = f(t, (v.T_ras_from_voxel * Eigen::Vector4d(i, j, k, 1)).head<3>());
  return v;
}

// Label map: abdomen = ball, lung = above the ball's equator beyond the gap.
float PhantomLabel(int phase, const Eigen::Vector3d& p) {
  const Eigen::Vector3d d = p - Centre(phase);
  if (d.norm() < kRadius) return kAbdomen;
  if (d.norm() > kRadius + kGap && d.z() > 0) return kLung;
  return 0;
}

struct Errors {
  double mean_abs = 0, max_abs = 0;
};
// Distances of the vertices to the sphere |p - c| = r (optionally only those
// within max_polar_deg of the vertical).
Errors SphereErrors(const Mesh& m, const Eigen::Vector3d& c, double r, double max_polar_deg = 180) {
  Errors e;
  int n = 0;
  for (Eigen::Index p = 0; p < m.V.rows(); ++p) {
    const Eigen::Vector3d d = m.V.row(p).transpose() - c;
    if (d.z() < std::cos(max_polar_deg * kPi / 180.0) * d.norm()) continue;
    const double err = std::fabs(d.norm() - r);
    e.mean_abs += err;
    e.max_abs = std::max(e.max_abs, err);
    ++n;
  }
  e.mean_abs /= std::max(1, n);
  return e;
}

// Apex offset in voxel index units (|di|, |dj|, |dk|).
Eigen::Vector3d VoxelOffset(const Eigen::Vector3d& world_delta) {
  return (ObliqueAffine().topLeftCorner<3, 3>().inverse() * world_delta).cwiseAbs();
}

// The analytic dome: the cap where a vertical walk of max_gap from the sphere
// reaches the lung sphere |p - c| = R + gap: polar angle below theta_max.
double AnalyticCapArea(double max_gap) {
  auto walk = [](double theta) {
    const double c = std::cos(theta);
    return -kRadius * c + std::sqrt(kRadius * kRadius * c * c + 2 * kRadius * kGap + kGap * kGap);
  };
  double lo = 0, hi = kPi / 2;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (walk(mid) <= max_gap ? lo : hi) = mid;
  }
  return 2 * kPi * kRadius * kRadius * (1 - std::cos(lo));
}

TEST(Diaphragm, PhantomDomeUnsmoothed) {
  const int phases = 3;
  const Volume v = MakeSeries(phases, PhantomLabel);
  DiaphragmOptions o;
  o.lung_labels = {kLung};
  o.abdomen_labels = {kAbdomen};
  const std::vector<DiaphragmPhase> result = ExtractDiaphragm(v, o, "phantom");
  ASSERT_EQ(result.size(), static_cast<size_t>(phases));
  for (int t = 0; t < phases; ++t) {
    SCOPED_TRACE("phase " + std::to_string(t));
    const DiaphragmPhase& ph = result[t];
    EXPECT_EQ(ph.frame, t);
    ASSERT_GT(ph.triangles, 1000);
    EXPECT_EQ(ph.triangles, ph.surface.F.rows());
    const Errors e = SphereErrors(ph.surface, Centre(t), kRadius);
    EXPECT_LE(e.mean_abs, 0.5 * kSmallestVoxel);
    EXPECT_LE(e.max_abs, 0.0019);  // within about a voxel diagonal's half
    // Normals point up (out of the abdomen), but for a few facets of the
    // voxel staircase near the rim.
    int up = 0;
    for (Eigen::Index f = 0; f < ph.surface.F.rows(); ++f) {
      const Eigen::Vector3d a = ph.surface.V.row(ph.surface.F(f, 0)), b = ph.surface.V.row(ph.surface.F(f, 1)),
                            c = ph.surface.V.row(ph.surface.F(f, 2));
      if ((b - a).cross(c - a).z() > 0) ++up;
    }
    EXPECT_GT(up, 0.98 * ph.triangles);
    // An open, oriented, single-piece surface with one rim.
    const MeshReport r = CheckMesh(ph.surface);
    EXPECT_FALSE(r.closed);
    EXPECT_TRUE(r.oriented) << r.Summary();
    EXPECT_TRUE(r.manifold) << r.Summary();
    EXPECT_EQ(r.boundary_loops, 1) << r.Summary();
    EXPECT_EQ(r.degenerate_triangles, 0);
    EXPECT_EQ(r.components, 1) << r.Summary();
    EXPECT_NEAR(r.area_m2, ph.area_m2, 1e-12);
    // Apex within one voxel of the analytic apex, in voxel index units.
    const Eigen::Vector3d apex = Centre(t) + Eigen::Vector3d(0, 0, kRadius);
    EXPECT_TRUE(ph.apex_from_fit);
    EXPECT_LE(VoxelOffset(ph.apex_ras_m - apex).maxCoeff(), 1.0) << ph.apex_ras_m.transpose();
    EXPECT_NEAR(ph.apex_height_m, apex.z(), kSmallestVoxel);
    EXPECT_DOUBLE_EQ(ph.apex_height_m, ph.apex_ras_m.z());
    EXPECT_NEAR(ph.highest_vertex_ras_m.z(), apex.z(), kSmallestVoxel);
    // Area of the analytic cap; the staircase adds up to ~12 %.
    EXPECT_GT(ph.area_m2 / AnalyticCapArea(o.max_gap_m), 0.95);
    EXPECT_LT(ph.area_m2 / AnalyticCapArea(o.max_gap_m), 1.2);
    std::cout << "phase " << t << " unsmoothed: mean |error| " << e.mean_abs * 1e3 << " mm, apex error "
              << (ph.apex_ras_m - apex).norm() * 1e3 << " mm, area/analytic "
              << ph.area_m2 / AnalyticCapArea(o.max_gap_m) << "\n";
    if (t > 0) {  // in order: the dome rises 6 mm per phase
      EXPECT_NEAR(ph.apex_height_m - result[t - 1].apex_height_m, 0.006, kSmallestVoxel);
    }
  }
}

TEST(Diaphragm, PhantomDomeLightIndicatorSmoothing) {
  const int phases = 3;
  const Volume v = MakeSeries(phases, PhantomLabel);
  DiaphragmOptions o;
  o.lung_labels = {kLung};
  o.abdomen_labels = {kAbdomen};
  o.indicator_sigma_m = 0.0015;  // one small voxel
  const std::vector<DiaphragmPhase> result = ExtractDiaphragm(v, o);
  ASSERT_EQ(result.size(), static_cast<size_t>(phases));
  for (int t = 0; t < phases; ++t) {
    SCOPED_TRACE("phase " + std::to_string(t));
    const DiaphragmPhase& ph = result[t];
    const Errors e = SphereErrors(ph.surface, Centre(t), kRadius);
    EXPECT_LE(e.mean_abs, 0.3e-3);
    const Eigen::Vector3d apex = Centre(t) + Eigen::Vector3d(0, 0, kRadius);
    EXPECT_LE(VoxelOffset(ph.apex_ras_m - apex).maxCoeff(), 1.0) << ph.apex_ras_m.transpose();
    EXPECT_NEAR(ph.apex_height_m, apex.z(), 0.5e-3);
    EXPECT_NEAR(ph.area_m2 / AnalyticCapArea(o.max_gap_m), 1.0, 0.08);
    std::cout << "phase " << t << " sigma 1.5 mm: mean |error| " << e.mean_abs * 1e3 << " mm, apex error "
              << (ph.apex_ras_m - apex).norm() * 1e3 << " mm, height error "
              << (ph.apex_height_m - apex.z()) * 1e3 << " mm\n";
  }
}

TEST(Diaphragm, MeshSmoothingDecimationAndComponents) {
  const Volume v = MakeSeries(1, PhantomLabel);
  DiaphragmOptions o;
  o.lung_labels = {kLung};
  o.abdomen_labels = {kAbdomen};
  const DiaphragmPhase raw = ExtractDiaphragmPhase(v, 0, o);
  o.mesh_smoothing_iterations = 20;
  o.target_edge_length_m = 0.004;
  o.largest_component_only = true;
  const DiaphragmPhase dec = ExtractDiaphragmPhase(v, 0, o);
  EXPECT_LT(dec.triangles, raw.triangles / 2);
  EXPECT_GT(dec.triangles, 100);
  EXPECT_LE(SphereErrors(dec.surface, Centre(0), kRadius).mean_abs, 0.5 * kSmallestVoxel);
  EXPECT_NEAR(dec.area_m2 / AnalyticCapArea(o.max_gap_m), 1.0, 0.1);
  const Eigen::Vector3d apex = Centre(0) + Eigen::Vector3d(0, 0, kRadius);
  EXPECT_LE(VoxelOffset(dec.apex_ras_m - apex).maxCoeff(), 1.0);
}

TEST(Diaphragm, MaxGapSelectsTheDome) {
  // Labels 20 mm apart: no dome with the default 10 mm, a dome with 30 mm.
  // Longer walks reach further down the sides of the sphere.
  const Volume far = MakeSeries(1, [](int t, const Eigen::Vector3d& p) {
    const Eigen::Vector3d d = p - Centre(t);
    if (d.norm() < kRadius) return float(kAbdomen);
    return d.norm() > kRadius + 0.020 && d.z() > 0 ? float(kLung) : 0.0f;
  });
  DiaphragmOptions o;
  o.lung_labels = {kLung};
  o.abdomen_labels = {kAbdomen};
  const DiaphragmPhase none = ExtractDiaphragmPhase(far, 0, o);
  EXPECT_EQ(none.triangles, 0);
  EXPECT_TRUE(std::isnan(none.apex_height_m));
  o.max_gap_m = 0.030;
  EXPECT_GT(ExtractDiaphragmPhase(far, 0, o).triangles, 1000);

  const Volume v = MakeSeries(1, PhantomLabel);
  o.max_gap_m = 0.006;
  const double a6 = ExtractDiaphragmPhase(v, 0, o).area_m2;
  o.max_gap_m = 0.015;
  const double a15 = ExtractDiaphragmPhase(v, 0, o).area_m2;
  // The staircase adds ~13 % of area; nearest-voxel sampling of the walk
  // blurs the rim by a voxel.
  for (const auto& [area, gap] : {std::pair{a6, 0.006}, std::pair{a15, 0.015}}) {
    EXPECT_GT(area / AnalyticCapArea(gap), 0.95) << gap;
    EXPECT_LT(area / AnalyticCapArea(gap), 1.3) << gap;
  }
  EXPECT_GT(a15, a6);
}

TEST(Diaphragm, IntensityThresholdIsTheLungFloor) {
  // Intensity image: lung dark (50), everything else tissue (800), so the
  // muscle gap is tissue and the dome is the lung floor at radius R + gap.
  const int phases = 2;
  const Volume v = MakeSeries(phases, [](int t, const Eigen::Vector3d& p) {
    return PhantomLabel(t, p) == kLung ? 50.0f : 800.0f;
  });
  DiaphragmOptions o;
  o.threshold = 425;
  const std::vector<DiaphragmPhase> result = ExtractDiaphragm(v, o);
  ASSERT_EQ(result.size(), 2u);
  for (int t = 0; t < phases; ++t) {
    SCOPED_TRACE(t);
    const DiaphragmPhase& ph = result[t];
    ASSERT_GT(ph.triangles, 1000);
    // The cap (the floor also holds the plane through the centre, beyond the sphere).
    EXPECT_LE(SphereErrors(ph.surface, Centre(t), kRadius + kGap, 60).mean_abs, 0.5 * kSmallestVoxel);
    const Eigen::Vector3d apex = Centre(t) + Eigen::Vector3d(0, 0, kRadius + kGap);
    EXPECT_LE(VoxelOffset(ph.apex_ras_m - apex).maxCoeff(), 1.0) << ph.apex_ras_m.transpose();
  }
  // A dark layer thinner than max_gap above tissue is not lung.
  const Volume thin = MakeSeries(1, [](int, const Eigen::Vector3d& p) {
    return std::fabs(p.z()) < 0.003 ? 50.0f : 800.0f;
  });
  EXPECT_EQ(ExtractDiaphragmPhase(thin, 0, o).triangles, 0);
}

TEST(Diaphragm, BadInputIsAClearError) {
  DiaphragmOptions o;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  o.lung_labels = {14};
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("abdomen_labels"), std::string::npos);
  o.abdomen_labels = {14};
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("both"), std::string::npos);
  o.abdomen_labels = {5};
  EXPECT_TRUE(o.IsValid(&why));
  o.threshold = 1;
  EXPECT_FALSE(o.IsValid(&why));
  o.threshold = std::nan("");
  o.max_gap_m = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_gap_m"), std::string::npos);
  o.max_gap_m = 0.01;
  Volume v = MakeSeries(1, PhantomLabel);
  EXPECT_THROW(ExtractDiaphragmPhase(v, 1, o, "x.nii"), IoError);
  v.T_ras_from_voxel.row(2).setZero();
  try {
    ExtractDiaphragm(v, o, "x.nii");
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_EQ(e.file(), "x.nii");
    EXPECT_EQ(e.field(), "affine");
  }
}

// The real case: the right dome of a CT label map (right lower lobe 14 above
// the liver 5), 3 mm voxels.
TEST(Diaphragm, RealRightDome) {
  const std::string path = std::string(RESPIRA_TEST_DATA_DIR) + "/thorax/example_seg.nii.gz";
  const Volume v = ReadNifti(path);
  DiaphragmOptions o;
  o.lung_labels = {14};
  o.abdomen_labels = {5};
  const std::vector<DiaphragmPhase> r = ExtractDiaphragm(v, o, path);
  ASSERT_EQ(r.size(), 1u);
  const DiaphragmPhase& d = r[0];
  ASSERT_GT(d.triangles, 500);
  const MeshReport report = CheckMesh(d.surface);
  EXPECT_FALSE(report.closed);
  EXPECT_TRUE(report.oriented);
  EXPECT_TRUE(report.manifold) << report.Summary();
  EXPECT_EQ(report.degenerate_triangles, 0);
  // World bounds of the image (voxel centres, axis-aligned affine here) and
  // of the two labels.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(HUGE_VAL), hi = -lo, lung_hi = hi, lung_lo = lo, liver_lo = lo;
  for (int64_t k = 0; k < v.nz(); ++k)
    for (int64_t j = 0; j < v.ny(); ++j)
      for (int64_t i = 0; i < v.nx(); ++i) {
        const Eigen::Vector3d p = (v.T_ras_from_voxel * Eigen::Vector4d(i, j, k, 1)).head<3>();
        lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
        if (v.at(i, j, k) == 14) lung_hi = lung_hi.cwiseMax(p), lung_lo = lung_lo.cwiseMin(p);
        if (v.at(i, j, k) == 5) liver_lo = liver_lo.cwiseMin(p);
      }
  const double half = 0.0015;
  for (int a = 0; a < 3; ++a) {
    EXPECT_GE(d.apex_ras_m[a], lo[a] - half);
    EXPECT_LE(d.apex_ras_m[a], hi[a] + half);
  }
  // The crop cuts the dome: the liver still fills the top slice (1856
  // voxels), so the highest dome point is on that slice, level with the
  // lung's highest voxel centres; never above them.
  EXPECT_LE(d.apex_height_m, lung_hi.z() + 1e-9);
  EXPECT_GT(d.apex_height_m, liver_lo.z());
  // The dome lies under the lung: not lower than max_gap below the lowest
  // lung voxel, and inside the lung's R-A footprint (+ half a voxel).
  EXPECT_GE(d.surface.V.col(2).minCoeff(), lung_lo.z() - o.max_gap_m - half);
  for (int a = 0; a < 2; ++a) {
    EXPECT_GE(d.surface.V.col(a).minCoeff(), lung_lo[a] - half);
    EXPECT_LE(d.surface.V.col(a).maxCoeff(), lung_hi[a] + half);
  }
  EXPECT_GT(d.apex_ras_m.x(), 0.0);  // on the right (RAS +x)
  // Plausible dome area: some tens of cm^2 in this crop, less than the
  // lung's footprint (44 x 59 voxels of 3 mm ~ 234 cm^2).
  EXPECT_GT(d.area_m2, 20e-4);
  EXPECT_LT(d.area_m2, 300e-4);
  std::cout << "real right dome: " << d.triangles << " triangles, area " << d.area_m2 * 1e4
            << " cm^2, apex " << d.apex_ras_m.transpose() * 1e3 << " mm (fit " << d.apex_from_fit
            << "), highest vertex " << d.highest_vertex_ras_m.transpose() * 1e3 << " mm, lung top "
            << lung_hi.z() * 1e3 << " mm\n";
}

// The command line on the real case (needs the respira binary: skipped when
// it has not been built in this tree).
TEST(Diaphragm, ImportMriCommand) {
  const std::string cli = RESPIRA_CLI;
  if (!std::filesystem::exists(cli)) GTEST_SKIP() << "respira binary not built: " << cli;
  const std::string in = std::string(RESPIRA_TEST_DATA_DIR) + "/thorax/example_seg.nii.gz";
  const std::filesystem::path out = std::filesystem::temp_directory_path() / "respira_import_mri_test";
  std::filesystem::remove_all(out);
  const std::string cmd = cli + " import-mri " + in + " --label-lung 14 --label-abdomen 5 --out " + out.string() +
                          " > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const nlohmann::json s = nlohmann::json::parse(ReadFileToString((out / "summary.json").string()));
  EXPECT_EQ(s["frame"], "RAS");
  EXPECT_EQ(s["units"]["length"], "m");
  ASSERT_EQ(s["phases"].size(), 1u);
  EXPECT_GT(s["phases"][0]["area_m2"].get<double>(), 20e-4);
  // Both files hold the same surface, in metres, inside the image.
  const int64_t triangles = s["phases"][0]["triangles"].get<int64_t>();
  for (const char* file : {"diaphragm_phase00.vtp", "diaphragm_phase00.ply"}) {
    SCOPED_TRACE(file);
    const Mesh m = ReadMesh((out / file).string(), LengthUnit::kMetre);
    EXPECT_EQ(m.F.rows(), triangles);
    EXPECT_NEAR(m.V.col(2).maxCoeff(), s["phases"][0]["highest_vertex_ras_m"][2].get<double>(), 1e-6);
    EXPECT_GT(m.V.col(0).minCoeff(), -0.18);  // metres, not millimetres
    EXPECT_LT(m.V.col(2).maxCoeff(), 0.19);
  }
  // Bad input: non-zero exit.
  EXPECT_NE(std::system((cli + " import-mri /nonexistent.nii.gz --label-lung 14 --label-abdomen 5 --out " +
                         out.string() + " > /dev/null 2>&1").c_str()), 0);
  EXPECT_NE(std::system((cli + " import-mri " + in + " --label-lung 14 --label-abdomen 14 --out " + out.string() +
                         " > /dev/null 2>&1").c_str()), 0);
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace respira::data_io
