// ImportMri: the orchestration of `respira import-mri` (import_mri.h).
#include "respira/data_io/import_mri.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/nifti.h"
#include "respira/data_io/run_directory.h"
#include "respira/data_io/vtk_output.h"

namespace respira::data_io {
namespace {

nlohmann::json Vec(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

std::string PhaseName(size_t t, const char* ext) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "diaphragm_phase%02zu.%s", t, ext);
  return buf;
}

// The distinct integer values of frame t (all frames if t < 0), at most
// `limit` of them (a label map holds a few dozen; an intensity image many).
constexpr size_t kMaxLabels = 1024;
std::set<int> LabelsIn(const data_io::Volume& v, int64_t t, size_t limit = kMaxLabels) {
  std::set<int> labels;
  const size_t n = static_cast<size_t>(v.VoxelsPerFrame());
  const size_t begin = t < 0 ? 0 : n * static_cast<size_t>(t), end = t < 0 ? v.data.size() : begin + n;
  for (size_t i = begin; i < end && labels.size() < limit; ++i) {
    const float x = v.data[i];
    if (x == std::round(x) && std::abs(x) < 2e9f) labels.insert(static_cast<int>(x));
  }
  return labels;
}

std::string List(const std::set<int>& s) {
  std::string out;
  for (int x : s) out += (out.empty() ? "" : ", ") + std::to_string(x);
  return out.empty() ? "none" : out;
}

// Labels asked for that `present` lacks.
std::vector<int> Missing(const std::vector<int>& wanted, const std::set<int>& present) {
  std::vector<int> missing;
  for (int l : wanted)
    if (!present.count(l)) missing.push_back(l);
  return missing;
}

std::string List(const std::vector<int>& v) { return List(std::set<int>(v.begin(), v.end())); }

// A warning if the dome's highest vertex lies on the image's first or last
// slice along the voxel axis closest to superior (within one voxel of its
// centre): the field of view then cuts the dome, and the apex height is a
// lower bound of the real one. Empty otherwise.
std::string CutByFieldOfView(const data_io::Volume& v, const data_io::DiaphragmPhase& ph) {
  if (ph.triangles == 0) return "";
  const Eigen::Matrix3d L = v.T_ras_from_voxel.topLeftCorner<3, 3>();
  int axis = 0;
  for (int j = 1; j < 3; ++j)
    if (std::abs(L(2, j)) / L.col(j).norm() > std::abs(L(2, axis)) / L.col(axis).norm()) axis = j;
  const Eigen::Vector4d p(ph.highest_vertex_ras_m.x(), ph.highest_vertex_ras_m.y(),
                          ph.highest_vertex_ras_m.z(), 1.0);
  const Eigen::Vector4d ijk = v.T_ras_from_voxel.inverse() * p;
  const double n = static_cast<double>(v.dims[static_cast<size_t>(axis)]);
  const bool first = ijk[axis]<1.0, last = ijk[axis]> n - 2.0;
  if (!first && !last) return "";
  const char* names = "ijk";
  std::ostringstream w;
  w << "phase " << ph.frame << ": the dome's highest point (voxel " << names[axis] << " = " << ijk[axis]
    << ") lies on the image's " << (first ? "first" : "last") << " slice along " << names[axis]
    << " (the axis closest to superior): the dome is cut by the field of view, and its apex height ("
    << ph.apex_height_m * 1e3 << " mm) is only a lower bound";
  return w.str();
}

}  // namespace

ImportMriSummary ImportMri(const ImportMriOptions& a, const std::string& out_dir) {
  const DiaphragmOptions& o = a.diaphragm;
  std::string why;
  if (!a.IsValid(&why)) throw IoError("import-mri", "options", why);

  ImportMriSummary result;
  std::vector<std::string>& warnings = result.warnings;
  NiftiReadOptions read_options;
  read_options.progress = a.read_progress;
  const Volume volume = ReadNifti(a.image, read_options, &warnings);
  const bool labels = std::isnan(o.threshold);
  if (labels) {
    // A label the image does not hold at all: say so, and which it holds
    // (unless it holds so many values that it is no label map).
    const std::set<int> present = LabelsIn(volume, -1);
    for (const auto& [wanted, option] :
         {std::pair<const std::vector<int>*, const char*>{&o.lung_labels, "--label-lung"},
          {&o.abdomen_labels, "--label-abdomen"}}) {
      const std::vector<int> missing = Missing(*wanted, present);
      if (!missing.empty() && present.size() < kMaxLabels)
        throw IoError(a.image, option,
                      "label(s) " + List(missing) + " do not occur in the image; the labels it holds are " +
                          List(present));
    }
  }
  const std::vector<DiaphragmPhase> phases = ExtractDiaphragm(volume, o, a.image);
  for (const auto& ph : phases)
    if (const std::string w = CutByFieldOfView(volume, ph); !w.empty()) warnings.push_back(w);
  for (const auto& ph : phases)
    if (ph.triangles == 0) {
      std::ostringstream msg;
      msg << "no diaphragm dome found: ";
      const std::set<int> present = labels ? LabelsIn(volume, ph.frame) : std::set<int>();
      const std::vector<int> lung_missing = Missing(o.lung_labels, present),
                             abdomen_missing = Missing(o.abdomen_labels, present);
      if (labels && present.size() < kMaxLabels && (!lung_missing.empty() || !abdomen_missing.empty()))
        msg << "this frame holds no voxel of label(s) "
            << List(lung_missing.empty() ? abdomen_missing : lung_missing)
            << " (labels in this frame: " << List(present) << ")";
      else if (labels)
        msg << "no lung label voxel lies within " << o.max_gap_m * 1e3 << " mm above the abdominal label(s)";
      else
        msg << "no surface of value >= " << o.threshold << " has " << o.max_gap_m * 1e3
            << " mm of value < threshold above it";
      msg << " (check the labels / threshold, or raise --max-gap-mm)";
      throw IoError(a.image, "frame " + std::to_string(ph.frame), msg.str());
    }

  // DIR is replaced as a whole (run_directory.h): no phase file of an earlier
  // import with more phases lingers beside this one's.
  RunDirectory run_dir(out_dir, {a.force, a.command, a.version});
  const std::string& dir = run_dir.staging();
  nlohmann::json summary;
  summary["format"] = "respira import-mri summary";
  summary["version"] = 1;
  summary["input"] = a.image;
  summary["frame"] = "RAS";
  summary["frame_note"] =
      "NIfTI world coordinates: +x right, +y anterior, +z superior; apex_height_m is the z (S) coordinate";
  summary["units"] = {
      {"length", "m"},
      {"area", "m^2"},
      {"surfaces", a.lps_mm ? "mm, LPS (both .vtp and .ply; --lps-mm)" : "m, RAS (both .vtp and .ply)"}};
  summary["surfaces"] = {{"frame", a.lps_mm ? "LPS" : "RAS"}, {"length_unit", a.lps_mm ? "mm" : "m"}};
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
  std::vector<PvdEntry> series;
  for (size_t t = 0; t < phases.size(); ++t) {
    const DiaphragmPhase& ph = phases[t];
    const std::string vtp = PhaseName(t, "vtp"), ply = PhaseName(t, "ply");
    const Mesh surface = a.lps_mm ? ph.surface.InLpsMillimetres() : ph.surface;
    WriteMesh(dir + "/" + vtp, surface);
    WriteMesh(dir + "/" + ply, surface);
    const double time_s = volume.frame_interval_s > 0 ? static_cast<double>(t) * volume.frame_interval_s
                                                      : static_cast<double>(t);
    series.push_back({time_s, vtp});
    list.push_back({{"phase", ph.frame},
                    {volume.frame_interval_s > 0 ? "time_s" : "time_phase_index", time_s},
                    {"vtp", vtp},
                    {"ply", ply},
                    {"vertices", ph.vertices},
                    {"triangles", ph.triangles},
                    {"area_m2", ph.area_m2},
                    {"apex_ras_m", Vec(ph.apex_ras_m)},
                    {"apex_height_m", ph.apex_height_m},
                    {"apex_from_fit", ph.apex_from_fit},
                    {"highest_vertex_ras_m", Vec(ph.highest_vertex_ras_m)}});
    ImportMriPhase p;
    p.phase = static_cast<int>(t);
    p.time_s = time_s;
    p.vtp = vtp;
    p.ply = ply;
    p.triangles = static_cast<int>(ph.triangles);
    p.area_m2 = ph.area_m2;
    p.apex_height_m = ph.apex_height_m;
    p.apex_ras_m = ph.apex_ras_m;
    result.phases.push_back(p);
    if (a.progress) {
      std::ostringstream line;
      line << "phase " << t << ": " << ph.triangles << " triangles, area " << ph.area_m2 * 1e4
           << " cm^2, apex height " << ph.apex_height_m * 1e3 << " mm (RAS z) -> " << out_dir << "/" << vtp
           << ", " << ply;
      a.progress(line.str());
    }
  }
  summary["phases"] = list;
  summary["pvd"] = "diaphragm.pvd";
  summary["time_unit"] =
      volume.frame_interval_s > 0 ? "s (phase x frame interval)" : "phase index (no frame interval)";
  WritePvd(dir + "/diaphragm.pvd", series);
  WriteFileAtomically(dir + "/summary.json", summary.dump(2) + "\n");
  run_dir.Commit();
  result.frame_interval_s = volume.frame_interval_s;
  result.kept = run_dir.kept();
  return result;
}

bool ImportMriOptions::IsValid(std::string* error) const {
  if (image.empty()) {
    if (error) *error = "no image given";
    return false;
  }
  return diaphragm.IsValid(error);
}

std::string ImportMriSummary::BriefReport() const {
  std::ostringstream s;
  s << phases.size() << " phase(s)";
  if (frame_interval_s > 0) s << ", frame interval " << frame_interval_s << " s";
  if (!warnings.empty()) s << ", " << warnings.size() << " warning(s)";
  return s.str();
}

}  // namespace respira::data_io
