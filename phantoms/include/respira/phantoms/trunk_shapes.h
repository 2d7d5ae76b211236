#pragma once
// Rest shapes of the generic trunk (the source paper's Figure 4), for
// `respira phantom trunk` and tests. Pure, deterministic functions.
// V: #V by 3 positions (m, RAS: x right, y anterior, z superior),
// F: #F by 3 corner indices, counter-clockwise seen from outside.
#include <functional>
#include <vector>

#include <Eigen/Core>

#include "respira/sim/geometry.h"

namespace respira::phantoms {

using sim::MatrixX3i;

// A closed tube of rectangular cross-section (width_m along the in-plane
// normal n1 = normalize(t x ref), height_m along n2 = n1 x t, with t the
// path tangent and ref = +z, or +y where t is nearly parallel to z) swept
// along the polyline `path` (#P >= 2 by 3, m), closed by a flat cap at each
// end: 4 #P vertices, 8 (#P - 1) + 4 triangles, outward orientation
// (checked by the signed volume). Preconditions: #P >= 2, consecutive points
// distinct, width_m, height_m > 0.
void MakeBoxTube(const Eigen::MatrixX3d& path, double width_m, double height_m, Eigen::MatrixX3d* V, MatrixX3i* F);

// The triangulation of a mesh that is the mirror image (x -> -x) of `twin`:
// V's vertices are twin_V's mirrored, in any order; the result is twin_F with
// each index moved to its mirrored vertex and the winding reversed, so the
// outward normals stay outward and the two meshes are exact mirror images
// (the same volume). Why: a mesh generated separately for each side can
// split its quads along the other diagonal (the left and right ribs' volumes
// differed by 2.2%, issue 12 item 5). Throws std::invalid_argument when a
// twin vertex has no mirror in V within 1e-12 m.
MatrixX3i MirroredTriangles(const Eigen::MatrixX3d& V, const Eigen::MatrixX3d& twin_V, const MatrixX3i& twin_F);

// MakeBoxTube along the straight segment from `from` to `to` (m).
void MakeStraightBoxTube(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double width_m, double height_m,
                         Eigen::MatrixX3d* V, MatrixX3i* F);

// Points of one rib's centre line: the half ellipse x = side A cos(psi),
// y = B sin(psi), psi from -pi/2 + gap_rad (posterior, next to the spine) to
// pi/2 - gap_rad (anterior, next to the sternum), the anterior end lowered by
// drop_m: z = z_posterior_m - drop_m (sin psi - s0) / (s1 - s0) with
// s0 = sin(-pi/2 + gap_rad), s1 = sin(pi/2 - gap_rad) (ribs slope down to the
// front, so elevation swings the anterior end up and forward).
// side = +1 (right) or -1 (left). The points are
// spaced about spacing_m along the arc (at least 3 points).
Eigen::MatrixX3d RibCentreLine(double A_m, double B_m, double z_posterior_m, double drop_m, double gap_rad, int side,
                               double spacing_m);

// The rib cage's centre-line ellipses: rib i (0 = top) runs along
// (A_m[i] cos psi, B_m[i] sin psi) at height
// z_posterior_m[i] - drop_m (1 + sin psi) / 2 (RibCentreLine with a small gap).
struct RibCage {
  std::vector<double> A_m, B_m, z_posterior_m;
  double drop_m = 0;
};

// Semi-axes (m) of the cage at ellipse parameter psi (in [-pi/2, pi/2], the
// same on both sides) and height z_m: linear between the two ribs whose
// heights at psi bracket z_m, the top or bottom rib's outside them.
// Precondition: at least one rib, z_posterior_m decreasing.
void CageSemiAxes(const RibCage& cage, double psi, double z_m, double* A_m, double* B_m);

// A closed surface meshed by rings of latitude of the unit sphere, then
// mapped: vertex = map(u) with u = (sin t cos p, sin t sin p, cos t), t the
// polar angle (0 at +z), p the azimuth. The rings are spaced along the
// mapped meridians (their length averaged over 16 azimuths) so that the
// spacing is about edge_m sqrt(3) / 2, a ring always lies on the equator
// t = pi / 2 (a seam such as the diaphragm's rim), each ring has about
// (mapped circumference / edge_m) vertices (at least 3) at equal mapped arc
// length, and consecutive rings are zipped by arc-length fraction, so the
// triangles are close to equilateral with a mean edge near edge_m wherever
// the map is smooth (unlike a mapped icosphere, whose density follows the
// sphere and not the mapped surface). The poles are single vertices.
// Faces are counter-clockwise outward (checked by the signed volume).
// *polar_angle_rad (optional): t of each vertex, e.g. to split the surface
// at the equator. Preconditions: edge_m > 0, map smooth and injective.
void MakeMappedSphereRings(const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& map, double edge_m,
                           Eigen::MatrixX3d* V, MatrixX3i* F, std::vector<double>* polar_angle_rad = nullptr);

// The diaphragm + abdomen closed surface, MakeMappedSphereRings of
// (x, y, z) -> (a x, b y, z_rim + h z) for z >= 0 (the dome, apex at
// z_rim + h) and (a x, b y, z_rim + d z) for z < 0 (the abdomen, bottom at
// z_rim - d), mean edge about edge_m. Faces above the equator ring (the rim,
// z = z_rim) go to *F_dome, the others to *F_abdomen; both index the same
// *V, and the rim vertices are shared. Preconditions: edge_m, a, b, h, d > 0.
void MakeDomeAbdomen(double edge_m, double a_m, double b_m, double z_rim_m, double dome_height_m,
                     double abdomen_depth_m, Eigen::MatrixX3d* V, MatrixX3i* F_dome, MatrixX3i* F_abdomen);

// The lungs as one closed surface above the dome, inside the cage,
// MakeMappedSphereRings of this map of the unit sphere point (x, y, z), with
// r^2 = x^2 + y^2, psi = atan2(y, |x|), c = footprint and
// base(r) = z_rim + gap + h sqrt(max(0, 1 - c^2 r^2)) (the dome raised by gap,
// at the lung's foot): the lower hemisphere maps to (c a x, c b y,
// base(r) + wall (1 + z)) and the upper one to (sx x, sy y, z') with
// z' = base(r) + wall + lung_height sqrt(z), sx = min(c a, A - inset),
// sy = min(c b, B - inset), (A, B) = CageSemiAxes(cage, psi, z'): the lungs
// follow the dome from above and the ribs from inside. A footprint c < 1
// leaves the dome's lateral part (r > c) under no lung: the costophrenic
// recess, where the dome lies against the lower ribs (zone of apposition).
// Preconditions: edge_m, a, b, h, lung_height > 0, wall >= 0, c in (0, 1].
void MakeLungSurface(double edge_m, double a_m, double b_m, double z_rim_m, double gap_m, double dome_height_m,
                     double wall_m, double lung_height_m, const RibCage& cage, double inset_m, double footprint,
                     Eigen::MatrixX3d* V, MatrixX3i* F);

// The skin, an open surface (open at the neck) on rings spaced about edge_m,
// each with about (its length / edge_m) vertices (at least 8) at equal steps
// of phi, zipped as in MakeMappedSphereRings (no slivers at the pole): from
// a single vertex at the bottom pole, the abdomen part
// ((a + offset) sin(t) cos(phi), (b + offset) sin(t) sin(phi),
// z_rim + (d + offset) cos(t)), t from pi to pi/2 (MakeDomeAbdomen's abdomen
// moved out by about offset), then the cage part at heights z from z_rim to
// z_top: ((S_A + offset) cos(phi), (S_B + offset) sin(phi), z) with
// (S_A, S_B) = CageSemiAxes(cage, atan2(sin phi, |cos phi|), z) blended
// linearly from (a, b) over z in [z_rim, z_rim + blend_m].
// Preconditions: a, b, d, z_top - z_rim, edge_m > 0, blend_m >= 0.
void MakeSkinSurface(double a_m, double b_m, double z_rim_m, double abdomen_depth_m, double z_top_m, double blend_m,
                     const RibCage& cage, double offset_m, double edge_m, Eigen::MatrixX3d* V, MatrixX3i* F);

// The vertices used by F_sub, renumbered 0.. in increasing original order:
// *V_out = V rows of those vertices, *F_out = F_sub renumbered, and
// *original[i] = the original index of new vertex i.
void ExtractSubmesh(const Eigen::MatrixX3d& V, const MatrixX3i& F_sub, Eigen::MatrixX3d* V_out, MatrixX3i* F_out,
                    std::vector<int>* original);

// Vertices on boundary edges (edges used by exactly one triangle), sorted.
std::vector<int> BoundaryVertices(const MatrixX3i& F, int num_vertices);

// Mean edge length (m) over the unique edges of F.
double MeanEdgeLength(const Eigen::MatrixX3d& V, const MatrixX3i& F);

}  // namespace respira::phantoms
