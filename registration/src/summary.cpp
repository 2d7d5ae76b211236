// Options checks, residual statistics and the summary's reports.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "respira/registration/registration.h"

namespace respira::registration {

bool RegistrationOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(marker_sigma_m)) return fail("marker_sigma_m must be > 0");
  if (!positive(surface_sigma_m)) return fail("surface_sigma_m must be > 0");
  if (!std::isfinite(marker_radius_m) || marker_radius_m < 0) return fail("marker_radius_m must be >= 0");
  if (!positive(min_scale) || !positive(max_scale) || min_scale > max_scale)
    return fail("need 0 < min_scale <= max_scale");
  if (max_icp_iterations < 1 || max_trim_iterations < 1) return fail("iteration limits must be >= 1");
  if (max_piecewise_iterations < 1 || max_solver_iterations < 1) return fail("iteration limits must be >= 1");
  if (!positive(rotation_tolerance_rad) || !positive(translation_tolerance_m))
    return fail("tolerances must be > 0");
  if (!positive(outlier_threshold_sigma)) return fail("outlier_threshold_sigma must be > 0");
  if (!positive(icp_max_distance_m)) return fail("icp_max_distance_m must be > 0");
  if (!positive(graph_spacing_m)) return fail("graph_spacing_m must be > 0");
  if (!std::isfinite(smoothness_weight) || smoothness_weight < 0)
    return fail("smoothness_weight must be >= 0");
  if (!(max_surface_points >= 10)) return fail("max_surface_points must be >= 10");
  if (!positive(layer_correction_sigma_m)) return fail("layer_correction_sigma_m must be > 0");
  if (!positive(outer_tolerance_m)) return fail("outer_tolerance_m must be > 0");
  if (!positive(poor_fit_sigma)) return fail("poor_fit_sigma must be > 0");
  if (!positive(joint_gap_max_m)) return fail("joint_gap_max_m must be > 0");
  if (!positive(link_stretch_max)) return fail("link_stretch_max must be > 0");
  if (threads < 1) return fail("threads must be >= 1");
  return true;
}

double MaxJointGap(const sim::Model<double>& m, const RegistrationResult& r) {
  double worst = 0;
  for (const sim::Joint& j : m.joints) {
    auto world = [&](int body, const Eigen::Vector3d& a) -> Eigen::Vector3d {
      if (body < 0) return r.similarity.topLeftCorner<3, 3>() * a + r.similarity.topRightCorner<3, 1>();
      const auto& B = m.rigid_bodies[body];
      const Eigen::Vector3d rest = B.centre_m + B.orientation * a;
      return r.rigid_pose[body].topLeftCorner<3, 3>() * rest + r.rigid_pose[body].topRightCorner<3, 1>();
    };
    worst = std::max(worst, (world(j.body_a, j.anchor_a_body_m) - world(j.body_b, j.anchor_b_body_m)).norm());
  }
  return worst;
}

ResidualStats ComputeResidualStats(const std::vector<double>& d) {
  ResidualStats s;
  s.count = static_cast<int>(d.size());
  if (d.empty()) return s;
  double sum = 0, sum2 = 0;
  for (double v : d) {
    sum += v;
    sum2 += v * v;
    s.max_m = std::max(s.max_m, v);
  }
  s.mean_m = sum / d.size();
  s.rms_m = std::sqrt(sum2 / d.size());
  std::vector<double> sorted = d;
  const size_t k = static_cast<size_t>(std::ceil(0.95 * sorted.size())) - 1;
  std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
  s.p95_m = sorted[k];
  return s;
}

bool RegistrationSummary::IsSolutionUsable() const { return termination_type == "converged"; }

namespace {
std::string Mm(const ResidualStats& s) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "n %d, mean %.2f mm, rms %.2f mm, p95 %.2f mm, max %.2f mm", s.count,
                1e3 * s.mean_m, 1e3 * s.rms_m, 1e3 * s.p95_m, 1e3 * s.max_m);
  return buf;
}
}  // namespace

std::string RegistrationSummary::BriefReport() const {
  std::ostringstream o;
  o << "registration: " << termination_type;
  if (!stages.empty() && stages.back().markers.count > 0) o << ", markers " << Mm(stages.back().markers);
  char buf[64];
  std::snprintf(buf, sizeof buf, ", %.2f s", total_time_s);
  o << buf;
  if (!message.empty()) o << " (" << message << ")";
  return o.str();
}

std::string RegistrationSummary::FullReport() const {
  std::ostringstream o;
  o << BriefReport() << "\n";
  for (const StageReport& st : stages) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "  %-18s %-15s %4d iterations %8.3f s", st.name.c_str(),
                  st.termination_type.c_str(), st.iterations, st.time_s);
    o << buf << "\n";
    if (!st.message.empty()) o << "    " << st.message << "\n";
    if (st.markers.count > 0) o << "    markers: " << Mm(st.markers) << "\n";
    for (const auto& [name, s] : st.per_region) o << "    region " << name << ": " << Mm(s) << "\n";
    for (const auto& [name, s] : st.per_surface) o << "    surface " << name << ": " << Mm(s) << "\n";
  }
  for (const std::string& w : warnings) o << "  warning: " << w << "\n";
  return o.str();
}

}  // namespace respira::registration
