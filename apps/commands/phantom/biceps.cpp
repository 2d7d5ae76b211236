// respira phantom biceps: option parsing only; the phantom is
// phantoms::WriteBicepsPhantom (phantoms/include/respira/phantoms/biceps.h).
#include "respira/phantoms/biceps.h"

#include <memory>
#include <string>

#include "commands/phantom/phantom.h"

namespace respira::apps::phantom {

void AddBicepsPhantom(CLI::App& phantom, CommandRunner& run) {
  struct Args {
    std::string out;
    std::string posture;
    phantoms::BicepsOptions o;
  };
  auto a = std::make_shared<Args>();
  a->posture = phantoms::PostureName(a->o.posture);
  auto* cmd = phantom.add_subcommand(
      "biceps",
      "The biceps example (the source paper's Figure 3): fixed scapula and humerus, an incompressible "
      "muscular "
      "biceps pulling a rigid forearm hinged at the elbow, a hand of rigid bones tied by elastic links; one "
      "contraction / relaxation cycle");
  cmd->add_option("--out", a->out, "Output directory (scene.json and the meshes, PLY in metres)")->required();
  cmd->add_option(
         "--posture", a->posture,
         "upright (gravity -z), supine (gravity -y) or none. Gravity lowers the forearm on relaxation: "
         "only upright is balanced (supine over-flexes; without gravity the forearm stays up and the "
         "run may stop early)")
      ->capture_default_str();
  cmd->add_option("--mean-edge-m", a->o.mean_edge_m, "Target edge of the biceps mesh (m), 0.002..0.02")
      ->capture_default_str();
  cmd->add_option("--duration-s", a->o.duration_s, "Simulated duration (s); negative: one period")
      ->capture_default_str();
  cmd->add_option("--period-s", a->o.period_s, "Activation period (s)")->capture_default_str();
  cmd->add_option("--contraction-s", a->o.contraction_s, "Contraction phase of the biceps (s)")
      ->capture_default_str();
  cmd->add_option("--relaxation-s", a->o.relaxation_s, "Relaxation phase of the biceps (s)")
      ->capture_default_str();
  cmd->add_option("--activation-peak", a->o.activation_peak, "Peak activation in [0, 1]")
      ->capture_default_str();
  cmd->add_option("--biceps-mass-kg", a->o.biceps_mass_kg, "Biceps mass (kg)")->capture_default_str();
  cmd->add_option("--biceps-k-elasticity-N-per-m", a->o.biceps_k_elasticity_N_per_m,
                  "Biceps shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--biceps-k-N-per-m", a->o.biceps_k_N_per_m,
                  "Contraction stiffness per fibre segment at full activation (N/m)")
      ->capture_default_str();
  cmd->add_option("--max-contraction", a->o.max_contraction, "Fibre target shortening in [0, 1)")
      ->capture_default_str();
  cmd->add_option("--forearm-mass-kg", a->o.forearm_mass_kg, "Forearm mass, radius + ulna (kg)")
      ->capture_default_str();
  cmd->add_option("--carpus-mass-kg", a->o.carpus_mass_kg, "Carpus mass (kg)")->capture_default_str();
  cmd->add_option("--finger-mass-kg", a->o.finger_mass_kg, "Mass of each finger (kg)")->capture_default_str();
  cmd->add_option("--tendon-k-N-per-m", a->o.tendon_k_N_per_m,
                  "Stiffness of each link from a distal biceps cap vertex to the radial tuberosity (N/m)")
      ->capture_default_str();
  cmd->add_option("--hand-link-k-N-per-m", a->o.hand_link_k_N_per_m,
                  "Stiffness of each hand link, 4 per bone: carpus to forearm, finger to carpus (N/m)")
      ->capture_default_str();
  cmd->add_option(
         "--fascia-k-N-per-m", a->o.fascia_k_N_per_m,
         "Stiffness of each fascia link, posterior biceps vertex to the humerus at its rest distance (N/m)")
      ->capture_default_str();
  cmd->add_option("--damping-time-s", a->o.damping_time_s,
                  "Viscous time constant m_i / c_i of the medium (s)")
      ->capture_default_str();
  cmd->add_option("--time-step-s", a->o.time_step_s,
                  "Time step (s); default (0): a quarter of the critical time step at rest, rounded down")
      ->capture_default_str();
  cmd->callback([a, &run] {
    run = [a] {
      a->o.posture = PostureOption(a->posture);
      a->o.progress = TerminalProgress("phantom biceps");
      return RunPhantom(a->out,
                        [a](const std::string& dir) { return phantoms::WriteBicepsPhantom(a->o, dir); });
    };
  });
}

}  // namespace respira::apps::phantom
