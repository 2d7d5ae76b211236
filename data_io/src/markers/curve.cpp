// Curve CSV files with units in the header, converted to SI.
#include "respira/data_io/curve.h"

#include <cmath>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "text_util.h"

namespace respira::data_io {
namespace {

struct SimpleUnit {
  const char* spelling;
  double factor;  // SI value of 1 unit
  const char* si;
};

// Spellings are case-sensitive on purpose: "mm" is not "Mm", "mL" is not "ML".
constexpr SimpleUnit kUnits[] = {
    {"1", 1.0, "1"},         {"s", 1.0, "s"},          {"ms", 1e-3, "s"},         {"min", 60.0, "s"},
    {"h", 3600.0, "s"},      {"s2", 1.0, "s2"},        {"Hz", 1.0, "Hz"},         {"m", 1.0, "m"},
    {"cm", 1e-2, "m"},       {"mm", 1e-3, "m"},        {"m2", 1.0, "m2"},         {"cm2", 1e-4, "m2"},
    {"mm2", 1e-6, "m2"},     {"m3", 1.0, "m3"},        {"L", 1e-3, "m3"},         {"l", 1e-3, "m3"},
    {"dL", 1e-4, "m3"},      {"mL", 1e-6, "m3"},       {"ml", 1e-6, "m3"},        {"cm3", 1e-6, "m3"},
    {"Pa", 1.0, "Pa"},       {"hPa", 100.0, "Pa"},     {"kPa", 1e3, "Pa"},        {"MPa", 1e6, "Pa"},
    {"cmH2O", 98.0665, "Pa"}, {"mmHg", 133.322, "Pa"}, {"bar", 1e5, "Pa"},        {"mbar", 100.0, "Pa"},
    {"J", 1.0, "J"},         {"N", 1.0, "N"},          {"W", 1.0, "W"},           {"kg", 1.0, "kg"},
    {"g", 1e-3, "kg"},       {"K", 1.0, "K"},          {"rad", 1.0, "rad"},       {"Pa_s", 1.0, "Pa_s"},
    {"N_m", 1.0, "N_m"},
};

bool Simple(const std::string& u, double* f, std::string* si) {
  for (const auto& k : kUnits)
    if (u == k.spelling) {
      *f = k.factor;
      *si = k.si;
      return true;
    }
  return false;
}

// A unit: simple, or "<simple>_per_<simple>" (also "a/b").
bool ParseUnit(std::string u, double* f, std::string* si) {
  for (size_t p; (p = u.find('/')) != std::string::npos;) u.replace(p, 1, "_per_");
  if (Simple(u, f, si)) return true;
  const size_t p = u.find("_per_");
  if (p == std::string::npos || p == 0) return false;
  double fn, fd;
  std::string sn, sd;
  if (!Simple(u.substr(0, p), &fn, &sn) || !Simple(u.substr(p + 5), &fd, &sd)) return false;
  *f = fn / fd;
  *si = sn + "_per_" + sd;
  return true;
}

}  // namespace

bool ParseUnitHeader(const std::string& cell_in, std::string* name, double* si_factor, std::string* si_unit,
                     std::string* file_unit) {
  const std::string cell = text::Trim(cell_in);
  if (cell.empty()) return false;
  // "name (unit)" / "name [unit]"
  const char close = cell.back();
  if (close == ')' || close == ']') {
    const size_t open = cell.find_last_of(close == ')' ? '(' : '[');
    if (open == std::string::npos) return false;
    std::string u;
    for (char c : cell.substr(open + 1, cell.size() - open - 2))
      if (c != ' ' && c != '^') u += c;  // "cm H2O" -> cmH2O, "m^3" -> m3
    *name = text::Trim(cell.substr(0, open));
    if (name->empty() || !ParseUnit(u, si_factor, si_unit)) return false;
    *file_unit = u;
    return true;
  }
  // "name_unit": the longest suffix after an '_' that is a known unit.
  for (size_t i = 0; i < cell.size(); ++i) {
    if (cell[i] != '_' || i == 0) continue;
    const std::string u = cell.substr(i + 1);
    if (ParseUnit(u, si_factor, si_unit)) {
      *name = cell.substr(0, i);
      *file_unit = u;
      return true;
    }
  }
  // Counters need no unit.
  for (const char* c : {"step", "frame", "iteration", "index"})
    if (cell == c) {
      *name = cell;
      *si_factor = 1.0;
      *si_unit = "1";
      *file_unit = "";
      return true;
    }
  return false;
}

int Curve::Column(const std::string& name) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name || names[i] + "_" + file_units[i] == name) return static_cast<int>(i);
  return -1;
}

Curve ParseCurveCsv(const std::string& text_in, const std::string& name) {
  const std::vector<std::string> lines = text::SplitLines(text_in);
  auto lf = [](size_t i) { return "line " + std::to_string(i + 1); };
  size_t header = lines.size();
  std::vector<size_t> rows;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string t = text::Trim(lines[i]);
    if (t.empty() || t[0] == '#') continue;
    if (header == lines.size()) header = i;
    else rows.push_back(i);
  }
  if (header == lines.size()) throw IoError(name, "", "empty file: no header line");
  std::vector<std::string> cells;
  if (!text::SplitCsv(lines[header], &cells)) throw IoError(name, lf(header), "unterminated quote");
  Curve c;
  std::vector<double> factors;
  for (size_t k = 0; k < cells.size(); ++k) {
    std::string n, si, fu;
    double f = 1;
    if (!ParseUnitHeader(cells[k], &n, &f, &si, &fu))
      throw IoError(name, lf(header) + ", column " + std::to_string(k + 1),
                    "no known unit in '" + text::Trim(cells[k]) +
                        "' (write it as name_unit, name (unit) or name [unit]; units: s, ms, m, mm, L, mL, m3, "
                        "Pa, kPa, cmH2O, mmHg, J, N, ...)");
    c.names.push_back(n);
    c.si_units.push_back(si);
    c.file_units.push_back(fu);
    factors.push_back(f);
  }
  c.values.resize(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(cells.size()));
  const size_t ncols = cells.size();
  for (size_t r = 0; r < rows.size(); ++r) {
    const size_t li = rows[r];
    if (!text::SplitCsv(lines[li], &cells)) throw IoError(name, lf(li), "unterminated quote");
    if (cells.size() != ncols)
      throw IoError(name, lf(li), "has " + std::to_string(cells.size()) + " cells, the header has " +
                                      std::to_string(ncols) + " (ragged row)");
    for (size_t k = 0; k < ncols; ++k) {
      double v;
      if (!text::ParseDouble(cells[k], &v))
        throw IoError(name, lf(li) + ", column " + std::to_string(k + 1) + " (" + c.names[k] + ")",
                      text::Trim(cells[k]).empty() ? "empty cell" : "'" + text::Trim(cells[k]) + "' is not a number");
      c.values(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(k)) = v * factors[k];
    }
  }
  return c;
}

Curve ReadCurveCsv(const std::string& path) {
  return ParseCurveCsv(ReadFileToString(path, std::size_t(1) << 31), path);
}

}  // namespace respira::data_io
