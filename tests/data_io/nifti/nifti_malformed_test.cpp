// Headers built byte by byte (NIfTI-1/2, both byte orders) with analytic
// expectations, and every kind of bad input: each must give an IoError that
// names the file and the field, before any large allocation.
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include "respira/data_io/error.h"
#include "respira/data_io/nifti.h"

namespace rd = respira::data_io;
namespace fs = std::filesystem;

namespace {

const std::string kDir = std::string(RESPIRA_TEST_DATA_DIR) + "/nifti/";

// A description of a header; Build() lays it out as NIfTI-1 or NIfTI-2.
struct Spec {
  int version = 1;
  bool big_endian = false;
  bool single = true;
  std::array<int64_t, 8> dim{3, 2, 3, 4, 1, 1, 1, 1};
  int datatype = 16;
  int bitpix = 32;
  std::array<double, 8> pixdim{1, 1, 1, 1, 1, 1, 1, 1};
  double vox_offset = -1;  // -1: 352/544 for single files, 0 for pairs
  double slope = 1, inter = 0;
  int xyzt_units = 2 | 8;  // mm, s
  int qform_code = 0, sform_code = 1;
  std::array<double, 6> quat{0, 0, 0, 0, 0, 0};  // b, c, d, qoffset x, y, z
  std::array<std::array<double, 4>, 3> srow{{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}}};
};

class Writer {
 public:
  Writer(std::vector<uint8_t>* b, bool big) : b_(b), big_(big) {}
  template <typename T>
  void Put(size_t off, T v) {
    uint8_t x[sizeof(T)];
    std::memcpy(x, &v, sizeof(T));  // host is little-endian (x86)
    for (size_t i = 0; i < sizeof(T); ++i) (*b_)[off + i] = big_ ? x[sizeof(T) - 1 - i] : x[i];
  }

 private:
  std::vector<uint8_t>* b_;
  bool big_;
};

std::vector<uint8_t> BuildHeader(const Spec& s) {
  const size_t n = s.version == 1 ? 348 : 540;
  std::vector<uint8_t> b(n, 0);
  Writer w(&b, s.big_endian);
  const double off = s.vox_offset != -1 ? s.vox_offset : (s.single ? (s.version == 1 ? 352 : 544) : 0);
  if (s.version == 1) {
    w.Put<int32_t>(0, 348);
    for (int i = 0; i < 8; ++i) w.Put<int16_t>(40 + 2 * i, static_cast<int16_t>(s.dim[i]));
    w.Put<int16_t>(70, static_cast<int16_t>(s.datatype));
    w.Put<int16_t>(72, static_cast<int16_t>(s.bitpix));
    for (int i = 0; i < 8; ++i) w.Put<float>(76 + 4 * i, static_cast<float>(s.pixdim[i]));
    w.Put<float>(108, static_cast<float>(off));
    w.Put<float>(112, static_cast<float>(s.slope));
    w.Put<float>(116, static_cast<float>(s.inter));
    b[123] = static_cast<uint8_t>(s.xyzt_units);
    w.Put<int16_t>(252, static_cast<int16_t>(s.qform_code));
    w.Put<int16_t>(254, static_cast<int16_t>(s.sform_code));
    for (int i = 0; i < 6; ++i) w.Put<float>(256 + 4 * i, static_cast<float>(s.quat[i]));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) w.Put<float>(280 + 16 * r + 4 * c, static_cast<float>(s.srow[r][c]));
    std::memcpy(b.data() + 344, s.single ? "n+1\0" : "ni1\0", 4);
  } else {
    w.Put<int32_t>(0, 540);
    std::memcpy(b.data() + 4, s.single ? "n+2\0\r\n\032\n" : "ni2\0\r\n\032\n", 8);
    w.Put<int16_t>(12, static_cast<int16_t>(s.datatype));
    w.Put<int16_t>(14, static_cast<int16_t>(s.bitpix));
    for (int i = 0; i < 8; ++i) w.Put<int64_t>(16 + 8 * i, s.dim[i]);
    for (int i = 0; i < 8; ++i) w.Put<double>(104 + 8 * i, s.pixdim[i]);
    w.Put<int64_t>(168, static_cast<int64_t>(off));
    w.Put<double>(176, s.slope);
    w.Put<double>(184, s.inter);
    w.Put<int32_t>(344, s.qform_code);
    w.Put<int32_t>(348, s.sform_code);
    for (int i = 0; i < 6; ++i) w.Put<double>(352 + 8 * i, s.quat[i]);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) w.Put<double>(400 + 32 * r + 8 * c, s.srow[r][c]);
    w.Put<int32_t>(500, s.xyzt_units);
  }
  return b;
}

template <typename T>
std::vector<uint8_t> Payload(const std::vector<T>& v, bool big) {
  std::vector<uint8_t> b(v.size() * sizeof(T));
  Writer w(&b, big);
  for (size_t i = 0; i < v.size(); ++i) w.Put<T>(i * sizeof(T), v[i]);
  return b;
}

// A single file: header, zero padding up to vox_offset, payload.
std::vector<uint8_t> BuildFile(const Spec& s, const std::vector<uint8_t>& payload) {
  std::vector<uint8_t> b = BuildHeader(s);
  // Data at vox_offset when that is a sane layout, else right after the header
  // (the tests of bad offsets only need the header to say it).
  const size_t dflt = s.version == 1 ? 352 : 544;
  const bool sane = std::isfinite(s.vox_offset) && s.vox_offset >= static_cast<double>(dflt) &&
                    s.vox_offset == std::floor(s.vox_offset);
  b.resize(sane ? static_cast<size_t>(s.vox_offset) : dflt, 0);
  b.insert(b.end(), payload.begin(), payload.end());
  return b;
}

std::string TempPath(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("respira_nifti_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return (dir / name).string();
}

void WriteBytes(const std::string& path, const std::vector<uint8_t>& b) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

void WriteGz(const std::string& path, const std::vector<uint8_t>& b) {
  gzFile f = gzopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(gzwrite(f, b.data(), static_cast<unsigned>(b.size())), static_cast<int>(b.size()));
  gzclose(f);
}

std::vector<uint8_t> ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

std::vector<uint8_t> Gunzip(const std::string& path) {
  gzFile f = gzopen(path.c_str(), "rb");
  std::vector<uint8_t> out;
  uint8_t buf[65536];
  int n;
  while ((n = gzread(f, buf, sizeof buf)) > 0) out.insert(out.end(), buf, buf + n);
  gzclose(f);
  return out;
}

// Expects an IoError whose message contains every fragment.
template <typename F>
void ExpectIoError(F&& f, const std::vector<std::string>& fragments) {
  try {
    f();
    ADD_FAILURE() << "no IoError thrown";
  } catch (const rd::IoError& e) {
    for (const auto& s : fragments) EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << e.what();
  }
}

rd::NiftiReadResult ReadMem(const std::vector<uint8_t>& b, const rd::NiftiReadOptions& o = {}) {
  return rd::ReadNiftiFromMemory(b.data(), b.size(), "mem.nii", o);
}

std::vector<float> Ramp(size_t n) {
  std::vector<float> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = 0.5f * static_cast<float>(i) - 3.0f;
  return v;
}

}  // namespace

// ---- well-formed synthetic headers

TEST(NiftiSynthetic, BothByteOrdersBothVersionsGiveTheSameVoxels) {
  const std::vector<float> vals = Ramp(24);
  for (int version : {1, 2})
    for (bool big : {false, true}) {
      SCOPED_TRACE("version " + std::to_string(version) + (big ? " big" : " little"));
      Spec s;
      s.version = version;
      s.big_endian = big;
      const rd::NiftiReadResult r = ReadMem(BuildFile(s, Payload(vals, big)));
      EXPECT_EQ(r.header.version, version);
      EXPECT_EQ(r.header.byte_order, big ? rd::NiftiByteOrder::kBigEndian : rd::NiftiByteOrder::kLittleEndian);
      EXPECT_EQ(r.volume.data, vals);
      EXPECT_EQ(r.volume.at(1, 2, 3), vals[1 + 2 * (2 + 3 * 3)]);
    }
}

TEST(NiftiSynthetic, EveryIntegerDatatypeWithScaling) {
  auto check = [](auto tag, int code, int bits) {
    using T = decltype(tag);
    std::vector<T> raw(24);
    for (size_t i = 0; i < raw.size(); ++i) raw[i] = static_cast<T>(i * 5);
    Spec s;
    s.datatype = code;
    s.bitpix = bits;
    s.slope = 0.5;
    s.inter = -2;
    s.big_endian = true;
    const rd::NiftiReadResult r = ReadMem(BuildFile(s, Payload(raw, true)));
    double expected_sum = 0;
    for (size_t i = 0; i < raw.size(); ++i) {
      const double v = 0.5 * static_cast<double>(raw[i]) - 2;
      EXPECT_EQ(r.volume.data[i], static_cast<float>(v)) << code << " " << i;
      expected_sum += v;
    }
    EXPECT_DOUBLE_EQ(r.scaled_sum, expected_sum) << code;
  };
  check(uint8_t{}, 2, 8);
  check(int8_t{}, 256, 8);
  check(int16_t{}, 4, 16);
  check(uint16_t{}, 512, 16);
  check(int32_t{}, 8, 32);
  check(uint32_t{}, 768, 32);
  check(int64_t{}, 1024, 64);
  check(uint64_t{}, 1280, 64);
  check(double{}, 64, 64);
  check(float{}, 16, 32);
}

TEST(NiftiSynthetic, SlopeZeroOrNonFiniteMeansNoScaling) {
  const std::vector<int16_t> raw{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24};
  for (double slope : {0.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    Spec s;
    s.datatype = 4;
    s.bitpix = 16;
    s.slope = slope;
    s.inter = 100;  // ignored with the slope
    const rd::NiftiReadResult r = ReadMem(BuildFile(s, Payload(raw, false)));
    EXPECT_FALSE(r.header.scaling_applied);
    EXPECT_DOUBLE_EQ(r.scaled_sum, 300.0);
  }
}

TEST(NiftiSynthetic, NanVoxelsCountedAndSkippedInSum) {
  std::vector<float> vals = Ramp(24);
  vals[3] = std::numeric_limits<float>::quiet_NaN();
  vals[7] = std::numeric_limits<float>::quiet_NaN();
  double expected = 0;
  for (float v : vals)
    if (!std::isnan(v)) expected += v;
  const rd::NiftiReadResult r = ReadMem(BuildFile(Spec{}, Payload(vals, false)));
  EXPECT_EQ(r.nan_count, 2);
  EXPECT_DOUBLE_EQ(r.scaled_sum, expected);
}

// qform: a rotation of 90 degrees about z (b=c=0, d=sin(45deg)), qfac -1,
// pixdim 2 x 3 x 4 mm, offset (10, 20, 30) mm.
TEST(NiftiSynthetic, QformQuaternionWithQfac) {
  for (int version : {1, 2}) {
    Spec s;
    s.version = version;
    s.sform_code = 0;
    s.qform_code = 1;
    s.pixdim = {-1, 2, 3, 4, 1, 1, 1, 1};
    s.quat = {0, 0, std::sqrt(0.5), 10, 20, 30};
    const rd::NiftiReadResult r = ReadMem(BuildFile(s, Payload(Ramp(24), false)));
    EXPECT_EQ(r.volume.affine_source, rd::AffineSource::kQform);
    Eigen::Matrix4d expected;
    // R = [[0,-1,0],[1,0,0],[0,0,1]] times diag(2, 3, -4), in metres.
    expected << 0, -0.003, 0, 0.010,  //
        0.002, 0, 0, 0.020,           //
        0, 0, -0.004, 0.030,          //
        0, 0, 0, 1;
    EXPECT_TRUE(r.volume.T_ras_from_voxel.isApprox(expected, 1e-7)) << r.volume.T_ras_from_voxel;
    EXPECT_NEAR((r.volume.T_ras_from_voxel - expected).cwiseAbs().maxCoeff(), 0, 1e-9);
  }
}

TEST(NiftiSynthetic, UnitsMetresMicronsAndTime) {
  Spec s;
  s.dim = {4, 2, 3, 4, 2, 1, 1, 1};
  s.pixdim = {1, 2, 2, 2, 250, 1, 1, 1};
  s.srow = {{{2, 0, 0, 5}, {0, 2, 0, 6}, {0, 0, 2, 7}}};
  s.xyzt_units = 3 | 16;  // um, ms
  rd::NiftiReadResult r = ReadMem(BuildFile(s, Payload(Ramp(48), false)));
  EXPECT_NEAR(r.volume.voxel_size_m[0], 2e-6, 1e-18);
  EXPECT_NEAR(r.volume.T_ras_from_voxel(0, 3), 5e-6, 1e-18);
  EXPECT_NEAR(r.volume.frame_interval_s, 0.25, 1e-15);
  EXPECT_EQ(r.volume.nt(), 2);
  s.xyzt_units = 1 | 8;  // m, s
  r = ReadMem(BuildFile(s, Payload(Ramp(48), false)));
  EXPECT_DOUBLE_EQ(r.volume.voxel_size_m[0], 2.0);
  EXPECT_DOUBLE_EQ(r.volume.frame_interval_s, 250.0);
  EXPECT_TRUE(r.warnings.empty());
  s.xyzt_units = 0;  // unknown: mm, with a warning
  r = ReadMem(BuildFile(s, Payload(Ramp(48), false)));
  EXPECT_DOUBLE_EQ(r.volume.voxel_size_m[0], 0.002);
  EXPECT_DOUBLE_EQ(r.volume.frame_interval_s, 0.0);
  ASSERT_EQ(r.warnings.size(), 2u);  // space unit, and no time unit for 4D
}

TEST(NiftiSynthetic, HdrImgGzPairInBigEndianNifti2) {
  Spec s;
  s.version = 2;
  s.single = false;
  s.big_endian = true;
  const std::vector<float> vals = Ramp(24);
  const std::string hdr = TempPath("pair2.hdr.gz");
  WriteGz(hdr, BuildHeader(s));
  WriteGz(TempPath("pair2.img.gz"), Payload(vals, true));
  EXPECT_EQ(rd::ReadNifti(hdr).data, vals);
  EXPECT_EQ(rd::ReadNifti(TempPath("pair2.img.gz")).data, vals);
  // Missing .img: a clear error naming it.
  const std::string lone = TempPath("lone.hdr");
  WriteBytes(lone, BuildHeader(s));
  ExpectIoError([&] { rd::ReadNifti(lone); }, {"lone.hdr", "lone.img", "does not exist"});
}

// example4d's sform and qform describe nearly the same oblique geometry.
TEST(NiftiSynthetic, Example4dQformCloseToSform) {
  std::vector<uint8_t> b = Gunzip(kDir + "example4d.nii.gz");
  const Eigen::Matrix4d sform = ReadMem(b).volume.T_ras_from_voxel;
  b[254] = 0;  // sform_code, little-endian int16
  b[255] = 0;
  const rd::NiftiReadResult q = ReadMem(b);
  EXPECT_EQ(q.volume.affine_source, rd::AffineSource::kQform);
  EXPECT_LT((q.volume.T_ras_from_voxel - sform).cwiseAbs().maxCoeff(), 1e-6);  // < 1 um
  EXPECT_GT((q.volume.T_ras_from_voxel - sform).cwiseAbs().maxCoeff(), 0.0);   // but not equal
}

// ---- bad input

TEST(NiftiMalformed, EveryShippedCrashFileGivesAClearError) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(kDir + "malformed")) {
    SCOPED_TRACE(e.path().string());
    ExpectIoError([&] { rd::ReadNifti(e.path().string()); }, {e.path().filename().string()});
    const std::vector<uint8_t> b = ReadBytes(e.path().string());
    EXPECT_THROW(rd::ParseNiftiHeader(b.data(), b.size(), "x"), rd::IoError);
    EXPECT_THROW(ReadMem(b), rd::IoError);
    ++n;
  }
  EXPECT_EQ(n, 5);
  // The two that nibabel rejects for their datatype fail on sizeof_hdr here,
  // which respira checks first.
  ExpectIoError([&] { rd::ReadNifti(kDir + "malformed/crash-1.nii"); }, {"sizeof_hdr", "is 0"});
}

TEST(NiftiMalformed, SizeCapRejectsForgedHeaderBeforeAllocation) {
  Spec s;
  s.version = 2;
  s.dim = {3, 10000, 10000, 10000, 1, 1, 1, 1};  // 10^12 voxels
  const std::vector<uint8_t> h = BuildFile(s, {});
  ExpectIoError([&] { rd::ParseNiftiHeader(h.data(), h.size(), "forged.nii"); },
                {"forged.nii", "dim", "limit of 4294967296 bytes"});
  ExpectIoError([&] { ReadMem(h); }, {"limit"});
  const std::string gz = TempPath("forged.nii.gz");
  WriteGz(gz, h);
  ExpectIoError([&] { rd::ReadNifti(gz); }, {"forged.nii.gz", "limit"});
  ExpectIoError([&] { rd::ReadNiftiHeader(gz); }, {"limit"});
  // The cap is settable.
  Spec small;
  const std::vector<uint8_t> ok = BuildFile(small, Payload(Ramp(24), false));
  rd::NiftiReadOptions tight;
  tight.max_bytes = 95;  // 24 floats = 96 bytes
  ExpectIoError([&] { ReadMem(ok, tight); }, {"96 bytes", "limit of 95"});
  tight.max_bytes = 96;
  EXPECT_EQ(ReadMem(ok, tight).volume.data.size(), 24u);
  // Voxel counts that overflow 64 bits.
  s.dim = {4, int64_t(1) << 40, int64_t(1) << 40, 1 << 20, 1, 1, 1, 1};
  const std::vector<uint8_t> o = BuildHeader(s);
  ExpectIoError([&] { rd::ParseNiftiHeader(o.data(), o.size(), "o.nii"); }, {"overflows"});
}

// Under a (huge) cap the gzip stream is the bound. A .nii.gz claiming 10^12
// voxels that deflate could not have produced from its size is rejected at
// once; one whose claim is plausible for its size (1 MiB of incompressible
// bytes claiming 250 MB) fails as truncated when the stream ends.
TEST(NiftiMalformed, ForgedGzipIsBoundedByTheStream) {
  Spec s;
  s.version = 2;
  s.datatype = 2;
  s.bitpix = 8;
  s.dim = {3, 10000, 10000, 10000, 1, 1, 1, 1};
  const std::string gz = TempPath("forged-big.nii.gz");
  WriteGz(gz, BuildFile(s, std::vector<uint8_t>(1 << 20, 7)));
  rd::NiftiReadOptions huge;
  huge.max_bytes = uint64_t(1) << 43;
  ExpectIoError([&] { rd::ReadNifti(gz, huge); }, {"forged-big.nii.gz", "dim", "cannot inflate"});
  ExpectIoError([&] { rd::ReadNiftiHeader(gz, huge); }, {"cannot inflate"});
  const std::vector<uint8_t> mem = ReadBytes(gz);
  ExpectIoError([&] { rd::ReadNiftiFromMemory(mem.data(), mem.size(), "m.nii.gz", huge); }, {"cannot inflate"});

  s.dim = {3, 1000, 1000, 250, 1, 1, 1, 1};
  std::vector<uint8_t> noise(1 << 20);
  uint32_t x = 12345;
  for (auto& b : noise) {
    x = x * 1664525u + 1013904223u;
    b = static_cast<uint8_t>(x >> 24);
  }
  const std::string gz2 = TempPath("forged-plausible.nii.gz");
  WriteGz(gz2, BuildFile(s, noise));
  ExpectIoError([&] { rd::ReadNifti(gz2, huge); }, {"forged-plausible.nii.gz", "truncated", "1048576"});
  const std::vector<uint8_t> mem2 = ReadBytes(gz2);
  ExpectIoError([&] { rd::ReadNiftiFromMemory(mem2.data(), mem2.size(), "m.nii.gz", huge); }, {"truncated"});
}

TEST(NiftiMalformed, TruncatedFiles) {
  const std::vector<uint8_t> full = BuildFile(Spec{}, Payload(Ramp(24), false));
  // Inside the header.
  for (size_t n : {size_t(0), size_t(3), size_t(100), size_t(347)}) {
    const std::vector<uint8_t> b(full.begin(), full.begin() + static_cast<long>(n));
    EXPECT_THROW(ReadMem(b), rd::IoError) << n;
    const std::string p = TempPath("trunc-hdr.nii");
    WriteBytes(p, b);
    EXPECT_THROW(rd::ReadNifti(p), rd::IoError) << n;
  }
  // Inside the data: expected vs actual size.
  const std::vector<uint8_t> b(full.begin(), full.end() - 10);
  const std::string p = TempPath("trunc-data.nii");
  WriteBytes(p, b);
  ExpectIoError([&] { rd::ReadNifti(p); }, {"trunc-data.nii", "448", "438"});
  ExpectIoError([&] { rd::ReadNiftiHeader(p); }, {"truncated"});
  ExpectIoError([&] { ReadMem(b); }, {"448", "438"});
  const std::string pgz = TempPath("trunc-data.nii.gz");
  WriteGz(pgz, b);
  ExpectIoError([&] { rd::ReadNifti(pgz); }, {"trunc-data.nii.gz", "truncated"});
  // A gzip file cut short in its compressed stream.
  std::vector<uint8_t> z = ReadBytes(kDir + "example4d.nii.gz");
  z.resize(z.size() / 2);
  const std::string pz = TempPath("cut.nii.gz");
  WriteBytes(pz, z);
  EXPECT_THROW(rd::ReadNifti(pz), rd::IoError);
  EXPECT_THROW(ReadMem(z), rd::IoError);
  // The NIfTI-2 header cut between 348 and 540 bytes.
  Spec s2;
  s2.version = 2;
  const std::vector<uint8_t> h2 = BuildHeader(s2);
  ExpectIoError([&] { rd::ParseNiftiHeader(h2.data(), 400, "n2.nii"); }, {"truncated", "540"});
}

TEST(NiftiMalformed, WrongMagic) {
  std::vector<uint8_t> b = BuildFile(Spec{}, Payload(Ramp(24), false));
  std::memcpy(b.data() + 344, "abc\0", 4);
  ExpectIoError([&] { ReadMem(b); }, {"magic", "abc"});
  std::memset(b.data() + 344, 0, 4);  // ANALYZE 7.5
  ExpectIoError([&] { ReadMem(b); }, {"magic", "ANALYZE"});
  Spec s2;
  s2.version = 2;
  std::vector<uint8_t> b2 = BuildFile(s2, Payload(Ramp(24), false));
  b2[8] = '\n';  // "\r\n" turned into "\n\n" by a text-mode transfer
  ExpectIoError([&] { ReadMem(b2); }, {"magic", "text-mode"});
}

TEST(NiftiMalformed, HeaderSizeDisagreement) {
  std::vector<uint8_t> b = BuildFile(Spec{}, Payload(Ramp(24), false));
  b[0] = 0x5d;  // sizeof_hdr 349
  b[1] = 0x01;
  ExpectIoError([&] { ReadMem(b); }, {"sizeof_hdr", "349", "expected 348"});
  // A NIfTI-1 magic under a NIfTI-2 sizeof_hdr: the magic check catches it.
  b[0] = 0x1c;  // 540
  b[1] = 0x02;
  ExpectIoError([&] { ReadMem(b); }, {"truncated", "NIfTI-2 header needs 540"});
  b.resize(600, 0);
  ExpectIoError([&] { ReadMem(b); }, {"magic", "n+2"});
}

TEST(NiftiMalformed, BadDimensionsDatatypeBitpixOffset) {
  auto fails = [](Spec s, std::vector<std::string> frags) {
    SCOPED_TRACE(frags.back());
    const std::vector<uint8_t> b = BuildFile(s, std::vector<uint8_t>(1024, 0));
    ExpectIoError([&] { ReadMem(b); }, frags);
  };
  Spec s;
  s.dim[0] = 0;
  fails(s, {"dim[0]", "is 0"});
  s.dim[0] = 8;
  fails(s, {"dim[0]", "is 8"});
  s = Spec{};
  s.dim[2] = 0;
  fails(s, {"dim[2]", "is 0"});
  s.dim[2] = -5;
  fails(s, {"dim[2]", "is -5"});
  s = Spec{};
  s.dim = {5, 2, 2, 2, 1, 3, 1, 1};
  fails(s, {"dim[5]", "only 3D and 4D"});
  s = Spec{};
  s.datatype = 32;
  s.bitpix = 64;
  fails(s, {"datatype", "complex64", "not supported"});
  s.datatype = 128;
  s.bitpix = 24;
  fails(s, {"datatype", "rgb24"});
  s.datatype = -9510;
  fails(s, {"datatype", "-9510", "not a NIfTI datatype"});
  s = Spec{};
  s.bitpix = 16;
  fails(s, {"bitpix", "16", "float32"});
  s = Spec{};
  s.vox_offset = 100;
  fails(s, {"vox_offset", "inside the header"});
  s.vox_offset = std::numeric_limits<double>::quiet_NaN();
  fails(s, {"vox_offset"});
  s.vox_offset = 353.5;
  fails(s, {"vox_offset"});
  s = Spec{};
  s.xyzt_units = 5;
  fails(s, {"xyzt_units", "space unit code 5"});
  s = Spec{};
  s.slope = 2;
  s.inter = std::numeric_limits<double>::infinity();
  fails(s, {"scl_inter"});
  s = Spec{};
  s.pixdim[2] = std::numeric_limits<double>::quiet_NaN();
  fails(s, {"pixdim[2]"});
}

TEST(NiftiMalformed, NanAndSingularAffines) {
  auto fails = [](Spec s, std::vector<std::string> frags) {
    SCOPED_TRACE(frags.back());
    const std::vector<uint8_t> b = BuildFile(s, Payload(Ramp(24), false));
    ExpectIoError([&] { ReadMem(b); }, frags);
  };
  Spec s;
  s.srow[1][3] = std::numeric_limits<double>::quiet_NaN();
  fails(s, {"srow", "(1,3)", "nan"});
  s = Spec{};
  s.srow[0][0] = std::numeric_limits<double>::infinity();
  fails(s, {"srow", "inf"});
  s = Spec{};
  s.srow[2] = {0, 0, 0, 5};  // zero k axis
  fails(s, {"srow", "singular"});
  s = Spec{};
  s.srow = {{{1, 1, 0, 0}, {1, 1, 0, 0}, {0, 0, 1, 0}}};  // i and j axes parallel
  fails(s, {"singular"});
  // qform: pixdim 0 makes it singular; a quaternion of norm > 1 is rejected.
  s = Spec{};
  s.sform_code = 0;
  s.qform_code = 1;
  s.pixdim[3] = 0;
  fails(s, {"quatern", "singular"});
  s.pixdim[3] = 1;
  s.quat = {0.9, 0.9, 0, 0, 0, 0};
  fails(s, {"quatern", "exceeds 1"});
  s.quat = {0, 0, 0, std::numeric_limits<double>::quiet_NaN(), 0, 0};
  fails(s, {"qoffset"});
  // No transform: pixdim 0 on a used axis is singular too.
  s = Spec{};
  s.sform_code = 0;
  s.pixdim[1] = 0;
  fails(s, {"pixdim", "singular"});
  // The unused sform of a qform file is not checked.
  s = Spec{};
  s.sform_code = 0;
  s.qform_code = 1;
  s.srow[0][0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NO_THROW(ReadMem(BuildFile(s, Payload(Ramp(24), false))));
}
