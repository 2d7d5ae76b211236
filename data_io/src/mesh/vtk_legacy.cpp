// VTK legacy format, DATASET POLYDATA, ASCII or BINARY (big-endian, as VTK
// writes it). Read: POINTS, POLYGONS (fan-triangulated) and TRIANGLE_STRIPS
// (split into triangles, alternating orientation, degenerate stitching
// triangles dropped); VERTICES and LINES are skipped, FIELD and METADATA
// blocks are skipped, and reading stops at POINT_DATA / CELL_DATA. Both cell
// layouts are read: the classic one ("POLYGONS n size" then "k i0 .. ik-1"
// per cell, files of version <= 4.2) and VTK 9's one (version 5.1:
// "POLYGONS n_offsets n_conn" then OFFSETS and CONNECTIVITY arrays).
// Unit: the title line (line 2) may declare it ("respira mesh, unit: mm").
// Write: version 4.2 ASCII (readable by every VTK since 4), doubles printed
// with shortest round-trip decimals.
#include "mesh/mesh_parse_util.h"

namespace respira::data_io::mesh_detail {

namespace {

enum class Num { kF32, kF64, kI8, kU8, kI16, kU16, kI32, kU32, kI64, kU64 };

bool NumFromName(std::string_view s, Num& t) {
  struct N {
    const char* n;
    Num t;
  };
  static const N names[] = {{"float", Num::kF32},         {"double", Num::kF64},
                            {"char", Num::kI8},           {"unsigned_char", Num::kU8},
                            {"short", Num::kI16},         {"unsigned_short", Num::kU16},
                            {"int", Num::kI32},           {"unsigned_int", Num::kU32},
                            {"vtktypeint32", Num::kI32},  {"vtktypeuint32", Num::kU32},
                            {"vtktypeint64", Num::kI64},  {"vtktypeuint64", Num::kU64},
                            {"vtkidtype", Num::kI64}};
  for (const N& n : names)
    if (EqualsNoCase(s, n.n)) {
      t = n.t;
      return true;
    }
  return false;
}

size_t SizeOf(Num t) {
  switch (t) {
    case Num::kI8: case Num::kU8: return 1;
    case Num::kI16: case Num::kU16: return 2;
    case Num::kF32: case Num::kI32: case Num::kU32: return 4;
    case Num::kF64: case Num::kI64: case Num::kU64: return 8;
  }
  return 1;
}

class Parser {
 public:
  Parser(std::string_view bytes, const std::string& name, bool binary, size_t pos, int64_t line)
      : bytes_(bytes), name_(name), binary_(binary), tr_(bytes, pos, line) {}

  std::string Here() const { return LineField(tr_.line()); }

  bool NextKeyword(std::string_view& kw) { return tr_.Next(kw); }
  std::string_view Token(const char* what) {
    std::string_view t;
    if (!tr_.Next(t)) throw IoError(name_, Here(), std::string("file ends early, expected ") + what);
    return t;
  }
  int64_t Count(const char* what) {
    const std::string_view t = Token(what);
    const int64_t v = RequireInt(name_, Here(), t, what);
    if (v < 0) throw IoError(name_, Here(), std::string(what) + " is negative");
    return v;
  }
  Num Type(const char* what) {
    const std::string_view t = Token(what);
    Num n;
    if (!NumFromName(t, n)) throw IoError(name_, Here(), std::string("unsupported data type ") + Quote(t) + " for " + what);
    return n;
  }
  // Peeks at the next token without consuming it.
  bool PeekIs(const char* word) {
    TokenReader copy = tr_;
    std::string_view t;
    return copy.Next(t) && EqualsNoCase(t, word);
  }
  void SkipLine() { tr_.SkipLine(); }

  // Reads `n` numbers of type t (the block that follows a keyword line).
  // Checked against the bytes left before allocating.
  std::vector<double> Numbers(uint64_t n, Num t, const char* what) {
    if (binary_) {
      tr_.SkipLine();  // binary data starts after the keyword line
      CheckCountFits(name_, Here(), what, n, SizeOf(t), tr_.remaining());
    } else {
      CheckCountFits(name_, Here(), what, n, 2, tr_.remaining() + 1);
    }
    std::vector<double> v(n);
    if (binary_) {
      ByteReader br(bytes_, tr_.pos());
      for (uint64_t i = 0; i < n; ++i) {
        switch (t) {
          case Num::kF32: v[i] = br.Read<float>(true); break;
          case Num::kF64: v[i] = br.Read<double>(true); break;
          case Num::kI8: v[i] = br.Read<int8_t>(true); break;
          case Num::kU8: v[i] = br.Read<uint8_t>(true); break;
          case Num::kI16: v[i] = br.Read<int16_t>(true); break;
          case Num::kU16: v[i] = br.Read<uint16_t>(true); break;
          case Num::kI32: v[i] = br.Read<int32_t>(true); break;
          case Num::kU32: v[i] = br.Read<uint32_t>(true); break;
          case Num::kI64: v[i] = static_cast<double>(br.Read<int64_t>(true)); break;
          case Num::kU64: v[i] = static_cast<double>(br.Read<uint64_t>(true)); break;
        }
      }
      tr_.set_pos(br.pos());
      return v;
    }
    for (uint64_t i = 0; i < n; ++i) {
      const std::string_view tok = Token(what);
      v[i] = RequireDouble(name_, Here(), tok, what);
    }
    return v;
  }

  // Reads n integers (cell data) and checks each is integral.
  std::vector<int64_t> Integers(uint64_t n, Num t, const char* what) {
    const std::vector<double> d = Numbers(n, t, what);
    std::vector<int64_t> v(d.size());
    for (size_t i = 0; i < d.size(); ++i) {
      if (!(d[i] == std::floor(d[i])) || std::abs(d[i]) > 9.0e15)
        throw IoError(name_, Here(), std::string(what) + " holds a non-integer value");
      v[i] = static_cast<int64_t>(d[i]);
    }
    return v;
  }

  // METADATA blocks end at an empty line.
  void SkipMetadata() {
    tr_.SkipLine();
    for (;;) {
      if (tr_.remaining() == 0) return;
      const std::string_view rest = Trim(tr_.RestOfLine());
      if (rest.empty()) return;
    }
  }

  // FIELD name n, then per array: name components tuples type, and the data.
  void SkipField() {
    Token("field name");
    const int64_t arrays = Count("the number of field arrays");
    for (int64_t a = 0; a < arrays; ++a) {
      Token("array name");
      const int64_t nc = Count("the number of components");
      const int64_t nt = Count("the number of tuples");
      const std::string_view ty = Token("array type");
      if (nc > 0 && nt > int64_t(tr_.remaining()) / nc)
        throw IoError(name_, Here(), "field array larger than the file");
      if (EqualsNoCase(ty, "string") || EqualsNoCase(ty, "utf8_string"))
        throw IoError(name_, Here(), "string field arrays are not supported");
      Num t;
      if (!NumFromName(ty, t)) throw IoError(name_, Here(), "unsupported field array type " + Quote(ty));
      Numbers(uint64_t(nc * nt), t, "field array");
      if (PeekIs("METADATA")) {
        Token("METADATA");
        SkipMetadata();
      }
    }
  }

 private:
  std::string_view bytes_;
  const std::string& name_;
  bool binary_;
  TokenReader tr_;
};

}  // namespace

Mesh ParseVtkLegacy(std::string_view bytes, const std::string& name, LengthUnit unit) {
  LineReader lines(bytes);
  std::string_view line;
  if (!lines.Next(line) || Trim(line).substr(0, 5) != "# vtk")
    throw IoError(name, "line 1", "not a VTK legacy file (expected '# vtk DataFile Version ...')");
  if (!lines.Next(line)) throw IoError(name, "line 2", "file ends in the header (title line)");
  const std::optional<LengthUnit> title_unit = DeclaredUnit(line);  // "respira mesh, unit: m"
  if (!lines.Next(line)) throw IoError(name, "line 3", "file ends in the header (expected ASCII or BINARY)");
  const std::string_view enc = Trim(line);
  bool binary;
  if (EqualsNoCase(enc, "ASCII")) binary = false;
  else if (EqualsNoCase(enc, "BINARY")) binary = true;
  else throw IoError(name, "line 3", "expected ASCII or BINARY, got " + Quote(enc));

  Parser p(bytes, name, binary, lines.pos(), lines.line() + 1);
  std::string_view kw;
  if (!p.NextKeyword(kw) || !EqualsNoCase(kw, "DATASET")) throw IoError(name, p.Here(), "expected 'DATASET POLYDATA'");
  const std::string_view ds = p.Token("the dataset type");
  if (!EqualsNoCase(ds, "POLYDATA"))
    throw IoError(name, p.Here(), "dataset type " + Quote(ds) + " is not supported (only POLYDATA)");

  MeshBuilder b(name, unit);
  if (title_unit) b.DeclareUnit(*title_unit);
  bool have_points = false;
  while (p.NextKeyword(kw)) {
    if (EqualsNoCase(kw, "POINTS")) {
      if (have_points) throw IoError(name, p.Here(), "a second POINTS section");
      const int64_t n = p.Count("the point count");
      const Num t = p.Type("POINTS");
      if (n > kMaxCount) throw IoError(name, p.Here(), "point count " + std::to_string(n) + " exceeds the limit");
      const std::vector<double> xyz = p.Numbers(3 * uint64_t(n), t, "POINTS");
      b.ReserveVertices(n);
      for (int64_t i = 0; i < n; ++i) b.AddVertex(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2], "point " + std::to_string(i));
      have_points = true;
    } else if (EqualsNoCase(kw, "POLYGONS") || EqualsNoCase(kw, "TRIANGLE_STRIPS") ||
               EqualsNoCase(kw, "VERTICES") || EqualsNoCase(kw, "LINES")) {
      const std::string section(kw);
      const std::string field = section + " (" + p.Here() + ")";
      const bool polys = EqualsNoCase(kw, "POLYGONS"), strips = EqualsNoCase(kw, "TRIANGLE_STRIPS");
      const int64_t a = p.Count("the cell count");
      const int64_t c = p.Count("the cell array size");
      // Cells as (start, size) into `conn`.
      std::vector<int64_t> conn, start, size;
      if (p.PeekIs("OFFSETS")) {
        p.Token("OFFSETS");
        const std::vector<int64_t> off = p.Integers(uint64_t(a), p.Type("OFFSETS"), "OFFSETS");
        if (!p.PeekIs("CONNECTIVITY")) throw IoError(name, p.Here(), "expected CONNECTIVITY after OFFSETS");
        p.Token("CONNECTIVITY");
        conn = p.Integers(uint64_t(c), p.Type("CONNECTIVITY"), "CONNECTIVITY");
        if (a > 0 && (off[0] != 0 || off[size_t(a - 1)] != c))
          throw IoError(name, field, "OFFSETS must run from 0 to the connectivity size " + std::to_string(c));
        for (int64_t i = 0; i + 1 < a; ++i) {
          if (off[size_t(i + 1)] < off[size_t(i)]) throw IoError(name, field, "OFFSETS decrease at cell " + std::to_string(i));
          start.push_back(off[size_t(i)]);
          size.push_back(off[size_t(i + 1)] - off[size_t(i)]);
        }
      } else {
        if (a > c) throw IoError(name, field, "more cells (" + std::to_string(a) + ") than the cell array size " + std::to_string(c));
        conn = p.Integers(uint64_t(c), Num::kI32, section.c_str());
        int64_t pos = 0;
        for (int64_t i = 0; i < a; ++i) {
          if (pos >= c) throw IoError(name, field, "cell " + std::to_string(i) + " runs past the cell array");
          const int64_t k = conn[size_t(pos)];
          if (k < 0 || k > c - pos - 1)
            throw IoError(name, field, "cell " + std::to_string(i) + " has a bad vertex count " + std::to_string(k));
          start.push_back(pos + 1);
          size.push_back(k);
          pos += 1 + k;
        }
      }
      if (!polys && !strips) continue;
      for (size_t i = 0; i < start.size(); ++i) {
        const std::string cfield = section + " cell " + std::to_string(i);
        const int64_t* s = conn.data() + start[i];
        if (polys) {
          b.AddPolygon(s, size_t(size[i]), int64_t(i), cfield);
          continue;
        }
        if (size[i] < 3) throw IoError(name, cfield, "triangle strip with fewer than 3 points");
        for (int64_t j = 0; j + 2 < size[i]; ++j) {
          int64_t t0 = s[j], t1 = s[j + 1];
          const int64_t t2 = s[j + 2];
          if (j % 2) std::swap(t0, t1);
          if (t0 == t1 || t1 == t2 || t0 == t2) continue;  // stitching triangle
          b.AddTriangle(t0, t1, t2, int64_t(i), cfield);
        }
      }
    } else if (EqualsNoCase(kw, "METADATA")) {
      p.SkipMetadata();
    } else if (EqualsNoCase(kw, "FIELD")) {
      p.SkipField();
    } else if (EqualsNoCase(kw, "POINT_DATA") || EqualsNoCase(kw, "CELL_DATA")) {
      break;  // attributes follow; the geometry is complete
    } else {
      throw IoError(name, p.Here(), "unknown keyword " + Quote(kw));
    }
  }
  if (!have_points) throw IoError(name, "POINTS", "no POINTS section");
  return b.Finish("cell");
}

std::string WriteVtkLegacy(const Mesh& m) {
  std::string s = "# vtk DataFile Version 4.2\nrespira mesh, unit: ";
  s += LengthUnitToString(m.unit);
  s += "\nASCII\nDATASET POLYDATA\nPOINTS ";
  AppendInt(s, m.V.rows());
  s += " double\n";
  AppendVertexRows(s, m.V);
  s += "POLYGONS ";
  AppendInt(s, m.F.rows());
  s += ' ';
  AppendInt(s, 4 * int64_t(m.F.rows()));
  s += '\n';
  AppendTriangleRows(s, m.F);
  return s;
}

}  // namespace respira::data_io::mesh_detail
