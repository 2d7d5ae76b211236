#pragma once
// Time series with units in the header (volume / pressure / time curves from a
// spirometer or a ventilator, and the simulator's own monitors.csv), converted
// to SI when read.
//
// Header cells name the unit in one of three ways:
//   "volume_L"          the unit is the longest known unit suffix after an '_'
//                       (so "sphere.kinetic_energy_J" is kinetic_energy in J and
//                       "k_N_per_m" is k in N/m);
//   "volume (mL)"       or "volume [mL]".
// Known units (-> SI): s, ms, min (s); m, cm, mm (m); m3, L/l, dL, mL/ml, cm3
// (m3); Pa, hPa, kPa, cmH2O = 98.0665 Pa, mmHg = 133.322 Pa (Pa); J; N; W;
// kg, g; K; m2; compounds written with "_per_" or "/", e.g. L_per_s, m3_per_s,
// m_per_s, m_per_s2, N_per_m, Pa_s; and the dimensionless "1". Counters named
// exactly step, frame, iteration or index need no unit (SI unit "1").
#include <string>
#include <vector>

#include <Eigen/Core>

namespace respira::data_io {

struct Curve {
  std::vector<std::string> names;     // column names without the unit, e.g. "volume"
  std::vector<std::string> si_units;  // SI unit of each column, e.g. "m3", "Pa", "s"
  std::vector<std::string> file_units;  // the unit as the file spelled it, e.g. "mL"
  Eigen::MatrixXd values;             // rows = samples, cols = names, in SI units

  int rows() const { return static_cast<int>(values.rows()); }
  // Index of the column called `name` (as in `names`, or the full header cell),
  // or -1.
  int Column(const std::string& name) const;
};

// Reads a comma-separated curve file. Empty lines and lines starting with '#'
// are skipped. A non-numeric cell, an unknown unit, a ragged row or an empty
// file is an IoError naming the file, the line and the column.
Curve ReadCurveCsv(const std::string& path);
Curve ParseCurveCsv(const std::string& text, const std::string& name);

// Parses one header cell into name, SI factor, SI unit and file unit; returns
// false if no known unit is found. Exposed for tests and for other readers.
bool ParseUnitHeader(const std::string& cell, std::string* name, double* si_factor,
                     std::string* si_unit, std::string* file_unit);

}  // namespace respira::data_io
