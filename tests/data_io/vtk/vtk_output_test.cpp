// Simulation frames (.vtp with point arrays) and the ParaView collection.
#include "respira/data_io/vtk_output.h"

#include <filesystem>

#include <gtest/gtest.h>
#include <unistd.h>

#include "data_io/mesh/test_meshes.h"
#include "respira/data_io/atomic_file.h"

namespace respira::data_io {
namespace {

namespace fs = std::filesystem;
using testing::ExpectIoError;

class VtkOutput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("respira_vtk_output_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "frames");
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& f) const { return (dir_ / f).string(); }
  fs::path dir_;
};

TEST_F(VtkOutput, FrameRoundTripIsExact) {
  const Mesh ico = testing::Icosahedron();
  const Eigen::MatrixX3d V = ico.V * 0.1;
  PointArray velocity{"velocity_m_per_s", Eigen::MatrixXd(12, 3)};
  PointArray mass{"mass_kg", Eigen::MatrixXd(12, 1)};
  for (int i = 0; i < 12; ++i) {
    velocity.values.row(i) << std::sin(i), std::cos(i) / 3.0, -1e-300 * i;
    mass.values(i, 0) = 1.0 / (i + 7);
  }
  for (bool compress : {false, true}) {
    const std::string p = Path(compress ? "frames/z.vtp" : "frames/f.vtp");
    VtpWriteOptions opt;
    opt.compress = compress;
    opt.time_s = 0.125;
    WritePolyDataFrame(p, V, ico.F, {velocity, mass}, opt);
    const PolyDataFrame fr = ReadPolyDataFrame(p);
    EXPECT_EQ(fr.V_m, V);
    EXPECT_EQ(fr.F, ico.F);
    ASSERT_EQ(fr.point_data.size(), 2u);
    EXPECT_EQ(fr.point_data[0].name, "velocity_m_per_s");
    EXPECT_EQ(fr.point_data[0].components(), 3);
    EXPECT_EQ(fr.point_data[0].values, velocity.values);
    EXPECT_EQ(fr.point_data[1].name, "mass_kg");
    EXPECT_EQ(fr.point_data[1].values, mass.values);
    EXPECT_EQ(fr.time_s, 0.125);
  }
  // Binary appended: the file is an XML header with raw data after it.
  const std::string raw = ReadFileToString(Path("frames/f.vtp"));
  EXPECT_NE(raw.find("<AppendedData encoding=\"raw\">"), std::string::npos);
  EXPECT_NE(raw.find("Name=\"velocity_m_per_s\""), std::string::npos);
  EXPECT_NE(raw.find("type=\"Float64\""), std::string::npos);
  EXPECT_EQ(ReadFileToString(Path("frames/z.vtp")).find("compressor=\"vtkZLibDataCompressor\"") == std::string::npos, false);
}

TEST_F(VtkOutput, CellArraysFieldStringsAndFloat32Points) {
  const Mesh ico = testing::Icosahedron();
  PolyDataFrame in;
  in.V_m = ico.V * 0.1;
  in.F = ico.F;
  in.cell_data.push_back({"region_id", Eigen::VectorXi::LinSpaced(20, 0, 19)});
  in.field_strings.push_back({"region_name", {"a", "b & <c>"}});
  VtpWriteOptions opt;
  opt.float32_points = true;
  WritePolyDataFrame(Path("c.vtp"), in, opt);
  const PolyDataFrame out = ReadPolyDataFrame(Path("c.vtp"));
  EXPECT_EQ(out.V_m, in.V_m.cast<float>().cast<double>());  // float32 rounding, nothing else
  EXPECT_NE(out.V_m, in.V_m);
  ASSERT_EQ(out.cell_data.size(), 1u);
  EXPECT_EQ(out.cell_data[0].values, in.cell_data[0].values);
  ASSERT_EQ(out.field_strings.size(), 2u);  // and "units"
  EXPECT_EQ(out.field_strings[0].name, "region_name");
  EXPECT_EQ(out.field_strings[0].values, in.field_strings[0].values);
  EXPECT_EQ(out.field_strings[1].name, "units");
  EXPECT_EQ(out.field_strings[1].values, std::vector<std::string>{"m"});
  EXPECT_NE(ReadFileToString(Path("c.vtp")).find("compressor=\"vtkZLibDataCompressor\""), std::string::npos);
  // One value per triangle, a name, and no clash with the reserved names.
  in.cell_data[0].values.resize(19);
  ExpectIoError([&] { WritePolyDataFrame(Path("bad.vtp"), in); }, {"bad.vtp", "cell_data/region_id", "per triangle"});
  in.cell_data.clear();
  in.field_strings.push_back({"units", {"mm"}});
  ExpectIoError([&] { WritePolyDataFrame(Path("bad.vtp"), in); }, {"bad.vtp", "field_data/units", "reserved"});
}

TEST_F(VtkOutput, FrameWithoutTimeOrArrays) {
  const Mesh cube = testing::UnitCube();
  WritePolyDataFrame(Path("c.vtp"), cube.V, cube.F, {});
  const PolyDataFrame fr = ReadPolyDataFrame(Path("c.vtp"));
  EXPECT_TRUE(std::isnan(fr.time_s));
  EXPECT_TRUE(fr.point_data.empty());
  EXPECT_EQ(fr.F.rows(), 12);
}

TEST_F(VtkOutput, FrameValidation) {
  const Mesh cube = testing::UnitCube();
  const std::string p = Path("bad.vtp");
  ExpectIoError([&] { WritePolyDataFrame(p, cube.V, cube.F, {{"p_Pa", Eigen::MatrixXd::Zero(7, 1)}}); },
                {"bad.vtp", "point_data/p_Pa", "7 rows", "(8)"});
  ExpectIoError([&] { WritePolyDataFrame(p, cube.V, cube.F, {{"uv", Eigen::MatrixXd::Zero(8, 2)}}); },
                {"1 or 3 components, got 2"});
  ExpectIoError([&] {
    WritePolyDataFrame(p, cube.V, cube.F, {{"a", Eigen::MatrixXd::Zero(8, 1)}, {"a", Eigen::MatrixXd::Zero(8, 1)}});
  }, {"duplicate"});
  ExpectIoError([&] { WritePolyDataFrame(p, cube.V, cube.F, {{"", Eigen::MatrixXd::Zero(8, 1)}}); }, {"no name"});
  Eigen::MatrixX3d V = cube.V;
  V(2, 1) = std::numeric_limits<double>::infinity();
  ExpectIoError([&] { WritePolyDataFrame(p, V, cube.F, {}); }, {"V_m", "non-finite"});
  auto F = cube.F;
  F(0, 0) = -1;
  ExpectIoError([&] { WritePolyDataFrame(p, cube.V, F, {}); }, {"F", "out of range"});
  EXPECT_FALSE(fs::exists(p));
  ExpectIoError([&] { ReadPolyDataFrame(Path("none.vtp")); }, {"none.vtp", "no such file"});
}

TEST_F(VtkOutput, PvdCollection) {
  const std::vector<PvdEntry> entries = {{0.0, "frames/f_000000.vtp"},
                                         {0.1, "frames/f_000001.vtp"},
                                         {1.0 / 3.0, "frames/R&D <1>.vtp"}};
  WritePvd(Path("simulation.pvd"), entries);
  const std::string text = ReadFileToString(Path("simulation.pvd"));
  EXPECT_NE(text.find("<VTKFile type=\"Collection\" version=\"0.1\""), std::string::npos) << text;
  EXPECT_NE(text.find("<DataSet timestep=\"0.1\" group=\"\" part=\"0\" file=\"frames/f_000001.vtp\"/>"),
            std::string::npos) << text;
  EXPECT_NE(text.find("file=\"frames/R&amp;D &lt;1&gt;.vtp\""), std::string::npos) << text;
  const std::vector<PvdEntry> back = ReadPvd(Path("simulation.pvd"));
  ASSERT_EQ(back.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(back[i].time_s, entries[i].time_s);  // exact decimals
    EXPECT_EQ(back[i].file, entries[i].file);
  }
  WritePvd(Path("empty.pvd"), {});
  EXPECT_TRUE(ReadPvd(Path("empty.pvd")).empty());
}

TEST_F(VtkOutput, PvdValidation) {
  ExpectIoError([&] { WritePvd(Path("a.pvd"), {{0.0, "a.vtp"}, {0.0, "b.vtp"}}); }, {"a.pvd", "entry 1", "increase strictly"});
  ExpectIoError([&] { WritePvd(Path("a.pvd"), {{std::nan(""), "a.vtp"}}); }, {"entry 0", "not finite"});
  ExpectIoError([&] { WritePvd(Path("a.pvd"), {{0.0, "/abs/a.vtp"}}); }, {"must be relative"});
  ExpectIoError([&] { WritePvd(Path("a.pvd"), {{0.0, ""}}); }, {"empty file name"});
  EXPECT_FALSE(fs::exists(Path("a.pvd")));
  WriteFileAtomically(Path("b.pvd"), "<VTKFile type=\"Collection\"><Collection><DataSet file=\"x.vtp\"/></Collection></VTKFile>");
  ExpectIoError([&] { ReadPvd(Path("b.pvd")); }, {"b.pvd", "DataSet 0", "no timestep"});
  WriteFileAtomically(Path("c.pvd"), "<VTKFile type=\"PolyData\"></VTKFile>");
  ExpectIoError([&] { ReadPvd(Path("c.pvd")); }, {"not a ParaView collection"});
}

}  // namespace
}  // namespace respira::data_io
