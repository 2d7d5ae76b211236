// Wavefront OBJ: "v x y z [w | r g b]" and "f i[/t][/n] ..." lines (1-based
// indices, negative = relative to the last vertex defined). Texture
// coordinates, normals, groups, materials, lines and points are ignored. The
// first '#' comment that declares a unit ("# ... unit: mm") sets the mesh's.
#include "mesh/mesh_parse_util.h"

namespace respira::data_io::mesh_detail {

Mesh ParseObj(std::string_view bytes, const std::string& name, LengthUnit unit) {
  MeshBuilder b(name, unit);
  b.set_index_base(1);
  LineReader lines(bytes);
  std::string_view line;
  std::vector<std::string_view> tok;
  std::vector<int64_t> idx;
  bool declared = false;
  while (lines.Next(line)) {
    const size_t hash = line.find('#');
    if (hash != std::string_view::npos) {
      if (!declared)
        if (const auto u = DeclaredUnit(line.substr(hash + 1))) {
          b.DeclareUnit(*u);
          declared = true;
        }
      line = line.substr(0, hash);
    }
    SplitWs(line, tok);
    if (tok.empty()) continue;
    const std::string field = LineField(lines.line());
    if (tok[0] == "v") {
      if (tok.size() < 4) throw IoError(name, field, "vertex needs 3 coordinates");
      b.AddVertex(RequireDouble(name, field, tok[1], "x"), RequireDouble(name, field, tok[2], "y"),
                  RequireDouble(name, field, tok[3], "z"), field);
    } else if (tok[0] == "f") {
      idx.clear();
      for (size_t k = 1; k < tok.size(); ++k) {
        std::string_view ref = tok[k];
        ref = ref.substr(0, ref.find('/'));  // "i/t/n" -> "i"
        const int64_t i = RequireInt(name, field, ref, "a face vertex index");
        if (i == 0) throw IoError(name, field, "vertex index 0 (OBJ indices start at 1)");
        if (i < 0) {
          // Relative to the vertices read so far; must land on one of them.
          if (-i > b.vertex_count())
            throw IoError(name, field,
                          "relative vertex index " + std::to_string(i) + " out of range (only " +
                              std::to_string(b.vertex_count()) + " vertices defined so far)");
          idx.push_back(b.vertex_count() + i);
        } else {
          idx.push_back(i - 1);
        }
      }
      b.AddPolygon(idx.data(), idx.size(), lines.line(), field);
    }
  }
  return b.Finish("line");
}

std::string WriteObj(const Mesh& m) {
  std::string s = "# written by respira; unit: ";
  s += LengthUnitToString(m.unit);
  s += "\n# ";
  AppendInt(s, m.V.rows());
  s += " vertices, ";
  AppendInt(s, m.F.rows());
  s += " triangles\n";
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    s += 'v';
    for (int k = 0; k < 3; ++k) {
      s += ' ';
      AppendDouble(s, m.V(i, k));
    }
    s += '\n';
  }
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    s += 'f';
    for (int k = 0; k < 3; ++k) {
      s += ' ';
      AppendInt(s, int64_t(m.F(f, k)) + 1);
    }
    s += '\n';
  }
  return s;
}

}  // namespace respira::data_io::mesh_detail
