// respira import-mri: the diaphragm dome from an MRI/CT volume (NIfTI), one
// surface per respiratory phase, plus a JSON summary.
//
//   respira import-mri IMAGE --label-lung L[,L2] --label-abdomen A[,A2] --out DIR
//   respira import-mri IMAGE --threshold T --out DIR
//
// Writes, for phase (frame) NN = 00, 01, ...:
//   DIR/diaphragm_phaseNN.vtp   VTK XML PolyData
//   DIR/diaphragm_phaseNN.ply   binary PLY
//   DIR/diaphragm.pvd           the phases as a ParaView time series: time =
//                               phase x the frame interval (pixdim[4]) where
//                               the image gives one, else the phase index
//   DIR/summary.json            per-phase area, apex, voxel size, frame, units
// Every surface is in RAS world coordinates (NIfTI: +x right, +y anterior,
// +z superior) and in METRES, both files alike, each stating its unit (PLY
// comment, VTP field data "units"); with --lps-mm in LPS millimetres instead
// (x and y negated, x1000), what 3D Slicer assumes for untagged models.
// summary.json's numbers stay RAS metres. Outward normals point up, from
// abdomen to lung.
// With --threshold the "abdomen" is value >= T and the "lung" value < T (air is
// dark in CT and most MRI), and the dome is the floor of the dark region: see
// respira/data_io/diaphragm.h. Every file is written atomically; nothing is
// written if any phase has no dome (the error says which). DIR is replaced as
// a whole, with DIR/.respira_manifest.json (respira/data_io/run_directory.h).
#include <cmath>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "commands/commands.h"
#include "progress.h"
#include "respira/data_io/error.h"
#include "respira/data_io/import_mri.h"
#include "version.h"

namespace respira::apps {
namespace {

struct ImportMriArgs {
  std::string image;
  std::string out;
  std::vector<int> lung;
  std::vector<int> abdomen;
  double threshold = std::nan("");
  bool threshold_given = false;
  bool lps_mm = false;
  double max_gap_mm = 10.0;
  double smooth_sigma_mm = 0.0;
  int smooth_iterations = 0;
  double pass_band = 0.1;
  double target_edge_mm = 0.0;
  double min_up = 0.0;
  bool largest_component = false;
  bool force = false;  // write into a directory with files respira did not write (kept)
};

int RunImportMri(const ImportMriArgs& a) {
  data_io::ImportMriOptions o;
  o.image = a.image;
  o.diaphragm.lung_labels = a.lung;
  o.diaphragm.abdomen_labels = a.abdomen;
  o.diaphragm.threshold = a.threshold;
  o.diaphragm.max_gap_m = a.max_gap_mm * 1e-3;
  o.diaphragm.indicator_sigma_m = a.smooth_sigma_mm * 1e-3;
  o.diaphragm.mesh_smoothing_iterations = a.smooth_iterations;
  o.diaphragm.mesh_smoothing_pass_band = a.pass_band;
  o.diaphragm.target_edge_length_m = a.target_edge_mm * 1e-3;
  o.diaphragm.min_up_component = a.min_up;
  o.diaphragm.largest_component_only = a.largest_component;
  o.lps_mm = a.lps_mm;
  o.force = a.force;
  o.command = "respira import-mri '" + a.image + "' --out '" + a.out + "'";
  o.version = std::string(kVersion) + " (git " + kGitCommit + ")";
  o.read_progress = apps::TerminalByteProgress("of " + a.image + " read");
  const std::string out = a.out;
  o.progress = [out](const std::string& line) { std::cout << line << "\n"; };
  const data_io::ImportMriSummary s = data_io::ImportMri(o, a.out);
  for (const auto& w : s.warnings) std::cerr << "respira: warning: " << w << "\n";
  std::cout << "series: " << a.out << "/diaphragm.pvd (open it in ParaView)\n";
  std::cout << "summary: " << a.out << "/summary.json (RAS, metres)\n";
  return 0;
}

}  // namespace

void AddImportMriCommand(CLI::App& app, CommandRunner& run) {
  auto args = std::make_shared<ImportMriArgs>();
  auto* cmd = app.add_subcommand(
      "import-mri",
      "Diaphragm dome surface(s) from a NIfTI label map or intensity image, one per phase (RAS, metres)");
  cmd->add_option("IMAGE", args->image, "NIfTI image (.nii, .nii.gz, .hdr); 4D = one phase per frame")
      ->required();
  auto* lung = cmd->add_option("--label-lung", args->lung, "lung label value(s), comma-separated")
                   ->delimiter(',');
  auto* abdomen = cmd->add_option("--label-abdomen", args->abdomen,
                                  "abdominal label value(s) (e.g. liver), comma-separated")
                      ->delimiter(',');
  auto* threshold = cmd->add_option("--threshold", args->threshold,
                                    "intensity mode: abdomen = value >= T, lung = value < T");
  threshold->excludes(lung)->excludes(abdomen);
  cmd->add_flag("--lps-mm", args->lps_mm,
                "write the surfaces in LPS millimetres (3D Slicer's convention for untagged models) instead of RAS "
                "metres");
  lung->needs(abdomen);
  abdomen->needs(lung);
  cmd->add_option("--out", args->out, "output directory (replaced as a whole; see --force)")->required();
  cmd->add_option("--max-gap-mm", args->max_gap_mm, "largest lung-to-abdomen distance straight up, mm")
      ->capture_default_str();
  cmd->add_option("--smooth-sigma-mm", args->smooth_sigma_mm,
                  "Gaussian sigma (mm) on the abdominal indicator before extraction; 0 = off, ~1 voxel = light")
      ->capture_default_str();
  cmd->add_option("--smooth-iterations", args->smooth_iterations,
                  "windowed-sinc mesh smoothing iterations; 0 = off")
      ->capture_default_str();
  cmd->add_option("--pass-band", args->pass_band, "windowed-sinc pass band (0, 2]")->capture_default_str();
  cmd->add_option("--target-edge-mm", args->target_edge_mm, "decimate towards this mean edge length, mm; 0 = off")
      ->capture_default_str();
  cmd->add_option("--min-up", args->min_up, "a dome triangle's normal must have S component > this")
      ->capture_default_str();
  cmd->add_flag("--largest-component", args->largest_component, "keep only the largest connected piece");
  cmd->add_flag("--force", args->force,
                "write into an output directory holding files respira did not write (they are kept, never deleted)");
  cmd->callback([&run, args, threshold] {
    args->threshold_given = threshold->count() > 0;
    run = [args] {
      if (args->threshold_given && !std::isfinite(args->threshold))
        throw respira::data_io::IoError("import-mri", "--threshold",
                                        "expected a finite number, got " + std::to_string(args->threshold));
      if (args->lung.empty() && std::isnan(args->threshold))
        throw respira::data_io::IoError("import-mri", "options",
                                        "give --label-lung and --label-abdomen, or --threshold");
      return RunImportMri(*args);
    };
  });
}

}  // namespace respira::apps
