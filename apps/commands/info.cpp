// respira info FILE [--json] [--units m|mm]: a summary of any supported file
// (NIfTI volume, marker trajectories, triangle mesh) and of respira's own
// files (scene JSON, summary.json, a .pvd series, monitors.csv). The JSON keys
// of volumes and markers are those of the reference tools' truth files
// (tests/data/*/truth.json), so a user can compare respira's reading with
// nibabel's or ezc3d's directly.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands/commands.h"
#include "log.h"
#include "progress.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"
#include "respira/data_io/mesh_checks.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/nifti.h"
#include "respira/data_io/scene.h"
#include "respira/data_io/vtk_output.h"

namespace respira::apps {

namespace {

using nlohmann::json;

enum class FileKind { kNifti, kMarkers, kMonitors, kMesh, kJson, kPvd, kUnknown };

bool EndsWith(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  std::string tail = s.substr(s.size() - suffix.size());
  for (char& c : tail) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return tail == suffix;
}

// The header line of a CSV file ("" if it cannot be read).
std::string FirstLine(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) cells.push_back(cell);
  return cells;
}

// respira's monitors.csv: "time_s" first, every column named with a unit
// suffix ("<name>_<unit>"), and at least one that is not a marker coordinate
// ("<label>.x_m"): kinetic_energy_J, volume_m3, pressure_Pa, ... A CSV of
// marker coordinates alone is read as markers (both readings agree on it).
bool IsMonitorsHeader(const std::vector<std::string>& cols) {
  if (cols.size() < 2 || cols[0] != "time_s") return false;
  bool other = false;
  for (const std::string& c : cols) {
    const size_t us = c.find_last_of('_');
    if (us == std::string::npos || us == 0 || us + 1 == c.size()) return false;
    const std::string head = c.substr(0, us), unit = c.substr(us + 1);
    const bool coordinate = head.size() >= 3 && head[head.size() - 2] == '.' &&
                            (head.back() == 'x' || head.back() == 'y' || head.back() == 'z') &&
                            (unit == "m" || unit == "mm" || unit == "cm");
    if (!coordinate && c != "time_s") other = true;
  }
  return other;
}

FileKind KindOf(const std::string& path) {
  for (const char* e : {".nii", ".nii.gz", ".hdr", ".img", ".hdr.gz", ".img.gz"})
    if (EndsWith(path, e)) return FileKind::kNifti;
  if (EndsWith(path, ".csv")) return IsMonitorsHeader(SplitCsv(FirstLine(path))) ? FileKind::kMonitors : FileKind::kMarkers;
  if (EndsWith(path, ".json")) return FileKind::kJson;
  if (EndsWith(path, ".pvd")) return FileKind::kPvd;
  for (const char* e : {".c3d", ".trc"})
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
  data_io::NiftiReadOptions options;
  options.progress = TerminalByteProgress("of " + path + " read");
  const data_io::NiftiReadResult r = data_io::ReadNiftiWithInfo(path, options);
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

// `unit`: the --units option, used when the file states no unit of its own
// (then metres if not given); a file's own unit wins, with a warning if the
// option says otherwise.
json MeshInfo(const std::string& path, std::optional<data_io::LengthUnit> unit) {
  const data_io::Mesh mesh = data_io::ReadMesh(path, unit.value_or(data_io::LengthUnit::kMetre));
  const data_io::MeshReport r = data_io::CheckMesh(mesh);
  json warnings = json::array();
  if (mesh.unit_declared && unit && *unit != mesh.unit)
    warnings.push_back(std::string("the file declares its unit as ") + data_io::LengthUnitToString(mesh.unit) +
                       "; --units " + data_io::LengthUnitToString(*unit) + " ignored");
  if (!mesh.unit_declared && !unit)
    warnings.push_back("the file states no length unit; metres assumed (give --units mm for millimetres)");
  json j;
  j["format"] = "mesh";
  j["units"] = data_io::LengthUnitToString(mesh.unit);
  j["units_source"] = mesh.unit_declared ? "file" : unit ? "--units" : "assumed";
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
  j["warnings"] = warnings;
  return j;
}

// A scene file: what `respira simulate` would build and run.
json SceneInfo(const std::string& path) {
  const data_io::Scene scene = data_io::LoadScene(path);
  const sim::Model<double>& m = scene.model;
  json j;
  j["format"] = "respira-scene";
  j["nodes"] = m.num_elements();
  json regions = json::array();
  for (const auto& r : m.regions)
    regions.push_back({{"name", r.name},
                       {"kind", sim::RegionKindToString(r.kind)},
                       {"nodes", r.elements.size()},
                       {"triangles", r.triangles.rows()},
                       {"closed", r.closed}});
  j["regions"] = regions;
  json compartments = json::array();
  for (const auto& c : m.compartments) compartments.push_back(c.name);
  j["compartments"] = compartments;
  j["time_step_s"] = scene.options.time_step_s;
  j["duration_s"] = scene.options.duration_s;
  j["steps"] = std::llround(scene.options.duration_s / scene.options.time_step_s);
  j["integrator"] = sim::IntegratorTypeToString(scene.options.integrator);
  j["frame_every_n_steps"] = scene.frame_every_n_steps;
  j["monitor_every_n_steps"] = scene.options.monitor_every_n_steps;
  j["output_directory"] = scene.output_directory;
  return j;
}

// summary.json of a run or of import-mri: its own keys, as written.
json JsonInfo(const std::string& path) {
  const std::string text = data_io::ReadFileToString(path, std::size_t(64) << 20);
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) throw data_io::IoError(path, "", "not a JSON object");
  const std::string format = j.contains("format") && j["format"].is_string() ? j["format"].get<std::string>() : "";
  if (format == "respira-scene") return SceneInfo(path);
  if (format == "respira-simulation-summary" || format == "respira import-mri summary") return j;
  throw data_io::IoError(path, "/format",
                         format.empty() ? "no \"format\" key: not a respira scene or summary"
                                        : "\"" + format + "\" is not a respira scene or summary");
}

json PvdInfo(const std::string& path) {
  const std::vector<data_io::PvdEntry> entries = data_io::ReadPvd(path);
  json j;
  j["format"] = "pvd";
  j["frames"] = entries.size();
  json times = json::array(), files = json::array();
  for (const auto& e : entries) {
    times.push_back(e.time_s);
    files.push_back(e.file);
  }
  j["times_s"] = times;
  j["files"] = files;
  if (!entries.empty()) {
    j["first_time_s"] = entries.front().time_s;
    j["last_time_s"] = entries.back().time_s;
  }
  return j;
}

// respira's monitors.csv: rows, time span and each column's last value.
json MonitorsInfo(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw data_io::IoError(path, "", "cannot open");
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const std::vector<std::string> cols = SplitCsv(line);
  std::vector<double> first, last;
  int64_t rows = 0, row_line = 1;
  while (std::getline(in, line)) {
    ++row_line;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::vector<std::string> cells = SplitCsv(line);
    if (cells.size() != cols.size())
      throw data_io::IoError(path, "line " + std::to_string(row_line),
                             std::to_string(cells.size()) + " values, the header has " + std::to_string(cols.size()));
    last.resize(cells.size());
    for (size_t c = 0; c < cells.size(); ++c) {
      char* end = nullptr;
      last[c] = std::strtod(cells[c].c_str(), &end);
      if (end == cells[c].c_str() || *end != '\0')
        throw data_io::IoError(path, "line " + std::to_string(row_line) + ", column " + cols[c],
                               "not a number: '" + cells[c] + "'");
    }
    if (rows == 0) first = last;
    ++rows;
  }
  json j;
  j["format"] = "respira-monitors";
  j["rows"] = rows;
  j["columns"] = cols;
  if (rows > 0) {
    j["first_time_s"] = first[0];
    j["last_time_s"] = last[0];
    json final_values = json::object();
    for (size_t c = 1; c < cols.size(); ++c) final_values[cols[c]] = std::isfinite(last[c]) ? json(last[c]) : json(nullptr);
    j["last_row"] = final_values;
  }
  return j;
}

void PrintText(const json& j) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const json& v = it.value();
    if ((v.is_array() || v.is_object()) && v.size() > 6) {
      Summary("  %-18s %zu entries\n", it.key().c_str(), it.value().size());
      continue;
    }
    Summary("  %-18s %s\n", it.key().c_str(), it.value().dump().c_str());
  }
}

}  // namespace

void AddInfoCommand(CLI::App& app, CommandRunner& run) {
  auto* cmd = app.add_subcommand("info",
                                 "Summarise a NIfTI volume, a marker file (C3D/TRC/CSV), a mesh, or respira's own "
                                 "files: a scene, summary.json, a .pvd series, monitors.csv");
  auto file = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  auto units = std::make_shared<std::string>();
  cmd->add_option("FILE", *file, "File to summarise")->required();
  cmd->add_flag("--json", *as_json, "Print JSON (keys as in tests/data/*/truth.json)");
  cmd->add_option("--units", *units,
                  "Length unit of a mesh file that states none: m or mm (default m; a unit the file "
                  "declares, as respira writes it, wins)");
  cmd->callback([&run, file, as_json, units] {
    run = [file, as_json, units] {
      json j;
      switch (KindOf(*file)) {
        case FileKind::kNifti: j = NiftiInfo(*file); break;
        case FileKind::kMarkers: j = MarkerInfo(*file); break;
        case FileKind::kMonitors: j = MonitorsInfo(*file); break;
        case FileKind::kJson: j = JsonInfo(*file); break;
        case FileKind::kPvd: j = PvdInfo(*file); break;
        case FileKind::kMesh: {
          std::optional<data_io::LengthUnit> unit;
          if (!units->empty()) {
            unit = data_io::LengthUnitFromString(*units);
            if (!unit) throw data_io::IoError("", "--units", "expected m or mm, got '" + *units + "'");
          }
          j = MeshInfo(*file, unit);
          break;
        }
        case FileKind::kUnknown:
          throw data_io::IoError(*file, "", "unknown file type (expected .nii[.gz], .hdr/.img, .c3d, .trc, .csv, "
                                            ".obj, .off, .stl, .ply, .vtk, .vtp, .json or .pvd)");
      }
      if (*as_json) {
        Summary("%s\n", j.dump(2).c_str());
      } else {
        Summary("%s: %s\n", file->c_str(), j["format"].get<std::string>().c_str());
        PrintText(j);
      }
      Console().SummaryField("info", j);
      return 0;
    };
  });
}

}  // namespace respira::apps
