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

namespace respira::data_io {

// A named per-point array: values has #V rows and 1 (scalar) or 3 (vector)
// columns. Put the unit in the name, e.g. "velocity_m_per_s", "mass_kg".
struct PointArray {
  std::string name;
  Eigen::MatrixXd values;
  int components() const { return static_cast<int>(values.cols()); }
};

struct VtpWriteOptions {
  // zlib compression of the appended binary data: about 2x smaller for
  // positions, slower to write; off by default for simulation frames.
  bool compress = false;
  // If finite, stored as the field "TimeValue" (which ParaView reads when
  // the .vtp files are opened as a series without the .pvd).
  double time_s = std::numeric_limits<double>::quiet_NaN();
};

// Writes one frame: points V_m (#V x 3, metres), triangles F (#F x 3,
// 0-based) and point arrays, as binary appended VTK XML PolyData, float64.
// Throws IoError (naming path) if V_m is not finite, an index is out of range,
// an array is unnamed / duplicated / has the wrong row count or a component
// count other than 1 or 3, or the file cannot be written.
void WritePolyDataFrame(const std::string& path, const Eigen::MatrixX3d& V_m,
                        const Eigen::Matrix<int, Eigen::Dynamic, 3>& F,
                        const std::vector<PointArray>& point_data, const VtpWriteOptions& options = {});

// A frame as read back (for tests and tools): every point array (any numeric
// type, converted to double; any component count), in file order.
struct PolyDataFrame {
  Eigen::MatrixX3d V_m;
  Eigen::Matrix<int, Eigen::Dynamic, 3> F;
  std::vector<PointArray> point_data;
  double time_s = std::numeric_limits<double>::quiet_NaN();  // NaN if no TimeValue
};
// Reads a .vtp (polygons fan-triangulated, strips split); throws IoError.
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
