#include "respira/data_io/vtk_output.h"

#include <charconv>
#include <cmath>
#include <set>

#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkIntArray.h>
#include <vtkPointData.h>
#include <vtkStringArray.h>
#include <vtkType.h>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "vtk/polydata_util.h"

namespace respira::data_io {

namespace {

std::string XmlEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&apos;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string XmlUnescape(const std::string& s) {
  static const std::pair<const char*, char> kEntities[] = {
      {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&apos;", '\''}};
  std::string o;
  for (size_t i = 0; i < s.size();) {
    bool done = false;
    if (s[i] == '&')
      for (const auto& [e, c] : kEntities)
        if (s.compare(i, std::char_traits<char>::length(e), e) == 0) {
          o += c;
          i += std::char_traits<char>::length(e);
          done = true;
          break;
        }
    if (!done) o += s[i++];
  }
  return o;
}

std::string ExactDouble(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// The value of attribute `key` inside one tag's text, or false if absent.
bool Attribute(const std::string& tag, const std::string& key, std::string& value) {
  size_t p = 0;
  while ((p = tag.find(key, p)) != std::string::npos) {
    const bool starts = p > 0 && (tag[p - 1] == ' ' || tag[p - 1] == '\t' || tag[p - 1] == '\n' || tag[p - 1] == '\r');
    size_t q = p + key.size();
    while (q < tag.size() && (tag[q] == ' ' || tag[q] == '\t')) ++q;
    if (starts && q < tag.size() && tag[q] == '=') {
      ++q;
      while (q < tag.size() && (tag[q] == ' ' || tag[q] == '\t')) ++q;
      if (q >= tag.size() || (tag[q] != '"' && tag[q] != '\'')) return false;
      const char quote = tag[q];
      const size_t end = tag.find(quote, q + 1);
      if (end == std::string::npos) return false;
      value = XmlUnescape(tag.substr(q + 1, end - q - 1));
      return true;
    }
    p = q;
  }
  return false;
}

bool IsIntegerType(int vtk_type) {
  switch (vtk_type) {
    case VTK_CHAR: case VTK_SIGNED_CHAR: case VTK_UNSIGNED_CHAR: case VTK_SHORT: case VTK_UNSIGNED_SHORT:
    case VTK_INT: case VTK_UNSIGNED_INT: case VTK_LONG: case VTK_UNSIGNED_LONG: case VTK_LONG_LONG:
    case VTK_UNSIGNED_LONG_LONG: case VTK_ID_TYPE:
      return true;
    default:
      return false;
  }
}

}  // namespace

void WritePolyDataFrame(const std::string& path, const PolyDataFrame& frame, const VtpWriteOptions& options) {
  const Eigen::MatrixX3d& V_m = frame.V_m;
  const auto& F = frame.F;
  if (V_m.rows() > 0 && !V_m.allFinite()) throw IoError(path, "V_m", "non-finite point coordinates");
  if (F.rows() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= V_m.rows()))
    throw IoError(path, "F", "vertex index out of range [0, " + std::to_string(V_m.rows()) + ")");
  std::set<std::string> names;
  for (const PointArray& a : frame.point_data) {
    if (a.name.empty()) throw IoError(path, "point_data", "an array has no name");
    if (!names.insert(a.name).second) throw IoError(path, "point_data/" + a.name, "duplicate array name");
    if (a.components() != 1 && a.components() != 3)
      throw IoError(path, "point_data/" + a.name,
                    "expected 1 or 3 components, got " + std::to_string(a.components()));
    if (a.values.rows() != V_m.rows())
      throw IoError(path, "point_data/" + a.name,
                    "has " + std::to_string(a.values.rows()) + " rows, expected one per point (" +
                        std::to_string(V_m.rows()) + ")");
  }
  names.clear();
  for (const CellArray& a : frame.cell_data) {
    if (a.name.empty()) throw IoError(path, "cell_data", "an array has no name");
    if (!names.insert(a.name).second) throw IoError(path, "cell_data/" + a.name, "duplicate array name");
    if (a.values.size() != F.rows())
      throw IoError(path, "cell_data/" + a.name,
                    "has " + std::to_string(a.values.size()) + " values, expected one per triangle (" +
                        std::to_string(F.rows()) + ")");
  }
  names = {"TimeValue", "units"};
  for (const FieldStrings& a : frame.field_strings)
    if (a.name.empty() || !names.insert(a.name).second)
      throw IoError(path, "field_data/" + a.name, a.name.empty() ? "an array has no name" : "duplicate or reserved array name");
  vtkSmartPointer<vtkPolyData> pd = vtk_detail::ToPolyData(V_m, F, options.float32_points);
  for (const PointArray& a : frame.point_data) {
    auto arr = vtkSmartPointer<vtkDoubleArray>::New();
    arr->SetName(a.name.c_str());
    arr->SetNumberOfComponents(a.components());
    arr->SetNumberOfTuples(a.values.rows());
    for (Eigen::Index i = 0; i < a.values.rows(); ++i)
      for (int k = 0; k < a.components(); ++k) arr->SetTypedComponent(i, k, a.values(i, k));
    pd->GetPointData()->AddArray(arr);
  }
  for (const CellArray& a : frame.cell_data) {
    auto arr = vtkSmartPointer<vtkIntArray>::New();
    arr->SetName(a.name.c_str());
    arr->SetNumberOfTuples(a.values.size());
    for (Eigen::Index i = 0; i < a.values.size(); ++i) arr->SetValue(i, a.values[i]);
    pd->GetCellData()->AddArray(arr);
  }
  for (const FieldStrings& a : frame.field_strings) vtk_detail::AddStringField(pd, a.name, a.values);
  vtk_detail::AddUnitsField(pd, options.length_unit);
  if (std::isfinite(options.time_s)) {
    auto t = vtkSmartPointer<vtkDoubleArray>::New();
    t->SetName("TimeValue");
    t->InsertNextValue(options.time_s);
    pd->GetFieldData()->AddArray(t);
  }
  vtk_detail::WriteVtp(path, pd, options.compress);
}

void WritePolyDataFrame(const std::string& path, const Eigen::MatrixX3d& V_m,
                        const Eigen::Matrix<int, Eigen::Dynamic, 3>& F,
                        const std::vector<PointArray>& point_data, const VtpWriteOptions& options) {
  PolyDataFrame frame;
  frame.V_m = V_m;
  frame.F = F;
  frame.point_data = point_data;
  WritePolyDataFrame(path, frame, options);
}

PolyDataFrame ReadPolyDataFrame(const std::string& path) {
  vtkSmartPointer<vtkPolyData> pd = vtk_detail::ReadVtp(path);
  PolyDataFrame fr;
  vtk_detail::FromPolyData(pd, path, fr.V_m, fr.F);
  vtkPointData* pdata = pd->GetPointData();
  for (int i = 0; i < pdata->GetNumberOfArrays(); ++i) {
    vtkDataArray* arr = pdata->GetArray(i);
    if (!arr) continue;  // a non-numeric array (strings)
    PointArray a;
    a.name = arr->GetName() ? arr->GetName() : "";
    if (arr->GetNumberOfTuples() != fr.V_m.rows())
      throw IoError(path, "point_data/" + a.name, "array length differs from the number of points");
    a.values.resize(arr->GetNumberOfTuples(), arr->GetNumberOfComponents());
    for (vtkIdType t = 0; t < arr->GetNumberOfTuples(); ++t)
      for (int k = 0; k < arr->GetNumberOfComponents(); ++k) a.values(t, k) = arr->GetComponent(t, k);
    fr.point_data.push_back(std::move(a));
  }
  // Cell arrays line up with the triangles only when every cell is one
  // triangle (as respira writes them).
  vtkCellData* cdata = pd->GetCellData();
  for (int i = 0; i < cdata->GetNumberOfArrays(); ++i) {
    vtkDataArray* arr = cdata->GetArray(i);
    if (!arr || !IsIntegerType(arr->GetDataType()) || arr->GetNumberOfComponents() != 1) continue;
    CellArray a;
    a.name = arr->GetName() ? arr->GetName() : "";
    if (arr->GetNumberOfTuples() != fr.F.rows())
      throw IoError(path, "cell_data/" + a.name, "array length differs from the number of triangles");
    a.values.resize(arr->GetNumberOfTuples());
    for (vtkIdType t = 0; t < arr->GetNumberOfTuples(); ++t) a.values[t] = static_cast<int>(arr->GetComponent(t, 0));
    fr.cell_data.push_back(std::move(a));
  }
  vtkFieldData* fdata = pd->GetFieldData();
  for (int i = 0; i < fdata->GetNumberOfArrays(); ++i) {
    auto* arr = vtkStringArray::SafeDownCast(fdata->GetAbstractArray(i));
    if (!arr) continue;
    FieldStrings f;
    f.name = arr->GetName() ? arr->GetName() : "";
    for (vtkIdType k = 0; k < arr->GetNumberOfValues(); ++k) f.values.push_back(arr->GetValue(k));
    fr.field_strings.push_back(std::move(f));
  }
  if (vtkDataArray* t = pd->GetFieldData()->GetArray("TimeValue"))
    if (t->GetNumberOfTuples() > 0) fr.time_s = t->GetComponent(0, 0);
  return fr;
}

void WritePvd(const std::string& path, const std::vector<PvdEntry>& entries) {
  std::string s =
      "<?xml version=\"1.0\"?>\n"
      "<!-- written by respira: simulation frames with their physical time in seconds -->\n"
      "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      "  <Collection>\n";
  for (size_t i = 0; i < entries.size(); ++i) {
    const PvdEntry& e = entries[i];
    const std::string field = "entry " + std::to_string(i);
    if (!std::isfinite(e.time_s)) throw IoError(path, field, "time is not finite");
    if (i > 0 && !(e.time_s > entries[i - 1].time_s))
      throw IoError(path, field, "times must increase strictly (" + ExactDouble(e.time_s) + " s after " +
                                     ExactDouble(entries[i - 1].time_s) + " s)");
    if (e.file.empty()) throw IoError(path, field, "empty file name");
    if (e.file.front() == '/') throw IoError(path, field, "file name '" + e.file + "' must be relative to the .pvd");
    s += "    <DataSet timestep=\"" + ExactDouble(e.time_s) + "\" group=\"\" part=\"0\" file=\"" +
         XmlEscape(e.file) + "\"/>\n";
  }
  s += "  </Collection>\n</VTKFile>\n";
  WriteFileAtomically(path, s);
}

std::vector<PvdEntry> ReadPvd(const std::string& path) {
  const std::string s = ReadFileToString(path, std::size_t(256) << 20);
  if (s.find("type=\"Collection\"") == std::string::npos && s.find("type='Collection'") == std::string::npos)
    throw IoError(path, "VTKFile", "not a ParaView collection (no type=\"Collection\")");
  std::vector<PvdEntry> out;
  size_t p = 0;
  while ((p = s.find("<DataSet", p)) != std::string::npos) {
    const size_t end = s.find('>', p);
    if (end == std::string::npos) throw IoError(path, "DataSet " + std::to_string(out.size()), "unterminated tag");
    const std::string tag = s.substr(p, end - p);
    const std::string field = "DataSet " + std::to_string(out.size());
    std::string t, f;
    if (!Attribute(tag, "timestep", t)) throw IoError(path, field, "no timestep attribute");
    if (!Attribute(tag, "file", f) || f.empty()) throw IoError(path, field, "no file attribute");
    PvdEntry e;
    const auto r = std::from_chars(t.data(), t.data() + t.size(), e.time_s);
    if (r.ec != std::errc() || r.ptr != t.data() + t.size() || !std::isfinite(e.time_s))
      throw IoError(path, field, "timestep '" + t + "' is not a finite number");
    e.file = f;
    out.push_back(std::move(e));
    p = end;
  }
  return out;
}

}  // namespace respira::data_io
