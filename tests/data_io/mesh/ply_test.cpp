// PLY: ASCII and binary (both byte orders, several property types),
// hand-written samples with asserted values, and bad inputs.
#include <gtest/gtest.h>

#include "data_io/mesh/test_meshes.h"
#include "respira/data_io/mesh_checks.h"
#include "respira/data_io/mesh_io.h"

namespace respira::data_io {
namespace {

using testing::ExpectIoError;
using testing::Put;

Mesh Ply(const std::string& s) { return ParseMesh(s, MeshFormat::kPlyAscii, "sample.ply"); }

TEST(PlyRead, AsciiWithExtraPropertiesAndElements) {
  const Mesh m = Ply(
      "ply\r\n"
      "format ascii 1.0\r\n"
      "comment made by hand\r\n"
      "obj_info nothing\r\n"
      "element vertex 4\r\n"
      "property float32 nx\r\n"
      "property float x\r\n"
      "property float y\r\n"
      "property double z\r\n"
      "property list uchar float texcoord\r\n"
      "property uchar red\r\n"
      "element face 1\r\n"
      "property uchar flags\r\n"
      "property list uchar int vertex_indices\r\n"
      "property float quality\r\n"
      "element edge 2\r\n"
      "property int vertex1\r\n"
      "property int vertex2\r\n"
      "end_header\r\n"
      "9 0 0 0.5 2 0 0 255\r\n"
      "9 2 0 0.5 0 10\r\n"
      "9 2 3 0.5 1 1 20\r\n"
      "9 0 3 0.5 2 1 1 30\r\n"
      "7 4 0 1 2 3 0.25\r\n"
      "0 1\r\n1 2\r\n");
  ASSERT_EQ(m.V.rows(), 4);
  ASSERT_EQ(m.F.rows(), 2);
  EXPECT_DOUBLE_EQ(m.V(1, 0), 2.0);
  EXPECT_DOUBLE_EQ(m.V(2, 1), 3.0);
  EXPECT_DOUBLE_EQ(m.V(3, 2), 0.5);
  EXPECT_EQ(m.F(1, 0), 0);
  EXPECT_EQ(m.F(1, 1), 2);
  EXPECT_EQ(m.F(1, 2), 3);
  EXPECT_NEAR(CheckMesh(m).area_m2, 6.0, 1e-15);
}

// A binary PLY of the unit square (2 triangles as one quad) in the given
// byte order, with double vertices, int list counts and uint indices.
std::string BinarySquare(bool big) {
  std::string s = std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
                  " 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
                  "property uchar alpha\nelement face 1\nproperty int vertex_indices_count_is_not_this\n"
                  "property list int uint vertex_indices\nend_header\n";
  const double xyz[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0.1}, {0, 1, 0}};
  for (const auto& p : xyz) {
    for (double c : p) Put<double>(s, c, big);
    Put<uint8_t>(s, 255);
  }
  Put<int32_t>(s, -7, big);
  Put<int32_t>(s, 4, big);
  for (uint32_t i : {0u, 1u, 2u, 3u}) Put<uint32_t>(s, i, big);
  return s;
}

TEST(PlyRead, BinaryBothByteOrders) {
  for (bool big : {false, true}) {
    const std::string s = BinarySquare(big);
    EXPECT_EQ(DetectMeshFormat("a.ply", s), MeshFormat::kPlyBinary);
    const Mesh m = ParseMesh(s, MeshFormat::kPlyBinary, "square.ply");
    ASSERT_EQ(m.V.rows(), 4) << big;
    ASSERT_EQ(m.F.rows(), 2);
    EXPECT_EQ(m.V(2, 2), 0.1);  // double: exact
    EXPECT_EQ(m.V(1, 0), 1.0);
    EXPECT_EQ(m.F(1, 2), 3);
  }
}

TEST(PlyRead, BinaryFloatAndShortIndices) {
  std::string s =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uint8 int16 vertex_index\nend_header\n";
  for (float v : {0.1f, 0.0f, 0.0f, 1.0f, 0.3f, 0.0f, 0.0f, 1.0f, -2.5f}) Put<float>(s, v);
  Put<uint8_t>(s, 3);
  for (int16_t i : {0, 1, 2}) Put<int16_t>(s, i);
  const Mesh m = ParseMesh(s, MeshFormat::kPlyBinary, "t.ply");
  EXPECT_EQ(m.V(0, 0), double(0.1f));
  EXPECT_EQ(m.V(1, 1), double(0.3f));
  EXPECT_EQ(m.V(2, 2), -2.5);
  EXPECT_EQ(m.F.rows(), 1);
}

TEST(PlyRead, AbsurdVertexCount) {
  ExpectIoError([] {
    Ply("ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 0 0\n");
  }, {"sample.ply", "element 'vertex'", "vertex count 1000000000000", "remain"});
  std::string s = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                  "property float z\nend_header\n";
  s.append(23, '\0');  // one byte short of 2 vertices
  ExpectIoError([&] { ParseMesh(s, MeshFormat::kPlyBinary, "short.ply"); }, {"vertex count 2", "24 bytes", "23 remain"});
}

TEST(PlyRead, BadInputs) {
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                           "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  ExpectIoError([&] { Ply(head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n"); }, {"face 0", "vertex index 5 out of range"});
  ExpectIoError([&] { Ply(head + "0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n"); }, {"face 0", "negative vertex index"});
  ExpectIoError([&] { Ply(head + "0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n"); }, {"vertex 1", "non-finite"});
  ExpectIoError([&] { Ply(head + "0 0 0\n1 0 0\n0 1 0\n2 0 1  \n"); }, {"face 0", "2 vertices"});
  ExpectIoError([&] { Ply(head + "0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n"); }, {"face 0", "not an integer"});
  ExpectIoError([&] { Ply(head + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n"); }, {"element 'face'", "remain"});
  ExpectIoError([&] { Ply(head + "0 0 0\n1 0 0\n0 1 0\n3 0 1                  \n"); }, {"face 0", "ends early"});
  ExpectIoError([] { Ply("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n"); },
                {"no scalar property 'z'"});
  ExpectIoError([] { Ply("ply\nformat ascii 1.0\nelement vertex 1\n"); }, {"no 'end_header'"});
  ExpectIoError([] { Ply("ply\nformat ebcdic 1.0\nend_header\n"); }, {"unknown PLY format"});
  ExpectIoError([] { Ply("ply\nformat ascii 1.0\nelement vertex 0\nproperty half x\nend_header\n"); }, {"unknown property type"});
  ExpectIoError([] { Ply("plx\n"); }, {"not a PLY file"});
  // A binary list count far larger than the bytes left.
  std::string s = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n";
  for (int i = 0; i < 9; ++i) Put<float>(s, 0.0f);
  Put<uint32_t>(s, 4000000000u);
  for (int32_t i : {0, 1, 2}) Put<int32_t>(s, i);
  ExpectIoError([&] { ParseMesh(s, MeshFormat::kPlyBinary, "list.ply"); }, {"face 0", "runs past the end"});
}

TEST(PlyRead, ElementWithoutPropertiesIsSkippedWhateverItsCount) {
  // Found by reasoning about the fuzzer's reach: a loop over 10^18 empty
  // records would hang the reader.
  const Mesh m = Ply(
      "ply\nformat ascii 1.0\nelement nothing 1000000000000000000\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_EQ(m.F.rows(), 1);
  ExpectIoError([] { Ply("ply\nformat ascii 1.0\nelement vertex 3\nend_header\n"); }, {"element has no properties"});
}

TEST(PlyWrite, HeaderText) {
  const std::string a = SerializeMesh(testing::Tetrahedron(), MeshFormat::kPlyAscii);
  EXPECT_EQ(a,
            "ply\nformat ascii 1.0\ncomment written by respira; unit: m\nelement vertex 4\nproperty double x\n"
            "property double y\nproperty double z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
            "1 1 1\n1 -1 -1\n-1 1 -1\n-1 -1 1\n3 0 1 2\n3 0 3 1\n3 0 2 3\n3 1 3 2\n");
  const std::string b = SerializeMesh(testing::Tetrahedron(), MeshFormat::kPlyBinary);
  const size_t body = b.find("end_header\n") + 11;
  EXPECT_EQ(b.size() - body, 4u * 12u + 4u * 13u);  // float32 xyz; uchar + 3 int32
  EXPECT_NE(b.find("property float x"), std::string::npos);
}

}  // namespace
}  // namespace respira::data_io
