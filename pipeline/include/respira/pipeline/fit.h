#pragma once
// `respira fit CONFIG --out DIR`: the fit-to-subject pipeline (issue 11). It
// runs, each as a stage with its own folder under DIR,
//
//   import      the MRI's diaphragm dome per phase (data_io::ImportMri)
//   register    the generic model to the markers (+ the reference phase's dome
//               and the config's surfaces) (registration::RegisterFromFiles)
//   rest_shape  the gravity-loaded rest shape (skipped until issue 12)
//   calibrate   the config's calibration body, "@stage/..." resolved
//   simulate    the fitted scene over the cycle, markers_simulated.csv and the
//               simulated diaphragm at each MRI phase (phase_NN_<region>.ply)
//   report      respira::report::BuildReport (when the report module is built)
//
// and records DIR/fit.json (status, stages, the clock) and DIR/provenance.json
// (config, input SHA-256, version, options, seeds, timings, machine); the
// layout is fixed in docs/FIT_FORMAT.md. Library code never prints: progress
// goes to the callback.
//
// Resume: every stage writes into a staging folder of its own
// (DIR/.staging-<stage>) and renames it into place with its completion record
// DIR/<stage>/.stage.json (inputs_sha256: the stage's inputs and options,
// chained with the earlier stages'). A rerun on the same DIR skips each stage
// whose record says completed with the same hash and reruns from the first
// changed or incomplete one; `restart` starts over. When `stop_requested`
// returns true (SIGINT/SIGTERM in the app) the run stops at the next safe
// point (between stages, or between simulation steps) with fit.json status
// "incomplete", and a rerun resumes. DIR follows data_io::RunDirectory's rules
// (a manifest; a directory holding files respira did not write is refused
// unless `force`) but is not swapped as a whole, since resume needs it in place.
#include <functional>
#include <string>
#include <vector>

#include "respira/pipeline/fit_config.h"

namespace respira::pipeline {

// One progress report (apps turn it into a line of text or of JSON).
struct ProgressEvent {
  std::string event;     // "stage" (started, completed, skipped, failed), "progress", "warning"
  std::string stage;     // "import", "register", ...
  double fraction = -1;  // in [0, 1] for "progress"; -1 if unknown
  std::string message;
};
using ProgressCallback = std::function<void(const ProgressEvent&)>;

struct FitOptions {
  std::string out_dir;                   // DIR
  bool restart = false;                  // rerun every stage
  bool force = false;                    // write into a DIR holding files respira did not write (kept)
  int threads = 1;                       // registration, calibration and simulation threads
  std::function<bool()> stop_requested;  // polled at safe points; true: stop (incomplete)
  std::string program_version;           // provenance; "" = the library's own
  std::string git_commit;                // provenance; "" = "unknown"
  std::string command_line;              // provenance and DIR's manifest

  bool IsValid(std::string* error) const;
};

struct StageResult {
  std::string name;
  std::string status;      // "completed", "failed", "skipped", "incomplete", "not_run"
  bool resumed = false;    // completed by an earlier run with the same inputs: not rerun
  bool poor = false;       // completed, but the fit is poor (accepted) or did not converge
  double wall_time_s = 0;  // of the run that made it (the earlier one when resumed)
  std::string message;
  std::string inputs_sha256;
  std::vector<std::string> warnings;
};

struct FitSummary {
  std::string run_dir;
  std::string status = "failed";  // "completed", "incomplete" (interrupted), "failed"
  std::string message;
  std::vector<StageResult> stages;  // in pipeline order
  double wall_time_s = 0;

  const StageResult* Stage(const std::string& name) const;  // nullptr if absent
  bool completed() const { return status == "completed"; }
  bool poor() const;  // some stage completed with a poor or non-converged fit
  std::string BriefReport() const;
  std::string FullReport() const;  // the one-screen summary (a line per stage)
};

// Runs (or resumes) the pipeline into options.out_dir. Bad input (the config's
// files, a refused DIR) throws data_io::IoError naming the file; a stage that
// fails is recorded (its .stage.json, fit.json "failed") and returned.
FitSummary RunFit(const FitConfig& config, const FitOptions& options, const ProgressCallback& progress = {});

// The names of the stages, in order.
const std::vector<std::string>& FitStageNames();

// SHA-256 of a file's bytes / of a string, as 64 lower-case hex digits
// (OpenSSL EVP). Throws data_io::IoError if the file cannot be read.
std::string Sha256OfFile(const std::string& path);
std::string Sha256OfString(const std::string& bytes);

}  // namespace respira::pipeline
