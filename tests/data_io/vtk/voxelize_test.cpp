// Voxelisation of closed meshes: a sphere's voxel volume against 4/3 pi r^3,
// the iso-surface of the voxelised sphere back within a voxel of the sphere,
// every voxel centre on the right side, oblique and mirrored grids, painting
// order, bad input.
#include "respira/data_io/voxelize.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <utility>

#include "respira/data_io/error.h"
#include "respira/data_io/isosurface.h"

namespace respira::data_io {
namespace {

constexpr double kPi = 3.14159265358979323846;

// An icosphere: the icosahedron subdivided `levels` times, projected onto the
// sphere (centre c, radius r, metres).
Mesh Icosphere(int levels, const Eigen::Vector3d& c, double r) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  std::vector<Eigen::Vector3d> V = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<int, 3>> F = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& v : V) v.normalize();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto middle = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      V.push_back((V[a] + V[b]).normalized());
      return mid[key] = static_cast<int>(V.size()) - 1;
    };
    std::vector<std::array<int, 3>> G;
    for (const auto& f : F) {
      const int a = middle(f[0], f[1]), b = middle(f[1], f[2]), d = middle(f[2], f[0]);
      G.push_back({f[0], a, d});
      G.push_back({f[1], b, a});
      G.push_back({f[2], d, b});
      G.push_back({a, b, d});
    }
    F = G;
  }
  Mesh m;
  m.V.resize(V.size(), 3);
  for (size_t i = 0; i < V.size(); ++i) m.V.row(i) = (c + r * V[i]).transpose();
  m.F.resize(F.size(), 3);
  for (size_t i = 0; i < F.size(); ++i) m.F.row(i) << F[i][0], F[i][1], F[i][2];
  return m;
}

// A grid of n voxels with edges d (m), rotated 25 degrees about an oblique
// axis, optionally mirrored, centred on the origin.
Volume Grid(const std::array<int64_t, 3>& n, const Eigen::Vector3d& d, bool mirror) {
  Volume v;
  v.dims = {n[0], n[1], n[2], 2};
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(25 * kPi / 180, Eigen::Vector3d(0.3, 1, 0.4).normalized()).toRotationMatrix();
  Eigen::Vector3d e = d;
  if (mirror) e(0) = -e(0);
  const Eigen::Matrix3d L = R * e.asDiagonal();
  v.T_ras_from_voxel.setIdentity();
  v.T_ras_from_voxel.topLeftCorner<3, 3>() = L;
  v.T_ras_from_voxel.topRightCorner<3, 1>() =
      -L * Eigen::Vector3d(0.5 * (n[0] - 1), 0.5 * (n[1] - 1), 0.5 * (n[2] - 1));
  v.voxel_size_m = d;
  v.data.assign(static_cast<size_t>(n[0] * n[1] * n[2] * 2), 0.0f);
  return v;
}

const Eigen::Vector3d kCentre(0.004, -0.006, 0.003);
constexpr double kRadius = 0.05;

class Voxelize : public ::testing::TestWithParam<bool> {};

TEST_P(Voxelize, SphereVolumeWithinTwoPercentAndItsIsoSurfaceWithinAVoxel) {
  const bool mirror = GetParam();
  Volume v = Grid({60, 56, 40}, Eigen::Vector3d(2e-3, 2.2e-3, 3e-3), mirror);  // anisotropic, oblique
  const Mesh sphere = Icosphere(5, kCentre, kRadius);  // 20480 triangles, ~1.5 mm edges
  const int64_t n = VoxelizeMesh(sphere, 3.0f, &v, 1, "sphere");
  const double voxel_volume = std::abs(v.T_ras_from_voxel.topLeftCorner<3, 3>().determinant());
  const double exact = 4.0 / 3.0 * kPi * std::pow(kRadius, 3);
  EXPECT_NEAR(n * voxel_volume / exact, 1.0, 0.02) << n << " voxels";
  // Frame 0 untouched; every voxel centre clearly inside the sphere is set,
  // every one clearly outside is not (the inscribed polyhedron lies within
  // 0.1 mm of the sphere).
  int64_t wrong = 0, set = 0;
  for (int64_t k = 0; k < v.nz(); ++k)
    for (int64_t j = 0; j < v.ny(); ++j)
      for (int64_t i = 0; i < v.nx(); ++i) {
        ASSERT_EQ(v.at(i, j, k, 0), 0.0f);
        const double r = ((v.T_ras_from_voxel * Eigen::Vector4d(i, j, k, 1)).head<3>() - kCentre).norm();
        const bool in = v.at(i, j, k, 1) == 3.0f;
        set += in;
        if ((r < kRadius - 2e-4 && !in) || (r > kRadius + 1e-5 && in)) ++wrong;
      }
  EXPECT_EQ(set, n);
  EXPECT_EQ(wrong, 0);
  // data_io's iso-surface of the label map: within a voxel of the sphere.
  IsoSurfaceOptions o;
  o.labels = {3};
  o.frame = 1;
  const Mesh back = ExtractIsoSurface(v, o);
  ASSERT_GT(back.V.rows(), 100);
  double worst = 0;
  for (Eigen::Index p = 0; p < back.V.rows(); ++p)
    worst = std::max(worst, std::abs((back.V.row(p).transpose() - kCentre).norm() - kRadius));
  EXPECT_LT(worst, 3e-3) << "largest voxel edge 3 mm";
}

INSTANTIATE_TEST_SUITE_P(DirectAndMirrored, Voxelize, ::testing::Bool());

TEST(VoxelizeMesh, LaterMeshesPaintOverEarlierOnesAndMillimetreMeshesAreConverted) {
  Volume v = Grid({30, 30, 30}, Eigen::Vector3d(4e-3, 4e-3, 4e-3), false);
  const int64_t big = VoxelizeMesh(Icosphere(3, Eigen::Vector3d::Zero(), 0.04), 1.0f, &v);
  Mesh small = Icosphere(3, Eigen::Vector3d::Zero(), 0.02);
  small.V *= 1e3;
  small.unit = LengthUnit::kMillimetre;
  const int64_t inner = VoxelizeMesh(small, 2.0f, &v);
  int64_t ones = 0, twos = 0;
  for (int64_t q = 0; q < v.VoxelsPerFrame(); ++q) ones += v.data[q] == 1.0f, twos += v.data[q] == 2.0f;
  EXPECT_EQ(twos, inner);
  EXPECT_EQ(ones, big - inner);
  EXPECT_NEAR(inner / static_cast<double>(big), 1.0 / 8.0, 0.03);
  // Entirely outside the grid: nothing set.
  EXPECT_EQ(VoxelizeMesh(Icosphere(1, Eigen::Vector3d(1, 1, 1), 0.01), 5.0f, &v), 0);
}

TEST(VoxelizeMesh, BadInputNamesTheProblem) {
  Volume v = Grid({8, 8, 8}, Eigen::Vector3d(1e-3, 1e-3, 1e-3), false);
  Mesh m = Icosphere(0, Eigen::Vector3d::Zero(), 0.003);
  EXPECT_THROW(VoxelizeMesh(m, 1.0f, &v, 2, "x"), IoError);  // frame out of range
  Mesh bad = m;
  bad.F(0, 1) = 99;
  try {
    VoxelizeMesh(bad, 1.0f, &v, 0, "bad");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("bad: mesh: a triangle's vertex index is out of range"),
              std::string::npos)
        << e.what();
  }
  Mesh empty;
  EXPECT_THROW(VoxelizeMesh(empty, 1.0f, &v, 0, "empty"), IoError);
  Volume singular = v;
  singular.T_ras_from_voxel.col(2).setZero();
  EXPECT_THROW(VoxelizeMesh(m, 1.0f, &singular, 0, "singular"), IoError);
}

}  // namespace
}  // namespace respira::data_io
