// respira phantom complex-object: see the comment above Run*Phantom.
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
#include "respira/sim/geometry.h"
#include "respira/sim/trunk_shapes.h"

namespace respira::apps::phantom {

namespace {

using O = Json::object_t;

struct ComplexObjectArgs {
  std::string out;
  double length_m = 0.10;       // along x (left-right), the fibre direction
  double width_m = 0.06;        // along y
  double height_m = 0.06;       // along z
  double bone_length_m = 0.03;  // x extent of the rigid centre band
  int nodes = 642;              // icosphere node count of the body
  double skin_offset_m = 0.005;
  std::string posture = "none";  // supine (gravity -y), upright (-z), none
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
  double time_step_s = 0.0;  // 0: chosen from the critical time step
};

// Volume (m^3) of the solid ellipsoid x^2/a^2 + y^2/b^2 + z^2/h^2 <= 1 between
// the planes x = x0 and x = x1 (-a <= x0 <= x1 <= a): the slices are ellipses
// of area pi b h (1 - x^2/a^2), so V = pi b h [x - x^3 / (3 a^2)]_x0^x1.
double EllipsoidSliceVolume(double a, double b, double h, double x0, double x1) {
  auto F = [&](double x) { return x - x * x * x / (3 * a * a); };
  return M_PI * b * h * (F(x1) - F(x0));
}

// The source paper's Figure 2 (RAS, metres, the body centred at the origin):
// one closed ellipsoid (semi-axes length/2, width/2, height/2 along x, y, z;
// the unit icosphere of --nodes nodes scaled) cut by face centroid at
// x = -bone_length/2 and +bone_length/2 into three pieces that share their
// seam vertices (share_tolerance_m, so they share those elements):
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
//  - skin: a layer following muscle, bone and tissue at --skin-offset-m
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
// at 1 s). Under gravity (--posture upright or supine) the free ends sag
// about 1 mm over the period (only the bone holds the body).
int RunComplexObjectPhantom(const ComplexObjectArgs& a) {
  const int level = sim::IcosphereSubdivisionsForNodes(a.nodes);
  if (level < 1)
    throw data_io::IoError("--nodes", "",
                           "the body is an icosphere with 10 * 4^k + 2 nodes, k >= 1; " + std::to_string(a.nodes) +
                               " is not one of them (valid: " + ValidIcosphereNodes().substr(4) + ", ...)");
  if (level > 6) throw data_io::IoError("--nodes", "", "at most 40962 nodes (k <= 6)");
  auto positive = [](const char* option, double v) {
    if (!(v > 0) || !std::isfinite(v)) throw data_io::IoError(option, "", "must be positive and finite");
  };
  auto non_negative = [](const char* option, double v) {
    if (!(v >= 0) || !std::isfinite(v)) throw data_io::IoError(option, "", "must be >= 0 and finite");
  };
  positive("--length-m", a.length_m);
  positive("--width-m", a.width_m);
  positive("--height-m", a.height_m);
  positive("--bone-length-m", a.bone_length_m);
  positive("--density-kg-per-m3", a.density_kg_per_m3);
  positive("--period-s", a.period_s);
  positive("--contraction-s", a.contraction_s);
  positive("--damping-time-s", a.damping_time_s);
  non_negative("--skin-offset-m", a.skin_offset_m);
  non_negative("--muscle-k-elasticity-N-per-m", a.muscle_k_elasticity_N_per_m);
  non_negative("--tissue-k-elasticity-N-per-m", a.tissue_k_elasticity_N_per_m);
  non_negative("--muscle-k-N-per-m", a.muscle_k_N_per_m);
  non_negative("--time-step-s", a.time_step_s);
  non_negative("--relaxation-s", a.relaxation_s);
  non_negative("--duration-s", a.duration_s);
  const double relaxation_s = a.relaxation_s > 0 ? a.relaxation_s : a.contraction_s;
  const double duration_s = a.duration_s > 0 ? a.duration_s : a.period_s;
  if (a.contraction_s + relaxation_s > a.period_s * (1 + 1e-12))
    throw data_io::IoError("--period-s", "", "contraction_s + relaxation_s must not exceed the period");
  if (!(a.max_contraction >= 0 && a.max_contraction < 1))
    throw data_io::IoError("--max-contraction", "", "must be in [0, 1)");
  if (!(a.activation_peak >= 0 && a.activation_peak <= 1))
    throw data_io::IoError("--activation-peak", "", "must be in [0, 1]");
  const double A = 0.5 * a.length_m, B = 0.5 * a.width_m, H = 0.5 * a.height_m, c = 0.5 * a.bone_length_m;
  if (!(c < 0.6 * A))
    throw data_io::IoError("--bone-length-m", "", "must be less than 0.6 x --length-m (room for the muscle and the tissue)");
  const Eigen::Vector3d g = GravityForPosture(a.posture);
  const Json gravity = Json::array({g.x(), g.y(), g.z()});

  // The body: the unit icosphere scaled to the ellipsoid, cut by face centroid.
  Eigen::MatrixX3d V;
  sim::MatrixX3i F;
  sim::MakeIcosphere(level, 1.0, Eigen::Vector3d::Zero(), &V, &F);
  V.col(0) *= A;
  V.col(1) *= B;
  V.col(2) *= H;
  std::vector<int> piece(F.rows());
  int counts[3] = {0, 0, 0};
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const double cx = (V(F(f, 0), 0) + V(F(f, 1), 0) + V(F(f, 2), 0)) / 3.0;
    piece[f] = cx < -c ? 0 : (cx > c ? 2 : 1);
    ++counts[piece[f]];
  }
  for (int p = 0; p < 3; ++p)
    if (counts[p] == 0)
      throw data_io::IoError("--nodes", "", "the mesh is too coarse to cut the body into three pieces");
  sim::MatrixX3i Fp[3];
  for (int p = 0; p < 3; ++p) Fp[p].resize(counts[p], 3);
  int filled[3] = {0, 0, 0};
  for (Eigen::Index f = 0; f < F.rows(); ++f) Fp[piece[f]].row(filled[piece[f]]++) = F.row(f);
  Eigen::MatrixX3d Vp[3];
  sim::MatrixX3i Fq[3];
  for (int p = 0; p < 3; ++p) {
    std::vector<int> original;
    sim::ExtractSubmesh(V, Fp[p], &Vp[p], &Fq[p], &original);
  }
  data_io::MakeDirectories(a.out);
  const double rho = a.density_kg_per_m3;
  const double m_muscle = rho * EllipsoidSliceVolume(A, B, H, -A, -c);
  const double m_bone = rho * EllipsoidSliceVolume(A, B, H, -c, c);
  const double m_tissue = rho * EllipsoidSliceVolume(A, B, H, c, A);
  // The medium: c_i = m_i / tau with m_i about the mean node mass.
  const double node_mass = (m_muscle + m_bone + m_tissue) / static_cast<double>(V.rows());
  const double damping = node_mass / a.damping_time_s;

  Json regions = Json::array();
  regions.push_back(O{
      {"name", "muscle"},
      {"kind", "muscular"},
      {"mesh", WriteMeshPly(a.out, "muscle", Vp[0], Fq[0])},
      {"mass_kg", m_muscle},
      {"k_elasticity_N_per_m", a.muscle_k_elasticity_N_per_m},
      {"damping_N_s_per_m", damping},
      {"contraction",
       O{{"k_N_per_m", a.muscle_k_N_per_m},
         {"direction", Json::array({1.0, 0.0, 0.0})},
         {"min_abs_cos", 0.8},
         {"max_contraction", a.max_contraction},
         {"activation", O{{"periodic", O{{"period_s", a.period_s}, {"contraction_s", a.contraction_s},
                                          {"relaxation_s", relaxation_s}, {"start_s", 0.0},
                                          {"peak", a.activation_peak}}}}}}}});
  regions.push_back(O{{"name", "bone"},
                      {"kind", "rigid"},
                      {"mesh", WriteMeshPly(a.out, "bone", Vp[1], Fq[1])},
                      {"mass_kg", m_bone},
                      {"rigid", O{{"motion", "fixed"}}}});
  regions.push_back(O{{"name", "tissue"},
                      {"kind", "elastic"},
                      {"mesh", WriteMeshPly(a.out, "tissue", Vp[2], Fq[2])},
                      {"mass_kg", m_tissue},
                      {"k_elasticity_N_per_m", a.tissue_k_elasticity_N_per_m},
                      {"damping_N_s_per_m", damping}});
  // The skin: the ellipsoid grown by the offset, re-placed at the offset.
  const double off = a.skin_offset_m;
  Eigen::MatrixX3d Vs;
  sim::MatrixX3i Fs;
  sim::MakeIcosphere(level, 1.0, Eigen::Vector3d::Zero(), &Vs, &Fs);
  Vs.col(0) *= A + off;
  Vs.col(1) *= B + off;
  Vs.col(2) *= H + off;
  regions.push_back(O{{"name", "skin"},
                      {"kind", "layer"},
                      {"mesh", WriteMeshPly(a.out, "skin", Vs, Fs)},
                      {"layer", O{{"follows", Json::array({"muscle", "bone", "tissue"})}, {"offset_m", off}}}});

  Json compartment = O{{"name", "body"}, {"regions", Json::array({"muscle", "bone", "tissue"})},
                       {"tolerance_relative", 1e-12}};
  auto point = [](double x, double y, double z) { return Json::array({x, y, z}); };
  Json track = Json::array({
      O{{"name", "muscle_tip"}, {"region", "muscle"}, {"nearest_to_m", point(-A, 0, 0)}},
      O{{"name", "tissue_tip"}, {"region", "tissue"}, {"nearest_to_m", point(A, 0, 0)}},
      O{{"name", "bone_top"}, {"region", "bone"}, {"nearest_to_m", point(0, 0, H)}},
      O{{"name", "skin_left"}, {"region", "skin"}, {"nearest_to_m", point(-(A + off), 0, 0)}},
      O{{"name", "skin_right"}, {"region", "skin"}, {"nearest_to_m", point(A + off, 0, 0)}},
  });
  std::ostringstream description;
  description << "respira phantom complex-object: the source paper's Figure 2 (RAS, metres, centred at the "
                 "origin). An ellipsoid body "
              << a.length_m << " x " << a.width_m << " x " << a.height_m << " m (" << a.nodes
              << " nodes) cut into a muscular region (left, x < " << -c << " m) contracting along x (periodic "
                 "activation: "
              << a.contraction_s << " s contraction, " << relaxation_s << " s relaxation, period " << a.period_s
              << " s), a fixed rigid band (centre, the bone) and an elastic region (right, x > " << c
              << " m), sharing their seams; the incompressible compartment body = muscle + bone + tissue, so the "
                 "contraction pushes the remote tissue out. Skin: a layer "
              << off << " m outside. Posture " << a.posture
              << ". Tracked: muscle_tip, tissue_tip, bone_top, skin_left, skin_right.";
  Json scene = O{
      {"format", "respira-scene"},
      {"version", data_io::kSceneFormatVersion},
      {"description", description.str()},
      {"simulation", O{{"time_step_s", 1e-4}, {"duration_s", duration_s}, {"integrator", "symplectic_euler"},
                       {"threads", 1},
                       {"stability_guard", O{{"enabled", true}, {"max_fraction_of_edge", 0.5}}}}},
      {"environment", O{{"gravity_m_per_s2", gravity}}},
      {"regions", regions},
      {"compartments", Json::array({compartment})},
      {"monitors", O{{"track", track}}},
  };
  // The critical step at rest does not see the contraction LAFs (a(0) = 0):
  // take a quarter of it (StableTimeStep already halves it).
  const double time_step_s = a.time_step_s > 0 ? a.time_step_s : NiceFloor(0.5 * StableTimeStep(scene, a.out));
  WritePhantomScene(scene, a.out, time_step_s);
  std::printf("complex-object: muscle %lld nodes, bone %lld, tissue %lld (seams shared; %lld in the body), skin %lld\n",
              static_cast<long long>(Vp[0].rows()), static_cast<long long>(Vp[1].rows()),
              static_cast<long long>(Vp[2].rows()), static_cast<long long>(V.rows()),
              static_cast<long long>(Vs.rows()));
  return 0;
}
}  // namespace

void AddComplexObjectPhantom(CLI::App& phantom, CommandRunner& run) {
  auto a = std::make_shared<ComplexObjectArgs>();
  auto* cmd = phantom.add_subcommand(
      "complex-object",
      "The source paper's Figure 2: a muscular region (left), a fixed rigid band (centre) and an elastic region "
      "(right) closing one incompressible compartment, enveloped by a skin layer; the muscle contracts and relaxes "
      "(equal phases) and the remote elastic region bulges");
  cmd->add_option("--out", a->out, "Output directory (scene.json and the meshes, PLY in metres)")->required();
  cmd->add_option("--length-m", a->length_m, "Body extent along x, the fibre direction (m)")->capture_default_str();
  cmd->add_option("--width-m", a->width_m, "Body extent along y (m)")->capture_default_str();
  cmd->add_option("--height-m", a->height_m, "Body extent along z (m)")->capture_default_str();
  cmd->add_option("--bone-length-m", a->bone_length_m, "x extent of the rigid centre band (m)")
      ->capture_default_str();
  cmd->add_option("--nodes", a->nodes, "Body node count: 10 * 4^k + 2, k >= 1 (162, 642, 2562, ...)")
      ->capture_default_str();
  cmd->add_option("--skin-offset-m", a->skin_offset_m, "Skin layer distance outside the body (m)")
      ->capture_default_str();
  cmd->add_option("--posture", a->posture, "supine (gravity -y), upright (gravity -z) or none")
      ->capture_default_str();
  cmd->add_option("--density-kg-per-m3", a->density_kg_per_m3, "Density of the body (kg/m^3), for the masses")
      ->capture_default_str();
  cmd->add_option("--muscle-k-elasticity-N-per-m", a->muscle_k_elasticity_N_per_m,
                  "Muscle shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--tissue-k-elasticity-N-per-m", a->tissue_k_elasticity_N_per_m,
                  "Elastic tissue shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--muscle-k-N-per-m", a->muscle_k_N_per_m,
                  "Contraction stiffness per fibre segment at full activation (N/m)")
      ->capture_default_str();
  cmd->add_option("--max-contraction", a->max_contraction, "Fibre target shortening in [0, 1)")
      ->capture_default_str();
  cmd->add_option("--activation-peak", a->activation_peak, "Peak activation in [0, 1]")->capture_default_str();
  cmd->add_option("--period-s", a->period_s, "Activation period (s)")->capture_default_str();
  cmd->add_option("--contraction-s", a->contraction_s, "Contraction phase (s)")->capture_default_str();
  cmd->add_option("--relaxation-s", a->relaxation_s, "Relaxation phase (s); default (0): equal to --contraction-s");
  cmd->add_option("--duration-s", a->duration_s, "Simulated duration (s); default (0): one period");
  cmd->add_option("--damping-time-s", a->damping_time_s, "Viscous time constant m_i / c_i of the medium (s)")
      ->capture_default_str();
  cmd->add_option("--time-step-s", a->time_step_s,
                  "Time step (s); default (0): a quarter of the critical time step at rest, rounded down to 1, 2 or "
                  "5 x 10^k");
  cmd->callback([a, &run] { run = [a] { return RunComplexObjectPhantom(*a); }; });
}

}  // namespace respira::apps::phantom
