// Writing NIfTI and reading it back: voxels bit-exact, the affine to float32
// precision, the header fields the writer promises.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <unistd.h>

#include "respira/data_io/error.h"
#include "respira/data_io/nifti.h"

namespace rd = respira::data_io;
namespace fs = std::filesystem;

namespace {

std::string TempPath(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("respira_nifti_write_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return (dir / name).string();
}

// An oblique, anisotropic affine: rotation about an arbitrary axis, voxels
// 1.5 x 1.5 x 3 mm, origin off-centre (metres).
Eigen::Matrix4d Oblique() {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R * Eigen::Vector3d(0.0015, 0.0015, 0.003).asDiagonal();
  T.topRightCorner<3, 1>() = Eigen::Vector3d(-0.1234, 0.0567, 0.2);
  return T;
}

rd::Volume MakeVolume(int64_t nx, int64_t ny, int64_t nz, int64_t nt) {
  rd::Volume v;
  v.dims = {nx, ny, nz, nt};
  v.data.resize(static_cast<size_t>(nx * ny * nz * nt));
  v.T_ras_from_voxel = Oblique();
  v.frame_interval_s = nt > 1 ? 0.5 : 0.0;
  return v;
}

uint32_t Bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

void ExpectAffineWithinFloat32(const Eigen::Matrix4d& got, const Eigen::Matrix4d& want) {
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      // Stored in mm as float32: relative 2^-24 of the mm value, plus slack
      // for entries near zero.
      const double tol = std::abs(want(r, c)) * 1.2e-7 + 1e-12;
      EXPECT_NEAR(got(r, c), want(r, c), tol) << "(" << r << "," << c << ")";
    }
}

}  // namespace

TEST(NiftiWrite, Float32RoundTripIsBitExactIncludingNanAndInf) {
  for (const char* name : {"f.nii", "f.nii.gz"}) {
    SCOPED_TRACE(name);
    rd::Volume v = MakeVolume(5, 4, 3, 1);
    for (size_t i = 0; i < v.data.size(); ++i) v.data[i] = std::sin(static_cast<float>(i)) * 1e3f + 1e-7f;
    v.data[1] = std::numeric_limits<float>::quiet_NaN();
    v.data[2] = -std::numeric_limits<float>::infinity();
    v.data[3] = std::numeric_limits<float>::denorm_min();
    v.data[4] = -0.0f;
    const std::string p = TempPath(name);
    rd::WriteNifti(p, v);
    const rd::NiftiReadResult r = rd::ReadNiftiWithInfo(p);
    ASSERT_EQ(r.volume.data.size(), v.data.size());
    for (size_t i = 0; i < v.data.size(); ++i) EXPECT_EQ(Bits(r.volume.data[i]), Bits(v.data[i])) << i;
    EXPECT_EQ(r.header.datatype, 16);
    EXPECT_EQ(r.nan_count, 1);
    ExpectAffineWithinFloat32(r.volume.T_ras_from_voxel, v.T_ras_from_voxel);
    EXPECT_EQ(r.volume.affine_source, rd::AffineSource::kSform);
    EXPECT_EQ(r.header.sform_code, 2);
    EXPECT_EQ(r.header.qform_code, 2);
    EXPECT_EQ(r.header.xyzt_units, 2 | 8);
    EXPECT_EQ(r.header.space_unit, "mm");
    EXPECT_TRUE(r.warnings.empty());
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.volume.voxel_size_m[i], i < 2 ? 0.0015 : 0.003, 1e-9);
  }
}

TEST(NiftiWrite, QformAgreesWithSformForARigidAffine) {
  rd::Volume v = MakeVolume(3, 3, 3, 1);
  rd::NiftiWriteOptions o;
  o.xform_code = 1;
  const std::string p = TempPath("q.nii");
  rd::WriteNifti(p, v, o);
  // Read back through the qform only: patch sform_code (offset 254) to 0.
  std::vector<uint8_t> b;
  {
    FILE* f = std::fopen(p.c_str(), "rb");
    ASSERT_NE(f, nullptr);
    b.resize(static_cast<size_t>(fs::file_size(p)));
    ASSERT_EQ(std::fread(b.data(), 1, b.size(), f), b.size());
    std::fclose(f);
  }
  EXPECT_EQ(b[254], 1);  // sform_code 1 (scanner), little-endian
  b[254] = 0;
  const rd::NiftiReadResult q = rd::ReadNiftiFromMemory(b.data(), b.size(), "q.nii");
  EXPECT_EQ(q.volume.affine_source, rd::AffineSource::kQform);
  EXPECT_EQ(q.header.qform_code, 1);
  EXPECT_LT((q.volume.T_ras_from_voxel - v.T_ras_from_voxel).cwiseAbs().maxCoeff(), 1e-8);  // 10 nm
  // A reflection (det < 0) is carried by qfac.
  v.T_ras_from_voxel.col(0) *= -1;
  rd::WriteNifti(p, v, o);
  rd::NiftiReadResult r = rd::ReadNiftiWithInfo(p);
  EXPECT_LT(r.header.pixdim[0], 0);
}

TEST(NiftiWrite, LabelMapsUint8AndInt16FourD) {
  for (int dt : {2, 4}) {
    SCOPED_TRACE(dt);
    rd::Volume v = MakeVolume(4, 3, 2, 3);
    for (size_t i = 0; i < v.data.size(); ++i) v.data[i] = dt == 2 ? static_cast<float>(i % 256) : static_cast<float>(static_cast<int>(i) * 97 - 1000);
    v.datatype = dt;  // options.datatype 0: taken from the volume
    const std::string p = TempPath("labels" + std::to_string(dt) + ".nii.gz");
    rd::WriteNifti(p, v);
    const rd::NiftiReadResult r = rd::ReadNiftiWithInfo(p);
    EXPECT_EQ(r.header.datatype, dt);
    EXPECT_EQ(r.volume.data, v.data);
    EXPECT_EQ(r.volume.nt(), 3);
    EXPECT_EQ(r.header.dim[0], 4);
    EXPECT_DOUBLE_EQ(r.volume.frame_interval_s, 0.5);
  }
}

TEST(NiftiWrite, RejectsValuesTheTypeCannotHold) {
  rd::Volume v = MakeVolume(2, 2, 2, 1);
  v.data[5] = 300;
  rd::NiftiWriteOptions o;
  o.datatype = 2;
  EXPECT_THROW(rd::WriteNifti(TempPath("bad.nii"), v, o), rd::IoError);
  v.data[5] = 2.5f;
  o.datatype = 4;
  EXPECT_THROW(rd::WriteNifti(TempPath("bad.nii"), v, o), rd::IoError);
  v.data[5] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(rd::WriteNifti(TempPath("bad.nii"), v, o), rd::IoError);
  EXPECT_FALSE(fs::exists(TempPath("bad.nii")));  // nothing half-written
  o.datatype = 64;
  EXPECT_THROW(rd::WriteNifti(TempPath("bad.nii"), v, o), rd::IoError);
}

TEST(NiftiWrite, RejectsInvalidVolumesAndNames) {
  rd::Volume v = MakeVolume(2, 2, 2, 1);
  EXPECT_THROW(rd::WriteNifti(TempPath("x.img"), v), rd::IoError);
  rd::Volume w = v;
  w.data.pop_back();
  EXPECT_THROW(rd::WriteNifti(TempPath("x.nii"), w), rd::IoError);
  w = v;
  w.T_ras_from_voxel(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(rd::WriteNifti(TempPath("x.nii"), w), rd::IoError);
  w = v;
  w.T_ras_from_voxel.col(2).setZero();
  EXPECT_THROW(rd::WriteNifti(TempPath("x.nii"), w), rd::IoError);
  w = v;
  w.dims = {2, 2, 2, 0};
  EXPECT_THROW(rd::WriteNifti(TempPath("x.nii"), w), rd::IoError);
  EXPECT_THROW(rd::WriteNifti("/nonexistent-dir/x.nii", v), rd::IoError);
}

TEST(NiftiWrite, OverwritesAtomically) {
  rd::Volume v = MakeVolume(2, 2, 2, 1);
  const std::string p = TempPath("over.nii");
  rd::WriteNifti(p, v);
  v.data.assign(v.data.size(), 7.0f);
  rd::WriteNifti(p, v);
  EXPECT_EQ(rd::ReadNifti(p).data, v.data);
  for (const auto& e : fs::directory_iterator(fs::path(p).parent_path()))
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
}
