// The biceps phantom: see biceps.h.
#include "respira/phantoms/biceps.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <vector>

#include "respira/phantoms/biceps_shapes.h"
#include "respira/phantoms/trunk_shapes.h"
#include "respira/sim/geometry.h"
#include "scene_json.h"

namespace respira::phantoms {

using namespace internal;

bool BicepsOptions::IsValid(std::string* error) const {
  return NoOptionError(
      [&] {
        auto finite_pos = [](double v) { return std::isfinite(v) && v > 0; };
        auto finite_non_negative = [](double v) { return std::isfinite(v) && v >= 0; };
        Require(finite_pos(mean_edge_m) && mean_edge_m <= 0.02 && mean_edge_m >= 0.002, "mean_edge_m",
                "the mean edge must be in [0.002, 0.02] m");
        Require(finite_pos(period_s), "period_s", "must be positive and finite");
        Require(finite_pos(contraction_s), "contraction_s", "must be positive and finite");
        Require(finite_pos(relaxation_s), "relaxation_s", "must be positive and finite");
        Require(contraction_s + relaxation_s <= period_s, "period_s",
                "the period must be at least --contraction-s + --relaxation-s");
        Require(std::isfinite(duration_s), "duration_s", "must be finite (negative: one period)");
        Require(activation_peak >= 0 && activation_peak <= 1, "activation_peak", "must be in [0, 1]");
        Require(max_contraction >= 0 && max_contraction < 1, "max_contraction", "must be in [0, 1)");
        Require(finite_pos(biceps_mass_kg), "biceps_mass_kg", "must be positive and finite");
        Require(finite_pos(forearm_mass_kg), "forearm_mass_kg", "must be positive and finite");
        Require(finite_pos(carpus_mass_kg), "carpus_mass_kg", "must be positive and finite");
        Require(finite_pos(finger_mass_kg), "finger_mass_kg", "must be positive and finite");
        Require(finite_non_negative(biceps_k_elasticity_N_per_m), "biceps_k_elasticity_N_per_m",
                "must be >= 0 and finite");
        Require(finite_non_negative(biceps_k_N_per_m), "biceps_k_N_per_m", "must be >= 0 and finite");
        Require(finite_pos(tendon_k_N_per_m), "tendon_k_N_per_m", "must be positive and finite");
        Require(finite_pos(hand_link_k_N_per_m), "hand_link_k_N_per_m", "must be positive and finite");
        Require(finite_non_negative(fascia_k_N_per_m), "fascia_k_N_per_m", "must be >= 0 and finite");
        Require(finite_pos(damping_time_s), "damping_time_s", "must be positive and finite");
        Require(finite_non_negative(time_step_s), "time_step_s", "must be >= 0 (0: automatic)");
      },
      error);
}

PhantomScene MakeBicepsPhantom(const BicepsOptions& a) {
  ThrowIfInvalid(a);
  SceneAssembler scene(a.progress);
  scene.Progress(0.0, "meshing");
  const double duration_s = a.duration_s < 0 ? a.period_s : a.duration_s;
  Json regions = Json::array(), joints = Json::array(), links = Json::array(), track = Json::array();
  auto rigid = [&](const std::string& name, const Eigen::MatrixX3d& V, const sim::MatrixX3i& F,
                   double mass_kg, bool fixed) {
    const double damping = fixed ? -1 : mass_kg / static_cast<double>(V.rows()) / a.damping_time_s;
    regions.push_back(RigidRegion(name, scene.Mesh(name, V, F), mass_kg, fixed, damping, true));
  };
  // Four zero-rest-length links from the first four vertices (the proximal
  // face) of `from` to `to`.
  auto tie = [&](const std::string& from, const std::string& to) {
    for (int k = 0; k < 4; ++k)
      links.push_back(
          Link(from + "_" + to + "_" + std::to_string(k), from, k, to, a.hand_link_k_N_per_m, 0.0));
  };

  Eigen::MatrixX3d V;
  sim::MatrixX3i F;
  MakeStraightBoxTube({0, 0, 0.3105}, {0, 0, 0.36}, 0.10, 0.12, &V, &F);
  rigid("scapula", V, F, 0.5, true);
  MakeStraightBoxTube({0, 0, 0.30}, {0, 0, 0.01}, 0.025, 0.025, &V, &F);
  rigid("humerus", V, F, 0.3, true);
  // Forearm: shaft, then the tuberosity appended (vertices 8..15).
  const double wrist_z = -0.26;
  const Eigen::Vector3d insertion(0, 0.024, -0.035), origin(0, 0.045, 0.31);
  MakeStraightBoxTube({0, 0, -0.01}, {0, 0, wrist_z}, 0.045, 0.025, &V, &F);
  {
    Eigen::MatrixX3d Vt;
    sim::MatrixX3i Ft;
    MakeStraightBoxTube(insertion - Eigen::Vector3d(0, 0, 0.02), insertion, 0.02, 0.016, &Vt, &Ft);
    AppendMesh(Vt, Ft, &V, &F);
  }
  rigid("forearm", V, F, a.forearm_mass_kg, false);
  joints.push_back(
      HingeJoint("elbow", "forearm", "humerus", Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()));
  track.push_back(TrackVertex("wrist", "forearm", 4));
  track.push_back(TrackVertex("elbow_forearm", "forearm", 0));
  // Hand.
  const double carpus_z = wrist_z - 0.04, finger_len = 0.07;
  MakeStraightBoxTube({0, 0, wrist_z}, {0, 0, carpus_z}, 0.04, 0.02, &V, &F);
  rigid("carpus", V, F, a.carpus_mass_kg, false);
  tie("carpus", "forearm");
  track.push_back(TrackVertex("carpus_base", "carpus", 0));
  const double finger_x[4] = {-0.0135, -0.0045, 0.0045, 0.0135};
  for (int i = 0; i < 4; ++i) {
    MakeStraightBoxTube({finger_x[i], 0, carpus_z}, {finger_x[i], 0, carpus_z - finger_len}, 0.008, 0.012, &V,
                        &F);
    const std::string name = "finger_" + std::to_string(i + 1);
    rigid(name, V, F, a.finger_mass_kg, false);
    tie(name, "carpus");
  }
  track.push_back(TrackVertex("fingertip", "finger_4", 4));
  track.push_back(TrackVertex("finger_base", "finger_4", 0));

  // Biceps.
  const double belly_r = 0.018, end_r = 0.005;
  const double length = (insertion - origin).norm();
  const int n_around = std::max(8, 4 * static_cast<int>(std::lround(2 * M_PI * belly_r / a.mean_edge_m / 4)));
  const int n_rings =
      std::max(5, static_cast<int>(std::lround(length / a.mean_edge_m)) + 1) | 1;  // odd: a belly ring
  std::vector<int> cap_p, cap_d;
  MakeSpindle(origin, insertion, end_r, belly_r, n_rings, n_around, &V, &F, &cap_p, &cap_d);
  const double biceps_volume_m3 = sim::MeshVolume(V, F);
  PeriodicActivation activation;
  activation.period_s = a.period_s;
  activation.contraction_s = a.contraction_s;
  activation.relaxation_s = a.relaxation_s;
  activation.peak = a.activation_peak;
  regions.push_back(
      MuscularRegion("biceps", scene.Mesh("biceps", V, F), a.biceps_mass_kg, a.biceps_k_elasticity_N_per_m,
                     a.biceps_mass_kg / static_cast<double>(V.rows()) / a.damping_time_s, true,
                     FibreRims(cap_p, cap_d), a.biceps_k_N_per_m, 0.8, a.max_contraction, activation));
  for (int v : cap_d)
    links.push_back(Link("tendon_" + std::to_string(v), "biceps", v, "forearm", a.tendon_k_N_per_m, 0.0));
  // Fascia: the posterior half of every inner ring tied to the humerus by
  // soft links of their rest distance, which carry the muscle's weight (the
  // ring-based shape memory is local: without them the relaxed belly fell
  // through the elbow under gravity, measured).
  for (int k = 1; k + 1 < n_rings; ++k)
    for (int j = 1; j < n_around / 2; ++j)
      links.push_back(Link("fascia_" + std::to_string(k * n_around + j), "biceps", k * n_around + j,
                           "humerus", a.fascia_k_N_per_m));
  const int mid = (n_rings - 1) / 2;
  track.push_back(TrackVertex("tendon", "biceps", cap_d.back()));
  track.push_back(TrackVertex("belly_lateral", "biceps", mid * n_around));
  track.push_back(TrackVertex("belly_front", "biceps", mid * n_around + 3 * n_around / 4));

  std::ostringstream description;
  description
      << "respira phantom biceps: the source paper's Figure 3 (RAS, metres; right arm hanging, elbow "
         "hinge about x at the origin): fixed rigid scapula and humerus, a free rigid forearm (radius "
         "and ulna, with the radial tuberosity) hinged to the humerus, a muscular biceps spindle ("
      << V.rows() << " nodes, " << n_rings << " rings of " << n_around
      << ") from fixed elements at the scapula to zero-length elastic links on the tuberosity, "
         "contracting along rim-to-rim fibres (periodic activation: "
      << a.contraction_s << " s contraction, " << a.relaxation_s << " s relaxation, period " << a.period_s
      << " s), the incompressible compartment biceps, and a hand of free rigid bones (carpus, 4 "
         "fingers) tied by elastic links. Posture "
      << PostureName(a.posture)
      << ". Tracked: wrist, elbow_forearm, carpus_base, fingertip, finger_base, tendon, "
         "belly_lateral, belly_front.";
  Json s = SceneHeader(description.str(), duration_s, GravityOf(a.posture), true);
  s["regions"] = regions;
  s["compartments"] = Json::array({Compartment("biceps", {"biceps"})});
  s["constraints"] = Json::array({FixedConstraint("biceps_origin", Vertices("biceps", cap_p))});
  s["joints"] = joints;
  s["links"] = links;
  s["monitors"] = O{{"track", track}};
  // Automatic time step: half of StableTimeStep (itself at least 2x below
  // the critical step at rest, which sees neither the contraction LAFs,
  // a(0) = 0, nor the shortened fibres). Measured with the defaults: 1e-4 s
  // (= StableTimeStep) became unstable at the biceps' distal tip (edges of
  // 2.6 mm) at t = 1.44 s, as the forearm came back down, and 7e-5 s at
  // 1.53 s, before the fascia links were added (the falling belly); with
  // them 1e-4 s completes too, so this leaves a margin of 2.
  scene.Progress(0.4, "loading the scene for its critical time step");
  const double time_step_s = a.time_step_s > 0 ? a.time_step_s : NiceFloor(0.5 * scene.StableTimeStep(s));
  char summary[200];
  std::snprintf(summary, sizeof summary,
                "biceps: %lld biceps nodes (%d rings of %d), volume %.6g m^3, time step %g s, duration %g s",
                static_cast<long long>(V.rows()), n_rings, n_around, biceps_volume_m3, time_step_s,
                duration_s);
  return scene.Finish(s, time_step_s, summary);
}

PhantomScene WriteBicepsPhantom(const BicepsOptions& options, const std::string& dir) {
  PhantomScene scene = MakeBicepsPhantom(options);
  WritePhantomScene(scene, dir);
  return scene;
}

}  // namespace respira::phantoms
