// ParseMesh / SerializeMesh: dispatch to the per-format parsers (no VTK), and
// the choice of format from a path. ReadMesh / WriteMesh live in the vtk area
// (src/vtk/mesh_any.cpp) because .vtp needs VTK.
#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>

#include "mesh/mesh_parse_util.h"
#include "respira/data_io/mesh_io.h"

namespace respira::data_io {

static_assert(sizeof(float) == 4 && sizeof(double) == 8, "IEEE-754 float/double expected");
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "mesh parsers assume a little-endian host (see ByteReader)"
#endif

namespace {

std::string LowerExtension(const std::string& path) {
  const size_t slash = path.find_last_of("/\\");
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string e = path.substr(dot + 1);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

[[noreturn]] void UnknownExtension(const std::string& path) {
  throw IoError(path, "extension",
                "unknown mesh format (expected .obj, .off, .stl, .ply, .vtk or .vtp)");
}

}  // namespace

const char* MeshFormatName(MeshFormat f) {
  switch (f) {
    case MeshFormat::kObj: return "obj";
    case MeshFormat::kOff: return "off";
    case MeshFormat::kStlAscii: return "stl-ascii";
    case MeshFormat::kStlBinary: return "stl-binary";
    case MeshFormat::kPlyAscii: return "ply-ascii";
    case MeshFormat::kPlyBinary: return "ply-binary";
    case MeshFormat::kVtkLegacy: return "vtk-legacy";
    case MeshFormat::kVtp: return "vtp";
  }
  return "unknown";
}

MeshFormat MeshFormatForWriting(const std::string& path) {
  const std::string e = LowerExtension(path);
  if (e == "obj") return MeshFormat::kObj;
  if (e == "off") return MeshFormat::kOff;
  if (e == "stl") return MeshFormat::kStlBinary;
  if (e == "ply") return MeshFormat::kPlyBinary;
  if (e == "vtk") return MeshFormat::kVtkLegacy;
  if (e == "vtp") return MeshFormat::kVtp;
  UnknownExtension(path);
}

MeshFormat DetectMeshFormat(const std::string& path, const std::string& bytes) {
  const std::string e = LowerExtension(path);
  if (e == "stl") {
    if (bytes.size() >= 84) {
      uint32_t n;
      std::memcpy(&n, bytes.data() + 80, 4);  // little-endian by the format
      if (bytes.size() == 84 + 50 * static_cast<uint64_t>(n)) return MeshFormat::kStlBinary;
    }
    // ASCII: "solid [name]" then "facet" or "endsolid" as the next word.
    // (Binary headers often start with "solid" too.)
    const std::string_view b(bytes);
    size_t i = 0;
    while (i < b.size() && mesh_detail::IsSpace(b[i])) ++i;
    if (b.size() - i >= 5 && mesh_detail::EqualsNoCase(b.substr(i, 5), "solid")) {
      const size_t nl = b.find('\n', i);
      if (nl == std::string_view::npos) return b.size() >= 84 ? MeshFormat::kStlBinary : MeshFormat::kStlAscii;
      size_t j = nl + 1;
      while (j < b.size() && mesh_detail::IsSpace(b[j])) ++j;
      const std::string_view next = b.substr(j, 8);
      if (mesh_detail::EqualsNoCase(next.substr(0, 5), "facet") || mesh_detail::EqualsNoCase(next, "endsolid"))
        return MeshFormat::kStlAscii;
    }
    return MeshFormat::kStlBinary;
  }
  if (e == "ply") {
    // The second header line says "format ascii 1.0" or "format binary_...".
    const size_t f = bytes.find("format", 0);
    if (f != std::string::npos && f < 256) {
      const size_t a = bytes.find_first_not_of(" \t", f + 6);
      if (a != std::string::npos && bytes.compare(a, 5, "ascii") == 0) return MeshFormat::kPlyAscii;
    }
    return MeshFormat::kPlyBinary;
  }
  if (e == "obj" || e == "off" || e == "vtk" || e == "vtp") return MeshFormatForWriting(path);
  UnknownExtension(path);
}

Mesh ParseMesh(const std::string& bytes, MeshFormat format, const std::string& name, LengthUnit unit) {
  using namespace mesh_detail;
  const std::string_view b(bytes);
  switch (format) {
    case MeshFormat::kObj: return ParseObj(b, name, unit);
    case MeshFormat::kOff: return ParseOff(b, name, unit);
    case MeshFormat::kStlAscii: return ParseStlAscii(b, name, unit);
    case MeshFormat::kStlBinary: return ParseStlBinary(b, name, unit);
    case MeshFormat::kPlyAscii:
    case MeshFormat::kPlyBinary: return ParsePly(b, name, unit);  // the header says which
    case MeshFormat::kVtkLegacy: return ParseVtkLegacy(b, name, unit);
    case MeshFormat::kVtp: break;
  }
  throw IoError(name, "format", "VTK XML PolyData (.vtp) is parsed through VTK: use ReadMesh");
}

std::string SerializeMesh(const Mesh& mesh, MeshFormat format) {
  using namespace mesh_detail;
  if (mesh.V.rows() > 0 && !mesh.V.allFinite())
    throw IoError("", "V", "mesh has non-finite vertex coordinates; refusing to write it");
  if (mesh.F.rows() > 0 && (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= mesh.V.rows()))
    throw IoError("", "F", "mesh has vertex indices out of range [0, " + std::to_string(mesh.V.rows()) + ")");
  switch (format) {
    case MeshFormat::kObj: return WriteObj(mesh);
    case MeshFormat::kOff: return WriteOff(mesh);
    case MeshFormat::kStlAscii: return WriteStl(mesh, false);
    case MeshFormat::kStlBinary: return WriteStl(mesh, true);
    case MeshFormat::kPlyAscii: return WritePly(mesh, false);
    case MeshFormat::kPlyBinary: return WritePly(mesh, true);
    case MeshFormat::kVtkLegacy: return WriteVtkLegacy(mesh);
    case MeshFormat::kVtp: break;
  }
  throw IoError("", "format", "VTK XML PolyData (.vtp) is written through VTK: use WriteMesh");
}

}  // namespace respira::data_io
