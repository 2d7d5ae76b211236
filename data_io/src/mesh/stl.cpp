// STL, ASCII and binary. STL stores a triangle soup (each facet repeats its
// corners); on read, corners with bit-identical coordinates are welded into
// one vertex (in order of first appearance), so that a closed STL surface
// reads as a closed mesh. Stored normals are ignored (the corner order gives
// the orientation); on write, normals are computed from the corners.
//
// Binary: 80-byte header, uint32 triangle count (little-endian), then per
// triangle 12 float32 (normal, 3 corners) and a uint16 attribute: 50 bytes.
// Unit: declared in the binary header or the ASCII solid's name, as respira
// writes them ("respira binary STL; unit: mm", "solid respira_unit_mm").
#include <unordered_map>

#include <Eigen/Geometry>

#include "mesh/mesh_parse_util.h"

namespace respira::data_io::mesh_detail {

namespace {

struct Key {
  double x, y, z;
  bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct KeyHash {
  size_t operator()(const Key& k) const {
    uint64_t h = 1469598103934665603ull;
    for (double d : {k.x, k.y, k.z}) {
      uint64_t u;
      std::memcpy(&u, &d, 8);
      h = (h ^ u) * 1099511628211ull;
      h ^= h >> 29;
    }
    return static_cast<size_t>(h);
  }
};

// Welds equal corners. -0.0 and 0.0 count as the same coordinate.
class Welder {
 public:
  explicit Welder(MeshBuilder& b) : b_(b) {}
  int64_t Corner(double x, double y, double z, const std::string& field) {
    const Key k{x + 0.0, y + 0.0, z + 0.0};
    auto it = index_.find(k);
    if (it != index_.end()) return it->second;
    b_.AddVertex(x, y, z, field);  // rejects NaN / inf before it enters the map
    const int64_t i = b_.vertex_count() - 1;
    index_.emplace(k, i);
    return i;
  }

 private:
  MeshBuilder& b_;
  std::unordered_map<Key, int64_t, KeyHash> index_;
};

Eigen::Vector3d Normal(const Mesh& m, Eigen::Index f) {
  const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

}  // namespace

Mesh ParseStlBinary(std::string_view bytes, const std::string& name, LengthUnit unit) {
  if (bytes.size() < 84)
    throw IoError(name, "header", "binary STL needs at least 84 bytes (80-byte header and triangle count), got " +
                                      std::to_string(bytes.size()));
  ByteReader r(bytes, 80);
  const uint32_t n = r.Read<uint32_t>(false);
  if (uint64_t(n) * 50 > r.remaining())
    throw IoError(name, "triangle count",
                  "header says " + std::to_string(n) + " triangles (" + std::to_string(uint64_t(n) * 50) +
                      " bytes), but only " + std::to_string(r.remaining()) +
                      " bytes follow the header (truncated file, or an ASCII STL read as binary)");
  // Trailing bytes after the last triangle are tolerated (some exporters pad).
  MeshBuilder b(name, unit);
  // The header is free text (respira's: "respira binary STL; unit: mm").
  const std::string_view header = bytes.substr(0, 80);
  if (const auto u = DeclaredUnit(header.substr(0, header.find('\0')))) b.DeclareUnit(*u);
  b.ReserveTriangles(n);
  Welder w(b);
  for (uint32_t t = 0; t < n; ++t) {
    const std::string field = "triangle " + std::to_string(t);
    r.Skip(12);  // normal
    int64_t c[3];
    for (int k = 0; k < 3; ++k) {
      const double x = r.Read<float>(false), y = r.Read<float>(false), z = r.Read<float>(false);
      c[k] = w.Corner(x, y, z, field);
    }
    r.Skip(2);  // attribute byte count
    b.AddTriangle(c[0], c[1], c[2], t, field);
  }
  return b.Finish("face");
}

Mesh ParseStlAscii(std::string_view bytes, const std::string& name, LengthUnit unit) {
  MeshBuilder b(name, unit);
  Welder w(b);
  TokenReader tr(bytes);
  std::string_view t;
  auto expect = [&](const char* word) {
    if (!tr.Next(t)) throw IoError(name, LineField(tr.line()), std::string("file ends early, expected '") + word + "'");
    if (!EqualsNoCase(t, word))
      throw IoError(name, LineField(tr.line()), std::string("expected '") + word + "', got " + Quote(t));
  };
  if (!tr.Next(t) || !EqualsNoCase(t, "solid"))
    throw IoError(name, "line 1", "ASCII STL must start with 'solid'");
  // The solid's name; respira's ("respira_unit_mm") states the unit.
  if (const auto u = DeclaredUnit(tr.RestOfLine())) b.DeclareUnit(*u);
  std::vector<int64_t> corners;
  int64_t facet = 0;
  while (tr.Next(t)) {
    if (EqualsNoCase(t, "endsolid")) {
      tr.RestOfLine();
      // Some files concatenate several solids.
      if (!tr.Next(t)) break;
      if (!EqualsNoCase(t, "solid")) throw IoError(name, LineField(tr.line()), "expected 'solid' after 'endsolid', got " + Quote(t));
      tr.RestOfLine();
      continue;
    }
    if (!EqualsNoCase(t, "facet")) throw IoError(name, LineField(tr.line()), "expected 'facet' or 'endsolid', got " + Quote(t));
    const int64_t facet_line = tr.line();
    const std::string ffield = LineField(facet_line);
    expect("normal");
    for (int k = 0; k < 3; ++k) {
      if (!tr.Next(t)) throw IoError(name, ffield, "file ends inside a facet normal");
      RequireDouble(name, LineField(tr.line()), t, "the facet normal");  // ignored, but must be a number
    }
    expect("outer");
    expect("loop");
    corners.clear();
    for (;;) {
      if (!tr.Next(t)) throw IoError(name, ffield, "file ends inside a facet");
      if (EqualsNoCase(t, "endloop")) break;
      if (!EqualsNoCase(t, "vertex")) throw IoError(name, LineField(tr.line()), "expected 'vertex' or 'endloop', got " + Quote(t));
      double xyz[3];
      for (int k = 0; k < 3; ++k) {
        if (!tr.Next(t)) throw IoError(name, LineField(tr.line()), "file ends inside a vertex");
        xyz[k] = RequireDouble(name, LineField(tr.line()), t, "a vertex coordinate");
      }
      corners.push_back(w.Corner(xyz[0], xyz[1], xyz[2], LineField(tr.line())));
    }
    expect("endfacet");
    if (corners.size() < 3)
      throw IoError(name, ffield, "facet " + std::to_string(facet) + " has " + std::to_string(corners.size()) + " vertices");
    b.AddPolygon(corners.data(), corners.size(), facet_line, ffield);
    ++facet;
  }
  return b.Finish("line");
}

std::string WriteStl(const Mesh& m, bool binary) {
  if (binary) {
    std::string s = "respira binary STL; unit: ";
    s += LengthUnitToString(m.unit);
    s.resize(80, ' ');
    AppendBinary<uint32_t>(s, static_cast<uint32_t>(m.F.rows()), false);
    s.reserve(84 + 50 * static_cast<size_t>(m.F.rows()));
    for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
      const Eigen::Vector3d n = Normal(m, f);
      for (int k = 0; k < 3; ++k) AppendBinary<float>(s, static_cast<float>(n[k]), false);
      for (int c = 0; c < 3; ++c)
        for (int k = 0; k < 3; ++k) AppendBinary<float>(s, static_cast<float>(m.V(m.F(f, c), k)), false);
      AppendBinary<uint16_t>(s, 0, false);
    }
    return s;
  }
  std::string s = "solid respira_unit_";
  s += LengthUnitToString(m.unit);
  s += '\n';
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d n = Normal(m, f);
    s += "facet normal";
    for (int k = 0; k < 3; ++k) {
      s += ' ';
      AppendDouble(s, n[k]);
    }
    s += "\n  outer loop\n";
    for (int c = 0; c < 3; ++c) {
      s += "    vertex";
      for (int k = 0; k < 3; ++k) {
        s += ' ';
        AppendDouble(s, m.V(m.F(f, c), k));
      }
      s += '\n';
    }
    s += "  endloop\nendfacet\n";
  }
  s += "endsolid respira_unit_";
  s += LengthUnitToString(m.unit);
  s += '\n';
  return s;
}

}  // namespace respira::data_io::mesh_detail
