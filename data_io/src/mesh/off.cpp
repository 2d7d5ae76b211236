// Object File Format (Geomview OFF, also COFF/NOFF/CNOFF/STOFF, whose extra
// per-vertex values are ignored): a header line, "nv nf ne", nv vertex lines
// (x y z ...), nf face lines (n i0 .. i(n-1) [colour]). '#' starts a comment.
// The binary variant ("OFF BINARY") and other dimensions (4OFF, nOFF) are not
// supported and give an error.
#include "mesh/mesh_parse_util.h"

namespace respira::data_io::mesh_detail {

namespace {

// Next non-blank line, comments stripped, split into tokens. The first
// comment that declares a unit ("# ... unit: mm") sets the builder's.
bool NextTokens(LineReader& lines, std::vector<std::string_view>& tok, MeshBuilder& b, bool& declared) {
  std::string_view line;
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
    if (!tok.empty()) return true;
  }
  return false;
}

}  // namespace

Mesh ParseOff(std::string_view bytes, const std::string& name, LengthUnit unit) {
  MeshBuilder b(name, unit);
  bool declared = false;
  LineReader lines(bytes);
  std::vector<std::string_view> tok;
  if (!NextTokens(lines, tok, b, declared)) throw IoError(name, "header", "empty file (expected 'OFF')");
  const std::string_view head = tok[0];
  const bool ok_head = head.size() >= 3 && head.substr(head.size() - 3) == "OFF" &&
                       (head == "OFF" || head == "COFF" || head == "NOFF" || head == "CNOFF" ||
                        head == "STOFF" || head == "STCOFF" || head == "STNOFF" || head == "STCNOFF");
  if (!ok_head) throw IoError(name, LineField(lines.line()), "expected the header 'OFF', got " + Quote(head));
  std::vector<std::string_view> counts(tok.begin() + 1, tok.end());
  if (!counts.empty() && counts[0] == "BINARY")
    throw IoError(name, LineField(lines.line()), "binary OFF is not supported (write it as ASCII OFF)");
  if (counts.empty()) {
    if (!NextTokens(lines, tok, b, declared)) throw IoError(name, "counts", "missing the line 'vertices faces edges'");
    counts = tok;
  }
  const std::string cfield = LineField(lines.line());
  if (counts.size() < 2) throw IoError(name, cfield, "expected 'vertices faces [edges]'");
  const int64_t nv = RequireInt(name, cfield, counts[0], "the vertex count");
  const int64_t nf = RequireInt(name, cfield, counts[1], "the face count");
  if (nv < 0 || nf < 0) throw IoError(name, cfield, "negative vertex or face count");
  // A vertex line takes at least 6 bytes ("0 0 0\n"), a face line 8 ("3 0 1 2\n").
  const uint64_t avail = lines.remaining() + 1;
  CheckCountFits(name, cfield, "vertex", uint64_t(nv), 6, avail);
  CheckCountFits(name, cfield, "face", uint64_t(nf), 8, avail - uint64_t(nv) * 6);
  b.ReserveVertices(nv);
  b.ReserveTriangles(nf);
  for (int64_t i = 0; i < nv; ++i) {
    if (!NextTokens(lines, tok, b, declared))
      throw IoError(name, "vertex " + std::to_string(i),
                    "file ends early: " + std::to_string(nv) + " vertices announced, " + std::to_string(i) + " found");
    const std::string field = LineField(lines.line());
    if (tok.size() < 3) throw IoError(name, field, "vertex needs 3 coordinates");
    b.AddVertex(RequireDouble(name, field, tok[0], "x"), RequireDouble(name, field, tok[1], "y"),
                RequireDouble(name, field, tok[2], "z"), field);
  }
  std::vector<int64_t> idx;
  for (int64_t f = 0; f < nf; ++f) {
    if (!NextTokens(lines, tok, b, declared))
      throw IoError(name, "face " + std::to_string(f),
                    "file ends early: " + std::to_string(nf) + " faces announced, " + std::to_string(f) + " found");
    const std::string field = LineField(lines.line());
    const int64_t n = RequireInt(name, field, tok[0], "the face's vertex count");
    if (n < 3) throw IoError(name, field, "face with " + std::to_string(n) + " vertices (at least 3 needed)");
    if (uint64_t(n) > tok.size() - 1)
      throw IoError(name, field, "face announces " + std::to_string(n) + " vertices but lists " +
                                     std::to_string(tok.size() - 1));
    idx.clear();
    for (int64_t k = 0; k < n; ++k) idx.push_back(RequireInt(name, field, tok[1 + k], "a face vertex index"));
    b.AddPolygon(idx.data(), idx.size(), lines.line(), field);
  }
  return b.Finish("line");
}

std::string WriteOff(const Mesh& m) {
  std::string s = "OFF\n# written by respira; unit: ";
  s += LengthUnitToString(m.unit);
  s += '\n';
  AppendInt(s, m.V.rows());
  s += ' ';
  AppendInt(s, m.F.rows());
  s += " 0\n";
  AppendVertexRows(s, m.V);
  AppendTriangleRows(s, m.F);
  return s;
}

}  // namespace respira::data_io::mesh_detail
