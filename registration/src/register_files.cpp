// RegisterFromFiles: the orchestration of `respira register` (register_files.h).
#include "respira/registration/register_files.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/scene.h"
#include "respira/registration/placement.h"
#include "respira/registration/registration_io.h"

namespace respira::registration {

namespace {

namespace fs = std::filesystem;

std::string RegionNames(const sim::Model<double>& model) {
  std::string s;
  for (const auto& r : model.regions) s += (s.empty() ? "" : ", ") + r.name;
  return s;
}

std::string List(const std::vector<std::string>& v, size_t max_items = 12) {
  std::string s;
  for (size_t i = 0; i < v.size() && i < max_items; ++i) s += (i ? ", " : "") + v[i];
  if (v.size() > max_items) s += ", ... (" + std::to_string(v.size()) + " in all)";
  return s;
}

}  // namespace

bool RegisterFilesRequest::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (!(marker_sigma_mm > 0) || !std::isfinite(marker_sigma_mm))
    return fail("marker_sigma_mm: expected a positive number of millimetres");
  if (!(marker_radius_mm >= 0) || !std::isfinite(marker_radius_mm) || marker_radius_mm > 50)
    return fail("marker_radius_mm: expected a number of millimetres in [0, 50]");
  if (threads < 1) return fail("threads: expected at least 1");
  for (const auto& s : surfaces)
    if (s.file.empty() || s.region.empty()) return fail("every surface needs a file and a region");
  return true;
}

bool RegisterFilesSummary::IsSolutionUsable() const {
  return registration.IsSolutionUsable() && subject.IsUsable() &&
         (tracking.termination_type == "skipped" || tracking.termination_type == "converged");
}

std::string RegisterFilesSummary::BriefReport() const {
  std::ostringstream s;
  s << registration.BriefReport() << ", scale " << scale << ", frame " << frame << " (t = " << frame_time_s
    << " s), " << usable_markers << " marker(s)";
  return s.str();
}

std::string RegisterFilesSummary::FullReport() const {
  std::ostringstream s;
  s << registration.FullReport();
  char buf[64];
  std::snprintf(buf, sizeof buf, "similarity scale %.4f\n", scale);
  s << buf;
  if (!outliers.empty()) s << "outliers (not counted): " << List(outliers) << "\n";
  if (tracking.termination_type != "skipped") s << "tracking: " << tracking.BriefReport() << "\n";
  for (const std::string& p : subject.problems) s << "subject scene: " << p << "\n";
  return s.str();
}

RegisterFilesSummary RegisterFromFiles(const RegisterFilesRequest& a, const std::string& out_dir,
                                       const std::function<void(const std::string&)>& progress) {
  auto say = [&](const std::string& line) {
    if (progress) progress(line);
  };
  RegisterFilesSummary out;
  out.tracking.termination_type = "skipped";
  // ---- options
  std::string error;
  if (!a.IsValid(&error)) throw data_io::IoError("register", "options", error);
  RegistrationOptions options;
  options.marker_sigma_m = 1e-3 * a.marker_sigma_mm;
  options.marker_radius_m = 1e-3 * a.marker_radius_mm;
  options.threads = a.threads;
  options.track_bones_only = a.track_bones_only;
  if (!options.IsValid(&error)) throw data_io::IoError("register", "options", error);

  // ---- inputs
  say("loading " + a.model);
  const data_io::Scene scene = data_io::LoadScene(a.model);
  const sim::Model<double>& model = scene.model;
  RegistrationInputs inputs;
  inputs.model_file = a.model;
  inputs.markers_file = a.markers;
  inputs.placement = a.placement;
  const data_io::MarkerTrajectories trajectories = data_io::ReadMarkers(a.markers, &inputs.warnings);
  for (const std::string& w : inputs.warnings) out.warnings.push_back(a.markers + ": " + w);
  RegistrationProblem problem;
  problem.model = &model;
  MarkerMatch match;
  const bool automatic = a.placement == "auto";
  if (automatic) {
    for (int p = 0; p < trajectories.points(); ++p) match.point.push_back(p);
  } else {
    const Placement placement = ResolvePlacement(ReadPlacementMap(a.placement), model);
    match = MatchMarkers(placement, trajectories, a.markers);
    inputs.missing_from_file = match.missing_from_file;
    inputs.unplaced = match.unplaced;
  }
  inputs.frame = SelectReferenceFrame(match, trajectories, model, a.frame, a.markers);
  inputs.frame_time_s = trajectories.TimeS(inputs.frame);
  const MarkerFrame reference = ExtractFrame(match, trajectories, inputs.frame);
  if (automatic) {
    for (size_t i = 0; i < reference.measured_m.size(); ++i)
      if (reference.valid[i]) problem.unlabelled_points_m.push_back(reference.measured_m[i]);
  } else {
    problem.markers = match.markers;
    problem.reference = reference;
  }
  for (const RegisterSurfaceFile& sf : a.surfaces) {
    SurfaceTarget t;
    t.name = fs::path(sf.file).filename().string();
    t.region = model.FindRegion(sf.region);
    if (t.region < 0)
      throw data_io::IoError(
          "surface region", sf.region,
          "no region named \"" + sf.region + "\" in " + a.model + " (regions: " + RegionNames(model) + ")");
    const data_io::Mesh mesh = data_io::ReadMesh(sf.file).InMetres();
    if (mesh.F.rows() == 0)
      throw data_io::IoError(sf.file, "triangles",
                             "the surface has no triangles (a surface target is matched point to surface)");
    t.V = mesh.V;
    t.F = mesh.F;
    t.align_rigidly_first = !a.surfaces_in_marker_frame;
    problem.surfaces.push_back(std::move(t));
    inputs.surface_files.push_back(sf.file);
  }
  if (a.track && automatic)
    throw data_io::IoError("--track", "", "tracking needs labelled markers (a placement map)");
  out.frame = inputs.frame;
  out.frame_time_s = inputs.frame_time_s;
  out.missing_from_file = match.missing_from_file;
  out.unplaced = match.unplaced;
  out.usable_markers = automatic ? static_cast<int>(problem.unlabelled_points_m.size())
                                 : UsableMarkers(match, trajectories, inputs.frame);
  {
    char buf[512];
    std::snprintf(buf, sizeof buf, "%d %s marker(s) in frame %d (t = %.4g s) of %s, %zu surface(s)",
                  out.usable_markers, automatic ? "unlabelled" : "placed", inputs.frame, inputs.frame_time_s,
                  a.markers.c_str(), problem.surfaces.size());
    say(buf);
  }
  if (!match.missing_from_file.empty())
    say("  placed but not in the marker file: " + List(match.missing_from_file));
  if (!match.unplaced.empty()) say("  in the marker file but not placed: " + List(match.unplaced));
  say("fitting (similarity, surfaces, piecewise) ...");

  // ---- registration
  RegistrationResult result;
  out.registration = Register(problem, options, &result);
  if (out.registration.termination_type == "failure")
    throw data_io::IoError(a.markers, "", "cannot register: " + out.registration.message);
  out.scale = result.scale;
  for (size_t i = 0; i < result.marker_outlier.size() && i < problem.markers.size(); ++i)
    if (result.marker_outlier[i]) out.outliers.push_back(problem.markers[i].label);
  say("writing " + out_dir);
  data_io::MakeDirectories(out_dir);
  out.subject = WriteSubjectScene(a.model, result.x_subject, result.similarity,
                                  (fs::path(out_dir) / "subject").string());
  WriteRegistrationOutputs(out_dir, problem, result, out.registration, inputs, &out.subject);
  if (!problem.markers.empty()) {
    // The placement map in the SUBJECT scene's frame: each marker's point on
    // the registered skin (the same triangle and barycentric coordinates), so
    // that a calibration of subject/scene.json can place the markers with it.
    sim::Model<double> subject = model;
    subject.x = result.x_subject;
    WritePlacementMap((fs::path(out_dir) / "subject" / "placement.json").string(), problem.markers, subject,
                      "the placement of " + a.placement + " on the registered subject (subject frame)");
  }
  if (a.track) {
    std::vector<MarkerFrame> frames;
    std::vector<double> times;
    for (int f = 0; f < trajectories.frames(); ++f) {
      frames.push_back(ExtractFrame(match, trajectories, f));
      times.push_back(trajectories.TimeS(f));
    }
    say("tracking " + std::to_string(trajectories.frames()) + " frames ...");
    std::vector<RegistrationResult> per_frame;
    out.tracking = Track(problem, frames, options, &per_frame);
    if (per_frame.size() == frames.size()) WriteTrackingOutputs(out_dir, model, per_frame, times);
  }
  return out;
}

}  // namespace respira::registration
