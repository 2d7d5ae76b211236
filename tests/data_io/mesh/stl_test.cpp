// STL ASCII and binary: hand-written samples, float precision, bad inputs.
#include <gtest/gtest.h>

#include "data_io/mesh/test_meshes.h"
#include "respira/data_io/mesh_checks.h"
#include "respira/data_io/mesh_io.h"

namespace respira::data_io {
namespace {

using testing::ExpectIoError;
using testing::Put;

// The tetrahedron of test_meshes.h, written by hand (normals are whatever:
// the reader ignores them).
const char* kTetraStl =
    "solid tetra\n"
    "  facet normal 0 0 0\n    outer loop\n      vertex 1 1 1\n      vertex 1 -1 -1\n      vertex -1 1 -1\n"
    "    endloop\n  endfacet\n"
    "  facet normal 0.577 -0.577 0.577\n    outer loop\n      vertex 1 1 1\n      vertex -1 -1 1\n      vertex 1 -1 -1\n"
    "    endloop\n  endfacet\n"
    "  FACET NORMAL 0 0 0\n    OUTER LOOP\n      VERTEX 1 1 1\n      VERTEX -1 1 -1\n      VERTEX -1 -1 1\n"
    "    ENDLOOP\n  ENDFACET\n"
    "  facet normal 0 0 0\n    outer loop\n      vertex 1 -1 -1\n      vertex -1 -1 1\n      vertex -1 1 -1\n"
    "    endloop\n  endfacet\n"
    "endsolid tetra\n";

TEST(StlRead, AsciiTetrahedronWeldsCorners) {
  const Mesh m = ParseMesh(kTetraStl, MeshFormat::kStlAscii, "tetra.stl");
  EXPECT_EQ(m.V.rows(), 4);  // 12 corners welded into 4 vertices
  EXPECT_EQ(m.F.rows(), 4);
  const MeshReport r = CheckMesh(m);
  EXPECT_TRUE(r.closed && r.manifold && r.oriented);
  EXPECT_NEAR(r.volume_m3, 8.0 / 3.0, 1e-14);
  EXPECT_NEAR(r.area_m2, 8.0 * std::sqrt(3.0), 1e-13);
  // First-appearance order.
  EXPECT_EQ(m.V.row(0), Eigen::RowVector3d(1, 1, 1));
  EXPECT_EQ(m.V.row(3), Eigen::RowVector3d(-1, -1, 1));
}

std::string BinaryStl(const std::vector<std::array<float, 9>>& tris, uint32_t count) {
  std::string s = "solid but actually binary";  // a header that starts with "solid"
  s.resize(80, '\0');
  Put<uint32_t>(s, count);
  for (const auto& t : tris) {
    for (int k = 0; k < 3; ++k) Put<float>(s, 0.0f);
    for (float v : t) Put<float>(s, v);
    Put<uint16_t>(s, 0);
  }
  return s;
}

TEST(StlRead, BinaryFloatValuesAndDetection) {
  const std::string s = BinaryStl({{0.1f, 0.2f, 0.3f, 1.0f, 0.0f, 0.0f, 0.0f, -1.5f, 1e-3f},
                                   {0.1f, 0.2f, 0.3f, 0.0f, -1.5f, 1e-3f, 7.0f, 7.0f, 7.0f}},
                                  2);
  ASSERT_EQ(s.size(), 184u);
  EXPECT_EQ(DetectMeshFormat("x.STL", s), MeshFormat::kStlBinary);
  const Mesh m = ParseMesh(s, MeshFormat::kStlBinary, "two.stl");
  ASSERT_EQ(m.V.rows(), 4);
  ASSERT_EQ(m.F.rows(), 2);
  EXPECT_EQ(m.V(0, 0), double(0.1f));  // exactly the float's value
  EXPECT_EQ(m.V(2, 2), double(1e-3f));
  EXPECT_EQ(m.F(1, 0), 0);
  EXPECT_EQ(m.F(1, 1), 2);
  EXPECT_EQ(m.F(1, 2), 3);
  EXPECT_EQ(DetectMeshFormat("tetra.stl", kTetraStl), MeshFormat::kStlAscii);
  // Padded after the last triangle: still binary despite its "solid" header,
  // and the padding is ignored.
  EXPECT_EQ(DetectMeshFormat("x.stl", s + "pad"), MeshFormat::kStlBinary);
  EXPECT_EQ(ParseMesh(s + "pad", MeshFormat::kStlBinary, "pad.stl").F, m.F);
}

TEST(StlRead, TruncatedBinaryCountExceedsData) {
  std::string s = BinaryStl({{0, 0, 0, 1, 0, 0, 0, 1, 0}}, 1000);
  ExpectIoError([&] { ParseMesh(s, MeshFormat::kStlBinary, "cut.stl"); },
                {"cut.stl", "triangle count", "1000 triangles", "only 50 bytes"});
  ExpectIoError([&] { ParseMesh(s.substr(0, 40), MeshFormat::kStlBinary, "cut.stl"); }, {"at least 84 bytes"});
  s = BinaryStl({{0, 0, 0, 1, 0, 0, std::numeric_limits<float>::quiet_NaN(), 1, 0}}, 1);
  ExpectIoError([&] { ParseMesh(s, MeshFormat::kStlBinary, "nan.stl"); }, {"triangle 0", "non-finite"});
}

TEST(StlRead, AsciiBadInputs) {
  ExpectIoError([] { ParseMesh("solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n", MeshFormat::kStlAscii, "a.stl"); },
                {"a.stl", "file ends inside a facet"});
  ExpectIoError([] { ParseMesh("solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid\n", MeshFormat::kStlAscii, "a.stl"); },
                {"line 2", "2 vertices"});
  ExpectIoError([] { ParseMesh("solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 q\n", MeshFormat::kStlAscii, "a.stl"); },
                {"line 5", "'q'"});
  ExpectIoError([] { ParseMesh("hello", MeshFormat::kStlAscii, "a.stl"); }, {"must start with 'solid'"});
}

TEST(StlWrite, BinaryLayoutAndNormals) {
  const Mesh cube = testing::UnitCube();
  const std::string s = SerializeMesh(cube, MeshFormat::kStlBinary);
  ASSERT_EQ(s.size(), 84u + 50u * 12u);
  uint32_t n;
  std::memcpy(&n, s.data() + 80, 4);
  EXPECT_EQ(n, 12u);
  float normal[3];
  std::memcpy(normal, s.data() + 84, 12);  // first triangle lies in z = 0, facing -z
  EXPECT_EQ(normal[0], 0.0f);
  EXPECT_EQ(normal[1], 0.0f);
  EXPECT_EQ(normal[2], -1.0f);
  const std::string a = SerializeMesh(cube, MeshFormat::kStlAscii);
  EXPECT_EQ(a.rfind("solid respira_unit_m\nfacet normal 0 0 -1\n  outer loop\n    vertex 0 0 0\n", 0), 0u) << a.substr(0, 100);
}

}  // namespace
}  // namespace respira::data_io
