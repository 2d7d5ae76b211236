// C3D reader against the values of ezc3d's test suite (tests/data/c3d/truth.json
// and the figures its tests assert), re-encoded processor types, the integer
// point format, and bad input.
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"

namespace rd = respira::data_io;

namespace {

const std::string kDir = std::string(RESPIRA_TEST_DATA_DIR) + "/c3d/";

std::string Bytes(const std::string& file) { return rd::ReadFileToString(kDir + file); }

nlohmann::json Truth() {
  std::ifstream in(kDir + "truth.json");
  return nlohmann::json::parse(in);
}

// Expects ParseC3d to throw an IoError whose message contains `what`.
void ExpectError(const std::string& bytes, const std::string& what) {
  try {
    rd::ParseC3d(bytes, "bad.c3d");
    FAIL() << "no error; expected one mentioning '" << what << "'";
  } catch (const rd::IoError& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.c3d"), std::string::npos) << e.what();
  }
}

// ---- a test-side re-encoder, independent of the reader: walks an Intel file
// and rewrites every word the format defines in another processor's format.
uint16_t U16le(const std::string& b, size_t o) {
  return static_cast<uint16_t>(static_cast<unsigned char>(b[o]) | static_cast<unsigned char>(b[o + 1]) << 8);
}
uint32_t U32le(const std::string& b, size_t o) {
  return uint32_t(U16le(b, o)) | uint32_t(U16le(b, o + 2)) << 16;
}
float F32le(const std::string& b, size_t o) {
  const uint32_t u = U32le(b, o);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}
void PutInt16(std::string& b, size_t o, uint16_t v, int proc) {
  if (proc == 86) {
    b[o] = static_cast<char>(v >> 8);
    b[o + 1] = static_cast<char>(v & 0xff);
  } else {
    b[o] = static_cast<char>(v & 0xff);
    b[o + 1] = static_cast<char>(v >> 8);
  }
}
void PutFloat(std::string& b, size_t o, float f, int proc) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  if (proc == 84) {
    for (int i = 0; i < 4; ++i) b[o + i] = static_cast<char>(u >> (8 * i));
  } else if (proc == 86) {
    for (int i = 0; i < 4; ++i) b[o + i] = static_cast<char>(u >> (8 * (3 - i)));
  } else {
    // DEC F-float: exponent + 2 (value / 4 in IEEE terms), sign/exponent word first.
    const int e = (u >> 23) & 0xff;
    uint32_t v = 0;
    if (e != 0) {
      ASSERT_LE(e, 253) << "float too large for a VAX F-float";
      v = u + (2u << 23);
    } else {
      ASSERT_EQ(u & 0x7fffffff, 0u) << "denormal has no VAX F-float";
    }
    PutInt16(b, o, static_cast<uint16_t>(v >> 16), 85);
    PutInt16(b, o + 2, static_cast<uint16_t>(v & 0xffff), 85);
  }
}

struct Layout {
  size_t param_off, data_off;
  int points, analog;
  bool is_float;
  size_t frames;
};

Layout IntelLayout(const std::string& b) {
  Layout l;
  l.param_off = (static_cast<unsigned char>(b[0]) - 1) * 512;
  l.points = U16le(b, 2);
  l.analog = U16le(b, 4);
  l.is_float = F32le(b, 12) < 0;
  l.data_off = (U16le(b, 16) - 1) * 512;
  const size_t fb = l.is_float ? l.points * 16 + l.analog * 4 : l.points * 8 + l.analog * 2;
  l.frames = std::min<size_t>(U16le(b, 8) - U16le(b, 6) + 1, (b.size() - l.data_off) / fb);
  return l;
}

// Re-encodes an Intel C3D (float or int16 points) for processor 85 or 86.
std::string Reencode(const std::string& in, int proc) {
  std::string out = in;
  const Layout l = IntelLayout(in);
  for (size_t w : {2, 4, 6, 8, 10, 16, 18}) PutInt16(out, w, U16le(in, w), proc);
  PutFloat(out, 12, F32le(in, 12), proc);
  PutFloat(out, 20, F32le(in, 20), proc);
  out[l.param_off + 3] = static_cast<char>(proc);
  size_t pos = l.param_off + 4;
  while (true) {
    const int nchar = static_cast<int8_t>(in[pos]);
    if (nchar == 0) break;
    const int id = static_cast<int8_t>(in[pos + 1]);
    const size_t off_pos = pos + 2 + std::abs(nchar);
    const uint16_t off = U16le(in, off_pos);
    PutInt16(out, off_pos, off, proc);
    if (id > 0) {
      const int type = static_cast<int8_t>(in[off_pos + 2]);
      const int nd = static_cast<unsigned char>(in[off_pos + 3]);
      size_t n = 1;
      for (int d = 0; d < nd; ++d) n *= static_cast<unsigned char>(in[off_pos + 4 + d]);
      const size_t data = off_pos + 4 + nd;
      for (size_t i = 0; i < n; ++i) {
        if (type == 2) PutInt16(out, data + 2 * i, U16le(in, data + 2 * i), proc);
        if (type == 4) PutFloat(out, data + 4 * i, F32le(in, data + 4 * i), proc);
      }
    }
    if (off == 0) break;
    pos = off_pos + off;
  }
  for (size_t f = 0; f < l.frames; ++f) {
    if (l.is_float) {
      const size_t fo = l.data_off + f * (l.points * 16 + l.analog * 4);
      for (int i = 0; i < l.points * 4; ++i) PutFloat(out, fo + 4 * i, F32le(in, fo + 4 * i), proc);
      for (int i = 0; i < l.analog; ++i) {
        const size_t o = fo + l.points * 16 + 4 * i;
        const float a = F32le(in, o);
        PutFloat(out, o, std::isnormal(a) ? a : 0.0f, proc);  // analog is skipped anyway
      }
    } else {
      const size_t fo = l.data_off + f * (l.points * 8 + l.analog * 2);
      for (int i = 0; i < l.points * 4 + l.analog; ++i) PutInt16(out, fo + 2 * i, U16le(in, fo + 2 * i), proc);
    }
  }
  return out;
}

// Rewrites an Intel float file in the int16 point format with scale `s`
// (POINT:SCALE and the header); missing samples get a fourth word of -1.
std::string ToInt16(const std::string& in, float s) {
  const Layout l = IntelLayout(in);
  std::string out = in.substr(0, l.data_off);
  PutFloat(out, 12, s, 84);
  size_t pos = l.param_off + 4;
  while (true) {  // find POINT:SCALE (a float parameter called SCALE of the POINT group)
    const int nchar = static_cast<int8_t>(in[pos]);
    const size_t off_pos = pos + 2 + std::abs(nchar);
    if (in.substr(pos + 2, nchar) == "SCALE" && static_cast<int8_t>(in[off_pos + 2]) == 4 &&
        F32le(in, off_pos + 4) < 0)
      PutFloat(out, off_pos + 4, s, 84);
    const uint16_t off = U16le(in, off_pos);
    if (off == 0 || nchar == 0) break;
    pos = off_pos + off;
  }
  for (size_t f = 0; f < l.frames; ++f) {
    const size_t fo = l.data_off + f * (l.points * 16 + l.analog * 4);
    std::string frame(l.points * 8 + l.analog * 2, '\0');
    for (int p = 0; p < l.points; ++p) {
      const bool missing = static_cast<int16_t>(U16le(in, fo + 16 * p + 14)) < 0;
      for (int k = 0; k < 3; ++k)
        PutInt16(frame, 8 * p + 2 * k,
                 static_cast<uint16_t>(static_cast<int16_t>(std::lround(F32le(in, fo + 16 * p + 4 * k) / s))), 84);
      PutInt16(frame, 8 * p + 6, missing ? 0xffff : 0x0000, 84);
    }
    out += frame;
  }
  return out;
}

void ExpectSameMarkers(const rd::MarkerTrajectories& a, const rd::MarkerTrajectories& b) {
  ASSERT_EQ(a.labels, b.labels);
  ASSERT_EQ(a.frames(), b.frames());
  EXPECT_EQ(a.rate_hz, b.rate_hz);
  EXPECT_EQ(a.first_frame, b.first_frame);
  EXPECT_EQ(a.source_units, b.source_units);
  ASSERT_TRUE(a.valid == b.valid);
  for (int f = 0; f < a.frames(); ++f)
    for (int p = 0; p < a.points(); ++p)
      if (a.valid(f, p)) {
        ASSERT_EQ(a.Position(f, p), b.Position(f, p)) << "frame " << f << " point " << p;
      } else {
        ASSERT_TRUE(b.Position(f, p).array().isNaN().all());
      }
}

}  // namespace

TEST(C3dRead, MatchesTruthJson) {
  const nlohmann::json truth = Truth();
  for (const char* file : {"Vicon.c3d", "Qualisys.c3d", "Optotrak.c3d"}) {
    SCOPED_TRACE(file);
    const nlohmann::json& t = truth.at(file);
    const rd::C3dReadResult r = rd::ReadC3d(kDir + file);
    const rd::MarkerTrajectories& m = r.markers;
    EXPECT_EQ(m.points(), t.at("points").get<int>());
    EXPECT_EQ(m.frames(), t.at("frames").get<int>());
    EXPECT_EQ(m.rate_hz, t.at("rate_hz").get<double>());
    EXPECT_EQ(m.source_units, t.at("point_units").get<std::string>());
    EXPECT_EQ(m.labels, t.at("labels").get<std::vector<std::string>>());
    EXPECT_EQ(m.MissingSamples(), t.at("missing_samples").get<int64_t>());
    const double sum = t.at("valid_sum_m").get<double>();
    EXPECT_NEAR(m.ValidSumM(), sum, 1e-9 * std::fabs(sum));
    for (const auto& [label, xyz] : t.at("first_frame_m").items()) {
      const int p = m.PointIndex(label);
      ASSERT_GE(p, 0) << label;
      if (xyz.is_null()) {
        EXPECT_FALSE(m.valid(0, p)) << label;
        EXPECT_TRUE(std::isnan(m.positions_m(0, 3 * p))) << label;
      } else {
        ASSERT_TRUE(m.valid(0, p)) << label;
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(m.positions_m(0, 3 * p + k), xyz[k].get<double>(), 1e-9) << label;
      }
    }
    // Missing samples are NaN, never zeros.
    for (int f = 0; f < m.frames(); ++f)
      for (int p = 0; p < m.points(); ++p)
        ASSERT_EQ(m.valid(f, p), !std::isnan(m.positions_m(f, 3 * p)));
  }
}

TEST(C3dRead, ViconAsEzc3dAsserts) {
  const rd::C3dReadResult r = rd::ReadC3d(kDir + "Vicon.c3d");
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  EXPECT_EQ(r.processor_type, 84);
  EXPECT_EQ(r.markers.points(), 51);
  EXPECT_EQ(r.markers.frames(), 580);
  EXPECT_EQ(r.markers.rate_hz, 100.0);
  EXPECT_EQ(r.markers.first_frame, 1);
  EXPECT_DOUBLE_EQ(r.markers.positions_m(0, 0) * 1e3, 44.16278839111328);
  EXPECT_NEAR(r.markers.ValidSumM() * 1e3, 42506014.918278672, 1e-9 * 42506014.918278672);
  // 38 analog channels x 20 samples per frame were skipped between the frames.
  EXPECT_EQ(r.analog_samples_per_frame, 760);
  // The parameter tree is returned.
  bool found = false;
  for (const auto& p : r.parameters)
    if (p.group == "POINT" && p.name == "LABELS") {
      found = true;
      EXPECT_EQ(p.type, -1);
      EXPECT_EQ(p.dims, (std::vector<int>{30, 51}));
      EXPECT_EQ(p.strings.at(14), "Daphnee:STER");
    }
  EXPECT_TRUE(found);
}

TEST(C3dRead, QualisysFirstFrameAndTime) {
  const rd::C3dReadResult r = rd::ReadC3d(kDir + "Qualisys.c3d");
  EXPECT_EQ(r.markers.first_frame, 705);
  EXPECT_DOUBLE_EQ(r.markers.start_time_s, 704.0 / 200.0);
  EXPECT_DOUBLE_EQ(r.markers.TimeS(2), 704.0 / 200.0 + 0.01);
  EXPECT_EQ(r.analog_samples_per_frame, 690);
}

TEST(C3dRead, OptotrakTruncatedDataReadsStoredFramesWithWarning) {
  const rd::C3dReadResult r = rd::ReadC3d(kDir + "Optotrak.c3d");
  EXPECT_EQ(r.markers.frames(), 29);
  EXPECT_EQ(r.frames_in_header, 1149);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("29 complete frame(s)"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("1149"), std::string::npos) << r.warnings[0];
}

// issue 9 section 2: a parameter block count that overlaps the data start is
// read as ezc3d and Vicon read it (parameters up to the terminating entry,
// data where header word 9 says), with a warning. Vicon.c3d claims 27
// parameter blocks (2-28) and its data starts at block 29; forged to claim 40,
// it must give exactly the clean file's values.
TEST(C3dRead, ParameterBlockCountOverlappingTheDataIsReadWithAWarning) {
  std::string b = Bytes("Vicon.c3d");
  ASSERT_EQ(static_cast<unsigned char>(b[512 + 2]), 27);
  b[512 + 2] = 40;
  std::vector<std::string> warnings;
  rd::C3dReadResult forged;
  const rd::MarkerTrajectories m = rd::ParseC3d(b, "forged.c3d", &warnings, &forged);
  const rd::C3dReadResult clean = rd::ReadC3d(kDir + "Vicon.c3d");
  EXPECT_EQ(m.labels, clean.markers.labels);
  EXPECT_EQ(m.frames(), 580);
  EXPECT_EQ(m.rate_hz, clean.markers.rate_hz);
  EXPECT_EQ(forged.analog_samples_per_frame, 760);
  EXPECT_EQ(forged.parameters.size(), clean.parameters.size());
  // Bit for bit, NaN (occluded) where the clean file has NaN.
  ASSERT_EQ(m.positions_m.rows(), clean.markers.positions_m.rows());
  ASSERT_EQ(m.positions_m.cols(), clean.markers.positions_m.cols());
  EXPECT_TRUE((m.positions_m.array() == clean.markers.positions_m.array() ||
               (m.positions_m.array().isNaN() && clean.markers.positions_m.array().isNaN()))
                  .all());
  EXPECT_DOUBLE_EQ(m.positions_m(0, 0) * 1e3, 44.16278839111328);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("forged.c3d"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("claims 40 blocks (blocks 2-41)"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("block 29"), std::string::npos) << warnings[0];
  // A parameter section that really runs into the data stays an error: the
  // terminating entry's "next" pointer pushed past the data start.
  std::string c = Bytes("Vicon.c3d");
  c[512 + 2] = 40;
  c[16] = 3;  // data start block 3: parameters (blocks 2-28) cannot end before it
  c[17] = 0;
  try {
    rd::ParseC3d(c, "overlapping.c3d");
    FAIL() << "accepted parameters running into the data";
  } catch (const rd::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("point data start (header word 9: block 3)"), std::string::npos) << e.what();
  }
}

// read_NOTworking2.c3d: its parameter header claims 8 parameter blocks
// (blocks 2-9) while header word 9 starts the point data at block 5. It now
// reads with a warning, with the values of the copy whose byte is repaired.
TEST(C3dRead, MalformedFileReadsWithAWarningAsIfRepaired) {
  std::vector<std::string> warnings;
  const rd::C3dReadResult r = rd::ReadC3d(kDir + "read_NOTworking2.c3d");
  std::string b = Bytes("read_NOTworking2.c3d");
  b[512 + 2] = 3;
  const rd::MarkerTrajectories fixed = rd::ParseC3d(b, "fixed.c3d");
  EXPECT_EQ(r.markers.frames(), 670);
  EXPECT_EQ(r.markers.positions_m, fixed.positions_m);
  ASSERT_GE(r.warnings.size(), 2u);
  bool overlap = false, data_start = false;
  for (const std::string& w : r.warnings) {
    overlap |= w.find("claims 8 blocks (blocks 2-9)") != std::string::npos && w.find("block 5") != std::string::npos;
    data_start |= w.find("POINT:DATA_START is 0") != std::string::npos;
  }
  EXPECT_TRUE(overlap && data_start) << ::testing::PrintToString(r.warnings);
}

TEST(C3dRead, MalformedFileReadsOnceItsBlockCountIsRepaired) {
  // The diagnosis is right if fixing only the block count (8 -> 3) makes the
  // file readable: 23 points, DEC processor, int16 data, scale and rate as
  // VAX F-floats (0.1449 mm, 25 Hz), 670 frames filling the file exactly.
  std::string b = Bytes("read_NOTworking2.c3d");
  ASSERT_EQ(static_cast<unsigned char>(b[512 + 2]), 8);
  b[512 + 2] = 3;
  std::vector<std::string> warnings;
  rd::C3dReadResult r;
  const rd::MarkerTrajectories m = rd::ParseC3d(b, "fixed.c3d", &warnings, &r);
  EXPECT_EQ(r.processor_type, 85);
  EXPECT_EQ(m.points(), 23);
  EXPECT_EQ(m.frames(), 670);
  EXPECT_EQ(m.rate_hz, 25.0);
  EXPECT_EQ(m.labels.front(), "LFHD");
  EXPECT_EQ(m.labels.back(), "C7");
  // Frame 0, point 0 stores the int16 words (-360, 472, 12167, 0).
  const double scale = std::ldexp(1.0 + 0x1460be / 8388608.0, 0x7e - 129);  // VAX words 0x3f14 0x60be
  EXPECT_NEAR(scale, 0.1449003, 1e-7);
  EXPECT_DOUBLE_EQ(m.positions_m(0, 0), -360 * scale * 1e-3);
  EXPECT_DOUBLE_EQ(m.positions_m(0, 1), 472 * scale * 1e-3);
  EXPECT_DOUBLE_EQ(m.positions_m(0, 2), 12167 * scale * 1e-3);
  EXPECT_EQ(m.MissingSamples(), 0);
  // POINT:DATA_START = 0 disagrees with the header: a warning, the header wins.
  ASSERT_FALSE(warnings.empty());
  EXPECT_NE(warnings[0].find("POINT:DATA_START is 0"), std::string::npos) << warnings[0];
}

TEST(C3dRead, DecAndMipsReencodingsGiveIdenticalValues) {
  const std::string intel = Bytes("Vicon.c3d");
  const rd::MarkerTrajectories ref = rd::ParseC3d(intel, "Vicon.c3d");
  for (int proc : {85, 86}) {
    SCOPED_TRACE(proc);
    const std::string enc = Reencode(intel, proc);
    ASSERT_NE(enc, intel);
    rd::C3dReadResult r;
    std::vector<std::string> warnings;
    const rd::MarkerTrajectories m = rd::ParseC3d(enc, "reencoded.c3d", &warnings, &r);
    EXPECT_EQ(r.processor_type, proc);
    EXPECT_TRUE(warnings.empty());
    ExpectSameMarkers(ref, m);
    EXPECT_EQ(m.MissingSamples(), 305);
  }
}

TEST(C3dRead, Int16PointFormatInAllProcessorTypes) {
  const std::string intel = Bytes("Vicon.c3d");
  const rd::MarkerTrajectories ref = rd::ParseC3d(intel, "Vicon.c3d");
  const float s = 0.04f;  // mm per count; |x| <= 1085 mm fits in int16
  const std::string i16 = ToInt16(intel, s);
  for (int proc : {84, 85, 86}) {
    SCOPED_TRACE(proc);
    const std::string enc = proc == 84 ? i16 : Reencode(i16, proc);
    const rd::MarkerTrajectories m = rd::ParseC3d(enc, "int16.c3d");
    ASSERT_EQ(m.frames(), 580);
    ASSERT_TRUE(m.valid == ref.valid);
    for (int f = 0; f < m.frames(); f += 7)
      for (int p = 0; p < m.points(); ++p) {
        if (!ref.valid(f, p)) continue;
        for (int k = 0; k < 3; ++k) {
          const float mm = static_cast<float>(ref.positions_m(f, 3 * p + k) * 1e3);  // the stored float
          const double counts = std::lround(mm / s);  // as ToInt16 rounds it
          ASSERT_DOUBLE_EQ(m.positions_m(f, 3 * p + k), counts * static_cast<double>(s) * 1e-3);
        }
      }
  }
}

TEST(C3dRead, DataCutMidFrameKeepsCompleteFrames) {
  const std::string b = Bytes("Vicon.c3d");
  const size_t frame_bytes = 51 * 16 + 760 * 4;
  std::vector<std::string> warnings;
  const rd::MarkerTrajectories m = rd::ParseC3d(b.substr(0, 28 * 512 + 10 * frame_bytes + 100), "cut.c3d", &warnings);
  EXPECT_EQ(m.frames(), 10);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("10 complete frame(s)"), std::string::npos);
  const rd::MarkerTrajectories full = rd::ParseC3d(b, "Vicon.c3d");
  EXPECT_EQ(m.Position(9, 3), full.Position(9, 3));
}

TEST(C3dRead, TruncatedHeaderIsAnError) {
  ExpectError(Bytes("Vicon.c3d").substr(0, 300), "header: truncated");
  ExpectError(std::string(), "header: truncated");
}

TEST(C3dRead, TruncatedParameterSectionIsAnError) {
  ExpectError(Bytes("Vicon.c3d").substr(0, 512 + 2000), "truncated parameter section");
  ExpectError(Bytes("Vicon.c3d").substr(0, 512 + 3), "parameter block");
}

TEST(C3dRead, BadPointersAndFieldsAreNamed) {
  const std::string v = Bytes("Vicon.c3d");
  std::string b = v;
  b[1] = 0x51;
  ExpectError(b, "header byte 2 (key)");
  b = Bytes("Optotrak.c3d");  // 28640 bytes: block 200 lies beyond its end
  b[0] = static_cast<char>(200);
  ExpectError(b, "header byte 1 (parameter block)");
  b = v;
  b[0] = 1;
  ExpectError(b, "header byte 1 (parameter block)");
  b = v;
  b[512 + 3] = 90;
  ExpectError(b, "processor type");
  b = v;
  PutInt16(b, 16, 30000, 84);  // data start far beyond the end
  ExpectError(b, "header word 9 (data start block)");
  b = v;
  PutInt16(b, 16, 1, 84);
  ExpectError(b, "header word 9 (data start block)");
}

TEST(C3dRead, AbsurdParameterSizesAreErrors) {
  const std::string v = Bytes("Vicon.c3d");
  // POINT:LABELS is "\x06\x03LABELS" <offset> <type -1> <2 dims> <30> <51>.
  const size_t at = v.find(std::string("\x06\x03LABELS", 8));
  ASSERT_NE(at, std::string::npos);
  std::string b = v;
  b[at + 8 + 2 + 2] = static_cast<char>(255);
  b[at + 8 + 2 + 3] = static_cast<char>(255);  // 255 x 255 chars: past the section
  ExpectError(b, "parameter 'LABELS'");
  b = v;
  b[at + 8 + 2] = 3;  // data type 3 does not exist
  ExpectError(b, "parameter 'LABELS' data type");
  b = v;
  PutInt16(b, at + 8, 0xfff0, 84);  // offset to the next entry far away
  ExpectError(b, "parameter section");
}

TEST(C3dRead, UnknownUnitIsAnError) {
  const std::string v = Bytes("Vicon.c3d");
  const size_t at = v.find(std::string("\x05\x03UNITS", 7));
  ASSERT_NE(at, std::string::npos);
  std::string b = v;
  const size_t data = at + 7 + 2 + 1 + 1 + 1;  // offset, type, ndims, dim
  ASSERT_EQ(b.substr(data, 2), "mm");
  b.replace(data, 2, "ft");
  ExpectError(b, "POINT:UNITS: unknown length unit 'ft'");
  b.replace(data, 2, "m ");
  const rd::MarkerTrajectories m = rd::ParseC3d(b, "metres.c3d");
  EXPECT_NEAR(m.positions_m(0, 0), 44.16278839111328, 1e-12);
  b.replace(data, 2, "cm");
  EXPECT_NEAR(rd::ParseC3d(b, "cm.c3d").positions_m(0, 0), 0.4416278839111328, 1e-12);
}

TEST(C3dRead, MissingFileIsAnError) {
  EXPECT_THROW(rd::ReadC3d(kDir + "no_such.c3d"), rd::IoError);
  EXPECT_THROW(rd::ReadMarkers(kDir + "truth.json"), rd::IoError);
  EXPECT_EQ(rd::ReadMarkers(kDir + "Optotrak.c3d").frames(), 29);
}
