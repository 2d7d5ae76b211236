#pragma once
// Simulation output for ParaView: one VTK XML PolyData file (.vtp) per frame,
// and a ParaView collection (.pvd) that lists the frames with their physical
// time, so that ParaView's time controls play the run in seconds.
//
//   out/simulation.pvd          <- WritePvd(..., {{0.0, "frames/f_000000.vtp"}, ...})
//   out/frames/f_000000.vtp     <- WritePolyDataFrame(...)
//
// Both are written atomically (temporary file + rename), so a reader (or
// ParaView reloading) never sees a half-written file. VTK stays behind this
// header.
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "respira/data_io/units.h"

namespace respira::data_io {

// A named per-point array: values has #V rows and 1 (scalar) or 3 (vector)
// columns. Put the unit in the name, e.g. "velocity_m_per_s", "mass_kg".
struct PointArray {
  std::string name;
  Eigen::MatrixXd values;
  int components() const { return static_cast<int>(values.cols()); }
};

// A named per-cell (per-triangle) integer array, #F values, e.g. "region_id"
// (the index of the triangle's region), which ParaView's Threshold filter
// uses to show or hide one region.
struct CellArray {
  std::string name;
  Eigen::VectorXi values;
};

// A named field-data array of strings (not tied to points or cells), e.g.
// "region_name" and "region_kind" (entry i describes region_id i), "units".
struct FieldStrings {
  std::string name;
  std::vector<std::string> values;
};

struct VtpWriteOptions {
  // zlib compression of the appended binary data (as the import-mri surfaces):
  // 2-3x smaller for simulation frames, whose arrays hold many zeros.
  bool compress = true;
  // Points stored as float32 instead of float64: half the size of the
  // positions, at about 1e-7 relative precision (0.05 um at 0.5 m); the
  // point arrays stay float64.
  bool float32_points = false;
  // The unit of the points, stated as the field-data string "units". Metres
  // everywhere in respira; millimetres for exports in 3D Slicer's convention
  // (respira export --lps-mm).
  LengthUnit length_unit = LengthUnit::kMetre;
  // If finite, stored as the field "TimeValue" (which ParaView reads when
  // the .vtp files are opened as a series without the .pvd).
  double time_s = std::numeric_limits<double>::quiet_NaN();
};

// One frame: points V_m (#V x 3, metres), triangles F (#F x 3, 0-based),
// point arrays, per-triangle integer arrays and field-data strings.
struct PolyDataFrame {
  Eigen::MatrixX3d V_m;
  Eigen::Matrix<int, Eigen::Dynamic, 3> F;
  std::vector<PointArray> point_data;
  std::vector<CellArray> cell_data;
  std::vector<FieldStrings> field_strings;  // "units" ("m") is added on write
  double time_s = std::numeric_limits<double>::quiet_NaN();  // NaN if no TimeValue
};

// Writes one frame as binary appended VTK XML PolyData (point arrays float64,
// cell arrays int32), with the field-data string "units" (options.length_unit,
// "m" by default; V_m is then in that unit). Throws IoError
// (naming path) if V_m is not finite, an index is out of range, an array is
// unnamed / duplicated / has the wrong row count or a point array a component
// count other than 1 or 3, or the file cannot be written.
void WritePolyDataFrame(const std::string& path, const PolyDataFrame& frame, const VtpWriteOptions& options = {});
// The same, for a frame with point arrays only.
void WritePolyDataFrame(const std::string& path, const Eigen::MatrixX3d& V_m,
                        const Eigen::Matrix<int, Eigen::Dynamic, 3>& F,
                        const std::vector<PointArray>& point_data, const VtpWriteOptions& options = {});

// Reads a .vtp back (for tests and tools; polygons fan-triangulated, strips
// split): every numeric point array (converted to double; any component
// count), every integer-typed one-component cell array and every field-data
// string array, in file order. Throws IoError.
PolyDataFrame ReadPolyDataFrame(const std::string& path);

// One entry of a .pvd collection: the frame's time and its file, relative to
// the directory of the .pvd (ParaView resolves it that way).
struct PvdEntry {
  double time_s = 0.0;
  std::string file;
};

// Writes <VTKFile type="Collection"> with one <DataSet timestep=... file=.../>
// per entry, times printed exactly (shortest round-trip decimal), file names
// XML-escaped. Throws IoError unless every time is finite, times increase
// strictly, and every file name is non-empty and relative.
void WritePvd(const std::string& path, const std::vector<PvdEntry>& entries);
// Reads the DataSet entries of a .pvd back (in file order); throws IoError on
// a missing file or a malformed entry.
std::vector<PvdEntry> ReadPvd(const std::string& path);

}  // namespace respira::data_io
