// respira phantom trunk: option parsing only; the phantom is
// phantoms::WriteTrunkPhantom (phantoms/include/respira/phantoms/trunk.h).
#include "respira/phantoms/trunk.h"

#include <memory>
#include <string>

#include "commands/phantom/phantom.h"

namespace respira::apps::phantom {

void AddTrunkPhantom(CLI::App& phantom, CommandRunner& run) {
  struct Args {
    std::string out;
    std::string posture;
    phantoms::TrunkOptions o;
  };
  auto a = std::make_shared<Args>();
  a->posture = phantoms::PostureName(a->o.posture);
  auto* cmd = phantom.add_subcommand("trunk",
                                     "The generic trunk (the source paper's Figure 4): fixed spine, hinged "
                                     "rigid ribs tied to a sternum, muscular "
                                     "diaphragm dome, elastic abdomen (incompressible compartment with the "
                                     "dome), lung and skin layers; one breath");
  cmd->add_option("--out", a->out, "Output directory (scene.json and the meshes, PLY in metres)")->required();
  cmd->add_option("--height-m", a->o.height_m, "Trunk height, pelvic floor to the first rib (m)")
      ->capture_default_str();
  cmd->add_option("--width-m", a->o.width_m, "Lateral extent of the lowest ribs (m)")->capture_default_str();
  cmd->add_option("--depth-m", a->o.depth_m, "Antero-posterior extent of the lowest ribs (m)")
      ->capture_default_str();
  cmd->add_option("--ribs", a->o.ribs, "Number of rib pairs (2..24)")->capture_default_str();
  cmd->add_option("--mean-edge-m", a->o.mean_edge_m, "Target mean edge of the meshes (m)")
      ->capture_default_str();
  cmd->add_option(
         "--posture", a->posture,
         "supine (gravity -y), upright (gravity -z) or none. The rest shape is balanced only without "
         "gravity: under supine or upright gravity the dome and the ribs sag and the run may stop early")
      ->capture_default_str();
  cmd->add_option("--duration-s", a->o.duration_s, "Simulated duration (s)")->capture_default_str();
  cmd->add_option("--period-s", a->o.period_s, "Breathing period (s)")->capture_default_str();
  cmd->add_option("--contraction-s", a->o.contraction_s, "Diaphragm contraction phase (s)")
      ->capture_default_str();
  cmd->add_option("--relaxation-s", a->o.relaxation_s, "Diaphragm relaxation phase (s)")
      ->capture_default_str();
  cmd->add_option("--activation-peak", a->o.activation_peak, "Peak activation in [0, 1]")
      ->capture_default_str();
  cmd->add_option("--diaphragm-k-N-per-m", a->o.diaphragm_k_N_per_m,
                  "Contraction stiffness per fibre segment at full activation (N/m)")
      ->capture_default_str();
  cmd->add_option("--max-contraction", a->o.max_contraction, "Fibre target shortening in [0, 1)")
      ->capture_default_str();
  cmd->add_option("--abdomen-k-N-per-m", a->o.abdomen_k_N_per_m,
                  "Abdomen shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--diaphragm-k-elasticity-N-per-m", a->o.diaphragm_k_elasticity_N_per_m,
                  "Diaphragm shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--sternum-link-k-N-per-m", a->o.sternum_link_k_N_per_m,
                  "Stiffness of each costal link (rib end to sternum or rib above, 4 per rib end) (N/m)")
      ->capture_default_str();
  cmd->add_option("--rim-link-k-N-per-m", a->o.rim_link_k_N_per_m,
                  "Stiffness of each link from a diaphragm rim vertex to the nearest rib (N/m)")
      ->capture_default_str();
  cmd->add_option("--bucket-handle-deg", a->o.bucket_handle_deg,
                  "Lowest rib's hinge axis turned from lateral towards antero-posterior, graded from 0 at the first "
                  "rib (degrees; 0: pump handle only)")
      ->capture_default_str();
  cmd->add_option("--apposition-link-k-N-per-m", a->o.apposition_link_k_N_per_m,
                  "Stiffness of each link from a vertex of the diaphragm's zone of apposition to the nearest rib "
                  "(N/m; 0: none)")
      ->capture_default_str();
  cmd->add_option(
         "--tendon-k-N-per-m", a->o.tendon_k_N_per_m,
         "Total stiffness of the links from the dome's apex ring to the mediastinum, shared equally (N/m)")
      ->capture_default_str();
  cmd->add_option("--wall-k-N-per-m", a->o.wall_k_N_per_m,
                  "Total stiffness of the abdominal wall's LAFs towards its rest shape, shared equally by "
                  "its free vertices (N/m)")
      ->capture_default_str();
  cmd->add_option("--damping-time-s", a->o.damping_time_s,
                  "Viscous time constant m_i / c_i of the medium (s)")
      ->capture_default_str();
  cmd->add_flag("--lung-mechanics", a->o.lung_mechanics,
               "Give the lungs their own pressure: P_pl = -R Q - (V - V0) / C_L on the ribs and the diaphragm "
               "(off by default)");
  cmd->add_option("--lung-compliance-m3-per-Pa", a->o.lung_compliance_m3_per_Pa,
                  "Lung compliance C_L with --lung-mechanics (m^3/Pa; default 0.2 L/cmH2O)")
      ->capture_default_str();
  cmd->add_option("--lung-resistance-Pa-s-per-m3", a->o.lung_resistance_Pa_s_per_m3,
                  "Airway resistance R with --lung-mechanics (Pa s/m^3; default 2 cmH2O/(L/s))")
      ->capture_default_str();
  cmd->add_option("--lung-rest-pleural-pressure-Pa", a->o.lung_rest_pleural_pressure_Pa,
                  "Pleural pressure at rest with --lung-mechanics; sets V0 (Pa; default -5 cmH2O)")
      ->capture_default_str();
  cmd->add_option("--time-step-s", a->o.time_step_s,
                  "Time step (s); default (0): 1 ms, or the critical time step at rest if that is smaller")
      ->capture_default_str();
  cmd->callback([a, &run] {
    run = [a] {
      a->o.posture = PostureOption(a->posture);
      a->o.progress = TerminalProgress("phantom trunk");
      return RunPhantom(a->out,
                        [a](const std::string& dir) { return phantoms::WriteTrunkPhantom(a->o, dir).scene; });
    };
  });
}

}  // namespace respira::apps::phantom
