// Round trips through every in-memory format, and format selection.
#include <gtest/gtest.h>

#include "data_io/mesh/test_meshes.h"
#include "respira/data_io/mesh_checks.h"
#include "respira/data_io/mesh_io.h"

namespace respira::data_io {
namespace {

using testing::ExpectIoError;

// Sorted vertex rows: STL welds corners in order of appearance, so its
// vertex order differs from the input's; compare as sets.
std::vector<std::array<double, 3>> SortedRows(const Eigen::MatrixX3d& V) {
  std::vector<std::array<double, 3>> r;
  for (Eigen::Index i = 0; i < V.rows(); ++i) r.push_back({V(i, 0), V(i, 1), V(i, 2)});
  std::sort(r.begin(), r.end());
  return r;
}

TEST(MeshRoundTrip, ExactTextFormats) {
  for (const Mesh& in : {testing::Icosahedron(), testing::UnitCube(), testing::Tetrahedron()}) {
    for (MeshFormat f : {MeshFormat::kObj, MeshFormat::kOff, MeshFormat::kPlyAscii, MeshFormat::kVtkLegacy}) {
      // The file states its unit (m), which wins over the caller's (mm).
      const Mesh out = ParseMesh(SerializeMesh(in, f), f, "rt", LengthUnit::kMillimetre);
      EXPECT_EQ(out.V, in.V) << MeshFormatName(f);  // bit-exact: shortest round-trip decimals
      EXPECT_EQ(out.F, in.F) << MeshFormatName(f);
      EXPECT_EQ(out.unit, LengthUnit::kMetre) << MeshFormatName(f);
      EXPECT_TRUE(out.unit_declared) << MeshFormatName(f);
    }
  }
}

// Every format respira writes states the unit, and every reader takes it
// back: a mesh in mm read by a caller that assumes m is still in mm, so its
// volume in m^3 is right.
TEST(MeshUnits, EveryFormatStatesAndReadsItsUnit) {
  Mesh in = testing::Icosahedron();
  in.V *= 50.0;
  in.unit = LengthUnit::kMillimetre;
  const double volume_m3 = testing::IcosahedronVolume() * 50.0 * 50.0 * 50.0 * 1e-9;
  for (MeshFormat f : {MeshFormat::kObj, MeshFormat::kOff, MeshFormat::kStlAscii, MeshFormat::kStlBinary,
                       MeshFormat::kPlyAscii, MeshFormat::kPlyBinary, MeshFormat::kVtkLegacy}) {
    const Mesh out = ParseMesh(SerializeMesh(in, f), f, "u", LengthUnit::kMetre);
    EXPECT_EQ(out.unit, LengthUnit::kMillimetre) << MeshFormatName(f);
    EXPECT_TRUE(out.unit_declared) << MeshFormatName(f);
    EXPECT_NEAR(CheckMesh(out).volume_m3, volume_m3, 1e-6 * volume_m3) << MeshFormatName(f);
  }
}

// Files from other tools: a unit comment where the format has comments; none
// means the caller's unit (unit_declared false).
TEST(MeshUnits, ForeignCommentsAndNone) {
  const std::string ply_body =
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  struct Case {
    std::string text;
    MeshFormat format;
    LengthUnit expect;
    bool declared;
  } cases[] = {
      {"ply\nformat ascii 1.0\ncomment exported by a scanner, Units: millimeters\n" + ply_body,
       MeshFormat::kPlyAscii, LengthUnit::kMillimetre, true},
      {"ply\nformat ascii 1.0\ncomment units=mm\n" + ply_body, MeshFormat::kPlyAscii, LengthUnit::kMillimetre, true},
      {"ply\nformat ascii 1.0\ncomment unit test mesh\n" + ply_body, MeshFormat::kPlyAscii, LengthUnit::kMetre, false},
      {"ply\nformat ascii 1.0\ncomment community: mm\n" + ply_body, MeshFormat::kPlyAscii, LengthUnit::kMetre, false},
      {"# unit mm\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", MeshFormat::kObj, LengthUnit::kMillimetre, true},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", MeshFormat::kObj, LengthUnit::kMetre, false},
      {"OFF\n3 1 0\n# unit: mm\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", MeshFormat::kOff, LengthUnit::kMillimetre, true},
  };
  for (const Case& c : cases) {
    const Mesh m = ParseMesh(c.text, c.format, "foreign", LengthUnit::kMetre);
    EXPECT_EQ(m.unit, c.expect) << c.text.substr(0, 60);
    EXPECT_EQ(m.unit_declared, c.declared) << c.text.substr(0, 60);
  }
}

TEST(MeshRoundTrip, StlAsciiExactUpToVertexOrder) {
  const Mesh in = testing::Icosahedron();
  const Mesh out = ParseMesh(SerializeMesh(in, MeshFormat::kStlAscii), MeshFormat::kStlAscii, "rt.stl");
  EXPECT_EQ(out.F.rows(), 20);
  EXPECT_EQ(SortedRows(out.V), SortedRows(in.V));
  const MeshReport r = CheckMesh(out);
  EXPECT_TRUE(r.closed && r.manifold && r.oriented);
  EXPECT_NEAR(r.volume_m3, testing::IcosahedronVolume(), 1e-12);
  EXPECT_NEAR(r.area_m2, testing::IcosahedronArea(), 1e-12);
}

TEST(MeshRoundTrip, BinaryFormatsKeepFloatPrecision) {
  const Mesh in = testing::Icosahedron();
  const Eigen::MatrixX3d as_float = in.V.cast<float>().cast<double>();
  // PLY keeps the vertex order.
  const Mesh ply = ParseMesh(SerializeMesh(in, MeshFormat::kPlyBinary), MeshFormat::kPlyBinary, "rt.ply");
  EXPECT_EQ(ply.V, as_float);
  EXPECT_EQ(ply.F, in.F);
  EXPECT_LE((ply.V - in.V).cwiseAbs().maxCoeff(), 1.7 * 6e-8);  // |v| <= phi, float eps 2^-24 relative
  const Mesh stl = ParseMesh(SerializeMesh(in, MeshFormat::kStlBinary), MeshFormat::kStlBinary, "rt.stl");
  EXPECT_EQ(SortedRows(stl.V), SortedRows(as_float));
  const MeshReport r = CheckMesh(stl);
  EXPECT_TRUE(r.closed && r.manifold && r.oriented);
  EXPECT_NEAR(r.volume_m3, testing::IcosahedronVolume(), 1e-5);
}

TEST(MeshRoundTrip, QuadsBecomeTwoTriangles) {
  const Mesh cube = ParseMesh(
      "OFF\n8 6 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n"
      "4 0 2 3 1\n4 4 5 7 6\n4 0 1 5 4\n4 2 6 7 3\n4 0 4 6 2\n4 1 3 7 5\n",
      MeshFormat::kOff, "cube.off");
  for (MeshFormat f : {MeshFormat::kObj, MeshFormat::kStlBinary, MeshFormat::kPlyBinary, MeshFormat::kVtkLegacy}) {
    const MeshReport r = CheckMesh(ParseMesh(SerializeMesh(cube, f), f, "rt"));
    EXPECT_EQ(r.triangles, 12) << MeshFormatName(f);
    EXPECT_EQ(r.vertices, 8) << MeshFormatName(f);
    EXPECT_DOUBLE_EQ(r.volume_m3, 1.0) << MeshFormatName(f);
  }
}

TEST(MeshFormats, SelectionByExtension) {
  EXPECT_EQ(MeshFormatForWriting("a/b.c/lung.OBJ"), MeshFormat::kObj);
  EXPECT_EQ(MeshFormatForWriting("x.stl"), MeshFormat::kStlBinary);
  EXPECT_EQ(MeshFormatForWriting("x.ply"), MeshFormat::kPlyBinary);
  EXPECT_EQ(MeshFormatForWriting("x.vtk"), MeshFormat::kVtkLegacy);
  EXPECT_EQ(MeshFormatForWriting("x.vtp"), MeshFormat::kVtp);
  EXPECT_EQ(DetectMeshFormat("x.ply", "ply\nformat ascii 1.0\n"), MeshFormat::kPlyAscii);
  EXPECT_EQ(DetectMeshFormat("x.ply", "ply\nformat binary_big_endian 1.0\n"), MeshFormat::kPlyBinary);
  EXPECT_EQ(DetectMeshFormat("x.stl", "  solid x\nendsolid\n"), MeshFormat::kStlAscii);
  EXPECT_EQ(DetectMeshFormat("x.off", ""), MeshFormat::kOff);
  ExpectIoError([] { MeshFormatForWriting("mesh.3ds"); }, {"mesh.3ds", "unknown mesh format"});
  ExpectIoError([] { MeshFormatForWriting("a.b/mesh"); }, {"unknown mesh format"});
  EXPECT_STREQ(MeshFormatName(MeshFormat::kStlAscii), "stl-ascii");
}

TEST(MeshFormats, VtpNeedsVtkAndBadMeshesAreNotWritten) {
  ExpectIoError([] { ParseMesh("", MeshFormat::kVtp, "x.vtp"); }, {"x.vtp", "ReadMesh"});
  ExpectIoError([] { SerializeMesh(testing::UnitCube(), MeshFormat::kVtp); }, {"WriteMesh"});
  Mesh bad = testing::UnitCube();
  bad.V(3, 1) = std::numeric_limits<double>::quiet_NaN();
  ExpectIoError([&] { SerializeMesh(bad, MeshFormat::kObj); }, {"non-finite"});
  bad = testing::UnitCube();
  bad.F(3, 1) = 8;
  ExpectIoError([&] { SerializeMesh(bad, MeshFormat::kStlBinary); }, {"out of range"});
}

}  // namespace
}  // namespace respira::data_io
