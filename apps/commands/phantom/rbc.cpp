// respira phantom rbc: option parsing only; the phantom is
// phantoms::WriteRbcPhantom (phantoms/include/respira/phantoms/rbc.h).
#include "respira/phantoms/rbc.h"

#include <memory>
#include <string>

#include "commands/phantom/phantom.h"

namespace respira::apps::phantom {

void AddRbcPhantom(CLI::App& phantom, CommandRunner& run) {
  struct Args {
    std::string out;
    phantoms::RbcOptions o;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = phantom.add_subcommand(
      "rbc",
      "Red blood cell (Evans-Fung biconcave shape, volume kept) stretched by optical tweezers along a force "
      "staircase. SI units: lengths in metres, forces in newtons (200 pN = 2e-10 N), mass scaled up for a "
      "1e-4 s time step at 642 nodes (equilibria do not depend on it)");
  cmd->add_option("--nodes", a->o.nodes, "Node count: 10 * 4^k + 2, k >= 1 (42, 162, 642, 2562, ...)")
      ->capture_default_str();
  cmd->add_option("--out", a->out, "Output directory (scene.json, cell.ply, protocol.json)")->required();
  cmd->add_option("--force-pN", a->o.force_pN,
                  "Force levels of the staircase, comma separated, in piconewtons (each pulls both ends)")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--diameter-m", a->o.diameter_m, "Cell diameter (m)")->capture_default_str();
  cmd->add_option("--mass-kg", a->o.mass_kg, "Total mass (kg), scaled up for numerical convenience")
      ->capture_default_str();
  cmd->add_option("--k-elasticity-N-per-m", a->o.k_elasticity_N_per_m,
                  "Shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--stiffening-strain", a->o.stiffening_strain,
                  "Strain stiffening of the shape memory, e0 of k(e) = k (1 + (e/e0)^2); 0: linear")
      ->capture_default_str();
  cmd->add_option("--membrane-youngs-modulus-times-thickness-N-per-m",
                  a->o.membrane_youngs_modulus_times_thickness_N_per_m,
                  "Membrane law beside the shape memory: surface Young's modulus times thickness (N/m); 0: none")
      ->capture_default_str();
  cmd->add_option("--membrane-poisson-ratio", a->o.membrane_poisson_ratio, "Poisson ratio of the membrane law")
      ->capture_default_str();
  // Micrometres on the command line, as bead sizes are quoted; metres inside.
  auto* bead = cmd->add_option_function<double>(
      "--bead-diameter-um", [a](double um) { a->o.bead_diameter_m = um * 1e-6; },
      "Diameter of the tweezers' beads, the contact patch at each end (um)");
  bead->default_str("4");
  cmd->add_option("--damping-N-s-per-m", a->o.damping_N_s_per_m,
                  "Viscous medium per node (N s/m), tuned for settling at 642 nodes")
      ->capture_default_str();
  cmd->add_option("--hold-s", a->o.hold_s, "Plateau length of each force level (s)")->capture_default_str();
  cmd->add_option("--ramp-s", a->o.ramp_s, "Ramp between force levels (s)")->capture_default_str();
  cmd->add_option("--time-step-s", a->o.time_step_s,
                  "Time step (s); default: half the critical time step, rounded down to 1, 2 or 5 x 10^k");
  cmd->callback([a, &run] {
    run = [a] {
      a->o.progress = TerminalProgress("phantom rbc");
      return RunPhantom(a->out, [a](const std::string& dir) { return phantoms::WriteRbcPhantom(a->o, dir); });
    };
  });
}

}  // namespace respira::apps::phantom
