#pragma once
// Files of `respira register --out DIR` (issue 9, section 4), all written
// atomically:
//   DIR/registration.json        per stage: termination, message, iterations, time, marker / region / surface
//                                statistics; the similarity (4x4) and scale; every rigid region's pose (4x4);
//                                per marker: measured and model points, residual, outlier flag; per region
//                                and per surface: mean, RMS, max, p95 (m); surfaces: alignment (4x4) and
//                                Hausdorff distance; the outliers listed; inputs (files, frame, unmatched
//                                labels)
//   DIR/residuals.vtp            the measured markers (points) with point data residual_m (3: measured -
//   model),
//                                distance_m, outlier (1/0)
//   DIR/subject/<name>_distance.vtp   each surface target in the subject frame with distance_m per point
//   DIR/tracking.csv             --track: time_s, per rigid region
//   <name>.tx_m,.ty_m,.tz_m,.rx_rad,.ry_rad,.rz_rad
//                                (translation and rotation vector of its pose s R | t), marker_rms_m
//   DIR/skin.pvd + DIR/skin/*.vtp     --track: the tracked skin as a VTK time series
// Units: metres, radians, seconds.
#include <string>
#include <vector>

#include "respira/registration/registration.h"
#include "respira/registration/subject_scene.h"

namespace respira::registration {

// What the files were made from (reported in registration.json, "inputs").
struct RegistrationInputs {
  std::string model_file, markers_file, placement;  // placement: a map file or "auto"
  int frame = 0;                                    // 0-based stored frame
  double frame_time_s = 0.0;
  std::vector<std::string> missing_from_file;  // placed labels absent from the marker file
  std::vector<std::string> unplaced;           // marker-file labels the map does not place
  std::vector<std::string> surface_files;      // one per problem.surfaces
  std::vector<std::string> warnings;           // e.g. from the marker reader
};

// registration.json as text (format "respira-registration", version 1).
std::string RegistrationJson(const RegistrationProblem& problem, const RegistrationResult& result,
                             const RegistrationSummary& summary, const RegistrationInputs& inputs,
                             const SubjectSceneReport* subject = nullptr);

// Writes registration.json, residuals.vtp and subject/<surface>_distance.vtp
// into dir (created). Throws data_io::IoError naming the file on failure.
void WriteRegistrationOutputs(const std::string& dir, const RegistrationProblem& problem,
                              const RegistrationResult& result, const RegistrationSummary& summary,
                              const RegistrationInputs& inputs, const SubjectSceneReport* subject = nullptr);

// --track: DIR/tracking.csv and the skin time series (DIR/skin.pvd,
// DIR/skin/frame_NNNNNN.vtp) of the region named `skin_region` (skipped if
// the model has none). times_s: one per result.
void WriteTrackingOutputs(const std::string& dir, const sim::Model<double>& model,
                          const std::vector<RegistrationResult>& per_frame,
                          const std::vector<double>& times_s, const std::string& skin_region = "skin");

}  // namespace respira::registration
