#pragma once
// Skin-marker trajectories (optoelectronic motion capture: ELITE/BTS, Vicon,
// Qualisys, Optotrak) and their file formats:
//   - C3D (read): our own parser, no external library. Header block, parameter
//     section (all data types, multi-dimensional arrays, char arrays), the
//     Intel (84), DEC (85, VAX F-floats) and MIPS (86, big-endian IEEE)
//     processor types, integer (POINT:SCALE > 0) and float (POINT:SCALE < 0)
//     point formats; analog samples interleaved with the points are skipped.
//   - TRC (OpenSim's tab-separated text; read and write).
//   - Plain CSV "time_s,<label>.x_m,<label>.y_m,<label>.z_m,..." (read, write).
// Every length is converted to metres when read; missing (occluded) samples
// are NaN in positions_m and false in valid, never zeros.
// Bad input throws IoError naming the file, the field and the problem.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "respira/data_io/units.h"

namespace respira::data_io {

// Marker positions over time, frames x points.
struct MarkerTrajectories {
  std::vector<std::string> labels;  // one per point, as in the file (trailing blanks trimmed)
  double rate_hz = 0.0;             // sampling rate of the stored frames
  // Frame number of the first stored frame as the file numbers it (C3D header
  // "first frame", 1-based by the standard; TRC Frame#; 1 for CSV).
  int64_t first_frame = 1;
  // Time of the first stored frame in seconds: (first_frame - 1) / rate_hz for
  // C3D, the first Time / time_s value for TRC and CSV.
  double start_time_s = 0.0;
  // frames x (3 * points): row f holds x, y, z of point 0, then point 1, ...
  // in metres; NaN where the sample is missing.
  Eigen::MatrixXd positions_m;
  // frames x points; true where the sample was measured.
  Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic> valid;
  // The length unit the file declared ("mm", "m", "cm"), for reporting only.
  std::string source_units;

  int points() const { return static_cast<int>(labels.size()); }
  int frames() const { return static_cast<int>(positions_m.rows()); }
  // Time of stored frame f: start_time_s + f / rate_hz (start_time_s for f = 0,
  // even when the rate is unknown).
  double TimeS(int frame) const { return frame == 0 ? start_time_s : start_time_s + frame / rate_hz; }
  // Position of one sample in metres (NaN if missing); no bounds check beyond
  // Eigen's assertions.
  Eigen::Vector3d Position(int frame, int point) const {
    return positions_m.block<1, 3>(frame, 3 * point).transpose();
  }
  // Number of samples (frame, point) that are missing.
  int64_t MissingSamples() const;
  // Sum of x + y + z over all valid samples, in metres (a checksum that
  // ezc3d's tests also use).
  double ValidSumM() const;
  // Index of the point called `label`, or -1.
  int PointIndex(const std::string& label) const;
  // Allocates frames x points storage, all missing (NaN, false).
  void Resize(int frames, int points);
  // Stores one measured sample (metres) and marks it valid.
  void Set(int frame, int point, const Eigen::Vector3d& p_m);
};

// ---------------------------------------------------------------- C3D

// One entry of the C3D parameter section, e.g. POINT:LABELS.
struct C3dParameter {
  std::string group;          // upper case as stored, e.g. "POINT"
  std::string name;           // e.g. "LABELS"
  int type = 0;               // -1 char, 1 byte, 2 int16, 4 float
  std::vector<int> dims;      // as stored (empty for a scalar)
  std::vector<double> numbers;       // type 1, 2, 4: every element, first index fastest
  std::vector<std::string> strings;  // type -1: strings of length dims[0], trailing blanks trimmed
};

struct C3dReadResult {
  MarkerTrajectories markers;
  std::vector<std::string> warnings;  // e.g. a data section shorter than announced
  std::vector<C3dParameter> parameters;
  int processor_type = 84;            // 84 Intel, 85 DEC, 86 MIPS
  int64_t frames_in_header = 0;       // frames announced by the header / POINT:FRAMES
  int analog_samples_per_frame = 0;   // analog values skipped in each frame
};

// Reads a C3D file. A data section shorter than announced is read up to its
// last complete frame with a warning (ezc3d does the same). A parameter block
// count (parameter section byte 3) that overlaps the data start (header word
// 9), as some real files have, is read as ezc3d and Vicon read it: the
// parameters up to their terminating entry, the data where header word 9
// says, with a warning. Truncation inside
// the header or the parameter section, bad pointers, sizes that disagree and
// unknown units are IoErrors.
C3dReadResult ReadC3d(const std::string& path);
// Same from bytes in memory; `name` is used in messages. Fills the parameter
// list of `result` (may be nullptr) and appends warnings (may be nullptr).
MarkerTrajectories ParseC3d(const std::string& bytes, const std::string& name,
                            std::vector<std::string>* warnings = nullptr,
                            C3dReadResult* result = nullptr);

// Writing: a C3D that every reader takes (ezc3d, Vicon, Mokka, ReadC3d):
// Intel processor type, float points (POINT:SCALE -1), POINT:LABELS,
// POINT:RATE, POINT:UNITS, POINT:FRAMES, no analog data. A missing sample is
// written as residual -1 (coordinates 0), a measured one with residual
// `residual_measured`. The first frame is start_time_s * rate_hz + 1, so that
// ReadC3d gives back start_time_s. At most 255 points and 65535 frames (the
// header's 16-bit words); a measured sample must be finite. Bad input throws
// IoError naming the file and the field.
struct C3dWriteOptions {
  LengthUnit unit = LengthUnit::kMillimetre;  // POINT:UNITS and the stored numbers
  double residual_measured = 0.0;             // residual of a measured sample, >= 0
  bool IsValid(std::string* error) const;
};
std::string SerializeC3d(const MarkerTrajectories& m, const std::string& name,
                         const C3dWriteOptions& options = {});
// Writes the file atomically.
void WriteC3d(const std::string& path, const MarkerTrajectories& m, const C3dWriteOptions& options = {});

// ---------------------------------------------------------------- TRC

// Reads OpenSim's TRC: line 1 "PathFileType ...", line 2 the keys (DataRate,
// CameraRate, NumFrames, NumMarkers, Units, ...), line 3 their values, line 4
// "Frame#  Time  <name>  <tab><tab>...", line 5 "X1 Y1 Z1 ...", then rows
// "Frame#  Time  x y z ...". Empty fields (or NaN) are missing samples.
// Units m, mm or cm. NumFrames that disagrees with the rows is a warning.
MarkerTrajectories ReadTrc(const std::string& path, std::vector<std::string>* warnings = nullptr);
MarkerTrajectories ParseTrc(const std::string& text, const std::string& name,
                            std::vector<std::string>* warnings = nullptr);
// Writes TRC (atomically) with lengths in `unit`; missing samples are empty.
std::string SerializeTrc(const MarkerTrajectories& m, const std::string& file_name,
                         LengthUnit unit = LengthUnit::kMillimetre);
void WriteTrc(const std::string& path, const MarkerTrajectories& m,
              LengthUnit unit = LengthUnit::kMillimetre);

// ---------------------------------------------------------------- CSV

// Plain CSV: header "time_s,<label>.x_m,<label>.y_m,<label>.z_m,..." (also
// "_mm" and "_cm" per column), one row per frame, empty or NaN = missing.
// The rate is taken from the time column, which must be uniformly sampled
// (to 0.1 % of the step). first_frame is 1.
MarkerTrajectories ReadMarkerCsv(const std::string& path);
MarkerTrajectories ParseMarkerCsv(const std::string& text, const std::string& name);
std::string SerializeMarkerCsv(const MarkerTrajectories& m, LengthUnit unit = LengthUnit::kMetre);
void WriteMarkerCsv(const std::string& path, const MarkerTrajectories& m,
                    LengthUnit unit = LengthUnit::kMetre);

// Reads any marker file by its extension (.c3d, .trc, .csv; case-insensitive).
MarkerTrajectories ReadMarkers(const std::string& path, std::vector<std::string>* warnings = nullptr);

}  // namespace respira::data_io
