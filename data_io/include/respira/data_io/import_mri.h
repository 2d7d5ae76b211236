#pragma once
// `respira import-mri` as one library call: the diaphragm dome of every phase
// (frame) of a NIfTI label map or intensity image, written into `out_dir`
// exactly as `respira import-mri IMAGE --out DIR` writes it:
//   DIR/diaphragm_phaseNN.vtp, .ply   the dome of phase NN (RAS metres, or LPS mm with lps_mm)
//   DIR/diaphragm.pvd                 the phases as a ParaView time series
//   DIR/summary.json                  per-phase area, apex, voxel size, frame, units
//   DIR/.respira_manifest.json        DIR is replaced as a whole (run_directory.h)
// The command and the fit pipeline (respira::pipeline) both call it.
//
//   ImportMriOptions o;  o.image = "labels.nii.gz";  o.diaphragm.lung_labels = {1};
//   o.diaphragm.abdomen_labels = {2};
//   const ImportMriSummary s = ImportMri(o, "out/import");
//
// Bad input (unreadable image, a label the image does not hold, a phase with
// no dome) throws IoError naming the image and the option or frame; nothing is
// written then. Library code never prints: warnings are returned, per-phase
// lines go to `progress`.
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "respira/data_io/diaphragm.h"

namespace respira::data_io {

struct ImportMriOptions {
  std::string image;           // NIfTI (.nii, .nii.gz, .hdr); 4D = one phase per frame
  DiaphragmOptions diaphragm;  // labels or threshold, smoothing, ...
  bool lps_mm = false;         // surfaces in LPS millimetres instead of RAS metres
  bool force = false;          // write into a directory holding files respira did not write (kept)
  std::string command;         // recorded in DIR's manifest
  std::string version;         // recorded in DIR's manifest ("0.1.0 (git ...)")
  std::function<void(uint64_t done_bytes, uint64_t total_bytes)> read_progress;  // NIfTI read
  std::function<void(const std::string&)> progress;                              // one line per phase

  bool IsValid(std::string* error) const;
};

struct ImportMriPhase {
  int phase = 0;
  double time_s = 0.0;   // phase x the frame interval; the phase index if the image has none
  std::string vtp, ply;  // file names in DIR
  int triangles = 0;
  double area_m2 = 0.0, apex_height_m = 0.0;
  Eigen::Vector3d apex_ras_m = Eigen::Vector3d::Zero();
};

struct ImportMriSummary {
  std::vector<ImportMriPhase> phases;
  double frame_interval_s = 0.0;  // the image's (pixdim[4]); 0 if it gives none
  std::vector<std::string> warnings;
  std::vector<std::string> kept;  // foreign files of DIR kept (force)
  std::string BriefReport() const;
};

ImportMriSummary ImportMri(const ImportMriOptions& options, const std::string& out_dir);

}  // namespace respira::data_io
