// OFF: hand-written samples with asserted values, and bad inputs.
#include <gtest/gtest.h>

#include "data_io/mesh/test_meshes.h"
#include "respira/data_io/mesh_checks.h"
#include "respira/data_io/mesh_io.h"

namespace respira::data_io {
namespace {

using testing::ExpectIoError;

Mesh Off(const std::string& s) { return ParseMesh(s, MeshFormat::kOff, "sample.off"); }

// The unit cube as 6 quads (Geomview's cube.off, translated to [0,1]^3).
const char* kCubeOff =
    "OFF\n"
    "# cube\n"
    "8 6 12\n"
    "0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n"
    "4 0 2 3 1\n"
    "4 4 5 7 6\n"
    "4 0 1 5 4\n"
    "4 2 6 7 3\n"
    "4 0 4 6 2\n"
    "4 1 3 7 5\n";

TEST(OffRead, CubeOfQuads) {
  const Mesh m = Off(kCubeOff);
  EXPECT_EQ(m.V.rows(), 8);
  EXPECT_EQ(m.F.rows(), 12);
  const MeshReport r = CheckMesh(m);
  EXPECT_TRUE(r.closed && r.manifold && r.oriented);
  EXPECT_NEAR(r.volume_m3, 1.0, 1e-15);
  EXPECT_NEAR(r.area_m2, 6.0, 1e-15);
}

TEST(OffRead, CountsOnHeaderLineColoursAndCrLf) {
  const Mesh m = Off("COFF 3 1 0\r\n0 0 0 255 0 0 255\r\n2 0 0 0 255 0 255\r\n0 3 0 0 0 255 255\r\n3 0 1 2 0.5 0.5 0.5\r\n");
  ASSERT_EQ(m.F.rows(), 1);
  EXPECT_DOUBLE_EQ(m.V(1, 0), 2.0);
  EXPECT_DOUBLE_EQ(m.V(2, 1), 3.0);
  EXPECT_NEAR(CheckMesh(m).area_m2, 3.0, 1e-15);
}

TEST(OffRead, BadInputs) {
  ExpectIoError([] { Off("PLY\n"); }, {"sample.off", "'OFF'"});
  ExpectIoError([] { Off("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"); }, {"line 6", "vertex index 3 out of range"});
  ExpectIoError([] { Off("OFF\n1000000000000 1 0\n0 0 0\n"); }, {"line 2", "vertex count 1000000000000", "remain"});
  ExpectIoError([] { Off("OFF\n3 1 0\n0 0 0\n1 0 0\n"); }, {"vertex count 3"});  // too short for its counts
  ExpectIoError([] { Off("OFF\n3 1 0\n0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n"); }, {"line 4", "non-finite"});
  ExpectIoError([] { Off("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n"); }, {"line 6", "announces 4 vertices"});
  ExpectIoError([] { Off("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n                 \n"); }, {"2 faces announced"});
  ExpectIoError([] { Off("OFF BINARY\n"); }, {"binary OFF"});
}

TEST(OffWrite, ExactText) {
  Mesh m;
  m.V.resize(3, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 0.25, 0;
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  EXPECT_EQ(SerializeMesh(m, MeshFormat::kOff), "OFF\n# written by respira; unit: m\n3 1 0\n0 0 0\n1 0 0\n0 0.25 0\n3 0 1 2\n");
}

}  // namespace
}  // namespace respira::data_io
