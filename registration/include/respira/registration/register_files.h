#pragma once
// `respira register` as one library call: reads the generic scene, the markers
// (C3D, TRC, CSV) with their placement map (or "auto"), the subject surfaces,
// picks the reference frame, registers, and writes into `out_dir` exactly what
// `respira register --out DIR` writes (registration_io.h: registration.json,
// residuals.vtp, subject/scene.json + meshes, subject/*_distance.vtp, and with
// `track` tracking.csv + skin.pvd). The command and the fit pipeline
// (respira::pipeline) both call it, so the two cannot drift apart.
//
//   RegisterFilesRequest r;  r.model = "generic/scene.json";  r.markers = "trial.c3d";
//   r.placement = "placement.json";  r.frame = "end-expiration";
//   const RegisterFilesSummary s = RegisterFromFiles(r, "out/register", progress);
//   if (!s.IsSolutionUsable()) ...   // the outputs are written in every case
//
// Bad input (files, options, a refused scale) throws data_io::IoError naming
// the file and item; nothing is written then. Library code never prints:
// progress lines (those `respira register` prints) go to the callback.
#include <functional>
#include <string>
#include <vector>

#include "respira/registration/registration.h"
#include "respira/registration/subject_scene.h"

namespace respira::registration {

struct RegisterSurfaceFile {
  std::string file;    // mesh in metres, e.g. from import-mri
  std::string region;  // model region it belongs to (e.g. diaphragm)
};

struct RegisterFilesRequest {
  std::string model;      // the generic scene.json
  std::string markers;    // C3D, TRC or CSV
  std::string placement;  // a placement map (docs/PLACEMENT_FORMAT.md) or "auto"
  std::string frame;      // "" (most usable markers), "N" or "end-expiration"
  std::vector<RegisterSurfaceFile> surfaces;
  bool surfaces_in_marker_frame = false;  // --surface-frame markers: no rigid pre-alignment
  bool track = false;                     // register every frame (tracking.csv, skin.pvd)
  double marker_sigma_mm = 1.0;           // per axis
  double marker_radius_mm = 0.0;          // marker centre off the skin along its normal
  int threads = 1;

  // Checks the numbers and the surface list; the files are checked when read.
  bool IsValid(std::string* error) const;
};

struct RegisterFilesSummary {
  RegistrationSummary registration;
  RegistrationSummary tracking;  // termination_type "skipped" without track
  SubjectSceneReport subject;
  double scale = 1.0;
  int frame = 0;  // the reference frame (0-based) and its time in the marker file's clock
  double frame_time_s = 0.0;
  int usable_markers = 0;
  std::vector<std::string> missing_from_file, unplaced, outliers, warnings;

  // A converged fit whose subject scene has no inverted or self-intersecting
  // triangles (and converged tracking when tracked). Otherwise the caller
  // decides (`--accept-poor-fit`); the outputs are written either way.
  bool IsSolutionUsable() const;
  std::string BriefReport() const;
  std::string FullReport() const;  // the one-screen summary of `respira register`
};

RegisterFilesSummary RegisterFromFiles(const RegisterFilesRequest& request, const std::string& out_dir,
                                       const std::function<void(const std::string&)>& progress = {});

}  // namespace respira::registration
