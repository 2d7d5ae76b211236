#pragma once
// Private helpers shared by the mesh parsers: a builder that checks vertices
// and faces as they come, text and byte readers that track where they are (for
// error messages), and locale-independent number formatting.
//
// Contract of every parser built on these: nothing is allocated from a count
// read in the file before that count has been checked against the bytes left;
// every error is an IoError naming the input (`name`), the place (line or
// element) and the problem.
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "respira/data_io/error.h"
#include "respira/data_io/mesh.h"

namespace respira::data_io::mesh_detail {

// Largest vertex or triangle count a Mesh can hold (Eigen int indices).
constexpr int64_t kMaxCount = std::numeric_limits<int>::max();

inline std::string LineField(int64_t line) { return "line " + std::to_string(line); }

// Collects vertices and polygons; polygons are fan-triangulated
// (p0, p_i, p_i+1), which keeps their orientation.
class MeshBuilder {
 public:
  MeshBuilder(std::string name, LengthUnit unit) : name_(std::move(name)), unit_(unit) {}

  // The file states its unit (a comment, a title): it replaces the caller's.
  void DeclareUnit(LengthUnit u) {
    unit_ = u;
    unit_declared_ = true;
  }

  const std::string& name() const { return name_; }
  // Indices in messages are shown as in the file: 0-based, or 1-based (OBJ).
  void set_index_base(int base) { index_base_ = base; }
  int64_t vertex_count() const { return static_cast<int64_t>(xyz_.size() / 3); }

  // Reserve only what the caller has already bounded by the input size.
  void ReserveVertices(int64_t n) { xyz_.reserve(static_cast<size_t>(3 * n)); }
  void ReserveTriangles(int64_t n) {
    tri_.reserve(static_cast<size_t>(3 * n));
    where_.reserve(static_cast<size_t>(n));
  }

  // Throws if a coordinate is NaN or infinite. `field` names the place.
  void AddVertex(double x, double y, double z, const std::string& field) {
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
      throw IoError(name_, field, "vertex " + std::to_string(vertex_count()) +
                                      " has a non-finite coordinate (NaN or infinity)");
    if (vertex_count() >= kMaxCount) throw IoError(name_, field, "too many vertices");
    xyz_.push_back(x);
    xyz_.push_back(y);
    xyz_.push_back(z);
  }

  // A polygon of n >= 3 0-based indices. `where` (a line number for text
  // formats, a face number for binary ones) is kept for the range check.
  void AddPolygon(const int64_t* idx, size_t n, int64_t where, const std::string& field) {
    if (n < 3)
      throw IoError(name_, field, "face with " + std::to_string(n) + " vertices (at least 3 needed)");
    for (size_t i = 0; i < n; ++i) CheckIndex(idx[i], where, field);
    for (size_t i = 1; i + 1 < n; ++i) PushTriangle(idx[0], idx[i], idx[i + 1], where, field);
  }
  void AddTriangle(int64_t a, int64_t b, int64_t c, int64_t where, const std::string& field) {
    CheckIndex(a, where, field);
    CheckIndex(b, where, field);
    CheckIndex(c, where, field);
    PushTriangle(a, b, c, where, field);
  }

  // `where_kind` is "line" or "face": how `where` reads in a message.
  Mesh Finish(const char* where_kind) const {
    const int64_t nv = vertex_count();
    const size_t nt = tri_.size() / 3;
    for (size_t t = 0; t < nt; ++t)
      for (int k = 0; k < 3; ++k) {
        const int64_t i = tri_[3 * t + k];
        if (i >= nv)
          throw IoError(name_, std::string(where_kind) + " " + std::to_string(where_[t]),
                        "vertex index " + std::to_string(i + index_base_) + " out of range (the file has " +
                            std::to_string(nv) + " vertices" + (index_base_ ? ", numbered from 1)" : ")"));
      }
    Mesh m;
    m.unit = unit_;
    m.unit_declared = unit_declared_;
    m.V.resize(nv, 3);
    for (int64_t i = 0; i < nv; ++i)
      for (int k = 0; k < 3; ++k) m.V(i, k) = xyz_[static_cast<size_t>(3 * i + k)];
    m.F.resize(static_cast<Eigen::Index>(nt), 3);
    for (size_t t = 0; t < nt; ++t)
      for (int k = 0; k < 3; ++k) m.F(static_cast<Eigen::Index>(t), k) = static_cast<int>(tri_[3 * t + k]);
    return m;
  }

 private:
  void CheckIndex(int64_t i, int64_t /*where*/, const std::string& field) const {
    if (i < 0) throw IoError(name_, field, "negative vertex index " + std::to_string(i));
    if (i >= kMaxCount) throw IoError(name_, field, "vertex index " + std::to_string(i) + " out of range");
  }
  void PushTriangle(int64_t a, int64_t b, int64_t c, int64_t where, const std::string& field) {
    if (static_cast<int64_t>(where_.size()) >= kMaxCount) throw IoError(name_, field, "too many faces");
    tri_.push_back(static_cast<int32_t>(a));
    tri_.push_back(static_cast<int32_t>(b));
    tri_.push_back(static_cast<int32_t>(c));
    where_.push_back(where);
  }

  std::string name_;
  LengthUnit unit_;
  bool unit_declared_ = false;
  std::vector<double> xyz_;
  std::vector<int32_t> tri_;
  std::vector<int64_t> where_;
  int index_base_ = 0;
};

inline bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

inline std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsSpace(s.back())) s.remove_suffix(1);
  return s;
}

// Splits on blanks into `out` (cleared first).
inline void SplitWs(std::string_view s, std::vector<std::string_view>& out) {
  out.clear();
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && IsSpace(s[i])) ++i;
    const size_t b = i;
    while (i < s.size() && !IsSpace(s[i])) ++i;
    if (i > b) out.push_back(s.substr(b, i - b));
  }
}

inline bool EqualsNoCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    char x = a[i], y = b[i];
    if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
    if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
    if (x != y) return false;
  }
  return true;
}

// The length unit a free-text comment declares, as respira writes it and as
// other tools commonly do: "unit: mm", "units = m", "unit m", "respira_unit_mm"
// (the word "unit" or "units", case-insensitive, then ':', '=', '_' or blanks,
// then a unit LengthUnitFromString knows). nullopt if the text declares none
// ("unit test" declares nothing).
inline std::optional<LengthUnit> DeclaredUnit(std::string_view text) {
  auto lower = [](char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); };
  auto alnum = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0; };
  for (size_t p = 0; p + 4 <= text.size(); ++p) {
    if (lower(text[p]) != 'u' || lower(text[p + 1]) != 'n' || lower(text[p + 2]) != 'i' || lower(text[p + 3]) != 't')
      continue;
    if (p > 0 && alnum(text[p - 1])) continue;  // "community"
    size_t q = p + 4;
    if (q < text.size() && lower(text[q]) == 's') ++q;
    const size_t sep = q;
    while (q < text.size() && (text[q] == ':' || text[q] == '=' || text[q] == '_' || text[q] == ' ' || text[q] == '\t'))
      ++q;
    if (q == sep) continue;  // "unitary"
    const size_t b = q;
    while (q < text.size() && std::isalpha(static_cast<unsigned char>(text[q]))) ++q;
    if (q == b || (q < text.size() && alnum(text[q]))) continue;  // "unit 3d"
    if (auto u = LengthUnitFromString(std::string(text.substr(b, q - b)))) return u;
  }
  return std::nullopt;
}

// Whole-token number parsing, independent of the C locale. A leading '+' is
// accepted. Returns false if the token is not entirely a number.
inline bool ParseDouble(std::string_view t, double& out) {
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  if (t.empty()) return false;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), out);
  if (r.ec == std::errc::result_out_of_range) {
    out = std::numeric_limits<double>::infinity();  // rejected later as non-finite
    return r.ptr == t.data() + t.size();
  }
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}
inline bool ParseInt64(std::string_view t, int64_t& out) {
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  if (t.empty()) return false;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

inline std::string Quote(std::string_view t) {
  constexpr size_t kMax = 40;  // keep messages short for binary garbage
  std::string s;
  for (char c : t.substr(0, kMax)) s += (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) ? '?' : c;
  if (t.size() > kMax) s += "...";
  return "'" + s + "'";
}

inline double RequireDouble(const std::string& name, const std::string& field, std::string_view t,
                            const char* what) {
  double v;
  if (!ParseDouble(t, v)) throw IoError(name, field, std::string("expected a number for ") + what + ", got " + Quote(t));
  return v;
}
inline int64_t RequireInt(const std::string& name, const std::string& field, std::string_view t,
                          const char* what) {
  int64_t v;
  if (!ParseInt64(t, v)) throw IoError(name, field, std::string("expected an integer for ") + what + ", got " + Quote(t));
  return v;
}

// Reads text line by line, counting lines from 1.
class LineReader {
 public:
  explicit LineReader(std::string_view s) : s_(s) {}
  // Next line without its terminator ("\n" or "\r\n"); false at the end.
  bool Next(std::string_view& line) {
    if (pos_ >= s_.size()) return false;
    size_t e = s_.find('\n', pos_);
    if (e == std::string_view::npos) e = s_.size();
    line = s_.substr(pos_, e - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = e + 1;
    ++line_;
    return true;
  }
  int64_t line() const { return line_; }
  size_t pos() const { return pos_ > s_.size() ? s_.size() : pos_; }
  size_t remaining() const { return s_.size() - pos(); }

 private:
  std::string_view s_;
  size_t pos_ = 0;
  int64_t line_ = 0;
};

// Reads blank-separated tokens across lines, counting lines from 1.
class TokenReader {
 public:
  explicit TokenReader(std::string_view s, size_t pos = 0, int64_t line = 1) : s_(s), pos_(pos), line_(line) {}
  bool Next(std::string_view& tok) {
    while (pos_ < s_.size() && IsSpace(s_[pos_])) {
      if (s_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= s_.size()) return false;
    const size_t b = pos_;
    while (pos_ < s_.size() && !IsSpace(s_[pos_])) ++pos_;
    tok = s_.substr(b, pos_ - b);
    return true;
  }
  // Skips the rest of the current line, including its '\n'.
  void SkipLine() {
    while (pos_ < s_.size() && s_[pos_] != '\n') ++pos_;
    if (pos_ < s_.size()) {
      ++pos_;
      ++line_;
    }
  }
  // The rest of the current line (without the terminator), consumed.
  std::string_view RestOfLine() {
    const size_t b = pos_;
    while (pos_ < s_.size() && s_[pos_] != '\n') ++pos_;
    std::string_view r = s_.substr(b, pos_ - b);
    if (!r.empty() && r.back() == '\r') r.remove_suffix(1);
    if (pos_ < s_.size()) {
      ++pos_;
      ++line_;
    }
    return r;
  }
  int64_t line() const { return line_; }
  size_t pos() const { return pos_; }
  void set_pos(size_t p) { pos_ = p; }
  size_t remaining() const { return pos_ >= s_.size() ? 0 : s_.size() - pos_; }

 private:
  std::string_view s_;
  size_t pos_;
  int64_t line_;
};

// Bounds-checked reads of binary values in either byte order.
class ByteReader {
 public:
  ByteReader(std::string_view s, size_t pos = 0) : s_(s), pos_(pos) {}
  size_t pos() const { return pos_; }
  size_t remaining() const { return s_.size() - pos_; }
  bool Has(size_t n) const { return n <= remaining(); }
  void Skip(size_t n) { pos_ += n; }  // caller checked Has(n)

  // Reads a T stored in `n = sizeof(T)` bytes; caller checked Has(sizeof(T)).
  template <typename T>
  T Read(bool big_endian) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, s_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    if (big_endian != kHostBigEndian)
      for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
  }

 private:
  static constexpr bool kHostBigEndian = false;  // x86-64/aarch64 Linux; checked in mesh_io.cpp
  std::string_view s_;
  size_t pos_;
};

template <typename T>
inline void AppendBinary(std::string& out, T v, bool big_endian) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big_endian)
    for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  out.append(reinterpret_cast<const char*>(b), sizeof(T));
}

// Shortest decimal text that reads back to exactly the same double.
inline void AppendDouble(std::string& out, double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}
inline void AppendInt(std::string& out, int64_t v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

// Text rows shared by the ASCII writers (OFF, PLY, VTK legacy): one vertex
// per line "x y z", one triangle per line "3 a b c".
inline void AppendVertexRows(std::string& s, const Eigen::MatrixX3d& V) {
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    for (int k = 0; k < 3; ++k) {
      if (k) s += ' ';
      AppendDouble(s, V(i, k));
    }
    s += '\n';
  }
}
inline void AppendTriangleRows(std::string& s, const Eigen::Matrix<int, Eigen::Dynamic, 3>& F) {
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    s += '3';
    for (int k = 0; k < 3; ++k) {
      s += ' ';
      AppendInt(s, F(f, k));
    }
    s += '\n';
  }
}

// Fails unless `count` items of at least `min_bytes` each fit in `available`
// bytes: the guard that runs before any allocation sized by a file's count.
inline void CheckCountFits(const std::string& name, const std::string& field, const char* what,
                           uint64_t count, uint64_t min_bytes, uint64_t available) {
  if (min_bytes == 0) min_bytes = 1;
  if (count > available / min_bytes)
    throw IoError(name, field,
                  std::string(what) + " count " + std::to_string(count) + " needs at least " +
                      (count > std::numeric_limits<uint64_t>::max() / min_bytes
                           ? std::string("an absurd number of")
                           : std::to_string(count * min_bytes)) +
                      " bytes, but only " + std::to_string(available) + " remain (truncated or corrupt file)");
  if (count > static_cast<uint64_t>(kMaxCount))
    throw IoError(name, field, std::string(what) + " count " + std::to_string(count) + " exceeds the limit of " +
                                   std::to_string(kMaxCount));
}

// Per-format parsers and writers (one .cpp each).
Mesh ParseObj(std::string_view bytes, const std::string& name, LengthUnit unit);
Mesh ParseOff(std::string_view bytes, const std::string& name, LengthUnit unit);
Mesh ParseStlAscii(std::string_view bytes, const std::string& name, LengthUnit unit);
Mesh ParseStlBinary(std::string_view bytes, const std::string& name, LengthUnit unit);
Mesh ParsePly(std::string_view bytes, const std::string& name, LengthUnit unit);
Mesh ParseVtkLegacy(std::string_view bytes, const std::string& name, LengthUnit unit);
std::string WriteObj(const Mesh& m);
std::string WriteOff(const Mesh& m);
std::string WriteStl(const Mesh& m, bool binary);
std::string WritePly(const Mesh& m, bool binary);
std::string WriteVtkLegacy(const Mesh& m);

}  // namespace respira::data_io::mesh_detail
