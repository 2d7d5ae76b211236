// Plain CSV marker files: time_s,<label>.x_m,<label>.y_m,<label>.z_m,...
#include <cmath>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"
#include "text_util.h"

namespace respira::data_io {
namespace {

// "<label>.<axis>_<unit>" -> label, axis 0..2, metres per unit.
bool SplitColumn(const std::string& cell, std::string* label, int* axis, double* factor, std::string* unit) {
  const size_t us = cell.find_last_of('_');
  if (us == std::string::npos) return false;
  *unit = cell.substr(us + 1);
  if (*unit == "m") *factor = 1.0;
  else if (*unit == "mm") *factor = 1e-3;
  else if (*unit == "cm") *factor = 1e-2;
  else return false;
  const std::string head = cell.substr(0, us);  // "<label>.x"
  if (head.size() < 3 || head[head.size() - 2] != '.') return false;
  const char a = head.back();
  if (a != 'x' && a != 'y' && a != 'z') return false;
  *axis = a - 'x';
  *label = head.substr(0, head.size() - 2);
  return !label->empty();
}

}  // namespace

MarkerTrajectories ParseMarkerCsv(const std::string& text_in, const std::string& name) {
  const std::vector<std::string> lines = text::SplitLines(text_in);
  std::vector<size_t> rows;
  size_t header = lines.size();
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string t = text::Trim(lines[i]);
    if (t.empty() || t[0] == '#') continue;
    if (header == lines.size()) header = i;
    else rows.push_back(i);
  }
  if (header == lines.size()) throw IoError(name, "", "empty file: no header line");
  auto lf = [](size_t i) { return "line " + std::to_string(i + 1); };
  std::vector<std::string> cells;
  if (!text::SplitCsv(lines[header], &cells)) throw IoError(name, lf(header), "unterminated quote");
  for (auto& c : cells) c = text::Trim(c);
  if (cells.empty() || (cells[0] != "time_s" && cells[0] != "time_ms"))
    throw IoError(name, lf(header) + ", column 1", "is '" + cells[0] + "', expected time_s (or time_ms)");
  const double time_factor = cells[0] == "time_ms" ? 1e-3 : 1.0;
  if ((cells.size() - 1) % 3 != 0)
    throw IoError(name, lf(header), "has " + std::to_string(cells.size() - 1) +
                                        " coordinate columns, not a multiple of 3 (x, y, z per label)");
  const int points = static_cast<int>((cells.size() - 1) / 3);
  MarkerTrajectories m;
  std::vector<double> factors(cells.size(), 1.0);
  for (int p = 0; p < points; ++p) {
    std::string first_label;
    for (int k = 0; k < 3; ++k) {
      const size_t c = 1 + 3 * static_cast<size_t>(p) + k;
      std::string label, unit;
      int axis = -1;
      if (!SplitColumn(cells[c], &label, &axis, &factors[c], &unit))
        throw IoError(name, lf(header) + ", column " + std::to_string(c + 1),
                      "'" + cells[c] + "' is not <label>.x_m / .y_mm / .z_cm");
      if (axis != k || (k > 0 && label != first_label))
        throw IoError(name, lf(header) + ", column " + std::to_string(c + 1),
                      "'" + cells[c] + "': expected the " + std::string(1, char('x' + k)) + " column of '" +
                          (k == 0 ? label : first_label) + "' (x, y, z in this order)");
      if (k == 0) {
        first_label = label;
        if (p == 0) m.source_units = unit;
      }
    }
    m.labels.push_back(first_label);
  }
  m.Resize(static_cast<int>(rows.size()), points);
  std::vector<double> times(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    const size_t li = rows[r];
    if (!text::SplitCsv(lines[li], &cells)) throw IoError(name, lf(li), "unterminated quote");
    if (cells.size() != 1 + 3 * static_cast<size_t>(points))
      throw IoError(name, lf(li), "has " + std::to_string(cells.size()) + " cells, the header has " +
                                      std::to_string(1 + 3 * points));
    double t;
    if (!text::ParseDouble(cells[0], &t) || !std::isfinite(t))
      throw IoError(name, lf(li) + ", column 1", "'" + cells[0] + "' is not a time");
    times[r] = t * time_factor;
    for (int p = 0; p < points; ++p) {
      Eigen::Vector3d x = Eigen::Vector3d::Zero();
      bool missing = false;
      for (int k = 0; k < 3; ++k) {
        const size_t c = 1 + 3 * static_cast<size_t>(p) + k;
        const std::string cell = text::Trim(cells[c]);
        if (cell.empty()) {
          missing = true;
          continue;
        }
        double v;
        if (!text::ParseDouble(cell, &v))
          throw IoError(name, lf(li) + ", column " + std::to_string(c + 1), "'" + cell + "' is not a number");
        if (std::isnan(v)) missing = true;
        x[k] = v * factors[c];
      }
      if (!missing) m.Set(static_cast<int>(r), p, x);
    }
  }
  m.first_frame = 1;
  m.start_time_s = times.empty() ? 0.0 : times[0];
  if (times.size() >= 2) {
    const double dt = (times.back() - times.front()) / static_cast<double>(times.size() - 1);
    if (!(dt > 0)) throw IoError(name, "time_s", "does not increase");
    for (size_t r = 1; r < times.size(); ++r)
      if (std::fabs((times[r] - times[r - 1]) - dt) > 1e-3 * dt)
        throw IoError(name, lf(rows[r]) + ", column 1",
                      "time step " + text::FormatDouble(times[r] - times[r - 1]) + " s differs from the mean " +
                          text::FormatDouble(dt) + " s: markers must be uniformly sampled");
    m.rate_hz = 1.0 / dt;
  }
  return m;
}

MarkerTrajectories ReadMarkerCsv(const std::string& path) {
  return ParseMarkerCsv(ReadFileToString(path, std::size_t(1) << 31), path);
}

std::string SerializeMarkerCsv(const MarkerTrajectories& m, LengthUnit unit) {
  const double per_m = 1.0 / MetresPer(unit);
  const std::string suffix = std::string("_") + LengthUnitToString(unit);
  std::string s = "time_s";
  for (const auto& l : m.labels)
    for (const char* a : {".x", ".y", ".z"}) s += "," + text::CsvCell(l + a + suffix);
  s += "\n";
  for (int f = 0; f < m.frames(); ++f) {
    s += text::FormatDouble(m.TimeS(f));
    for (int p = 0; p < m.points(); ++p)
      for (int k = 0; k < 3; ++k) {
        s += ",";
        if (m.valid(f, p)) s += text::FormatDouble(m.positions_m(f, 3 * p + k) * per_m);
      }
    s += "\n";
  }
  return s;
}

void WriteMarkerCsv(const std::string& path, const MarkerTrajectories& m, LengthUnit unit) {
  WriteFileAtomically(path, SerializeMarkerCsv(m, unit));
}

}  // namespace respira::data_io
