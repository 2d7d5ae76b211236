// OBJ: hand-written samples with asserted values, and bad inputs.
#include <gtest/gtest.h>

#include "data_io/mesh/test_meshes.h"
#include "respira/data_io/mesh_checks.h"
#include "respira/data_io/mesh_io.h"

namespace respira::data_io {
namespace {

using testing::ExpectIoError;

Mesh Obj(const std::string& s) { return ParseMesh(s, MeshFormat::kObj, "sample.obj", LengthUnit::kMillimetre); }

TEST(ObjRead, QuadWithTexturesNormalsAndComments) {
  const Mesh m = Obj(
      "# a unit square in the z = 2 plane\n"
      "mtllib square.mtl\n"
      "o square\n"
      "v 0 0 2\n"
      "v 1.5 0 2   # trailing comment\n"
      "v +1.5 1 2 1.0\n"  // optional w
      "v 0 1e0 2 0.5 0.5 0.5\n"  // vertex colour
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
      "vn 0 0 1\n"
      "usemtl skin\ns off\n"
      "f 1/1/1 2/2/1 3/3/1 4/4/1\r\n");
  EXPECT_EQ(m.unit, LengthUnit::kMillimetre);
  ASSERT_EQ(m.V.rows(), 4);
  ASSERT_EQ(m.F.rows(), 2);  // fan: (0,1,2), (0,2,3)
  EXPECT_EQ(m.F(0, 0), 0);
  EXPECT_EQ(m.F(0, 1), 1);
  EXPECT_EQ(m.F(0, 2), 2);
  EXPECT_EQ(m.F(1, 0), 0);
  EXPECT_EQ(m.F(1, 1), 2);
  EXPECT_EQ(m.F(1, 2), 3);
  EXPECT_DOUBLE_EQ(m.V(1, 0), 1.5);
  EXPECT_DOUBLE_EQ(m.V(2, 0), 1.5);
  EXPECT_DOUBLE_EQ(m.V(3, 1), 1.0);
  EXPECT_DOUBLE_EQ(m.V(3, 2), 2.0);
  EXPECT_NEAR(CheckMesh(m).area_m2, 1.5e-6, 1e-20);  // 1.5 mm^2
}

TEST(ObjRead, NegativeIndicesAreRelative) {
  const Mesh m = Obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 0 0 1\nf 1//1 -1//1 2//1\n");
  ASSERT_EQ(m.F.rows(), 2);
  EXPECT_EQ(m.F(0, 0), 0);
  EXPECT_EQ(m.F(0, 2), 2);
  EXPECT_EQ(m.F(1, 1), 3);
}

TEST(ObjRead, IndexOutOfRange) {
  ExpectIoError([] { Obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"); },
                {"sample.obj", "line 4", "vertex index 9 out of range", "3 vertices"});
  ExpectIoError([] { Obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n"); }, {"line 4", "relative vertex index -4"});
  ExpectIoError([] { Obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"); }, {"line 4", "vertex index 0"});
}

TEST(ObjRead, BadInputs) {
  ExpectIoError([] { Obj("v 0 0 0\nv nan 0 0\n"); }, {"line 2", "non-finite"});
  ExpectIoError([] { Obj("v 0 0 0\nv 1e999 0 0\n"); }, {"line 2", "non-finite"});
  ExpectIoError([] { Obj("v 0 0\n"); }, {"line 1", "3 coordinates"});
  ExpectIoError([] { Obj("v 0 0 zero\n"); }, {"line 1", "'zero'"});
  ExpectIoError([] { Obj("v 0 0 0\nv 1 0 0\nf 1 2\n"); }, {"line 3", "2 vertices"});
  ExpectIoError([] { Obj("v 0 0 0\nf 1 x 1\n"); }, {"line 2", "'x'"});
}

TEST(ObjWrite, ExactText) {
  Mesh m;
  m.V.resize(3, 3);
  m.V << 0, 0, 0, 0.1, -2, 0, 0, 1e-300, 3;
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  m.unit = LengthUnit::kMillimetre;
  EXPECT_EQ(SerializeMesh(m, MeshFormat::kObj),
            "# written by respira; unit: mm\n# 3 vertices, 1 triangles\n"
            "v 0 0 0\nv 0.1 -2 0\nv 0 1e-300 3\nf 1 2 3\n");
}

}  // namespace
}  // namespace respira::data_io
