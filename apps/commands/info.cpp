// respira info FILE [--json] [--units m|mm]: a summary of any supported file
// (NIfTI volume, marker trajectories, triangle mesh). The JSON keys are those
// of the reference tools' truth files (tests/data/*/truth.json), so a user can
// compare respira's reading with nibabel's or ezc3d's directly.
#include <cmath>
#include <iomanip>
#include <iostream>

#include <nlohmann/json.hpp>

#include "commands/commands.h"
#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"
#include "respira/data_io/mesh_checks.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/nifti.h"

namespace respira::apps {

namespace {

using nlohmann::json;

enum class FileKind { kNifti, kMarkers, kMesh, kUnknown };

bool EndsWith(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  std::string tail = s.substr(s.size() - suffix.size());
  for (char& c : tail) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return tail == suffix;
}

FileKind KindOf(const std::string& path) {
  for (const char* e : {".nii", ".nii.gz", ".hdr", ".img", ".hdr.gz", ".img.gz"})
    if (EndsWith(path, e)) return FileKind::kNifti;
  for (const char* e : {".c3d", ".trc", ".csv"})
    if (EndsWith(path, e)) return FileKind::kMarkers;
  for (const char* e : {".obj", ".off", ".stl", ".ply", ".vtk", ".vtp"})
    if (EndsWith(path, e)) return FileKind::kMesh;
  return FileKind::kUnknown;
}

// Axis codes of the voxel axes in RAS (as nibabel's aff2axcodes): for each
// voxel axis the world axis it mostly follows, with its direction.
std::string OrientationCodes(const Eigen::Matrix4d& T) {
  std::string codes;
  const char pos[3] = {'R', 'A', 'S'}, neg[3] = {'L', 'P', 'I'};
  for (int j = 0; j < 3; ++j) {
    int best = 0;
    for (int i = 1; i < 3; ++i)
      if (std::abs(T(i, j)) > std::abs(T(best, j))) best = i;
    codes += T(best, j) >= 0 ? pos[best] : neg[best];
  }
  return codes;
}

// 4x4 as 16 numbers, row-major (the layout of the truth files).
json Matrix(const Eigen::Matrix4d& M) {
  json flat = json::array();
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k) flat.push_back(M(i, k));
  return flat;
}

json NiftiInfo(const std::string& path) {
  const data_io::NiftiReadResult r = data_io::ReadNiftiWithInfo(path);
  const data_io::NiftiHeaderInfo& h = r.header;
  json j;
  j["format"] = h.version == 2 ? "nifti2" : "nifti1";
  json shape = json::array();
  for (int d = 1; d <= h.dim[0]; ++d) shape.push_back(h.dim[d]);
  j["shape"] = shape;
  j["datatype"] = h.datatype;
  j["datatype_name"] = h.datatype_name;
  j["byte_order"] = data_io::NiftiByteOrderToString(h.byte_order);
  j["voxel_size_m"] = {h.voxel_size_m.x(), h.voxel_size_m.y(), h.voxel_size_m.z()};
  j["frame_interval_s"] = h.frame_interval_s;
  j["affine_source"] = data_io::AffineSourceToString(h.affine_source);
  j["affine_ras_m"] = Matrix(h.T_ras_from_voxel);
  j["affine_lps_m"] = Matrix(h.T_lps_from_voxel());
  j["orientation_ras"] = OrientationCodes(h.T_ras_from_voxel);
  j["scl_slope"] = h.scl_slope;
  j["scl_inter"] = h.scl_inter;
  j["scaled_sum"] = r.scaled_sum;
  j["nan_count"] = r.nan_count;
  j["warnings"] = r.warnings;
  return j;
}

json MarkerInfo(const std::string& path) {
  std::vector<std::string> warnings;
  const data_io::MarkerTrajectories m = data_io::ReadMarkers(path, &warnings);
  json j;
  j["format"] = EndsWith(path, ".c3d") ? "c3d" : EndsWith(path, ".trc") ? "trc" : "marker_csv";
  j["points"] = m.points();
  j["labels"] = m.labels;
  j["frames"] = m.frames();
  j["rate_hz"] = m.rate_hz;
  j["first_frame"] = m.first_frame;
  j["point_units"] = m.source_units;
  j["missing_samples"] = m.MissingSamples();
  j["valid_sum_m"] = m.ValidSumM();
  json first = json::object();
  for (int p = 0; p < m.points(); ++p) {
    if (m.frames() > 0 && m.valid(0, p)) {
      const Eigen::Vector3d x = m.Position(0, p);
      first[m.labels[p]] = {x.x(), x.y(), x.z()};
    } else {
      first[m.labels[p]] = nullptr;
    }
  }
  j["first_frame_m"] = first;
  // Gaps: per point, the number of missing samples.
  json gaps = json::object();
  for (int p = 0; p < m.points(); ++p) {
    int missing = 0;
    for (int f = 0; f < m.frames(); ++f) missing += m.valid(f, p) ? 0 : 1;
    if (missing) gaps[m.labels[p]] = missing;
  }
  j["missing_by_label"] = gaps;
  j["warnings"] = warnings;
  return j;
}

json MeshInfo(const std::string& path, data_io::LengthUnit unit) {
  const data_io::Mesh mesh = data_io::ReadMesh(path, unit);
  const data_io::MeshReport r = data_io::CheckMesh(mesh);
  json j;
  j["format"] = "mesh";
  j["units"] = data_io::LengthUnitToString(unit);
  j["vertices"] = r.vertices;
  j["triangles"] = r.triangles;
  j["edges"] = r.edges;
  j["closed"] = r.closed;
  j["manifold"] = r.manifold;
  j["oriented"] = r.oriented;
  j["boundary_edges"] = r.boundary_edges;
  j["nonmanifold_edges"] = r.nonmanifold_edges;
  j["degenerate_triangles"] = r.degenerate_triangles;
  j["components"] = r.components;
  j["area_m2"] = r.area_m2;
  if (std::isfinite(r.volume_m3)) j["volume_m3"] = r.volume_m3; else j["volume_m3"] = nullptr;
  j["mean_edge_length_m"] = r.mean_edge_length_m;
  j["summary"] = r.Summary();
  return j;
}

void PrintText(const json& j) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() == "labels" || it.key() == "first_frame_m" || it.key() == "missing_by_label") {
      std::cout << "  " << std::left << std::setw(18) << it.key() << " " << it.value().size() << " entries\n";
      continue;
    }
    std::cout << "  " << std::left << std::setw(18) << it.key() << " " << it.value().dump() << "\n";
  }
}

}  // namespace

void AddInfoCommand(CLI::App& app, CommandRunner& run) {
  auto* cmd = app.add_subcommand("info", "Summarise a NIfTI volume, a marker file (C3D/TRC/CSV) or a mesh");
  auto file = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  auto units = std::make_shared<std::string>("m");
  cmd->add_option("FILE", *file, "File to summarise")->required();
  cmd->add_flag("--json", *as_json, "Print JSON (keys as in tests/data/*/truth.json)");
  cmd->add_option("--units", *units, "Length unit of a mesh file: m or mm (default m)");
  cmd->callback([&run, file, as_json, units] {
    run = [file, as_json, units] {
      json j;
      switch (KindOf(*file)) {
        case FileKind::kNifti: j = NiftiInfo(*file); break;
        case FileKind::kMarkers: j = MarkerInfo(*file); break;
        case FileKind::kMesh: {
          const auto unit = data_io::LengthUnitFromString(*units);
          if (!unit) throw data_io::IoError("", "--units", "expected m or mm, got '" + *units + "'");
          j = MeshInfo(*file, *unit);
          break;
        }
        case FileKind::kUnknown:
          throw data_io::IoError(*file, "", "unknown file type (expected .nii[.gz], .hdr/.img, .c3d, .trc, .csv, "
                                            ".obj, .off, .stl, .ply, .vtk or .vtp)");
      }
      if (*as_json) {
        std::cout << j.dump(2) << "\n";
      } else {
        std::cout << *file << ": " << j["format"].get<std::string>() << "\n";
        PrintText(j);
      }
      return 0;
    };
  });
}

}  // namespace respira::apps
