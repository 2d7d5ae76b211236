// CollectReportData: the run directory's files -> ReportData.
//
// Files read (all optional; a missing one is a warning, a malformed one an
// IoError naming the file and JSON pointer / column):
//   fit.json                  subject, status, stages, clock, inputs (markers, placement, curves), truth
//   provenance.json           program, machine, inputs with SHA-256, times
//   <stage>/.stage.json       each stage's warnings
//   register/registration.json  generic (stage "similarity") and registered (final stage) errors,
//                             per marker (measured, model, region), surfaces (alignment, Hausdorff)
//   register/tracking.csv     registered marker RMS over time (tracked runs)
//   import/diaphragm_phaseNN.ply   measured dome per MRI phase (MRI frame, m)
//   simulate/phase_NN_diaphragm.ply the simulated dome at each phase (subject frame, m)
//   simulate/markers_simulated.csv  the placed markers carried by the simulation (marker file clock)
//   simulate/monitors.csv     the simulated volume and pressure
//   calibrate/calibration.json  the parameter table
//   the marker file and the curve file named by fit.json's inputs
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <set>

#include "report_data.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/curve.h"
#include "respira/data_io/markers.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/scene.h"
#include "respira/registration/placement.h"
#include "respira/data_io/json_node.h"

namespace respira::report {

namespace fs = std::filesystem;
using data_io::strict_json::Json;
using data_io::strict_json::Node;

namespace {

constexpr size_t kMaxJsonBytes = size_t(256) << 20;

std::optional<Json> ReadJsonIfPresent(const std::string& path) {
  if (!fs::exists(path)) return std::nullopt;
  return data_io::strict_json::ParseJson(data_io::ReadFileToString(path, kMaxJsonBytes), path);
}

// A number that may be absent or null (NaN then): the writers print
// non-finite values as null.
double OptionalNumber(const Node& n, const std::string& key) {
  if (!n.Has(key) || n.Child(key).json().is_null()) return kNaN;
  return n.Child(key).Number();
}

std::string OptionalString(const Node& n, const std::string& key) {
  if (!n.Has(key) || n.Child(key).json().is_null()) return "";
  return n.Child(key).String();
}

ErrorStats StatsFromJson(const Node& n) {
  ErrorStats s;
  n.ExpectObject();
  s.count = n.Has("count") ? static_cast<int>(n.Child("count").Integer(0, 1 << 30)) : 1;
  s.mean_m = OptionalNumber(n, "mean_m");
  s.rms_m = OptionalNumber(n, "rms_m");
  s.max_m = OptionalNumber(n, "max_m");
  s.p95_m = OptionalNumber(n, "p95_m");
  if (s.count == 0 || !std::isfinite(s.mean_m)) s = ErrorStats{};
  return s;
}

Eigen::Matrix4d Matrix4FromJson(const Node& n) {
  Eigen::Matrix4d m;
  if (n.ArraySize() != 4)
    throw data_io::IoError(n.file(), n.where(), "expected a 4x4 matrix (4 rows of 4 numbers)");
  for (int r = 0; r < 4; ++r) {
    const Node row = n.At(static_cast<size_t>(r));
    if (row.ArraySize() != 4) throw data_io::IoError(n.file(), row.where(), "expected a row of 4 numbers");
    for (int c = 0; c < 4; ++c) m(r, c) = row.At(static_cast<size_t>(c)).Number();
  }
  return m;
}

Eigen::Vector3d Vector3OrNaN(const Node& n, const std::string& key) {
  if (!n.Has(key) || n.Child(key).json().is_null()) return Eigen::Vector3d::Constant(kNaN);
  return n.Child(key).Vector3();
}

std::string PhaseFile(const char* pattern, int phase) {
  char name[96];
  std::snprintf(name, sizeof name, pattern, phase);
  return name;
}

// Absolute, or relative to the run directory.
std::string Resolve(const std::string& run_dir, const std::string& path) {
  if (path.empty() || fs::path(path).is_absolute()) return path;
  return (fs::path(run_dir) / path).string();
}

class Collector {
 public:
  Collector(const std::string& run_dir, const ReportOptions& options) : dir_(run_dir), options_(options) {
    d_.run_dir = run_dir;
    d_.title = options.title;
    d_.status = "unknown";
  }

  ReportData Run() {
    ReadFit();
    ReadProvenance();
    ReadStageRecords();
    ReadRegistration();
    ComputeGenericPerMarker();
    ReadCalibratedMarkers();
    ReadSurfaces();
    ReadRegisteredSubject();
    ReadLoop();
    ReadParameters();
    AssembleStateErrors();
    if (d_.title.empty())
      d_.title = "respira fit report" + (d_.subject_id.empty() ? std::string() : ": " + d_.subject_id);
    return std::move(d_);
  }

 private:
  std::string Path(const std::string& rel) const { return (fs::path(dir_) / rel).string(); }
  // Each warning once (fit.json's stages, the .stage.json records and
  // registration.json may repeat one another).
  void Warn(const std::string& w) {
    if (std::find(d_.warnings.begin(), d_.warnings.end(), w) == d_.warnings.end()) d_.warnings.push_back(w);
  }

  void ReadFit() {
    const std::string path = Path("fit.json");
    const auto j = ReadJsonIfPresent(path);
    if (!j) {
      Warn(path + ": missing (not a fit run directory?)");
      return;
    }
    const Node root(*j, "", &path);
    root.ExpectObject();
    d_.subject_id = OptionalString(root, "subject_id");
    if (root.Has("status")) d_.status = root.Child("status").String();
    if (d_.title.empty()) d_.title = OptionalString(root, "title");
    if (auto stages = root.Optional("stages")) {
      for (size_t i = 0; i < stages->ArraySize(); ++i) {
        const Node s = stages->At(i);
        StageRecord r;
        r.name = s.Required("name").String();
        r.status = s.Required("status").String();
        r.wall_time_s = OptionalNumber(s, "wall_time_s");
        r.message = OptionalString(s, "message");
        // The report stage's warnings are this report's own (of an earlier build).
        if (auto w = s.Optional("warnings"); w && r.name != "report")
          for (size_t k = 0; k < w->ArraySize(); ++k) Warn(r.name + ": " + w->At(k).String());
        d_.stages.push_back(r);
      }
      // `respira fit` builds the report as its last stage, while fit.json
      // still says "incomplete": every stage before the report done means
      // the fit is complete but for this report.
      bool all_before_report_done = d_.status == "incomplete" && !d_.stages.empty();
      for (const StageRecord& r : d_.stages)
        if (r.name != "report" && r.status != "completed" && r.status != "skipped" && r.status != "resumed")
          all_before_report_done = false;
      if (all_before_report_done && d_.stages.size() >= 5) d_.status = "completed";
    }
    if (auto clock = root.Optional("clock")) {
      d_.clock_method = OptionalString(*clock, "method");
      d_.marker_time_offset_s = std::isfinite(OptionalNumber(*clock, "marker_time_offset_s"))
                                    ? OptionalNumber(*clock, "marker_time_offset_s")
                                    : 0.0;
      if (clock->Has("reference_phase"))
        d_.reference_phase = static_cast<int>(clock->Child("reference_phase").Integer(0, 99));
      const char* key = clock->Has("phase_times_simulation_s") ? "phase_times_simulation_s" : "phase_times_s";
      if (auto t = clock->Optional(key))
        for (size_t k = 0; k < t->ArraySize(); ++k) d_.phase_times_s.push_back(t->At(k).Number());
    }
    if (auto inputs = root.Optional("inputs")) {
      markers_file_ = Resolve(dir_, OptionalString(*inputs, "markers"));
      placement_file_ = Resolve(dir_, OptionalString(*inputs, "placement"));
      if (auto curves = inputs->Optional("curves")) {
        for (size_t k = 0; k < curves->ArraySize(); ++k) {
          const Node c = curves->At(k);
          curve_files_.push_back(Resolve(dir_, c.is_string() ? c.String() : c.Required("file").String()));
        }
      }
    }
    // The truth (demo runs only): {"parameters": [{"name", "truth"}]} or {name: value}.
    if (auto truth = root.Optional("truth")) {
      if (truth->Has("parameters")) {
        const Node p = truth->Child("parameters");
        for (size_t k = 0; k < p.ArraySize(); ++k)
          truth_[p.At(k).Required("name").String()] = p.At(k).Required("truth").Number();
      } else {
        for (auto it = truth->json().begin(); it != truth->json().end(); ++it)
          if (it.value().is_number()) truth_[it.key()] = it.value().get<double>();
      }
    }
  }

  void ReadProvenance() {
    const std::string path = Path("provenance.json");
    const auto j = ReadJsonIfPresent(path);
    if (!j) {
      Warn(path + ": missing (no provenance to show)");
      return;
    }
    const Node root(*j, "", &path);
    root.ExpectObject();
    // Scalars and small objects, flattened one level ("program.git_commit").
    for (auto it = j->begin(); it != j->end(); ++it) {
      if (it.key() == "config" || it.key() == "inputs" || it.key() == "stages") continue;
      if (it.value().is_object()) {
        for (auto jt = it.value().begin(); jt != it.value().end(); ++jt)
          d_.provenance.emplace_back(it.key() + "." + jt.key(), jt.value().is_string()
                                                                    ? jt.value().get<std::string>()
                                                                    : jt.value().dump());
      } else {
        d_.provenance.emplace_back(
            it.key(), it.value().is_string() ? it.value().get<std::string>() : it.value().dump());
      }
    }
    if (auto inputs = root.Optional("inputs")) {
      for (size_t k = 0; k < inputs->ArraySize(); ++k) {
        const Node in = inputs->At(k);
        ReportData::Input r;
        r.path = in.Required("path").String();
        r.sha256 = OptionalString(in, "sha256");
        r.size_bytes = OptionalNumber(in, "size_bytes");
        d_.inputs.push_back(r);
      }
    }
    if (d_.stages.empty() && root.Has("stages")) {
      const Node stages = root.Child("stages");
      for (size_t i = 0; i < stages.ArraySize(); ++i) {
        const Node s = stages.At(i);
        d_.stages.push_back({s.Required("name").String(), OptionalString(s, "status"),
                             OptionalNumber(s, "wall_time_s"), OptionalString(s, "message")});
      }
    }
  }

  void ReadStageRecords() {
    for (const char* stage : {"import", "register", "rest_shape", "calibrate", "simulate"}) {
      const std::string path = Path(std::string(stage) + "/.stage.json");
      const auto j = ReadJsonIfPresent(path);
      if (!j) continue;
      const Node root(*j, "", &path);
      root.ExpectObject();
      const bool listed = std::any_of(d_.stages.begin(), d_.stages.end(),
                                      [&](const StageRecord& s) { return s.name == stage; });
      if (!listed)
        d_.stages.push_back({stage, OptionalString(root, "status"), OptionalNumber(root, "wall_time_s"),
                             OptionalString(root, "message")});
      if (auto w = root.Optional("warnings"))
        for (size_t k = 0; k < w->ArraySize(); ++k) Warn(std::string(stage) + ": " + w->At(k).String());
    }
  }

  void ReadRegistration() {
    const std::string path = Path("register/registration.json");
    const auto j = ReadJsonIfPresent(path);
    if (!j) {
      Warn(path + ": missing (no generic / registered errors)");
      return;
    }
    const Node root(*j, "", &path);
    root.ExpectObject();
    if (auto w = root.Optional("warnings"))
      for (size_t k = 0; k < w->ArraySize(); ++k) Warn("register: " + w->At(k).String());
    if (auto st = root.Optional("stages")) {
      std::optional<Node> final_stage;
      for (size_t i = 0; i < st->ArraySize(); ++i) {
        const Node s = st->At(i);
        const std::string name = s.Required("name").String();
        const std::string term = OptionalString(s, "termination_type");
        if (name == "similarity") {
          generic_markers_ = StatsFromJson(s.Required("markers"));
          ReadNamedStats(s, "per_region", &generic_regions_);
          ReadNamedStats(s, "per_surface", &generic_surfaces_);
        }
        if (name != "tracking" && term != "skipped") final_stage = s;
      }
      // registration.json's final stage: its top-level markers / per_region
      // (below) are that stage's, per marker too.
      if (!final_stage) Warn(path + ": no completed registration stage");
    }
    if (auto markers = root.Optional("markers"))
      if (markers->Has("inliers")) registered_markers_ = StatsFromJson(markers->Child("inliers"));
    ReadNamedStats(root, "per_region", &registered_regions_);
    if (auto markers = root.Optional("markers")) {
      if (auto each = markers->Optional("each")) {
        for (size_t k = 0; k < each->ArraySize(); ++k) {
          const Node m = each->At(k);
          MarkerRow row;
          row.label = m.Required("label").String();
          row.region = OptionalString(m, "region");
          const bool outlier = m.Has("outlier") && m.Child("outlier").Bool();
          const double dist = OptionalNumber(m, "distance_m");
          if (!outlier && std::isfinite(dist)) row.errors.registered = ComputeErrorStats({dist});
          row.measured_m = Vector3OrNaN(m, "measured_m");
          row.model_m = Vector3OrNaN(m, "model_m");
          d_.per_marker.push_back(row);
        }
      }
    }
    if (auto surfaces = root.Optional("surfaces")) {
      bool have_surface = false;
      for (size_t k = 0; k < surfaces->ArraySize(); ++k) {
        const Node s = surfaces->At(k);
        // The first surface of region "diaphragm", else the first surface.
        const bool diaphragm = OptionalString(s, "region") == "diaphragm";
        if (have_surface && (surface_is_diaphragm_ || !diaphragm)) continue;
        have_surface = true;
        surface_name_ = OptionalString(s, "name");
        surface_is_diaphragm_ = diaphragm;
        surface_alignment_ =
            s.Has("alignment") ? Matrix4FromJson(s.Child("alignment")) : Eigen::Matrix4d::Identity();
        registered_surface_ =
            s.Has("measured_to_model") ? StatsFromJson(s.Child("measured_to_model")) : ErrorStats{};
        registered_hausdorff_m_ = OptionalNumber(s, "hausdorff_m");
      }
    }
    if (auto inputs = root.Optional("inputs")) generic_scene_ = OptionalString(*inputs, "model");
    if (auto sim = root.Optional("similarity"))
      if (sim->Has("matrix")) similarity_ = Matrix4FromJson(sim->Child("matrix"));
    ReadTracking();
  }

  // Per-marker errors of the generic model under the registration's
  // similarity (registration.json keeps per-marker points for the final stage
  // only): each placed point on the generic scene at rest, carried by the
  // similarity, against the marker measured in the reference frame. Outliers
  // (no registered error) are left out, as in the stage's statistics.
  void ComputeGenericPerMarker() {
    if (d_.per_marker.empty() || generic_scene_.empty() || placement_file_.empty()) return;
    if (!fs::exists(generic_scene_) || !fs::exists(placement_file_) || placement_file_ == dir_ + "/auto") {
      Warn("generic per-marker errors: the generic scene or the placement map is not readable");
      return;
    }
    const data_io::Scene generic = data_io::LoadScene(generic_scene_);
    const registration::Placement placement =
        registration::ResolvePlacement(registration::ReadPlacementMap(placement_file_), generic.model);
    std::map<std::string, Eigen::Vector3d> point;
    for (const registration::MarkerCorrespondence& c : placement.markers) {
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) p += c.barycentric(k) * generic.model.x.col(c.corners[static_cast<size_t>(k)]);
      point[c.label] = (similarity_ * p.homogeneous()).head<3>();
    }
    for (MarkerRow& row : d_.per_marker) {
      if (!point.count(row.label) || !row.measured_m.allFinite() || row.errors.registered.count == 0) continue;
      row.errors.generic = ComputeErrorStats({(row.measured_m - point[row.label]).norm()});
    }
  }

  void ReadNamedStats(const Node& stage, const char* key, std::map<std::string, ErrorStats>* out) {
    auto list = stage.Optional(key);
    if (!list) return;
    if (list->is_object()) {
      for (auto it = list->json().begin(); it != list->json().end(); ++it)
        (*out)[it.key()] = StatsFromJson(list->Child(it.key()));
      return;
    }
    for (size_t k = 0; k < list->ArraySize(); ++k) {
      const Node e = list->At(k);
      (*out)[e.Required("name").String()] = StatsFromJson(e.Has("stats") ? e.Child("stats") : e);
    }
  }

  void ReadTracking() {
    const std::string path = Path("register/tracking.csv");
    if (!fs::exists(path)) return;
    const data_io::Curve c = data_io::ReadCurveCsv(path);
    const int t = c.Column("time_s"), rms = c.Column("marker_rms_m");
    if (t < 0 || rms < 0) {
      Warn(path + ": no time_s / marker_rms_m column (registered error over time not shown)");
      return;
    }
    for (int i = 0; i < c.rows(); ++i) {
      d_.series.registered_rms_time_s.push_back(c.values(i, t));
      d_.series.registered_rms_m.push_back(c.values(i, rms));
    }
  }

  void ReadCalibratedMarkers() {
    const std::string sim_path = Path("simulate/markers_simulated.csv");
    if (!fs::exists(sim_path)) {
      Warn(sim_path + ": missing (no calibrated marker errors)");
      return;
    }
    if (markers_file_.empty() || !fs::exists(markers_file_)) {
      Warn(Path("fit.json") + ": /inputs/markers: marker file '" + markers_file_ +
           "' not found (no calibrated marker errors)");
      return;
    }
    const data_io::Curve sim = data_io::ReadCurveCsv(sim_path);
    const int tc = sim.Column("time_s");
    if (tc < 0) throw data_io::IoError(sim_path, "time_s", "missing column");
    std::vector<double> st(static_cast<size_t>(sim.rows()));
    for (int i = 0; i < sim.rows(); ++i) st[static_cast<size_t>(i)] = sim.values(i, tc);
    if (!std::is_sorted(st.begin(), st.end())) throw data_io::IoError(sim_path, "time_s", "not ascending");
    std::vector<std::string> warnings;
    const data_io::MarkerTrajectories measured = data_io::ReadMarkers(markers_file_, &warnings);
    for (const auto& w : warnings) Warn(markers_file_ + ": " + w);

    // Labels simulated: "<label>.x_m" columns.
    MarkerSeries& s = d_.series;
    std::vector<std::array<int, 3>> cols;
    std::vector<int> points;
    for (size_t c = 0; c < sim.names.size(); ++c) {
      const std::string& n = sim.names[c];
      if (n.size() < 3 || n.compare(n.size() - 2, 2, ".x") != 0) continue;
      const std::string label = n.substr(0, n.size() - 2);
      const int y = sim.Column(label + ".y"), z = sim.Column(label + ".z");
      const int p = measured.PointIndex(label);
      if (y < 0 || z < 0) throw data_io::IoError(sim_path, label + ".y_m", "missing column (x given)");
      if (p < 0) {
        Warn(markers_file_ + ": no marker '" + label + "' (simulated, not measured)");
        continue;
      }
      s.labels.push_back(label);
      cols.push_back({static_cast<int>(c), y, z});
      points.push_back(p);
    }
    s.time_s.clear();
    for (int f = 0; f < measured.frames(); ++f) {
      const double t = measured.TimeS(f);
      if (t < st.front() - 1e-9 || t > st.back() + 1e-9) continue;
      s.time_s.push_back(t);
    }
    s.error_m = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(s.time_s.size()),
                                          static_cast<Eigen::Index>(s.labels.size()), kNaN);
    std::vector<std::vector<double>> column(3);
    for (size_t m = 0; m < s.labels.size(); ++m) {
      for (int a = 0; a < 3; ++a) {
        column[static_cast<size_t>(a)].resize(st.size());
        for (int i = 0; i < sim.rows(); ++i)
          column[static_cast<size_t>(a)][static_cast<size_t>(i)] = sim.values(i, cols[m][a]);
      }
      Eigen::Index row = 0;
      for (int f = 0; f < measured.frames(); ++f) {
        const double t = measured.TimeS(f);
        if (t < st.front() - 1e-9 || t > st.back() + 1e-9) continue;
        const Eigen::Vector3d q = measured.Position(f, points[m]);
        Eigen::Vector3d p;
        for (int a = 0; a < 3; ++a) p[a] = Interpolate(st, column[static_cast<size_t>(a)], t);
        if (q.allFinite() && p.allFinite()) s.error_m(row, static_cast<Eigen::Index>(m)) = (p - q).norm();
        ++row;
      }
    }
    if (s.time_s.empty()) Warn(sim_path + ": no marker frame falls within the simulated times");
  }

  void ReadSurfaces() {
    const int ref_phase = d_.reference_phase;
    // Generic and registered: at the registered (reference) phase.
    const double ref_time = static_cast<size_t>(ref_phase) < d_.phase_times_s.size()
                                ? d_.phase_times_s[static_cast<size_t>(ref_phase)]
                                : 0.0;
    if (!surface_name_.empty() && generic_surfaces_.count(surface_name_))
      d_.surfaces.push_back({ref_phase, ref_time, "generic", generic_surfaces_[surface_name_], kNaN});
    if (registered_surface_.available())
      d_.surfaces.push_back(
          {ref_phase, ref_time, "registered", registered_surface_, registered_hausdorff_m_});
    // Calibrated: every phase with both a measured and a simulated dome.
    int missing = 0;
    for (int phase = 0; phase < 100; ++phase) {
      const std::string measured_path = Path("import/" + PhaseFile("diaphragm_phase%02d.ply", phase));
      const std::string sim_path = Path("simulate/" + PhaseFile("phase_%02d_diaphragm.ply", phase));
      if (!fs::exists(measured_path)) break;
      if (!fs::exists(sim_path)) {
        ++missing;
        continue;
      }
      PhaseSurface ps;
      ps.phase = phase;
      ps.time_s = static_cast<size_t>(phase) < d_.phase_times_s.size()
                      ? d_.phase_times_s[static_cast<size_t>(phase)]
                      : kNaN;
      ps.measured = data_io::ReadMesh(measured_path).InMetres();
      ps.simulated = data_io::ReadMesh(sim_path).InMetres();
      // The MRI frame -> the subject frame: the registration's alignment of the dome.
      const Eigen::Matrix3d A = surface_alignment_.topLeftCorner<3, 3>();
      const Eigen::RowVector3d b = surface_alignment_.topRightCorner<3, 1>().transpose();
      ps.measured.V = (ps.measured.V * A.transpose()).rowwise() + b;
      const SurfaceComparison c = CompareSurfaces(ps.measured, ps.simulated);
      ps.distance_m = c.measured_to_model_m;
      ps.simulated_distance_m = c.model_to_measured_m;
      d_.surfaces.push_back({phase, ps.time_s, "calibrated", c.stats, c.hausdorff_m});
      d_.phase_surfaces.push_back(std::move(ps));
    }
    if (d_.phase_surfaces.empty())
      Warn(Path("simulate") +
           ": no phase_NN_diaphragm.ply with a matching import/diaphragm_phaseNN.ply "
           "(no calibrated surface distances)");
    else if (missing > 0)
      Warn(Path("simulate") + ": " + std::to_string(missing) + " MRI phase(s) without a simulated diaphragm");
  }

  // The registered subject's diaphragm (register/subject/scene.json's region
  // "diaphragm") against the measured dome of the reference phase.
  void ReadRegisteredSubject() {
    const std::string path = Path("register/subject/scene.json");
    const auto j = ReadJsonIfPresent(path);
    if (!j) return;
    const Node root(*j, "", &path);
    auto regions = root.Optional("regions");
    if (!regions) return;
    for (size_t k = 0; k < regions->ArraySize(); ++k) {
      const Node r = regions->At(k);
      if (OptionalString(r, "name") != "diaphragm" || !r.Has("mesh")) continue;
      const Node mesh = r.Child("mesh");
      if (!mesh.Has("file")) return;
      const std::string file = (fs::path(path).parent_path() / mesh.Child("file").String()).string();
      const std::string units = OptionalString(mesh, "units");
      d_.registered_diaphragm = data_io::ReadMesh(file, units == "mm" ? data_io::LengthUnit::kMillimetre
                                                                      : data_io::LengthUnit::kMetre)
                                    .InMetres();
      for (const auto& ps : d_.phase_surfaces)
        if (ps.phase == d_.reference_phase)
          d_.registered_diaphragm_distance_m =
              PointToSurfaceDistances(d_.registered_diaphragm.V, ps.measured);
      if (d_.registered_diaphragm_distance_m.empty())
        d_.registered_diaphragm_distance_m.assign(static_cast<size_t>(d_.registered_diaphragm.V.rows()),
                                                  kNaN);
      return;
    }
  }

  // The columns of the volume / pressure loop: in the measured file, the first
  // volume (m3) and pressure (Pa) columns, a lung volume and a pleural
  // pressure preferred; in the monitors, the same names when present, else
  // the lungs' volume and their pleural pressure (lungs.pleural_pressure_Pa,
  // lung mechanics: the pressure that drives the lung, issue 12 item 3) or,
  // without one, the first pressure (a compartment's).
  static constexpr const char* kPleural = "pleural_pressure";
  static int PickColumn(const data_io::Curve& c, const std::string& si_unit, const std::string& prefer) {
    int first = -1;
    for (size_t k = 0; k < c.names.size(); ++k) {
      if (c.si_units[k] != si_unit) continue;
      if (first < 0) first = static_cast<int>(k);
      if (!prefer.empty() && c.names[k].find(prefer) != std::string::npos) return static_cast<int>(k);
    }
    return first;
  }

  void ReadLoop() {
    LoopData& L = d_.loop;
    if (!curve_files_.empty()) {
      const std::string& path = curve_files_.front();
      if (!fs::exists(path)) {
        Warn(Path("fit.json") + ": /inputs/curves/0: '" + path + "' not found (no measured loop)");
      } else {
        const data_io::Curve c = data_io::ReadCurveCsv(path);
        const int t = PickColumn(c, "s", "time"), v = PickColumn(c, "m3", "lung"),
                  p = PickColumn(c, "Pa", kPleural);
        if (v < 0 || p < 0) {
          Warn(path + ": no volume (m3) and pressure (Pa) columns (no measured loop)");
        } else {
          L.volume_column = c.names[static_cast<size_t>(v)];
          L.pressure_column = c.names[static_cast<size_t>(p)];
          for (int i = 0; i < c.rows(); ++i) {
            if (t >= 0) L.measured_time_s.push_back(c.values(i, t));
            L.measured_volume_m3.push_back(c.values(i, v));
            L.measured_pressure_Pa.push_back(c.values(i, p));
          }
        }
      }
    } else {
      Warn(Path("fit.json") + ": /inputs/curves: no curve file (no measured loop)");
    }
    const std::string mon = Path("simulate/monitors.csv");
    if (fs::exists(mon)) {
      const data_io::Curve c = data_io::ReadCurveCsv(mon);
      const int t = c.Column("time_s");
      int v = L.volume_column.empty() ? -1 : c.Column(L.volume_column);
      int p = L.pressure_column.empty() ? -1 : c.Column(L.pressure_column);
      if (v < 0) v = PickColumn(c, "m3", "lung");
      if (p < 0) p = PickColumn(c, "Pa", kPleural);
      if (t < 0 || v < 0 || p < 0) {
        Warn(mon + ": no time_s, volume (m3) and pressure (Pa) columns (no simulated loop)");
      } else {
        L.simulated_volume_column = c.names[static_cast<size_t>(v)];
        L.simulated_pressure_column = c.names[static_cast<size_t>(p)];
        for (int i = 0; i < c.rows(); ++i) {
          L.simulated_time_s.push_back(c.values(i, t));
          L.simulated_volume_m3.push_back(c.values(i, v));
          L.simulated_pressure_Pa.push_back(c.values(i, p));
        }
      }
    } else {
      Warn(mon + ": missing (no simulated loop)");
    }
    auto tidal = [](const std::vector<double>& v) {
      if (v.empty()) return kNaN;
      const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
      return *hi - *lo;
    };
    L.hysteresis_area_measured_J = LoopArea(L.measured_pressure_Pa, L.measured_volume_m3);
    L.hysteresis_area_simulated_J = LoopArea(L.simulated_pressure_Pa, L.simulated_volume_m3);
    L.compliance_m3_per_Pa = ComplianceAtMidVolume(L.simulated_pressure_Pa, L.simulated_volume_m3);
    L.compliance_measured_m3_per_Pa = ComplianceAtMidVolume(L.measured_pressure_Pa, L.measured_volume_m3);
    L.tidal_volume_m3 = tidal(L.simulated_volume_m3);
    L.tidal_volume_measured_m3 = tidal(L.measured_volume_m3);
    if (!L.measured_time_s.empty() && !L.simulated_time_s.empty()) {
      std::vector<double> at;
      for (double t : L.measured_time_s)
        at.push_back(Interpolate(L.simulated_time_s, L.simulated_volume_m3, t));
      L.r_squared = RSquared(L.measured_volume_m3, at);
    }
  }

  void ReadParameters() {
    const std::string path = Path("calibrate/calibration.json");
    const auto j = ReadJsonIfPresent(path);
    if (!j) {
      Warn(path + ": missing (no parameter table)");
      return;
    }
    const Node root(*j, "", &path);
    root.ExpectObject();
    const Node params = root.Required("parameters");
    for (size_t k = 0; k < params.ArraySize(); ++k) {
      const Node p = params.At(k);
      ParameterRow r;
      r.name = p.Required("name").String();
      r.value = p.Required("value").Number();
      r.standard_error = OptionalNumber(p, "standard_error");
      r.lower = OptionalNumber(p, "lower");
      r.upper = OptionalNumber(p, "upper");
      if (p.Has("ci95") && !p.Child("ci95").json().is_null()) {
        const Node ci = p.Child("ci95");
        if (ci.ArraySize() != 2) throw data_io::IoError(path, ci.where(), "expected [lo, hi]");
        r.ci95_lo = ci.At(0).Number();
        r.ci95_hi = ci.At(1).Number();
      }
      r.identifiable = p.Has("identifiable") && p.Child("identifiable").Bool();
      r.at_bound = p.Has("at_bound") && p.Child("at_bound").Bool();
      r.note = OptionalString(p, "note");
      if (truth_.count(r.name)) r.truth = truth_[r.name];
      if (!r.identifiable) Warn("calibrate: parameter " + r.name + " is not identifiable from these data");
      if (r.at_bound) Warn("calibrate: parameter " + r.name + " is at a bound");
      d_.parameters.push_back(r);
    }
  }

  // Per marker, per region and pooled, the three states side by side.
  void AssembleStateErrors() {
    const MarkerSeries& s = d_.series;
    std::map<std::string, std::vector<double>> by_label, by_region;
    std::map<std::string, std::string> region_of;
    for (const auto& m : d_.per_marker) region_of[m.label] = m.region;
    std::vector<double> all;
    for (Eigen::Index c = 0; c < s.error_m.cols(); ++c)
      for (Eigen::Index r = 0; r < s.error_m.rows(); ++r) {
        const double e = s.error_m(r, c);
        if (!std::isfinite(e)) continue;
        const std::string& label = s.labels[static_cast<size_t>(c)];
        by_label[label].push_back(e);
        if (region_of.count(label) && !region_of[label].empty()) by_region[region_of[label]].push_back(e);
        all.push_back(e);
      }
    // Markers simulated but not in registration.json get rows of their own.
    for (const auto& label : s.labels)
      if (!region_of.count(label)) d_.per_marker.push_back({label, "", {}});
    for (auto& m : d_.per_marker)
      if (by_label.count(m.label)) m.errors.calibrated = ComputeErrorStats(by_label[m.label]);
    d_.markers.generic = generic_markers_;
    d_.markers.registered = registered_markers_;
    d_.markers.calibrated = ComputeErrorStats(all);
    std::set<std::string> regions;
    for (const auto& [r, st] : generic_regions_) regions.insert(r);
    for (const auto& [r, st] : registered_regions_) regions.insert(r);
    for (const auto& [r, e] : by_region) regions.insert(r);
    for (const auto& r : regions) {
      RegionRow row;
      row.region = r;
      if (generic_regions_.count(r)) row.errors.generic = generic_regions_[r];
      if (registered_regions_.count(r)) row.errors.registered = registered_regions_[r];
      if (by_region.count(r)) row.errors.calibrated = ComputeErrorStats(by_region[r]);
      d_.per_region.push_back(row);
    }
  }

  std::string dir_;
  ReportOptions options_;
  ReportData d_;
  std::string markers_file_, placement_file_, generic_scene_;
  Eigen::Matrix4d similarity_ = Eigen::Matrix4d::Identity();
  std::vector<std::string> curve_files_;
  std::map<std::string, double> truth_;
  ErrorStats generic_markers_, registered_markers_, registered_surface_;
  double registered_hausdorff_m_ = kNaN;
  std::map<std::string, ErrorStats> generic_regions_, registered_regions_, generic_surfaces_;
  std::string surface_name_;
  bool surface_is_diaphragm_ = false;
  Eigen::Matrix4d surface_alignment_ = Eigen::Matrix4d::Identity();
};

}  // namespace

ReportData CollectReportData(const std::string& run_dir, const ReportOptions& options) {
  if (!fs::is_directory(run_dir)) throw data_io::IoError(run_dir, "", "not a directory (expected a fit run)");
  return Collector(run_dir, options).Run();
}

}  // namespace respira::report
