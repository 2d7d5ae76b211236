#pragma once
// The generic trunk (`respira phantom trunk`, the source paper's Figure 4),
// RAS, metres; z = 0 is the diaphragm rim. Geometry in trunk_shapes.h. Parts:
//  - spine: fixed rigid box along z, posterior;
//  - ribs: N pairs of free rigid box tubes along half ellipses from the spine
//    to the front, sloping down anteriorly by 0.1 height, each hinged to the
//    spine at its posterior end about the horizontal tangent of its neck
//    (pump handle: elevation swings the anterior end up and forward), turned
//    towards antero-posterior for the lower ribs with bucket_handle_deg
//    (bucket handle: the lateral parts rise and move out); the
//    anterior ends of the first min(7, N) pairs are tied by elastic links
//    (the four end-cap vertices) to a free rigid sternum, the others to the
//    rib above (the costal margin): the paper's "elastic joints along the
//    sternum", which set the cage's stiffness;
//  - diaphragm: a muscular dome (apex 0.12 height above the rim), its rim
//    vertices tied by elastic links to the nearest rib, contracting along
//    rim-to-apex fibres (rims: the dome's boundary and the ring within 0.2 of
//    the apex in normalised radius) with a periodic activation; the apex
//    ring hangs by soft links from a fixed "mediastinum" column (the central
//    tendon's attachment to the pericardium), which gives the dome's centre
//    its recoil: the ring-based shape memory alone hardly resists a
//    flattened dome (without these links the apex stayed 4.7 mm, 22% of its
//    descent, down after relaxation);
//  - abdomen: elastic, closing the dome from below (shared rim vertices),
//    its pelvic floor (lowest 3 cm) and posterior wall fixed, the rest of its
//    wall held by LAFs towards its rest shape; compartment
//    "abdomen_compartment" = diaphragm + abdomen, incompressible;
//    With apposition_link_k_N_per_m > 0 the dome's lateral part (the zone
//    of apposition) is linked to the nearest ribs too;
//  - layers: "lungs" (a closed surface above the dome inside the ribs,
//    following the ribs, the diaphragm and the mediastinum, whose column
//    lies beneath the lung apex; lungs.volume_m3 is the lung volume; with
//    lung_mechanics the end-expiratory lungs, 2.8 L, see trunk.cpp) and
//    "skin" (open at the neck, following the ribs, the sternum, which
//    reaches above the skin's top at the front, and the abdomen). Every
//    layer node is bound at its rest distance and starts exactly at its mesh
//    position (sim::BindLayer refuses a node it cannot bind so).
//  - meshes: rings of near-equilateral triangles with a mean edge at most
//    mean_edge_m (MakeMappedSphereRings and MakeSkinSurface).
// The contraction LAFs are integrated implicitly by default (lumping 1, the
// explicit breath to 0.01 mm apex descent): a 2x stiffer diaphragm
// completes a breath at 1 ms, and the trunk's step limit (about 1.5 ms) is
// then the sternum's costal links (BENCHMARKS.md).
// Posture: none by default. Under gravity (supine, upright) the rest shape
// is not an equilibrium (nothing pre-stresses it): in supine the free ribs
// sag by about 8 mm and the dome, held against shear only by its local shape
// memory and the soft tendon links, slides posteriorly by centimetres; the
// lung layer then folds and the run stops at about 3 s (measured
// 2026-12-13). `respira rest-shape` (registration/rest_shape_scene.h) does
// not yet give this trunk a rest shape (2026-12-21, 20 mm mesh, settling
// damping 30/s): supine, the first settling run stops at 1.37 s on a
// geometric fold of the lung layer over the diaphragm; upright, the second
// iteration's first step moves a diaphragm node 23 mm.
// Measured with the defaults (2026-12-13; 14.1k nodes: 2864 cavity, 3168
// rigid, lungs 2647, skin 5423; 1 ms step, one 4 s breath): apex down
// 20.0 mm (lowest at 1.5 s) and back to 0.17 mm; anterior abdominal wall out
// 3.5 mm and back; anterior end of the lowest rib up 10.4 mm, of the middle
// rib 3.8 mm; tidal volume 0.50 L (0.03 L above rest at 4 s); compartment
// pressure up to 85 Pa; compartment volume constant to 2e-15 relative;
// tracks lower_rib_R / lower_rib_L (the lowest ribs' lateral points: their x
// difference is the lower cage's transverse diameter). On a
// slow 8 s cycle (20 mm mesh) the volume/pressure loop's area is 0.98, 2.36
// and 5.0 mJ for damping times 0.8, 0.2 and 0.05 s.
#include <string>
#include <vector>

#include "respira/phantoms/phantom.h"

namespace respira::phantoms {

// The tissue law of the diaphragm and the abdomen.
//  - kShapeMemory (default): the source paper's model as measured above:
//    local shape memory per node, contraction stiffness per fibre segment,
//    rim links per vertex, the abdominal wall held by LAFs towards fixed
//    world points and the apex ring by links to the fixed mediastinum.
//  - kMembrane (issue 12 item 2): both on the membrane law (sim/membrane.h)
//    with physical moduli and no shape memory; the contraction given as an
//    active tension per unit fibre strain (N/m) and the rim attachment as a
//    stiffness per metre of rim (N/m^2), both turned into per-segment and
//    per-link stiffnesses from the mesh so that the model does not change
//    with it; no spring anchored in space (no wall LAFs, no tendon links):
//    the abdominal wall recoils by its own elasticity between the fixed
//    pelvic floor, the fixed posterior wall (lumbar spine) and the rim on
//    the ribs, and the dome by its own elasticity between its rim and the
//    abdominal pressure. Measured: see docs/PHYSIOLOGY.md.
enum class TrunkTissue { kShapeMemory, kMembrane };
const char* TrunkTissueName(TrunkTissue tissue);  // "shape_memory", "membrane"
// false for another text.
bool ParseTrunkTissue(const std::string& text, TrunkTissue* tissue);

struct TrunkOptions {
  double height_m = 0.6;      // pelvic floor to the top of the rib cage, [0.3, 1.2]
  double width_m = 0.32;      // lateral extent of the lowest ribs, [0.15, 0.6]
  double depth_m = 0.22;      // antero-posterior extent of the lowest ribs, [0.1, 0.5]
  int ribs = 12;              // rib pairs, 2..24
  double mean_edge_m = 0.01;  // at most depth / 10, at least 2 mm per 0.6 m of height
  Posture posture = Posture::kNone;
  double duration_s = 4.0;
  double period_s = 4.0;
  double contraction_s = 1.5;
  double relaxation_s = 1.5;
  double activation_peak = 1.0;
  double diaphragm_k_N_per_m = 200.0;  // contraction LAF stiffness per fibre segment
  double max_contraction = 0.3;
  double abdomen_k_N_per_m = 5.0;  // abdomen shape memory per node
  double diaphragm_k_elasticity_N_per_m = 5.0;
  double sternum_link_k_N_per_m = 2000.0;  // each costal link (4 per rib end)
  double rim_link_k_N_per_m = 5.0;         // each diaphragm rim link
  // Rib kinematics (issue 12 item 4): each costovertebral hinge axis is the
  // neck's horizontal tangent (pump handle) turned towards antero-posterior
  // by this angle times (i / (ribs - 1))^2, rib i = 0 the first: upper ribs
  // pump, lower ribs bucket-handle (their lateral parts rise and move out).
  double bucket_handle_deg = 0.0;
  // Each link from a vertex of the dome's zone of apposition (outside the
  // end-expiratory lungs' foot, up to 0.05 height above the rim) to the
  // nearest rib; 0: none. Both off by default: with 90 degrees and 5 N/m the
  // lower cage widens by 3.4 mm (20 mm trunk; 0.03 mm without), but the rib
  // ends no longer rise (10 mm: lowest 0.2 mm, middle 0, against 10.4 and
  // 3.8 mm),
  // which the demo and calibration numbers rest on (docs/PHYSIOLOGY.md).
  double apposition_link_k_N_per_m = 0.0;
  double tendon_k_N_per_m = 2.3;           // all central tendon links together
  double wall_k_N_per_m = 3000.0;          // all abdominal wall LAFs together
  double damping_time_s = 0.2;
  TrunkTissue tissue = TrunkTissue::kShapeMemory;
  // With tissue kMembrane (the k_*, tendon and wall options above, except
  // sternum_link_k_N_per_m, are then unused). Moduli (why these: trunk_membrane.cpp):
  double diaphragm_youngs_modulus_times_thickness_N_per_m = 1000.0;  // Et of the dome, N/m
  double abdomen_youngs_modulus_times_thickness_N_per_m = 1500.0;    // Et of the abdominal wall, N/m
  double membrane_poisson_ratio = 0.45;                              // nu of both, in (-1, 0.5]
  double diaphragm_bending_modulus_N_m = 1e-3;                       // D of the dome
  double abdomen_bending_modulus_N_m = 1e-3;                         // D of the abdominal wall
  // The contraction's tension per unit fibre strain at full activation
  // (N/m, like Et): per segment k = K A / sum L0^2 (trunk_membrane.h).
  double diaphragm_active_tension_N_per_m = 900.0;
  double rim_link_k_N_per_m2 = 2e4;  // the rim's attachment to the ribs per metre of rim
  // Lungs with their own pressure (sim/.../lung.h, issue 12 item 3): off by
  // default this session, so the calibration and demo numbers stay. On: the
  // lung layer gets the law P_pl = -R Q - (V - V0) / C_L with C_L 0.2 L/cmH2O,
  // R 2 cmH2O/(L/s) and V0 such that P_pl is -5 cmH2O at rest; the ribs,
  // the diaphragm and the mediastinum are pre-stressed against that rest
  // pressure (balanced_pleural_pressure_Pa), so the rest shape stays an
  // equilibrium; monitors lungs.* and lungs.transdiaphragmatic_pressure_Pa.
  bool lung_mechanics = false;
  double lung_compliance_m3_per_Pa = 0.2e-3 / 98.0665;     // 0.2 L/cmH2O
  double lung_resistance_Pa_s_per_m3 = 2 * 98.0665 / 1e-3;  // 2 cmH2O/(L/s)
  double lung_rest_pleural_pressure_Pa = -5 * 98.0665;      // -5 cmH2O
  // The diaphragm's contraction LAFs integrated implicitly (scene
  // simulation.implicit_contraction, lumping 1), so that a stiffer diaphragm
  // does not shrink the stable step; false: explicit, as the paper.
  bool implicit_contraction = true;
  double time_step_s = 0.0;   // 0: 1 ms, or twice StableTimeStep if that is smaller
  ProgressCallback progress;  // optional

  bool IsValid(std::string* error) const;  // *error = "field: problem"
};

// A named vertex of a region's mesh.
struct TrunkLandmark {
  std::string name;
  std::string region;
  int vertex = 0;
};

// Which regions are what, and landmark vertices, for registration. Region
// names are those of the scene (and of the meshes, name.ply).
struct TrunkAnatomy {
  std::string spine = "spine", sternum = "sternum", diaphragm = "diaphragm", abdomen = "abdomen",
              mediastinum = "mediastinum", lungs = "lungs", skin = "skin";
  std::vector<std::string> ribs;         // rib_R01, rib_L01, rib_R02, ... (top to bottom, right first)
  std::vector<int> diaphragm_rim;        // diaphragm vertices on its rim (shared with the abdomen)
  std::vector<int> diaphragm_apex_ring;  // the central tendon's ring
  // dome_apex (diaphragm), abdomen_front (anterior abdominal wall, abdomen),
  // sternum_top (sternum), skin_sternum, skin_abdomen_front (skin), and
  // rib_end_<rib> (the first anterior end vertex of every rib).
  std::vector<TrunkLandmark> landmarks;

  // The landmark of that name; throws std::out_of_range if there is none.
  const TrunkLandmark& Landmark(const std::string& name) const;
};

struct TrunkPhantom {
  PhantomScene scene;
  TrunkAnatomy anatomy;
};

// The trunk in memory. Throws OptionError for bad options.
TrunkPhantom MakeTrunkPhantom(const TrunkOptions& options);
// MakeTrunkPhantom, then WritePhantomScene(dir).
TrunkPhantom WriteTrunkPhantom(const TrunkOptions& options, const std::string& dir);

}  // namespace respira::phantoms
