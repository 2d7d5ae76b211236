// Iso-surfaces in world coordinates: volumes of closed surfaces against the
// voxel count and analytic values, orientation under mirrored affines,
// padding, intensity thresholds, smoothing/decimation, bad input.
#include "respira/data_io/isosurface.h"

#include <cmath>
#include <functional>
#include <iostream>
#include <map>
#include <utility>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/mesh_checks.h"
#include "respira/data_io/nifti.h"

namespace respira::data_io {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Anisotropic 1.5 x 1.5 x 3 mm voxels, rotated 20 degrees about an oblique
// axis, optionally mirrored (det < 0), centred on the world origin.
Eigen::Matrix4d ObliqueAffine(const std::array<int64_t, 3>& n, bool mirror) {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(20.0 * kPi / 180.0, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
  Eigen::Vector3d d(0.0015, 0.0015, 0.003);
  if (mirror) d[1] = -d[1];
  const Eigen::Matrix3d L = R * d.asDiagonal();
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = L;
  const Eigen::Vector3d centre_index(0.5 * (n[0] - 1), 0.5 * (n[1] - 1), 0.5 * (n[2] - 1));
  T.topRightCorner<3, 1>() = -L * centre_index;
  return T;
}

// A volume whose voxel value is f(world position of the voxel centre).
Volume MakeVolume(const std::array<int64_t, 3>& n, const Eigen::Matrix4d& T,
                  const std::function<float(const Eigen::Vector3d&)>& f) {
  Volume v;
  v.dims = {n[0], n[1], n[2], 1};
  v.T_ras_from_voxel = T;
  v.voxel_size_m = Eigen::Vector3d(T.col(0).head<3>().norm(), T.col(1).head<3>().norm(), T.col(2).head<3>().norm());
  v.data.resize(static_cast<size_t>(n[0] * n[1] * n[2]));
  for (int64_t k = 0; k < n[2]; ++k)
    for (int64_t j = 0; j < n[1]; ++j)
      for (int64_t i = 0; i < n[0]; ++i) {
        const Eigen::Vector3d p = (T * Eigen::Vector4d(i, j, k, 1)).head<3>();
        v.data[static_cast<size_t>(i + n[0] * (j + n[1] * k))] = f(p);
      }
  return v;
}

// Divergence theorem: sum of v0 . (v1 x v2) / 6 (independent of this test's
// choice of the library's internal helper).
double EnclosedVolume(const Mesh& m) {
  double vol = 0;
  for (Eigen::Index t = 0; t < m.F.rows(); ++t) {
    const Eigen::Vector3d a = m.V.row(m.F(t, 0)), b = m.V.row(m.F(t, 1)), c = m.V.row(m.F(t, 2));
    vol += a.dot(b.cross(c)) / 6.0;
  }
  return vol;
}

// Directed edges used once each and each matched by its reverse: closed,
// manifold and consistently oriented.
bool ClosedAndOriented(const Mesh& m) {
  std::map<std::pair<int, int>, int> directed;
  for (Eigen::Index t = 0; t < m.F.rows(); ++t)
    for (int c = 0; c < 3; ++c) ++directed[{m.F(t, c), m.F(t, (c + 1) % 3)}];
  for (const auto& [e, count] : directed) {
    if (count != 1) return false;
    auto r = directed.find({e.second, e.first});
    if (r == directed.end() || r->second != 1) return false;
  }
  return !directed.empty();
}

// Fraction of triangles whose normal points away from `centre`.
double FractionOutward(const Mesh& m, const Eigen::Vector3d& centre) {
  int out = 0;
  for (Eigen::Index t = 0; t < m.F.rows(); ++t) {
    const Eigen::Vector3d a = m.V.row(m.F(t, 0)), b = m.V.row(m.F(t, 1)), c = m.V.row(m.F(t, 2));
    if ((b - a).cross(c - a).dot((a + b + c) / 3.0 - centre) > 0) ++out;
  }
  return static_cast<double>(out) / static_cast<double>(m.F.rows());
}

const std::array<int64_t, 3> kDims{48, 48, 24};  // 72 x 72 x 72 mm
const Eigen::Vector3d kCentre(0.002, -0.003, 0.001);
constexpr double kRadius = 0.025;

Volume SphereLabels(bool mirror) {
  return MakeVolume(kDims, ObliqueAffine(kDims, mirror),
                    [](const Eigen::Vector3d& p) { return (p - kCentre).norm() < kRadius ? 7.0f : 0.0f; });
}

TEST(IsoSurface, LabelSphereEnclosesVoxelCountVolume) {
  for (bool mirror : {false, true}) {
    SCOPED_TRACE(mirror ? "mirrored affine (det < 0)" : "rotation");
    const Volume v = SphereLabels(mirror);
    IsoSurfaceOptions o;
    o.labels = {7};
    IsoSurfaceSummary s;
    const Mesh m = ExtractIsoSurface(v, o, &s);
    ASSERT_GT(m.F.rows(), 1000);
    EXPECT_EQ(m.unit, LengthUnit::kMetre);
    EXPECT_TRUE(ClosedAndOriented(m));
    const double vol = EnclosedVolume(m);
    const double analytic = 4.0 / 3.0 * kPi * kRadius * kRadius * kRadius;
    // Positive: normals point out, also under the mirrored affine.
    EXPECT_GT(vol, 0);
    EXPECT_GT(FractionOutward(m, kCentre), 0.99);
    EXPECT_NEAR(vol / s.region_volume_m3, 1.0, 0.03);
    EXPECT_NEAR(vol / analytic, 1.0, 0.03);
    EXPECT_NEAR(s.enclosed_volume_m3, vol, 1e-12);
    const MeshReport r = CheckMesh(m);
    EXPECT_TRUE(r.closed && r.manifold && r.oriented) << r.Summary();
    EXPECT_EQ(r.components, 1);
    EXPECT_EQ(r.euler_characteristic, 2);  // a sphere
    EXPECT_EQ(r.degenerate_triangles, 0);
    // The voxel staircase adds area (about 12 % here).
    EXPECT_GT(s.area_m2 / (4 * kPi * kRadius * kRadius), 1.0);
    EXPECT_LT(s.area_m2 / (4 * kPi * kRadius * kRadius), 1.16);
    EXPECT_EQ(s.triangles, m.F.rows());
    EXPECT_EQ(s.vertices, m.V.rows());
    // Every vertex within one voxel diagonal of the sphere, in world metres.
    for (Eigen::Index p = 0; p < m.V.rows(); ++p)
      ASSERT_LT(std::fabs((m.V.row(p).transpose() - kCentre).norm() - kRadius), 0.0019);
  }
}

TEST(IsoSurface, SeveralLabelsGiveTheUnion) {
  // Two half-spheres with different labels: their union is the sphere.
  const Volume v = MakeVolume(kDims, ObliqueAffine(kDims, false), [](const Eigen::Vector3d& p) {
    if ((p - kCentre).norm() >= kRadius) return 0.0f;
    return p.z() > kCentre.z() ? 3.0f : 4.0f;
  });
  IsoSurfaceOptions o;
  o.labels = {3, 4};
  IsoSurfaceSummary s;
  const Mesh both = ExtractIsoSurface(v, o, &s);
  EXPECT_TRUE(ClosedAndOriented(both));
  EXPECT_NEAR(EnclosedVolume(both) / (4.0 / 3.0 * kPi * std::pow(kRadius, 3)), 1.0, 0.03);
  o.labels = {3};
  const Mesh top = ExtractIsoSurface(v, o);
  EXPECT_TRUE(ClosedAndOriented(top));
  EXPECT_NEAR(EnclosedVolume(top) / (2.0 / 3.0 * kPi * std::pow(kRadius, 3)), 1.0, 0.05);
  for (Eigen::Index p = 0; p < top.V.rows(); ++p) ASSERT_GT(top.V(p, 2), kCentre.z() - 0.004);
}

TEST(IsoSurface, PaddingClosesARegionCutByTheImageBorder) {
  // Label everywhere: without padding there is no surface at all; with it,
  // a closed box half a voxel outside the outer voxel centres.
  const std::array<int64_t, 3> n{10, 12, 8};
  Volume v = MakeVolume(n, ObliqueAffine(n, false), [](const Eigen::Vector3d&) { return 1.0f; });
  IsoSurfaceOptions o;
  o.labels = {1};
  o.pad = false;
  EXPECT_EQ(ExtractIsoSurface(v, o).F.rows(), 0);
  o.pad = true;
  IsoSurfaceSummary s;
  const Mesh m = ExtractIsoSurface(v, o, &s);
  EXPECT_TRUE(ClosedAndOriented(m));
  // The box of 10 x 12 x 8 voxels minus the chamfers flying edges cuts along
  // its 12 edges (1/8 voxel cross-section per voxel of length) and corners.
  const double box = 10 * 12 * 8, chamfers = 4 * (10 + 12 + 8) / 8.0;
  EXPECT_NEAR(EnclosedVolume(m) / s.region_volume_m3, (box - chamfers) / box, 0.01);
  // A sphere cut by the top of the image: closed by the pad, and smaller.
  Volume cut = MakeVolume(kDims, ObliqueAffine(kDims, false), [](const Eigen::Vector3d& p) {
    return (p - Eigen::Vector3d(0, 0, 0.03)).norm() < 0.025 ? 1.0f : 0.0f;
  });
  o.pad = true;
  const Mesh closed = ExtractIsoSurface(cut, o, &s);
  EXPECT_TRUE(ClosedAndOriented(closed));
  EXPECT_NEAR(EnclosedVolume(closed) / s.region_volume_m3, 1.0, 0.05);
  o.pad = false;
  EXPECT_FALSE(ClosedAndOriented(ExtractIsoSurface(cut, o)));
}

TEST(IsoSurface, IntensityThresholdIsSubVoxel) {
  // value = 100 * (1 - distance / R): the level 50 is the sphere of radius R/2,
  // and linear interpolation of a distance field is accurate to O(h^2 / R).
  constexpr double R = 0.05;
  const Volume v = MakeVolume(kDims, ObliqueAffine(kDims, true), [](const Eigen::Vector3d& p) {
    return static_cast<float>(100.0 * (1.0 - (p - kCentre).norm() / R));
  });
  IsoSurfaceOptions o;
  o.threshold = 50.0;
  const Mesh m = ExtractIsoSurface(v, o);
  ASSERT_GT(m.F.rows(), 1000);
  EXPECT_TRUE(ClosedAndOriented(m));
  double mean = 0;
  for (Eigen::Index p = 0; p < m.V.rows(); ++p) mean += std::fabs((m.V.row(p).transpose() - kCentre).norm() - R / 2);
  mean /= static_cast<double>(m.V.rows());
  EXPECT_LT(mean, 0.05e-3);  // 0.05 mm, with 1.5 mm voxels
  EXPECT_NEAR(EnclosedVolume(m) / (4.0 / 3.0 * kPi * std::pow(R / 2, 3)), 1.0, 0.005);
  EXPECT_GT(FractionOutward(m, kCentre), 0.999);
}

TEST(IsoSurface, IndicatorSmoothingRemovesTheStaircase) {
  const Volume v = SphereLabels(false);
  auto mean_error = [](const Mesh& m) {
    double e = 0;
    for (Eigen::Index p = 0; p < m.V.rows(); ++p) e += std::fabs((m.V.row(p).transpose() - kCentre).norm() - kRadius);
    return e / static_cast<double>(m.V.rows());
  };
  IsoSurfaceOptions o;
  o.labels = {7};
  const double raw = mean_error(ExtractIsoSurface(v, o));
  o.indicator_sigma_m = 0.0015;
  const Mesh smooth = ExtractIsoSurface(v, o);
  EXPECT_TRUE(ClosedAndOriented(smooth));
  const double smoothed = mean_error(smooth);
  std::cout << "sphere mean |error|: raw " << raw * 1e3 << " mm, indicator sigma 1.5 mm "
            << smoothed * 1e3 << " mm\n";
  EXPECT_LT(raw, 0.75e-3);     // half the smallest voxel edge
  EXPECT_LT(smoothed, 0.3e-3);
  EXPECT_LT(smoothed, 0.6 * raw);
}

TEST(IsoSurface, MeshSmoothingAndDecimation) {
  const Volume v = SphereLabels(false);
  IsoSurfaceOptions o;
  o.labels = {7};
  IsoSurfaceSummary raw, dec;
  const Mesh m0 = ExtractIsoSurface(v, o, &raw);
  o.mesh_smoothing_iterations = 20;
  o.target_edge_length_m = 2.0 * raw.mean_edge_length_m;
  const Mesh m1 = ExtractIsoSurface(v, o, &dec);
  // About (1/2)^2 of the triangles for twice the edge length.
  EXPECT_LT(dec.triangles, raw.triangles / 3);
  EXPECT_GT(dec.triangles, raw.triangles / 6);
  EXPECT_GT(dec.mean_edge_length_m, 1.6 * raw.mean_edge_length_m);
  EXPECT_NEAR(EnclosedVolume(m1) / EnclosedVolume(m0), 1.0, 0.03);
  EXPECT_GT(FractionOutward(m1, kCentre), 0.99);
  // Smoothing removes the staircase area excess.
  EXPECT_LT(std::fabs(dec.area_m2 / (4 * kPi * kRadius * kRadius) - 1.0),
            std::fabs(raw.area_m2 / (4 * kPi * kRadius * kRadius) - 1.0));
  EXPECT_EQ(m1.F.rows(), dec.triangles);
}

TEST(IsoSurface, FramesOfA4DVolume) {
  Volume v = SphereLabels(false);
  const size_t per = v.data.size();
  v.dims[3] = 2;
  v.data.resize(2 * per, 0.0f);  // frame 1 empty
  IsoSurfaceOptions o;
  o.labels = {7};
  o.frame = 1;
  IsoSurfaceSummary s;
  EXPECT_EQ(ExtractIsoSurface(v, o, &s).F.rows(), 0);
  EXPECT_EQ(s.region_voxels, 0);
  o.frame = 0;
  EXPECT_GT(ExtractIsoSurface(v, o).F.rows(), 1000);
  o.frame = 2;
  EXPECT_THROW(ExtractIsoSurface(v, o, nullptr, "v.nii"), IoError);
}

TEST(IsoSurface, BadInputIsAClearError) {
  std::string why;
  IsoSurfaceOptions o;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("threshold"), std::string::npos);
  o.labels = {1};
  EXPECT_TRUE(o.IsValid(&why));
  o.threshold = 3;
  EXPECT_FALSE(o.IsValid(&why));
  o.threshold = std::nan("");
  o.indicator_sigma_m = -1;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("indicator_sigma_m"), std::string::npos);
  o.indicator_sigma_m = 0;
  o.mesh_smoothing_pass_band = 0;
  EXPECT_FALSE(o.IsValid(&why));
  o.mesh_smoothing_pass_band = 0.1;
  o.target_edge_length_m = std::nan("");
  EXPECT_FALSE(o.IsValid(&why));
  o.target_edge_length_m = 0;

  Volume v = SphereLabels(false);
  try {
    IsoSurfaceOptions bad;
    ExtractIsoSurface(v, bad, nullptr, "seg.nii.gz");
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_EQ(e.file(), "seg.nii.gz");
    EXPECT_EQ(e.field(), "options");
  }
  Volume singular = v;
  singular.T_ras_from_voxel.col(2).setZero();
  EXPECT_THROW(ExtractIsoSurface(singular, o, nullptr, "s.nii"), IoError);
  Volume nan_affine = v;
  nan_affine.T_ras_from_voxel(0, 3) = std::nan("");
  EXPECT_THROW(ExtractIsoSurface(nan_affine, o, nullptr, "n.nii"), IoError);
  Volume short_data = v;
  short_data.data.pop_back();
  try {
    ExtractIsoSurface(short_data, o, nullptr, "short.nii");
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_EQ(e.field(), "data");
  }
  // NaN voxels are outside every region and do not break thresholds.
  Volume with_nan = MakeVolume(kDims, ObliqueAffine(kDims, false), [](const Eigen::Vector3d& p) {
    return (p - kCentre).norm() < kRadius ? 10.0f : std::nanf("");
  });
  IsoSurfaceOptions t;
  t.threshold = 5;
  const Mesh m = ExtractIsoSurface(with_nan, t);
  EXPECT_TRUE(ClosedAndOriented(m));
  EXPECT_TRUE(m.V.allFinite());
}

// The real CT label map (TotalSegmentator): closed surfaces of the liver and
// the right lower lobe against their voxel-count volumes in truth.json.
TEST(IsoSurface, RealLiverAndLungVolumes) {
  const std::string dir = std::string(RESPIRA_TEST_DATA_DIR) + "/thorax/";
  const nlohmann::json truth = nlohmann::json::parse(ReadFileToString(dir + "truth.json"));
  std::vector<std::string> warnings;
  const Volume v = ReadNifti(dir + "example_seg.nii.gz", {}, &warnings);
  ASSERT_EQ(v.nx(), 122);
  for (const auto& [label, tolerance] : std::vector<std::pair<int, double>>{{5, 0.05}, {14, 0.10}}) {
    SCOPED_TRACE(label);
    const auto& t = truth["labels"][std::to_string(label)];
    IsoSurfaceOptions o;
    o.labels = {label};
    IsoSurfaceSummary s;
    const Mesh m = ExtractIsoSurface(v, o, &s);
    EXPECT_EQ(s.region_voxels, t["voxels"].get<int64_t>());
    EXPECT_NEAR(s.region_volume_m3, t["volume_m3"].get<double>(), 1e-9);
    EXPECT_TRUE(ClosedAndOriented(m));
    const double vol = EnclosedVolume(m);
    EXPECT_NEAR(vol / t["volume_m3"].get<double>(), 1.0, tolerance);
    // The shared mesh checks agree: closed, manifold, oriented, same volume.
    const MeshReport r = CheckMesh(m);
    EXPECT_TRUE(r.closed);
    EXPECT_TRUE(r.manifold) << r.Summary();
    EXPECT_TRUE(r.oriented);
    EXPECT_EQ(r.degenerate_triangles, 0);
    EXPECT_NEAR(r.volume_m3, vol, 1e-12);
    std::cout << "label " << label << ": enclosed " << vol << " m^3, voxel count "
              << t["volume_m3"].get<double>() << " m^3, ratio " << vol / t["volume_m3"].get<double>() << "\n";
  }
}

}  // namespace
}  // namespace respira::data_io
