// respira phantom rbc: see the comment above Run*Phantom.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "commands/phantom/phantom.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/scene.h"
#include "respira/sim/geometry.h"
#include "respira/sim/shapes.h"

namespace respira::apps::phantom {

namespace {

using O = Json::object_t;

struct RbcArgs {
  int nodes = 642;
  std::string out;
  double diameter_m = 7.8e-6;
  std::vector<double> force_pN = {0, 50, 100, 150, 200};
  double mass_kg = 1e-6;
  double k_elasticity_N_per_m = 2e-2;
  double damping_N_s_per_m = 2.5e-7;
  double hold_s = 0.3;
  double ramp_s = 0.01;
  double time_step_s = 0.0;  // 0: chosen from the critical time step
};

// A red blood cell stretched by optical tweezers (Mills et al. 2004 style):
// one elastic region with the Evans-Fung biconcave rest shape
// (sim::MakeEvansFungCell), its volume kept by a compartment, and equal and
// opposite forces along x on two contact patches about 2 um across (within
// 1 um of the rim points (+-D/2, 0, 0)). The force follows a staircase: each
// level of --force-pN is held for hold_s after a linear ramp of ramp_s from
// the previous one; DIR/protocol.json lists the plateaus. Tracked elements at
// (+-D/2, 0, 0) and (0, +-D/2, 0) give the axial and transverse diameters.
//
// Units: SI throughout (m, N, kg, s): 1 um = 1e-6 m, 1 pN = 1e-12 N.
// Quasi-statics: the equilibrium under a constant force does not depend on
// the mass or the damping, so the mass is scaled up (default 1e-6 kg, ~1e7
// times a real cell's ~1e-13 kg) so that the critical time step allows
// 1e-4 s (the step chosen at 642 nodes), and the damping per node (2.5e-7
// N s/m, about a tenth of critical for one node on its shape memory) was
// tuned at 642 nodes so that the slow whole-cell stretching mode settles
// (measured: diameters change < 1e-3 um over the last 0.05 s of a 0.3 s
// plateau). The shape memory resists in-plane stretching only weakly, so
// the default stiffness gives ~0.6 um of axial extension at 200 pN, less
// than a real cell's ~4 um: the calibration of a later issue fits k.
// The plateau's end is the equilibrium that a calibration should read.
int RunRbcPhantom(const RbcArgs& a) {
  const int level = sim::IcosphereSubdivisionsForNodes(a.nodes);
  if (level < 1)
    throw data_io::IoError("--nodes", "",
                           "the cell is an icosphere with 10 * 4^k + 2 nodes, k >= 1; " + std::to_string(a.nodes) +
                               " is not one of them (valid: " + ValidIcosphereNodes().substr(4) + ", ...)");
  if (!(a.diameter_m > 0) || !(a.mass_kg > 0) || !(a.k_elasticity_N_per_m > 0) || !(a.damping_N_s_per_m >= 0) ||
      !(a.hold_s > 0) || !(a.ramp_s > 0) || !(a.time_step_s >= 0) || !std::isfinite(a.diameter_m) ||
      !std::isfinite(a.mass_kg) || !std::isfinite(a.k_elasticity_N_per_m) || !std::isfinite(a.hold_s) ||
      !std::isfinite(a.ramp_s))
    throw data_io::IoError("command line", "", "phantom parameters must be positive and finite");
  if (a.force_pN.empty()) throw data_io::IoError("--force-pN", "", "give at least one force level");
  double max_pN = 0;
  for (double f : a.force_pN) {
    if (!(f >= 0) || !std::isfinite(f))
      throw data_io::IoError("--force-pN", "", "force levels must be finite and >= 0 (pN)");
    max_pN = std::max(max_pN, f);
  }
  data_io::MakeDirectories(a.out);
  Eigen::MatrixX3d V;
  sim::MatrixX3i F;
  sim::MakeEvansFungCell(level, a.diameter_m, &V, &F);
  data_io::Mesh mesh;
  mesh.V = V;
  mesh.F = F;
  mesh.unit = data_io::LengthUnit::kMetre;
  data_io::WriteMesh(a.out + "/cell.ply", mesh);

  const double R = 0.5 * a.diameter_m;
  const double patch_radius_m = 1e-6;
  const double damping = a.damping_N_s_per_m;
  const double max_N = max_pN * 1e-12;

  // The staircase as load events (factor of max_N): level k is reached at
  // the end of its ramp and held for hold_s.
  Json events = Json::array();
  Json levels = Json::array();
  double t = 0;
  for (size_t k = 0; k < a.force_pN.size(); ++k) {
    const double factor = max_pN > 0 ? a.force_pN[k] / max_pN : 0.0;
    if (k > 0) t += a.ramp_s;
    events.push_back(Json::array({t, factor}));
    levels.push_back(Json::object_t{{"force_pN", a.force_pN[k]},
                                    {"force_N", a.force_pN[k] * 1e-12},
                                    {"plateau_start_s", t},
                                    {"plateau_end_s", t + a.hold_s}});
    t += a.hold_s;
    events.push_back(Json::array({t, factor}));
  }
  const double duration_s = t;

  Json region = O{{"name", "cell"},
                  {"kind", "elastic"},
                  {"mesh", O{{"file", "cell.ply"}, {"units", "m"}}},
                  {"mass_kg", a.mass_kg},
                  {"k_elasticity_N_per_m", a.k_elasticity_N_per_m},
                  {"damping_N_s_per_m", damping},
                  {"closed", true}};
  Json compartment = O{{"name", "cell"}, {"regions", Json::array({"cell"})}, {"tolerance_relative", 1e-12}};
  auto tweezer = [&](const std::string& name, double side) {
    return O{{"type", "local_force"},
             {"name", name},
             {"elements", O{{"region", "cell"},
                            {"within_sphere", O{{"centre_m", Json::array({side * R, 0.0, 0.0})},
                                                {"radius_m", patch_radius_m}}}}},
             {"total_force_N", Json::array({side * max_N, 0.0, 0.0})},
             {"events", events}};
  };
  auto tracked = [&](const std::string& name, double x, double y) {
    return O{{"name", name}, {"region", "cell"}, {"nearest_to_m", Json::array({x, y, 0.0})}};
  };
  Json track = Json::array({tracked("x_plus", R, 0), tracked("x_minus", -R, 0), tracked("y_plus", 0, R),
                            tracked("y_minus", 0, -R)});
  Json scene = O{
      {"format", "respira-scene"},
      {"version", data_io::kSceneFormatVersion},
      {"simulation", O{{"time_step_s", 1e-4}, {"duration_s", duration_s}, {"integrator", "symplectic_euler"},
                       {"threads", 1}}},
      {"environment", O{{"gravity_m_per_s2", Json::array({0.0, 0.0, 0.0})}}},
      {"regions", Json::array({region})},
      {"compartments", Json::array({compartment})},
      {"loads", Json::array({tweezer("tweezer_plus", 1.0), tweezer("tweezer_minus", -1.0)})},
      {"monitors", O{{"track", track}}},
  };
  const double time_step_s = a.time_step_s > 0 ? a.time_step_s : StableTimeStep(scene, a.out);
  std::ostringstream description;
  description << "respira phantom rbc: Evans-Fung biconcave red blood cell, " << a.diameter_m
              << " m across, " << a.nodes
              << " nodes, volume kept, stretched along x by equal and opposite optical-tweezers forces on "
                 "patches 2e-6 m across (force staircase in protocol.json). SI units: lengths in metres "
                 "(1 um = 1e-6 m), forces in newtons (200 pN = 2e-10 N), time step "
              << time_step_s << " s. The mass (" << a.mass_kg
              << " kg) is scaled up from a real cell's ~1e-13 kg for numerical convenience: the equilibrium "
                 "under each force level does not depend on it. Axial diameter = x_plus.x_m - x_minus.x_m, "
                 "transverse = y_plus.y_m - y_minus.y_m in monitors.csv.";
  scene["description"] = description.str();
  WritePhantomScene(scene, a.out, time_step_s);

  Json protocol = O{
      {"format", "respira-rbc-protocol"},
      {"description", "Force staircase of the scene: read the equilibrium diameters at the end of each plateau "
                      "(forces in N and pN, times in s, lengths in m)."},
      {"diameter_m", a.diameter_m},
      {"contact_patch_radius_m", patch_radius_m},
      {"axial_diameter", O{{"plus", "x_plus.x_m"}, {"minus", "x_minus.x_m"}}},
      {"transverse_diameter", O{{"plus", "y_plus.y_m"}, {"minus", "y_minus.y_m"}}},
      {"volume_column", "cell.volume_m3"},
      {"levels", levels},
  };
  data_io::WriteFileAtomically(a.out + "/protocol.json", protocol.dump(2) + "\n");
  std::printf("wrote %s/cell.ply (%d nodes, %lld triangles, in m) and %s/protocol.json (%zu force levels)\n",
              a.out.c_str(), a.nodes, static_cast<long long>(F.rows()), a.out.c_str(), a.force_pN.size());
  return 0;
}
}  // namespace

void AddRbcPhantom(CLI::App& phantom, CommandRunner& run) {
  auto a = std::make_shared<RbcArgs>();
  auto* cmd = phantom.add_subcommand(
      "rbc",
      "Red blood cell (Evans-Fung biconcave shape, volume kept) stretched by optical tweezers along a force "
      "staircase. SI units: lengths in metres, forces in newtons (200 pN = 2e-10 N), mass scaled up for a "
      "1e-4 s time step at 642 nodes (equilibria do not depend on it)");
  cmd->add_option("--nodes", a->nodes, "Node count: 10 * 4^k + 2, k >= 1 (42, 162, 642, 2562, ...)")
      ->capture_default_str();
  cmd->add_option("--out", a->out, "Output directory (scene.json, cell.ply, protocol.json)")->required();
  cmd->add_option("--force-pN", a->force_pN,
                  "Force levels of the staircase, comma separated, in piconewtons (each pulls both ends)")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--diameter-m", a->diameter_m, "Cell diameter (m)")->capture_default_str();
  cmd->add_option("--mass-kg", a->mass_kg, "Total mass (kg), scaled up for numerical convenience")
      ->capture_default_str();
  cmd->add_option("--k-elasticity-N-per-m", a->k_elasticity_N_per_m, "Shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--damping-N-s-per-m", a->damping_N_s_per_m,
                  "Viscous medium per node (N s/m), tuned for settling at 642 nodes")
      ->capture_default_str();
  cmd->add_option("--hold-s", a->hold_s, "Plateau length of each force level (s)")->capture_default_str();
  cmd->add_option("--ramp-s", a->ramp_s, "Ramp between force levels (s)")->capture_default_str();
  cmd->add_option("--time-step-s", a->time_step_s,
                  "Time step (s); default: half the critical time step, rounded down to 1, 2 or 5 x 10^k");
  cmd->callback([a, &run] { run = [a] { return RunRbcPhantom(*a); }; });
}

}  // namespace respira::apps::phantom
