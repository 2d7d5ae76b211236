// The generic trunk: see trunk.h.
#include "respira/phantoms/trunk.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <tuple>
#include <utility>
#include <vector>

#include "respira/phantoms/biceps_shapes.h"
#include "respira/phantoms/trunk_shapes.h"
#include "respira/sim/geometry.h"
#include "scene_json.h"
#include "trunk_membrane.h"

namespace respira::phantoms {

using namespace internal;

namespace {

// The lungs' foot on the dome, in normalised radius (MakeLungSurface's
// footprint); outside it the dome lies against the ribs (apposition).
constexpr double kLungFootprint = 0.75;
// The zone of apposition's height above the rim, per metre of trunk height
// (3 cm at 0.6 m; in quiet breathing about a quarter of the rib cage's
// inner surface).
constexpr double kAppositionHeight = 0.05;

std::string RibName(int side, int i) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "rib_%c%02d", side > 0 ? 'R' : 'L', i + 1);
  return buf;
}

// Meshes with make(edge_m), which builds a surface for a requested edge
// length (m) and returns its mean edge (m), so that the mean edge is at most
// target_m: tries target_m, then shrinks the request by the measured excess
// (up to 4 times). Returns the last request; the mesh is the last one built.
template <typename Make>
double MeshWithMeanEdgeAtMost(double target_m, Make make) {
  double request = target_m;
  for (int attempt = 0; attempt < 4; ++attempt) {
    const double mean = make(request);
    if (mean <= target_m) return request;
    request *= 0.995 * target_m / mean;
  }
  make(request);
  return request;
}

// The costovertebral hinge axis of rib i (0 = top) of n, whose centre line
// starts at its neck (line row 0): the neck's horizontal tangent (about
// lateral: pump handle, elevation swings the anterior end up and forward)
// turned about +z towards the antero-posterior direction by
// bucket_handle_deg (i / (n - 1))^2, graded from 0 at the first rib to the
// full angle at the lowest (the upper ribs stay mostly pump handle). An
// axis near antero-posterior lifts the rib's lateral part, which lies below
// the neck (the ribs slope down), up and out: bucket handle, the lower rib
// cage widens (issue 12 item 4). The left rib's axis is the right's mirror
// image (the neck tangents are mirrored, and both turn towards +y).
Eigen::Vector3d RibHingeAxis(const Eigen::MatrixX3d& line, int i, int n, double bucket_handle_deg) {
  Eigen::Vector3d t = (line.row(1) - line.row(0)).transpose();
  t.z() = 0;
  t.normalize();
  const double f = n > 1 ? static_cast<double>(i) / (n - 1) : 1.0;
  const double angle = bucket_handle_deg * M_PI / 180 * f * f;
  return std::cos(angle) * t + std::sin(angle) * Eigen::Vector3d::UnitY();
}

// The vertex of V farthest along +x (side +1) or -x (side -1).
int LateralVertex(const Eigen::MatrixX3d& V, int side) {
  Eigen::Index best = 0;
  (side * V.col(0)).maxCoeff(&best);
  return static_cast<int>(best);
}

// The rib (index into ribs) with the vertex nearest to p; the first on ties.
int NearestRib(const std::vector<Eigen::MatrixX3d>& ribs, const Eigen::RowVector3d& p) {
  double best = 1e300;
  int best_r = 0;
  for (size_t r = 0; r < ribs.size(); ++r) {
    const double d2 = (ribs[r].rowwise() - p).rowwise().squaredNorm().minCoeff();
    if (d2 < best) {
      best = d2;
      best_r = static_cast<int>(r);
    }
  }
  return best_r;
}

int NearestVertex(const Eigen::MatrixX3d& V, const Eigen::Vector3d& p) {
  Eigen::Index best = 0;
  (V.rowwise() - p.transpose()).rowwise().squaredNorm().minCoeff(&best);
  return static_cast<int>(best);
}

}  // namespace

const char* TrunkTissueName(TrunkTissue tissue) {
  return tissue == TrunkTissue::kMembrane ? "membrane" : "shape_memory";
}

bool ParseTrunkTissue(const std::string& text, TrunkTissue* tissue) {
  for (TrunkTissue t : {TrunkTissue::kShapeMemory, TrunkTissue::kMembrane})
    if (text == TrunkTissueName(t)) {
      *tissue = t;
      return true;
    }
  return false;
}

const TrunkLandmark& TrunkAnatomy::Landmark(const std::string& name) const {
  for (const TrunkLandmark& l : landmarks)
    if (l.name == name) return l;
  throw std::out_of_range("trunk: no landmark named '" + name + "'");
}

bool TrunkOptions::IsValid(std::string* error) const {
  return NoOptionError(
      [&] {
        for (const auto& [option, v] : {std::pair<const char*, double>{"height_m", height_m},
                                        {"width_m", width_m},
                                        {"depth_m", depth_m},
                                        {"mean_edge_m", mean_edge_m},
                                        {"damping_time_s", damping_time_s},
              {"lung_compliance_m3_per_Pa", lung_compliance_m3_per_Pa}})
          Require(v > 0 && std::isfinite(v), option, "must be positive and finite");
        Require(lung_resistance_Pa_s_per_m3 >= 0 && std::isfinite(lung_resistance_Pa_s_per_m3),
                "lung_resistance_Pa_s_per_m3", "must be >= 0 and finite");
        Require(lung_rest_pleural_pressure_Pa <= 0 && std::isfinite(lung_rest_pleural_pressure_Pa),
                "lung_rest_pleural_pressure_Pa", "must be <= 0 and finite (the pleural space is below atmospheric)");
        Require(duration_s >= 0 && std::isfinite(duration_s), "duration_s", "must be >= 0 and finite");
        Require(time_step_s >= 0 && std::isfinite(time_step_s), "time_step_s", "must be >= 0 (0: automatic)");
        for (const auto& [option, k] :
             {std::pair<const char*, double>{"diaphragm_k_N_per_m", diaphragm_k_N_per_m},
              {"abdomen_k_N_per_m", abdomen_k_N_per_m},
              {"diaphragm_k_elasticity_N_per_m", diaphragm_k_elasticity_N_per_m},
              {"sternum_link_k_N_per_m", sternum_link_k_N_per_m},
              {"rim_link_k_N_per_m", rim_link_k_N_per_m},
              {"apposition_link_k_N_per_m", apposition_link_k_N_per_m},
              {"tendon_k_N_per_m", tendon_k_N_per_m},
              {"wall_k_N_per_m", wall_k_N_per_m},
              {"diaphragm_youngs_modulus_times_thickness_N_per_m", diaphragm_youngs_modulus_times_thickness_N_per_m},
              {"abdomen_youngs_modulus_times_thickness_N_per_m", abdomen_youngs_modulus_times_thickness_N_per_m},
              {"diaphragm_bending_modulus_N_m", diaphragm_bending_modulus_N_m},
              {"abdomen_bending_modulus_N_m", abdomen_bending_modulus_N_m},
              {"diaphragm_active_tension_N_per_m", diaphragm_active_tension_N_per_m},
              {"rim_link_k_N_per_m2", rim_link_k_N_per_m2}})
          Require(k >= 0 && std::isfinite(k), option, "a stiffness must be finite and >= 0 (N/m)");
        // Plausible human trunks (the rib ends stand 3 cm off the midline, so a
        // narrower cage has no room for them).
        for (const auto& [option, value, lo, hi] :
             {std::tuple<const char*, double, double, double>{"height_m", height_m, 0.3, 1.2},
              {"width_m", width_m, 0.15, 0.6},
              {"depth_m", depth_m, 0.1, 0.5}}) {
          char range[64];
          std::snprintf(range, sizeof range, "must be in [%g, %g] m", lo, hi);
          Require(value >= lo && value <= hi, option, range);
        }
        Require(membrane_poisson_ratio > -1 && membrane_poisson_ratio <= 0.5, "membrane_poisson_ratio",
                "must be in (-1, 0.5]");
        Require(bucket_handle_deg >= 0 && bucket_handle_deg <= 90, "bucket_handle_deg",
                "must be in [0, 90] degrees (0: pump handle only)");
        Require(ribs >= 2 && ribs <= 24, "ribs", "the number of rib pairs must be in 2..24");
        Require(mean_edge_m <= 0.1 * depth_m, "mean_edge_m",
                "the mean edge must not exceed a tenth of the depth");
        // Node counts grow as 1 / edge^2: 2 mm is about 350k nodes for an adult trunk.
        Require(mean_edge_m >= 0.002 * std::max(1.0, height_m / 0.6), "mean_edge_m",
                "the mean edge must be at least 2 mm (per 0.6 m of height)");
      },
      error);
}

TrunkPhantom MakeTrunkPhantom(const TrunkOptions& a) {
  ThrowIfInvalid(a);
  SceneAssembler scene(a.progress);
  scene.Progress(0.0, "meshing the bones");
  TrunkAnatomy anatomy;
  const int N = a.ribs;
  const double H = a.height_m, W = a.width_m, D = a.depth_m;
  const double z_top = 0.5 * H;       // posterior end of the first rib
  const double z_pelvis = -0.45 * H;  // bottom of the abdomen
  const double drop = 0.1 * H;        // anterior slope of each rib
  const double z_low = 0.6 * drop;    // posterior end of the lowest rib
  const double rib_w = 0.012, rib_h = 0.008;
  const double end_x = 0.03;  // |x| of the rib ends, next to the spine and the sternum
  const double dome_h = 0.12 * H;
  Json regions = Json::array(), joints = Json::array(), links = Json::array(), track = Json::array();

  // Spine.
  double B_max = 0;
  std::vector<double> A(N), B(N), zp(N), gap(N);
  for (int i = 0; i < N; ++i) {
    const double f = (i + 1.0) / N;
    A[i] = 0.5 * W * (0.55 + 0.45 * std::sqrt(f));
    B[i] = 0.5 * D * (0.6 + 0.4 * std::sqrt(f));
    zp[i] = z_top - (z_top - z_low) * i / (N - 1.0);
    gap[i] = std::asin(end_x / A[i]);
    B_max = std::max(B_max, B[i]);
  }
  {
    Eigen::MatrixX3d V;
    sim::MatrixX3i F;
    MakeStraightBoxTube({0, -(B_max + 0.02), z_pelvis}, {0, -(B_max + 0.02), z_top + 0.03}, 0.03, 0.03, &V,
                        &F);
    regions.push_back(RigidRegion("spine", scene.Mesh("spine", V, F), 1.0, true));
  }
  // Ribs.
  std::vector<Eigen::MatrixX3d> rib_V;
  std::vector<sim::MatrixX3i> rib_F;
  std::vector<std::string>& rib_region = anatomy.ribs;
  int rigid_nodes = 8;
  for (int i = 0; i < N; ++i)
    for (int side : {1, -1}) {
      const Eigen::MatrixX3d line = RibCentreLine(A[i], B[i], zp[i], drop, gap[i], side, a.mean_edge_m);
      Eigen::MatrixX3d V;
      sim::MatrixX3i F;
      MakeBoxTube(line, rib_w, rib_h, &V, &F);
      // The left rib (side -1, after its right twin): the right's triangles
      // mirrored, so the pair are exact mirror images.
      if (side < 0) F = MirroredTriangles(V, rib_V.back(), rib_F.back());
      const std::string name = RibName(side, i);
      regions.push_back(
          RigidRegion(name, scene.Mesh(name, V, F), 0.08, false, 0.08 / V.rows() / a.damping_time_s));
      rib_V.push_back(V);
      rib_F.push_back(F);
      rib_region.push_back(name);
      rigid_nodes += static_cast<int>(V.rows());
      joints.push_back(HingeJoint("costovertebral_" + name.substr(4), name, "spine", line.row(0).transpose(),
                                  RibHingeAxis(line, i, N, a.bucket_handle_deg)));
    }
  // Sternum along the anterior ends of the true ribs.
  const int n_true = std::min(7, N);
  {
    // From below the lowest true rib's anterior end up along the line of
    // the rib ends to above the skin's top (the manubrium reaches above the
    // first rib's anterior end): the skin in front of it, up to the neck,
    // then has bone beneath to follow (issue 8 item 4: without it 68 skin
    // nodes above the sternum's top could not be bound at their rest
    // position).
    const Eigen::Vector3d bottom(0, B[n_true - 1] * std::cos(gap[n_true - 1]), zp[n_true - 1] - drop - 0.02);
    const Eigen::Vector3d first_end(0, B[0] * std::cos(gap[0]), zp[0] - drop + 0.02);
    const Eigen::Vector3d up = (first_end - bottom) / (first_end.z() - bottom.z());  // per metre of height
    const Eigen::Vector3d top = bottom + (z_top + 0.01 - bottom.z()) * up;
    Eigen::MatrixX3d V;
    sim::MatrixX3i F;
    MakeStraightBoxTube(top, bottom, 0.03, 0.012, &V, &F);
    regions.push_back(
        RigidRegion("sternum", scene.Mesh("sternum", V, F), 0.1, false, 0.1 / 8 / a.damping_time_s));
  }
  for (int i = 0; i < N; ++i)
    for (int s = 0; s < 2; ++s) {
      const int r = 2 * i + s;
      const int last = static_cast<int>(rib_V[r].rows()) - 4;
      const std::string to = i < n_true ? "sternum" : rib_region[r - 2];
      for (int k = 0; k < 4; ++k)
        links.push_back(Link("costal_" + rib_region[r].substr(4) + "_" + std::to_string(k), rib_region[r],
                             last + k, to, a.sternum_link_k_N_per_m));
      anatomy.landmarks.push_back({"rib_end_" + rib_region[r], rib_region[r], last});
    }

  // Diaphragm + abdomen.
  scene.Progress(0.1, "meshing the diaphragm and the abdomen");
  const double a_d = A[N - 1] - 0.02, b_d = B[N - 1] - 0.02;
  const double abd_depth = -z_pelvis;
  Eigen::MatrixX3d Vc;
  sim::MatrixX3i Fd, Fa;
  MeshWithMeanEdgeAtMost(a.mean_edge_m, [&](double edge_m) {
    MakeDomeAbdomen(edge_m, a_d, b_d, 0.0, dome_h, abd_depth, &Vc, &Fd, &Fa);
    sim::MatrixX3i F(Fd.rows() + Fa.rows(), 3);
    F << Fd, Fa;
    return MeanEdgeLength(Vc, F);
  });
  Eigen::MatrixX3d Vd, Va;
  sim::MatrixX3i Fd2, Fa2;
  std::vector<int> orig_d, orig_a;
  ExtractSubmesh(Vc, Fd, &Vd, &Fd2, &orig_d);
  ExtractSubmesh(Vc, Fa, &Va, &Fa2, &orig_a);
  const std::vector<int> rim = BoundaryVertices(Fd2, static_cast<int>(Vd.rows()));
  std::vector<int> apex_ring;
  int apex_vertex = 0;
  for (int i = 0; i < Vd.rows(); ++i) {
    const double r2 = std::pow(Vd(i, 0) / a_d, 2) + std::pow(Vd(i, 1) / b_d, 2);
    if (r2 < 0.04) apex_ring.push_back(i);
    if (Vd(i, 2) > Vd(apex_vertex, 2)) apex_vertex = i;
  }
  Require(!apex_ring.empty(), "mean_edge_m", "the mesh is too coarse for the dome's apex ring");
  anatomy.diaphragm_rim = rim;
  anatomy.diaphragm_apex_ring = apex_ring;
  const double dome_mass = 0.3, abdomen_mass = 3.0;
  const double nodes_cavity = static_cast<double>(Vc.rows());
  const double cavity_damping = (dome_mass + abdomen_mass) / nodes_cavity / a.damping_time_s;
  PeriodicActivation activation;
  activation.period_s = a.period_s;
  activation.contraction_s = a.contraction_s;
  activation.relaxation_s = a.relaxation_s;
  activation.peak = a.activation_peak;
  const bool membrane = a.tissue == TrunkTissue::kMembrane;
  const double min_abs_cos = 0.7;
  const Json dome_mesh = scene.Mesh("diaphragm", Vd, Fd2);
  if (membrane) {
    for (Json& r : MembraneCavityRegions(a, &scene, dome_mesh, Fd2, Va, Fa2, rim, apex_ring,
                                         dome_mass + abdomen_mass, cavity_damping, min_abs_cos, activation))
      regions.push_back(std::move(r));
  } else {
    regions.push_back(MuscularRegion("diaphragm", dome_mesh, dome_mass, a.diaphragm_k_elasticity_N_per_m,
                                     cavity_damping, false, FibreRims(rim, apex_ring), a.diaphragm_k_N_per_m,
                                     min_abs_cos, a.max_contraction, activation));
    regions.push_back(ElasticRegion("abdomen", scene.Mesh("abdomen", Va, Fa2), abdomen_mass,
                                    a.abdomen_k_N_per_m, cavity_damping));
  }
  // Membrane tissue: each rim link gets its share of the rim's stiffness per metre.
  const std::vector<double> rim_k =
      membrane ? RimLinkStiffnesses(Vd, Fd2, rim, a.rim_link_k_N_per_m2)
               : std::vector<double>(rim.size(), a.rim_link_k_N_per_m);
  // Rim links: each rim vertex to the nearest rib (by its vertices).
  for (size_t n = 0; n < rim.size(); ++n)
    links.push_back(Link("rim_" + std::to_string(rim[n]), "diaphragm", rim[n],
                         rib_region[NearestRib(rib_V, Vd.row(rim[n]))], rim_k[n]));
  // The zone of apposition (issue 12 item 4): the dome's lateral part, outside
  // the end-expiratory lungs' foot (normalised radius above kLungFootprint)
  // and below kAppositionHeight * H, lies against the lower ribs: each of
  // its vertices (rim excluded) is linked to the nearest rib, so the
  // abdominal pressure on it and its contraction push the lower ribs out.
  if (a.apposition_link_k_N_per_m > 0) {
    std::vector<char> on_rim(Vd.rows(), 0);
    for (int v : rim) on_rim[v] = 1;
    for (int v = 0; v < Vd.rows(); ++v) {
      const double r = std::hypot(Vd(v, 0) / a_d, Vd(v, 1) / b_d);
      if (on_rim[v] || r <= kLungFootprint || Vd(v, 2) > kAppositionHeight * H) continue;
      links.push_back(Link("apposition_" + std::to_string(v), "diaphragm", v,
                           rib_region[NearestRib(rib_V, Vd.row(v))], a.apposition_link_k_N_per_m));
    }
  }
  // The central tendon hangs from the mediastinum (pericardium): a fixed
  // rigid box 6 cm above the apex, elastic links from the apex ring to it.
  // They give the dome's centre its recoil on relaxation (the shape memory
  // alone is local and hardly resists a flattened dome).
  {
    Eigen::MatrixX3d V;
    sim::MatrixX3i F;
    MakeStraightBoxTube({0, -0.02, dome_h + 0.06}, {0, 0.02, dome_h + 0.06}, 0.04, 0.03, &V, &F);
    // Plus a ball 3 cm below the top of the lungs (the upper mediastinum,
    // reaching the thoracic inlet), above the box so that the tendon links
    // still reach the box: the lung apex follows it (issue 8 item 4: nothing
    // else lies beneath the apex, which could not be bound at its rest
    // position; a ball's normals reach every point above it).
    const double ball_r = std::min(0.4 * b_d, 0.5 * (z_top - 0.04 - (dome_h + 0.075) - 0.005));
    Eigen::MatrixX3d Vb;
    sim::MatrixX3i Fb;
    sim::MakeIcosphere(2, ball_r, Eigen::Vector3d(0, 0, z_top - 0.04 - ball_r), &Vb, &Fb);
    AppendMesh(Vb, Fb, &V, &F);
    regions.push_back(RigidRegion("mediastinum", scene.Mesh("mediastinum", V, F), 0.5, true));
    // Membrane tissue: no tendon links (no spring anchored in space); the
    // box stays as a surface for the lung layer to follow.
    for (int v : membrane ? std::vector<int>() : apex_ring)
      links.push_back(Link("tendon_" + std::to_string(v), "diaphragm", v, "mediastinum",
                           a.tendon_k_N_per_m / static_cast<double>(apex_ring.size())));
  }
  // The posterior abdominal wall (within 37 degrees of straight back, in
  // the ellipse's angle) lies on the lumbar spine and the psoas: fixed. The
  // rest of the wall recoils: a LAF pulls each of its free vertices towards
  // its rest position ("abdominal_wall" load, the wall's elastic tone). The
  // local shape memory alone hardly resists a broad bulge, so without the
  // two the wall stayed out after relaxation (or the posterior wall bulged
  // backwards, the sides out) and the dome stayed down with it; with them the
  // compartment's pressure rises on inspiration.
  std::vector<int> posterior, wall;
  for (int i = 0; i < Va.rows(); ++i) {
    if (Va(i, 2) < z_pelvis + 0.03) continue;  // the fixed pelvic floor
    const double ex = Va(i, 0) / a_d, ey = Va(i, 1) / b_d, r = std::hypot(ex, ey);
    if (r > 0 && Va(i, 2) < -0.01 && ey / r < -0.8)
      posterior.push_back(i);
    else
      wall.push_back(i);
  }
  // Membrane tissue: no wall LAFs; the wall recoils by its own elasticity.
  Json loads = Json::array();
  if (!membrane)
    loads.push_back(O{{"type", "laf"},
                      {"name", "abdominal_wall"},
                      {"elements", Vertices("abdomen", wall)},
                      {"total_k_N_per_m", a.wall_k_N_per_m}});
  Json constraints =
      Json::array({FixedConstraint("pelvic_floor", BelowZ("abdomen", z_pelvis + 0.03)),
                   FixedConstraint("posterior_abdominal_wall", Vertices("abdomen", posterior))});

  // Layers: the lungs above the dome and inside the ribs, the skin outside
  // the abdomen and the ribs (open at the neck).
  scene.Progress(0.2, "meshing the lungs and the skin");
  const RibCage cage{A, B, zp, drop};
  // With lung mechanics the lungs are those of a quiet end-expiration
  // (issue 12 item 3): 3 cm (0.136 depth) in from the ribs (the chest wall's
  // soft tissue, and the room of the heart and great vessels, which the
  // trunk has no region for), their top 3 cm (0.05 height) below the first
  // ribs, and their foot on the dome's central 75% (normalised radius): the
  // dome's lateral part then lies against the lower ribs with no lung between
  // (the costophrenic recess, the zone of apposition). Volume 2.85 L at
  // 10 mm, 2.81 L at 20 mm (2.5-3 L). Without, the passive layer fills the
  // cage's inside as before (5.5 L): it has no pressure, and a 2.8 L layer
  // there did not come back after the breath (0.15 L of its 0.33 L tidal
  // volume left at 4 s, 10 mm), its nodes 3 cm off the ribs following the
  // ribs' and the dome's turning normals.
  const bool end_expiratory_lungs = a.lung_mechanics;
  const double lung_gap = 0.005, lung_wall = 0.02;
  const double lung_inset = 0.5 * rib_w + (end_expiratory_lungs ? 0.136 * D : 0.006);
  const double lung_height = z_top - dome_h - lung_gap - lung_wall - (end_expiratory_lungs ? 0.05 * H : 0.01);
  const double lung_footprint = end_expiratory_lungs ? kLungFootprint : 1.0;
  Eigen::MatrixX3d Vl;
  sim::MatrixX3i Fl;
  MeshWithMeanEdgeAtMost(a.mean_edge_m, [&](double edge_m) {
    MakeLungSurface(edge_m, a_d, b_d, 0.0, lung_gap, dome_h, lung_wall, lung_height, cage, lung_inset,
                    lung_footprint, &Vl, &Fl);
    return MeanEdgeLength(Vl, Fl);
  });
  std::vector<std::string> lung_follows = rib_region;
  lung_follows.push_back("diaphragm");
  lung_follows.push_back("mediastinum");
  regions.push_back(LayerRegion("lungs", scene.Mesh("lungs", Vl, Fl), lung_follows));
  Eigen::MatrixX3d Vs;
  sim::MatrixX3i Fs;
  MeshWithMeanEdgeAtMost(a.mean_edge_m, [&](double edge_m) {
    MakeSkinSurface(a_d, b_d, 0.0, abd_depth, z_top, 0.0, cage, 0.5 * rib_w + 0.004, edge_m, &Vs, &Fs);
    return MeanEdgeLength(Vs, Fs);
  });
  // No blend from the abdomen to the cage above the rim (blend 0): the lower
  // ribs slope down anteriorly to just above the rim, and a skin blended
  // over the lowest rib's height passed through them there (issue 8 item 4:
  // those skin nodes, inside a rib, could not be bound).
  std::vector<std::string> skin_follows = rib_region;
  skin_follows.push_back("sternum");
  // The diaphragm too: its surface just above the rim continues the
  // abdomen's, so the skin between the abdomen's top and the lowest ribs has
  // a surface beneath it (issue 8 item 4).
  skin_follows.push_back("diaphragm");
  // And the spine, beneath the skin of the back between the ribs' posterior
  // ends.
  skin_follows.push_back("spine");
  skin_follows.push_back("abdomen");
  regions.push_back(LayerRegion("skin", scene.Mesh("skin", Vs, Fs), skin_follows));

  const int mid = std::min(N - 1, N / 2 - 1 > 0 ? N / 2 - 1 : 0);
  const Eigen::MatrixX3d& mid_rib = rib_V[2 * mid];
  const int mid_end = static_cast<int>(mid_rib.rows()) - 4;
  const Eigen::Vector3d abdomen_front(0.0, b_d, -0.4 * abd_depth);
  track.push_back(TrackVertex("apex", "diaphragm", apex_vertex));
  track.push_back(TrackNearest("abdomen_front", "abdomen", abdomen_front));
  track.push_back(TrackVertex("rib_end", rib_region[2 * mid], mid_end));
  track.push_back(TrackVertex("lowest_rib_end", rib_region[2 * (N - 1)],
                              static_cast<int>(rib_V[2 * (N - 1)].rows()) - 4));
  track.push_back(TrackVertex("sternum", "sternum", 0));
  // The lowest ribs' lateral points: lower_rib_R.x_m - lower_rib_L.x_m is the
  // lower rib cage's transverse diameter (bucket handle).
  for (int side : {1, -1})
    track.push_back(TrackVertex(side > 0 ? "lower_rib_R" : "lower_rib_L", rib_region[2 * (N - 1) + (side < 0)],
                                LateralVertex(rib_V[2 * (N - 1) + (side < 0)], side)));
  anatomy.landmarks.push_back({"dome_apex", "diaphragm", apex_vertex});
  anatomy.landmarks.push_back({"abdomen_front", "abdomen", NearestVertex(scene.V("abdomen"), abdomen_front)});
  anatomy.landmarks.push_back({"sternum_top", "sternum", 0});
  const Eigen::MatrixX3d& Vs_m = scene.V("skin");
  anatomy.landmarks.push_back(
      {"skin_sternum", "skin",
       NearestVertex(Vs_m, Eigen::Vector3d(0, 2 * B_max, 0.5 * (zp[0] + zp[n_true - 1]) - drop))});
  anatomy.landmarks.push_back(
      {"skin_abdomen_front", "skin", NearestVertex(Vs_m, abdomen_front + Eigen::Vector3d(0, 0.1, 0))});

  std::ostringstream description;
  description
      << "respira phantom trunk: the generic trunk of the source paper's Figure 4 (RAS, metres, z = 0 at "
         "the diaphragm rim): fixed rigid spine, "
      << N
      << " pairs of free rigid ribs hinged to the spine and tied by elastic links to a free rigid "
         "sternum (or the rib above), a muscular diaphragm dome contracting along rim-to-apex fibres "
         "(periodic activation: "
      << a.contraction_s << " s contraction, " << a.relaxation_s << " s relaxation, period " << a.period_s
      << " s), its rim linked to the nearest ribs, an elastic abdomen closing it (pelvic floor fixed), the "
         "incompressible compartment abdomen_compartment = diaphragm + abdomen, and the layers lungs "
         "(lungs.volume_m3 is the lung volume) and skin. Posture "
      << PostureName(a.posture) << ". Tracked: apex (dome apex), abdomen_front, rib_end (anterior end of "
      << rib_region[2 * mid] << "), lowest_rib_end, sternum.";
  if (a.lung_mechanics)
    description << " Lung mechanics (lung_mechanics): P_pl = -R Q - (V - V0) / C_L on the lung layer, passed to "
                   "the ribs, the diaphragm and the mediastinum, which are pre-stressed against the rest pleural "
                   "pressure.";
  if (membrane)
    description << " Tissue membrane: the diaphragm (Et " << a.diaphragm_youngs_modulus_times_thickness_N_per_m
                << " N/m) and the abdomen (Et " << a.abdomen_youngs_modulus_times_thickness_N_per_m
                << " N/m) on the membrane law, contraction and rim links per unit area and length, no wall LAFs "
                   "and no tendon links.";
  Json s = SceneHeader(description.str(), a.duration_s, GravityOf(a.posture), true);
  // The contraction LAFs integrated implicitly, the target moving with the
  // node (lumping 1: the explicit breath to 0.01 mm apex descent): their
  // stiffness no longer sets the critical step (1.06 -> 9.0 ms estimated;
  // a 2x stiffer diaphragm completes at 1 ms; BENCHMARKS.md).
  if (a.implicit_contraction) {
    s["simulation"]["implicit_contraction"] = true;
    s["simulation"]["implicit_contraction_lumping"] = 1.0;
  }
  s["regions"] = regions;
  s["compartments"] = Json::array({Compartment("abdomen_compartment", {"diaphragm", "abdomen"})});
  if (!loads.empty()) s["loads"] = loads;
  s["constraints"] = constraints;
  s["joints"] = joints;
  s["links"] = links;
  s["monitors"] = O{{"track", track}};
  if (a.lung_mechanics)
    s["lung_mechanics"] = Json::array({O{{"region", "lungs"},
                                         {"compliance_m3_per_Pa", a.lung_compliance_m3_per_Pa},
                                         {"rest_pleural_pressure_Pa", a.lung_rest_pleural_pressure_Pa},
                                         {"balanced_pleural_pressure_Pa", a.lung_rest_pleural_pressure_Pa},
                                         {"resistance_Pa_s_per_m3", a.lung_resistance_Pa_s_per_m3},
                                         {"abdominal_compartment", "abdomen_compartment"}}});
  // Time step: 1 ms (stable with the defaults at 10 and 20 mm: the ring
  // meshes have no short edges), or the critical step at rest if that is
  // smaller (twice StableTimeStep, which lumps the stiff costal links onto
  // the light rib nodes although they move as rigid bodies).
  scene.Progress(0.4, "loading the scene for its critical time step");
  double time_step_s = a.time_step_s;
  if (!(time_step_s > 0)) time_step_s = std::min(1e-3, 2 * scene.StableTimeStep(s));
  sim::MatrixX3i Fc(Fd.rows() + Fa.rows(), 3);
  Fc << Fd, Fa;
  char summary[400];
  std::snprintf(
      summary, sizeof summary,
      "trunk: %d rib pairs, %lld cavity nodes (diaphragm %lld, abdomen %lld; mean edge %.2f mm), %d rigid "
      "nodes, lungs %lld nodes (mean edge %.2f mm), skin %lld nodes (mean edge %.2f mm)",
      N, static_cast<long long>(Vc.rows()), static_cast<long long>(Vd.rows()),
      static_cast<long long>(Va.rows()), 1e3 * MeanEdgeLength(Vc, Fc), rigid_nodes,
      static_cast<long long>(Vl.rows()), 1e3 * MeanEdgeLength(Vl, Fl), static_cast<long long>(Vs.rows()),
      1e3 * MeanEdgeLength(Vs, Fs));
  return {scene.Finish(s, time_step_s, summary), std::move(anatomy)};
}

TrunkPhantom WriteTrunkPhantom(const TrunkOptions& options, const std::string& dir) {
  TrunkPhantom trunk = MakeTrunkPhantom(options);
  WritePhantomScene(trunk.scene, dir);
  return trunk;
}

}  // namespace respira::phantoms
