// respira phantom sphere: option parsing only; the phantom is
// phantoms::WriteSpherePhantom (phantoms/include/respira/phantoms/sphere.h).
#include "respira/phantoms/sphere.h"

#include <memory>
#include <string>

#include "commands/phantom/phantom.h"

namespace respira::apps::phantom {

void AddSpherePhantom(CLI::App& phantom, CommandRunner& run) {
  struct Args {
    std::string out;
    phantoms::SphereOptions o;
  };
  auto a = std::make_shared<Args>();
  auto* cmd =
      phantom.add_subcommand("sphere", "Elastic incompressible icosphere under gravity and a local push");
  cmd->add_option("--nodes", a->o.nodes, "Node count: 10 * 4^k + 2 (642, 2562, 10242, 40962, ...)")
      ->capture_default_str();
  cmd->add_option("--out", a->out, "Output directory (scene.json, sphere.ply in metres)")->required();
  cmd->add_option("--radius-m", a->o.radius_m, "Radius (m)")->capture_default_str();
  cmd->add_option("--mass-kg", a->o.mass_kg, "Total mass (kg)")->capture_default_str();
  cmd->add_option("--k-elasticity-N-per-m", a->o.k_elasticity_N_per_m,
                  "Shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--damping-time-s", a->o.damping_time_s,
                  "Viscous time constant m_i / c_i of the medium (s)")
      ->capture_default_str();
  cmd->add_option("--push-N", a->o.push_N, "Total sideways push on the patch (N); default 0.2 * 642 / nodes")
      ->capture_default_str();
  cmd->add_option("--duration-s", a->o.duration_s, "Simulated duration (s)")->capture_default_str();
  cmd->add_option("--time-step-s", a->o.time_step_s,
                  "Time step (s); default: half the critical time step, rounded down to 1, 2 or 5 x 10^k");
  cmd->callback([a, &run] {
    run = [a] {
      a->o.progress = TerminalProgress("phantom sphere");
      return RunPhantom(a->out,
                        [a](const std::string& dir) { return phantoms::WriteSpherePhantom(a->o, dir); });
    };
  });
}

}  // namespace respira::apps::phantom
