// Output files of `respira register`: see respira/registration/registration_io.h.
#include "respira/registration/registration_io.h"

#include <Eigen/Geometry>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/vtk_output.h"
#include "respira/registration/placement.h"

namespace respira::registration {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

Json Matrix(const Eigen::Matrix4d& M) {
  Json rows = Json::array();
  for (int i = 0; i < 4; ++i) rows.push_back({M(i, 0), M(i, 1), M(i, 2), M(i, 3)});
  return rows;
}
Json Vec(const Eigen::Vector3d& v) {
  if (!v.allFinite()) return nullptr;
  return {v.x(), v.y(), v.z()};
}
Json Stats(const ResidualStats& s) {
  return {
      {"count", s.count}, {"mean_m", s.mean_m}, {"rms_m", s.rms_m}, {"max_m", s.max_m}, {"p95_m", s.p95_m}};
}
Json NamedStats(const std::vector<std::pair<std::string, ResidualStats>>& list) {
  Json j = Json::object();
  for (const auto& [name, s] : list) j[name] = Stats(s);
  return j;
}
Json Strings(const std::vector<std::string>& v) {
  Json j = Json::array();
  for (const auto& s : v) j.push_back(s);
  return j;
}

bool IsOutlier(const RegistrationResult& r, size_t i) {
  return i < r.marker_outlier.size() && r.marker_outlier[i];
}
bool IsMeasured(const RegistrationProblem& p, size_t i) {
  return i < p.reference.measured_m.size() && p.reference.measured_m[i].allFinite() &&
         (p.reference.valid.empty() || p.reference.valid[i]);
}

std::string SafeName(const std::string& name) {
  std::string s = fs::path(name).stem().string();
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) c = '_';
  return s.empty() ? "surface" : s;
}

}  // namespace

std::string RegistrationJson(const RegistrationProblem& problem, const RegistrationResult& result,
                             const RegistrationSummary& summary, const RegistrationInputs& inputs,
                             const SubjectSceneReport* subject) {
  const sim::Model<double>& model = *problem.model;
  Json j{{"format", "respira-registration"}, {"version", 1}};
  j["inputs"] = {{"model", inputs.model_file},
                 {"markers", inputs.markers_file},
                 {"placement", inputs.placement},
                 {"frame", inputs.frame},
                 {"frame_time_s", inputs.frame_time_s},
                 {"surfaces", Strings(inputs.surface_files)},
                 {"labels_missing_from_marker_file", Strings(inputs.missing_from_file)},
                 {"labels_not_placed", Strings(inputs.unplaced)},
                 {"warnings", Strings(inputs.warnings)}};
  j["termination_type"] = summary.termination_type;
  j["message"] = summary.message;
  j["usable"] = summary.IsSolutionUsable();
  j["warnings"] = Strings(summary.warnings);
  j["total_time_s"] = summary.total_time_s;
  j["similarity"] = {{"matrix", Matrix(result.similarity)}, {"scale", result.scale}};
  Json stages = Json::array();
  for (const StageReport& st : summary.stages)
    stages.push_back({{"name", st.name},
                      {"termination_type", st.termination_type},
                      {"message", st.message},
                      {"iterations", st.iterations},
                      {"time_s", st.time_s},
                      {"markers", Stats(st.markers)},
                      {"per_region", NamedStats(st.per_region)},
                      {"per_surface", NamedStats(st.per_surface)}});
  j["stages"] = stages;
  Json poses = Json::array();
  for (size_t b = 0; b < result.rigid_pose.size() && b < model.rigid_bodies.size(); ++b)
    poses.push_back({{"region", model.regions[static_cast<size_t>(model.rigid_bodies[b].region)].name},
                     {"matrix", Matrix(result.rigid_pose[b])}});
  j["rigid_poses"] = poses;
  // Per marker, and per region / all over the inliers.
  Json markers = Json::array(), outliers = Json::array();
  std::vector<double> inlier;
  std::vector<std::vector<double>> per_region(model.regions.size());
  for (size_t i = 0; i < problem.markers.size(); ++i) {
    const MarkerCorrespondence& c = problem.markers[i];
    const bool measured = IsMeasured(problem, i);
    const Eigen::Vector3d res =
        i < result.marker_residual_m.size() ? result.marker_residual_m[i] : Eigen::Vector3d::Constant(NAN);
    const bool outlier = IsOutlier(result, i);
    Json m{{"label", c.label},
           {"region", c.region >= 0 ? model.regions[static_cast<size_t>(c.region)].name : ""},
           {"measured_m", measured ? Vec(problem.reference.measured_m[i]) : Json(nullptr)},
           {"model_m",
            result.x_subject.cols() > 0 ? Vec(CorrespondencePoint(c, result.x_subject)) : Json(nullptr)},
           {"residual_m", Vec(res)},
           {"distance_m", res.allFinite() ? Json(res.norm()) : Json(nullptr)},
           {"outlier", outlier}};
    markers.push_back(m);
    if (outlier) outliers.push_back(c.label);
    if (measured && !outlier && res.allFinite()) {
      inlier.push_back(res.norm());
      if (c.region >= 0) per_region[static_cast<size_t>(c.region)].push_back(res.norm());
    }
  }
  j["markers"] = {
      {"inliers", Stats(ComputeResidualStats(inlier))}, {"outliers", outliers}, {"each", markers}};
  Json regions = Json::object();
  for (size_t r = 0; r < per_region.size(); ++r)
    if (!per_region[r].empty()) regions[model.regions[r].name] = Stats(ComputeResidualStats(per_region[r]));
  j["per_region"] = regions;
  Json surfaces = Json::array();
  for (size_t k = 0; k < problem.surfaces.size(); ++k) {
    const SurfaceTarget& t = problem.surfaces[k];
    Json s{{"name", t.name},
           {"region", t.region >= 0 ? model.regions[static_cast<size_t>(t.region)].name : ""},
           {"aligned_rigidly", t.align_rigidly_first}};
    if (k < result.surface_alignment.size()) s["alignment"] = Matrix(result.surface_alignment[k]);
    if (k < result.surface_distance.size()) {
      s["measured_to_model"] = Stats(result.surface_distance[k].stats);
      s["hausdorff_m"] = result.surface_distance[k].hausdorff_m;
      s["distance_file"] = "subject/" + SafeName(t.name) + "_distance.vtp";
    }
    surfaces.push_back(s);
  }
  j["surfaces"] = surfaces;
  if (subject) {
    j["subject_scene"] = {{"scene", subject->scene_path},
                          {"usable", subject->IsUsable()},
                          {"problems", Strings(subject->problems)},
                          {"rederived", Strings(subject->rederived)}};
  }
  return j.dump(1) + "\n";
}

void WriteRegistrationOutputs(const std::string& dir, const RegistrationProblem& problem,
                              const RegistrationResult& result, const RegistrationSummary& summary,
                              const RegistrationInputs& inputs, const SubjectSceneReport* subject) {
  data_io::MakeDirectories(dir);
  // residuals.vtp: the measured markers with their residual vectors.
  std::vector<size_t> shown;
  for (size_t i = 0; i < problem.markers.size(); ++i)
    if (IsMeasured(problem, i) && i < result.marker_residual_m.size() &&
        result.marker_residual_m[i].allFinite())
      shown.push_back(i);
  Eigen::MatrixX3d P(static_cast<Eigen::Index>(shown.size()), 3);
  data_io::PointArray residual{"residual_m", Eigen::MatrixXd(P.rows(), 3)},
      distance{"distance_m", Eigen::MatrixXd(P.rows(), 1)}, outlier{"outlier", Eigen::MatrixXd(P.rows(), 1)};
  for (size_t k = 0; k < shown.size(); ++k) {
    const Eigen::Index row = static_cast<Eigen::Index>(k);
    P.row(row) = problem.reference.measured_m[shown[k]].transpose();
    residual.values.row(row) = result.marker_residual_m[shown[k]].transpose();
    distance.values(row, 0) = result.marker_residual_m[shown[k]].norm();
    outlier.values(row, 0) = IsOutlier(result, shown[k]) ? 1.0 : 0.0;
  }
  data_io::WritePolyDataFrame((fs::path(dir) / "residuals.vtp").string(), P,
                              Eigen::Matrix<int, Eigen::Dynamic, 3>(), {residual, distance, outlier});
  // subject/<surface>_distance.vtp: each surface in the subject frame.
  if (!problem.surfaces.empty()) data_io::MakeDirectories((fs::path(dir) / "subject").string());
  for (size_t k = 0; k < problem.surfaces.size() && k < result.surface_distance.size(); ++k) {
    const SurfaceTarget& t = problem.surfaces[k];
    const Eigen::Matrix4d A =
        k < result.surface_alignment.size() ? result.surface_alignment[k] : Eigen::Matrix4d::Identity();
    Eigen::MatrixX3d V =
        (t.V * A.topLeftCorner<3, 3>().transpose()).rowwise() + A.topRightCorner<3, 1>().transpose();
    const auto& d = result.surface_distance[k].measured_to_model_m;
    data_io::PointArray dist{"distance_m", Eigen::MatrixXd(V.rows(), 1)};
    for (Eigen::Index v = 0; v < V.rows(); ++v)
      dist.values(v, 0) = static_cast<size_t>(v) < d.size() ? d[static_cast<size_t>(v)] : NAN;
    data_io::WritePolyDataFrame((fs::path(dir) / "subject" / (SafeName(t.name) + "_distance.vtp")).string(),
                                V, t.F, {dist});
  }
  data_io::WriteFileAtomically((fs::path(dir) / "registration.json").string(),
                               RegistrationJson(problem, result, summary, inputs, subject));
}

void WriteTrackingOutputs(const std::string& dir, const sim::Model<double>& model,
                          const std::vector<RegistrationResult>& per_frame,
                          const std::vector<double>& times_s, const std::string& skin_region) {
  if (per_frame.size() != times_s.size())
    throw data_io::IoError((fs::path(dir) / "tracking.csv").string(), "time_s",
                           "one time per tracked frame is needed");
  data_io::MakeDirectories(dir);
  std::ostringstream csv;
  csv << "time_s";
  for (const auto& b : model.rigid_bodies) {
    const std::string& n = model.regions[static_cast<size_t>(b.region)].name;
    for (const char* q : {".tx_m", ".ty_m", ".tz_m", ".rx_rad", ".ry_rad", ".rz_rad"}) csv << "," << n << q;
  }
  csv << ",marker_rms_m\n";
  char buf[32];
  auto put = [&](double v) {
    std::snprintf(buf, sizeof buf, ",%.17g", v);
    csv << buf;
  };
  for (size_t f = 0; f < per_frame.size(); ++f) {
    std::snprintf(buf, sizeof buf, "%.17g", times_s[f]);
    csv << buf;
    const RegistrationResult& r = per_frame[f];
    for (size_t b = 0; b < model.rigid_bodies.size(); ++b) {
      const Eigen::Matrix4d M = b < r.rigid_pose.size() ? r.rigid_pose[b] : Eigen::Matrix4d::Constant(NAN);
      // rigid_pose is s R | t (it carries the fitted scale): the rotation vector of R.
      const double scale = std::cbrt(M.topLeftCorner<3, 3>().determinant());
      const Eigen::AngleAxisd aa(Eigen::Matrix3d(M.topLeftCorner<3, 3>() / scale));
      const Eigen::Vector3d rv = aa.angle() * aa.axis();
      for (int k = 0; k < 3; ++k) put(M(k, 3));
      for (int k = 0; k < 3; ++k) put(rv[k]);
    }
    double sum = 0;
    int n = 0;
    for (size_t i = 0; i < r.marker_residual_m.size(); ++i)
      if (r.marker_residual_m[i].allFinite() && !IsOutlier(r, i)) {
        sum += r.marker_residual_m[i].squaredNorm();
        ++n;
      }
    put(n > 0 ? std::sqrt(sum / n) : NAN);
    csv << "\n";
  }
  data_io::WriteFileAtomically((fs::path(dir) / "tracking.csv").string(), csv.str());
  const int skin = model.FindRegion(skin_region);
  if (skin < 0) return;
  const sim::Region<double>& region = model.regions[static_cast<size_t>(skin)];
  std::map<sim::Index, int> local;
  for (size_t i = 0; i < region.elements.size(); ++i) local.emplace(region.elements[i], static_cast<int>(i));
  Eigen::Matrix<int, Eigen::Dynamic, 3> F(region.triangles.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) F(f, k) = local.at(region.triangles(f, k));
  data_io::MakeDirectories((fs::path(dir) / "skin").string());
  std::vector<data_io::PvdEntry> entries;
  for (size_t f = 0; f < per_frame.size(); ++f) {
    if (per_frame[f].x_subject.cols() != model.num_elements()) continue;
    Eigen::MatrixX3d V(static_cast<Eigen::Index>(region.elements.size()), 3);
    for (size_t i = 0; i < region.elements.size(); ++i)
      V.row(static_cast<Eigen::Index>(i)) = per_frame[f].x_subject.col(region.elements[i]).transpose();
    char name[48];
    std::snprintf(name, sizeof name, "skin/frame_%06zu.vtp", f);
    data_io::VtpWriteOptions o;
    o.time_s = times_s[f];
    data_io::WritePolyDataFrame((fs::path(dir) / name).string(), V, F, {}, o);
    entries.push_back({times_s[f], name});
  }
  data_io::WritePvd((fs::path(dir) / "skin.pvd").string(), entries);
}

}  // namespace respira::registration
