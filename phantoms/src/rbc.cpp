// The red blood cell phantom: see rbc.h.
#include "respira/phantoms/rbc.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "respira/phantoms/rbc_shapes.h"
#include "respira/sim/geometry.h"
#include "scene_json.h"

namespace respira::phantoms {

using namespace internal;

bool RbcOptions::IsValid(std::string* error) const {
  return NoOptionError(
      [&] {
        Require(sim::IcosphereSubdivisionsForNodes(nodes) >= 1, "nodes",
                "the cell is an icosphere with 10 * 4^k + 2 nodes, k >= 1; " + std::to_string(nodes) +
                    " is not one of them (valid: " + ValidIcosphereNodes().substr(4) + ", ...)");
        auto positive = [](double v) { return v > 0 && std::isfinite(v); };
        Require(positive(diameter_m), "diameter_m", "must be positive and finite");
        Require(positive(mass_kg), "mass_kg", "must be positive and finite");
        Require(positive(k_elasticity_N_per_m), "k_elasticity_N_per_m", "must be positive and finite");
        Require(stiffening_strain >= 0 && std::isfinite(stiffening_strain), "stiffening_strain",
                "must be >= 0 (0: linear shape memory) and finite");
        Require(membrane_youngs_modulus_times_thickness_N_per_m >= 0 &&
                    std::isfinite(membrane_youngs_modulus_times_thickness_N_per_m),
                "membrane_youngs_modulus_times_thickness_N_per_m", "must be >= 0 (0: no membrane) and finite");
        Require(membrane_poisson_ratio > -1 && membrane_poisson_ratio <= 0.5, "membrane_poisson_ratio",
                "must be in (-1, 0.5]");
        // A bead wider than the cell would hold it all: no stretching.
        Require(positive(bead_diameter_m) && bead_diameter_m < diameter_m, "bead_diameter_m",
                "must be positive and less than the cell's diameter");
        Require(damping_N_s_per_m >= 0 && std::isfinite(damping_N_s_per_m), "damping_N_s_per_m",
                "must be >= 0 and finite");
        Require(positive(hold_s), "hold_s", "must be positive and finite");
        Require(positive(ramp_s), "ramp_s", "must be positive and finite");
        Require(time_step_s >= 0 && std::isfinite(time_step_s), "time_step_s", "must be >= 0 (0: automatic)");
        Require(!force_pN.empty(), "force_pN", "give at least one force level");
        for (double f : force_pN)
          Require(f >= 0 && std::isfinite(f), "force_pN", "force levels must be finite and >= 0 (pN)");
      },
      error);
}

PhantomScene MakeRbcPhantom(const RbcOptions& a) {
  ThrowIfInvalid(a);
  SceneAssembler scene(a.progress);
  scene.Progress(0.0, "meshing");
  const double max_pN = *std::max_element(a.force_pN.begin(), a.force_pN.end());
  Eigen::MatrixX3d V;
  sim::MatrixX3i F;
  MakeEvansFungCell(sim::IcosphereSubdivisionsForNodes(a.nodes), a.diameter_m, &V, &F);
  const Json mesh = scene.Mesh("cell", V, F);
  scene.Progress(0.3, "building the scene");

  const double R = 0.5 * a.diameter_m;
  const double patch_radius_m = 0.5 * a.bead_diameter_m;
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
    levels.push_back(O{{"force_pN", a.force_pN[k]},
                       {"force_N", a.force_pN[k] * 1e-12},
                       {"plateau_start_s", t},
                       {"plateau_end_s", t + a.hold_s}});
    t += a.hold_s;
    events.push_back(Json::array({t, factor}));
  }
  const double duration_s = t;
  auto tweezer = [&](const std::string& name, double side) {
    return O{{"type", "local_force"},
             {"name", name},
             {"elements", WithinSphere("cell", Eigen::Vector3d(side * R, 0, 0), patch_radius_m)},
             {"total_force_N", Vec3(side * max_N, 0.0, 0.0)},
             {"events", events}};
  };
  Json s = SceneHeader("", duration_s, Eigen::Vector3d::Zero(), false);
  Json cell = ElasticRegion("cell", mesh, a.mass_kg, a.k_elasticity_N_per_m, a.damping_N_s_per_m, true);
  if (a.stiffening_strain > 0) cell["stiffening_strain"] = a.stiffening_strain;
  if (a.membrane_youngs_modulus_times_thickness_N_per_m > 0)
    cell["membrane"] = O{{"youngs_modulus_times_thickness_N_per_m", a.membrane_youngs_modulus_times_thickness_N_per_m},
                         {"poisson_ratio", a.membrane_poisson_ratio},
                         {"bending_modulus_N_m", 0.0}};
  s["regions"] = Json::array({cell});
  s["compartments"] = Json::array({Compartment("cell", {"cell"})});
  s["loads"] = Json::array({tweezer("tweezer_plus", 1.0), tweezer("tweezer_minus", -1.0)});
  s["monitors"] = O{{"track", Json::array({TrackNearest("x_plus", "cell", Eigen::Vector3d(R, 0, 0)),
                                           TrackNearest("x_minus", "cell", Eigen::Vector3d(-R, 0, 0)),
                                           TrackNearest("y_plus", "cell", Eigen::Vector3d(0, R, 0)),
                                           TrackNearest("y_minus", "cell", Eigen::Vector3d(0, -R, 0))})}};
  scene.Progress(0.4, "loading the scene for its critical time step");
  const double time_step_s = a.time_step_s > 0 ? a.time_step_s : scene.StableTimeStep(s);
  std::ostringstream description;
  description << "respira phantom rbc: Evans-Fung biconcave red blood cell, " << a.diameter_m << " m across, "
              << a.nodes
              << " nodes, volume kept, stretched along x by equal and opposite optical-tweezers forces on "
                 "patches "
              << a.bead_diameter_m
              << " m across, the beads' (force staircase in protocol.json). SI units: lengths in metres "
                 "(1 um = 1e-6 m), forces in newtons (200 pN = 2e-10 N), time step "
              << time_step_s << " s. The mass (" << a.mass_kg
              << " kg) is scaled up from a real cell's ~1e-13 kg for numerical convenience: the equilibrium "
                 "under each force level does not depend on it. Axial diameter = x_plus.x_m - x_minus.x_m, "
                 "transverse = y_plus.y_m - y_minus.y_m in monitors.csv.";
  s["description"] = description.str();
  PhantomScene out = scene.Finish(
      s, time_step_s,
      "cell.ply: " + std::to_string(a.nodes) + " nodes, " + std::to_string(F.rows()) +
          " triangles, in m; protocol.json: " + std::to_string(a.force_pN.size()) + " force levels");
  const Json protocol = O{
      {"format", "respira-rbc-protocol"},
      {"description",
       "Force staircase of the scene: read the equilibrium diameters at the end of each plateau "
       "(forces in N and pN, times in s, lengths in m)."},
      {"diameter_m", a.diameter_m},
      {"bead_diameter_m", a.bead_diameter_m},
      {"contact_patch_radius_m", patch_radius_m},
      {"axial_diameter", O{{"plus", "x_plus.x_m"}, {"minus", "x_minus.x_m"}}},
      {"transverse_diameter", O{{"plus", "y_plus.y_m"}, {"minus", "y_minus.y_m"}}},
      {"volume_column", "cell.volume_m3"},
      {"levels", levels},
  };
  out.files.push_back({"protocol.json", protocol.dump(2) + "\n"});
  return out;
}

PhantomScene WriteRbcPhantom(const RbcOptions& options, const std::string& dir) {
  PhantomScene scene = MakeRbcPhantom(options);
  WritePhantomScene(scene, dir);
  return scene;
}

}  // namespace respira::phantoms
