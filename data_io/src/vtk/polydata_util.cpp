#include "vtk/polydata_util.h"

#include <cmath>
#include <filesystem>
#include <vector>

#include <vtkCallbackCommand.h>
#include <vtkCellArray.h>
#include <vtkCellArrayIterator.h>
#include <vtkCommand.h>
#include <vtkExecutive.h>
#include <vtkFieldData.h>
#include <vtkPoints.h>
#include <vtkStringArray.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLPolyDataWriter.h>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"

namespace respira::data_io::vtk_detail {

namespace {

// Collects the text of ErrorEvents (and silences VTK's own printing of them,
// which happens only when no observer handles the event).
class ErrorCapture {
 public:
  ErrorCapture() {
    cb_ = vtkSmartPointer<vtkCallbackCommand>::New();
    cb_->SetClientData(this);
    cb_->SetCallback([](vtkObject*, unsigned long, void* client, void* call) {
      auto* self = static_cast<ErrorCapture*>(client);
      const char* msg = static_cast<const char*>(call);
      if (self->text_.empty() && msg) self->text_ = msg;
    });
  }
  // Observes obj's ErrorEvents (and WarningEvents) until destroyed.
  void Watch(vtkObject* obj) {
    if (!obj) return;
    watched_.push_back({obj, obj->AddObserver(vtkCommand::ErrorEvent, cb_)});
    watched_.push_back({obj, obj->AddObserver(vtkCommand::WarningEvent, cb_)});
  }
  vtkCommand* command() const { return cb_; }
  ~ErrorCapture() {
    for (auto& [obj, tag] : watched_) obj->RemoveObserver(tag);
  }
  ErrorCapture(const ErrorCapture&) = delete;
  ErrorCapture& operator=(const ErrorCapture&) = delete;
  bool failed() const { return !text_.empty(); }
  // VTK messages start with "ERROR: In file, line N\nvtkClass (0x...): "; keep the last line.
  std::string text() const {
    std::string t = text_;
    while (!t.empty() && (t.back() == '\n' || t.back() == ' ')) t.pop_back();
    const size_t nl = t.find_last_of('\n');
    if (nl != std::string::npos) t = t.substr(nl + 1);
    const size_t colon = t.find("): ");
    if (colon != std::string::npos && colon < 80) t = t.substr(colon + 3);
    return t;
  }

 private:
  vtkSmartPointer<vtkCallbackCommand> cb_;
  std::vector<std::pair<vtkObject*, unsigned long>> watched_;
  std::string text_;
};

}  // namespace

vtkSmartPointer<vtkPolyData> ToPolyData(const Eigen::MatrixX3d& V, const Faces& F, bool float32_points) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  if (float32_points) points->SetDataTypeToFloat();
  else points->SetDataTypeToDouble();
  points->SetNumberOfPoints(V.rows());
  for (Eigen::Index i = 0; i < V.rows(); ++i) points->SetPoint(i, V(i, 0), V(i, 1), V(i, 2));
  auto polys = vtkSmartPointer<vtkCellArray>::New();
  polys->AllocateExact(F.rows(), 3 * F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const vtkIdType ids[3] = {F(f, 0), F(f, 1), F(f, 2)};
    polys->InsertNextCell(3, ids);
  }
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(points);
  pd->SetPolys(polys);
  return pd;
}

void AddStringField(vtkPolyData* pd, const std::string& name, const std::vector<std::string>& values) {
  auto a = vtkSmartPointer<vtkStringArray>::New();
  a->SetName(name.c_str());
  for (const std::string& v : values) a->InsertNextValue(v);
  pd->GetFieldData()->RemoveArray(name.c_str());
  pd->GetFieldData()->AddArray(a);
}

void AddUnitsField(vtkPolyData* pd, LengthUnit unit) { AddStringField(pd, "units", {LengthUnitToString(unit)}); }

void FromPolyData(vtkPolyData* pd, const std::string& name, Eigen::MatrixX3d& V, Faces& F) {
  const vtkIdType np = pd->GetNumberOfPoints();
  V.resize(np, 3);
  for (vtkIdType i = 0; i < np; ++i) {
    double p[3];
    pd->GetPoint(i, p);
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
      throw IoError(name, "point " + std::to_string(i), "non-finite coordinate (NaN or infinity)");
    V.row(i) << p[0], p[1], p[2];
  }
  std::vector<int> tri;
  auto check = [&](vtkIdType id, const char* kind, vtkIdType cell) {
    if (id < 0 || id >= np)
      throw IoError(name, std::string(kind) + " cell " + std::to_string(cell),
                    "point id " + std::to_string(id) + " out of range (" + std::to_string(np) + " points)");
    return static_cast<int>(id);
  };
  if (vtkCellArray* polys = pd->GetPolys()) {
    auto it = vtk::TakeSmartPointer(polys->NewIterator());
    vtkIdType c = 0;
    for (it->GoToFirstCell(); !it->IsDoneWithTraversal(); it->GoToNextCell(), ++c) {
      vtkIdType n;
      const vtkIdType* ids;
      it->GetCurrentCell(n, ids);
      if (n < 3) throw IoError(name, "polygon cell " + std::to_string(c), "polygon with fewer than 3 points");
      for (vtkIdType k = 1; k + 1 < n; ++k) {
        tri.push_back(check(ids[0], "polygon", c));
        tri.push_back(check(ids[k], "polygon", c));
        tri.push_back(check(ids[k + 1], "polygon", c));
      }
    }
  }
  if (vtkCellArray* strips = pd->GetStrips()) {
    auto it = vtk::TakeSmartPointer(strips->NewIterator());
    vtkIdType c = 0;
    for (it->GoToFirstCell(); !it->IsDoneWithTraversal(); it->GoToNextCell(), ++c) {
      vtkIdType n;
      const vtkIdType* ids;
      it->GetCurrentCell(n, ids);
      for (vtkIdType k = 0; k + 2 < n; ++k) {
        int a = check(ids[k], "strip", c), b = check(ids[k + 1], "strip", c);
        const int d = check(ids[k + 2], "strip", c);
        if (k % 2) std::swap(a, b);
        if (a == b || b == d || a == d) continue;
        tri.insert(tri.end(), {a, b, d});
      }
    }
  }
  F.resize(static_cast<Eigen::Index>(tri.size() / 3), 3);
  for (size_t t = 0; t < tri.size() / 3; ++t)
    for (int k = 0; k < 3; ++k) F(static_cast<Eigen::Index>(t), k) = tri[3 * t + k];
}

vtkSmartPointer<vtkPolyData> ReadVtp(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw IoError(path, "", "no such file");
  if (std::filesystem::is_directory(path, ec)) throw IoError(path, "", "is a directory, expected a file");
  auto reader = vtkSmartPointer<vtkXMLPolyDataReader>::New();
  if (!reader->CanReadFile(path.c_str()))
    throw IoError(path, "", "not a VTK XML PolyData file (no <VTKFile type=\"PolyData\"> header)");
  reader->SetFileName(path.c_str());
  {
    // The parser's and the pipeline's errors too, so that VTK prints nothing.
    ErrorCapture errors;
    errors.Watch(reader);
    errors.Watch(reader->GetExecutive());
    reader->SetParserErrorObserver(errors.command());
    reader->SetReaderErrorObserver(errors.command());
    reader->Update();
    reader->SetParserErrorObserver(nullptr);
    reader->SetReaderErrorObserver(nullptr);
    if (errors.failed()) throw IoError(path, "", "VTK could not read it: " + errors.text());
  }
  vtkPolyData* out = reader->GetOutput();
  if (!out) throw IoError(path, "", "VTK returned no data");
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->ShallowCopy(out);
  return pd;
}

void WriteVtp(const std::string& path, vtkPolyData* pd, bool compress) {
  WriteAtomically(path, [&](const std::string& tmp) {
    auto writer = vtkSmartPointer<vtkXMLPolyDataWriter>::New();
    writer->SetFileName(tmp.c_str());
    writer->SetInputData(pd);
    writer->SetDataModeToAppended();
    writer->EncodeAppendedDataOff();  // raw binary, the fastest to write and read
    writer->SetHeaderTypeToUInt64();
    if (compress) writer->SetCompressorTypeToZLib();
    else writer->SetCompressorTypeToNone();
    ErrorCapture errors;
    errors.Watch(writer);
    errors.Watch(writer->GetExecutive());
    const int ok = writer->Write();
    if (!ok || errors.failed())
      throw IoError(path, "", "VTK could not write it: " + (errors.failed() ? errors.text() : std::string("unknown error")));
  });
}

}  // namespace respira::data_io::vtk_detail
