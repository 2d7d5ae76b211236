#pragma once
// Mesh files <-> data_io::Mesh. Formats: OBJ, OFF, STL (ASCII and binary),
// PLY (ASCII and binary), VTK legacy (.vtk POLYDATA) and VTK XML PolyData
// (.vtp, through VTK). The format is chosen from the file extension.
//
// Units: respira writes meshes in metres (its one convention; `--lps-mm`
// exports are the stated exception) and states the unit in every file it
// writes: PLY "comment ... unit: m", OBJ / OFF "# ... unit: m", STL in the
// header / solid name ("respira_unit_m"), VTK legacy in the title line, VTP
// as the field-data string "units". Readers take the unit a file declares
// (also other tools' "unit: mm", "units = millimeters" comments; Mesh::
// unit_declared is then true); for a file that declares none, the caller's
// `unit`. Writers write V as stored, in mesh.unit, and state mesh.unit.
// Non-triangle polygons are fan-triangulated on read.
// Errors (missing file, bad syntax, index out of range, NaN, absurd counts)
// throw IoError naming the file and line/field.
#include <string>

#include "respira/data_io/mesh.h"

namespace respira::data_io {

enum class MeshFormat { kObj, kOff, kStlAscii, kStlBinary, kPlyAscii, kPlyBinary, kVtkLegacy, kVtp };

// Reads any supported format (by extension; .stl/.ply detect ASCII/binary).
Mesh ReadMesh(const std::string& path, LengthUnit unit = LengthUnit::kMetre);
// Writes by extension (.stl and .ply are written binary), atomically.
void WriteMesh(const std::string& path, const Mesh& mesh);

// Parsers from memory (no VTK), used by ReadMesh and by the fuzzers.
// `name` is used in error messages.
Mesh ParseMesh(const std::string& bytes, MeshFormat format, const std::string& name,
               LengthUnit unit = LengthUnit::kMetre);
std::string SerializeMesh(const Mesh& mesh, MeshFormat format);

// Short name of a format: "obj", "off", "stl-ascii", "stl-binary",
// "ply-ascii", "ply-binary", "vtk-legacy", "vtp".
const char* MeshFormatName(MeshFormat format);
// The format WriteMesh uses for `path`, from its extension (case-insensitive):
// .obj .off .stl (binary) .ply (binary) .vtk .vtp. Throws IoError otherwise.
MeshFormat MeshFormatForWriting(const std::string& path);
// The format of a file to read: by extension, and for .stl / .ply by the
// content (`bytes` = the whole file; ignored for the other extensions). A
// .stl is binary when its size is exactly 84 + 50 * (its triangle count),
// else ASCII when it starts with "solid" and its second line with "facet" or
// "endsolid", else binary (binary headers often start with "solid" too).
MeshFormat DetectMeshFormat(const std::string& path, const std::string& bytes);

}  // namespace respira::data_io
