// C3D writer: the subset that every reader understands (ezc3d, Vicon Nexus,
// Mokka, and our own reader in c3d.cpp), nothing more:
//   block 1  header (parameter block 2, key 0x50, points, no analog, first and
//            last frame, scale -1 = float points, data start, frame rate)
//   block 2+ parameter section, Intel (84): groups POINT and ANALOG with
//            POINT:USED, SCALE, RATE, DATA_START, FRAMES, UNITS, LABELS,
//            DESCRIPTIONS and ANALOG:USED = 0, RATE
//   then     point data, per frame and point x, y, z and a fourth float whose
//            sign is the residual: 0 measured, -1 missing (ezc3d, Vicon and
//            Optotrak write occluded markers as -1).
// Lengths are stored in the file's unit (mm by default) as IEEE float32.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"

namespace respira::data_io {
namespace {

constexpr size_t kBlock = 512;
constexpr int kPointGroup = 1, kAnalogGroup = 2;

class Writer {
 public:
  void U8(unsigned v) { b_.push_back(static_cast<char>(v & 0xff)); }
  void U16(unsigned v) {
    U8(v);
    U8(v >> 8);
  }
  void F32(float f) {
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    U16(bits & 0xffff);
    U16(bits >> 16);
  }
  void Text(const std::string& s, size_t len) {
    std::string t = s.substr(0, len);
    t.resize(len, ' ');
    b_ += t;
  }
  void PadToBlock() { b_.resize((b_.size() + kBlock - 1) / kBlock * kBlock, '\0'); }
  size_t size() const { return b_.size(); }
  std::string& bytes() { return b_; }

 private:
  std::string b_;
};

// One parameter: type -1 char, 2 int16, 4 float; data already encoded.
struct Param {
  std::string name;
  int group;
  int type;
  std::vector<int> dims;
  std::string data;  // little-endian bytes
  std::string description;
};

std::string Int16(int v) {
  Writer w;
  w.U16(static_cast<unsigned>(v) & 0xffff);
  return w.bytes();
}
std::string Float(float v) {
  Writer w;
  w.F32(v);
  return w.bytes();
}

// The parameter section (without its 4-byte header), entries chained by the
// offset of each to the next; the last entry's offset is 0.
std::string Parameters(const std::vector<std::pair<int, std::string>>& groups,
                       const std::vector<Param>& params) {
  std::vector<std::string> entries;
  for (const auto& [id, name] : groups) {
    Writer w;
    w.U8(name.size());
    w.U8(static_cast<unsigned>(-id));
    w.Text(name, name.size());
    w.U16(0);  // patched below
    w.U8(0);   // no description
    entries.push_back(w.bytes());
  }
  for (const Param& p : params) {
    Writer w;
    w.U8(p.name.size());
    w.U8(static_cast<unsigned>(p.group));
    w.Text(p.name, p.name.size());
    w.U16(0);
    w.U8(static_cast<unsigned>(p.type));
    w.U8(p.dims.size());
    for (int d : p.dims) w.U8(static_cast<unsigned>(d));
    w.bytes() += p.data;
    w.U8(p.description.size());
    w.Text(p.description, p.description.size());
    entries.push_back(w.bytes());
  }
  std::string out;
  for (size_t i = 0; i < entries.size(); ++i) {
    std::string& e = entries[i];
    const size_t off_pos = 2 + static_cast<unsigned char>(e[0]);
    const size_t next = i + 1 < entries.size() ? e.size() - off_pos : 0;
    e[off_pos] = static_cast<char>(next & 0xff);
    e[off_pos + 1] = static_cast<char>((next >> 8) & 0xff);
    out += e;
  }
  return out;
}

}  // namespace

bool C3dWriteOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (!(residual_measured >= 0) || !std::isfinite(residual_measured))
    return fail("residual_measured: must be a finite number >= 0");
  return true;
}

std::string SerializeC3d(const MarkerTrajectories& m, const std::string& name,
                         const C3dWriteOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw IoError(name, "options", why);
  const int points = m.points(), frames = m.frames();
  if (points < 1 || points > 255)
    throw IoError(name, "POINT:USED", "must be 1..255 points, got " + std::to_string(points));
  if (frames < 1 || frames > 65535)
    throw IoError(name, "POINT:FRAMES", "must be 1..65535 frames, got " + std::to_string(frames));
  if (m.positions_m.cols() != 3 * points || m.valid.rows() != frames || m.valid.cols() != points)
    throw IoError(name, "positions_m",
                  "frames x 3 points positions and frames x points valid flags disagree");
  if (!(m.rate_hz > 0) || !std::isfinite(m.rate_hz))
    throw IoError(name, "POINT:RATE", "must be a positive frame rate, got " + std::to_string(m.rate_hz));
  const double first = std::round(m.start_time_s * m.rate_hz) + 1;
  if (!(first >= 1) || first + frames - 1 > 65535)
    throw IoError(
        name, "header word 4 (first frame)",
        "start_time_s * rate_hz + 1 must be in 1..65535 with the last frame, got " + std::to_string(first));
  size_t label_len = 4;
  for (const std::string& l : m.labels) {
    if (l.empty() || l.size() > 255)
      throw IoError(name, "POINT:LABELS", "a label must have 1..255 characters: '" + l + "'");
    label_len = std::max(label_len, l.size());
  }
  const double per_m = 1.0 / MetresPer(options.unit);
  for (int f = 0; f < frames; ++f)
    for (int p = 0; p < points; ++p)
      if (m.valid(f, p)) {
        const Eigen::Vector3d x = m.Position(f, p) * per_m;
        if (!x.allFinite() || x.cwiseAbs().maxCoeff() > 3e38)
          throw IoError(name, "frame " + std::to_string(f) + ", " + m.labels[p],
                        "a measured sample is not a finite float");
      }

  std::vector<Param> params;
  params.push_back({"USED", kPointGroup, 2, {}, Int16(points), "number of points"});
  params.push_back({"SCALE", kPointGroup, 4, {}, Float(-1.0f), "negative: float point data"});
  params.push_back({"RATE", kPointGroup, 4, {}, Float(static_cast<float>(m.rate_hz)), "frames per second"});
  params.push_back({"DATA_START", kPointGroup, 2, {}, Int16(0), "block of the point data"});  // patched
  params.push_back({"FRAMES", kPointGroup, 2, {}, Int16(frames), "number of frames"});
  std::string units = LengthUnitToString(options.unit);
  units.resize(2, ' ');  // "mm", "m "
  params.push_back({"UNITS", kPointGroup, -1, {2}, units, "length unit"});
  std::string labels, descriptions;
  for (const std::string& l : m.labels) {
    std::string t = l;
    t.resize(label_len, ' ');
    labels += t;
    descriptions += "    ";
  }
  params.push_back(
      {"LABELS", kPointGroup, -1, {static_cast<int>(label_len), points}, labels, "marker labels"});
  params.push_back({"DESCRIPTIONS", kPointGroup, -1, {4, points}, descriptions, ""});
  params.push_back({"USED", kAnalogGroup, 2, {}, Int16(0), "no analog channels"});
  params.push_back({"RATE", kAnalogGroup, 4, {}, Float(static_cast<float>(m.rate_hz)), ""});
  const std::vector<std::pair<int, std::string>> groups = {{kPointGroup, "POINT"}, {kAnalogGroup, "ANALOG"}};

  const size_t section = 4 + Parameters(groups, params).size() + 1;
  const unsigned param_blocks = static_cast<unsigned>((section + kBlock - 1) / kBlock);
  if (param_blocks > 255)
    throw IoError(name, "parameter section", "longer than 255 blocks (labels too long)");
  const unsigned data_start = 2 + param_blocks;
  params[3].data = Int16(static_cast<int>(data_start));

  Writer w;
  // Header block (16-bit words, 1-based).
  w.U8(2);     // word 1: parameter block
  w.U8(0x50);  //         key
  w.U16(points);
  w.U16(0);  // analog values per frame
  w.U16(static_cast<unsigned>(first));
  w.U16(static_cast<unsigned>(first + frames - 1));
  w.U16(10);  // maximum interpolation gap
  w.F32(-1.0f);
  w.U16(data_start);
  w.U16(0);  // analog samples per frame
  w.F32(static_cast<float>(m.rate_hz));
  w.PadToBlock();
  // Parameter section.
  w.U8(1);
  w.U8(0x50);
  w.U8(param_blocks);
  w.U8(84);  // Intel
  w.bytes() += Parameters(groups, params);
  w.PadToBlock();
  // Point data.
  for (int f = 0; f < frames; ++f)
    for (int p = 0; p < points; ++p) {
      if (m.valid(f, p)) {
        const Eigen::Vector3d x = m.Position(f, p) * per_m;
        for (int a = 0; a < 3; ++a) w.F32(static_cast<float>(x(a)));
        w.F32(static_cast<float>(options.residual_measured));
      } else {
        for (int a = 0; a < 4; ++a) w.F32(a < 3 ? 0.0f : -1.0f);
      }
    }
  w.PadToBlock();
  return std::move(w.bytes());
}

void WriteC3d(const std::string& path, const MarkerTrajectories& m, const C3dWriteOptions& options) {
  WriteFileAtomically(path, SerializeC3d(m, path, options));
}

}  // namespace respira::data_io
