// The complex object phantom: see complex_object.h.
#include "respira/phantoms/complex_object.h"

#include <cmath>
#include <sstream>
#include <vector>

#include "respira/phantoms/trunk_shapes.h"
#include "respira/sim/geometry.h"
#include "scene_json.h"

namespace respira::phantoms {

using namespace internal;

namespace {

// Volume (m^3) of the solid ellipsoid x^2/a^2 + y^2/b^2 + z^2/h^2 <= 1 between
// the planes x = x0 and x = x1 (-a <= x0 <= x1 <= a): the slices are ellipses
// of area pi b h (1 - x^2/a^2), so V = pi b h [x - x^3 / (3 a^2)]_x0^x1.
double EllipsoidSliceVolume(double a, double b, double h, double x0, double x1) {
  auto F = [&](double x) { return x - x * x * x / (3 * a * a); };
  return M_PI * b * h * (F(x1) - F(x0));
}

}  // namespace

bool ComplexObjectOptions::IsValid(std::string* error) const {
  return NoOptionError(
      [&] {
        const int level = sim::IcosphereSubdivisionsForNodes(nodes);
        Require(level >= 1, "nodes",
                "the body is an icosphere with 10 * 4^k + 2 nodes, k >= 1; " + std::to_string(nodes) +
                    " is not one of them (valid: " + ValidIcosphereNodes().substr(4) + ", ...)");
        Require(level <= 6, "nodes", "at most 40962 nodes (k <= 6)");
        auto positive = [](const char* option, double v) {
          Require(v > 0 && std::isfinite(v), option, "must be positive and finite");
        };
        auto non_negative = [](const char* option, double v) {
          Require(v >= 0 && std::isfinite(v), option, "must be >= 0 and finite");
        };
        positive("length_m", length_m);
        positive("width_m", width_m);
        positive("height_m", height_m);
        positive("bone_length_m", bone_length_m);
        positive("density_kg_per_m3", density_kg_per_m3);
        positive("period_s", period_s);
        positive("contraction_s", contraction_s);
        positive("damping_time_s", damping_time_s);
        non_negative("skin_offset_m", skin_offset_m);
        non_negative("muscle_k_elasticity_N_per_m", muscle_k_elasticity_N_per_m);
        non_negative("tissue_k_elasticity_N_per_m", tissue_k_elasticity_N_per_m);
        non_negative("muscle_k_N_per_m", muscle_k_N_per_m);
        non_negative("time_step_s", time_step_s);
        non_negative("relaxation_s", relaxation_s);
        non_negative("duration_s", duration_s);
        const double relaxation = relaxation_s > 0 ? relaxation_s : contraction_s;
        Require(contraction_s + relaxation <= period_s * (1 + 1e-12), "period_s",
                "contraction_s + relaxation_s must not exceed the period");
        Require(max_contraction >= 0 && max_contraction < 1, "max_contraction", "must be in [0, 1)");
        Require(activation_peak >= 0 && activation_peak <= 1, "activation_peak", "must be in [0, 1]");
        Require(bone_length_m < 0.6 * length_m, "bone_length_m",
                "must be less than 0.6 x length_m (room for the muscle and the tissue)");
      },
      error);
}

PhantomScene MakeComplexObjectPhantom(const ComplexObjectOptions& a) {
  ThrowIfInvalid(a);
  SceneAssembler scene(a.progress);
  scene.Progress(0.0, "meshing");
  const int level = sim::IcosphereSubdivisionsForNodes(a.nodes);
  const double relaxation_s = a.relaxation_s > 0 ? a.relaxation_s : a.contraction_s;
  const double duration_s = a.duration_s > 0 ? a.duration_s : a.period_s;
  const double A = 0.5 * a.length_m, B = 0.5 * a.width_m, H = 0.5 * a.height_m, c = 0.5 * a.bone_length_m;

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
    Require(counts[p] > 0, "nodes", "the mesh is too coarse to cut the body into three pieces");
  sim::MatrixX3i Fp[3];
  for (int p = 0; p < 3; ++p) Fp[p].resize(counts[p], 3);
  int filled[3] = {0, 0, 0};
  for (Eigen::Index f = 0; f < F.rows(); ++f) Fp[piece[f]].row(filled[piece[f]]++) = F.row(f);
  Eigen::MatrixX3d Vp[3];
  sim::MatrixX3i Fq[3];
  for (int p = 0; p < 3; ++p) {
    std::vector<int> original;
    ExtractSubmesh(V, Fp[p], &Vp[p], &Fq[p], &original);
  }
  const double rho = a.density_kg_per_m3;
  const double m_muscle = rho * EllipsoidSliceVolume(A, B, H, -A, -c);
  const double m_bone = rho * EllipsoidSliceVolume(A, B, H, -c, c);
  const double m_tissue = rho * EllipsoidSliceVolume(A, B, H, c, A);
  // The medium: c_i = m_i / tau with m_i about the mean node mass.
  const double node_mass = (m_muscle + m_bone + m_tissue) / static_cast<double>(V.rows());
  const double damping = node_mass / a.damping_time_s;

  PeriodicActivation activation;
  activation.period_s = a.period_s;
  activation.contraction_s = a.contraction_s;
  activation.relaxation_s = relaxation_s;
  activation.peak = a.activation_peak;
  Json regions = Json::array();
  regions.push_back(MuscularRegion(
      "muscle", scene.Mesh("muscle", Vp[0], Fq[0]), m_muscle, a.muscle_k_elasticity_N_per_m, damping, false,
      FibreDirection(Eigen::Vector3d::UnitX()), a.muscle_k_N_per_m, 0.8, a.max_contraction, activation));
  regions.push_back(RigidRegion("bone", scene.Mesh("bone", Vp[1], Fq[1]), m_bone, true));
  regions.push_back(ElasticRegion("tissue", scene.Mesh("tissue", Vp[2], Fq[2]), m_tissue,
                                  a.tissue_k_elasticity_N_per_m, damping));
  // The skin: the ellipsoid grown by the offset, re-placed at the offset.
  const double off = a.skin_offset_m;
  Eigen::MatrixX3d Vs;
  sim::MatrixX3i Fs;
  sim::MakeIcosphere(level, 1.0, Eigen::Vector3d::Zero(), &Vs, &Fs);
  Vs.col(0) *= A + off;
  Vs.col(1) *= B + off;
  Vs.col(2) *= H + off;
  regions.push_back(LayerRegion("skin", scene.Mesh("skin", Vs, Fs), {"muscle", "bone", "tissue"}, off));

  std::ostringstream description;
  description
      << "respira phantom complex-object: the source paper's Figure 2 (RAS, metres, centred at the "
         "origin). An ellipsoid body "
      << a.length_m << " x " << a.width_m << " x " << a.height_m << " m (" << a.nodes
      << " nodes) cut into a muscular region (left, x < " << -c
      << " m) contracting along x (periodic "
         "activation: "
      << a.contraction_s << " s contraction, " << relaxation_s << " s relaxation, period " << a.period_s
      << " s), a fixed rigid band (centre, the bone) and an elastic region (right, x > " << c
      << " m), sharing their seams; the incompressible compartment body = muscle + bone + tissue, so the "
         "contraction pushes the remote tissue out. Skin: a layer "
      << off << " m outside. Posture " << PostureName(a.posture)
      << ". Tracked: muscle_tip, tissue_tip, bone_top, skin_left, skin_right.";
  Json s = SceneHeader(description.str(), duration_s, GravityOf(a.posture), true);
  s["regions"] = regions;
  s["compartments"] = Json::array({Compartment("body", {"muscle", "bone", "tissue"})});
  s["monitors"] = O{{"track", Json::array({
                                  TrackNearest("muscle_tip", "muscle", Eigen::Vector3d(-A, 0, 0)),
                                  TrackNearest("tissue_tip", "tissue", Eigen::Vector3d(A, 0, 0)),
                                  TrackNearest("bone_top", "bone", Eigen::Vector3d(0, 0, H)),
                                  TrackNearest("skin_left", "skin", Eigen::Vector3d(-(A + off), 0, 0)),
                                  TrackNearest("skin_right", "skin", Eigen::Vector3d(A + off, 0, 0)),
                              })}};
  // The critical step at rest does not see the contraction LAFs (a(0) = 0):
  // take a quarter of it (StableTimeStep already halves it).
  scene.Progress(0.4, "loading the scene for its critical time step");
  const double time_step_s = a.time_step_s > 0 ? a.time_step_s : NiceFloor(0.5 * scene.StableTimeStep(s));
  std::ostringstream summary;
  summary << "complex-object: muscle " << Vp[0].rows() << " nodes, bone " << Vp[1].rows() << ", tissue "
          << Vp[2].rows() << " (seams shared; " << V.rows() << " in the body), skin " << Vs.rows();
  return scene.Finish(s, time_step_s, summary.str());
}

PhantomScene WriteComplexObjectPhantom(const ComplexObjectOptions& options, const std::string& dir) {
  PhantomScene scene = MakeComplexObjectPhantom(options);
  WritePhantomScene(scene, dir);
  return scene;
}

}  // namespace respira::phantoms
