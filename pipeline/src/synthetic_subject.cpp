// The synthetic subject (synthetic_subject.h): make, simulate, write.
#include "respira/pipeline/synthetic_subject.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <stdexcept>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"
#include "respira/data_io/nifti.h"
#include "respira/data_io/scene.h"
#include "respira/data_io/voxelize.h"
#include "respira/phantoms/trunk.h"
#include "respira/registration/subject_scene.h"
#include "respira/registration/transform_estimation.h"
#include "respira/sim/simulator.h"

namespace respira::pipeline {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr double kPi = 3.14159265358979323846;
constexpr float kLungLabel = 1.0f, kAbdomenLabel = 2.0f;
// The trunk phantom's generic values (phantoms/trunk.h), where the fit starts.
constexpr double kGenericDiaphragmK = 200.0, kGenericWallK = 3000.0, kGenericDampingTime = 0.2;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// Gaussian RBF warp (as the registration twins, tests/registration/twin.h).
struct Warp {
  std::vector<Eigen::Vector3d> centre, amplitude;
  double length_m = 0.15;
  Eigen::Vector3d operator()(const Eigen::Vector3d& x) const {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < centre.size(); ++k)
      d += amplitude[k] * std::exp(-(x - centre[k]).squaredNorm() / (2 * length_m * length_m));
    return d;
  }
};

Warp MakeWarp(const Eigen::Matrix3Xd& x, const SyntheticSubjectOptions& o, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Vector3d lo = x.rowwise().minCoeff(), hi = x.rowwise().maxCoeff();
  Warp w;
  w.length_m = o.warp_length_mm * 1e-3;
  for (int k = 0; k < o.warp_centres; ++k) {
    Eigen::Vector3d c, dir;
    for (int a = 0; a < 3; ++a) c(a) = lo(a) + (0.2 + 0.6 * u(*rng)) * (hi(a) - lo(a));
    do {
      dir = Eigen::Vector3d(u(*rng) - 0.5, u(*rng) - 0.5, u(*rng) - 0.5);
    } while (dir.norm() < 0.1);
    w.centre.push_back(c);
    w.amplitude.push_back(1e-3 * (o.warp_min_mm + (o.warp_max_mm - o.warp_min_mm) * u(*rng)) *
                          dir.normalized());
  }
  return w;
}

registration::Similarity MakeSimilarity(const SyntheticSubjectOptions& o, std::mt19937_64* rng) {
  std::normal_distribution<double> g(0, 1);
  registration::Similarity S;
  S.scale = o.scale;
  const Eigen::Vector3d axis = Eigen::Vector3d(g(*rng), g(*rng), g(*rng)).normalized();
  S.R = Eigen::AngleAxisd(o.rotation_deg * kPi / 180, axis).toRotationMatrix();
  S.t = o.translation_mm * 1e-3 * Eigen::Vector3d(g(*rng), g(*rng), g(*rng)).normalized();
  return S;
}

// Skin nodes for markers: over the front and sides (facing no more than 40
// degrees backwards), above the pelvic floor, farthest-point sampled from the
// node nearest the front of the chest.
std::vector<int> PickMarkerNodes(const sim::Model<double>& m, int count) {
  const int skin = m.FindRegion("skin");
  if (skin < 0) throw std::runtime_error("the trunk has no region \"skin\"");
  const Eigen::Vector3d centre = m.x.rowwise().mean();
  const double z_lo = m.x.row(2).minCoeff(), z_hi = m.x.row(2).maxCoeff();
  std::vector<int> cand;
  for (sim::Index e : m.regions[skin].elements) {
    const Eigen::Vector3d p = m.x.col(e);
    Eigen::Vector3d radial = p - centre;
    radial.z() = 0;
    const double h = (p.z() - z_lo) / (z_hi - z_lo);
    if (radial.norm() > 0 && radial.normalized().y() > -0.64 && h > 0.12 && h < 0.92)
      cand.push_back(static_cast<int>(e));
  }
  if (static_cast<int>(cand.size()) < count)
    throw std::runtime_error("only " + std::to_string(cand.size()) + " skin nodes for " +
                             std::to_string(count) + " markers");
  std::vector<int> picked;
  int first = cand.front();
  for (int e : cand)
    if (m.x(1, e) + 0.5 * m.x(2, e) > m.x(1, first) + 0.5 * m.x(2, first)) first = e;
  picked.push_back(first);
  std::vector<double> dmin(cand.size(), 1e300);
  while (static_cast<int>(picked.size()) < count) {
    int best = -1;
    double best_d = -1;
    for (size_t i = 0; i < cand.size(); ++i) {
      dmin[i] = std::min(dmin[i], (m.x.col(cand[i]) - m.x.col(picked.back())).norm());
      if (dmin[i] > best_d) best_d = dmin[i], best = static_cast<int>(i);
    }
    picked.push_back(cand[best]);
  }
  return picked;
}

// The MRI grid: axes turned by mri_rotation_deg about an oblique axis, voxels
// of voxel_mm, covering the points (3 x n, subject frame) plus the margin.
data_io::Volume MakeGrid(const std::vector<Eigen::Matrix3Xd>& frames, const SyntheticSubjectOptions& o) {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(o.mri_rotation_deg * kPi / 180, Eigen::Vector3d(0.4, -0.3, 0.87).normalized())
          .toRotationMatrix();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const Eigen::Matrix3Xd& x : frames) {
    const Eigen::Matrix3Xd local = R.transpose() * x;
    lo = lo.cwiseMin(local.rowwise().minCoeff());
    hi = hi.cwiseMax(local.rowwise().maxCoeff());
  }
  const Eigen::Vector3d d = o.voxel_mm * 1e-3, margin = Eigen::Vector3d::Constant(o.mri_margin_mm * 1e-3);
  lo -= margin;
  hi += margin;
  data_io::Volume v;
  for (int a = 0; a < 3; ++a) v.dims[a] = static_cast<int64_t>(std::ceil((hi(a) - lo(a)) / d(a))) + 1;
  v.dims[3] = static_cast<int64_t>(frames.size());
  v.T_ras_from_voxel.setIdentity();
  v.T_ras_from_voxel.topLeftCorner<3, 3>() = R * d.asDiagonal();
  v.T_ras_from_voxel.topRightCorner<3, 1>() = R * lo;
  v.voxel_size_m = d;
  v.datatype = 2;
  v.data.assign(static_cast<size_t>(v.VoxelsPerFrame() * v.nt()), 0.0f);
  return v;
}

data_io::Mesh MeshOf(const Eigen::Matrix3Xd& x, const sim::Triangles& F) {
  data_io::Mesh mesh;
  mesh.V = x.transpose();
  mesh.F = F.cast<int>();
  mesh.unit = data_io::LengthUnit::kMetre;
  return mesh;
}

int MonitorColumn(const std::vector<std::string>& columns, const std::string& name) {
  for (size_t c = 0; c < columns.size(); ++c)
    if (columns[c] == name) return static_cast<int>(c);
  throw std::runtime_error("the subject's simulation has no monitor column \"" + name + "\"");
}

Json MatrixJson(const Eigen::Matrix4d& M) {
  Json rows = Json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({M(r, 0), M(r, 1), M(r, 2), M(r, 3)});
  return rows;
}

void WriteJson(const std::string& path, const Json& j) {
  data_io::WriteFileAtomically(path, j.dump(1) + "\n");
}

phantoms::TrunkOptions TrunkFor(const SyntheticSubjectOptions& o, double mesh_mm) {
  phantoms::TrunkOptions t;
  t.mean_edge_m = mesh_mm * 1e-3;
  t.duration_s = o.period_s;
  t.period_s = o.period_s;
  t.contraction_s = o.contraction_s;
  t.relaxation_s = o.relaxation_s;
  return t;
}

}  // namespace

std::vector<double> SyntheticSubjectOptions::PhaseTimes() const {
  if (!phase_times_s.empty()) return phase_times_s;
  std::vector<double> t;
  for (int k = 0; k < mri_phases; ++k) t.push_back(0.2 * k * period_s);
  return t;
}

bool SyntheticSubjectOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (subject_id.empty()) return fail("subject_id: must not be empty");
  if (!positive(fit_mesh_size_mm) || !positive(subject_mesh_size_mm)) return fail("mesh sizes: must be > 0");
  if (std::abs(fit_mesh_size_mm - subject_mesh_size_mm) < 1.0)
    return fail(
        "subject_mesh_size_mm: must differ from fit_mesh_size_mm by at least 1 mm (the fit must not "
        "see its own discretisation)");
  if (!positive(fit_time_step_s) || !positive(subject_time_step_s)) return fail("time steps: must be > 0");
  if (fit_time_step_s == subject_time_step_s)
    return fail("subject_time_step_s: must differ from fit_time_step_s");
  if (!positive(period_s) || !positive(contraction_s) || !positive(relaxation_s) ||
      contraction_s + relaxation_s > period_s)
    return fail("period_s, contraction_s, relaxation_s: positive, contraction + relaxation <= period");
  if (!positive(scale) || scale < 0.5 || scale > 2) return fail("scale: must be in [0.5, 2]");
  if (!std::isfinite(rotation_deg) || std::abs(rotation_deg) > 45)
    return fail("rotation_deg: must be in [-45, 45]");
  if (!std::isfinite(translation_mm) || std::abs(translation_mm) > 500)
    return fail("translation_mm: |.| <= 500");
  if (warp_centres < 0 || warp_centres > 50) return fail("warp_centres: must be in 0..50");
  if (!(warp_min_mm >= 0) || !(warp_max_mm >= warp_min_mm) || warp_max_mm > 50)
    return fail("warp_min_mm, warp_max_mm: 0 <= min <= max <= 50");
  if (!positive(warp_length_mm)) return fail("warp_length_mm: must be > 0");
  if (!positive(diaphragm_k_N_per_m) || !positive(wall_k_N_per_m) || !positive(damping_time_s))
    return fail("truth parameters: must be > 0");
  if (markers < 3 || markers > 255) return fail("markers: must be in 3..255 (a C3D holds 255)");
  if (!positive(marker_rate_hz)) return fail("marker_rate_hz: must be > 0");
  if (!(marker_sigma_mm >= 0)) return fail("marker_sigma_mm: must be >= 0");
  if (gap_markers < 0 || gap_markers > markers) return fail("gap_markers: must be in 0..markers");
  if (!(gap_fraction >= 0 && gap_fraction < 0.5)) return fail("gap_fraction: must be in [0, 0.5)");
  const std::vector<double> t = PhaseTimes();
  if (t.size() < 2) return fail("mri_phases: at least 2 phases");
  for (size_t k = 0; k < t.size(); ++k)
    if (!(t[k] >= 0 && t[k] <= period_s) || (k > 0 && !(t[k] > t[k - 1])))
      return fail("phase_times_s: increasing, within [0, period_s]");
  if (!(voxel_mm.minCoeff() >= 0.5 && voxel_mm.maxCoeff() <= 20)) return fail("voxel_mm: each in [0.5, 20]");
  if (!std::isfinite(mri_rotation_deg)) return fail("mri_rotation_deg: must be finite");
  if (!(mri_margin_mm >= 0)) return fail("mri_margin_mm: must be >= 0");
  if (!positive(curve_rate_hz)) return fail("curve_rate_hz: must be > 0");
  if (!(curve_noise_fraction >= 0 && curve_noise_fraction < 0.5))
    return fail("curve_noise_fraction: in [0, 0.5)");
  if (fit_max_iterations < 1) return fail("fit_max_iterations: must be >= 1");
  return true;
}

std::string SyntheticSubjectSummary::BriefReport() const {
  std::ostringstream s;
  s << "synthetic subject in " << dir << ": " << subject_nodes
    << " nodes (the fit's generic model: " << generic_nodes << "), " << markers << " markers x "
    << marker_frames << " frames (" << missing_samples << " samples missing), " << phase_times_s.size()
    << " MRI phases, tidal volume " << tidal_volume_m3 * 1e3 << " L, peak pressure " << peak_pressure_Pa
    << " Pa";
  return s.str();
}

SyntheticSubjectSummary WriteSyntheticSubject(const SyntheticSubjectOptions& o, const std::string& dir) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument(why);
  auto say = [&](const std::string& m) {
    if (o.progress) o.progress(m);
  };
  SyntheticSubjectSummary out;
  out.dir = dir;
  const std::string truth_dir = dir + "/truth";
  data_io::MakeDirectories(truth_dir);
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> gauss(0, 1);
  std::uniform_real_distribution<double> uniform(0, 1);

  // ---- the generic trunks: the fit's (generic/) and the subject's own mesh
  Clock::time_point t0 = Clock::now();
  say("generic trunks (" + std::to_string(o.fit_mesh_size_mm) + " mm for the fit, " +
      std::to_string(o.subject_mesh_size_mm) + " mm for the subject)");
  const phantoms::TrunkPhantom generic =
      phantoms::WriteTrunkPhantom(TrunkFor(o, o.fit_mesh_size_mm), dir + "/generic");
  phantoms::TrunkOptions subject_trunk = TrunkFor(o, o.subject_mesh_size_mm);
  subject_trunk.diaphragm_k_N_per_m = o.diaphragm_k_N_per_m;
  subject_trunk.wall_k_N_per_m = o.wall_k_N_per_m;
  subject_trunk.damping_time_s = o.damping_time_s;
  subject_trunk.time_step_s = o.subject_time_step_s;
  const std::string own_dir = truth_dir + "/own_mesh";
  phantoms::WriteTrunkPhantom(subject_trunk, own_dir);
  const data_io::Scene own = data_io::LoadScene(own_dir + "/scene.json");
  out.generic_nodes = static_cast<int>(data_io::LoadScene(dir + "/generic/scene.json").model.num_elements());
  out.stage_wall_time_s.emplace_back("generic", Seconds(t0));

  // ---- warp + similarity -> the subject's scene
  t0 = Clock::now();
  say("subject scene (warp, similarity)");
  const sim::Model<double>& m = own.model;
  const Warp warp = MakeWarp(m.x, o, &rng);
  const registration::Similarity S = MakeSimilarity(o, &rng);
  std::vector<uint8_t> rigid(m.num_elements(), 0);
  for (const auto& b : m.rigid_bodies)
    for (sim::Index e : b.elements) rigid[e] = 1;
  Eigen::Matrix3Xd y = m.x;
  for (Eigen::Index e = 0; e < y.cols(); ++e)
    if (!rigid[e]) y.col(e) = m.x.col(e) + warp(m.x.col(e));
  for (const auto& b : m.rigid_bodies) {
    Eigen::Matrix3Xd P(3, b.elements.size()), Q(3, b.elements.size());
    for (size_t i = 0; i < b.elements.size(); ++i) {
      P.col(i) = m.x.col(b.elements[i]);
      Q.col(i) = P.col(i) + warp(P.col(i));
    }
    const registration::Similarity T =
        registration::EstimateSimilarityUmeyama(P, Q, Eigen::VectorXd(), false);
    for (sim::Index e : b.elements) y.col(e) = T.Apply(m.x.col(e));
  }
  sim::Matrix3X<double> x_subject(3, y.cols());
  for (Eigen::Index e = 0; e < y.cols(); ++e) x_subject.col(e) = S.Apply(y.col(e));
  out.similarity = S.ToMatrix();
  const registration::SubjectSceneReport subject_report = registration::WriteSubjectScene(
      own_dir + "/scene.json", x_subject, out.similarity, truth_dir + "/subject");
  if (!subject_report.IsUsable())
    throw std::runtime_error("the synthetic subject's scene is not usable: " +
                             subject_report.problems.front());
  data_io::Scene subject = data_io::LoadScene(subject_report.scene_path);
  out.subject_nodes = static_cast<int>(subject.model.num_elements());
  out.stage_wall_time_s.emplace_back("subject scene", Seconds(t0));

  // ---- one breath of the subject
  t0 = Clock::now();
  say("simulating the subject's breath");
  const double dt = o.subject_time_step_s;
  const int64_t steps = static_cast<int64_t>(std::llround(o.period_s / dt));
  subject.options.time_step_s = dt;
  subject.options.duration_s = steps * dt;
  subject.options.monitor_every_n_steps = 1;
  const std::vector<int> marker_nodes = PickMarkerNodes(m, o.markers);
  const std::vector<double> phase_times = o.PhaseTimes();
  std::vector<int64_t> phase_step;
  for (double t : phase_times) phase_step.push_back(std::clamp<int64_t>(std::llround(t / dt), 0, steps));
  std::vector<Eigen::Matrix3Xd> phase_x(phase_times.size());
  std::vector<double> marker_t, curve_t, volume, pressure;
  std::vector<Eigen::Matrix3Xd> marker_x;
  double next_marker = 0, next_curve = 0;
  int col_volume = -1, col_pressure = -1;
  sim::Simulator<double> simulator(&subject.model, subject.options);
  const sim::SimulationSummary run = simulator.Run([&](const sim::Simulator<double>& s) {
    const double t = s.time_s();
    const int64_t k = s.steps();
    for (size_t p = 0; p < phase_step.size(); ++p)
      if (phase_step[p] == k) phase_x[p] = s.model().x;
    if (t >= next_marker - 1e-9) {
      Eigen::Matrix3Xd x(3, marker_nodes.size());
      for (size_t i = 0; i < marker_nodes.size(); ++i) x.col(i) = s.model().x.col(marker_nodes[i]);
      marker_x.push_back(x);
      marker_t.push_back(t);
      next_marker = marker_t.size() / o.marker_rate_hz;
    }
    if (t >= next_curve - 1e-9) {
      if (col_volume < 0) {
        col_volume = MonitorColumn(s.MonitorColumns(), "lungs.volume_m3");
        col_pressure = MonitorColumn(s.MonitorColumns(), "abdomen_compartment.pressure_Pa");
      }
      const std::vector<double> v = s.SampleMonitors();
      curve_t.push_back(t);
      volume.push_back(v[col_volume]);
      pressure.push_back(v[col_pressure]);
      next_curve = curve_t.size() / o.curve_rate_hz;
    }
    return true;
  });
  if (run.termination_type != sim::TerminationType::kCompleted)
    throw std::runtime_error("the synthetic subject's breath did not complete: " + run.BriefReport());
  out.stage_wall_time_s.emplace_back("simulation", Seconds(t0));

  // ---- the files
  t0 = Clock::now();
  say("writing the subject's files");
  // Markers: noise, then gaps (one run per gap marker).
  data_io::MarkerTrajectories mk;
  for (int i = 0; i < o.markers; ++i) mk.labels.push_back((i < 9 ? "M0" : "M") + std::to_string(i + 1));
  mk.rate_hz = o.marker_rate_hz;
  mk.Resize(static_cast<int>(marker_t.size()), o.markers);
  for (size_t f = 0; f < marker_t.size(); ++f)
    for (int i = 0; i < o.markers; ++i)
      mk.Set(static_cast<int>(f), i,
             marker_x[f].col(i) +
                 1e-3 * o.marker_sigma_mm * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)));
  std::vector<int> order(o.markers);
  for (int i = 0; i < o.markers; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  const int frames = mk.frames();
  const int run_length = static_cast<int>(std::lround(o.gap_fraction * frames));
  for (int g = 0; g < o.gap_markers && run_length > 0; ++g) {
    // Never in frame 0 (end-expiration, the registration's reference frame).
    const int start = 1 + static_cast<int>(uniform(rng) * std::max(1, frames - run_length - 1));
    for (int f = start; f < std::min(frames, start + run_length); ++f) {
      mk.positions_m.block<1, 3>(f, 3 * order[g]).setConstant(NAN);
      mk.valid(f, order[g]) = false;
    }
  }
  data_io::WriteC3d(dir + "/markers.c3d", mk);
  out.markers = o.markers;
  out.marker_frames = frames;
  out.missing_samples = mk.MissingSamples();
  // Placement: each marker's node on the generic model at rest (the
  // subject's own mesh is the same analytic trunk as the fit's).
  Json placement = {
      {"format", "respira-marker-placement"},
      {"version", 1},
      {"description", "synthetic subject " + o.subject_id +
                          ": where the markers sit on the generic trunk (its frame, at rest, m)"}};
  Json markers = Json::array();
  for (int i = 0; i < o.markers; ++i) {
    const Eigen::Vector3d p = m.x.col(marker_nodes[i]);
    markers.push_back({{"label", mk.labels[i]}, {"region", "skin"}, {"point_m", {p.x(), p.y(), p.z()}}});
  }
  placement["markers"] = markers;
  WriteJson(dir + "/placement.json", placement);
  // MRI: lungs, then the abdominal cavity (diaphragm + abdomen), per phase.
  data_io::Volume mri = MakeGrid(phase_x, o);
  const sim::Model<double>& sm = subject.model;
  const int lungs = sm.FindRegion("lungs");
  int cavity = -1;
  for (size_t c = 0; c < sm.compartments.size(); ++c)
    if (sm.compartments[c].name == "abdomen_compartment") cavity = static_cast<int>(c);
  if (lungs < 0 || cavity < 0) throw std::runtime_error("the subject has no lungs or no abdomen_compartment");
  for (size_t p = 0; p < phase_x.size(); ++p) {
    data_io::VoxelizeMesh(MeshOf(phase_x[p], sm.regions[lungs].triangles), kLungLabel, &mri,
                          static_cast<int64_t>(p), "lungs");
    data_io::VoxelizeMesh(MeshOf(phase_x[p], sm.compartments[cavity].triangles), kAbdomenLabel, &mri,
                          static_cast<int64_t>(p), "abdomen");
  }
  mri.frame_interval_s = phase_times.size() > 1 ? phase_times[1] - phase_times[0] : 0.0;
  data_io::NiftiWriteOptions nifti;
  nifti.datatype = 2;
  nifti.xform_code = 1;
  nifti.descrip = "respira synthetic subject " + o.subject_id + ": 1 lungs, 2 abdomen";
  data_io::WriteNifti(dir + "/labels.nii.gz", mri, nifti);
  out.phase_times_s.clear();
  for (int64_t k : phase_step) out.phase_times_s.push_back(k * dt);
  // The volume / pressure curve with noise.
  const auto range = [](const std::vector<double>& v) {
    return *std::max_element(v.begin(), v.end()) - *std::min_element(v.begin(), v.end());
  };
  out.tidal_volume_m3 = range(volume);
  out.peak_pressure_Pa = *std::max_element(pressure.begin(), pressure.end());
  out.volume_sigma_m3 = std::max(1e-12, o.curve_noise_fraction * out.tidal_volume_m3);
  out.pressure_sigma_Pa = std::max(1e-9, o.curve_noise_fraction * range(pressure));
  {
    std::ostringstream csv;
    csv.precision(10);
    csv << "time_s,lungs.volume_m3,abdomen_compartment.pressure_Pa\n";
    for (size_t i = 0; i < curve_t.size(); ++i)
      csv << curve_t[i] << "," << volume[i] + out.volume_sigma_m3 * gauss(rng) << ","
          << pressure[i] + out.pressure_sigma_Pa * gauss(rng) << "\n";
    data_io::WriteFileAtomically(dir + "/vp.csv", csv.str());
  }
  // The fit's parameters and their truth.
  out.parameters = {{"diaphragm_k", "/regions/name=diaphragm/contraction/k_N_per_m", "value",
                     o.diaphragm_k_N_per_m, kGenericDiaphragmK, 60, 600},
                    {"abdominal_wall_k", "/loads/name=abdominal_wall/total_k_N_per_m", "value",
                     o.wall_k_N_per_m, kGenericWallK, 800, 12000},
                    {"damping", "/regions/*/damping_N_s_per_m", "factor",
                     kGenericDampingTime / o.damping_time_s, 1.0, 0.25, 4}};
  Json params = Json::array();
  for (const TruthParameter& p : out.parameters) {
    Json j = {{"name", p.name},
              {"pointers", {p.pointer}},
              {"start", p.start},
              {"lower", p.lower},
              {"upper", p.upper}};
    if (p.mode == "factor") j["mode"] = "factor";
    params.push_back(j);
  }
  const Json calibration = {{"scene", "@register/subject/scene.json"},
                            {"simulation", {{"duration_s", o.period_s}, {"time_step_s", o.fit_time_step_s}}},
                            {"parameters", params},
                            {"data",
                             {{{"kind", "monitor"},
                               {"name", "lung volume"},
                               {"file", "vp.csv"},
                               {"columns", {{"lungs.volume_m3", 1}}},
                               {"measured", "lungs.volume_m3"},
                               {"relative", true},
                               {"sigma", out.volume_sigma_m3}},
                              {{"kind", "monitor"},
                               {"name", "abdominal pressure"},
                               {"file", "vp.csv"},
                               {"columns", {{"abdomen_compartment.pressure_Pa", 1}}},
                               {"measured", "abdomen_compartment.pressure_Pa"},
                               {"sigma", out.pressure_sigma_Pa}}}},
                            {"solver", {{"max_iterations", o.fit_max_iterations}}}};
  Json phase_json = Json::array();
  for (double t : out.phase_times_s) phase_json.push_back(t);
  const Json fit = {
      {"format", "respira-fit"},
      {"version", 1},
      {"description", "respira demo: synthetic subject " + o.subject_id + " (truth in truth.json)"},
      {"subject",
       {{"id", o.subject_id},
        {"markers",
         {{"file", "markers.c3d"},
          {"placement", "placement.json"},
          {"frame", 0},
          {"marker_sigma_mm", o.marker_sigma_mm},
          {"marker_radius_mm", 0},
          {"track", false}}},
        {"mri",
         {{"file", "labels.nii.gz"},
          {"label_lung", {1}},
          {"label_abdomen", {2}},
          {"phase_times_s", phase_json},
          {"reference_phase", 0},
          {"frame", "markers"}}},
        {"curves", {{{"file", "vp.csv"}}}}}},
      {"model", {{"scene", "generic/scene.json"}}},
      {"registration", {{"marker_sigma_mm", o.marker_sigma_mm}, {"accept_poor_fit", true}}},
      {"rest_shape", {{"posture", "none"}}},
      {"calibration", calibration},
      {"simulation",
       {{"duration_s", o.period_s}, {"time_step_s", o.fit_time_step_s}, {"frames_at_phases", true}}},
      {"report", {{"title", "respira demo: synthetic subject " + o.subject_id}}}};
  out.fit_config = dir + "/fit.json";
  WriteJson(out.fit_config, fit);
  // The truth.
  Json truth_params = Json::array();
  for (const TruthParameter& p : out.parameters)
    truth_params.push_back({{"name", p.name},
                            {"pointer", p.pointer},
                            {"mode", p.mode},
                            {"truth", p.truth},
                            {"start", p.start},
                            {"lower", p.lower},
                            {"upper", p.upper}});
  Json warp_json = Json::array();
  for (size_t k = 0; k < warp.centre.size(); ++k)
    warp_json.push_back(
        {{"centre_m", {warp.centre[k].x(), warp.centre[k].y(), warp.centre[k].z()}},
         {"amplitude_m", {warp.amplitude[k].x(), warp.amplitude[k].y(), warp.amplitude[k].z()}}});
  const Eigen::AngleAxisd aa(S.R);
  const Json truth = {
      {"format", "respira-synthetic-truth"},
      {"version", 1},
      {"subject_id", o.subject_id},
      {"seed", o.seed},
      {"parameters", truth_params},
      {"similarity",
       {{"matrix", MatrixJson(out.similarity)},
        {"scale", S.scale},
        {"rotation_deg", aa.angle() * 180 / kPi},
        {"rotation_axis", {aa.axis().x(), aa.axis().y(), aa.axis().z()}},
        {"translation_m", {S.t.x(), S.t.y(), S.t.z()}}}},
      {"warp", {{"length_m", warp.length_m}, {"kernels", warp_json}}},
      {"meshes",
       {{"fit_mean_edge_m", o.fit_mesh_size_mm * 1e-3},
        {"subject_mean_edge_m", o.subject_mesh_size_mm * 1e-3},
        {"fit_nodes", out.generic_nodes},
        {"subject_nodes", out.subject_nodes}}},
      {"time_steps_s", {{"fit", o.fit_time_step_s}, {"subject", dt}}},
      {"breath",
       {{"period_s", o.period_s}, {"contraction_s", o.contraction_s}, {"relaxation_s", o.relaxation_s}}},
      {"noise",
       {{"marker_sigma_m", 1e-3 * o.marker_sigma_mm},
        {"volume_sigma_m3", out.volume_sigma_m3},
        {"pressure_sigma_Pa", out.pressure_sigma_Pa},
        {"missing_marker_samples", out.missing_samples}}},
      {"mri",
       {{"phase_times_s", phase_json},
        {"dims", {mri.dims[0], mri.dims[1], mri.dims[2], mri.dims[3]}},
        {"voxel_m", {mri.voxel_size_m.x(), mri.voxel_size_m.y(), mri.voxel_size_m.z()}},
        {"T_ras_from_voxel", MatrixJson(mri.T_ras_from_voxel)},
        {"labels", {{"lungs", 1}, {"abdomen", 2}}}}},
      {"curves", {{"tidal_volume_m3", out.tidal_volume_m3}, {"peak_pressure_Pa", out.peak_pressure_Pa}}},
      {"marker_nodes", marker_nodes}};
  out.truth = dir + "/truth.json";
  WriteJson(out.truth, truth);
  out.stage_wall_time_s.emplace_back("files", Seconds(t0));
  (void)generic;
  return out;
}

}  // namespace respira::pipeline
