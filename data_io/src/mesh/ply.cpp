// Stanford PLY, ASCII and binary (little- and big-endian).
//
// Read: the "vertex" element's x, y, z (any scalar type) and the "face"
// element's list "vertex_indices" (or "vertex_index"; any integer count and
// index types). Every other property and element (normals, colours, edges,
// materials, ...) is skipped. Elements may come in any order.
// Unit: the first comment (or obj_info) that declares one ("comment ...
// unit: mm", see DeclaredUnit) sets the mesh's unit.
// Write: "vertex" with x, y, z and "face" with "list uchar int vertex_indices";
// ASCII with shortest round-trip decimals, binary little-endian float32.
#include <array>

#include "mesh/mesh_parse_util.h"

namespace respira::data_io::mesh_detail {

namespace {

enum class Type { kI8, kU8, kI16, kU16, kI32, kU32, kF32, kF64 };

bool TypeFromName(std::string_view s, Type& t) {
  static const std::array<std::pair<const char*, Type>, 16> names{{
      {"char", Type::kI8}, {"int8", Type::kI8}, {"uchar", Type::kU8}, {"uint8", Type::kU8},
      {"short", Type::kI16}, {"int16", Type::kI16}, {"ushort", Type::kU16}, {"uint16", Type::kU16},
      {"int", Type::kI32}, {"int32", Type::kI32}, {"uint", Type::kU32}, {"uint32", Type::kU32},
      {"float", Type::kF32}, {"float32", Type::kF32}, {"double", Type::kF64}, {"float64", Type::kF64},
  }};
  for (const auto& [n, ty] : names)
    if (s == n) {
      t = ty;
      return true;
    }
  return false;
}

size_t SizeOf(Type t) {
  switch (t) {
    case Type::kI8: case Type::kU8: return 1;
    case Type::kI16: case Type::kU16: return 2;
    case Type::kI32: case Type::kU32: case Type::kF32: return 4;
    case Type::kF64: return 8;
  }
  return 1;
}
bool IsInteger(Type t) { return t != Type::kF32 && t != Type::kF64; }

struct Property {
  std::string name;
  Type type = Type::kF32;        // the value type (the item type for lists)
  bool is_list = false;
  Type count_type = Type::kU8;   // lists only
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Property> props;
  int64_t header_line = 0;
};

enum class Encoding { kAscii, kBinaryLE, kBinaryBE };

// Reads one value of type t, from tokens (ASCII) or bytes (binary).
class ValueReader {
 public:
  ValueReader(std::string_view body, Encoding enc, const std::string& name, int64_t body_line)
      : enc_(enc), name_(name), tokens_(body, 0, body_line), bytes_(body) {}

  double Read(Type t, const std::string& field) {
    if (enc_ == Encoding::kAscii) {
      std::string_view tok;
      if (!tokens_.Next(tok)) throw IoError(name_, field, "file ends early");
      double v;
      if (!ParseDouble(tok, v)) throw IoError(name_, field, "expected a number, got " + Quote(tok) + " (" + LineField(tokens_.line()) + ")");
      return v;
    }
    if (!bytes_.Has(SizeOf(t))) throw IoError(name_, field, "file ends early (truncated binary data)");
    const bool be = enc_ == Encoding::kBinaryBE;
    switch (t) {
      case Type::kI8: return bytes_.Read<int8_t>(be);
      case Type::kU8: return bytes_.Read<uint8_t>(be);
      case Type::kI16: return bytes_.Read<int16_t>(be);
      case Type::kU16: return bytes_.Read<uint16_t>(be);
      case Type::kI32: return bytes_.Read<int32_t>(be);
      case Type::kU32: return bytes_.Read<uint32_t>(be);
      case Type::kF32: return bytes_.Read<float>(be);
      case Type::kF64: return bytes_.Read<double>(be);
    }
    return 0;
  }

  // Skips n values of type t (a list's items we do not use).
  void Skip(Type t, uint64_t n, const std::string& field) {
    if (enc_ == Encoding::kAscii) {
      std::string_view tok;
      for (uint64_t i = 0; i < n; ++i)
        if (!tokens_.Next(tok)) throw IoError(name_, field, "file ends early");
      return;
    }
    if (n > bytes_.remaining() / SizeOf(t)) throw IoError(name_, field, "file ends early (truncated binary data)");
    bytes_.Skip(n * SizeOf(t));
  }

  uint64_t remaining() const { return enc_ == Encoding::kAscii ? tokens_.remaining() : bytes_.remaining(); }
  bool ascii() const { return enc_ == Encoding::kAscii; }

 private:
  Encoding enc_;
  const std::string& name_;
  TokenReader tokens_;
  ByteReader bytes_;
};

// An integer-valued property value (a list count or an index) as int64.
int64_t AsIndex(double v, const std::string& name, const std::string& field, const char* what) {
  if (!(v == std::floor(v)) || v < -9.0e15 || v > 9.0e15)
    throw IoError(name, field, std::string(what) + " is not an integer");
  return static_cast<int64_t>(v);
}

}  // namespace

Mesh ParsePly(std::string_view bytes, const std::string& name, LengthUnit unit) {
  LineReader lines(bytes);
  std::string_view line;
  std::vector<std::string_view> tok;
  if (!lines.Next(line) || Trim(line) != "ply") throw IoError(name, "line 1", "not a PLY file (expected 'ply')");
  Encoding enc = Encoding::kAscii;
  bool have_format = false, have_end = false, unit_declared = false;
  std::vector<Element> elements;
  while (lines.Next(line)) {
    SplitWs(line, tok);
    const std::string field = LineField(lines.line());
    if (tok.empty()) continue;
    const std::string_view kw = tok[0];
    if (kw == "comment" || kw == "obj_info") {
      if (!unit_declared)
        if (const auto u = DeclaredUnit(line.substr(kw.size()))) {
          unit = *u;
          unit_declared = true;
        }
      continue;
    }
    if (kw == "end_header") {
      have_end = true;
      break;
    }
    if (kw == "format") {
      if (tok.size() < 2) throw IoError(name, field, "format line needs an encoding");
      if (tok[1] == "ascii") enc = Encoding::kAscii;
      else if (tok[1] == "binary_little_endian") enc = Encoding::kBinaryLE;
      else if (tok[1] == "binary_big_endian") enc = Encoding::kBinaryBE;
      else throw IoError(name, field, "unknown PLY format " + Quote(tok[1]));
      have_format = true;
    } else if (kw == "element") {
      if (tok.size() != 3) throw IoError(name, field, "expected 'element <name> <count>'");
      Element e;
      e.name = std::string(tok[1]);
      int64_t c;
      if (!ParseInt64(tok[2], c) || c < 0)
        throw IoError(name, field, "element '" + e.name + "': bad count " + Quote(tok[2]));
      e.count = uint64_t(c);
      e.header_line = lines.line();
      elements.push_back(std::move(e));
    } else if (kw == "property") {
      if (elements.empty()) throw IoError(name, field, "property before any element");
      Property p;
      if (tok.size() == 5 && tok[1] == "list") {
        p.is_list = true;
        if (!TypeFromName(tok[2], p.count_type) || !IsInteger(p.count_type))
          throw IoError(name, field, "bad list count type " + Quote(tok[2]));
        if (!TypeFromName(tok[3], p.type)) throw IoError(name, field, "unknown property type " + Quote(tok[3]));
        p.name = std::string(tok[4]);
      } else if (tok.size() == 3) {
        if (!TypeFromName(tok[1], p.type)) throw IoError(name, field, "unknown property type " + Quote(tok[1]));
        p.name = std::string(tok[2]);
      } else {
        throw IoError(name, field, "expected 'property <type> <name>' or 'property list <type> <type> <name>'");
      }
      elements.back().props.push_back(std::move(p));
    } else {
      throw IoError(name, field, "unknown header keyword " + Quote(kw));
    }
  }
  if (!have_end) throw IoError(name, "header", "no 'end_header' line");
  if (!have_format) throw IoError(name, "header", "no 'format' line");
  const int64_t body_line = lines.line() + 1;
  const std::string_view body = bytes.substr(lines.pos());

  // Check every count against the body size before allocating anything: an
  // ASCII value takes at least 2 bytes (digit and separator), a binary one its
  // size; a face carries at least 3 indices.
  const uint64_t avail = (enc == Encoding::kAscii ? body.size() + 1 : body.size());
  uint64_t need = 0;
  const Element* vertex_el = nullptr;
  const Element* face_el = nullptr;
  for (const Element& e : elements) {
    uint64_t rec = 0;
    for (const Property& p : e.props) {
      const bool is_face_list = e.name == "face" && p.is_list &&
                                (p.name == "vertex_indices" || p.name == "vertex_index");
      if (enc == Encoding::kAscii) rec += 2 * (p.is_list ? 1 + (is_face_list ? 3 : 0) : 1);
      else rec += p.is_list ? SizeOf(p.count_type) + (is_face_list ? 3 * SizeOf(p.type) : 0) : SizeOf(p.type);
    }
    const std::string field = "element '" + e.name + "' (" + LineField(e.header_line) + ")";
    if (rec == 0 && e.count > 0 && (e.name == "vertex" || e.name == "face"))
      throw IoError(name, field, "element has no properties");
    if (rec > 0) {
      CheckCountFits(name, field, e.name.c_str(), e.count, rec, avail - need);
      need += e.count * rec;
    }
    if (e.name == "vertex") vertex_el = &e;
    if (e.name == "face") face_el = &e;
  }
  if (!vertex_el) throw IoError(name, "header", "no 'vertex' element");

  int xyz_prop[3] = {-1, -1, -1};
  for (size_t i = 0; i < vertex_el->props.size(); ++i) {
    const Property& p = vertex_el->props[i];
    for (int k = 0; k < 3; ++k)
      if (!p.is_list && p.name == std::string(1, char('x' + k))) xyz_prop[k] = int(i);
  }
  for (int k = 0; k < 3; ++k)
    if (xyz_prop[k] < 0)
      throw IoError(name, "element 'vertex'", std::string("no scalar property '") + char('x' + k) + "'");
  int face_prop = -1;
  if (face_el) {
    for (size_t i = 0; i < face_el->props.size(); ++i) {
      const Property& p = face_el->props[i];
      if (p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index")) face_prop = int(i);
    }
    if (face_prop < 0) throw IoError(name, "element 'face'", "no list property 'vertex_indices'");
  }

  MeshBuilder b(name, unit);
  if (unit_declared) b.DeclareUnit(unit);
  b.ReserveVertices(int64_t(vertex_el->count));
  if (face_el) b.ReserveTriangles(int64_t(face_el->count));
  ValueReader r(body, enc, name, body_line);
  std::vector<int64_t> idx;
  for (const Element& e : elements) {
    const bool is_vertex = &e == vertex_el, is_face = &e == face_el;
    if (e.props.empty()) continue;  // nothing stored, whatever its count
    for (uint64_t n = 0; n < e.count; ++n) {
      const std::string field = e.name + " " + std::to_string(n);
      double xyz[3] = {0, 0, 0};
      for (size_t i = 0; i < e.props.size(); ++i) {
        const Property& p = e.props[i];
        if (!p.is_list) {
          const double v = r.Read(p.type, field);
          if (is_vertex)
            for (int k = 0; k < 3; ++k)
              if (xyz_prop[k] == int(i)) xyz[k] = v;
          continue;
        }
        const int64_t count = AsIndex(r.Read(p.count_type, field), name, field, "list count");
        if (count < 0) throw IoError(name, field, "negative list count " + std::to_string(count));
        if (is_face && int(i) == face_prop) {
          if (count < 3) throw IoError(name, field, "face with " + std::to_string(count) + " vertices (at least 3 needed)");
          // Bounded by the bytes left, so the allocation below is too.
          if (uint64_t(count) > r.remaining() / (r.ascii() ? 1 : SizeOf(p.type)))
            throw IoError(name, field, "list of " + std::to_string(count) + " indices runs past the end of the file");
          idx.clear();
          for (int64_t k = 0; k < count; ++k) idx.push_back(AsIndex(r.Read(p.type, field), name, field, "vertex index"));
          b.AddPolygon(idx.data(), idx.size(), int64_t(n), field);
        } else {
          r.Skip(p.type, uint64_t(count), field);
        }
      }
      if (is_vertex) b.AddVertex(xyz[0], xyz[1], xyz[2], field);
    }
  }
  return b.Finish("face");
}

std::string WritePly(const Mesh& m, bool binary) {
  std::string s = "ply\nformat ";
  s += binary ? "binary_little_endian" : "ascii";
  s += " 1.0\ncomment written by respira; unit: ";
  s += LengthUnitToString(m.unit);
  s += "\nelement vertex ";
  AppendInt(s, m.V.rows());
  const char* vt = binary ? "float" : "double";
  s += std::string("\nproperty ") + vt + " x\nproperty " + vt + " y\nproperty " + vt + " z\nelement face ";
  AppendInt(s, m.F.rows());
  s += "\nproperty list uchar int vertex_indices\nend_header\n";
  if (binary) {
    s.reserve(s.size() + 12 * size_t(m.V.rows()) + 13 * size_t(m.F.rows()));
    for (Eigen::Index i = 0; i < m.V.rows(); ++i)
      for (int k = 0; k < 3; ++k) AppendBinary<float>(s, static_cast<float>(m.V(i, k)), false);
    for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
      AppendBinary<uint8_t>(s, 3, false);
      for (int k = 0; k < 3; ++k) AppendBinary<int32_t>(s, m.F(f, k), false);
    }
    return s;
  }
  AppendVertexRows(s, m.V);
  AppendTriangleRows(s, m.F);
  return s;
}

}  // namespace respira::data_io::mesh_detail
