// The report's numbers: error statistics, point-to-surface distances, the
// volume/pressure loop. Pure functions of their inputs.
#include <algorithm>
#include <cmath>

#include "report_data.h"
#include "respira/registration/registration.h"
#include "respira/sim/contact.h"

namespace respira::report {

ErrorStats ComputeErrorStats(const std::vector<double>& distances_m) {
  std::vector<double> d;
  d.reserve(distances_m.size());
  for (double v : distances_m)
    if (std::isfinite(v)) d.push_back(v);
  ErrorStats s;
  if (d.empty()) return s;
  // One definition of mean / RMS / max / p95 (nearest rank) for the whole
  // toolkit: the registration's, so the report's "registered" numbers and
  // registration.json's agree.
  const registration::ResidualStats r = registration::ComputeResidualStats(d);
  s.mean_m = r.mean_m;
  s.rms_m = r.rms_m;
  s.max_m = r.max_m;
  s.p95_m = r.p95_m;
  s.count = static_cast<int>(d.size());
  return s;
}

std::vector<double> PointToSurfaceDistances(const Eigen::MatrixX3d& points, const data_io::Mesh& surface) {
  std::vector<double> out(static_cast<size_t>(points.rows()), kNaN);
  if (surface.F.rows() == 0) return out;
  const data_io::Mesh m = surface.InMetres();
  const sim::Matrix3X<double> x = m.V.transpose();
  const sim::Triangles tri = m.F.cast<sim::Index>();
  sim::SurfaceSearch search;
  search.Build(x, tri);
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    out[static_cast<size_t>(i)] = search.Closest(points.row(i).transpose()).distance_m;
  return out;
}

SurfaceComparison CompareSurfaces(const data_io::Mesh& measured, const data_io::Mesh& model) {
  SurfaceComparison c;
  const data_io::Mesh a = measured.InMetres(), b = model.InMetres();
  c.measured_to_model_m = PointToSurfaceDistances(a.V, b);
  c.model_to_measured_m = PointToSurfaceDistances(b.V, a);
  c.stats = ComputeErrorStats(c.measured_to_model_m);
  const ErrorStats back = ComputeErrorStats(c.model_to_measured_m);
  if (c.stats.available() && back.available()) c.hausdorff_m = std::max(c.stats.max_m, back.max_m);
  return c;
}

double LoopArea(const std::vector<double>& x, const std::vector<double>& y) {
  const size_t n = std::min(x.size(), y.size());
  if (n < 3) return kNaN;
  // Centred coordinates: the shoelace sum of large offsets (a volume near 3 L
  // swinging by 0.5 L) would lose digits to cancellation.
  double cx = 0, cy = 0;
  for (size_t i = 0; i < n; ++i) cx += x[i], cy += y[i];
  cx /= n, cy /= n;
  double twice = 0;
  for (size_t i = 0; i < n; ++i) {
    const size_t j = (i + 1) % n;
    twice += (x[i] - cx) * (y[j] - cy) - (x[j] - cx) * (y[i] - cy);
  }
  return std::abs(0.5 * twice);
}

double ComplianceAtMidVolume(const std::vector<double>& pressure_Pa, const std::vector<double>& volume_m3) {
  const size_t n = std::min(pressure_Pa.size(), volume_m3.size());
  if (n < 2) return kNaN;
  const auto [lo, hi] = std::minmax_element(volume_m3.begin(), volume_m3.begin() + n);
  const double mid = 0.5 * (*lo + *hi), band = 0.25 * (*hi - *lo);
  double sp = 0, sv = 0;
  int m = 0;
  for (size_t i = 0; i < n; ++i)
    if (std::abs(volume_m3[i] - mid) <= band) sp += pressure_Pa[i], sv += volume_m3[i], ++m;
  if (m < 2) return kNaN;
  sp /= m, sv /= m;
  double spp = 0, spv = 0;
  for (size_t i = 0; i < n; ++i)
    if (std::abs(volume_m3[i] - mid) <= band) {
      spp += (pressure_Pa[i] - sp) * (pressure_Pa[i] - sp);
      spv += (pressure_Pa[i] - sp) * (volume_m3[i] - sv);
    }
  return spp > 0 ? spv / spp : kNaN;
}

double RSquared(const std::vector<double>& measured, const std::vector<double>& model) {
  const size_t n = std::min(measured.size(), model.size());
  double mean = 0;
  int m = 0;
  for (size_t i = 0; i < n; ++i)
    if (std::isfinite(measured[i]) && std::isfinite(model[i])) mean += measured[i], ++m;
  if (m < 2) return kNaN;
  mean /= m;
  double ss_res = 0, ss_tot = 0;
  for (size_t i = 0; i < n; ++i)
    if (std::isfinite(measured[i]) && std::isfinite(model[i])) {
      ss_res += (measured[i] - model[i]) * (measured[i] - model[i]);
      ss_tot += (measured[i] - mean) * (measured[i] - mean);
    }
  return ss_tot > 0 ? 1.0 - ss_res / ss_tot : kNaN;
}

double Interpolate(const std::vector<double>& t, const std::vector<double>& y, double at) {
  if (t.empty() || !(at >= t.front() - 1e-12 && at <= t.back() + 1e-12)) return kNaN;
  const auto it = std::lower_bound(t.begin(), t.end(), at);
  if (it == t.begin()) return y.front();
  if (it == t.end()) return y.back();
  const size_t j = static_cast<size_t>(it - t.begin()), i = j - 1;
  const double w = t[j] > t[i] ? (at - t[i]) / (t[j] - t[i]) : 0.0;
  return (1 - w) * y[i] + w * y[j];
}

}  // namespace respira::report
