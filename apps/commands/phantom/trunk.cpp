// respira phantom trunk: see the comment above Run*Phantom.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "commands/phantom/phantom.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/scene.h"
#include "respira/sim/geometry.h"
#include "respira/sim/trunk_shapes.h"

namespace respira::apps::phantom {

namespace {

using O = Json::object_t;

struct TrunkArgs {
  std::string out;
  double height_m = 0.6;   // pelvic floor to the top of the rib cage
  double width_m = 0.32;   // lateral extent of the lowest ribs
  double depth_m = 0.22;   // antero-posterior extent of the lowest ribs
  int ribs = 12;           // rib pairs
  double mean_edge_m = 0.01;
  std::string posture = "none";  // supine (gravity -y), upright (-z), none
  double duration_s = 4.0;
  double period_s = 4.0;
  double contraction_s = 1.5;
  double relaxation_s = 1.5;
  double activation_peak = 1.0;
  double diaphragm_k_N_per_m = 200.0;    // contraction LAF stiffness per fibre segment
  double max_contraction = 0.3;
  double abdomen_k_N_per_m = 5.0;       // abdomen shape memory per node
  double diaphragm_k_elasticity_N_per_m = 5.0;
  double sternum_link_k_N_per_m = 2000.0;
  double rim_link_k_N_per_m = 5.0;
  double tendon_k_N_per_m = 2.3;  // all central tendon links together
  double wall_k_N_per_m = 3000.0;  // all abdominal wall LAFs together
  double damping_time_s = 0.2;
  double time_step_s = 0.0;  // 0: automatic, see RunTrunkPhantom
};

std::string RibName(int side, int i) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "rib_%c%02d", side > 0 ? 'R' : 'L', i + 1);
  return buf;
}



// The generic trunk (the source paper's Figure 4), RAS, metres; z = 0 is the
// diaphragm rim. Geometry in sim/trunk_shapes.h. Parts:
//  - spine: fixed rigid box along z, posterior;
//  - ribs: N pairs of free rigid box tubes along half ellipses from the spine
//    to the front, sloping down anteriorly by 0.1 height, each hinged to the
//    spine at its posterior end about the horizontal tangent of its neck
//    (pump handle: elevation swings the anterior end up and forward); the
//    anterior ends of the first min(7, N) pairs are tied by elastic links
//    (the four end-cap vertices) to a free rigid sternum, the others to the
//    rib above (the costal margin): the paper's "elastic joints along the
//    sternum", which set the cage's stiffness;
//  - diaphragm: a muscular dome (apex 0.12 height above the rim), its rim
//    vertices tied by elastic links to the nearest rib, contracting along
//    rim-to-apex fibres (rims: the dome's boundary and the ring within 0.2 of
//    the apex in normalised radius) with a periodic activation; the apex
//    ring hangs by soft links from a fixed "mediastinum" box (the central
//    tendon's attachment to the pericardium), which gives the dome's centre
//    its recoil: the ring-based shape memory alone hardly resists a
//    flattened dome (without these links the apex stayed 4.7 mm, 22% of its
//    descent, down after relaxation);
//  - abdomen: elastic, closing the dome from below (shared rim vertices),
//    its pelvic floor (lowest 3 cm) and posterior wall fixed, the rest of its
//    wall held by LAFs towards its rest shape (see below); compartment
//    "abdomen_compartment" = diaphragm + abdomen, incompressible;
//  - layers: "lungs" (a closed surface above the dome inside the ribs,
//    following the ribs and the diaphragm, each node at its rest distance;
//    lungs.volume_m3 is the lung volume) and "skin" (open at the neck,
//    following the ribs, the sternum and the abdomen). A few layer nodes far
//    from any followed surface (the lung apex, the skin over the sternum's
//    top) fall back to the closest point when bound and are not placed
//    exactly at their mesh position.
//  - meshes: rings of near-equilateral triangles with a mean edge at most
//    --mean-edge-m (sim::MakeMappedSphereRings and MakeSkinSurface).
// Posture: "none" by default. Under gravity (supine, upright) the rest shape
// is not an equilibrium (nothing pre-stresses it): in supine the free ribs
// sag by about 8 mm and the dome, held against shear only by its local shape
// memory and the soft tendon links, slides posteriorly by centimetres; the
// lung layer then folds and the run stops at about 3 s (measured
// 2026-12-13). A gravity-loaded rest state is future work.
// Measured with the defaults (2026-12-13; 14.1k nodes: 2864 cavity, 3168
// rigid, lungs 2647, skin 5423; 1 ms step, one 4 s breath): apex down
// 20.0 mm (lowest at 1.5 s) and back to 0.17 mm; anterior abdominal wall out
// 3.5 mm and back; anterior end of the lowest rib up 10.4 mm, of the middle
// rib 3.8 mm; tidal volume 0.50 L (0.03 L above rest at 4 s); compartment
// pressure up to 85 Pa; compartment volume constant to 2e-15 relative. On a
// slow 8 s cycle (20 mm mesh) the volume/pressure loop's area is 0.98, 2.36
// and 5.0 mJ for damping times 0.8, 0.2 and 0.05 s.
int RunTrunkPhantom(const TrunkArgs& a) {
  if (!(a.height_m > 0) || !(a.width_m > 0) || !(a.depth_m > 0) || !(a.mean_edge_m > 0) || !(a.duration_s >= 0) ||
      !(a.time_step_s >= 0) || !(a.damping_time_s > 0) || !std::isfinite(a.height_m) || !std::isfinite(a.width_m) ||
      !std::isfinite(a.depth_m) || !std::isfinite(a.mean_edge_m) || !std::isfinite(a.duration_s))
    throw data_io::IoError("command line", "", "trunk parameters must be positive and finite");
  for (const auto& [option, k] : {std::pair<const char*, double>{"--diaphragm-k-N-per-m", a.diaphragm_k_N_per_m},
                                  {"--abdomen-k-N-per-m", a.abdomen_k_N_per_m},
                                  {"--diaphragm-k-elasticity-N-per-m", a.diaphragm_k_elasticity_N_per_m},
                                  {"--sternum-link-k-N-per-m", a.sternum_link_k_N_per_m},
                                  {"--rim-link-k-N-per-m", a.rim_link_k_N_per_m},
                                  {"--tendon-k-N-per-m", a.tendon_k_N_per_m},
                                  {"--wall-k-N-per-m", a.wall_k_N_per_m}})
    if (!(k >= 0) || !std::isfinite(k)) throw data_io::IoError(option, "", "a stiffness must be finite and >= 0 (N/m)");
  // Plausible human trunks (the rib ends stand 3 cm off the midline, so a
  // narrower cage has no room for them).
  for (const auto& [option, value, lo, hi] :
       {std::tuple<const char*, double, double, double>{"--height-m", a.height_m, 0.3, 1.2},
        {"--width-m", a.width_m, 0.15, 0.6},
        {"--depth-m", a.depth_m, 0.1, 0.5}})
    if (!(value >= lo && value <= hi)) {
      char range[64];
      std::snprintf(range, sizeof range, "must be in [%g, %g] m", lo, hi);
      throw data_io::IoError(option, "", range);
    }
  if (a.ribs < 2 || a.ribs > 24) throw data_io::IoError("--ribs", "", "the number of rib pairs must be in 2..24");
  if (a.mean_edge_m > 0.1 * a.depth_m)
    throw data_io::IoError("--mean-edge-m", "", "the mean edge must not exceed a tenth of the depth");
  // Node counts grow as 1 / edge^2: 2 mm is about 350k nodes for an adult trunk.
  if (a.mean_edge_m < 0.002 * std::max(1.0, a.height_m / 0.6))
    throw data_io::IoError("--mean-edge-m", "", "the mean edge must be at least 2 mm (per 0.6 m of height)");
  const Eigen::Vector3d g = GravityForPosture(a.posture);
  const Json gravity = Json::array({g.x(), g.y(), g.z()});
  data_io::MakeDirectories(a.out);
  const int N = a.ribs;
  const double H = a.height_m, W = a.width_m, D = a.depth_m;
  const double z_top = 0.5 * H;           // posterior end of the first rib
  const double z_pelvis = -0.45 * H;      // bottom of the abdomen
  const double drop = 0.1 * H;            // anterior slope of each rib
  const double z_low = 0.6 * drop;        // posterior end of the lowest rib
  const double rib_w = 0.012, rib_h = 0.008;
  const double end_x = 0.03;              // |x| of the rib ends, next to the spine and the sternum
  const double dome_h = 0.12 * H;
  Json regions = Json::array(), joints = Json::array(), links = Json::array(), track = Json::array();
  std::vector<std::string> rib_names;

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
    Eigen::MatrixX3d path(2, 3);
    path << 0, -(B_max + 0.02), z_pelvis, 0, -(B_max + 0.02), z_top + 0.03;
    Eigen::MatrixX3d V;
    sim::MatrixX3i F;
    sim::MakeBoxTube(path, 0.03, 0.03, &V, &F);
    regions.push_back(O{{"name", "spine"}, {"kind", "rigid"}, {"mesh", WriteMeshPly(a.out, "spine", V, F)},
                        {"mass_kg", 1.0}, {"rigid", O{{"motion", "fixed"}}}});
  }
  // Ribs.
  std::vector<Eigen::MatrixX3d> rib_V;
  std::vector<std::string> rib_region;
  int rigid_nodes = 8;
  for (int i = 0; i < N; ++i)
    for (int side : {1, -1}) {
      const Eigen::MatrixX3d line = sim::RibCentreLine(A[i], B[i], zp[i], drop, gap[i], side, a.mean_edge_m);
      Eigen::MatrixX3d V;
      sim::MatrixX3i F;
      sim::MakeBoxTube(line, rib_w, rib_h, &V, &F);
      const std::string name = RibName(side, i);
      regions.push_back(O{{"name", name}, {"kind", "rigid"}, {"mesh", WriteMeshPly(a.out, name, V, F)},
                          {"mass_kg", 0.08}, {"damping_N_s_per_m", 0.08 / V.rows() / a.damping_time_s},
                          {"rigid", O{{"motion", "free"}}}});
      rib_V.push_back(V);
      rib_region.push_back(name);
      rib_names.push_back(name);
      rigid_nodes += static_cast<int>(V.rows());
      Eigen::Vector3d axis = (line.row(1) - line.row(0)).transpose();
      axis.z() = 0;
      joints.push_back(O{{"name", "costovertebral_" + name.substr(4)}, {"type", "hinge"}, {"region_a", name},
                         {"region_b", "spine"},
                         {"anchor_m", Json::array({line(0, 0), line(0, 1), line(0, 2)})},
                         {"axis", Json::array({axis.x(), axis.y(), axis.z()})}});
    }
  // Sternum along the anterior ends of the true ribs.
  const int n_true = std::min(7, N);
  {
    const double y0 = B[0] * std::cos(gap[0]) , y1 = B[n_true - 1] * std::cos(gap[n_true - 1]);
    Eigen::MatrixX3d path(2, 3);
    path << 0, y0, zp[0] - drop + 0.02, 0, y1, zp[n_true - 1] - drop - 0.02;
    Eigen::MatrixX3d V;
    sim::MatrixX3i F;
    sim::MakeBoxTube(path, 0.03, 0.012, &V, &F);
    regions.push_back(O{{"name", "sternum"}, {"kind", "rigid"}, {"mesh", WriteMeshPly(a.out, "sternum", V, F)},
                        {"mass_kg", 0.1}, {"damping_N_s_per_m", 0.1 / 8 / a.damping_time_s},
                        {"rigid", O{{"motion", "free"}}}});
  }
  for (int i = 0; i < N; ++i)
    for (int s = 0; s < 2; ++s) {
      const int r = 2 * i + s;
      const int last = static_cast<int>(rib_V[r].rows()) - 4;
      const std::string to = i < n_true ? "sternum" : rib_region[r - 2];
      for (int k = 0; k < 4; ++k)
        links.push_back(O{{"name", "costal_" + rib_region[r].substr(4) + "_" + std::to_string(k)},
                          {"region_a", rib_region[r]}, {"vertex_a", last + k}, {"region_b", to},
                          {"k_N_per_m", a.sternum_link_k_N_per_m}});
    }

  // Diaphragm + abdomen.
  const double a_d = A[N - 1] - 0.02, b_d = B[N - 1] - 0.02;
  const double abd_depth = -z_pelvis;
  Eigen::MatrixX3d Vc;
  sim::MatrixX3i Fd, Fa;
  MeshWithMeanEdgeAtMost(a.mean_edge_m, [&](double edge_m) {
    sim::MakeDomeAbdomen(edge_m, a_d, b_d, 0.0, dome_h, abd_depth, &Vc, &Fd, &Fa);
    sim::MatrixX3i F(Fd.rows() + Fa.rows(), 3);
    F << Fd, Fa;
    return sim::MeanEdgeLength(Vc, F);
  });
  Eigen::MatrixX3d Vd, Va;
  sim::MatrixX3i Fd2, Fa2;
  std::vector<int> orig_d, orig_a;
  sim::ExtractSubmesh(Vc, Fd, &Vd, &Fd2, &orig_d);
  sim::ExtractSubmesh(Vc, Fa, &Va, &Fa2, &orig_a);
  const std::vector<int> rim = sim::BoundaryVertices(Fd2, static_cast<int>(Vd.rows()));
  std::vector<int> apex_ring;
  int apex_vertex = 0;
  for (int i = 0; i < Vd.rows(); ++i) {
    const double r2 = std::pow(Vd(i, 0) / a_d, 2) + std::pow(Vd(i, 1) / b_d, 2);
    if (r2 < 0.04) apex_ring.push_back(i);
    if (Vd(i, 2) > Vd(apex_vertex, 2)) apex_vertex = i;
  }
  const double dome_mass = 0.3, abdomen_mass = 3.0;
  const double nodes_cavity = static_cast<double>(Vc.rows());
  regions.push_back(O{
      {"name", "diaphragm"},
      {"kind", "muscular"},
      {"mesh", WriteMeshPly(a.out, "diaphragm", Vd, Fd2)},
      {"mass_kg", dome_mass},
      {"k_elasticity_N_per_m", a.diaphragm_k_elasticity_N_per_m},
      {"damping_N_s_per_m", (dome_mass + abdomen_mass) / nodes_cavity / a.damping_time_s},
      {"contraction",
       O{{"k_N_per_m", a.diaphragm_k_N_per_m},
         {"rims", O{{"a", rim}, {"b", apex_ring}}},
         {"min_abs_cos", 0.7},
         {"max_contraction", a.max_contraction},
         {"activation", O{{"periodic", O{{"period_s", a.period_s}, {"contraction_s", a.contraction_s},
                                          {"relaxation_s", a.relaxation_s}, {"start_s", 0.0},
                                          {"peak", a.activation_peak}}}}}}}});
  regions.push_back(O{{"name", "abdomen"},
                      {"kind", "elastic"},
                      {"mesh", WriteMeshPly(a.out, "abdomen", Va, Fa2)},
                      {"mass_kg", abdomen_mass},
                      {"k_elasticity_N_per_m", a.abdomen_k_N_per_m},
                      {"damping_N_s_per_m", (dome_mass + abdomen_mass) / nodes_cavity / a.damping_time_s}});
  // Rim links: each rim vertex to the nearest rib (by its vertices).
  for (int v : rim) {
    double best = 1e300;
    int best_r = 0;
    for (size_t r = 0; r < rib_V.size(); ++r) {
      const double d2 = (rib_V[r].rowwise() - Vd.row(v)).rowwise().squaredNorm().minCoeff();
      if (d2 < best) {
        best = d2;
        best_r = static_cast<int>(r);
      }
    }
    links.push_back(O{{"name", "rim_" + std::to_string(v)}, {"region_a", "diaphragm"}, {"vertex_a", v},
                      {"region_b", rib_region[best_r]}, {"k_N_per_m", a.rim_link_k_N_per_m}});
  }
  // The central tendon hangs from the mediastinum (pericardium): a fixed
  // rigid box 6 cm above the apex, elastic links from the apex ring to it.
  // They give the dome's centre its recoil on relaxation (the shape memory
  // alone is local and hardly resists a flattened dome).
  {
    Eigen::MatrixX3d path(2, 3);
    path << 0, -0.02, dome_h + 0.06, 0, 0.02, dome_h + 0.06;
    Eigen::MatrixX3d V;
    sim::MatrixX3i F;
    sim::MakeBoxTube(path, 0.04, 0.03, &V, &F);
    regions.push_back(O{{"name", "mediastinum"}, {"kind", "rigid"},
                        {"mesh", WriteMeshPly(a.out, "mediastinum", V, F)}, {"mass_kg", 0.5},
                        {"rigid", O{{"motion", "fixed"}}}});
    if (apex_ring.empty()) throw data_io::IoError("--mean-edge-m", "", "the mesh is too coarse for the dome's apex ring");
    for (int v : apex_ring)
      links.push_back(O{{"name", "tendon_" + std::to_string(v)}, {"region_a", "diaphragm"}, {"vertex_a", v},
                        {"region_b", "mediastinum"},
                        {"k_N_per_m", a.tendon_k_N_per_m / static_cast<double>(apex_ring.size())}});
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
    if (r > 0 && Va(i, 2) < -0.01 && ey / r < -0.8) posterior.push_back(i);
    else wall.push_back(i);
  }
  Json loads = Json::array({O{{"type", "laf"}, {"name", "abdominal_wall"},
                              {"elements", O{{"region", "abdomen"}, {"vertices", wall}}},
                              {"total_k_N_per_m", a.wall_k_N_per_m}}});
  Json constraints = Json::array(
      {O{{"type", "fixed"}, {"name", "pelvic_floor"},
         {"elements", O{{"region", "abdomen"}, {"below_z_m", z_pelvis + 0.03}}}},
       O{{"type", "fixed"}, {"name", "posterior_abdominal_wall"},
         {"elements", O{{"region", "abdomen"}, {"vertices", posterior}}}}});

  // Layers: the lungs above the dome and inside the ribs, the skin outside
  // the abdomen and the ribs (open at the neck).
  const sim::RibCage cage{A, B, zp, drop};
  const double lung_gap = 0.005, lung_wall = 0.02, lung_inset = 0.5 * rib_w + 0.006;
  const double lung_height = z_top - dome_h - lung_gap - lung_wall - 0.01;
  Eigen::MatrixX3d Vl;
  sim::MatrixX3i Fl;
  MeshWithMeanEdgeAtMost(a.mean_edge_m, [&](double edge_m) {
    sim::MakeLungSurface(edge_m, a_d, b_d, 0.0, lung_gap, dome_h, lung_wall, lung_height, cage, lung_inset, &Vl, &Fl);
    return sim::MeanEdgeLength(Vl, Fl);
  });
  Json lung_follows = rib_names;
  lung_follows.push_back("diaphragm");
  regions.push_back(O{{"name", "lungs"}, {"kind", "layer"}, {"mesh", WriteMeshPly(a.out, "lungs", Vl, Fl)},
                      {"layer", O{{"follows", lung_follows}}}});
  Eigen::MatrixX3d Vs;
  sim::MatrixX3i Fs;
  MeshWithMeanEdgeAtMost(a.mean_edge_m, [&](double edge_m) {
    sim::MakeSkinSurface(a_d, b_d, 0.0, abd_depth, z_top, z_low, cage, 0.5 * rib_w + 0.004, edge_m, &Vs, &Fs);
    return sim::MeanEdgeLength(Vs, Fs);
  });
  Json skin_follows = rib_names;
  skin_follows.push_back("sternum");
  skin_follows.push_back("abdomen");
  regions.push_back(O{{"name", "skin"}, {"kind", "layer"}, {"mesh", WriteMeshPly(a.out, "skin", Vs, Fs)},
                      {"layer", O{{"follows", skin_follows}}}});

  Json compartment = O{{"name", "abdomen_compartment"}, {"regions", Json::array({"diaphragm", "abdomen"})},
                       {"tolerance_relative", 1e-12}};
  const int mid = std::min(N - 1, N / 2 - 1 > 0 ? N / 2 - 1 : 0);
  const Eigen::MatrixX3d& mid_rib = rib_V[2 * mid];
  const int mid_end = static_cast<int>(mid_rib.rows()) - 4;
  track.push_back(O{{"name", "apex"}, {"region", "diaphragm"}, {"vertex", apex_vertex}});
  track.push_back(O{{"name", "abdomen_front"}, {"region", "abdomen"},
                    {"nearest_to_m", Json::array({0.0, b_d, -0.4 * abd_depth})}});
  track.push_back(O{{"name", "rib_end"}, {"region", rib_region[2 * mid]}, {"vertex", mid_end}});
  track.push_back(O{{"name", "lowest_rib_end"}, {"region", rib_region[2 * (N - 1)]},
                    {"vertex", static_cast<int>(rib_V[2 * (N - 1)].rows()) - 4}});
  track.push_back(O{{"name", "sternum"}, {"region", "sternum"}, {"vertex", 0}});

  std::ostringstream description;
  description << "respira phantom trunk: the generic trunk of the source paper's Figure 4 (RAS, metres, z = 0 at "
                 "the diaphragm rim): fixed rigid spine, "
              << N << " pairs of free rigid ribs hinged to the spine and tied by elastic links to a free rigid "
                 "sternum (or the rib above), a muscular diaphragm dome contracting along rim-to-apex fibres "
                 "(periodic activation: "
              << a.contraction_s << " s contraction, " << a.relaxation_s << " s relaxation, period " << a.period_s
              << " s), its rim linked to the nearest ribs, an elastic abdomen closing it (pelvic floor fixed), the "
                 "incompressible compartment abdomen_compartment = diaphragm + abdomen, and the layers lungs "
                 "(lungs.volume_m3 is the lung volume) and skin. Posture "
              << a.posture << ". Tracked: apex (dome apex), abdomen_front, rib_end (anterior end of "
              << rib_region[2 * mid] << "), lowest_rib_end, sternum.";
  Json scene = O{
      {"format", "respira-scene"},
      {"version", data_io::kSceneFormatVersion},
      {"description", description.str()},
      {"simulation", O{{"time_step_s", 1e-3}, {"duration_s", a.duration_s}, {"integrator", "symplectic_euler"},
                       {"threads", 1},
                       {"stability_guard", O{{"enabled", true}, {"max_fraction_of_edge", 0.5}}}}},
      {"environment", O{{"gravity_m_per_s2", gravity}}},
      {"regions", regions},
      {"compartments", Json::array({compartment})},
      {"loads", loads},
      {"constraints", constraints},
      {"joints", joints},
      {"links", links},
      {"monitors", O{{"track", track}}},
  };
  // Time step: 1 ms (stable with the defaults at 10 and 20 mm: the ring
  // meshes have no short edges), or the critical step at rest if that is
  // smaller (twice StableTimeStep, which lumps the stiff costal links onto
  // the light rib nodes although they move as rigid bodies).
  double time_step_s = a.time_step_s;
  if (!(time_step_s > 0))
    time_step_s = std::min(1e-3, 2 * StableTimeStep(scene, a.out));
  WritePhantomScene(scene, a.out, time_step_s);
  sim::MatrixX3i Fc(Fd.rows() + Fa.rows(), 3);
  Fc << Fd, Fa;
  std::printf("trunk: %d rib pairs, %lld cavity nodes (diaphragm %lld, abdomen %lld; mean edge %.2f mm), %d rigid "
              "nodes, lungs %lld nodes (mean edge %.2f mm), skin %lld nodes (mean edge %.2f mm)\n",
              N, static_cast<long long>(Vc.rows()), static_cast<long long>(Vd.rows()),
              static_cast<long long>(Va.rows()), 1e3 * sim::MeanEdgeLength(Vc, Fc), rigid_nodes,
              static_cast<long long>(Vl.rows()), 1e3 * sim::MeanEdgeLength(Vl, Fl),
              static_cast<long long>(Vs.rows()), 1e3 * sim::MeanEdgeLength(Vs, Fs));
  return 0;
}
}  // namespace

void AddTrunkPhantom(CLI::App& phantom, CommandRunner& run) {
  auto a = std::make_shared<TrunkArgs>();
  auto* cmd = phantom.add_subcommand(
      "trunk",
      "The generic trunk (the source paper's Figure 4): fixed spine, hinged rigid ribs tied to a sternum, muscular "
      "diaphragm dome, elastic abdomen (incompressible compartment with the dome), lung and skin layers; one breath");
  cmd->add_option("--out", a->out, "Output directory (scene.json and the meshes, PLY in metres)")->required();
  cmd->add_option("--height-m", a->height_m, "Trunk height, pelvic floor to the first rib (m)")->capture_default_str();
  cmd->add_option("--width-m", a->width_m, "Lateral extent of the lowest ribs (m)")->capture_default_str();
  cmd->add_option("--depth-m", a->depth_m, "Antero-posterior extent of the lowest ribs (m)")->capture_default_str();
  cmd->add_option("--ribs", a->ribs, "Number of rib pairs (2..24)")->capture_default_str();
  cmd->add_option("--mean-edge-m", a->mean_edge_m, "Target mean edge of the meshes (m)")->capture_default_str();
  cmd->add_option("--posture", a->posture,
                  "supine (gravity -y), upright (gravity -z) or none. The rest shape is balanced only without "
                  "gravity: under supine or upright gravity the dome and the ribs sag and the run may stop early")
      ->capture_default_str();
  cmd->add_option("--duration-s", a->duration_s, "Simulated duration (s)")->capture_default_str();
  cmd->add_option("--period-s", a->period_s, "Breathing period (s)")->capture_default_str();
  cmd->add_option("--contraction-s", a->contraction_s, "Diaphragm contraction phase (s)")->capture_default_str();
  cmd->add_option("--relaxation-s", a->relaxation_s, "Diaphragm relaxation phase (s)")->capture_default_str();
  cmd->add_option("--activation-peak", a->activation_peak, "Peak activation in [0, 1]")->capture_default_str();
  cmd->add_option("--diaphragm-k-N-per-m", a->diaphragm_k_N_per_m,
                  "Contraction stiffness per fibre segment at full activation (N/m)")
      ->capture_default_str();
  cmd->add_option("--max-contraction", a->max_contraction, "Fibre target shortening in [0, 1)")
      ->capture_default_str();
  cmd->add_option("--abdomen-k-N-per-m", a->abdomen_k_N_per_m, "Abdomen shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--diaphragm-k-elasticity-N-per-m", a->diaphragm_k_elasticity_N_per_m,
                  "Diaphragm shape-memory stiffness per node (N/m)")
      ->capture_default_str();
  cmd->add_option("--sternum-link-k-N-per-m", a->sternum_link_k_N_per_m,
                  "Stiffness of each costal link (rib end to sternum or rib above, 4 per rib end) (N/m)")
      ->capture_default_str();
  cmd->add_option("--rim-link-k-N-per-m", a->rim_link_k_N_per_m,
                  "Stiffness of each link from a diaphragm rim vertex to the nearest rib (N/m)")
      ->capture_default_str();
  cmd->add_option("--tendon-k-N-per-m", a->tendon_k_N_per_m,
                  "Total stiffness of the links from the dome's apex ring to the mediastinum, shared equally (N/m)")
      ->capture_default_str();
  cmd->add_option("--wall-k-N-per-m", a->wall_k_N_per_m,
                  "Total stiffness of the abdominal wall's LAFs towards its rest shape, shared equally by its free vertices (N/m)")
      ->capture_default_str();
  cmd->add_option("--damping-time-s", a->damping_time_s, "Viscous time constant m_i / c_i of the medium (s)")
      ->capture_default_str();
  cmd->add_option("--time-step-s", a->time_step_s,
                  "Time step (s); default (0): 1 ms, or the critical time step at rest if that is smaller")
      ->capture_default_str();
  cmd->callback([a, &run] { run = [a] { return RunTrunkPhantom(*a); }; });
}

}  // namespace respira::apps::phantom
