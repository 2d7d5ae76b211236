// respira phantom biceps: see the comment above Run*Phantom.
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
#include "respira/data_io/scene.h"
#include "respira/sim/biceps_shapes.h"
#include "respira/sim/geometry.h"
#include "respira/sim/trunk_shapes.h"

namespace respira::apps::phantom {

namespace {

using O = Json::object_t;

struct BicepsArgs {
  std::string out;
  std::string posture = "upright";  // upright (gravity -z), supine (-y), none
  double mean_edge_m = 0.01;        // target edge of the biceps mesh
  double duration_s = -1.0;         // < 0: one period
  double period_s = 2.0;
  double contraction_s = 0.6;
  double relaxation_s = 0.6;
  double activation_peak = 1.0;
  double biceps_mass_kg = 0.3;
  double biceps_k_elasticity_N_per_m = 200.0;  // shape memory per node
  double biceps_k_N_per_m = 3000.0;           // contraction LAF per fibre segment at full activation
  double max_contraction = 0.3;
  double forearm_mass_kg = 1.2;  // radius + ulna (one rigid body) and their soft tissue
  double carpus_mass_kg = 0.2;
  double finger_mass_kg = 0.025;  // each of the 4 fingers
  double tendon_k_N_per_m = 5000.0;  // each link from the biceps' distal cap to the radial tuberosity
  double hand_link_k_N_per_m = 2000.0;  // each link carpus -> forearm and finger -> carpus (4 per bone)
  double fascia_k_N_per_m = 20.0;  // each link from a posterior biceps vertex to the humerus
  double damping_time_s = 0.1;  // viscous medium: c_i = m_i / damping_time_s
  double time_step_s = 0.0;     // 0: automatic
};

Json Vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

void Check(bool ok, const char* option, const std::string& what) {
  if (!ok) throw data_io::IoError(option, "", what);
}

// The biceps example (the source paper's Figure 3): a right arm hanging
// along the body, RAS (x right = lateral, y anterior, z superior), metres,
// the elbow's hinge axis along x through the origin. Parts:
//  - scapula: a fixed rigid plate above the shoulder (z 0.3105..0.36);
//  - humerus: a fixed rigid box (25 x 25 mm) from z = 0.30 down to 0.01;
//  - forearm (radius and ulna as one free rigid body): a 45 x 25 mm box from
//    z = -0.01 to the wrist at z = -0.26, plus the radial tuberosity, a small
//    box (20 x 16 mm, 20 mm long) in front of it (y 0.016..0.032, top face at
//    z = -0.035); two closed components of one rigid region; hinged to the
//    humerus at the origin about x (flexion: positive rotation about +x
//    swings the wrist forward and up);
//  - biceps: a muscular spindle (belly radius 18 mm, end radius 5 mm,
//    sim/biceps_shapes.h) in front of the humerus from its proximal flat end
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
// carpus_base (a proximal corner of the carpus), fingertip (a distal corner of the
// lateral finger), finger_base (a proximal corner of it), tendon (the
// biceps' distal centre), belly_lateral and belly_front (belly ring).
// Measured with the defaults (upright, 446 biceps nodes, 5e-5 s step, 2 s,
// about 3-5 s wall on this 2-core box): wrist up 0.186 m at 0.77 s (flexion
// 70.8 deg), back within 0.1 mm at 2 s; fingertip up 0.246 m; hinge error
// 9e-11 m; biceps volume constant to 4e-15 relative; belly radius 18 -> 24 mm
// (tests/apps/phantom_biceps_test.cpp). Supine (gravity -y) is accepted but
// not balanced: the rest pose is not an equilibrium there and nothing stops
// the elbow, so the defaults over-flex (measured: past 170 deg) and the
// forearm does not come back; lower --activation-peak for that posture.
// Without gravity (none) nothing lowers the forearm: it stays flexed and the
// run stopped (unstable at the biceps' distal tip) at 1.39 s (2026-12-13).
int RunBicepsPhantom(const BicepsArgs& a) {
  auto finite_pos = [](double v) { return std::isfinite(v) && v > 0; };
  Check(finite_pos(a.mean_edge_m) && a.mean_edge_m <= 0.02 && a.mean_edge_m >= 0.002, "--mean-edge-m",
        "the mean edge must be in [0.002, 0.02] m");
  Check(finite_pos(a.period_s), "--period-s", "must be positive and finite");
  Check(finite_pos(a.contraction_s), "--contraction-s", "must be positive and finite");
  Check(finite_pos(a.relaxation_s), "--relaxation-s", "must be positive and finite");
  Check(a.contraction_s + a.relaxation_s <= a.period_s, "--period-s",
        "the period must be at least --contraction-s + --relaxation-s");
  Check(std::isfinite(a.duration_s), "--duration-s", "must be finite (negative: one period)");
  Check(a.activation_peak >= 0 && a.activation_peak <= 1, "--activation-peak", "must be in [0, 1]");
  Check(a.max_contraction >= 0 && a.max_contraction < 1, "--max-contraction", "must be in [0, 1)");
  Check(finite_pos(a.biceps_mass_kg), "--biceps-mass-kg", "must be positive and finite");
  Check(finite_pos(a.forearm_mass_kg), "--forearm-mass-kg", "must be positive and finite");
  Check(finite_pos(a.carpus_mass_kg), "--carpus-mass-kg", "must be positive and finite");
  Check(finite_pos(a.finger_mass_kg), "--finger-mass-kg", "must be positive and finite");
  Check(std::isfinite(a.biceps_k_elasticity_N_per_m) && a.biceps_k_elasticity_N_per_m >= 0,
        "--biceps-k-elasticity-N-per-m", "must be >= 0 and finite");
  Check(std::isfinite(a.biceps_k_N_per_m) && a.biceps_k_N_per_m >= 0, "--biceps-k-N-per-m",
        "must be >= 0 and finite");
  Check(finite_pos(a.tendon_k_N_per_m), "--tendon-k-N-per-m", "must be positive and finite");
  Check(finite_pos(a.hand_link_k_N_per_m), "--hand-link-k-N-per-m", "must be positive and finite");
  Check(std::isfinite(a.fascia_k_N_per_m) && a.fascia_k_N_per_m >= 0, "--fascia-k-N-per-m",
        "must be >= 0 and finite");
  Check(finite_pos(a.damping_time_s), "--damping-time-s", "must be positive and finite");
  Check(std::isfinite(a.time_step_s) && a.time_step_s >= 0, "--time-step-s", "must be >= 0 (0: automatic)");
  const Eigen::Vector3d gravity = GravityForPosture(a.posture);
  const double duration_s = a.duration_s < 0 ? a.period_s : a.duration_s;
  data_io::MakeDirectories(a.out);

  Json regions = Json::array(), joints = Json::array(), links = Json::array(), track = Json::array();
  auto box = [](const Eigen::Vector3d& from, const Eigen::Vector3d& to, double width_x_m, double height_y_m,
                Eigen::MatrixX3d* V, sim::MatrixX3i* F) {
    Eigen::MatrixX3d path(2, 3);
    path.row(0) = from.transpose();
    path.row(1) = to.transpose();
    sim::MakeBoxTube(path, width_x_m, height_y_m, V, F);
  };
  auto rigid = [&](const std::string& name, const Eigen::MatrixX3d& V, const sim::MatrixX3i& F, double mass_kg,
                   bool fixed) {
    O r{{"name", name}, {"kind", "rigid"}, {"mesh", WriteMeshPly(a.out, name, V, F)}, {"mass_kg", mass_kg},
        {"closed", true}, {"rigid", O{{"motion", fixed ? "fixed" : "free"}}}};
    if (!fixed) r["damping_N_s_per_m"] = mass_kg / static_cast<double>(V.rows()) / a.damping_time_s;
    regions.push_back(r);
  };
  // Four zero-rest-length links from the first four vertices (the proximal
  // face) of `from` to `to`.
  auto tie = [&](const std::string& from, const std::string& to) {
    for (int k = 0; k < 4; ++k)
      links.push_back(O{{"name", from + "_" + to + "_" + std::to_string(k)}, {"region_a", from}, {"vertex_a", k},
                        {"region_b", to}, {"k_N_per_m", a.hand_link_k_N_per_m}, {"rest_length_m", 0.0}});
  };

  Eigen::MatrixX3d V;
  sim::MatrixX3i F;
  box({0, 0, 0.3105}, {0, 0, 0.36}, 0.10, 0.12, &V, &F);
  rigid("scapula", V, F, 0.5, true);
  box({0, 0, 0.30}, {0, 0, 0.01}, 0.025, 0.025, &V, &F);
  rigid("humerus", V, F, 0.3, true);
  // Forearm: shaft, then the tuberosity appended (vertices 8..15).
  const double wrist_z = -0.26;
  const Eigen::Vector3d insertion(0, 0.024, -0.035), origin(0, 0.045, 0.31);
  box({0, 0, -0.01}, {0, 0, wrist_z}, 0.045, 0.025, &V, &F);
  {
    Eigen::MatrixX3d Vt;
    sim::MatrixX3i Ft;
    box(insertion - Eigen::Vector3d(0, 0, 0.02), insertion, 0.02, 0.016, &Vt, &Ft);
    sim::AppendMesh(Vt, Ft, &V, &F);
  }
  rigid("forearm", V, F, a.forearm_mass_kg, false);
  joints.push_back(O{{"name", "elbow"}, {"type", "hinge"}, {"region_a", "forearm"}, {"region_b", "humerus"},
                     {"anchor_m", Json::array({0.0, 0.0, 0.0})}, {"axis", Json::array({1.0, 0.0, 0.0})}});
  track.push_back(O{{"name", "wrist"}, {"region", "forearm"}, {"vertex", 4}});
  track.push_back(O{{"name", "elbow_forearm"}, {"region", "forearm"}, {"vertex", 0}});
  // Hand.
  const double carpus_z = wrist_z - 0.04, finger_len = 0.07;
  box({0, 0, wrist_z}, {0, 0, carpus_z}, 0.04, 0.02, &V, &F);
  rigid("carpus", V, F, a.carpus_mass_kg, false);
  tie("carpus", "forearm");
  track.push_back(O{{"name", "carpus_base"}, {"region", "carpus"}, {"vertex", 0}});
  const double finger_x[4] = {-0.0135, -0.0045, 0.0045, 0.0135};
  for (int i = 0; i < 4; ++i) {
    box({finger_x[i], 0, carpus_z}, {finger_x[i], 0, carpus_z - finger_len}, 0.008, 0.012, &V, &F);
    const std::string name = "finger_" + std::to_string(i + 1);
    rigid(name, V, F, a.finger_mass_kg, false);
    tie(name, "carpus");
  }
  track.push_back(O{{"name", "fingertip"}, {"region", "finger_4"}, {"vertex", 4}});
  track.push_back(O{{"name", "finger_base"}, {"region", "finger_4"}, {"vertex", 0}});

  // Biceps.
  const double belly_r = 0.018, end_r = 0.005;
  const double length = (insertion - origin).norm();
  const int n_around = std::max(8, 4 * static_cast<int>(std::lround(2 * M_PI * belly_r / a.mean_edge_m / 4)));
  const int n_rings = std::max(5, static_cast<int>(std::lround(length / a.mean_edge_m)) + 1) | 1;  // odd: a belly ring
  std::vector<int> cap_p, cap_d;
  sim::MakeSpindle(origin, insertion, end_r, belly_r, n_rings, n_around, &V, &F, &cap_p, &cap_d);
  const double biceps_volume_m3 = sim::MeshVolume(V, F);
  regions.push_back(O{
      {"name", "biceps"},
      {"kind", "muscular"},
      {"mesh", WriteMeshPly(a.out, "biceps", V, F)},
      {"mass_kg", a.biceps_mass_kg},
      {"k_elasticity_N_per_m", a.biceps_k_elasticity_N_per_m},
      {"damping_N_s_per_m", a.biceps_mass_kg / static_cast<double>(V.rows()) / a.damping_time_s},
      {"closed", true},
      {"contraction",
       O{{"k_N_per_m", a.biceps_k_N_per_m},
         {"rims", O{{"a", cap_p}, {"b", cap_d}}},
         {"min_abs_cos", 0.8},
         {"max_contraction", a.max_contraction},
         {"activation", O{{"periodic", O{{"period_s", a.period_s}, {"contraction_s", a.contraction_s},
                                          {"relaxation_s", a.relaxation_s}, {"start_s", 0.0},
                                          {"peak", a.activation_peak}}}}}}}});
  for (int v : cap_d)
    links.push_back(O{{"name", "tendon_" + std::to_string(v)}, {"region_a", "biceps"}, {"vertex_a", v},
                      {"region_b", "forearm"}, {"k_N_per_m", a.tendon_k_N_per_m}, {"rest_length_m", 0.0}});
  // Fascia: the posterior half of every inner ring tied to the humerus by
  // soft links of their rest distance, which carry the muscle's weight (the
  // ring-based shape memory is local: without them the relaxed belly fell
  // through the elbow under gravity, measured).
  for (int k = 1; k + 1 < n_rings; ++k)
    for (int j = 1; j < n_around / 2; ++j)
      links.push_back(O{{"name", "fascia_" + std::to_string(k * n_around + j)}, {"region_a", "biceps"},
                        {"vertex_a", k * n_around + j}, {"region_b", "humerus"}, {"k_N_per_m", a.fascia_k_N_per_m}});
  const int mid = (n_rings - 1) / 2;
  track.push_back(O{{"name", "tendon"}, {"region", "biceps"}, {"vertex", cap_d.back()}});
  track.push_back(O{{"name", "belly_lateral"}, {"region", "biceps"}, {"vertex", mid * n_around}});
  track.push_back(O{{"name", "belly_front"}, {"region", "biceps"}, {"vertex", mid * n_around + 3 * n_around / 4}});
  Json constraints = Json::array({O{{"type", "fixed"},
                                    {"name", "biceps_origin"},
                                    {"elements", O{{"region", "biceps"}, {"vertices", cap_p}}}}});

  std::ostringstream description;
  description << "respira phantom biceps: the source paper's Figure 3 (RAS, metres; right arm hanging, elbow "
                 "hinge about x at the origin): fixed rigid scapula and humerus, a free rigid forearm (radius "
                 "and ulna, with the radial tuberosity) hinged to the humerus, a muscular biceps spindle ("
              << V.rows() << " nodes, " << n_rings << " rings of " << n_around
              << ") from fixed elements at the scapula to zero-length elastic links on the tuberosity, "
                 "contracting along rim-to-rim fibres (periodic activation: "
              << a.contraction_s << " s contraction, " << a.relaxation_s << " s relaxation, period " << a.period_s
              << " s), the incompressible compartment biceps, and a hand of free rigid bones (carpus, 4 "
                 "fingers) tied by elastic links. Posture "
              << a.posture << ". Tracked: wrist, elbow_forearm, carpus_base, fingertip, finger_base, tendon, "
                 "belly_lateral, belly_front.";
  Json scene = O{
      {"format", "respira-scene"},
      {"version", data_io::kSceneFormatVersion},
      {"description", description.str()},
      {"simulation", O{{"time_step_s", 1e-4}, {"duration_s", duration_s}, {"integrator", "symplectic_euler"},
                       {"threads", 1},
                       {"stability_guard", O{{"enabled", true}, {"max_fraction_of_edge", 0.5}}}}},
      {"environment", O{{"gravity_m_per_s2", Vec(gravity)}}},
      {"regions", regions},
      {"compartments", Json::array({O{{"name", "biceps"}, {"regions", Json::array({"biceps"})},
                                      {"tolerance_relative", 1e-12}}})},
      {"constraints", constraints},
      {"joints", joints},
      {"links", links},
      {"monitors", O{{"track", track}}},
  };
  // Automatic time step: half of StableTimeStep (itself at least 2x below
  // the critical step at rest, which sees neither the contraction LAFs,
  // a(0) = 0, nor the shortened fibres). Measured with the defaults: 1e-4 s
  // (= StableTimeStep) became unstable at the biceps' distal tip (edges of
  // 2.6 mm) at t = 1.44 s, as the forearm came back down, and 7e-5 s at
  // 1.53 s, before the fascia links were added (the falling belly); with
  // them 1e-4 s completes too, so this leaves a margin of 2.
  const double time_step_s = a.time_step_s > 0 ? a.time_step_s : NiceFloor(0.5 * StableTimeStep(scene, a.out));
  WritePhantomScene(scene, a.out, time_step_s);
  std::printf("biceps: %lld biceps nodes (%d rings of %d), volume %.6g m^3, time step %g s, duration %g s\n",
              static_cast<long long>(V.rows()), n_rings, n_around, biceps_volume_m3, time_step_s, duration_s);
  return 0;
}

}  // namespace

void AddBicepsPhantom(CLI::App& phantom, CommandRunner& run) {
  auto a = std::make_shared<BicepsArgs>();
  auto* cmd = phantom.add_subcommand(
      "biceps",
      "The biceps example (the source paper's Figure 3): fixed scapula and humerus, an incompressible muscular "
      "biceps pulling a rigid forearm hinged at the elbow, a hand of rigid bones tied by elastic links; one "
      "contraction / relaxation cycle");
  cmd->add_option("--out", a->out, "Output directory (scene.json and the meshes, PLY in metres)")->required();
  cmd->add_option("--posture", a->posture,
                  "upright (gravity -z), supine (gravity -y) or none. Gravity lowers the forearm on relaxation: "
                  "only upright is balanced (supine over-flexes; without gravity the forearm stays up and the "
                  "run may stop early)")
      ->capture_default_str();
  cmd->add_option("--mean-edge-m", a->mean_edge_m, "Target edge of the biceps mesh (m), 0.002..0.02")
      ->capture_default_str();
  cmd->add_option("--duration-s", a->duration_s, "Simulated duration (s); negative: one period")
      ->capture_default_str();
  cmd->add_option("--period-s", a->period_s, "Activation period (s)")->capture_default_str();
  cmd->add_option("--contraction-s", a->contraction_s, "Contraction phase of the biceps (s)")->capture_default_str();
  cmd->add_option("--relaxation-s", a->relaxation_s, "Relaxation phase of the biceps (s)")->capture_default_str();
  cmd->add_option("--activation-peak", a->activation_peak, "Peak activation in [0, 1]")->capture_default_str();
  cmd->add_option("--biceps-mass-kg", a->biceps_mass_kg, "Biceps mass (kg)")->capture_default_str();
  cmd->add_option("--biceps-k-elasticity-N-per-m", a->biceps_k_elasticity_N_per_m,
                  "Biceps shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--biceps-k-N-per-m", a->biceps_k_N_per_m,
                  "Contraction stiffness per fibre segment at full activation (N/m)")
      ->capture_default_str();
  cmd->add_option("--max-contraction", a->max_contraction, "Fibre target shortening in [0, 1)")
      ->capture_default_str();
  cmd->add_option("--forearm-mass-kg", a->forearm_mass_kg, "Forearm mass, radius + ulna (kg)")
      ->capture_default_str();
  cmd->add_option("--carpus-mass-kg", a->carpus_mass_kg, "Carpus mass (kg)")->capture_default_str();
  cmd->add_option("--finger-mass-kg", a->finger_mass_kg, "Mass of each finger (kg)")->capture_default_str();
  cmd->add_option("--tendon-k-N-per-m", a->tendon_k_N_per_m,
                  "Stiffness of each link from a distal biceps cap vertex to the radial tuberosity (N/m)")
      ->capture_default_str();
  cmd->add_option("--hand-link-k-N-per-m", a->hand_link_k_N_per_m,
                  "Stiffness of each hand link, 4 per bone: carpus to forearm, finger to carpus (N/m)")
      ->capture_default_str();
  cmd->add_option("--fascia-k-N-per-m", a->fascia_k_N_per_m,
                  "Stiffness of each fascia link, posterior biceps vertex to the humerus at its rest distance (N/m)")
      ->capture_default_str();
  cmd->add_option("--damping-time-s", a->damping_time_s, "Viscous time constant m_i / c_i of the medium (s)")
      ->capture_default_str();
  cmd->add_option("--time-step-s", a->time_step_s,
                  "Time step (s); default (0): a quarter of the critical time step at rest, rounded down")
      ->capture_default_str();
  cmd->callback([a, &run] { run = [a] { return RunBicepsPhantom(*a); }; });
}

}  // namespace respira::apps::phantom
