// respira phantom trunk: option parsing only; the phantom is
// phantoms::WriteTrunkPhantom (phantoms/include/respira/phantoms/trunk.h).
#include "respira/phantoms/trunk.h"

#include <memory>
#include <string>

#include "commands/phantom/phantom.h"
#include "respira/data_io/error.h"

namespace respira::apps::phantom {

void AddTrunkPhantom(CLI::App& phantom, CommandRunner& run) {
  struct Args {
    std::string out;
    std::string posture;
    std::string tissue;
    phantoms::TrunkOptions o;
  };
  auto a = std::make_shared<Args>();
  a->posture = phantoms::PostureName(a->o.posture);
  a->tissue = phantoms::TrunkTissueName(a->o.tissue);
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
  cmd->add_option("--tissue", a->tissue,
                  "Tissue law of the diaphragm and the abdomen: shape_memory (the paper's model) or membrane "
                  "(physical moduli, stiffnesses per unit length and area, no springs anchored in space)")
      ->capture_default_str();
  cmd->add_option("--diaphragm-youngs-modulus-times-thickness-N-per-m",
                  a->o.diaphragm_youngs_modulus_times_thickness_N_per_m,
                  "With --tissue membrane: the dome's surface Young's modulus Et (N/m)")
      ->capture_default_str();
  cmd->add_option("--abdomen-youngs-modulus-times-thickness-N-per-m",
                  a->o.abdomen_youngs_modulus_times_thickness_N_per_m,
                  "With --tissue membrane: the abdominal wall's surface Young's modulus Et (N/m)")
      ->capture_default_str();
  cmd->add_option("--membrane-poisson-ratio", a->o.membrane_poisson_ratio,
                  "With --tissue membrane: the Poisson ratio of both membranes")
      ->capture_default_str();
  cmd->add_option("--diaphragm-bending-modulus-N-m", a->o.diaphragm_bending_modulus_N_m,
                  "With --tissue membrane: the dome's bending modulus D (N m)")
      ->capture_default_str();
  cmd->add_option("--abdomen-bending-modulus-N-m", a->o.abdomen_bending_modulus_N_m,
                  "With --tissue membrane: the abdominal wall's bending modulus D (N m)")
      ->capture_default_str();
  cmd->add_option("--diaphragm-active-tension-N-per-m", a->o.diaphragm_active_tension_N_per_m,
                  "With --tissue membrane: the contraction's tension per unit fibre strain at full activation "
                  "(N/m), split over the fibre segments by their rest lengths and the dome's area")
      ->capture_default_str();
  cmd->add_option("--rim-link-k-N-per-m2", a->o.rim_link_k_N_per_m2,
                  "With --tissue membrane: the stiffness of the dome rim's attachment to the ribs per metre of "
                  "rim (N/m^2), split over the rim links by their share of the rim's length")
      ->capture_default_str();
  cmd->add_flag("--explicit-contraction{false}", a->o.implicit_contraction,
               "Integrate the diaphragm's contraction LAFs explicitly, as the source paper (default: implicitly, "
               "so that their stiffness does not limit the time step)");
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
      if (!phantoms::ParseTrunkTissue(a->tissue, &a->o.tissue))
        throw data_io::IoError("--tissue", "", "expected shape_memory or membrane, got '" + a->tissue + "'");
      a->o.progress = TerminalProgress("phantom trunk");
      return RunPhantom(a->out,
                        [a](const std::string& dir) { return phantoms::WriteTrunkPhantom(a->o, dir).scene; });
    };
  });
}

}  // namespace respira::apps::phantom
