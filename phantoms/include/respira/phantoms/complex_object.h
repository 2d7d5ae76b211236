#pragma once
// The complex object (`respira phantom complex-object`, the source paper's
// Figure 2; RAS, metres, the body centred at the origin): one closed
// ellipsoid (semi-axes length/2, width/2, height/2 along x, y, z; the unit
// icosphere of `nodes` nodes scaled) cut by face centroid at
// x = -bone_length/2 and +bone_length/2 into three pieces that share their
// seam vertices (so they share those elements):
//  - muscle (left, x < -c): muscular, contracting along x (fibres: the mesh
//    edges within acos(0.8) of x) with a smooth periodic activation whose
//    contraction and relaxation phases are equal by default;
//  - bone (centre band): a fixed rigid region. It is an open band, not a
//    closed solid: a compartment is the union of whole regions' triangles,
//    and a closed region already uses each of its edges twice, so it could
//    share no edge with the muscle and the tissue and the union could not be
//    one closed surface through it;
//  - tissue (right, x > c): elastic;
//  - compartment "body" = muscle + bone + tissue (the whole inside, closed),
//    incompressible: the volume the contracting muscle gives up moves into
//    the remote tissue, which bulges outward;
//  - skin: a layer following muscle, bone and tissue at skin_offset_m
//    outside (its rest mesh is the ellipsoid with the semi-axes grown by the
//    offset, at the same resolution); skin.volume_m3 is its enclosed volume.
// Masses: density x the solid ellipsoid's slab volume of each piece; a
// viscous medium c_i = m_i / damping_time_s on each element.
// Tracked: muscle_tip (-a, 0, 0), tissue_tip (a, 0, 0), bone_top (0, 0, h)
// (a bone vertex), skin_left and skin_right (the skin nodes nearest to
// (-(a + offset), 0, 0) and (a + offset, 0, 0)).
// Defaults tuned on 642 nodes. Measured there (1e-4 s step, one 1 s period:
// activation up over 0-0.25 s, down over 0.25-0.5 s, rest; 1.4 s wall on
// this 2-core box, 2026-12-13): muscle_tip moves +x (towards the bone) by
// 8.4 mm (most at 0.28 s); tissue_tip moves out by 5.6 mm (at 0.29 s); both
// lag the relaxation (still 5.1 and 3.5 mm at 0.5 s) and are back to 0.5 mm
// at 0.6 s, 0.01 mm at 0.75 s, < 1e-4 mm at 1 s; the compartment volume is
// constant to 2.4e-15 relative; the skin stays 5 mm outside both tips (to
// 3e-8 m) and its volume varies by -0.11% .. +0.01%. With 162 nodes the tips
// move 5.2 and 3.7 mm; with 2562, 7.6 and 5.0 mm (and lag more: 0.44 mm left
// at 1 s). Under gravity (upright or supine) the free ends sag about 1 mm
// over the period (only the bone holds the body).
#include <string>

#include "respira/phantoms/phantom.h"

namespace respira::phantoms {

struct ComplexObjectOptions {
  double length_m = 0.10;       // along x (left-right), the fibre direction
  double width_m = 0.06;        // along y
  double height_m = 0.06;       // along z
  double bone_length_m = 0.03;  // x extent of the rigid centre band
  int nodes = 642;              // icosphere node count of the body, 10 * 4^k + 2, 1 <= k <= 6
  double skin_offset_m = 0.005;
  Posture posture = Posture::kNone;
  double density_kg_per_m3 = 1000.0;
  double muscle_k_elasticity_N_per_m = 200.0;  // shape memory per node
  double tissue_k_elasticity_N_per_m = 200.0;
  double muscle_k_N_per_m = 200.0;  // contraction LAF per fibre segment at full activation
  double max_contraction = 0.3;
  double activation_peak = 1.0;
  double period_s = 1.0;
  double contraction_s = 0.25;
  double relaxation_s = 0;  // 0: equal to contraction_s
  double duration_s = 0;    // 0: one period
  double damping_time_s = 0.02;
  double time_step_s = 0.0;   // 0: a quarter of the critical time step at rest, rounded down
  ProgressCallback progress;  // optional

  bool IsValid(std::string* error) const;  // *error = "field: problem"
};

PhantomScene MakeComplexObjectPhantom(const ComplexObjectOptions& options);
PhantomScene WriteComplexObjectPhantom(const ComplexObjectOptions& options, const std::string& dir);

}  // namespace respira::phantoms
