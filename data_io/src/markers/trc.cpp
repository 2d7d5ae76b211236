// OpenSim TRC marker files (tab-separated text).
#include <cmath>
#include <map>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"
#include "text_util.h"

namespace respira::data_io {
namespace {

double LengthFactor(const std::string& units, const std::string& name, const std::string& field) {
  std::string lu = text::Trim(units);
  for (char& c : lu) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lu == "cm") return 1e-2;
  if (auto u = LengthUnitFromString(lu)) return MetresPer(*u);
  throw IoError(name, field, "unknown length unit '" + units + "' (expected mm, cm or m)");
}

}  // namespace

MarkerTrajectories ParseTrc(const std::string& text_in, const std::string& name, std::vector<std::string>* warnings) {
  const std::vector<std::string> lines = text::SplitLines(text_in);
  auto line_field = [](size_t i) { return "line " + std::to_string(i + 1); };
  if (lines.empty()) throw IoError(name, "", "empty file");
  if (text::Trim(lines[0]).rfind("PathFileType", 0) != 0)
    throw IoError(name, "line 1", "does not start with 'PathFileType': not a TRC file");
  if (lines.size() < 5) throw IoError(name, "header", "truncated: a TRC header has 5 lines");
  const std::vector<std::string> keys = text::SplitChar(lines[1], '\t');
  const std::vector<std::string> vals = text::SplitChar(lines[2], '\t');
  std::map<std::string, std::string> kv;
  for (size_t i = 0; i < keys.size(); ++i) {
    const std::string k = text::Trim(keys[i]);
    if (k.empty()) continue;
    if (i >= vals.size()) continue;  // a key without value: an error only if it is needed
    kv[k] = text::Trim(vals[i]);
  }
  auto get = [&](const std::string& k) -> const std::string& {
    auto it = kv.find(k);
    if (it == kv.end()) throw IoError(name, "line 2-3", "have no '" + k + "' key with a value");
    return it->second;
  };
  double rate = 0;
  if (!text::ParseDouble(get("DataRate"), &rate) || !(rate > 0) || !std::isfinite(rate))
    throw IoError(name, "line 3, DataRate", "'" + get("DataRate") + "' is not a positive rate");
  double num_markers_d = 0;
  if (!text::ParseDouble(get("NumMarkers"), &num_markers_d) || num_markers_d < 0 ||
      num_markers_d != std::floor(num_markers_d) || num_markers_d > 1e6)
    throw IoError(name, "line 3, NumMarkers", "'" + get("NumMarkers") + "' is not a marker count");
  const int num_markers = static_cast<int>(num_markers_d);
  const std::string units = get("Units");
  const double factor = LengthFactor(units, name, "line 3, Units");

  // Line 4: Frame#  Time  name  ""  ""  name ...
  std::vector<std::string> labels;
  {
    const std::vector<std::string> f = text::SplitChar(lines[3], '\t');
    if (f.size() < 2 || text::Trim(f[0]) != "Frame#")
      throw IoError(name, "line 4", "does not start with 'Frame#'");
    for (size_t i = 2; i < f.size(); ++i) {
      const std::string s = text::Trim(f[i]);
      if (!s.empty()) labels.push_back(s);
    }
  }
  if (static_cast<int>(labels.size()) != num_markers)
    throw IoError(name, "line 4", "names " + std::to_string(labels.size()) + " markers but NumMarkers is " +
                                      std::to_string(num_markers));
  // Line 5: X1 Y1 Z1 ... (checked loosely), then the data rows.
  const size_t ncols = 2 + 3 * static_cast<size_t>(num_markers);
  std::vector<size_t> rows;
  for (size_t i = 5; i < lines.size(); ++i)
    if (!text::Trim(lines[i]).empty()) rows.push_back(i);

  MarkerTrajectories m;
  m.labels = labels;
  m.rate_hz = rate;
  m.source_units = units;
  m.Resize(static_cast<int>(rows.size()), num_markers);
  for (size_t r = 0; r < rows.size(); ++r) {
    const size_t li = rows[r];
    const std::vector<std::string> f = text::SplitChar(lines[li], '\t');
    if (f.size() > ncols) {
      for (size_t c = ncols; c < f.size(); ++c)
        if (!text::Trim(f[c]).empty())
          throw IoError(name, line_field(li) + ", column " + std::to_string(c + 1),
                        "row has more than the " + std::to_string(ncols) + " columns of " +
                            std::to_string(num_markers) + " markers");
    }
    if (f.size() < 2) throw IoError(name, line_field(li), "row has no Frame# and Time");
    double frame = 0, t = 0;
    if (!text::ParseDouble(f[0], &frame) || !std::isfinite(frame) || frame != std::floor(frame) ||
        std::fabs(frame) > 9e15)
      throw IoError(name, line_field(li) + ", column 1 (Frame#)", "'" + f[0] + "' is not a frame number");
    if (!text::ParseDouble(f[1], &t) || !std::isfinite(t))
      throw IoError(name, line_field(li) + ", column 2 (Time)", "'" + f[1] + "' is not a time");
    if (r == 0) {
      m.first_frame = static_cast<int64_t>(frame);
      m.start_time_s = t;
    }
    for (int p = 0; p < num_markers; ++p) {
      Eigen::Vector3d x = Eigen::Vector3d::Zero();
      bool missing = false;
      for (int k = 0; k < 3; ++k) {
        const size_t c = 2 + 3 * static_cast<size_t>(p) + k;
        const std::string cell = c < f.size() ? text::Trim(f[c]) : std::string();
        if (cell.empty()) {
          missing = true;
          continue;
        }
        double v;
        if (!text::ParseDouble(cell, &v))
          throw IoError(name, line_field(li) + ", column " + std::to_string(c + 1),
                        "'" + cell + "' is not a number");
        if (std::isnan(v)) missing = true;
        x[k] = v;
      }
      if (!missing) m.Set(static_cast<int>(r), p, x * factor);
    }
  }
  double nf = 0;
  auto it = kv.find("NumFrames");
  if (warnings && it != kv.end() && text::ParseDouble(it->second, &nf) && nf != static_cast<double>(rows.size()))
    warnings->push_back(name + ": NumFrames is " + it->second + " but the file has " + std::to_string(rows.size()) +
                        " rows; read the rows");
  return m;
}

MarkerTrajectories ReadTrc(const std::string& path, std::vector<std::string>* warnings) {
  return ParseTrc(ReadFileToString(path, std::size_t(1) << 31), path, warnings);
}

std::string SerializeTrc(const MarkerTrajectories& m, const std::string& file_name, LengthUnit unit) {
  for (const auto& l : m.labels)
    if (l.find_first_of("\t\r\n") != std::string::npos || text::Trim(l).empty() || text::Trim(l) != l)
      throw IoError(file_name, "labels", "marker label '" + l + "' cannot be written to TRC (empty, blank-padded, "
                                         "or holds a tab or a line break)");
  const double per_m = 1.0 / MetresPer(unit);
  const std::string u = LengthUnitToString(unit);
  const std::string rate = text::FormatDouble(m.rate_hz);
  std::string s;
  s += "PathFileType\t4\t(X/Y/Z)\t" + file_name + "\n";
  s += "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
  s += rate + "\t" + rate + "\t" + std::to_string(m.frames()) + "\t" + std::to_string(m.points()) + "\t" + u + "\t" +
       rate + "\t" + std::to_string(m.first_frame) + "\t" + std::to_string(m.frames()) + "\n";
  s += "Frame#\tTime";
  for (const auto& l : m.labels) s += "\t" + l + "\t\t";
  s += "\n\t";
  for (int p = 0; p < m.points(); ++p) {
    const std::string n = std::to_string(p + 1);
    s += "\tX" + n + "\tY" + n + "\tZ" + n;
  }
  s += "\n\n";
  for (int f = 0; f < m.frames(); ++f) {
    s += std::to_string(m.first_frame + f) + "\t" + text::FormatDouble(m.TimeS(f));
    for (int p = 0; p < m.points(); ++p)
      for (int k = 0; k < 3; ++k) {
        s += "\t";
        if (m.valid(f, p)) s += text::FormatDouble(m.positions_m(f, 3 * p + k) * per_m);
      }
    s += "\n";
  }
  return s;
}

void WriteTrc(const std::string& path, const MarkerTrajectories& m, LengthUnit unit) {
  const size_t slash = path.find_last_of('/');
  WriteFileAtomically(path, SerializeTrc(m, slash == std::string::npos ? path : path.substr(slash + 1), unit));
}

}  // namespace respira::data_io
