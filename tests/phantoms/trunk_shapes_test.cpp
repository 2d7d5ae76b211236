// The trunk's geometry generators (sim/trunk_shapes.h): closed, oriented
// surfaces where promised, the documented positions, and determinism.
#include "respira/phantoms/trunk_shapes.h"

#include "respira/phantoms/trunk.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace {

using respira::sim::MatrixX3i;

TEST(TrunkShapes, BoxTubeIsClosedOrientedWithTheBoxVolume) {
  Eigen::MatrixX3d path(3, 3);
  path << 0, 0, 0, 0.05, 0, 0, 0.1, 0, 0;  // straight, 0.1 m long
  Eigen::MatrixX3d V;
  MatrixX3i F;
  respira::phantoms::MakeBoxTube(path, 0.02, 0.01, &V, &F);
  EXPECT_EQ(V.rows(), 12);
  EXPECT_EQ(F.rows(), 8 * 2 + 4);
  const auto topo = respira::sim::AnalyzeSurface(F, static_cast<int>(V.rows()));
  EXPECT_EQ(topo.boundary_edges, 0);
  EXPECT_EQ(topo.non_manifold_edges, 0);
  EXPECT_TRUE(topo.oriented);
  EXPECT_NEAR(respira::sim::MeshVolume(V, F), 0.1 * 0.02 * 0.01, 1e-15);  // positive: outward
}

TEST(TrunkShapes, RibCentreLineRunsFromSpineToSternumSlopingDown) {
  const double A = 0.15, B = 0.1, z0 = 0.2, drop = 0.06, gap = std::asin(0.03 / A);
  const Eigen::MatrixX3d P = respira::phantoms::RibCentreLine(A, B, z0, drop, gap, -1, 0.01);
  ASSERT_GE(P.rows(), 3);
  EXPECT_NEAR(P(0, 0), -0.03, 1e-12);  // posterior end, left side, next to the spine
  EXPECT_NEAR(P(0, 1), -B * std::cos(gap), 1e-12);
  EXPECT_NEAR(P(0, 2), z0, 1e-12);
  const int n = static_cast<int>(P.rows()) - 1;
  EXPECT_NEAR(P(n, 0), -0.03, 1e-9);  // anterior end
  EXPECT_NEAR(P(n, 1), B * std::cos(gap), 1e-9);
  EXPECT_NEAR(P(n, 2), z0 - drop, 1e-9);
  for (int k = 0; k < n; ++k) {
    const double seg = (P.row(k + 1) - P.row(k)).norm();
    EXPECT_LT(seg, 0.0105);
    EXPECT_GT(seg, 0.0085);
    EXPECT_LE(P(k + 1, 2), P(k, 2) + 1e-15);
  }
}

TEST(TrunkShapes, DomeAndAbdomenCloseOneSurfaceSharingTheRim) {
  Eigen::MatrixX3d V;
  MatrixX3i Fd, Fa;
  respira::phantoms::MakeDomeAbdomen(0.02, 0.14, 0.09, 0.0, 0.07, 0.27, &V, &Fd, &Fa);
  MatrixX3i F(Fd.rows() + Fa.rows(), 3);
  F << Fd, Fa;
  const auto topo = respira::sim::AnalyzeSurface(F, static_cast<int>(V.rows()));
  EXPECT_EQ(topo.boundary_edges, 0);
  EXPECT_EQ(topo.non_manifold_edges, 0);
  EXPECT_TRUE(topo.oriented);
  // Volume of the two half ellipsoids: 2/3 pi a b (h + d).
  EXPECT_NEAR(respira::sim::MeshVolume(V, F) / (2.0 / 3 * M_PI * 0.14 * 0.09 * (0.07 + 0.27)), 1.0, 0.02);
  EXPECT_NEAR(V.col(2).maxCoeff(), 0.07, 1e-12);
  EXPECT_NEAR(V.col(2).minCoeff(), -0.27, 1e-12);
  // The dome's rim is its boundary, and the abdomen has the same boundary.
  Eigen::MatrixX3d Vd, Va;
  MatrixX3i Fd2, Fa2;
  std::vector<int> od, oa;
  respira::phantoms::ExtractSubmesh(V, Fd, &Vd, &Fd2, &od);
  respira::phantoms::ExtractSubmesh(V, Fa, &Va, &Fa2, &oa);
  std::vector<int> rim_d, rim_a;
  for (int v : respira::phantoms::BoundaryVertices(Fd2, static_cast<int>(Vd.rows()))) rim_d.push_back(od[v]);
  for (int v : respira::phantoms::BoundaryVertices(Fa2, static_cast<int>(Va.rows()))) rim_a.push_back(oa[v]);
  EXPECT_FALSE(rim_d.empty());
  EXPECT_EQ(rim_d, rim_a);
  EXPECT_EQ(Vd.rows() + Va.rows() - static_cast<int>(rim_d.size()), V.rows());
  for (int v : rim_d) EXPECT_NEAR(V(v, 2), 0.0, 1e-15);  // the rim is the equator ring, z = z_rim
  // Mean edge near the request on both parts (the mapped icosphere this
  // replaced had a 3.9 mm dome and a 6.7 mm abdomen for 10 mm).
  EXPECT_NEAR(respira::phantoms::MeanEdgeLength(Vd, Fd2) / 0.02, 1.0, 0.1);
  EXPECT_NEAR(respira::phantoms::MeanEdgeLength(Va, Fa2) / 0.02, 1.0, 0.1);
}

// Triangle quality of a ring mesh: the smallest angle (rad) of all faces.
double SmallestAngle(const Eigen::MatrixX3d& V, const MatrixX3i& F) {
  double smallest = M_PI;
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d a = V.row(F(f, k)), b = V.row(F(f, (k + 1) % 3)), c = V.row(F(f, (k + 2) % 3));
      smallest = std::min(smallest, std::acos(std::clamp((b - a).normalized().dot((c - a).normalized()), -1.0, 1.0)));
    }
  return smallest;
}

TEST(TrunkShapes, MappedSphereRingsMeshTheUnitSphereEvenly) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  std::vector<double> t;
  const auto identity = [](const Eigen::Vector3d& u) { return u; };
  respira::phantoms::MakeMappedSphereRings(identity, 0.1, &V, &F, &t);
  const auto topo = respira::sim::AnalyzeSurface(F, static_cast<int>(V.rows()));
  EXPECT_TRUE(topo.closed);
  EXPECT_TRUE(topo.oriented);
  EXPECT_EQ(topo.degenerate_triangles, 0);
  // Inscribed polyhedron of a unit sphere with 0.1 edges: volume just below
  // 4/3 pi (chord error ~ edge^2 / 8 relative per face).
  EXPECT_LT(respira::sim::MeshVolume(V, F), 4.0 / 3 * M_PI);
  EXPECT_GT(respira::sim::MeshVolume(V, F), 0.98 * 4.0 / 3 * M_PI);
  EXPECT_NEAR(respira::phantoms::MeanEdgeLength(V, F) / 0.1, 1.0, 0.08);
  // No sliver anywhere (the worst angles are at the zips of rings whose counts differ).
  EXPECT_GT(SmallestAngle(V, F), 20.0 * M_PI / 180);  // measured 24.8 degrees
  ASSERT_EQ(t.size(), static_cast<size_t>(V.rows()));
  for (int i = 0; i < V.rows(); ++i) {
    EXPECT_NEAR(V.row(i).norm(), 1.0, 1e-12);
    EXPECT_NEAR(std::acos(std::clamp(V(i, 2), -1.0, 1.0)), t[i], 1e-7);
  }
  // One ring on the equator.
  int equator = 0;
  for (double ti : t) equator += std::abs(ti - M_PI / 2) < 1e-15;
  EXPECT_NEAR(equator, 2 * M_PI / 0.1, 1.0);
}

TEST(TrunkShapes, CageSemiAxesInterpolatesBetweenRibs) {
  respira::phantoms::RibCage cage{{0.10, 0.14}, {0.07, 0.11}, {0.2, 0.1}, 0.06};
  double A, B;
  respira::phantoms::CageSemiAxes(cage, -M_PI / 2, 0.15, &A, &B);  // posterior, halfway
  EXPECT_NEAR(A, 0.12, 1e-12);
  EXPECT_NEAR(B, 0.09, 1e-12);
  respira::phantoms::CageSemiAxes(cage, M_PI / 2, 0.15 - 0.06, &A, &B);  // anterior: 0.06 lower
  EXPECT_NEAR(A, 0.12, 1e-12);
  respira::phantoms::CageSemiAxes(cage, 0.0, 1.0, &A, &B);  // above the top rib
  EXPECT_EQ(A, 0.10);
  respira::phantoms::CageSemiAxes(cage, 0.0, -1.0, &A, &B);  // below the lowest
  EXPECT_EQ(B, 0.11);
}

// The lungs: closed, outward, above the dome raised by the gap; their foot
// reaches the footprint (normalised radius) and no farther: with 0.75 the
// dome's lateral part is left free (the costophrenic recess).
TEST(TrunkShapes, LungsAreClosedAboveTheDomeAndSkinIsOpenAtTheNeckOnly) {
  respira::phantoms::RibCage cage{{0.10, 0.14}, {0.07, 0.11}, {0.3, 0.036}, 0.06};
  for (const auto& [inset_m, footprint] : {std::pair<double, double>{0.012, 1.0}, {0.03, 0.75}}) {
    Eigen::MatrixX3d V;
    MatrixX3i F;
    respira::phantoms::MakeLungSurface(0.02, 0.12, 0.08, 0.0, 0.005, 0.07, 0.02, 0.19, cage, inset_m, footprint, &V,
                                       &F);
    const auto topo = respira::sim::AnalyzeSurface(F, static_cast<int>(V.rows()));
    EXPECT_EQ(topo.boundary_edges, 0);
    EXPECT_TRUE(topo.oriented);
    EXPECT_GT(respira::sim::MeshVolume(V, F), 0.0);
    double widest = 0;
    for (int i = 0; i < V.rows(); ++i) {  // above the dome raised by the gap
      const double r2 = std::pow(V(i, 0) / 0.12, 2) + std::pow(V(i, 1) / 0.08, 2);
      widest = std::max(widest, std::sqrt(r2));
      EXPECT_GE(V(i, 2), 0.005 + 0.07 * std::sqrt(std::max(0.0, 1 - r2)) - 1e-12);
    }
    EXPECT_NEAR(widest, footprint, 1e-9);  // the foot's equator ring
  }
  Eigen::MatrixX3d Vs;
  MatrixX3i Fs;
  respira::phantoms::MakeSkinSurface(0.12, 0.08, 0.0, 0.27, 0.3, 0.03, cage, 0.01, 0.02, &Vs, &Fs);
  const auto st = respira::sim::AnalyzeSurface(Fs, static_cast<int>(Vs.rows()));
  EXPECT_EQ(st.non_manifold_edges, 0);
  EXPECT_TRUE(st.oriented);
  EXPECT_GT(st.boundary_edges, 0);
  for (int v : respira::phantoms::BoundaryVertices(Fs, static_cast<int>(Vs.rows()))) EXPECT_NEAR(Vs(v, 2), 0.3, 1e-12);
  EXPECT_NEAR(Vs.col(2).minCoeff(), -0.28, 1e-12);
  // Outward: the bottom pole's fan faces point down.
  const Eigen::Vector3d a = Vs.row(Fs(0, 0)), b = Vs.row(Fs(0, 1)), c = Vs.row(Fs(0, 2));
  EXPECT_LT(((b - a).cross(c - a)).z(), 0.0);
}

TEST(TrunkShapes, MeanEdgeAndDeterminism) {
  Eigen::MatrixX3d V1, V2;
  MatrixX3i Fd1, Fa1, Fd2, Fa2;
  respira::phantoms::MakeDomeAbdomen(0.03, 0.14, 0.09, 0.0, 0.07, 0.27, &V1, &Fd1, &Fa1);
  respira::phantoms::MakeDomeAbdomen(0.03, 0.14, 0.09, 0.0, 0.07, 0.27, &V2, &Fd2, &Fa2);
  EXPECT_EQ(V1, V2);
  EXPECT_EQ(Fd1, Fd2);
  Eigen::MatrixX3d V(3, 3);
  V << 0, 0, 0, 3, 0, 0, 0, 4, 0;
  MatrixX3i F(1, 3);
  F << 0, 1, 2;
  EXPECT_NEAR(respira::phantoms::MeanEdgeLength(V, F), 4.0, 1e-12);  // (3 + 4 + 5) / 3
}


// Issue 12 item 5: the left ribs are the right ribs' mirror images, triangles
// included (each quad was split along the other diagonal before, and the
// volumes differed by 2.2%), and every rib is outward (positive volume).
TEST(TrunkShapes, LeftRibsAreExactMirrorImagesOfTheRightRibs) {
  respira::phantoms::TrunkOptions options;
  options.mean_edge_m = 0.02;
  const respira::phantoms::TrunkPhantom trunk = respira::phantoms::MakeTrunkPhantom(options);
  const std::vector<std::string>& ribs = trunk.anatomy.ribs;
  ASSERT_EQ(ribs.size(), 2u * static_cast<size_t>(options.ribs));
  for (size_t r = 0; r + 1 < ribs.size(); r += 2) {
    ASSERT_EQ(ribs[r][4], 'R');
    ASSERT_EQ(ribs[r + 1][4], 'L');
    const respira::data_io::Mesh& right = trunk.scene.Mesh(ribs[r]);
    const respira::data_io::Mesh& left = trunk.scene.Mesh(ribs[r + 1]);
    const double vr = respira::sim::MeshVolume(right.V, right.F), vl = respira::sim::MeshVolume(left.V, left.F);
    // A 12 x 8 mm section over at least 0.1 m of arc.
    EXPECT_GT(vr, 0.012 * 0.008 * 0.1) << ribs[r];
    EXPECT_GT(vl, 0.012 * 0.008 * 0.1) << ribs[r + 1];
    EXPECT_NEAR(vl / vr, 1.0, 1e-9) << ribs[r + 1] << " against " << ribs[r];
    const auto topo = respira::sim::AnalyzeSurface(left.F, static_cast<int>(left.V.rows()));
    EXPECT_EQ(topo.boundary_edges, 0);
    EXPECT_TRUE(topo.oriented);
  }
}

TEST(TrunkShapes, MirroredTrianglesReverseTheWindingOnTheMirroredVertices) {
  Eigen::MatrixX3d path(3, 3);
  path << 0.02, 0, 0, 0.05, 0.01, 0, 0.07, 0.04, 0.01;  // bent: non-planar quads
  Eigen::MatrixX3d V, W;
  MatrixX3i F, G;
  respira::phantoms::MakeBoxTube(path, 0.02, 0.01, &V, &F);
  Eigen::MatrixX3d mirror_path = path;
  mirror_path.col(0) *= -1;
  respira::phantoms::MakeBoxTube(mirror_path, 0.02, 0.01, &W, &G);
  const MatrixX3i M = respira::phantoms::MirroredTriangles(W, V, F);
  EXPECT_NEAR(respira::sim::MeshVolume(W, M), respira::sim::MeshVolume(V, F), 1e-18);
  EXPECT_GT(respira::sim::MeshVolume(W, M), 0.0);
  EXPECT_THROW(respira::phantoms::MirroredTriangles(V, V, F), std::invalid_argument);  // not a mirror
}

}  // namespace
