// VTK legacy POLYDATA: classic (<= 4.2) and VTK 9 (5.1) cell layouts, ASCII
// and binary, triangle strips, hand-written samples and bad inputs.
#include <gtest/gtest.h>

#include "data_io/mesh/test_meshes.h"
#include "respira/data_io/mesh_checks.h"
#include "respira/data_io/mesh_io.h"

namespace respira::data_io {
namespace {

using testing::ExpectIoError;
using testing::Put;

Mesh Vtk(const std::string& s) { return ParseMesh(s, MeshFormat::kVtkLegacy, "sample.vtk"); }

TEST(VtkLegacyRead, ClassicAsciiWithAttributes) {
  const Mesh m = Vtk(
      "# vtk DataFile Version 3.0\n"
      "a square and a triangle\n"
      "ASCII\n"
      "\n"
      "DATASET POLYDATA\n"
      "POINTS 5 float\n"
      "0 0 0 1 0 0 1 1 0\n"
      "0 1 0 0.5 0.5 2\n"
      "VERTICES 1 2\n"
      "1 4\n"
      "LINES 1 3\n"
      "2 0 4\n"
      "POLYGONS 2 9\n"
      "4 0 1 2 3\n"
      "3 0 1 4\n"
      "POINT_DATA 5\n"
      "SCALARS s float 1\nLOOKUP_TABLE default\n1 2 3 4 5\n");
  ASSERT_EQ(m.V.rows(), 5);
  ASSERT_EQ(m.F.rows(), 3);
  EXPECT_DOUBLE_EQ(m.V(4, 2), 2.0);
  EXPECT_EQ(m.F(1, 0), 0);
  EXPECT_EQ(m.F(1, 1), 2);
  EXPECT_EQ(m.F(1, 2), 3);
  EXPECT_EQ(m.F(2, 2), 4);
}

TEST(VtkLegacyRead, Version51OffsetsConnectivityWithFieldAndMetadata) {
  const Mesh m = Vtk(
      "# vtk DataFile Version 5.1\n"
      "vtk output\n"
      "ASCII\n"
      "DATASET POLYDATA\n"
      "FIELD FieldData 1\n"
      "TimeValue 1 1 double\n"
      "0.25\n"
      "POINTS 4 double\n"
      "1 1 1 1 -1 -1 -1 1 -1\n"
      "-1 -1 1\n"
      "METADATA\n"
      "INFORMATION 0\n"
      "\n"
      "POLYGONS 5 12\n"
      "OFFSETS vtktypeint64\n"
      "0 3 6 9 12\n"
      "CONNECTIVITY vtktypeint64\n"
      "0 1 2 0 3 1 0 2 3 1 3 2\n");
  EXPECT_EQ(m.F.rows(), 4);
  const MeshReport r = CheckMesh(m);
  EXPECT_TRUE(r.closed && r.manifold && r.oriented);
  EXPECT_NEAR(r.volume_m3, 8.0 / 3.0, 1e-14);
}

TEST(VtkLegacyRead, TriangleStrips) {
  // A strip 0 1 2 3 over a unit square: (0,1,2) and (2,1,3), both facing +z.
  const Mesh m = Vtk(
      "# vtk DataFile Version 4.2\nstrip\nASCII\nDATASET POLYDATA\n"
      "POINTS 4 float\n0 0 0 1 0 0 0 1 0 1 1 0\n"
      "TRIANGLE_STRIPS 1 5\n4 0 1 2 3\n");
  ASSERT_EQ(m.F.rows(), 2);
  EXPECT_EQ(m.F(1, 0), 2);
  EXPECT_EQ(m.F(1, 1), 1);
  EXPECT_EQ(m.F(1, 2), 3);
  for (int f = 0; f < 2; ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    EXPECT_GT((b - a).cross(c - a).z(), 0.0) << f;
  }
}

TEST(VtkLegacyRead, BinaryClassicAndVersion51) {
  const Mesh tet = testing::Tetrahedron();
  // Classic: big-endian float points, int32 cells.
  std::string s = "# vtk DataFile Version 3.0\nbin\nBINARY\nDATASET POLYDATA\nPOINTS 4 float\n";
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 3; ++k) Put<float>(s, float(tet.V(i, k)), true);
  s += "\nPOLYGONS 4 16\n";
  for (int f = 0; f < 4; ++f) {
    Put<int32_t>(s, 3, true);
    for (int k = 0; k < 3; ++k) Put<int32_t>(s, tet.F(f, k), true);
  }
  s += "\n";
  Mesh m = Vtk(s);
  EXPECT_EQ(m.V, tet.V);
  EXPECT_EQ(m.F, tet.F);
  // 5.1: double points, int64 offsets and connectivity.
  s = "# vtk DataFile Version 5.1\nbin\nBINARY\nDATASET POLYDATA\nPOINTS 4 double\n";
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 3; ++k) Put<double>(s, tet.V(i, k) * 0.1, true);
  s += "\nPOLYGONS 5 12\nOFFSETS vtktypeint64\n";
  for (int64_t o : {0, 3, 6, 9, 12}) Put<int64_t>(s, o, true);
  s += "\nCONNECTIVITY vtktypeint64\n";
  for (int f = 0; f < 4; ++f)
    for (int k = 0; k < 3; ++k) Put<int64_t>(s, tet.F(f, k), true);
  s += "\n";
  m = Vtk(s);
  EXPECT_EQ(m.V, tet.V * 0.1);
  EXPECT_EQ(m.F, tet.F);
}

// Written by VTK 9.1's vtkPolyDataWriter (ASCII, then binary): a quad
// (0 1 2 3) in z = 0, a strip (0 1 4 5) in y = 0, and a point array.
const char kVtk91Ascii[] =
    "# vtk DataFile Version 5.1\n"
    "vtk output\n"
    "ASCII\n"
    "DATASET POLYDATA\n"
    "POINTS 6 float\n"
    "0 0 0 1 0 0 1 1 0 \n"
    "0 1 0 0 0 1 1 0 1 \n"
    "\n"
    "POLYGONS 2 4\n"
    "OFFSETS vtktypeint64\n"
    "0 4 \n"
    "CONNECTIVITY vtktypeint64\n"
    "0 1 2 3 \n"
    "TRIANGLE_STRIPS 2 4\n"
    "OFFSETS vtktypeint64\n"
    "0 4 \n"
    "CONNECTIVITY vtktypeint64\n"
    "0 1 4 5 \n"
    "POINT_DATA 6\n"
    "FIELD FieldData 1\n"
    "s 1 6 float\n"
    "0 1 2 3 4 5 \n";
const char kVtk91Binary[] =
    "\x23\x20\x76\x74\x6b\x20\x44\x61\x74\x61\x46\x69\x6c\x65\x20\x56\x65\x72\x73\x69\x6f\x6e\x20\x35"
    "\x2e\x31\x0a\x76\x74\x6b\x20\x6f\x75\x74\x70\x75\x74\x0a\x42\x49\x4e\x41\x52\x59\x0a\x44\x41\x54"
    "\x41\x53\x45\x54\x20\x50\x4f\x4c\x59\x44\x41\x54\x41\x0a\x50\x4f\x49\x4e\x54\x53\x20\x36\x20\x66"
    "\x6c\x6f\x61\x74\x0a\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x3f\x80\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x3f\x80\x00\x00\x3f\x80\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x3f\x80\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x3f\x80\x00\x00\x3f\x80\x00\x00\x00\x00\x00"
    "\x00\x3f\x80\x00\x00\x0a\x50\x4f\x4c\x59\x47\x4f\x4e\x53\x20\x32\x20\x34\x0a\x4f\x46\x46\x53\x45"
    "\x54\x53\x20\x76\x74\x6b\x74\x79\x70\x65\x69\x6e\x74\x36\x34\x0a\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x00\x00\x00\x04\x0a\x43\x4f\x4e\x4e\x45\x43\x54\x49\x56\x49\x54\x59\x20\x76\x74"
    "\x6b\x74\x79\x70\x65\x69\x6e\x74\x36\x34\x0a\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x01\x00\x00\x00\x00\x00\x00\x00\x02\x00\x00\x00\x00\x00\x00\x00\x03\x0a\x54\x52\x49\x41"
    "\x4e\x47\x4c\x45\x5f\x53\x54\x52\x49\x50\x53\x20\x32\x20\x34\x0a\x4f\x46\x46\x53\x45\x54\x53\x20"
    "\x76\x74\x6b\x74\x79\x70\x65\x69\x6e\x74\x36\x34\x0a\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00"
    "\x00\x00\x00\x00\x04\x0a\x43\x4f\x4e\x4e\x45\x43\x54\x49\x56\x49\x54\x59\x20\x76\x74\x6b\x74\x79"
    "\x70\x65\x69\x6e\x74\x36\x34\x0a\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x01"
    "\x00\x00\x00\x00\x00\x00\x00\x04\x00\x00\x00\x00\x00\x00\x00\x05\x0a\x50\x4f\x49\x4e\x54\x5f\x44"
    "\x41\x54\x41\x20\x36\x0a\x46\x49\x45\x4c\x44\x20\x46\x69\x65\x6c\x64\x44\x61\x74\x61\x20\x31\x0a"
    "\x73\x20\x31\x20\x36\x20\x66\x6c\x6f\x61\x74\x0a\x00\x00\x00\x00\x3f\x80\x00\x00\x40\x00\x00\x00"
    "\x40\x40\x00\x00\x40\x80\x00\x00\x40\xa0\x00\x00\x0a";

TEST(VtkLegacyRead, FilesWrittenByVtk91) {
  const std::string bin(kVtk91Binary, sizeof kVtk91Binary - 1);
  ASSERT_EQ(bin.size(), 445u);
  for (const std::string& s : {std::string(kVtk91Ascii), bin}) {
    const Mesh m = Vtk(s);
    ASSERT_EQ(m.V.rows(), 6);
    ASSERT_EQ(m.F.rows(), 4);  // quad -> 2, strip of 4 -> 2
    EXPECT_EQ(m.V.row(5), Eigen::RowVector3d(1, 0, 1));
    using M43 = Eigen::Matrix<int, 4, 3>;
    const M43 expected = (M43() << 0, 1, 2, 0, 2, 3, 0, 1, 4, 4, 1, 5).finished();
    EXPECT_EQ(M43(m.F), expected);
  }
}

TEST(VtkLegacyRead, BadInputs) {
  const std::string head = "# vtk DataFile Version 4.2\nx\nASCII\nDATASET POLYDATA\n";
  ExpectIoError([&] { Vtk(head + "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 3\n"); },
                {"sample.vtk", "cell 0", "vertex index 3 out of range"});
  ExpectIoError([&] { Vtk(head + "POINTS 3 float\n0 0 0 1 0 0 0 nan 0\n"); }, {"point 2", "non-finite"});
  ExpectIoError([&] { Vtk(head + "POINTS 100000000000 float\n0 0 0\n"); }, {"point count 100000000000"});
  ExpectIoError([&] { Vtk(head + "POINTS 300000000 float\n0 0 0\n"); }, {"POINTS count 900000000", "remain"});
  ExpectIoError([&] { Vtk(head + "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n7 0 1 2\n"); },
                {"bad vertex count 7"});
  ExpectIoError([&] { Vtk(head + "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 2 1\n3\n"); }, {"more cells"});
  ExpectIoError([] { Vtk("# vtk DataFile Version 4.2\nx\nASCII\nDATASET UNSTRUCTURED_GRID\n"); }, {"only POLYDATA"});
  ExpectIoError([] { Vtk("# vtk DataFile Version 4.2\nx\nUTF8\n"); }, {"line 3", "ASCII or BINARY"});
  ExpectIoError([] { Vtk("solid\n"); }, {"not a VTK legacy file"});
  ExpectIoError([&] { Vtk(head + "POLYGONS 0 0\n"); }, {"no POINTS"});
  ExpectIoError([&] { Vtk(head + "POINTS 1 float\n0 0 0\nCELLS 1 1\n"); }, {"unknown keyword 'CELLS'"});
  ExpectIoError([&] {
    Vtk(head + "POINTS 3 float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 2 3\nOFFSETS vtktypeint64\n0 4\n"
               "CONNECTIVITY vtktypeint64\n0 1 2\n");
  }, {"OFFSETS must run from 0 to the connectivity size 3"});
  std::string bin = "# vtk DataFile Version 3.0\nb\nBINARY\nDATASET POLYDATA\nPOINTS 4 float\n";
  bin.append(47, 'x');  // 48 bytes needed
  ExpectIoError([&] { Vtk(bin); }, {"POINTS count 12", "47 remain"});
}

TEST(VtkLegacyWrite, ExactText) {
  Mesh m;
  m.V.resize(3, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0.5;
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  m.unit = LengthUnit::kMillimetre;
  EXPECT_EQ(SerializeMesh(m, MeshFormat::kVtkLegacy),
            "# vtk DataFile Version 4.2\nrespira mesh, unit: mm\nASCII\nDATASET POLYDATA\nPOINTS 3 double\n"
            "0 0 0\n1 0 0\n0 1 0.5\nPOLYGONS 1 4\n3 0 1 2\n");
}

}  // namespace
}  // namespace respira::data_io
