// Reading the real NIfTI files of tests/data/nifti (from nibabel's and
// nifti-rs's test data) and asserting the values nibabel reports (truth.json).
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "respira/data_io/error.h"
#include "respira/data_io/nifti.h"

namespace rd = respira::data_io;

namespace {

const std::string kDir = std::string(RESPIRA_TEST_DATA_DIR) + "/nifti/";

nlohmann::json Truth() {
  std::ifstream in(kDir + "truth.json");
  return nlohmann::json::parse(in);
}

std::vector<uint8_t> Bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

void PutBigEndianI16(std::vector<uint8_t>* b, size_t off, int16_t v) {
  (*b)[off] = static_cast<uint8_t>((static_cast<uint16_t>(v) >> 8) & 0xff);
  (*b)[off + 1] = static_cast<uint8_t>(static_cast<uint16_t>(v) & 0xff);
}

}  // namespace

// Every non-malformed file of truth.json: shape, datatype, voxel size, affine
// source and matrix, scaled sum and NaN count, as nibabel reports them.
TEST(NiftiRead, MatchesNibabelTruthForEveryFile) {
  const nlohmann::json truth = Truth();
  int checked = 0;
  for (const auto& [name, t] : truth.items()) {
    if (t.contains("error")) continue;
    SCOPED_TRACE(name);
    const rd::NiftiReadResult r = rd::ReadNiftiWithInfo(kDir + name);
    const rd::Volume& v = r.volume;
    EXPECT_EQ(r.header.version, t["format"] == "nifti2" ? 2 : 1);
    const auto shape = t["shape"].get<std::vector<int64_t>>();
    for (size_t i = 0; i < 4; ++i) EXPECT_EQ(v.dims[i], i < shape.size() ? shape[i] : 1) << "axis " << i;
    EXPECT_EQ(v.datatype, t["datatype"].get<int>());
    EXPECT_EQ(r.header.datatype, t["datatype"].get<int>());
    const auto vs = t["voxel_size_m"].get<std::vector<double>>();
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(v.voxel_size_m[i], vs[static_cast<size_t>(i)], 1e-12);
    EXPECT_STREQ(rd::AffineSourceToString(v.affine_source), t["affine_source"].get<std::string>().c_str());
    if (t.contains("affine_ras_m")) {
      const auto a = t["affine_ras_m"].get<std::vector<double>>();
      for (int row = 0; row < 4; ++row)
        for (int c = 0; c < 4; ++c)
          EXPECT_NEAR(v.T_ras_from_voxel(row, c), a[static_cast<size_t>(4 * row + c)], 1e-9)
              << "(" << row << "," << c << ")";
    }
    const double sum = t["scaled_sum"].get<double>();
    // The double-precision sum of the scaled values, and the sum of the stored
    // floats: both within 1e-9 relative of nibabel's float64 sum.
    EXPECT_NEAR(r.scaled_sum, sum, 1e-9 * std::abs(sum));
    EXPECT_NEAR(rd::SumIgnoringNaN(v), sum, 1e-9 * std::abs(sum));
    EXPECT_EQ(r.nan_count, t["nan_count"].get<int64_t>());
    EXPECT_EQ(rd::CountNaN(v), t["nan_count"].get<int64_t>());
    EXPECT_EQ(static_cast<int64_t>(v.data.size()), v.dims[0] * v.dims[1] * v.dims[2] * v.dims[3]);
    ++checked;
  }
  EXPECT_EQ(checked, 13);
}

TEST(NiftiRead, BigEndianInt16) {
  const rd::NiftiReadResult r = rd::ReadNiftiWithInfo(kDir + "anatomical.nii");
  EXPECT_EQ(r.header.byte_order, rd::NiftiByteOrder::kBigEndian);
  EXPECT_STREQ(rd::NiftiByteOrderToString(r.header.byte_order), "big");
  EXPECT_EQ(r.header.datatype_name, "int16");
  EXPECT_EQ(r.header.space_unit, "mm");
  EXPECT_DOUBLE_EQ(r.scaled_sum, 284166082.0);  // integers: exact
  // The same header byte order for a little-endian file.
  EXPECT_EQ(rd::ReadNiftiHeader(kDir + "datatypes/int16.nii").byte_order, rd::NiftiByteOrder::kLittleEndian);
}

TEST(NiftiRead, ScalingSlopeInterceptApplied) {
  const rd::NiftiReadResult r = rd::ReadNiftiWithInfo(kDir + "functional.nii");
  EXPECT_TRUE(r.header.scaling_applied);
  EXPECT_NEAR(r.header.scl_slope, 0.07540696859359741, 1e-15);
  EXPECT_NEAR(r.header.scl_inter, 3100.76171875, 1e-12);
  // Every value is raw * slope + inter, so (value - inter) / slope is an integer.
  for (size_t i = 0; i < r.volume.data.size(); i += 97) {
    const double raw = (r.volume.data[i] - r.header.scl_inter) / r.header.scl_slope;
    EXPECT_NEAR(raw, std::round(raw), 0.05) << i;
  }
}

TEST(NiftiRead, FourDimensionalFrames) {
  const rd::NiftiReadResult r = rd::ReadNiftiWithInfo(kDir + "functional.nii");
  const rd::Volume& v = r.volume;
  ASSERT_EQ(v.nt(), 20);
  EXPECT_EQ(v.VoxelsPerFrame(), 17 * 21 * 3);
  EXPECT_DOUBLE_EQ(v.frame_interval_s, 2.0);  // pixdim[4] = 2, time unit s
  // at() addresses frame t at offset t * VoxelsPerFrame().
  EXPECT_EQ(v.at(3, 4, 1, 7), v.data[static_cast<size_t>(3 + 17 * (4 + 21 * (1 + 3 * 7)))]);
  // Frames differ (a real time series), and their sums add up to the total.
  double total = 0, f0 = 0, f1 = 0;
  for (int64_t t = 0; t < v.nt(); ++t)
    for (int64_t k = 0; k < v.nz(); ++k)
      for (int64_t j = 0; j < v.ny(); ++j)
        for (int64_t i = 0; i < v.nx(); ++i) {
          total += v.at(i, j, k, t);
          if (t == 0) f0 += v.at(i, j, k, t);
          if (t == 1) f1 += v.at(i, j, k, t);
        }
  EXPECT_NE(f0, f1);
  EXPECT_NEAR(total, 77913290.36292362, 1e-6 * 77913290.36292362);
  EXPECT_EQ(rd::ReadNifti(kDir + "example4d.nii.gz").nt(), 2);
}

TEST(NiftiRead, HdrImgPairWithoutTransformAndZeroSlope) {
  std::vector<std::string> warnings;
  const rd::Volume v = rd::ReadNifti(kDir + "minimal.hdr", {}, &warnings);
  EXPECT_EQ(v.affine_source, rd::AffineSource::kNone);
  // respira's documented fallback: pixdim scaling, voxel (0,0,0) at the origin.
  Eigen::Matrix4d expected = Eigen::Matrix4d::Identity();
  expected.diagonal().head<3>().setConstant(0.003);
  EXPECT_TRUE(v.T_ras_from_voxel.isApprox(expected, 1e-12)) << v.T_ras_from_voxel;
  // scl_slope 0 means no scaling: the sum of raw uint8 values.
  EXPECT_DOUBLE_EQ(rd::SumIgnoringNaN(v), 1290240.0);
  // xyzt_units 0: read as mm with a warning.
  ASSERT_FALSE(warnings.empty());
  EXPECT_NE(warnings[0].find("read as mm"), std::string::npos) << warnings[0];
  // Given the .img, the reader finds the .hdr; the single-file twin agrees.
  const rd::Volume from_img = rd::ReadNifti(kDir + "minimal.img");
  const rd::Volume single = rd::ReadNifti(kDir + "minimal.nii.gz");
  EXPECT_EQ(from_img.data, v.data);
  EXPECT_EQ(single.data, v.data);
  const rd::NiftiHeaderInfo h = rd::ReadNiftiHeader(kDir + "minimal.hdr");
  EXPECT_FALSE(h.single_file);
  EXPECT_EQ(h.byte_order, rd::NiftiByteOrder::kBigEndian);
}

TEST(NiftiRead, Nifti2Gzip) {
  const rd::NiftiReadResult r = rd::ReadNiftiWithInfo(kDir + "example_nifti2.nii.gz");
  EXPECT_EQ(r.header.version, 2);
  EXPECT_EQ(r.volume.nt(), 2);
  EXPECT_EQ(r.header.sform_code, 1);
  // Same acquisition geometry as example4d (NIfTI-1), read from doubles.
  const rd::NiftiHeaderInfo h1 = rd::ReadNiftiHeader(kDir + "example4d.nii.gz");
  EXPECT_TRUE(r.header.T_ras_from_voxel.isApprox(h1.T_ras_from_voxel, 1e-12));
}

TEST(NiftiRead, HeaderOnlyLeavesDataEmpty) {
  rd::NiftiReadOptions o;
  o.read_data = false;
  const rd::Volume v = rd::ReadNifti(kDir + "example4d.nii.gz", o);
  EXPECT_TRUE(v.data.empty());
  EXPECT_EQ(v.nx(), 128);
  const rd::NiftiHeaderInfo h = rd::ReadNiftiHeader(kDir + "example4d.nii.gz");
  EXPECT_EQ(h.vox_offset, 416);  // an extension sits between header and data
  EXPECT_EQ(h.data_bytes, 128u * 96 * 24 * 2 * 2);
}

TEST(NiftiRead, LpsIsRasWithXAndYNegated) {
  const rd::Volume v = rd::ReadNifti(kDir + "anatomical.nii");
  const Eigen::Matrix4d lps = v.T_lps_from_voxel();
  EXPECT_NEAR(lps(0, 0), 0.002, 1e-15);   // RAS -0.002
  EXPECT_NEAR(lps(0, 3), -0.032, 1e-15);  // RAS 0.032
  EXPECT_NEAR(lps(1, 3), 0.04, 1e-15);    // RAS -0.04
  EXPECT_NEAR(lps(2, 3), -0.016, 1e-15);  // z unchanged
  EXPECT_TRUE(rd::ReadNiftiHeader(kDir + "anatomical.nii").T_lps_from_voxel().isApprox(lps, 1e-15));
}

// With sform_code patched to 0 the qform is used: for anatomical.nii the
// quaternion (0, 1, 0) with qfac -1 gives exactly the sform of the file.
TEST(NiftiRead, QformUsedWhenSformCodeIsZero) {
  std::vector<uint8_t> b = Bytes(kDir + "anatomical.nii");
  PutBigEndianI16(&b, 254, 0);  // sform_code
  const rd::NiftiReadResult q = rd::ReadNiftiFromMemory(b.data(), b.size(), "anatomical-qform.nii");
  EXPECT_EQ(q.volume.affine_source, rd::AffineSource::kQform);
  const rd::Volume s = rd::ReadNifti(kDir + "anatomical.nii");
  EXPECT_TRUE(q.volume.T_ras_from_voxel.isApprox(s.T_ras_from_voxel, 1e-12)) << q.volume.T_ras_from_voxel;
  EXPECT_EQ(q.volume.data, s.data);
  // Neither code set: the pixdim fallback (mm -> m), with no rotation.
  PutBigEndianI16(&b, 252, 0);  // qform_code
  const rd::NiftiReadResult n = rd::ReadNiftiFromMemory(b.data(), b.size(), "anatomical-none.nii");
  EXPECT_EQ(n.volume.affine_source, rd::AffineSource::kNone);
  EXPECT_TRUE(n.volume.T_ras_from_voxel.isApprox(
      Eigen::Vector4d(0.002, 0.002, 0.002, 1).asDiagonal().toDenseMatrix(), 1e-15));
}

// issue 8 item 3: a negative pixdim in a qform-only file must not mirror the
// axis. anatomical.nii with sform_code 0 and pixdim[1] = -2: nibabel 5.0.0
// (nib.load(...).affine, computed once) warns "pixdim[1,2,3] should be
// positive; setting to abs of pixdim values" and gives, in mm,
//   [[-2, 0, 0, 32], [0, 2, 0, -40], [0, 0, 2, -16], [0, 0, 0, 1]]
// (the clean file's qform).
TEST(NiftiRead, NegativePixdimInQformOnlyFileIsTakenAbsoluteAsNibabel) {
  std::vector<uint8_t> b = Bytes(kDir + "anatomical.nii");
  PutBigEndianI16(&b, 254, 0);  // sform_code
  b[80] ^= 0x80;  // pixdim[1] (big-endian float32 at 80): its sign bit, 2 -> -2
  const rd::NiftiReadResult q = rd::ReadNiftiFromMemory(b.data(), b.size(), "negative-pixdim.nii");
  ASSERT_EQ(q.volume.affine_source, rd::AffineSource::kQform);
  EXPECT_EQ(q.header.pixdim[1], -2.0);
  Eigen::Matrix4d nibabel_mm;
  nibabel_mm << -2, 0, 0, 32, 0, 2, 0, -40, 0, 0, 2, -16, 0, 0, 0, 1;
  Eigen::Matrix4d expected_m = nibabel_mm;
  expected_m.topRows<3>() *= 1e-3;
  EXPECT_TRUE(q.volume.T_ras_from_voxel.isApprox(expected_m, 1e-12)) << q.volume.T_ras_from_voxel;
  bool warned = false;
  for (const std::string& w : q.warnings) warned |= w.find("pixdim[1..3]") != std::string::npos &&
                                                      w.find("absolute") != std::string::npos &&
                                                      w.find("negative-pixdim.nii") != std::string::npos;
  EXPECT_TRUE(warned) << ::testing::PrintToString(q.warnings);
  for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(q.volume.voxel_size_m[k], 0.002);
}

// issue 8 item 9: the progress callback sees the voxel bytes grow to the
// header's total, once per MiB chunk and at the end; the data are unchanged.
TEST(NiftiRead, ProgressCallbackCountsTheVoxelBytes) {
  std::vector<std::pair<uint64_t, uint64_t>> calls;
  rd::NiftiReadOptions o;
  o.progress = [&](uint64_t done, uint64_t total) { calls.emplace_back(done, total); };
  const rd::NiftiReadResult r = rd::ReadNiftiWithInfo(kDir + "example4d.nii.gz", o);
  const uint64_t total = r.header.data_bytes;
  ASSERT_GT(total, uint64_t(1) << 20);  // several chunks
  ASSERT_EQ(calls.size(), (total + (uint64_t(1) << 20) - 1) >> 20);
  for (size_t i = 0; i < calls.size(); ++i) {
    EXPECT_EQ(calls[i].second, total);
    EXPECT_EQ(calls[i].first, std::min<uint64_t>(total, (i + 1) << 20)) << i;
  }
  EXPECT_EQ(r.volume.data, rd::ReadNifti(kDir + "example4d.nii.gz").data);
  // Header-only reads report nothing.
  calls.clear();
  o.read_data = false;
  rd::ReadNiftiWithInfo(kDir + "example4d.nii.gz", o);
  EXPECT_TRUE(calls.empty());
}

TEST(NiftiRead, MemoryReadOfGzipMatchesFileRead) {
  const std::vector<uint8_t> b = Bytes(kDir + "example4d.nii.gz");
  const rd::NiftiReadResult m = rd::ReadNiftiFromMemory(b.data(), b.size(), "example4d.nii.gz");
  const rd::NiftiReadResult f = rd::ReadNiftiWithInfo(kDir + "example4d.nii.gz");
  EXPECT_EQ(m.volume.data, f.volume.data);
  EXPECT_DOUBLE_EQ(m.scaled_sum, 101985356.0);
}

TEST(NiftiRead, MissingFileAndDirectory) {
  EXPECT_THROW(rd::ReadNifti(kDir + "no-such.nii"), rd::IoError);
  EXPECT_THROW(rd::ReadNifti(kDir + "datatypes"), rd::IoError);
}
