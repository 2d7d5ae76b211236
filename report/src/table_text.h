#pragma once
// Text of one value in report.json and the CSV tables (report.json, the
// per-run CSVs and the cohort's CSV all use these, so that a number reads the
// same everywhere).
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

namespace respira::report::internal {

// A JSON number, or null for NaN/inf (JSON has no NaN; null is "not available").
inline nlohmann::json JsonNumber(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// A CSV cell with 9 significant digits (round-trips a float, enough for mm
// residuals stored in metres); empty for NaN/inf (a missing value).
inline std::string CsvNumber(double v) {
  if (!std::isfinite(v)) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// A CSV text cell (RFC 4180): quoted when it holds a comma, a quote or a line
// break (\n or \r), with inner quotes doubled.
inline std::string CsvText(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace respira::report::internal
