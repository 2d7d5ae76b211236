#include <cmath>
#include <limits>

#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"

namespace respira::data_io {

int64_t MarkerTrajectories::MissingSamples() const {
  int64_t n = 0;
  for (Eigen::Index f = 0; f < valid.rows(); ++f)
    for (Eigen::Index p = 0; p < valid.cols(); ++p) n += valid(f, p) ? 0 : 1;
  return n;
}

double MarkerTrajectories::ValidSumM() const {
  double s = 0.0;
  for (Eigen::Index f = 0; f < valid.rows(); ++f)
    for (Eigen::Index p = 0; p < valid.cols(); ++p)
      if (valid(f, p)) s += positions_m(f, 3 * p) + positions_m(f, 3 * p + 1) + positions_m(f, 3 * p + 2);
  return s;
}

int MarkerTrajectories::PointIndex(const std::string& label) const {
  for (size_t i = 0; i < labels.size(); ++i)
    if (labels[i] == label) return static_cast<int>(i);
  return -1;
}

void MarkerTrajectories::Resize(int frames, int points) {
  positions_m.setConstant(frames, 3 * points, std::numeric_limits<double>::quiet_NaN());
  valid.setConstant(frames, points, false);
}

void MarkerTrajectories::Set(int frame, int point, const Eigen::Vector3d& p_m) {
  positions_m.block<1, 3>(frame, 3 * point) = p_m.transpose();
  valid(frame, point) = true;
}

namespace {
std::string LowerExt(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  const size_t slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string e = path.substr(dot + 1);
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}
}  // namespace

MarkerTrajectories ReadMarkers(const std::string& path, std::vector<std::string>* warnings) {
  const std::string ext = LowerExt(path);
  if (ext == "c3d") {
    C3dReadResult r = ReadC3d(path);
    if (warnings) warnings->insert(warnings->end(), r.warnings.begin(), r.warnings.end());
    return std::move(r.markers);
  }
  if (ext == "trc") return ReadTrc(path, warnings);
  if (ext == "csv") return ReadMarkerCsv(path);
  throw IoError(path, "", "unknown marker file extension '." + ext + "' (expected .c3d, .trc or .csv)");
}

}  // namespace respira::data_io
