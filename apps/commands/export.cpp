// respira export: a run's frames, or any mesh, for another tool.
//
//   respira export RUN_DIR --lps-mm --out DIR    every frame of RUN_DIR/simulation.pvd
//   respira export MESH    --lps-mm --out DIR    one mesh file (.ply, .vtp, .stl, ...)
//
// --lps-mm: LPS millimetres, the convention 3D Slicer assumes for model files
// that carry no coordinate-system tag (respira works in RAS metres, as NIfTI
// world coordinates; read as LPS, its meshes would show mirrored and 1000x too
// small). x and y are negated and lengths multiplied by 1000; triangles keep
// their orientation (the flip is a rotation by 180 degrees about z). Frames
// keep their cell data (region_id) and field data (region names and kinds);
// their vector point arrays in metres ("displacement_m", "velocity_m_per_s")
// are converted the same way and renamed ("displacement_mm",
// "velocity_mm_per_s"); each file states its unit ("units" = "mm").
//
// Writes DIR/frames/frame_NNNNNN.vtp and DIR/simulation.pvd (same times) for
// a run, DIR/<file name> for a mesh; every file atomically.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "commands/commands.h"
#include "log.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/vtk_output.h"

namespace respira::apps {
namespace {

namespace fs = std::filesystem;

struct ExportArgs {
  std::string input;
  std::string out;
  bool lps_mm = false;
};

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// RAS metres -> LPS millimetres, for positions (#V x 3) and for vectors.
Eigen::MatrixXd LpsMillimetres(Eigen::MatrixXd v) {
  v *= 1e3;
  v.col(0) *= -1.0;
  v.col(1) *= -1.0;
  return v;
}

void ExportFrame(const std::string& in, const std::string& out) {
  data_io::PolyDataFrame f = data_io::ReadPolyDataFrame(in);
  for (const auto& s : f.field_strings)
    if (s.name == "units" && (s.values.size() != 1 || s.values[0] != "m"))
      throw data_io::IoError(in, "field data 'units'", "expected \"m\" (a respira frame in RAS metres)");
  f.V_m = LpsMillimetres(f.V_m);
  for (auto& a : f.point_data) {
    if (a.components() != 3) continue;
    for (const auto& [from, to] : {std::pair<const char*, const char*>{"_m", "_mm"}, {"_m_per_s", "_mm_per_s"}})
      if (EndsWith(a.name, from)) {
        a.name = a.name.substr(0, a.name.size() - std::char_traits<char>::length(from)) + to;
        a.values = LpsMillimetres(a.values);
        break;
      }
  }
  f.field_strings.erase(std::remove_if(f.field_strings.begin(), f.field_strings.end(),
                                      [](const data_io::FieldStrings& s) { return s.name == "units"; }),
                       f.field_strings.end());
  data_io::VtpWriteOptions options;
  options.time_s = f.time_s;
  options.length_unit = data_io::LengthUnit::kMillimetre;
  data_io::WritePolyDataFrame(out, f, options);
}

int RunExport(const ExportArgs& a) {
  if (!a.lps_mm) throw data_io::IoError("export", "options", "choose a conversion: --lps-mm");
  data_io::MakeDirectories(a.out);
  std::error_code ec;
  if (fs::is_directory(a.input, ec)) {
    const std::string pvd = (fs::path(a.input) / "simulation.pvd").string();
    if (!fs::exists(pvd, ec)) throw data_io::IoError(pvd, "", "no such file: RUN_DIR must hold a run of respira simulate");
    const std::vector<data_io::PvdEntry> frames = data_io::ReadPvd(pvd);
    data_io::MakeDirectories((fs::path(a.out) / "frames").string());
    std::vector<data_io::PvdEntry> series;
    for (const auto& e : frames) {
      const std::string name = "frames/" + fs::path(e.file).filename().string();
      ExportFrame((fs::path(a.input) / e.file).string(), (fs::path(a.out) / name).string());
      series.push_back({e.time_s, name});
    }
    data_io::WritePvd((fs::path(a.out) / "simulation.pvd").string(), series);
    Summary("exported %zu frame(s) in LPS millimetres -> %s/simulation.pvd (frames in %s/frames)\n",
            frames.size(), a.out.c_str(), a.out.c_str());
    return 0;
  }
  const data_io::Mesh mesh = data_io::ReadMesh(a.input);
  if (!mesh.unit_declared) Warning("%s states no length unit; read as metres", a.input.c_str());
  const std::string out = (fs::path(a.out) / fs::path(a.input).filename()).string();
  data_io::WriteMesh(out, mesh.InLpsMillimetres());
  Summary("exported %s in LPS millimetres -> %s\n", a.input.c_str(), out.c_str());
  return 0;
}

}  // namespace

void AddExportCommand(CLI::App& app, CommandRunner& run) {
  auto args = std::make_shared<ExportArgs>();
  auto* cmd = app.add_subcommand("export", "Write a run's frames (or any mesh) for another tool: --lps-mm for 3D Slicer");
  cmd->add_option("INPUT", args->input, "a run directory (with simulation.pvd) or a mesh file")->required();
  cmd->add_flag("--lps-mm", args->lps_mm,
                "LPS millimetres, 3D Slicer's convention for untagged models (x, y negated, x1000)");
  cmd->add_option("--out", args->out, "output directory (created)")->required();
  cmd->callback([&run, args] { run = [args] { return RunExport(*args); }; });
}

}  // namespace respira::apps
