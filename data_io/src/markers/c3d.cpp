// C3D reader (our own; no external library).
//
// File layout (512-byte blocks, 1-based block numbers):
//   block 1              header: byte 0 = parameter block, byte 1 = 0x50, then
//                        16-bit words: 2 points, 3 analog values per frame,
//                        4 first frame, 5 last frame, 7-8 scale (float),
//                        9 data start block, 10 analog samples per frame,
//                        11-12 frame rate (float)
//   block P (usually 2)  parameter section: 4 bytes (.., .., number of
//                        blocks, processor type 84/85/86), then entries
//                        [int8 name length, int8 id (<0 group, >0 parameter of
//                        group -id), name, uint16 offset to the next entry,
//                        ...] until a name length of 0 or an offset of 0
//   block D              point data, frame after frame: per point x, y, z and
//                        a fourth word (residual / camera mask), then the
//                        frame's analog samples.
// Words are little-endian for Intel and DEC, big-endian for MIPS; floats are
// IEEE for Intel and MIPS, VAX F-floats for DEC. POINT:SCALE < 0 means float
// samples, otherwise int16 samples multiplied by the scale.
//
// Missing samples follow ezc3d (Point.cpp): a sample is missing when its
// residual is negative. For int16 data the residual is the fourth word read
// as a signed integer. For float data ezc3d reads the fourth 4-byte word as
// two 16-bit words, the camera mask and the residual; the residual is the
// half that holds the float's sign (the second word for Intel, the first for
// DEC, whose F-float stores its sign/exponent word first, and the first for
// big-endian MIPS). Either way "residual < 0" is "the sign bit of the fourth
// word is set", e.g. -1.0f written by Vicon and Optotrak for occluded markers.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <sstream>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"

namespace respira::data_io {
namespace {

constexpr int kIntel = 84, kDec = 85, kMips = 86;
constexpr size_t kBlock = 512;

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string TrimRight(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0' || s.back() == '\t')) s.pop_back();
  return s;
}

class Bytes {
 public:
  Bytes(const std::string& b, int proc) : b_(reinterpret_cast<const unsigned char*>(b.data())), proc_(proc) {}
  unsigned U8(size_t o) const { return b_[o]; }
  int S8(size_t o) const { return static_cast<int8_t>(b_[o]); }
  unsigned U16(size_t o) const {
    return proc_ == kMips ? (unsigned(b_[o]) << 8 | b_[o + 1]) : (unsigned(b_[o + 1]) << 8 | b_[o]);
  }
  int S16(size_t o) const { return static_cast<int16_t>(static_cast<uint16_t>(U16(o))); }
  // A 32-bit float in the processor's format, as a double (exact).
  double F32(size_t o) const {
    const unsigned char* p = b_ + o;
    uint32_t bits;
    if (proc_ == kIntel) {
      bits = uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
    } else if (proc_ == kMips) {
      bits = uint32_t(p[3]) | uint32_t(p[2]) << 8 | uint32_t(p[1]) << 16 | uint32_t(p[0]) << 24;
    } else {
      // VAX F-float: two little-endian 16-bit words, the one with sign and
      // exponent first. Same bit fields as IEEE, but exponent bias 128 and a
      // hidden 0.1 instead of 1.: value = (1 + m / 2^23) * 2^(e - 129), i.e.
      // the IEEE reading of the word-swapped bits divided by 4.
      const uint32_t w0 = uint32_t(p[0]) | uint32_t(p[1]) << 8;
      const uint32_t w1 = uint32_t(p[2]) | uint32_t(p[3]) << 8;
      bits = w0 << 16 | w1;
      const int e = static_cast<int>((bits >> 23) & 0xff);
      if (e == 0) return (bits >> 31) ? std::nan("") : 0.0;  // zero, or VAX "reserved operand"
      const double v = std::ldexp(1.0 + (bits & 0x7fffff) / 8388608.0, e - 129);
      return (bits >> 31) ? -v : v;
    }
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
  }

 private:
  const unsigned char* b_;
  int proc_;
};

struct RawParam {
  int group_id;
  C3dParameter p;
};

const C3dParameter* Find(const std::vector<C3dParameter>& ps, const std::string& g, const std::string& n) {
  for (const auto& p : ps)
    if (Upper(p.group) == g && Upper(p.name) == n) return &p;
  return nullptr;
}

// First number of a numeric parameter; int16 values are read as unsigned
// (counts such as POINT:USED and POINT:FRAMES go up to 65535).
bool Count(const C3dParameter* p, int64_t* out) {
  if (p == nullptr || p->type == -1 || p->numbers.empty()) return false;
  double v = p->numbers[0];
  if (p->type == 2 && v < 0) v += 65536.0;
  if (!std::isfinite(v) || v < 0 || v > 2147483647.0) return false;
  *out = static_cast<int64_t>(v);
  return true;
}

bool Real(const C3dParameter* p, double* out) {
  if (p == nullptr || p->type == -1 || p->numbers.empty()) return false;
  *out = p->numbers[0];
  return true;
}

// Walks the parameter section from `begin` (just after its 4-byte header) up to
// `limit`. Every read is bounds-checked against `limit`.
std::vector<C3dParameter> ReadParameters(const std::string& bytes, const Bytes& rd, size_t begin, size_t limit,
                                         const std::string& name, const std::string& limit_what) {
  std::vector<RawParam> raw;
  std::vector<std::pair<int, std::string>> groups;  // id (positive) -> name
  size_t pos = begin;
  auto need = [&](size_t end, const std::string& what) {
    if (end > limit)
      throw IoError(name, "parameter section",
                    what + " at byte " + std::to_string(pos) + " runs past " + limit_what + " (byte " +
                        std::to_string(limit) + ")");
  };
  for (int entries = 0;; ++entries) {
    need(pos + 1, "entry");
    const int nchar = rd.S8(pos);
    if (nchar == 0) break;  // end of the section
    need(pos + 2, "entry");
    const int id = rd.S8(pos + 1);
    const size_t n = static_cast<size_t>(std::abs(nchar));
    need(pos + 2 + n + 2, "entry name");
    const std::string ename = TrimRight(bytes.substr(pos + 2, n));
    if (id == 0)
      throw IoError(name, "parameter section", "entry '" + ename + "' at byte " + std::to_string(pos) +
                                                   " has group id 0 (must be negative for a group, "
                                                   "positive for a parameter)");
    const size_t off_pos = pos + 2 + n;
    const unsigned off = rd.U16(off_pos);
    const size_t next = off == 0 ? 0 : off_pos + off;
    if (id < 0) {
      need(off_pos + 3, "group '" + ename + "'");
      groups.emplace_back(-id, Upper(ename));
    } else {
      RawParam r;
      r.group_id = id;
      r.p.name = ename;
      need(off_pos + 4, "parameter '" + ename + "'");
      r.p.type = rd.S8(off_pos + 2);
      const unsigned ndims = rd.U8(off_pos + 3);
      if (r.p.type != -1 && r.p.type != 1 && r.p.type != 2 && r.p.type != 4)
        throw IoError(name, "parameter '" + ename + "' data type",
                      "is " + std::to_string(r.p.type) + ", expected -1 (char), 1 (byte), 2 (int16) or 4 (float)");
      need(off_pos + 4 + ndims, "dimensions of parameter '" + ename + "'");
      const size_t data_pos = off_pos + 4 + ndims;
      const uint64_t room = limit - data_pos;
      for (unsigned d = 0; d < ndims; ++d) r.p.dims.push_back(static_cast<int>(rd.U8(off_pos + 4 + d)));
      // Product of the dimensions, saturated just above `room` so that it
      // cannot overflow (a zero dimension makes it 0 whatever comes before).
      uint64_t count = 1;
      if (std::find(r.p.dims.begin(), r.p.dims.end(), 0) != r.p.dims.end()) {
        count = 0;
      } else {
        for (int dim : r.p.dims) count = std::min<uint64_t>(count * static_cast<uint64_t>(dim), room + 1);
      }
      const uint64_t elem = static_cast<uint64_t>(std::abs(r.p.type));
      if (count * elem > room)
        throw IoError(name, "parameter '" + ename + "' data",
                      std::to_string(count * elem) + " bytes of data run past " + limit_what);
      if (r.p.type == -1) {
        const std::string data = bytes.substr(data_pos, count);
        if (ndims <= 1) {
          r.p.strings.push_back(TrimRight(data));
        } else {
          const size_t len = static_cast<size_t>(r.p.dims[0]);
          for (size_t i = 0; len > 0 && i + len <= data.size(); i += len) r.p.strings.push_back(TrimRight(data.substr(i, len)));
        }
      } else {
        r.p.numbers.reserve(count);
        for (uint64_t i = 0; i < count; ++i) {
          const size_t o = data_pos + i * elem;
          r.p.numbers.push_back(r.p.type == 1 ? rd.S8(o) : r.p.type == 2 ? rd.S16(o) : rd.F32(o));
        }
      }
      raw.push_back(std::move(r));
    }
    if (next == 0) break;  // last entry
    if (next <= pos)
      throw IoError(name, "parameter '" + ename + "' offset to next entry",
                    "points backwards (to byte " + std::to_string(next) + ")");
    pos = next;
  }
  std::vector<C3dParameter> out;
  out.reserve(raw.size());
  for (auto& r : raw) {
    std::string g = "GROUP" + std::to_string(r.group_id);
    for (const auto& [gid, gname] : groups)
      if (gid == r.group_id) g = gname;
    r.p.group = g;
    out.push_back(std::move(r.p));
  }
  return out;
}

}  // namespace

MarkerTrajectories ParseC3d(const std::string& bytes, const std::string& name, std::vector<std::string>* warnings,
                            C3dReadResult* result) {
  std::vector<std::string> local_warnings;
  std::vector<std::string>& warn = warnings ? *warnings : local_warnings;
  const size_t size = bytes.size();
  auto hex = [](unsigned v) {
    std::ostringstream s;
    s << "0x" << std::hex << v;
    return s.str();
  };

  // ---- header block
  if (size < kBlock)
    throw IoError(name, "header", "truncated: the file has " + std::to_string(size) +
                                      " bytes, less than the 512-byte header block");
  const unsigned char* u = reinterpret_cast<const unsigned char*>(bytes.data());
  if (u[1] != 0x50)
    throw IoError(name, "header byte 2 (key)", "is " + hex(u[1]) + ", expected 0x50: not a C3D file");
  const unsigned param_block = u[0];
  if (param_block < 2)
    throw IoError(name, "header byte 1 (parameter block)",
                  "is " + std::to_string(param_block) + "; the parameter section starts at block 2 or later");
  const size_t param_off = (param_block - 1) * kBlock;
  if (param_off + 4 > size)
    throw IoError(name, "header byte 1 (parameter block)",
                  "points to block " + std::to_string(param_block) + " (byte " + std::to_string(param_off) +
                      "), beyond the end of the file (" + std::to_string(size) + " bytes)");
  const int proc = u[param_off + 3];
  if (proc != kIntel && proc != kDec && proc != kMips)
    throw IoError(name, "parameter header byte 4 (processor type)",
                  "is " + std::to_string(proc) + ", expected 84 (Intel), 85 (DEC) or 86 (MIPS)");
  const unsigned param_nblocks = u[param_off + 2];
  const Bytes rd(bytes, proc);
  const int64_t h_points = rd.U16(2);
  const int64_t h_analog_total = rd.U16(4);
  const int64_t h_first = rd.U16(6);
  const int64_t h_last = rd.U16(8);
  const double h_scale = rd.F32(12);
  const int64_t h_data_start = rd.U16(16);
  const int64_t h_analog_per_frame = rd.U16(18);
  const double h_rate = rd.F32(20);

  if (h_data_start < 2)
    throw IoError(name, "header word 9 (data start block)",
                  "is " + std::to_string(h_data_start) + "; the data starts at block 3 or later");

  // ---- parameter section
  // Some real files declare a parameter block count that runs into the data
  // (the header and the parameter header disagree; read_NOTworking2.c3d).
  // ezc3d and Vicon's reader walk the groups up to the terminating entry and
  // trust the data start: so does respira, with a warning, and the walk must
  // then end before the data.
  const bool overlap = param_nblocks > 0 && param_block + param_nblocks > static_cast<unsigned>(h_data_start);
  size_t limit = size;
  std::string limit_what = "the end of the file (truncated parameter section)";
  if (overlap && static_cast<size_t>(h_data_start - 1) * kBlock < size) {
    limit = static_cast<size_t>(h_data_start - 1) * kBlock;
    limit_what = "the point data start (header word 9: block " + std::to_string(h_data_start) + ")";
  } else if (param_nblocks > 0 && param_off + param_nblocks * kBlock < size) {
    limit = param_off + param_nblocks * kBlock;
    limit_what = "the " + std::to_string(param_nblocks) + " block(s) of the parameter section";
  }
  std::vector<C3dParameter> params = ReadParameters(bytes, rd, param_off + 4, limit, name, limit_what);

  // ---- section layout
  const C3dParameter* p_data_start = Find(params, "POINT", "DATA_START");
  int64_t param_data_start = -1;
  Count(p_data_start, &param_data_start);
  if (overlap)
    warn.push_back(name + ": parameter header byte 3 (number of parameter blocks): claims " +
                   std::to_string(param_nblocks) + " blocks (blocks " + std::to_string(param_block) + "-" +
                   std::to_string(param_block + param_nblocks - 1) + "), overlapping the point data that header "
                   "word 9 starts at block " + std::to_string(h_data_start) +
                   "; read the parameters up to their terminating entry and trusted the data start (as ezc3d "
                   "and Vicon do)");
  if (param_data_start >= 0 && param_data_start != h_data_start)
    warn.push_back(name + ": POINT:DATA_START is " + std::to_string(param_data_start) +
                   " but header word 9 says block " + std::to_string(h_data_start) + "; used the header");
  const size_t data_off = static_cast<size_t>(h_data_start - 1) * kBlock;
  if (data_off > size)
    throw IoError(name, "header word 9 (data start block)",
                  "points to block " + std::to_string(h_data_start) + " (byte " + std::to_string(data_off) +
                      "), beyond the end of the file (" + std::to_string(size) + " bytes)");

  // ---- what the data holds
  int64_t points = h_points;
  int64_t used = 0;
  if (Count(Find(params, "POINT", "USED"), &used) && used != h_points) {
    warn.push_back(name + ": POINT:USED is " + std::to_string(used) + " but header word 2 says " +
                   std::to_string(h_points) + " points; used POINT:USED");
    points = used;
  }
  double scale = h_scale;
  const C3dParameter* p_scale = Find(params, "POINT", "SCALE");
  Real(p_scale, &scale);
  if (!std::isfinite(scale)) throw IoError(name, "POINT:SCALE", "is not a finite number");
  if (points > 0 && scale == 0.0)
    throw IoError(name, "POINT:SCALE", "is 0 (negative means float data, positive the int16 scale factor)");
  const bool is_float = scale < 0;
  double rate = h_rate;
  Real(Find(params, "POINT", "RATE"), &rate);

  int64_t analog_total = h_analog_total;
  int64_t analog_used = 0;
  if (Count(Find(params, "ANALOG", "USED"), &analog_used)) {
    int64_t per = h_analog_per_frame;
    if (per == 0 && analog_used > 0) {
      double arate = 0;
      if (Real(Find(params, "ANALOG", "RATE"), &arate) && rate > 0 && std::isfinite(arate / rate))
        per = std::max<int64_t>(0, static_cast<int64_t>(std::llround(arate / rate)));
    }
    const int64_t from_params = analog_used * per;
    if (from_params != h_analog_total)
      warn.push_back(name + ": ANALOG:USED x samples per frame = " + std::to_string(from_params) +
                     " but header word 3 says " + std::to_string(h_analog_total) +
                     " analog values per frame; used the parameters");
    analog_total = from_params;
  }
  const int64_t frame_bytes =
      is_float ? points * 16 + analog_total * 4 : points * 8 + analog_total * 2;

  int64_t announced = 0;
  if (h_first == 0 || h_last >= h_first) announced = h_last - h_first + 1;  // 0-based files: as ezc3d
  int64_t p_frames = 0;
  if (Count(Find(params, "POINT", "FRAMES"), &p_frames) && p_frames != announced) {
    warn.push_back(name + ": POINT:FRAMES is " + std::to_string(p_frames) + " but the header's frames " +
                   std::to_string(h_first) + ".." + std::to_string(h_last) + " make " + std::to_string(announced) +
                   "; took the larger");
    announced = std::max(announced, p_frames);
  }
  int64_t stored = 0;
  if (frame_bytes > 0) {
    const int64_t available = static_cast<int64_t>((size - data_off) / static_cast<size_t>(frame_bytes));
    stored = std::min(announced, available);
    if (stored < announced)
      warn.push_back(name + ": the data section holds " + std::to_string(available) +
                     " complete frame(s) but the header announces " + std::to_string(announced) + "; read " +
                     std::to_string(stored));
  }
  if (points > 0 && stored > 0 && !(std::isfinite(rate) && rate > 0))
    throw IoError(name, "POINT:RATE", "is not a positive frame rate");

  // ---- labels and units
  std::vector<std::string> labels;
  for (int k = 1;; ++k) {
    const C3dParameter* p = Find(params, "POINT", k == 1 ? "LABELS" : "LABELS" + std::to_string(k));
    if (p == nullptr || p->type != -1) break;
    labels.insert(labels.end(), p->strings.begin(), p->strings.end());
    if (static_cast<int64_t>(labels.size()) >= points) break;
  }
  if (static_cast<int64_t>(labels.size()) < points) {
    warn.push_back(name + ": POINT:LABELS names " + std::to_string(labels.size()) + " of " +
                   std::to_string(points) + " points; the others are called Point_<n>");
    for (int64_t i = static_cast<int64_t>(labels.size()); i < points; ++i)
      labels.push_back("Point_" + std::to_string(i + 1));
  }
  labels.resize(static_cast<size_t>(points));
  std::string units = "mm";
  const C3dParameter* p_units = Find(params, "POINT", "UNITS");
  if (p_units != nullptr && p_units->type == -1 && !p_units->strings.empty()) {
    units = p_units->strings[0];
  } else if (points > 0) {
    warn.push_back(name + ": no POINT:UNITS; assumed mm");
  }
  double metres_per_unit = 1e-3;
  {
    std::string lu = units;
    for (char& c : lu) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (lu == "cm" || lu == "centimeter" || lu == "centimeters" || lu == "centimetre" || lu == "centimetres") {
      metres_per_unit = 1e-2;
    } else if (auto lu2 = LengthUnitFromString(lu)) {
      metres_per_unit = MetresPer(*lu2);
    } else if (points > 0) {
      throw IoError(name, "POINT:UNITS", "unknown length unit '" + units + "' (expected mm, cm or m)");
    }
  }

  // ---- samples
  MarkerTrajectories m;
  m.labels = labels;
  m.rate_hz = rate;
  m.first_frame = h_first;
  m.start_time_s = (h_first > 1 && rate > 0) ? (h_first - 1) / rate : 0.0;
  m.source_units = units;
  m.Resize(static_cast<int>(stored), static_cast<int>(points));
  std::vector<double> scales(static_cast<size_t>(points), std::fabs(scale));
  if (p_scale != nullptr && p_scale->type == 4 && static_cast<int64_t>(p_scale->numbers.size()) >= points)
    for (int64_t i = 0; i < points; ++i) scales[i] = std::fabs(p_scale->numbers[i]);  // per-point scales
  int64_t non_finite = 0;
  for (int64_t f = 0; f < stored; ++f) {
    const size_t fo = data_off + static_cast<size_t>(f * frame_bytes);
    for (int64_t p = 0; p < points; ++p) {
      Eigen::Vector3d x;
      bool missing;
      if (is_float) {
        const size_t o = fo + static_cast<size_t>(p) * 16;
        x << rd.F32(o), rd.F32(o + 4), rd.F32(o + 8);
        const int residual = rd.S16(proc == kIntel ? o + 14 : o + 12);
        missing = residual < 0;
      } else {
        const size_t o = fo + static_cast<size_t>(p) * 8;
        x << rd.S16(o) * scales[p], rd.S16(o + 2) * scales[p], rd.S16(o + 4) * scales[p];
        missing = rd.S16(o + 6) < 0;
      }
      if (missing) continue;
      if (!x.allFinite()) {
        ++non_finite;
        continue;
      }
      m.Set(static_cast<int>(f), static_cast<int>(p), x * metres_per_unit);
    }
  }
  if (non_finite > 0)
    warn.push_back(name + ": " + std::to_string(non_finite) +
                   " sample(s) with a valid residual hold non-finite coordinates; marked missing");
  if (result != nullptr) {
    result->parameters = std::move(params);
    result->processor_type = proc;
    result->frames_in_header = announced;
    result->analog_samples_per_frame = static_cast<int>(analog_total);
  }
  return m;
}

C3dReadResult ReadC3d(const std::string& path) {
  // 2 GiB cap: far above any marker recording, far below an absurd input.
  const std::string bytes = ReadFileToString(path, std::size_t(1) << 31);
  C3dReadResult r;
  r.markers = ParseC3d(bytes, path, &r.warnings, &r);
  return r;
}

}  // namespace respira::data_io
