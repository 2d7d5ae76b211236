#pragma once
// A synthetic subject for twin experiments of the whole fit (issue 11,
// section 3): the generic trunk made into "someone else" with a known
// similarity, a known smooth warp and known stiffnesses, simulated over one
// breath, and written as the files a lab hands over.
//
//   SyntheticSubjectOptions o;            // the defaults are the demo's subject
//   SyntheticSubjectSummary s = WriteSyntheticSubject(o, "out/demo/subject");
//   // out/demo/subject/fit.json is ready for `respira fit`; truth.json holds the answer.
//
// How the subject is made (all in the generic trunk's frame first, RAS, m):
//  1. the trunk phantom at the SUBJECT's mesh size (18 mm by default, not the
//     fit's 20 mm) with the true stiffnesses and damping;
//  2. a smooth warp w(x) = sum_k a_k exp(-|x - c_k|^2 / (2 L^2)) (centres inside
//     the trunk's bounding box, |a_k| in [warp_min_mm, warp_max_mm], L =
//     warp_length_mm) moves every deformable element; each bone moves by the
//     rigid transform that best fits its warped vertices (Umeyama), so bones stay
//     bones; then the similarity S = [s R | t] carries it to the subject frame;
//  3. registration::WriteSubjectScene turns those positions into the subject's
//     scene (rest shapes, bindings, joints re-derived), which is simulated over
//     the breath at the SUBJECT's time step (0.8 ms, not the fit's 1 ms), so
//     that the fit cannot succeed by reproducing its own discretisation.
// What is written to DIR (the lab's files, then the answer):
//   markers.c3d     ~40 skin markers (skin nodes over the front and sides,
//                   farthest-point sampled), every marker_rate_hz, Gaussian
//                   noise marker_sigma_mm per axis, gaps (runs of missing
//                   samples) in gap_markers markers; the subject frame, mm
//   labels.nii.gz   4D uint8 label map, 1 = lungs, 2 = abdomen (the cavity
//                   closed by the diaphragm), one 3D frame per MRI phase,
//                   voxelised from the simulated meshes (data_io/voxelize.h) on
//                   an oblique grid (turned mri_rotation_deg about an oblique
//                   axis) of anisotropic voxels
//   vp.csv          time_s, lungs.volume_m3, abdomen_compartment.pressure_Pa
//                   every 1 / curve_rate_hz with Gaussian noise of
//                   curve_noise_fraction x each curve's range
//   placement.json  the markers' points on the GENERIC model (its frame, at
//                   rest; docs/PLACEMENT_FORMAT.md), i.e. where the lab put them
//   generic/        the generic trunk the fit starts from (fit mesh size, the
//                   generic stiffnesses, the subject's breathing timing)
//   fit.json        the fit configuration (docs/FIT_FORMAT.md) on these files
//   truth.json      the true parameters (as the fit names them), the
//                   similarity, the warp, the options, the noise levels
//   truth/          the subject's scene and its simulated run (for checks)
// Deterministic: the same options (seed included) give the same files.
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace respira::pipeline {

struct SyntheticSubjectOptions {
  uint32_t seed = 1;
  std::string subject_id = "S01";
  // Discretisations: the fit's generic model and the subject's own.
  double fit_mesh_size_mm = 20.0;
  double subject_mesh_size_mm = 18.0;
  double fit_time_step_s = 1e-3;
  double subject_time_step_s = 8e-4;
  // One breath (the trunk phantom's activation: rise, fall, rest).
  double period_s = 1.0;
  double contraction_s = 0.4;
  double relaxation_s = 0.4;
  // The similarity generic -> subject: scale, a rotation about an oblique
  // axis, a translation (its direction is drawn from the seed).
  double scale = 1.05;
  double rotation_deg = 4.0;
  double translation_mm = 30.0;
  // The smooth warp (applied before the similarity).
  int warp_centres = 6;
  double warp_min_mm = 10.0, warp_max_mm = 20.0;
  double warp_length_mm = 150.0;
  // The truth of the fitted parameters (the generic model has the trunk
  // phantom's defaults: 200 N/m, 3000 N/m, 0.2 s).
  // Contraction stiffness per fibre segment. A per-segment stiffness is not
  // a continuum quantity, so the same value on the subject's finer mesh is
  // not quite the same body: measured (2026-12-15, 1 s breath) the 20 mm fit
  // comes back 7% low on the registered subject (222.6 for 240 N/m).
  double diaphragm_k_N_per_m = 240.0;
  double wall_k_N_per_m = 3600.0;  // all abdominal wall LAFs together
  double damping_time_s = 0.16;    // the fit sees it as a damping factor 0.2 / 0.16 = 1.25
  // Markers.
  int markers = 40;
  double marker_rate_hz = 50.0;
  double marker_sigma_mm = 1.0;
  int gap_markers = 6;         // markers with one run of missing samples each
  double gap_fraction = 0.15;  // length of each run, fraction of the frames
  // MRI.
  int mri_phases = 4;                 // used when phase_times_s is empty
  std::vector<double> phase_times_s;  // empty: 0, 0.2, 0.4, 0.6 of the period (end-expiration first)
  Eigen::Vector3d voxel_mm{3.5, 3.5, 5.0};
  double mri_rotation_deg = 12.0;
  double mri_margin_mm = 20.0;  // around the trunk
  // Volume / pressure curve.
  double curve_rate_hz = 50.0;
  double curve_noise_fraction = 0.01;
  // The fit's configuration.
  int fit_max_iterations = 15;
  // Progress messages (stage names and times); empty: none.
  std::function<void(const std::string& message)> progress;

  bool IsValid(std::string* error) const;  // *error = "field: problem"
  // The phase times used: phase_times_s, or 0, 0.2, 0.4, ... x period_s.
  std::vector<double> PhaseTimes() const;
};

// One fitted parameter's truth, as the fit configuration names it.
struct TruthParameter {
  std::string name;     // "diaphragm_k"
  std::string pointer;  // the extended JSON pointer into the scene
  std::string mode;     // "value" or "factor"
  double truth = 0.0;   // the subject's value (factor: relative to the generic)
  double start = 0.0;   // the generic model's value, where the fit starts
  double lower = 0.0, upper = 0.0;
};

struct SyntheticSubjectSummary {
  std::string dir;
  std::string fit_config;  // DIR/fit.json
  std::string truth;       // DIR/truth.json
  std::vector<TruthParameter> parameters;
  Eigen::Matrix4d similarity = Eigen::Matrix4d::Identity();  // generic -> subject
  int subject_nodes = 0, generic_nodes = 0;
  int markers = 0, marker_frames = 0;
  int64_t missing_samples = 0;
  double tidal_volume_m3 = 0.0, peak_pressure_Pa = 0.0;
  double volume_sigma_m3 = 0.0, pressure_sigma_Pa = 0.0;
  std::vector<double> phase_times_s;
  // Wall time of each stage (s): "generic", "subject scene", "simulation", "files".
  std::vector<std::pair<std::string, double>> stage_wall_time_s;
  std::string BriefReport() const;
};

// Makes, simulates and writes the subject into `dir` (created; existing files
// of the same names are replaced atomically). Throws OptionError-like
// std::invalid_argument for invalid options, data_io::IoError when a file
// cannot be written, std::runtime_error if the subject's simulation fails.
SyntheticSubjectSummary WriteSyntheticSubject(const SyntheticSubjectOptions& options, const std::string& dir);

}  // namespace respira::pipeline
