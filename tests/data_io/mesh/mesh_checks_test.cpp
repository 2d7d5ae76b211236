#include "respira/data_io/mesh_checks.h"

#include <cmath>

#include <gtest/gtest.h>

#include "data_io/mesh/test_meshes.h"

namespace respira::data_io {
namespace {

using testing::ExpectIoError;

TEST(MeshChecks, ClosedCube) {
  const MeshReport r = CheckMesh(testing::UnitCube());
  EXPECT_EQ(r.vertices, 8);
  EXPECT_EQ(r.triangles, 12);
  EXPECT_EQ(r.edges, 18);
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(r.manifold);
  EXPECT_TRUE(r.oriented);
  EXPECT_EQ(r.boundary_edges, 0);
  EXPECT_EQ(r.boundary_loops, 0);
  EXPECT_EQ(r.degenerate_triangles, 0);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.euler_characteristic, 2);
  EXPECT_NEAR(r.volume_m3, 1.0, 1e-14);
  EXPECT_NEAR(r.area_m2, 6.0, 1e-14);
  // 12 unit edges and 6 face diagonals of sqrt 2.
  EXPECT_NEAR(r.mean_edge_length_m, (12.0 + 6.0 * std::sqrt(2.0)) / 18.0, 1e-14);
  EXPECT_DOUBLE_EQ(r.min_edge_length_m, 1.0);
  EXPECT_NO_THROW(RequireClosedManifold(testing::UnitCube(), "cube"));
}

TEST(MeshChecks, MillimetresReportedInSI) {
  Mesh m = testing::UnitCube();
  m.V *= 10.0;  // a 10 mm cube
  m.unit = LengthUnit::kMillimetre;
  const MeshReport r = CheckMesh(m);
  EXPECT_NEAR(r.volume_m3, 1e-6, 1e-20);
  EXPECT_NEAR(r.area_m2, 6e-4, 1e-18);
  EXPECT_NEAR(r.min_edge_length_m, 0.01, 1e-16);
}

TEST(MeshChecks, InwardCubeHasNegativeVolume) {
  Mesh m = testing::UnitCube();
  m.F.col(1).swap(m.F.col(2));
  const MeshReport r = CheckMesh(m);
  EXPECT_TRUE(r.oriented);  // consistently, but inward
  EXPECT_NEAR(r.volume_m3, -1.0, 1e-14);
}

TEST(MeshChecks, IcosahedronAndTetrahedron) {
  const MeshReport ri = CheckMesh(testing::Icosahedron());
  EXPECT_EQ(ri.triangles, 20);
  EXPECT_EQ(ri.edges, 30);
  EXPECT_EQ(ri.euler_characteristic, 2);
  EXPECT_TRUE(ri.closed && ri.manifold && ri.oriented);
  EXPECT_NEAR(ri.volume_m3, testing::IcosahedronVolume(), 1e-12);
  EXPECT_NEAR(ri.area_m2, testing::IcosahedronArea(), 1e-12);
  EXPECT_NEAR(ri.mean_edge_length_m, 2.0, 1e-14);

  const MeshReport rt = CheckMesh(testing::Tetrahedron());
  EXPECT_NEAR(rt.volume_m3, 8.0 / 3.0, 1e-14);
  EXPECT_NEAR(rt.area_m2, 8.0 * std::sqrt(3.0), 1e-13);
  EXPECT_NEAR(rt.min_edge_length_m, 2.0 * std::sqrt(2.0), 1e-14);
}

TEST(MeshChecks, OpenDome) {
  // A square pyramid without its base: 4 triangles round an apex.
  Mesh m;
  m.V.resize(5, 3);
  m.V << 0, 0, 1, 1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1, 0;
  m.F.resize(4, 3);
  m.F << 0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 1;
  const MeshReport r = CheckMesh(m);
  EXPECT_FALSE(r.closed);
  EXPECT_TRUE(r.manifold);
  EXPECT_TRUE(r.oriented);
  EXPECT_EQ(r.edges, 8);
  EXPECT_EQ(r.boundary_edges, 4);
  EXPECT_EQ(r.boundary_loops, 1);
  EXPECT_EQ(r.euler_characteristic, 1);  // a disc
  EXPECT_TRUE(std::isnan(r.volume_m3));
  EXPECT_NEAR(r.area_m2, 4 * 0.5 * std::sqrt(3.0), 1e-14);  // each face: |(1,0,-1)x(0,1,-1)|/2
  ExpectIoError([&] { RequireClosedManifold(m, "dome.ply"); },
                {"dome.ply", "open", "4 boundary edges", "1 loops"});
}

TEST(MeshChecks, IcosahedronWithACapRemovedHasOneUnusedVertexAndOneLoop) {
  Mesh ico = testing::Icosahedron();
  Mesh m = ico;
  int keep = 0;
  for (int f = 0; f < 20; ++f)
    if (ico.F(f, 0) != 0 && ico.F(f, 1) != 0 && ico.F(f, 2) != 0) m.F.row(keep++) = ico.F.row(f);
  m.F.conservativeResize(keep, 3);
  const MeshReport r = CheckMesh(m);
  EXPECT_EQ(r.triangles, 15);
  EXPECT_EQ(r.unreferenced_vertices, 1);
  EXPECT_EQ(r.boundary_edges, 5);
  EXPECT_EQ(r.boundary_loops, 1);
  EXPECT_EQ(r.euler_characteristic, 1);
}

TEST(MeshChecks, ThreeTrianglesOnOneEdgeAreNotManifold) {
  Mesh m;
  m.V.resize(5, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1;
  m.F.resize(3, 3);
  m.F << 0, 1, 2, 1, 0, 3, 0, 1, 4;
  const MeshReport r = CheckMesh(m);
  EXPECT_FALSE(r.manifold);
  EXPECT_EQ(r.nonmanifold_edges, 1);
  EXPECT_EQ(r.example_nonmanifold_edge[0], 0);
  EXPECT_EQ(r.example_nonmanifold_edge[1], 1);
  EXPECT_FALSE(r.oriented);  // 0->1 is used twice
  EXPECT_EQ(r.edges, 7);
  ExpectIoError([&] { RequireClosedManifold(m, "fin.obj"); }, {"fin.obj", "non-manifold edges", "edge 0-1"});
}

TEST(MeshChecks, BowTieVertexIsNotManifold) {
  // Two tetrahedra sharing only vertex 0: closed, every edge in two faces,
  // but the link of vertex 0 is two fans.
  Mesh t = testing::Tetrahedron();
  Mesh m;
  m.V.resize(7, 3);
  m.V.topRows(4) = t.V;
  for (int i = 1; i < 4; ++i) m.V.row(3 + i) = 2.0 * t.V.row(0) - t.V.row(i);  // point reflection through vertex 0
  m.F.resize(8, 3);
  m.F.topRows(4) = t.F;
  for (int f = 0; f < 4; ++f)
    for (int k = 0; k < 3; ++k) m.F(4 + f, k) = t.F(f, k) == 0 ? 0 : t.F(f, k) + 3;
  const MeshReport r = CheckMesh(m);
  EXPECT_TRUE(r.closed);
  EXPECT_EQ(r.nonmanifold_edges, 0);
  EXPECT_EQ(r.nonmanifold_vertices, 1);
  EXPECT_EQ(r.example_nonmanifold_vertex, 0);
  EXPECT_FALSE(r.manifold);
  EXPECT_TRUE(r.oriented);
  EXPECT_EQ(r.components, 1);
  ExpectIoError([&] { RequireClosedManifold(m, "bowtie.stl"); }, {"non-manifold vertices", "vertex 0"});
}

TEST(MeshChecks, FlippedFaceIsNotConsistentlyOriented) {
  Mesh m = testing::UnitCube();
  std::swap(m.F(4, 1), m.F(4, 2));
  const MeshReport r = CheckMesh(m);
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(r.manifold);
  EXPECT_FALSE(r.oriented);
  EXPECT_EQ(r.misoriented_edges, 3);
  ExpectIoError([&] { RequireClosedManifold(m, "cube.off"); },
                {"cube.off", "not consistently oriented", "3 edges"});
}

TEST(MeshChecks, DegenerateTriangles) {
  Mesh m = testing::UnitCube();
  m.V.conservativeResize(9, 3);
  m.V.row(8) << 0.5, 0, 0;  // on the edge 0-1
  m.F.conservativeResize(14, 3);
  m.F.row(12) << 0, 8, 1;  // collinear: zero area
  m.F.row(13) << 2, 2, 3;  // repeated index
  const MeshReport r = CheckMesh(m);
  EXPECT_EQ(r.degenerate_triangles, 2);
  EXPECT_EQ(r.example_degenerate_triangle, 12);
  EXPECT_NEAR(r.area_m2, 6.0, 1e-14);
}

TEST(MeshChecks, EmptyMeshAndIndexOutOfRange) {
  const MeshReport r = CheckMesh(Mesh{});
  EXPECT_EQ(r.triangles, 0);
  EXPECT_FALSE(r.closed);
  ExpectIoError([] { RequireClosedManifold(Mesh{}, "empty.obj"); }, {"empty.obj", "no triangles"});
  Mesh bad = testing::Tetrahedron();
  bad.F(0, 0) = 4;
  ExpectIoError([&] { CheckMesh(bad); }, {"out of range"});
}

TEST(MeshChecks, SummaryNamesTheFacts) {
  const std::string s = CheckMesh(testing::UnitCube()).Summary();
  EXPECT_NE(s.find("8 vertices, 12 triangles, 18 edges"), std::string::npos) << s;
  EXPECT_NE(s.find("closed, manifold, consistently oriented"), std::string::npos) << s;
  EXPECT_NE(s.find("volume 1 m^3"), std::string::npos) << s;
  EXPECT_NE(s.find("Euler characteristic 2"), std::string::npos) << s;
  Mesh m = testing::UnitCube();
  std::swap(m.F(0, 1), m.F(0, 2));
  EXPECT_NE(CheckMesh(m).Summary().find("NOT consistently oriented"), std::string::npos);
}

}  // namespace
}  // namespace respira::data_io
