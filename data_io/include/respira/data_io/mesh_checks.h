#pragma once
// Topology and geometry checks of a triangle mesh, as a pure function that
// returns a small report. Used by `respira info` and by the scene loader
// (RequireClosedManifold) where the simulator needs a closed surface.
//
// Definitions (an edge is an unordered pair of distinct vertex indices that
// appear consecutively in some triangle):
//   boundary edge      an edge used by exactly one triangle
//   closed             no boundary edges (and at least one triangle)
//   manifold           every edge is used by at most two triangles, and at
//                      every vertex the incident triangles form a single fan
//                      (connected through shared edges): no "bow-tie" vertex
//   consistently       no directed edge (i -> j, in triangle order) occurs
//   oriented           twice: two triangles sharing an edge traverse it in
//                      opposite directions
//   degenerate         a triangle with a repeated index, or with zero area
//                      (|(b-a) x (c-a)| <= 1e-12 * (longest edge)^2)
//   boundary loops     connected components of the boundary-edge graph
//   Euler              chi = V - E + F, V counting only vertices used by a
//   characteristic     triangle (a closed genus-g surface has 2 - 2g)
// Lengths, areas and volumes are in SI (metres, m^2, m^3) whatever mesh.unit.
// Volume = sum over triangles of a . (b x c) / 6 (divergence theorem): signed,
// positive when the triangles are counter-clockwise seen from outside; it is
// reported only for a closed mesh (NaN otherwise).
#include <array>
#include <string>

#include "respira/data_io/mesh.h"

namespace respira::data_io {

struct MeshReport {
  int vertices = 0;              // rows of V
  int unreferenced_vertices = 0; // vertices used by no triangle
  int triangles = 0;             // rows of F
  int edges = 0;                 // unique undirected edges
  int boundary_edges = 0;
  int nonmanifold_edges = 0;     // used by 3 or more triangles
  int nonmanifold_vertices = 0;  // whose incident triangles form 2+ fans
  int misoriented_edges = 0;     // edges traversed twice in the same direction
  int degenerate_triangles = 0;
  int boundary_loops = 0;
  int components = 0;            // connected components (through shared edges or vertices)
  int euler_characteristic = 0;
  bool closed = false;
  bool manifold = false;
  bool oriented = false;         // consistently oriented

  double area_m2 = 0.0;
  double volume_m3 = 0.0;        // signed; NaN unless closed
  double mean_edge_length_m = 0.0;  // over unique edges; 0 when there are none
  double min_edge_length_m = 0.0;

  // One offending edge (vertex indices) per kind of defect, {-1, -1} if none,
  // so that messages can point at the problem.
  std::array<int, 2> example_boundary_edge{-1, -1};
  std::array<int, 2> example_nonmanifold_edge{-1, -1};
  std::array<int, 2> example_misoriented_edge{-1, -1};
  int example_nonmanifold_vertex = -1;
  int example_degenerate_triangle = -1;

  // One paragraph, e.g. "8 vertices, 12 triangles, 18 edges; closed, manifold,
  // consistently oriented; 0 degenerate triangles; 1 component, Euler
  // characteristic 2; area 6 m^2, volume 1 m^3; edge length mean 1.14 m, min 1 m."
  std::string Summary() const;
};

// Pure: no I/O. Indices out of range of V throw IoError (field "F").
MeshReport CheckMesh(const Mesh& mesh);

// Throws IoError(name, "", ...) unless the mesh has triangles and is closed,
// manifold and consistently oriented; the message says which defects were
// found, how many, and one example of each (vertex indices). Degenerate
// triangles and the sign of the volume are not checked here.
void RequireClosedManifold(const Mesh& mesh, const std::string& name);

}  // namespace respira::data_io
