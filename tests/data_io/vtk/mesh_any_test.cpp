// ReadMesh / WriteMesh through files, every extension including .vtp (VTK).
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <unistd.h>

#include "data_io/mesh/test_meshes.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/mesh_checks.h"
#include "respira/data_io/mesh_io.h"

namespace respira::data_io {
namespace {

namespace fs = std::filesystem;
using testing::ExpectIoError;

class MeshFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("respira_mesh_any_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& f) const { return (dir_ / f).string(); }
  fs::path dir_;
};

TEST_F(MeshFiles, RoundTripEveryExtension) {
  Mesh in = testing::Icosahedron();
  in.V *= 50.0;  // a 100 mm edge icosahedron in mm
  in.unit = LengthUnit::kMillimetre;
  const double volume_m3 = testing::IcosahedronVolume() * 50.0 * 50.0 * 50.0 * 1e-9;
  for (const char* ext : {"obj", "off", "stl", "ply", "vtk", "vtp", "STL"}) {
    const std::string p = Path(std::string("ico.") + ext);
    WriteMesh(p, in);
    const Mesh out = ReadMesh(p, LengthUnit::kMetre);  // the file's own unit wins
    EXPECT_EQ(out.unit, LengthUnit::kMillimetre) << ext;
    EXPECT_TRUE(out.unit_declared) << ext;
    EXPECT_EQ(out.F.rows(), 20) << ext;
    EXPECT_EQ(out.V.rows(), 12) << ext;
    const bool single = std::string(ext) == "stl" || std::string(ext) == "STL" || std::string(ext) == "ply";
    if (!single) {
      EXPECT_EQ(out.V, in.V) << ext;  // text with exact decimals, or float64 in .vtp
      EXPECT_EQ(out.F, in.F) << ext;
    }
    const MeshReport r = CheckMesh(out);
    EXPECT_TRUE(r.closed && r.manifold && r.oriented) << ext;
    EXPECT_NEAR(r.volume_m3, volume_m3, (single ? 1e-6 : 1e-14) * volume_m3) << ext;
  }
  // Atomic writes leave no temporary file behind.
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
}

TEST_F(MeshFiles, AsciiStlAndPlyAreDetectedOnRead) {
  const Mesh tet = testing::Tetrahedron();
  WriteFileAtomically(Path("t.stl"), SerializeMesh(tet, MeshFormat::kStlAscii));
  WriteFileAtomically(Path("t.ply"), SerializeMesh(tet, MeshFormat::kPlyAscii));
  EXPECT_NEAR(CheckMesh(ReadMesh(Path("t.stl"))).volume_m3, 8.0 / 3.0, 1e-14);
  EXPECT_EQ(ReadMesh(Path("t.ply")).V, tet.V);
}

// A hand-written ASCII VTK XML PolyData: one quad and one strip of 4 points.
const char kAsciiVtp[] = R"(<?xml version="1.0"?>
<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">
  <PolyData>
    <Piece NumberOfPoints="6" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="1" NumberOfPolys="1">
      <Points>
        <DataArray type="Float32" NumberOfComponents="3" format="ascii">
          0 0 0  1 0 0  1 1 0  0 1 0  0 0 1  1 0 1
        </DataArray>
      </Points>
      <Strips>
        <DataArray type="Int32" Name="connectivity" format="ascii">0 1 4 5</DataArray>
        <DataArray type="Int32" Name="offsets" format="ascii">4</DataArray>
      </Strips>
      <Polys>
        <DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3</DataArray>
        <DataArray type="Int32" Name="offsets" format="ascii">4</DataArray>
      </Polys>
    </Piece>
  </PolyData>
</VTKFile>
)";

TEST_F(MeshFiles, HandWrittenVtpWithQuadAndStrip) {
  WriteFileAtomically(Path("s.vtp"), kAsciiVtp);
  const Mesh m = ReadMesh(Path("s.vtp"), LengthUnit::kMillimetre);
  ASSERT_EQ(m.V.rows(), 6);
  ASSERT_EQ(m.F.rows(), 4);
  using M43 = Eigen::Matrix<int, 4, 3>;
    const M43 expected = (M43() << 0, 1, 2, 0, 2, 3, 0, 1, 4, 4, 1, 5).finished();
  EXPECT_EQ(M43(m.F), expected);
  EXPECT_NEAR(CheckMesh(m).area_m2, 2e-6, 1e-20);  // 2 mm^2
}

TEST_F(MeshFiles, Errors) {
  ExpectIoError([&] { ReadMesh(Path("missing.obj")); }, {"missing.obj", "no such file"});
  ExpectIoError([&] { ReadMesh(Path("missing.vtp")); }, {"missing.vtp", "no such file"});
  ExpectIoError([&] { ReadMesh(Path("mesh.dae")); }, {"mesh.dae", "unknown mesh format"});
  ExpectIoError([&] { WriteMesh(Path("mesh.dae"), testing::UnitCube()); }, {"unknown mesh format"});
  WriteFileAtomically(Path("junk.vtp"), "this is not XML");
  ExpectIoError([&] { ReadMesh(Path("junk.vtp")); }, {"junk.vtp", "not a VTK XML PolyData"});
  // A real .vtp cut short.
  WriteMesh(Path("whole.vtp"), testing::Icosahedron());
  const std::string whole = ReadFileToString(Path("whole.vtp"));
  WriteFileAtomically(Path("cut.vtp"), whole.substr(0, whole.size() / 2));
  ExpectIoError([&] { ReadMesh(Path("cut.vtp")); }, {"cut.vtp", "VTK could not read it"});
  WriteFileAtomically(Path("bad.obj"), "v 0 0 0\nf 1 1 4\n");
  ExpectIoError([&] { ReadMesh(Path("bad.obj")); }, {"bad.obj", "line 2", "vertex index 4 out of range"});
  Mesh nan = testing::UnitCube();
  nan.V(0, 0) = std::nan("");
  ExpectIoError([&] { WriteMesh(Path("nan.vtp"), nan); }, {"nan.vtp", "non-finite"});
  EXPECT_FALSE(fs::exists(Path("nan.vtp")));
  ExpectIoError([&] { WriteMesh(Path("no/such/dir/x.obj"), testing::UnitCube()); }, {"cannot open for writing"});
}

}  // namespace
}  // namespace respira::data_io
