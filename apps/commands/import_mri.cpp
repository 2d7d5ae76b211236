// respira import-mri: the diaphragm dome from an MRI/CT volume (NIfTI), one
// surface per respiratory phase, plus a JSON summary.
//
//   respira import-mri IMAGE --label-lung L[,L2] --label-abdomen A[,A2] --out DIR
//   respira import-mri IMAGE --threshold T --out DIR
//
// Writes, for phase (frame) NN = 00, 01, ...:
//   DIR/diaphragm_phaseNN.vtp   VTK XML PolyData
//   DIR/diaphragm_phaseNN.ply   binary PLY
//   DIR/summary.json            per-phase area, apex, voxel size, frame, units
// Every surface is in RAS world coordinates (NIfTI: +x right, +y anterior,
// +z superior) and in METRES, both files alike (a mesh file carries no unit:
// summary.json states it). Outward normals point up, from abdomen to lung.
// With --threshold the "abdomen" is value >= T and the "lung" value < T (air is
// dark in CT and most MRI), and the dome is the floor of the dark region: see
// respira/data_io/diaphragm.h. Every file is written atomically; nothing is
// written if any phase has no dome (the error says which). DIR is replaced as
// a whole, with DIR/.respira_manifest.json (respira/data_io/run_directory.h).
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands/commands.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/diaphragm.h"
#include "respira/data_io/error.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/nifti.h"
#include "respira/data_io/run_directory.h"
#include "version.h"

namespace respira::apps {
namespace {

struct ImportMriArgs {
  std::string image;
  std::string out;
  std::vector<int> lung;
  std::vector<int> abdomen;
  double threshold = std::nan("");
  double max_gap_mm = 10.0;
  double smooth_sigma_mm = 0.0;
  int smooth_iterations = 0;
  double pass_band = 0.1;
  double target_edge_mm = 0.0;
  double min_up = 0.0;
  bool largest_component = false;
  bool force = false;  // write into a directory with files respira did not write (kept)
};

nlohmann::json Vec(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

std::string PhaseName(size_t t, const char* ext) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "diaphragm_phase%02zu.%s", t, ext);
  return buf;
}

int RunImportMri(const ImportMriArgs& a) {
  using namespace respira::data_io;
  DiaphragmOptions o;
  o.lung_labels = a.lung;
  o.abdomen_labels = a.abdomen;
  o.threshold = a.threshold;
  o.max_gap_m = a.max_gap_mm * 1e-3;
  o.indicator_sigma_m = a.smooth_sigma_mm * 1e-3;
  o.mesh_smoothing_iterations = a.smooth_iterations;
  o.mesh_smoothing_pass_band = a.pass_band;
  o.target_edge_length_m = a.target_edge_mm * 1e-3;
  o.min_up_component = a.min_up;
  o.largest_component_only = a.largest_component;
  std::string why;
  if (!o.IsValid(&why)) throw IoError("import-mri", "options", why);

  std::vector<std::string> warnings;
  const Volume volume = ReadNifti(a.image, {}, &warnings);
  for (const auto& w : warnings) std::cerr << "respira: warning: " << w << "\n";
  const std::vector<DiaphragmPhase> phases = ExtractDiaphragm(volume, o, a.image);
  for (const auto& ph : phases)
    if (ph.triangles == 0) {
      std::ostringstream msg;
      msg << "no diaphragm dome found: ";
      if (std::isnan(o.threshold))
        msg << "no lung label voxel lies within " << a.max_gap_mm << " mm above the abdominal label(s)";
      else
        msg << "no surface of value >= " << o.threshold << " has " << a.max_gap_mm
            << " mm of value < threshold above it";
      msg << " (check the labels / threshold, or raise --max-gap-mm)";
      throw IoError(a.image, "frame " + std::to_string(ph.frame), msg.str());
    }

  // DIR is replaced as a whole (run_directory.h): no phase file of an earlier
  // import with more phases lingers beside this one's.
  RunDirectory run_dir(a.out, {a.force, "respira import-mri '" + a.image + "' --out '" + a.out + "'",
                               std::string(kVersion) + " (git " + kGitCommit + ")"});
  const std::string& dir = run_dir.staging();
  nlohmann::json summary;
  summary["format"] = "respira import-mri summary";
  summary["version"] = 1;
  summary["input"] = a.image;
  summary["frame"] = "RAS";
  summary["frame_note"] =
      "NIfTI world coordinates: +x right, +y anterior, +z superior; apex_height_m is the z (S) coordinate";
  summary["units"] = {{"length", "m"}, {"area", "m^2"}, {"surfaces", "m (both .vtp and .ply)"}};
  if (std::isnan(o.threshold)) {
    summary["mode"] = "labels";
    summary["lung_labels"] = o.lung_labels;
    summary["abdomen_labels"] = o.abdomen_labels;
  } else {
    summary["mode"] = "threshold";
    summary["threshold"] = o.threshold;
    summary["threshold_meaning"] =
        "abdomen = value >= threshold, lung = value < threshold; the dome is the up-facing surface of the "
        "abdomen region with lung still present max_gap_m straight above it";
  }
  summary["shape"] = volume.dims;
  summary["voxel_size_m"] = Vec(volume.voxel_size_m);
  summary["affine_source"] = AffineSourceToString(volume.affine_source);
  std::vector<double> affine;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) affine.push_back(volume.T_ras_from_voxel(r, c));
  summary["affine_ras_m"] = affine;
  summary["frame_interval_s"] = volume.frame_interval_s;
  summary["options"] = {{"max_gap_m", o.max_gap_m},
                        {"min_up_component", o.min_up_component},
                        {"indicator_sigma_m", o.indicator_sigma_m},
                        {"mesh_smoothing_iterations", o.mesh_smoothing_iterations},
                        {"mesh_smoothing_pass_band", o.mesh_smoothing_pass_band},
                        {"target_edge_length_m", o.target_edge_length_m},
                        {"largest_component_only", o.largest_component_only},
                        {"apex_fit_band_m", o.apex_fit_band_m}};
  summary["warnings"] = warnings;
  nlohmann::json list = nlohmann::json::array();
  for (size_t t = 0; t < phases.size(); ++t) {
    const DiaphragmPhase& ph = phases[t];
    const std::string vtp = PhaseName(t, "vtp"), ply = PhaseName(t, "ply");
    WriteMesh(dir + "/" + vtp, ph.surface);
    WriteMesh(dir + "/" + ply, ph.surface);
    list.push_back({{"phase", ph.frame},
                    {"vtp", vtp},
                    {"ply", ply},
                    {"vertices", ph.vertices},
                    {"triangles", ph.triangles},
                    {"area_m2", ph.area_m2},
                    {"apex_ras_m", Vec(ph.apex_ras_m)},
                    {"apex_height_m", ph.apex_height_m},
                    {"apex_from_fit", ph.apex_from_fit},
                    {"highest_vertex_ras_m", Vec(ph.highest_vertex_ras_m)}});
    std::cout << "phase " << t << ": " << ph.triangles << " triangles, area " << ph.area_m2 * 1e4
              << " cm^2, apex height " << ph.apex_height_m * 1e3 << " mm (RAS z) -> " << a.out << "/" << vtp
              << ", " << ply << "\n";
  }
  summary["phases"] = list;
  WriteFileAtomically(dir + "/summary.json", summary.dump(2) + "\n");
  run_dir.Commit();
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
  cmd->callback([&run, args] {
    run = [args] {
      if (args->lung.empty() && std::isnan(args->threshold))
        throw respira::data_io::IoError("import-mri", "options",
                                        "give --label-lung and --label-abdomen, or --threshold");
      return RunImportMri(*args);
    };
  });
}

}  // namespace respira::apps
