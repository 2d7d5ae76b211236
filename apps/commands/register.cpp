// respira register --model SCENE.json --markers FILE --placement MAP.json|auto --out DIR: fits the generic
// model to a subject's skin markers (and optional MRI surfaces) and writes the subject scene
// (DIR/subject/scene.json + meshes), DIR/registration.json, DIR/residuals.vtp, DIR/subject/*_distance.vtp
// and, with --track, DIR/tracking.csv + DIR/skin.pvd (registration/registration_io.h).
//
// Exit codes: 0 a usable fit; 2 bad input (files, options, a refused scale: unit mismatch);
// 4 a poor or non-converged fit, or a subject mesh with inverted or self-intersecting triangles,
// unless --accept-poor-fit (the outputs are written in every case but bad input).
// (Plain numbers for now: run-safety's shared exit-code header will name them.)
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands/commands.h"
#include "log.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/scene.h"
#include "respira/registration/placement.h"
#include "respira/registration/registration.h"
#include "respira/registration/registration_io.h"
#include "respira/registration/subject_scene.h"

namespace respira::apps {

namespace {

namespace fs = std::filesystem;
namespace reg = respira::registration;

constexpr int kExitBadInput = 2;
constexpr int kExitPoorFit = 4;

struct RegisterArgs {
  std::string model, markers, placement, frame, surface_frame, out;
  std::vector<std::string> surfaces, surface_regions;
  double marker_sigma_mm = 1.0;
  double marker_radius_mm = 0.0;
  bool accept_poor_fit = false;
  bool track = false;
  int threads = 1;
};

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

int RunRegister(const RegisterArgs& a) {
  // ---- options
  if (!(a.marker_sigma_mm > 0) || !std::isfinite(a.marker_sigma_mm))
    throw data_io::IoError("--marker-sigma-mm", "", "expected a positive number of millimetres");
  if (!(a.marker_radius_mm >= 0) || !std::isfinite(a.marker_radius_mm) || a.marker_radius_mm > 50)
    throw data_io::IoError("--marker-radius-mm", "", "expected a number of millimetres in [0, 50]");
  if (a.surfaces.size() != a.surface_regions.size())
    throw data_io::IoError("--surface-region", "",
                           "give one --surface-region per --surface (" + std::to_string(a.surfaces.size()) +
                               " surface(s), " + std::to_string(a.surface_regions.size()) + " region(s))");
  if (!a.surface_frame.empty() && a.surface_frame != "markers")
    throw data_io::IoError("--surface-frame", "",
                           "expected \"markers\" (the surfaces share the markers' frame)");
  reg::RegistrationOptions options;
  options.marker_sigma_m = 1e-3 * a.marker_sigma_mm;
  options.marker_radius_m = 1e-3 * a.marker_radius_mm;
  options.threads = a.threads;
  std::string error;
  if (!options.IsValid(&error)) throw data_io::IoError("command line", "", error);

  // ---- inputs
  Info("register: loading %s\n", a.model.c_str());
  std::fflush(stdout);
  const data_io::Scene scene = data_io::LoadScene(a.model);
  const sim::Model<double>& model = scene.model;
  reg::RegistrationInputs inputs;
  inputs.model_file = a.model;
  inputs.markers_file = a.markers;
  inputs.placement = a.placement;
  const data_io::MarkerTrajectories trajectories = data_io::ReadMarkers(a.markers, &inputs.warnings);
  for (const std::string& w : inputs.warnings) Warning("%s: %s", a.markers.c_str(), w.c_str());
  reg::RegistrationProblem problem;
  problem.model = &model;
  reg::MarkerMatch match;
  const bool automatic = a.placement == "auto";
  if (automatic) {
    for (int p = 0; p < trajectories.points(); ++p) match.point.push_back(p);
  } else {
    const reg::Placement placement = reg::ResolvePlacement(reg::ReadPlacementMap(a.placement), model);
    match = reg::MatchMarkers(placement, trajectories, a.markers);
    inputs.missing_from_file = match.missing_from_file;
    inputs.unplaced = match.unplaced;
  }
  inputs.frame = reg::SelectReferenceFrame(match, trajectories, model, a.frame, a.markers);
  inputs.frame_time_s = trajectories.TimeS(inputs.frame);
  const reg::MarkerFrame reference = reg::ExtractFrame(match, trajectories, inputs.frame);
  if (automatic) {
    for (size_t i = 0; i < reference.measured_m.size(); ++i)
      if (reference.valid[i]) problem.unlabelled_points_m.push_back(reference.measured_m[i]);
  } else {
    problem.markers = match.markers;
    problem.reference = reference;
  }
  for (size_t k = 0; k < a.surfaces.size(); ++k) {
    reg::SurfaceTarget t;
    t.name = fs::path(a.surfaces[k]).filename().string();
    t.region = model.FindRegion(a.surface_regions[k]);
    if (t.region < 0)
      throw data_io::IoError("--surface-region", a.surface_regions[k],
                             "no region named \"" + a.surface_regions[k] + "\" in " + a.model +
                                 " (regions: " + RegionNames(model) + ")");
    const data_io::Mesh mesh = data_io::ReadMesh(a.surfaces[k]).InMetres();
    if (mesh.F.rows() == 0)
      throw data_io::IoError(a.surfaces[k], "triangles",
                             "the surface has no triangles (a surface target is matched point to surface)");
    t.V = mesh.V;
    t.F = mesh.F;
    t.align_rigidly_first = a.surface_frame != "markers";
    problem.surfaces.push_back(std::move(t));
    inputs.surface_files.push_back(a.surfaces[k]);
  }
  const int usable = automatic ? static_cast<int>(problem.unlabelled_points_m.size())
                               : reg::UsableMarkers(match, trajectories, inputs.frame);
  Info("register: %d %s marker(s) in frame %d (t = %.4g s) of %s, %zu surface(s)\n", usable,
       automatic ? "unlabelled" : "placed", inputs.frame, inputs.frame_time_s, a.markers.c_str(),
       problem.surfaces.size());
  if (!match.missing_from_file.empty())
    Info("  placed but not in the marker file: %s\n", List(match.missing_from_file).c_str());
  if (!match.unplaced.empty())
    Info("  in the marker file but not placed: %s\n", List(match.unplaced).c_str());
  Info("register: fitting (similarity, surfaces, piecewise) ...\n");
  std::fflush(stdout);

  // ---- registration
  reg::RegistrationResult result;
  const reg::RegistrationSummary summary = reg::Register(problem, options, &result);
  if (summary.termination_type == "failure") {
    Summary("%s", summary.FullReport().c_str());
    throw data_io::IoError(a.markers, "", "cannot register: " + summary.message);
  }
  Info("register: writing %s\n", a.out.c_str());
  std::fflush(stdout);
  data_io::MakeDirectories(a.out);
  const reg::SubjectSceneReport subject = reg::WriteSubjectScene(a.model, result.x_subject, result.similarity,
                                                                 (fs::path(a.out) / "subject").string());
  reg::WriteRegistrationOutputs(a.out, problem, result, summary, inputs, &subject);
  reg::RegistrationSummary tracking;
  if (a.track) {
    if (automatic) throw data_io::IoError("--track", "", "tracking needs labelled markers (a placement map)");
    std::vector<reg::MarkerFrame> frames;
    std::vector<double> times;
    for (int f = 0; f < trajectories.frames(); ++f) {
      frames.push_back(reg::ExtractFrame(match, trajectories, f));
      times.push_back(trajectories.TimeS(f));
    }
    Info("register: tracking %d frames ...\n", trajectories.frames());
    std::fflush(stdout);
    std::vector<reg::RegistrationResult> per_frame;
    tracking = reg::Track(problem, frames, options, &per_frame);
    if (per_frame.size() == frames.size()) reg::WriteTrackingOutputs(a.out, model, per_frame, times);
  }

  // ---- one-screen summary
  Summary("%s", summary.FullReport().c_str());
  Summary("similarity scale %.4f\n", result.scale);
  int outliers = 0;
  for (uint8_t o : result.marker_outlier) outliers += o;
  if (outliers > 0) {
    std::vector<std::string> labels;
    for (size_t i = 0; i < result.marker_outlier.size() && i < problem.markers.size(); ++i)
      if (result.marker_outlier[i]) labels.push_back(problem.markers[i].label);
    Summary("outliers (not counted): %s\n", List(labels).c_str());
  }
  if (a.track) Summary("tracking: %s\n", tracking.BriefReport().c_str());
  for (const std::string& p : subject.problems) Summary("subject scene: %s\n", p.c_str());
  Summary("outputs in %s: registration.json, residuals.vtp, subject/scene.json%s\n", a.out.c_str(),
          a.track ? ", tracking.csv, skin.pvd" : "");
  const bool good = summary.IsSolutionUsable() && subject.IsUsable() &&
                    (!a.track || tracking.termination_type == "converged");
  if (good) return 0;
  if (a.accept_poor_fit) {
    Warning("the fit is %s; accepted (--accept-poor-fit)", summary.termination_type.c_str());
    return 0;
  }
  std::fprintf(
      stderr,
      "respira: error: the fit is %s (%s)%s; the outputs are written; use --accept-poor-fit to accept it\n",
      summary.termination_type.c_str(), summary.message.c_str(),
      subject.IsUsable() ? "" : " and the subject scene has problems");
  return kExitPoorFit;
}

}  // namespace

void AddRegisterCommand(CLI::App& app, CommandRunner& run) {
  auto a = std::make_shared<RegisterArgs>();
  auto* cmd = app.add_subcommand(
      "register",
      "Fit the generic model (rigid bones, elastic and muscular regions, layers) to a subject's skin markers "
      "and MRI "
      "surfaces; writes the subject scene DIR/subject/scene.json and the residuals (exit 4: poor fit)");
  cmd->add_option("--model", a->model, "The generic scene (e.g. respira phantom trunk's scene.json)")
      ->required();
  cmd->add_option("--markers", a->markers, "Skin markers: C3D, TRC or CSV")->required();
  cmd->add_option(
         "--placement", a->placement,
         "Placement map (docs/PLACEMENT_FORMAT.md), or auto: unlabelled markers, correspondences estimated")
      ->required();
  cmd->add_option(
      "--frame", a->frame,
      "Reference frame: N (0-based), end-expiration (smallest chest-wall spread); default: the first "
      "frame with the most usable markers");
  cmd->add_option("--surface", a->surfaces,
                  "Subject surface (mesh in metres, e.g. from import-mri); repeatable");
  cmd->add_option("--surface-region", a->surface_regions, "Model region of each --surface (e.g. diaphragm)");
  cmd->add_option("--surface-frame", a->surface_frame,
                  "markers: the surfaces share the markers' frame (no rigid pre-alignment)");
  cmd->add_option("--marker-sigma-mm", a->marker_sigma_mm, "Marker noise per axis (mm)")
      ->capture_default_str();
  cmd->add_option("--marker-radius-mm", a->marker_radius_mm,
                  "Marker centre offset from the skin along its normal (mm; hemispheric markers)")
      ->capture_default_str();
  cmd->add_flag("--accept-poor-fit", a->accept_poor_fit, "Exit 0 even for a poor or non-converged fit");
  cmd->add_flag("--track", a->track, "Register every frame from the previous one (tracking.csv, skin.pvd)");
  cmd->add_option("--threads", a->threads, "Threads")->capture_default_str();
  cmd->add_option("--out", a->out, "Output directory")->required();
  cmd->callback([a, &run] { run = [a] { return RunRegister(*a); }; });
}

}  // namespace respira::apps
