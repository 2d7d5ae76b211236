#pragma once
// A fit-to-subject configuration (`respira-fit`, version 1): the subject's
// files, the generic model, and the options of each stage of `respira fit`
// (fit.h). The format, with a table of every key, is docs/FIT_FORMAT.md:
//
//   {"format": "respira-fit", "version": 1,
//    "subject": {"id": "S01",
//                "markers": {"file": "markers.c3d", "placement": "placement.json", "frame":
//                "end-expiration"}, "mri": {"file": "labels.nii.gz", "label_lung": [1], "label_abdomen": [2],
//                        "phase_times_s": [0, 1, 2, 3], "reference_phase": 0},
//                "surfaces": [{"file": "dome.ply", "region": "diaphragm", "frame": "mri"}],
//                "curves": [{"file": "vp.csv"}]},
//    "model": {"phantom": "trunk", "options": {"mesh_size_mm": 20}},
//    "registration": {"marker_sigma_mm": 1.0, "accept_poor_fit": false},
//    "calibration": {... a respira-calibration body, "scene": "@register/subject/scene.json" ...},
//    "simulation": {"duration_s": 4.0, "time_step_s": 0.001},
//    "report": {"title": "S01"}}
//
// Relative paths are relative to the configuration file and are resolved
// here (absolute paths in FitConfig); "@<stage>/<path>" strings in the
// calibration body name a file of an earlier stage's folder and are resolved
// by the pipeline. Errors (bad JSON, unknown key, wrong type, a missing
// required key, a missing input file) throw data_io::IoError naming the
// configuration file and the JSON pointer of the offending item.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace respira::pipeline {

struct FitMarkers {
  std::string file;       // C3D, TRC or CSV
  std::string placement;  // placement map, or "auto"
  std::string frame;      // "" (most usable markers), "N" or "end-expiration"
  double marker_sigma_mm = 1.0;
  double marker_radius_mm = 0.0;
  bool track = false;
};

struct FitMri {
  std::string file;  // NIfTI label map or intensity image; "" if the subject has none
  std::vector<int> label_lung, label_abdomen;
  std::optional<double> threshold;    // intensity mode instead of labels
  std::vector<double> phase_times_s;  // acquisition time of each phase (s); empty: by breathing phase
  int reference_phase = 0;            // the phase registered (its dome is a registration target)
  bool in_marker_frame = false;       // "frame": "markers" (else "mri": the dome is aligned rigidly first)
  bool IsSet() const { return !file.empty(); }
};

struct FitSurface {
  std::string file;
  std::string region;
  bool in_marker_frame = false;  // "frame": "markers" (else "mri": aligned rigidly first)
};

struct FitModel {
  std::string scene;           // a generic scene.json, or "" with a phantom
  std::string phantom;         // "trunk"
  double mesh_size_mm = 10.0;  // the trunk's mean edge
  // Optional breathing of the trunk phantom (0: the phantom's default).
  double period_s = 0, contraction_s = 0, relaxation_s = 0, duration_s = 0;
};

struct FitSimulation {
  double duration_s = 0;   // 0: the calibration's duration, else the scene's
  double time_step_s = 0;  // 0: the calibration's (or the scene's)
  int frame_every_n_steps = 100;
};

struct FitConfig {
  std::string source;    // the configuration file (absolute)
  std::string base_dir;  // its folder (absolute)
  nlohmann::json json;   // the file's JSON, verbatim (provenance.json)
  std::string subject_id;
  FitMarkers markers;
  FitMri mri;
  std::vector<FitSurface> surfaces;
  std::vector<std::string> curves;  // absolute paths
  FitModel model;
  double registration_marker_sigma_mm = 1.0;  // "registration" overrides the markers' sigma when given
  bool accept_poor_fit = false;
  std::string rest_shape_posture = "none";
  nlohmann::json calibration;  // the body as written (resolved by the pipeline), null if absent
  FitSimulation simulation;
  std::string report_title;

  // Every input file named by the configuration (absolute paths, in a fixed
  // order): markers, placement, MRI, surfaces, curves, model scene, and the
  // calibration body's files that are not "@stage/..." references.
  std::vector<std::string> InputFiles() const;
};

// Reads and checks a configuration file (and that every input file exists).
FitConfig LoadFitConfig(const std::string& path);
// The same from memory; relative paths against base_dir.
FitConfig ParseFitConfig(const std::string& json_text, const std::string& name, const std::string& base_dir);

// The calibration body with "@<stage>/<path>" strings replaced by
// run_dir/<stage>/<path> and relative paths of its file keys ("scene",
// "file", "placement") by paths relative to the configuration's folder.
nlohmann::json ResolveCalibrationBody(const FitConfig& config, const std::string& run_dir);

}  // namespace respira::pipeline
