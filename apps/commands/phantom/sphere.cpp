// respira phantom sphere: see the comment above Run*Phantom.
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

namespace respira::apps::phantom {

namespace {

using O = Json::object_t;

struct SphereArgs {
  int nodes = 642;
  std::string out;
  double radius_m = 0.05;
  double mass_kg = 0.1;
  double k_elasticity_N_per_m = 1000.0;
  double damping_time_s = 0.05;
  double push_N = 0.0;  // 0: 0.2 N * 642 / nodes
  double duration_s = 1.0;
  double time_step_s = 0.0;  // 0: chosen from the critical time step
};


// An elastic, incompressible icosphere falling under gravity in a viscous
// medium, pushed sideways on a patch around (R, 0, 0): the push ramps up from
// 0.1 s to 0.3 s, holds until 0.6 s and is released by 0.8 s, so a run shows
// loading, holding and recovery. The mesh is written in millimetres
// (exercising the unit conversion of scene files).
//
// Resolution: the total mass and the viscous time constant tau = m_i / c_i
// are the same for every node count (c_i = (mass / nodes) / tau), so gravity
// only translates the body (terminal velocity g tau). The shape-memory
// stiffness k is per node; at a fixed k the body's stiffness against a broad
// push falls roughly as 1 / nodes (measured: the indentation grows about 4x
// from 642 to 2562 nodes), so the default push is 0.2 N * 642 / nodes, which
// keeps the indentation of the same order at every resolution. (Scaling k
// with the node count instead would shrink the stable time step as 1 / nodes.)
int RunSpherePhantom(const SphereArgs& a) {
  const int level = sim::IcosphereSubdivisionsForNodes(a.nodes);
  if (level < 0)
    throw data_io::IoError("--nodes", "",
                           "an icosphere has 10 * 4^k + 2 nodes; " + std::to_string(a.nodes) +
                               " is not one of them (valid: " + ValidIcosphereNodes() + ", ...)");
  if (!(a.radius_m > 0) || !(a.mass_kg > 0) || !(a.k_elasticity_N_per_m >= 0) || !(a.damping_time_s > 0) ||
      !(a.duration_s >= 0) || !(a.time_step_s >= 0) || !std::isfinite(a.push_N))
    throw data_io::IoError("command line", "", "phantom parameters must be positive and finite");
  data_io::MakeDirectories(a.out);
  Eigen::MatrixX3d V;
  sim::MatrixX3i F;
  sim::MakeIcosphere(level, a.radius_m, Eigen::Vector3d::Zero(), &V, &F);
  data_io::Mesh mesh;
  mesh.V = V * 1000.0;
  mesh.F = F;
  mesh.unit = data_io::LengthUnit::kMillimetre;
  data_io::WriteMesh(a.out + "/sphere.ply", mesh);

  const double R = a.radius_m;
  const double push_N = a.push_N != 0.0 ? a.push_N : 0.2 * 642.0 / a.nodes;
  const double damping = a.mass_kg / a.nodes / a.damping_time_s;
  // Arrays are spelled Json::array(...) and objects Json::object(...): braced
  // initialisers alone are ambiguous for one-element arrays.
  Json region = O{{"name", "sphere"},
                  {"kind", "elastic"},
                  {"mesh", O{{"file", "sphere.ply"}, {"units", "mm"}}},
                  {"mass_kg", a.mass_kg},
                  {"k_elasticity_N_per_m", a.k_elasticity_N_per_m},
                  {"damping_N_s_per_m", damping},
                  {"closed", true}};
  Json compartment = O{{"name", "sphere"}, {"regions", Json::array({"sphere"})}, {"tolerance_relative", 1e-12}};
  Json push = O{{"type", "local_force"},
                {"name", "push"},
                {"elements", O{{"region", "sphere"},
                               {"within_sphere", O{{"centre_m", Json::array({R, 0.0, 0.0})}, {"radius_m", 0.35 * R}}}}},
                {"total_force_N", Json::array({-push_N, 0.0, 0.0})},
                {"events", Json::array({Json::array({0.0, 0.0}), Json::array({0.1, 0.0}), Json::array({0.3, 1.0}),
                                        Json::array({0.6, 1.0}), Json::array({0.8, 0.0})})}};
  Json track = Json::array(
      {O{{"name", "pushed"}, {"region", "sphere"}, {"nearest_to_m", Json::array({R, 0.0, 0.0})}},
       O{{"name", "top"}, {"region", "sphere"}, {"nearest_to_m", Json::array({0.0, 0.0, R})}}});
  Json scene = O{
      {"format", "respira-scene"},
      {"version", data_io::kSceneFormatVersion},
      {"description", "respira phantom sphere: elastic incompressible icosphere of " + std::to_string(a.nodes) +
                          " nodes falling under gravity in a viscous medium, pushed sideways on a patch"},
      {"simulation", O{{"time_step_s", 1e-4}, {"duration_s", a.duration_s}, {"integrator", "symplectic_euler"},
                       {"threads", 1}}},
      {"environment", O{{"gravity_m_per_s2", Json::array({0.0, 0.0, -9.81})}}},
      {"regions", Json::array({region})},
      {"compartments", Json::array({compartment})},
      {"loads", Json::array({push})},
      {"monitors", O{{"track", track}}},
  };
  WritePhantomScene(scene, a.out, a.time_step_s);
  std::printf("wrote %s/sphere.ply (%d nodes, %lld triangles, in mm)\n", a.out.c_str(), a.nodes,
              static_cast<long long>(F.rows()));
  return 0;
}
}  // namespace

void AddSpherePhantom(CLI::App& phantom, CommandRunner& run) {
  auto a = std::make_shared<SphereArgs>();
  auto* cmd = phantom.add_subcommand("sphere", "Elastic incompressible icosphere under gravity and a local push");
  cmd->add_option("--nodes", a->nodes, "Node count: 10 * 4^k + 2 (642, 2562, 10242, 40962, ...)")
      ->capture_default_str();
  cmd->add_option("--out", a->out, "Output directory (scene.json, sphere.ply)")->required();
  cmd->add_option("--radius-m", a->radius_m, "Radius (m)")->capture_default_str();
  cmd->add_option("--mass-kg", a->mass_kg, "Total mass (kg)")->capture_default_str();
  cmd->add_option("--k-elasticity-N-per-m", a->k_elasticity_N_per_m, "Shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--damping-time-s", a->damping_time_s,
                  "Viscous time constant m_i / c_i of the medium (s)")
      ->capture_default_str();
  cmd->add_option("--push-N", a->push_N, "Total sideways push on the patch (N); default 0.2 * 642 / nodes")->capture_default_str();
  cmd->add_option("--duration-s", a->duration_s, "Simulated duration (s)")->capture_default_str();
  cmd->add_option("--time-step-s", a->time_step_s,
                  "Time step (s); default: half the critical time step, rounded down to 1, 2 or 5 x 10^k");
  cmd->callback([a, &run] { run = [a] { return RunSpherePhantom(*a); }; });
}

}  // namespace respira::apps::phantom
