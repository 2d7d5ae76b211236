#pragma once
// The biceps example (`respira phantom biceps`, the source paper's Figure 3):
// a right arm hanging along the body, RAS (x right = lateral, y anterior,
// z superior), metres, the elbow's hinge axis along x through the origin.
// Parts:
//  - scapula: a fixed rigid plate above the shoulder (z 0.3105..0.36);
//  - humerus: a fixed rigid box (25 x 25 mm) from z = 0.30 down to 0.01;
//  - forearm (radius and ulna as one free rigid body): a 45 x 25 mm box from
//    z = -0.01 to the wrist at z = -0.26, plus the radial tuberosity, a small
//    box (20 x 16 mm, 20 mm long) in front of it (y 0.016..0.032, top face at
//    z = -0.035); two closed components of one rigid region; hinged to the
//    humerus at the origin about x (flexion: positive rotation about +x
//    swings the wrist forward and up);
//  - biceps: a muscular spindle (belly radius 18 mm, end radius 5 mm,
//    biceps_shapes.h) in front of the humerus from its proximal flat end
//    at (0, 0.045, 0.31) (fixed elements: the origin on the scapula) to its
//    distal flat end at (0, 0.024, -0.035), which lies on the tuberosity's
//    top face: each distal cap vertex is tied to the tuberosity by a
//    zero-rest-length elastic link (the tendon; a zero rest length also
//    resists shear, which a link of finite rest length does not at rest).
//    Fibres from the proximal rim (the proximal cap) to the distal one;
//    periodic activation; the biceps alone is the closed, incompressible
//    compartment "biceps"; the posterior half of its inner rings hangs from
//    the humerus by soft fascia links (rest length: the distance at rest);
//  - hand: a free rigid carpus box (40 x 20 x 40 mm) below the wrist and four
//    free rigid fingers (8 x 12 x 70 mm), each tied by four zero-rest-length
//    elastic links (the corners of its proximal face, which lie on the face
//    of the bone above) to the forearm (carpus) or the carpus (fingers).
// Contraction pulls the tuberosity up: the forearm flexes about the elbow
// and lifts the hand; on relaxation gravity (upright) lowers it back, the
// viscous medium (time constant damping_time_s on every element) damping
// the swing. Tracked: wrist (a distal corner of the forearm), elbow_forearm
// (a proximal corner, which stays at its distance from the hinge),
// carpus_base (a proximal corner of the carpus), fingertip (a distal corner
// of the lateral finger), finger_base (a proximal corner of it), tendon (the
// biceps' distal centre), belly_lateral and belly_front (belly ring).
// Measured with the defaults (upright, 446 biceps nodes, 5e-5 s step, 2 s,
// about 3-5 s wall on this 2-core box): wrist up 0.186 m at 0.77 s (flexion
// 70.8 deg), back within 0.1 mm at 2 s; fingertip up 0.246 m; hinge error
// 9e-11 m; biceps volume constant to 4e-15 relative; belly radius 18 -> 24 mm
// (tests/apps/phantom_biceps_test.cpp). Supine (gravity -y) is accepted but
// not balanced: the rest pose is not an equilibrium there and nothing stops
// the elbow, so the defaults over-flex (measured: past 170 deg) and the
// forearm does not come back; lower activation_peak for that posture.
// Without gravity (none) nothing lowers the forearm: it stays flexed and the
// run stopped (unstable at the biceps' distal tip) at 1.39 s (2026-12-13).
#include <string>

#include "respira/phantoms/phantom.h"

namespace respira::phantoms {

struct BicepsOptions {
  Posture posture = Posture::kUpright;
  double mean_edge_m = 0.01;  // target edge of the biceps mesh, 0.002..0.02
  double duration_s = -1.0;   // < 0: one period
  double period_s = 2.0;
  double contraction_s = 0.6;
  double relaxation_s = 0.6;
  double activation_peak = 1.0;
  double biceps_mass_kg = 0.3;
  double biceps_k_elasticity_N_per_m = 200.0;  // shape memory per node
  double biceps_k_N_per_m = 3000.0;            // contraction LAF per fibre segment at full activation
  double max_contraction = 0.3;
  double forearm_mass_kg = 1.2;  // radius + ulna (one rigid body) and their soft tissue
  double carpus_mass_kg = 0.2;
  double finger_mass_kg = 0.025;        // each of the 4 fingers
  double tendon_k_N_per_m = 5000.0;     // each link from the biceps' distal cap to the radial tuberosity
  double hand_link_k_N_per_m = 2000.0;  // each link carpus -> forearm and finger -> carpus (4 per bone)
  double fascia_k_N_per_m = 20.0;       // each link from a posterior biceps vertex to the humerus
  double damping_time_s = 0.1;          // viscous medium: c_i = m_i / damping_time_s
  double time_step_s = 0.0;             // 0: a quarter of the critical time step at rest, rounded down
  ProgressCallback progress;            // optional

  bool IsValid(std::string* error) const;  // *error = "field: problem"
};

PhantomScene MakeBicepsPhantom(const BicepsOptions& options);
PhantomScene WriteBicepsPhantom(const BicepsOptions& options, const std::string& dir);

}  // namespace respira::phantoms
