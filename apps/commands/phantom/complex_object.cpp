// respira phantom complex-object: option parsing only; the phantom is
// phantoms::WriteComplexObjectPhantom (phantoms/include/respira/phantoms/complex_object.h).
#include "respira/phantoms/complex_object.h"

#include <memory>
#include <string>

#include "commands/phantom/phantom.h"

namespace respira::apps::phantom {

void AddComplexObjectPhantom(CLI::App& phantom, CommandRunner& run) {
  struct Args {
    std::string out;
    std::string posture;
    phantoms::ComplexObjectOptions o;
  };
  auto a = std::make_shared<Args>();
  a->posture = phantoms::PostureName(a->o.posture);
  auto* cmd = phantom.add_subcommand("complex-object",
                                     "The source paper's Figure 2: a muscular region (left), a fixed rigid "
                                     "band (centre) and an elastic region "
                                     "(right) closing one incompressible compartment, enveloped by a skin "
                                     "layer; the muscle contracts and relaxes "
                                     "(equal phases) and the remote elastic region bulges");
  cmd->add_option("--out", a->out, "Output directory (scene.json and the meshes, PLY in metres)")->required();
  cmd->add_option("--length-m", a->o.length_m, "Body extent along x, the fibre direction (m)")
      ->capture_default_str();
  cmd->add_option("--width-m", a->o.width_m, "Body extent along y (m)")->capture_default_str();
  cmd->add_option("--height-m", a->o.height_m, "Body extent along z (m)")->capture_default_str();
  cmd->add_option("--bone-length-m", a->o.bone_length_m, "x extent of the rigid centre band (m)")
      ->capture_default_str();
  cmd->add_option("--nodes", a->o.nodes, "Body node count: 10 * 4^k + 2, k >= 1 (162, 642, 2562, ...)")
      ->capture_default_str();
  cmd->add_option("--skin-offset-m", a->o.skin_offset_m, "Skin layer distance outside the body (m)")
      ->capture_default_str();
  cmd->add_option("--posture", a->posture, "supine (gravity -y), upright (gravity -z) or none")
      ->capture_default_str();
  cmd->add_option("--density-kg-per-m3", a->o.density_kg_per_m3,
                  "Density of the body (kg/m^3), for the masses")
      ->capture_default_str();
  cmd->add_option("--muscle-k-elasticity-N-per-m", a->o.muscle_k_elasticity_N_per_m,
                  "Muscle shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--tissue-k-elasticity-N-per-m", a->o.tissue_k_elasticity_N_per_m,
                  "Elastic tissue shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--muscle-k-N-per-m", a->o.muscle_k_N_per_m,
                  "Contraction stiffness per fibre segment at full activation (N/m)")
      ->capture_default_str();
  cmd->add_option("--max-contraction", a->o.max_contraction, "Fibre target shortening in [0, 1)")
      ->capture_default_str();
  cmd->add_option("--activation-peak", a->o.activation_peak, "Peak activation in [0, 1]")
      ->capture_default_str();
  cmd->add_option("--period-s", a->o.period_s, "Activation period (s)")->capture_default_str();
  cmd->add_option("--contraction-s", a->o.contraction_s, "Contraction phase (s)")->capture_default_str();
  cmd->add_option("--relaxation-s", a->o.relaxation_s,
                  "Relaxation phase (s); default (0): equal to --contraction-s");
  cmd->add_option("--duration-s", a->o.duration_s, "Simulated duration (s); default (0): one period");
  cmd->add_option("--damping-time-s", a->o.damping_time_s,
                  "Viscous time constant m_i / c_i of the medium (s)")
      ->capture_default_str();
  cmd->add_option(
      "--time-step-s", a->o.time_step_s,
      "Time step (s); default (0): a quarter of the critical time step at rest, rounded down to 1, 2 or "
      "5 x 10^k");
  cmd->callback([a, &run] {
    run = [a] {
      a->o.posture = PostureOption(a->posture);
      a->o.progress = TerminalProgress("phantom complex-object");
      return RunPhantom(
          a->out, [a](const std::string& dir) { return phantoms::WriteComplexObjectPhantom(a->o, dir); });
    };
  });
}

}  // namespace respira::apps::phantom
