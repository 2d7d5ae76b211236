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
#include <iostream>
#include <memory>

#include "commands/commands.h"
#include "respira/data_io/error.h"
#include "respira/registration/register_files.h"

namespace respira::apps {

namespace {

namespace reg = respira::registration;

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

int RunRegister(const RegisterArgs& a) {
  // ---- options (checked here too, so that the messages name the flags)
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
  reg::RegisterFilesRequest r;
  r.model = a.model;
  r.markers = a.markers;
  r.placement = a.placement;
  r.frame = a.frame;
  for (size_t k = 0; k < a.surfaces.size(); ++k) r.surfaces.push_back({a.surfaces[k], a.surface_regions[k]});
  r.surfaces_in_marker_frame = a.surface_frame == "markers";
  r.track = a.track;
  r.marker_sigma_mm = a.marker_sigma_mm;
  r.marker_radius_mm = a.marker_radius_mm;
  r.threads = a.threads;
  const reg::RegisterFilesSummary s = reg::RegisterFromFiles(r, a.out, [](const std::string& line) {
    std::printf("register: %s\n", line.c_str());
    std::fflush(stdout);
  });
  for (const std::string& w : s.warnings) std::fprintf(stderr, "respira: warning: %s\n", w.c_str());

  // ---- one-screen summary
  std::cout << s.FullReport();
  std::printf("outputs in %s: registration.json, residuals.vtp, subject/scene.json%s\n", a.out.c_str(),
              a.track ? ", tracking.csv, skin.pvd" : "");
  if (s.IsSolutionUsable()) return 0;
  if (a.accept_poor_fit) {
    std::fprintf(stderr, "respira: warning: the fit is %s; accepted (--accept-poor-fit)\n",
                 s.registration.termination_type.c_str());
    return 0;
  }
  std::fprintf(
      stderr,
      "respira: error: the fit is %s (%s)%s; the outputs are written; use --accept-poor-fit to accept it\n",
      s.registration.termination_type.c_str(), s.registration.message.c_str(),
      s.subject.IsUsable() ? "" : " and the subject scene has problems");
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
