// MakeEvansFungCell against the Evans & Fung (1972) profile integrated
// numerically here, with the published constants written independently in
// micrometres (C0 = 0.81, C2 = 7.83, C4 = -4.39 um at D = 7.82 um).
#include "respira/phantoms/rbc_shapes.h"

#include <gtest/gtest.h>

#include <cmath>

namespace respira::phantoms {
using namespace respira::sim;
namespace {

constexpr double kD_um = 7.82;

// Full thickness (um) at x = 2 rho / D, Evans & Fung's equation as published.
double ThicknessUm(double x) { return std::sqrt(std::max(0.0, 1 - x * x)) * (0.81 + 7.83 * x * x - 4.39 * x * x * x * x); }

// Volume (um^3) and area (um^2) of the solid of revolution, integrated along
// x = sin(t), t in [0, pi/2] (the substitution removes the infinite slope at
// the rim), composite trapezoid / polygonal arc length with n panels.
void AnalyticVolumeArea(int n, double* volume_um3, double* area_um2) {
  const double R = kD_um / 2;
  double vol = 0, area = 0;
  for (int i = 0; i < n; ++i) {
    const double t0 = M_PI / 2 * i / n, t1 = M_PI / 2 * (i + 1) / n;
    const double r0 = R * std::sin(t0), r1 = R * std::sin(t1);
    const double h0 = ThicknessUm(std::sin(t0)) / 2, h1 = ThicknessUm(std::sin(t1)) / 2;
    vol += 2 * M_PI * 0.5 * (r0 * 2 * h0 + r1 * 2 * h1) * (r1 - r0);
    area += 2 * 2 * M_PI * 0.5 * (r0 + r1) * std::hypot(r1 - r0, h1 - h0);
  }
  *volume_um3 = vol;
  *area_um2 = area;
}

TEST(EvansFungCell, AnalyticProfileMatchesPublishedVolumeAndArea) {
  double v, a;
  AnalyticVolumeArea(100000, &v, &a);
  // Evans & Fung report a mean volume of 94 um^3 and area of 135 um^2.
  EXPECT_NEAR(v, 94.0, 1.0);
  EXPECT_NEAR(a, 135.0, 2.0);
  // The library's profile is the same function.
  for (double x : {0.0, 0.3, 0.7, 0.95})
    EXPECT_NEAR(2 * EvansFungHalfThickness(x * kD_um / 2 * 1e-6, kD_um * 1e-6), ThicknessUm(x) * 1e-6, 1e-15);
  EXPECT_EQ(EvansFungHalfThickness(kD_um / 2 * 1e-6, kD_um * 1e-6), 0.0);
}

TEST(EvansFungCell, ClosedOrientedWithDiameterVolumeAreaThickness) {
  double v_exact, a_exact;
  AnalyticVolumeArea(100000, &v_exact, &a_exact);
  double previous_volume_error = 1e9;
  for (int level : {3, 4, 5}) {
    SCOPED_TRACE(level);
    Eigen::MatrixX3d V;
    MatrixX3i F;
    MakeEvansFungCell(level, kD_um * 1e-6, &V, &F);
    ASSERT_EQ(V.rows(), 10 * (1 << (2 * level)) + 2);
    const SurfaceTopology topo = AnalyzeSurface(F, static_cast<int>(V.rows()));
    EXPECT_TRUE(topo.closed);
    EXPECT_TRUE(topo.oriented);
    EXPECT_TRUE(topo.edge_manifold);
    EXPECT_EQ(topo.degenerate_triangles, 0);

    // Diameter: largest distance to the axis, reached on the x and y axes.
    const Eigen::VectorXd rho = V.leftCols<2>().rowwise().norm();
    EXPECT_NEAR(rho.maxCoeff(), kD_um / 2 * 1e-6, 1e-15);
    EXPECT_NEAR(V.col(0).maxCoeff() - V.col(0).minCoeff(), kD_um * 1e-6, 1e-15);
    EXPECT_NEAR(V.col(1).maxCoeff() - V.col(1).minCoeff(), kD_um * 1e-6, 1e-15);

    // Volume positive (outward orientation) and within a few % of the
    // analytic value; the error shrinks with refinement.
    const double vol_um3 = MeshVolume(V, F) * 1e18;
    const double area_um2 = MeshArea(V, F) * 1e12;
    EXPECT_NEAR(vol_um3, v_exact, 0.03 * v_exact);
    EXPECT_NEAR(area_um2, a_exact, 0.03 * a_exact);
    const double volume_error = std::abs(vol_um3 - v_exact);
    EXPECT_LT(volume_error, previous_volume_error);
    previous_volume_error = volume_error;

    // Thickness: at the centre (the poles are nodes) and the maximum over
    // the nodes (the rim of the dimple, ~2.57 um at x ~ 0.70).
    double top = 0, bottom = 0;
    for (Eigen::Index i = 0; i < V.rows(); ++i)
      if (rho(i) < 1e-12) (V(i, 2) > 0 ? top : bottom) = V(i, 2);
    EXPECT_NEAR((top - bottom) * 1e6, 0.81, 0.01);
    const double max_thickness_um = 2 * V.col(2).maxCoeff() * 1e6;
    EXPECT_GT(max_thickness_um, 2.4);
    EXPECT_LT(max_thickness_um, 2.6);
    // Biconcave: the centre is thinner than the rim by a factor of ~3.
    EXPECT_LT(top - bottom, 0.4 * 2 * V.col(2).maxCoeff());
  }
}

}  // namespace
}  // namespace respira::phantoms
