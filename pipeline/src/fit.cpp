// RunFit: the stages of `respira fit` (fit.h), their completion records and
// the run's fit.json / provenance.json. Layout and keys: docs/FIT_FORMAT.md.
#include "respira/pipeline/fit.h"

#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "respira/calibration/calibration.h"
#include "respira/calibration/config.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/import_mri.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/run_directory.h"
#include "respira/data_io/scene.h"
#include "respira/data_io/simulation_output.h"
#include "respira/phantoms/trunk.h"
#include "respira/registration/placement.h"
#include "respira/registration/register_files.h"
#include "respira/sim/simulator.h"
#include "stage_report.h"

#ifndef RESPIRA_PIPELINE_VERSION
#define RESPIRA_PIPELINE_VERSION "unknown"
#endif

namespace respira::pipeline {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using OJson = nlohmann::ordered_json;
using data_io::IoError;

constexpr const char* kStageRecord = ".stage.json";
constexpr const char* kStagingMarker = ".respira-fit-staging";

std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

Json ReadJsonFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path, "", "cannot open");
  try {
    return Json::parse(in);
  } catch (const Json::exception& e) {
    throw IoError(path, "", std::string("invalid JSON: ") + e.what());
  }
}

// Every regular file under dir, relative, sorted; staging folders left out.
std::vector<std::string> FilesUnder(const fs::path& dir) {
  std::vector<std::string> files;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    const std::string rel = fs::relative(it->path(), dir, ec).generic_string();
    if (rel.rfind(".staging-", 0) == 0) {
      if (it->is_directory()) it.disable_recursion_pending();
      continue;
    }
    if (it->is_regular_file() && rel != data_io::RunDirectory::kManifestName) files.push_back(rel);
  }
  std::sort(files.begin(), files.end());
  return files;
}

struct InputFile {
  std::string path;
  std::string sha256;
  uint64_t size_bytes = 0;
};

// The pipeline's state while it runs.
class Run {
 public:
  Run(const FitConfig& config, const FitOptions& options, const ProgressCallback& progress)
      : c_(config),
        o_(options),
        progress_(progress),
        dir_(fs::absolute(options.out_dir).lexically_normal()) {}

  FitSummary Go();

 private:
  // ---- stages: each writes into `staging` and returns its result (status
  //      "completed", "failed" or "skipped"); throws on bad input.
  StageResult Import(const fs::path& staging);
  StageResult Register(const fs::path& staging);
  StageResult RestShape(const fs::path& staging);
  StageResult Calibrate(const fs::path& staging);
  StageResult Simulate(const fs::path& staging);

  // Runs stage `name` (or skips it when its record matches `hash`).
  bool RunStage(const std::string& name, const std::string& hash, StageResult (Run::*body)(const fs::path&));
  std::string StageHash(const std::string& name, const Json& stage_inputs);
  const InputFile& Hashed(const std::string& path);
  bool StopRequested() const { return o_.stop_requested && o_.stop_requested(); }
  void Emit(const std::string& event, const std::string& stage, const std::string& message,
            double fraction = -1) const {
    if (progress_) progress_({event, stage, fraction, message});
  }
  void WriteRunFiles();
  // DIR's manifest (dir = DIR) or a stage folder's own (so that a stage folder
  // swapped in just before a crash is respira's, not foreign, on the rerun).
  void WriteManifest(const fs::path& dir) const;
  fs::path StageDir(const std::string& name) const { return dir_ / name; }
  std::string GenericScene() const;  // the generic scene's path (a phantom: written by register)
  std::string SubjectScene() const { return (StageDir("register") / "subject" / "scene.json").string(); }
  std::string SimulatedScene() const;

  const FitConfig& c_;
  const FitOptions& o_;
  const ProgressCallback& progress_;
  const fs::path dir_;
  FitSummary summary_;
  bool rerun_from_here_ = false;  // an earlier stage ran: every later one runs too
  std::map<std::string, InputFile> inputs_;
  std::vector<std::string> input_order_;
  std::string previous_hash_;
  std::string started_utc_;
  Json clock_;
  Json stage_extra_ = Json::object();
};

const InputFile& Run::Hashed(const std::string& path) {
  auto it = inputs_.find(path);
  if (it != inputs_.end()) return it->second;
  InputFile f;
  f.path = path;
  f.sha256 = Sha256OfFile(path);
  std::error_code ec;
  f.size_bytes = fs::file_size(path, ec);
  input_order_.push_back(path);
  return inputs_.emplace(path, f).first->second;
}

// Chained: a stage's hash covers the earlier stages' inputs too, so that a
// change upstream reruns everything downstream.
std::string Run::StageHash(const std::string& name, const Json& stage_inputs) {
  const std::string h = Sha256OfString(previous_hash_ + "\n" + name + "\n" + stage_inputs.dump());
  previous_hash_ = h;
  return h;
}

std::string Run::GenericScene() const {
  if (!c_.model.scene.empty()) return c_.model.scene;
  return (StageDir("register") / "generic" / "scene.json").string();
}

std::string Run::SimulatedScene() const {
  const fs::path fitted = StageDir("calibrate") / "fitted_scene.json";
  std::error_code ec;
  return fs::exists(fitted, ec) ? fitted.string() : SubjectScene();
}

bool Run::RunStage(const std::string& name, const std::string& hash,
                   StageResult (Run::*body)(const fs::path&)) {
  const fs::path final_dir = StageDir(name);
  const fs::path record = final_dir / kStageRecord;
  std::error_code ec;
  if (!o_.restart && !rerun_from_here_ && fs::exists(record, ec)) {
    const Json r = ReadJsonFile(record.string());
    const std::string status = r.value("status", "");
    if ((status == "completed" || status == "skipped") && r.value("inputs_sha256", "") == hash) {
      StageResult s;
      s.name = name;
      s.status = status;
      s.resumed = true;
      s.poor = r.value("poor", false);
      s.wall_time_s = r.value("wall_time_s", 0.0);
      s.message = r.value("message", "");
      s.inputs_sha256 = hash;
      for (const auto& w : r.value("warnings", Json::array())) s.warnings.push_back(w.get<std::string>());
      if (r.contains("extra")) stage_extra_[name] = r["extra"];
      summary_.stages.push_back(s);
      Emit("stage", name, "skipped: completed by an earlier run with the same inputs");
      return true;
    }
  }
  rerun_from_here_ = true;
  if (StopRequested()) return false;
  Emit("stage", name, "started");
  const fs::path staging = dir_ / (".staging-" + name);
  fs::remove_all(staging, ec);
  data_io::MakeDirectories(staging.string());
  data_io::WriteFileAtomically((staging / kStagingMarker).string(), std::to_string(::getpid()) + "\n");
  const auto t0 = std::chrono::steady_clock::now();
  StageResult s;
  try {
    s = (this->*body)(staging);
  } catch (...) {
    fs::remove_all(staging, ec);
    throw;
  }
  s.name = name;
  s.wall_time_s = Seconds(t0);
  s.inputs_sha256 = hash;
  if (s.status == "incomplete") {  // interrupted inside the stage: nothing kept
    fs::remove_all(staging, ec);
    summary_.stages.push_back(s);
    Emit("stage", name, "interrupted");
    return false;
  }
  // The completion record is written last, then the folder is swapped in.
  OJson r{{"format", "respira-fit-stage"},
          {"version", 1},
          {"stage", name},
          {"status", s.status},
          {"inputs_sha256", hash},
          {"wall_time_s", s.wall_time_s},
          {"poor", s.poor},
          {"message", s.message},
          {"warnings", s.warnings}};
  if (stage_extra_.contains(name)) r["extra"] = stage_extra_[name];
  fs::remove(staging / kStagingMarker, ec);
  data_io::WriteFileAtomically((staging / kStageRecord).string(), r.dump(2) + "\n");
  if (!fs::exists(staging / data_io::RunDirectory::kManifestName, ec)) WriteManifest(staging);
  fs::remove_all(final_dir, ec);
  fs::rename(staging, final_dir, ec);
  if (ec) throw IoError(final_dir.string(), "", "cannot move the stage's folder into place: " + ec.message());
  summary_.stages.push_back(s);
  for (const auto& w : s.warnings) Emit("warning", name, w);
  Emit("stage", name, s.status + (s.message.empty() ? "" : ": " + s.message));
  return s.status != "failed";
}

StageResult Run::Import(const fs::path& staging) {
  StageResult s;
  if (!c_.mri.IsSet()) {
    s.status = "skipped";
    s.message = "the subject has no MRI";
    return s;
  }
  data_io::ImportMriOptions o;
  o.image = c_.mri.file;
  o.diaphragm.lung_labels = c_.mri.label_lung;
  o.diaphragm.abdomen_labels = c_.mri.label_abdomen;
  if (c_.mri.threshold) o.diaphragm.threshold = *c_.mri.threshold;
  o.command = "respira fit (stage import)";
  o.version = o_.program_version;
  o.progress = [this](const std::string& line) { Emit("progress", "import", line); };
  // ImportMri replaces its folder as a whole: it gets one that does not exist yet.
  const fs::path out = staging / "import";
  const data_io::ImportMriSummary r = data_io::ImportMri(o, out.string());
  for (const auto& e : fs::directory_iterator(out)) fs::rename(e.path(), staging / e.path().filename());
  fs::remove(out);
  s.warnings = r.warnings;
  s.status = "completed";
  s.message = r.BriefReport();
  Json times = Json::array();
  for (const auto& p : r.phases) times.push_back(p.time_s);
  stage_extra_["import"] = {
      {"phases", r.phases.size()}, {"frame_interval_s", r.frame_interval_s}, {"phase_index_times", times}};
  if (c_.mri.reference_phase >= static_cast<int>(r.phases.size()))
    throw IoError(c_.source, "/subject/mri/reference_phase",
                  "reference phase " + std::to_string(c_.mri.reference_phase) + " but " + c_.mri.file +
                      " has " + std::to_string(r.phases.size()) + " phase(s)");
  if (!c_.mri.phase_times_s.empty() && c_.mri.phase_times_s.size() != r.phases.size())
    throw IoError(c_.source, "/subject/mri/phase_times_s",
                  std::to_string(c_.mri.phase_times_s.size()) + " time(s) for the " +
                      std::to_string(r.phases.size()) + " phase(s) of " + c_.mri.file);
  return s;
}

StageResult Run::Register(const fs::path& staging) {
  StageResult s;
  std::string generic = c_.model.scene;
  if (generic.empty()) {
    phantoms::TrunkOptions t;
    t.mean_edge_m = 1e-3 * c_.model.mesh_size_mm;
    if (c_.model.period_s > 0) t.period_s = c_.model.period_s;
    if (c_.model.contraction_s > 0) t.contraction_s = c_.model.contraction_s;
    if (c_.model.relaxation_s > 0) t.relaxation_s = c_.model.relaxation_s;
    if (c_.model.duration_s > 0) t.duration_s = c_.model.duration_s;
    std::string error;
    if (!t.IsValid(&error)) throw IoError(c_.source, "/model/options", error);
    Emit("progress", "register",
         "building the generic trunk (" + std::to_string(c_.model.mesh_size_mm) + " mm)");
    phantoms::WriteTrunkPhantom(t, (staging / "generic").string());
    generic = (staging / "generic" / "scene.json").string();
  }
  registration::RegisterFilesRequest r;
  r.model = generic;
  r.markers = c_.markers.file;
  r.placement = c_.markers.placement;
  r.frame = c_.markers.frame;
  r.track = c_.markers.track;
  r.marker_sigma_mm = c_.registration_marker_sigma_mm;
  r.marker_radius_mm = c_.markers.marker_radius_mm;
  r.threads = std::max(1, o_.threads);
  // The reference phase's dome (import) and the config's surfaces.
  bool any_in_marker_frame = false, any_in_mri_frame = false;
  if (c_.mri.IsSet()) {
    char name[64];
    std::snprintf(name, sizeof name, "diaphragm_phase%02d.ply", c_.mri.reference_phase);
    r.surfaces.push_back({(StageDir("import") / name).string(), "diaphragm"});
    (c_.mri.in_marker_frame ? any_in_marker_frame : any_in_mri_frame) = true;
  }
  for (const auto& f : c_.surfaces) {
    r.surfaces.push_back({f.file, f.region});
    (f.in_marker_frame ? any_in_marker_frame : any_in_mri_frame) = true;
  }
  if (any_in_marker_frame && any_in_mri_frame)
    s.warnings.push_back(
        "surfaces in both frames: all are aligned rigidly first (registration takes one frame setting)");
  r.surfaces_in_marker_frame = any_in_marker_frame && !any_in_mri_frame;
  const registration::RegisterFilesSummary out = registration::RegisterFromFiles(
      r, staging.string(), [this](const std::string& line) { Emit("progress", "register", line); });
  for (const auto& w : out.warnings) s.warnings.push_back(w);
  for (const auto& p : out.subject.problems) s.warnings.push_back("subject scene: " + p);
  s.message = out.BriefReport();
  stage_extra_["register"] = {{"frame", out.frame}, {"frame_time_s", out.frame_time_s}, {"scale", out.scale}};
  if (out.IsSolutionUsable()) {
    s.status = "completed";
  } else if (c_.accept_poor_fit) {
    // Accepted, as `respira register --accept-poor-fit` accepts it (exit 0):
    // a warning, not a poor stage.
    s.status = "completed";
    s.warnings.push_back("the registration is " + out.registration.termination_type + " (" +
                         out.registration.message + "); accepted (registration.accept_poor_fit)");
  } else {
    s.status = "failed";
    s.message = "the registration is " + out.registration.termination_type + " (" + out.registration.message +
                "); set registration.accept_poor_fit to accept it";
  }
  return s;
}

StageResult Run::RestShape(const fs::path&) {
  StageResult s;
  s.status = "skipped";
  s.message = "the gravity-loaded rest shape waits for issue 12 (posture " + c_.rest_shape_posture + ")";
  return s;
}

StageResult Run::Calibrate(const fs::path& staging) {
  StageResult s;
  if (c_.calibration.is_null()) {
    s.status = "skipped";
    s.message = "the configuration has no calibration";
    return s;
  }
  Json body = ResolveCalibrationBody(c_, dir_.string());
  // The scene defaults to the subject scene.
  if (!body.contains("scene")) body["scene"] = SubjectScene();
  if (!body.contains("format")) body["format"] = "respira-calibration";
  if (!body.contains("version")) body["version"] = 1;
  const std::string config_path = (staging / "calibration_config.json").string();
  data_io::WriteFileAtomically(config_path, body.dump(2) + "\n");
  calibration::CalibrationConfig config;
  try {
    config = calibration::LoadCalibrationConfig(config_path);
  } catch (const IoError& e) {
    if (e.file() != config_path) throw;  // a data file: it names itself
    // Name the fit configuration, with the pointer into its calibration body.
    const std::string what = e.what();
    const std::string prefix = e.file() + (e.field().empty() ? "" : ": " + e.field()) + ": ";
    const std::string field = e.field() == "(top level)" ? "" : e.field();
    throw IoError(c_.source, "/calibration" + field,
                  what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what);
  }
  if (o_.threads > 0) config.solver.threads = o_.threads;
  calibration::Calibration fit(config);
  Emit("progress", "calibrate",
       std::to_string(fit.num_parameters()) + " parameter(s), " + std::to_string(fit.num_residuals()) +
           " residual(s), time step " + std::to_string(fit.time_step_s()) + " s");
  const int max_iterations = std::max(1, config.solver.max_iterations);
  const calibration::CalibrationSummary r = fit.Solve([&](const calibration::IterationReport& it) {
    char line[160];
    std::snprintf(line, sizeof line, "iteration %d cost %.6g%s", it.iteration, it.cost,
                  it.successful ? "" : " (rejected)");
    Emit("progress", "calibrate", line,
         std::min(1.0, static_cast<double>(it.iteration + 1) / max_iterations));
  }, [this] { return StopRequested(); });
  if (r.interrupted) {  // nothing kept: a rerun starts this stage over
    s.status = "incomplete";
    s.message = "interrupted";
    return s;
  }
  data_io::WriteFileAtomically((staging / "calibration.json").string(),
                               calibration::CalibrationJson(config, r));
  data_io::WriteFileAtomically((staging / "fitted_scene.json").string(), fit.FittedSceneJson(r.Values(), StageDir("calibrate").string()));
  const bool run_ok = fit.WriteRun(r.Values(), (staging / "run").string());
  s.status = "completed";
  s.message = r.BriefReport();
  if (!r.converged) {
    s.poor = true;
    s.warnings.push_back("the calibration did not converge (" + r.termination_type + "): " + r.message);
  } else if (!r.IsSolutionUsable()) {
    s.poor = true;
    s.warnings.push_back("some parameters are not identifiable from these data (calibrate/calibration.json)");
  }
  if (!run_ok) {
    s.poor = true;
    s.warnings.push_back("the fitted simulation stopped early (calibrate/run/summary.json)");
  }
  Json seeds = {{"bootstrap_seed", config.solver.bootstrap_seed},
                {"bootstrap_resamples", config.solver.bootstrap_resamples}};
  stage_extra_["calibrate"] = {
      {"seeds", seeds}, {"time_step_s", fit.time_step_s()}, {"duration_s", config.duration_s}};
  return s;
}

StageResult Run::Simulate(const fs::path& staging) {
  StageResult s;
  const std::string scene_path = SimulatedScene();
  data_io::Scene scene = data_io::LoadScene(scene_path);
  sim::SimulationOptions options = scene.options;
  if (stage_extra_.contains("calibrate")) {
    options.duration_s = stage_extra_["calibrate"].value("duration_s", options.duration_s);
    options.time_step_s = stage_extra_["calibrate"].value("time_step_s", options.time_step_s);
  }
  if (c_.simulation.duration_s > 0) options.duration_s = c_.simulation.duration_s;
  if (c_.simulation.time_step_s > 0) options.time_step_s = c_.simulation.time_step_s;
  options.threads = std::max(1, o_.threads);
  const int monitor_every = std::max(1, options.monitor_every_n_steps);
  const int frame_every = c_.simulation.frame_every_n_steps;
  options.monitor_every_n_steps = data_io::SimulationOutput::ObserverInterval(monitor_every, frame_every);
  std::string error;
  if (!options.IsValid(&error)) throw IoError(c_.source, "/simulation", error);
  const int64_t total = std::max<int64_t>(1, std::llround(options.duration_s / options.time_step_s));
  sim::Model<double>& model = scene.model;

  // The placed markers, carried by the simulation (subject frame). A map's
  // point_m is in the GENERIC model's frame, so it is resolved there (the
  // triangle and barycentric coordinates) and carried over: the subject scene
  // keeps the generic scene's regions, vertex counts and order, hence its
  // element indices. (Projecting point_m onto the subject's skin would pick
  // the wrong triangle wherever the similarity moved the body.)
  std::vector<registration::MarkerCorrespondence> markers;
  if (c_.markers.placement != "auto") {
    const data_io::Scene generic = data_io::LoadScene(GenericScene());
    if (generic.model.num_elements() != model.num_elements())
      throw IoError(GenericScene(), "", "the subject scene does not have the generic scene's elements");
    markers = registration::ResolvePlacement(registration::ReadPlacementMap(c_.markers.placement), generic.model)
                  .markers;
  }
  // The MRI phases on the simulation clock.
  std::vector<double> phase_times;
  for (const auto& t : clock_.value("phase_times_simulation_s", Json::array()))
    phase_times.push_back(t.get<double>());
  const int diaphragm = model.FindRegion("diaphragm");
  const double offset_s = clock_.value("marker_time_offset_s", 0.0);

  sim::Simulator<double> simulator(&model, options);
  data_io::SimulationOutput output(staging.string(), monitor_every, frame_every);
  std::ostringstream csv;
  csv.precision(17);
  csv << "time_s";
  for (const auto& m : markers) csv << "," << m.label << ".x_m," << m.label << ".y_m," << m.label << ".z_m";
  csv << "\n";
  Json phases = Json::array();
  size_t next_phase = 0;
  int64_t last_row_step = -1;
  bool interrupted = false;
  auto observe = [&](const sim::Simulator<double>& sm) {
    output.Observe(sm);
    const auto& x = sm.model().x;
    if (sm.steps() != last_row_step && (sm.steps() % monitor_every == 0 || sm.steps() >= total)) {
      last_row_step = sm.steps();
      csv << sm.time_s() + offset_s;
      for (const auto& m : markers) {
        const Eigen::Vector3d p = registration::CorrespondencePoint(m, x);
        csv << "," << p.x() << "," << p.y() << "," << p.z();
      }
      csv << "\n";
    }
    // The diaphragm at each MRI phase time: the first observed step at or after it.
    while (diaphragm >= 0 && next_phase < phase_times.size() &&
           sm.time_s() + 0.5 * options.time_step_s >= phase_times[next_phase]) {
      const auto& region = sm.model().regions[static_cast<size_t>(diaphragm)];
      std::map<sim::Index, int> local;
      data_io::Mesh mesh;
      mesh.V.resize(static_cast<Eigen::Index>(region.elements.size()), 3);
      for (size_t i = 0; i < region.elements.size(); ++i) {
        local.emplace(region.elements[i], static_cast<int>(i));
        mesh.V.row(static_cast<Eigen::Index>(i)) = x.col(region.elements[i]).transpose();
      }
      mesh.F.resize(region.triangles.rows(), 3);
      for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
        for (int k = 0; k < 3; ++k) mesh.F(f, k) = local.at(region.triangles(f, k));
      char name[64];
      std::snprintf(name, sizeof name, "phase_%02zu_diaphragm.ply", next_phase);
      data_io::WriteMesh((staging / name).string(), mesh);
      phases.push_back({{"phase", next_phase},
                        {"file", name},
                        {"time_s", phase_times[next_phase]},
                        {"simulated_time_s", sm.time_s()},
                        {"region", "diaphragm"}});
      ++next_phase;
    }
    if (sm.steps() % std::max<int64_t>(1, total / 20) == 0)
      Emit("progress", "simulate", "t = " + std::to_string(sm.time_s()) + " s",
           static_cast<double>(sm.steps()) / total);
    if (StopRequested()) {
      interrupted = true;
      return false;
    }
    return true;
  };
  sim::SimulationSummary r = simulator.Run(observe);  // observed at t = 0 too
  if (interrupted) {
    s.status = "incomplete";
    s.message = "interrupted";
    return s;
  }
  output.Finish(simulator, r, scene_path);
  data_io::WriteFileAtomically((staging / "markers_simulated.csv").string(), csv.str());
  data_io::WriteFileAtomically(
      (staging / "phases.json").string(),
      OJson{{"format", "respira-fit-phases"}, {"version", 1}, {"scene", scene_path}, {"phases", phases}}.dump(
          2) +
          "\n");
  s.message = r.BriefReport();
  for (const auto& w : r.warnings) s.warnings.push_back(w);
  if (next_phase < phase_times.size())
    s.warnings.push_back(std::to_string(phase_times.size() - next_phase) +
                         " MRI phase(s) lie after the simulated duration: no simulated surface for them");
  if (r.IsSolutionUsable()) {
    s.status = "completed";
  } else {
    s.status = "failed";
    s.message = "the fitted simulation stopped early: " + r.message;
  }
  return s;
}

void Run::WriteManifest(const fs::path& dir) const {
  OJson m{{"format", "respira-run-manifest"},
          {"version", 1},
          {"command", o_.command_line.empty() ? std::string("respira fit") : o_.command_line},
          {"respira_version", o_.program_version},
          {"note",
           "files respira wrote in this directory; a later run into it replaces them, and keeps (never "
           "deletes) any file not listed here"},
          {"files", FilesUnder(dir)}};
  data_io::WriteFileAtomically((dir / data_io::RunDirectory::kManifestName).string(), m.dump(2) + "\n");
}

void Run::WriteRunFiles() {
  OJson stages = OJson::array();
  for (const auto& s : summary_.stages)
    stages.push_back({{"name", s.name},
                      {"status", s.status},
                      {"resumed", s.resumed},
                      {"poor", s.poor},
                      {"wall_time_s", s.wall_time_s},
                      {"message", s.message},
                      {"warnings", s.warnings}});
  OJson inputs = {{"markers", c_.markers.file},
                  {"placement", c_.markers.placement},
                  {"mri", c_.mri.file},
                  {"curves", c_.curves},
                  {"model", GenericScene()}};
  OJson fit{{"format", "respira-fit-run"},
            {"version", 1},
            {"subject_id", c_.subject_id},
            {"status", summary_.status},
            {"message", summary_.message},
            {"config", c_.source},
            {"stages", stages},
            {"clock", clock_},
            {"inputs", inputs},
            {"title", c_.report_title}};
  data_io::WriteFileAtomically((dir_ / "fit.json").string(), fit.dump(2) + "\n");

  OJson files = OJson::array();
  for (const auto& p : input_order_) {
    const InputFile& f = inputs_.at(p);
    files.push_back({{"path", f.path}, {"sha256", f.sha256}, {"size_bytes", f.size_bytes}});
  }
  struct utsname u {};
  ::uname(&u);
  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  OJson seeds = {{"registration", 0}};
  if (stage_extra_.contains("calibrate")) seeds["calibration"] = stage_extra_["calibrate"]["seeds"];
  OJson prov{
      {"format", "respira-fit-provenance"},
      {"version", 1},
      {"config_file", c_.source},
      {"config", c_.json},
      {"inputs", files},
      {"program", {{"name", "respira"}, {"version", o_.program_version}, {"git_commit", o_.git_commit}}},
      {"command_line", o_.command_line},
      {"options", {{"restart", o_.restart}, {"force", o_.force}, {"threads", o_.threads}}},
      {"seeds", seeds},
      {"stages", stages},
      {"machine",
       {{"hostname", host},
        {"cores", std::thread::hardware_concurrency()},
        {"os", std::string(u.sysname) + " " + u.release + " " + u.machine}}},
      {"started_utc", started_utc_},
      {"finished_utc", summary_.status == "incomplete" ? "" : UtcNow()},
      {"wall_time_s", summary_.wall_time_s}};
  data_io::WriteFileAtomically((dir_ / "provenance.json").string(), prov.dump(2) + "\n");
  WriteManifest(dir_);
}

FitSummary Run::Go() {
  const auto t0 = std::chrono::steady_clock::now();
  started_utc_ = UtcNow();
  summary_.run_dir = dir_.string();
  summary_.status = "incomplete";
  std::error_code ec;
  // Staging folders of an earlier, crashed run (ours by their marker).
  if (fs::is_directory(dir_, ec))
    for (const auto& e : fs::directory_iterator(dir_, ec))
      if (e.is_directory() && e.path().filename().string().rfind(".staging-", 0) == 0 &&
          fs::exists(e.path() / kStagingMarker))
        fs::remove_all(e.path(), ec);
  data_io::RunDirectory::Check(dir_.string(), o_.force);
  data_io::MakeDirectories(dir_.string());
  if (o_.restart)
    for (const std::string& name : FitStageNames()) fs::remove_all(StageDir(name), ec);

  // Every input's hash first: provenance, and the stages' hashes below.
  for (const std::string& f : c_.InputFiles()) Hashed(f);
  auto hash_of = [&](const std::string& path) {
    return path.empty() || path == "auto" ? path : Hashed(path).sha256;
  };
  const Json model =
      c_.model.scene.empty()
          ? Json{{"phantom", c_.model.phantom},           {"mesh_size_mm", c_.model.mesh_size_mm},
                 {"period_s", c_.model.period_s},         {"contraction_s", c_.model.contraction_s},
                 {"relaxation_s", c_.model.relaxation_s}, {"duration_s", c_.model.duration_s}}
          : Json{{"scene", hash_of(c_.model.scene)}};
  Json surfaces = Json::array();
  for (const auto& f : c_.surfaces) surfaces.push_back({hash_of(f.file), f.region, f.in_marker_frame});
  Json calibration_files = Json::array();
  for (const std::string& f : c_.InputFiles()) calibration_files.push_back(hash_of(f));

  const std::string import_hash =
      StageHash("import", {{"mri", hash_of(c_.mri.file)},
                           {"lung", c_.mri.label_lung},
                           {"abdomen", c_.mri.label_abdomen},
                           {"threshold", c_.mri.threshold ? Json(*c_.mri.threshold) : Json()},
                           {"version", o_.program_version}});
  const std::string register_hash = StageHash("register", {{"model", model},
                                                           {"markers", hash_of(c_.markers.file)},
                                                           {"placement", hash_of(c_.markers.placement)},
                                                           {"frame", c_.markers.frame},
                                                           {"sigma_mm", c_.registration_marker_sigma_mm},
                                                           {"radius_mm", c_.markers.marker_radius_mm},
                                                           {"track", c_.markers.track},
                                                           {"reference_phase", c_.mri.reference_phase},
                                                           {"mri_frame_markers", c_.mri.in_marker_frame},
                                                           {"surfaces", surfaces},
                                                           {"accept_poor_fit", c_.accept_poor_fit}});
  const std::string rest_hash = StageHash("rest_shape", {{"posture", c_.rest_shape_posture}});
  const std::string calibrate_hash = StageHash(
      "calibrate", {{"body", c_.calibration}, {"files", calibration_files}, {"threads", o_.threads}});
  const std::string simulate_hash =
      StageHash("simulate", {{"duration_s", c_.simulation.duration_s},
                             {"time_step_s", c_.simulation.time_step_s},
                             {"frame_every_n_steps", c_.simulation.frame_every_n_steps},
                             {"phase_times_s", c_.mri.phase_times_s}});
  const std::string report_hash = StageHash("report", {{"title", c_.report_title}});

  auto finish = [&](const std::string& status, const std::string& message) {
    summary_.status = status;
    summary_.message = message;
    summary_.wall_time_s = Seconds(t0);
    WriteRunFiles();
    return summary_;
  };
  auto stopped = [&](const std::string& stage) {
    const bool failed = !summary_.stages.empty() && summary_.stages.back().status == "failed";
    if (failed) return finish("failed", "stage " + stage + " failed: " + summary_.stages.back().message);
    return finish("incomplete", "interrupted before stage " + stage + " completed; a rerun resumes");
  };
  WriteRunFiles();
  if (!RunStage("import", import_hash, &Run::Import)) return stopped("import");
  WriteRunFiles();
  if (!RunStage("register", register_hash, &Run::Register)) return stopped("register");
  // The clock, from the import and the registration's reference frame.
  {
    const Json imp = stage_extra_.value("import", Json::object());
    const Json reg = stage_extra_.value("register", Json::object());
    std::vector<double> times = c_.mri.phase_times_s;
    std::string method = "acquisition_time", source = "/subject/mri/phase_times_s";
    const size_t phases = imp.value("phases", size_t(0));
    if (times.empty() && phases > 0) {
      const double interval = imp.value("frame_interval_s", 0.0);
      if (interval > 0) {
        source = "the image's frame interval (pixdim[4])";
        for (size_t k = 0; k < phases; ++k) times.push_back(interval * static_cast<double>(k));
      } else {
        // By breathing phase: the phases spread evenly over one breath from
        // end-expiration (the reference phase, the simulation's start).
        method = "breathing_phase";
        const double period = c_.model.period_s > 0          ? c_.model.period_s
                              : c_.simulation.duration_s > 0 ? c_.simulation.duration_s
                                                             : 4.0;
        source = "phases evenly over one breath of " + std::to_string(period) + " s from end-expiration";
        for (size_t k = 0; k < phases; ++k)
          times.push_back(
              period *
              static_cast<double>((k + phases - static_cast<size_t>(c_.mri.reference_phase)) % phases) /
              static_cast<double>(phases));
      }
    }
    const double t_ref = times.empty() ? 0.0 : times[static_cast<size_t>(c_.mri.reference_phase)];
    Json sim_times = Json::array();
    for (double t : times) sim_times.push_back(t - t_ref);
    clock_ = {
        {"method", phases > 0 ? method : "none"},
        {"source", phases > 0 ? source : "the subject has no MRI"},
        {"phase_times_s", times},
        {"reference_phase", c_.mri.reference_phase},
        {"phase_times_simulation_s", sim_times},
        {"reference_frame", reg.value("frame", 0)},
        {"marker_time_offset_s", reg.value("frame_time_s", 0.0)},
        {"note",
         "simulation time 0 = the reference phase = the markers' reference frame; marker file time = "
         "simulation time + marker_time_offset_s (markers_simulated.csv is on the marker file's clock)"}};
  }
  WriteRunFiles();
  if (!RunStage("rest_shape", rest_hash, &Run::RestShape)) return stopped("rest_shape");
  WriteRunFiles();
  if (!RunStage("calibrate", calibrate_hash, &Run::Calibrate)) return stopped("calibrate");
  WriteRunFiles();
  if (!RunStage("simulate", simulate_hash, &Run::Simulate)) return stopped("simulate");
  summary_.wall_time_s = Seconds(t0);
  WriteRunFiles();
  if (!RunReportStage(
          dir_.string(), c_.report_title, report_hash, o_.restart || rerun_from_here_, &summary_,
          [this](const std::string& event, const std::string& message) { Emit(event, "report", message); },
          [this] { return StopRequested(); }))
    return stopped("report");
  return finish("completed", "");
}

}  // namespace

const std::vector<std::string>& FitStageNames() {
  static const std::vector<std::string> names{"import",    "register", "rest_shape",
                                              "calibrate", "simulate", "report"};
  return names;
}

bool FitOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (out_dir.empty()) return fail("out_dir: no output directory");
  if (threads < 1 || threads > 1024) return fail("threads: expected 1..1024");
  return true;
}

const StageResult* FitSummary::Stage(const std::string& name) const {
  for (const auto& s : stages)
    if (s.name == name) return &s;
  return nullptr;
}

bool FitSummary::poor() const {
  for (const auto& s : stages)
    if (s.poor) return true;
  return false;
}

std::string FitSummary::BriefReport() const {
  std::ostringstream s;
  s << "fit " << status;
  int resumed = 0;
  for (const auto& st : stages) resumed += st.resumed;
  s << ", " << stages.size() << " stage(s) (" << resumed << " resumed), " << wall_time_s << " s";
  if (!message.empty()) s << ": " << message;
  return s.str();
}

std::string FitSummary::FullReport() const {
  std::ostringstream s;
  for (const auto& st : stages) {
    char line[128];
    std::snprintf(line, sizeof line, "  %-11s %-10s %8.2f s%s%s", st.name.c_str(), st.status.c_str(),
                  st.wall_time_s, st.resumed ? "  (resumed)" : "", st.poor ? "  (poor)" : "");
    s << line << (st.message.empty() ? "" : "  " + st.message) << "\n";
    for (const auto& w : st.warnings) s << "      warning: " << w << "\n";
  }
  s << BriefReport() << "\n"
    << "outputs in " << run_dir
    << ": fit.json, provenance.json, import/, register/, calibrate/, simulate/, report/\n";
  return s.str();
}

FitSummary RunFit(const FitConfig& config, const FitOptions& options_in, const ProgressCallback& progress) {
  FitOptions options = options_in;
  if (options.program_version.empty()) options.program_version = RESPIRA_PIPELINE_VERSION;
  if (options.git_commit.empty()) options.git_commit = "unknown";
  std::string error;
  if (!options.IsValid(&error)) throw IoError("fit", "options", error);
  Run run(config, options, progress);
  return run.Go();
}

}  // namespace respira::pipeline
