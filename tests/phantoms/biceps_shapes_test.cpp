// The biceps example's rest shapes: the spindle is a closed, oriented,
// outward surface with the documented vertex layout, flat end caps and the
// volume of its profile; AppendMesh keeps both components.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "respira/phantoms/biceps_shapes.h"
#include "respira/phantoms/trunk_shapes.h"

namespace {

using respira::sim::AnalyzeSurface;
using respira::phantoms::AppendMesh;
using respira::phantoms::MakeSpindle;
using respira::sim::MatrixX3i;
using respira::sim::MeshVolume;

TEST(BicepsShapes, SpindleIsClosedOrientedOutwardWithTheDocumentedLayout) {
  const Eigen::Vector3d P(0.0, 0.045, 0.31), D(0.0, 0.024, -0.035);
  Eigen::MatrixX3d V;
  MatrixX3i F;
  std::vector<int> cap_p, cap_d;
  const int nr = 21, na = 12;
  MakeSpindle(P, D, 0.005, 0.018, nr, na, &V, &F, &cap_p, &cap_d);
  ASSERT_EQ(V.rows(), nr * na + 2);
  ASSERT_EQ(F.rows(), 2 * na * (nr - 1) + 2 * na);
  const auto topo = AnalyzeSurface(F, static_cast<int>(V.rows()));
  EXPECT_TRUE(topo.closed);
  EXPECT_TRUE(topo.edge_manifold);
  EXPECT_TRUE(topo.oriented);
  EXPECT_EQ(topo.degenerate_triangles, 0);
  EXPECT_GT(MeshVolume(V, F), 0.0);  // outward
  // Centres on the axis ends; caps flat, in the planes through P and D
  // perpendicular to the axis, at the end radius.
  EXPECT_NEAR((V.row(nr * na).transpose() - P).norm(), 0.0, 1e-15);
  EXPECT_NEAR((V.row(nr * na + 1).transpose() - D).norm(), 0.0, 1e-15);
  const Eigen::Vector3d t = (D - P).normalized();
  ASSERT_EQ(cap_p.size(), static_cast<size_t>(na + 1));
  ASSERT_EQ(cap_d.size(), static_cast<size_t>(na + 1));
  for (int j = 0; j < na; ++j) {
    const Eigen::Vector3d p = V.row(cap_p[j]).transpose() - P, d = V.row(cap_d[j]).transpose() - D;
    EXPECT_NEAR(p.dot(t), 0.0, 1e-15);
    EXPECT_NEAR(d.dot(t), 0.0, 1e-15);
    EXPECT_NEAR(p.norm(), 0.005, 1e-15);
    EXPECT_NEAR(d.norm(), 0.005, 1e-15);
  }
  EXPECT_EQ(cap_p.back(), nr * na);
  EXPECT_EQ(cap_d.back(), nr * na + 1);
  // The belly ring (s = 1/2) has the belly radius.
  const int mid = (nr - 1) / 2;
  const Eigen::Vector3d c = 0.5 * (P + D);
  for (int j = 0; j < na; ++j) EXPECT_NEAR((V.row(mid * na + j).transpose() - c).norm(), 0.018, 1e-15);
}

TEST(BicepsShapes, SpindleVolumeMatchesItsProfile) {
  // Exact volume of the polygonal profile: L * integral over s of the
  // inscribed n-gon area (n/2) sin(2 pi / n) r(s)^2, r = re + (rb - re) sin(pi s):
  //   integral r^2 ds = re^2 + 4 re (rb - re) / pi + (rb - re)^2 / 2.
  // The triangulated surface (ruled between rings) differs from it by O(ds^2).
  const double re = 0.004, rb = 0.02, L = 0.3;
  const int na = 24;
  const double i2 = re * re + 4.0 * re * (rb - re) / M_PI + 0.5 * (rb - re) * (rb - re);
  const double expected = L * 0.5 * na * std::sin(2.0 * M_PI / na) * i2;
  double prev_err = 1.0;
  for (int nr : {11, 41, 161}) {
    Eigen::MatrixX3d V;
    MatrixX3i F;
    MakeSpindle(Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0.1 + L, 0, 0), re, rb, nr, na, &V, &F);
    const double err = std::abs(MeshVolume(V, F) / expected - 1.0);
    EXPECT_LT(err, prev_err) << nr;  // converges
    prev_err = err;
  }
  EXPECT_LT(prev_err, 1e-4);
}

TEST(BicepsShapes, SpindleRejectsBadArguments) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  const Eigen::Vector3d P(0, 0, 0), D(0, 0, 0.2);
  EXPECT_THROW(MakeSpindle(P, D, 0.005, 0.02, 2, 8, &V, &F), std::invalid_argument);
  EXPECT_THROW(MakeSpindle(P, D, 0.005, 0.02, 5, 2, &V, &F), std::invalid_argument);
  EXPECT_THROW(MakeSpindle(P, P, 0.005, 0.02, 5, 8, &V, &F), std::invalid_argument);
  EXPECT_THROW(MakeSpindle(P, D, 0.03, 0.02, 5, 8, &V, &F), std::invalid_argument);
  EXPECT_THROW(MakeSpindle(P, D, 0.0, 0.02, 5, 8, &V, &F), std::invalid_argument);
  EXPECT_THROW(MakeSpindle(P, D, 0.005, NAN, 5, 8, &V, &F), std::invalid_argument);
}

TEST(BicepsShapes, AppendMeshKeepsBothClosedComponents) {
  Eigen::MatrixX3d V, V2;
  MatrixX3i F, F2;
  Eigen::MatrixX3d path(2, 3);
  path << 0, 0, 0, 0, 0, -0.2;
  respira::phantoms::MakeBoxTube(path, 0.04, 0.02, &V, &F);
  path << 0, 0.03, -0.02, 0, 0.03, -0.01;
  respira::phantoms::MakeBoxTube(path, 0.01, 0.01, &V2, &F2);
  const double v1 = MeshVolume(V, F), v2 = MeshVolume(V2, F2);
  const Eigen::Index n1 = V.rows();
  AppendMesh(V2, F2, &V, &F);
  EXPECT_EQ(V.rows(), n1 + V2.rows());
  EXPECT_EQ(F.rows(), 12 + 12);
  EXPECT_EQ(V.row(n1), V2.row(0));
  const auto topo = AnalyzeSurface(F, static_cast<int>(V.rows()));
  EXPECT_TRUE(topo.closed);
  EXPECT_TRUE(topo.oriented);
  EXPECT_NEAR(MeshVolume(V, F), v1 + v2, 1e-18);
  EXPECT_NEAR(v1, 0.04 * 0.02 * 0.2, 1e-15);
}

}  // namespace
