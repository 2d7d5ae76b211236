#pragma once
// Small text helpers shared by the TRC, marker-CSV and curve readers.
#include <charconv>
#include <cstdio>
#include <string>
#include <vector>

namespace respira::data_io::text {

// Splits text into lines; accepts \n, \r\n and \r line ends.
inline std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::string cur;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n' || c == '\r') {
      lines.push_back(cur);
      cur.clear();
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) lines.push_back(cur);
  return lines;
}

inline std::string Trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\0')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\0')) --e;
  return s.substr(b, e - b);
}

inline std::vector<std::string> SplitChar(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

// Splits one CSV line (RFC 4180 quoting: "a,b" and "" inside quotes). Returns
// false on an unterminated quote.
inline bool SplitCsv(const std::string& line, std::vector<std::string>* cells) {
  cells->clear();
  std::string cur;
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          cur += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        cur += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      cells->push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  cells->push_back(cur);
  return !quoted;
}

// Quotes a CSV cell when it needs it.
inline std::string CsvCell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// Parses a whole (trimmed) cell as a double, locale-independent. "nan" is
// accepted (and returned as NaN); infinities are rejected.
inline bool ParseDouble(const std::string& cell, double* out) {
  std::string s = Trim(cell);
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (*b == '+') ++b;
  if (b == e) return false;
  const auto r = std::from_chars(b, e, *out);
  if (r.ec != std::errc() || r.ptr != e) return false;
  if (*out == *out && (*out > 1.7976931348623157e308 || *out < -1.7976931348623157e308)) return false;
  return true;
}

// Shortest text that reads back to the same double ("%.17g").
inline std::string FormatDouble(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace respira::data_io::text
