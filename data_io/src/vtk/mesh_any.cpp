// ReadMesh / WriteMesh (declared in mesh_io.h): dispatch by extension; .vtp
// through VTK's XML PolyData reader and writer, every other format through
// the VTK-free ParseMesh / SerializeMesh. Writes are atomic.
#include <vtkFieldData.h>
#include <vtkStringArray.h>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/mesh_io.h"
#include "vtk/polydata_util.h"

namespace respira::data_io {

namespace {

// The same checks as SerializeMesh, but naming the target file.
void CheckWritable(const Mesh& mesh, const std::string& path) {
  if (mesh.V.rows() > 0 && !mesh.V.allFinite())
    throw IoError(path, "V", "mesh has non-finite vertex coordinates; refusing to write it");
  if (mesh.F.rows() > 0 && (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= mesh.V.rows()))
    throw IoError(path, "F", "mesh has vertex indices out of range [0, " + std::to_string(mesh.V.rows()) + ")");
}

}  // namespace

Mesh ReadMesh(const std::string& path, LengthUnit unit) {
  // The extension first, so that an unsupported one is reported as such.
  MeshFormat format = DetectMeshFormat(path, std::string());
  if (format == MeshFormat::kVtp) {
    vtkSmartPointer<vtkPolyData> pd = vtk_detail::ReadVtp(path);
    Mesh m;
    m.unit = unit;
    vtk_detail::FromPolyData(pd, path, m.V, m.F);
    // The field-data string respira writes ("units"; "length_unit" before).
    for (const char* key : {"units", "length_unit"}) {
      auto* a = vtkStringArray::SafeDownCast(pd->GetFieldData()->GetAbstractArray(key));
      if (!a || a->GetNumberOfValues() < 1) continue;
      const auto u = LengthUnitFromString(a->GetValue(0));
      if (!u) throw IoError(path, std::string("field data '") + key + "'",
                            "unknown length unit '" + a->GetValue(0) + "' (expected m or mm)");
      m.unit = *u;
      m.unit_declared = true;
      break;
    }
    return m;
  }
  const std::string bytes = ReadFileToString(path);
  format = DetectMeshFormat(path, bytes);
  return ParseMesh(bytes, format, path, unit);
}

void WriteMesh(const std::string& path, const Mesh& mesh) {
  const MeshFormat format = MeshFormatForWriting(path);
  CheckWritable(mesh, path);
  if (format != MeshFormat::kVtp) {
    WriteFileAtomically(path, SerializeMesh(mesh, format));
    return;
  }
  vtkSmartPointer<vtkPolyData> pd = vtk_detail::ToPolyData(mesh.V, mesh.F);
  // The unit travels as field data: shown in ParaView's Information panel,
  // and read back by ReadMesh.
  vtk_detail::AddUnitsField(pd, mesh.unit);
  vtk_detail::WriteVtp(path, pd, /*compress=*/true);
}

}  // namespace respira::data_io
