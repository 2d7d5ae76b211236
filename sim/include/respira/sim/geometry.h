#pragma once
// Geometry as free functions on {V, F}:
//   V: #V by 3 positions (m), F: #F by 3 corner indices, counter-clockwise
//   seen from outside.
#include <string>
#include <vector>

#include <Eigen/Core>

namespace respira::sim {

using MatrixX3i = Eigen::Matrix<int, Eigen::Dynamic, 3>;

// Icosphere of radius_m centred at centre_m: the icosahedron subdivided
// `subdivisions` times (10 * 4^s + 2 nodes: 12, 42, 162, 642, 2562, 10242,
// 40962, ...), vertices projected onto the sphere. Deterministic.
void MakeIcosphere(int subdivisions, double radius_m, const Eigen::Vector3d& centre_m,
                   Eigen::MatrixX3d* V, MatrixX3i* F);
// The subdivision level whose node count is `nodes`, or -1 if none.
int IcosphereSubdivisionsForNodes(int nodes);

// Signed enclosed volume (m^3) and total area (m^2).
double MeshVolume(const Eigen::MatrixX3d& V, const MatrixX3i& F);
double MeshArea(const Eigen::MatrixX3d& V, const MatrixX3i& F);
// Lumped vertex areas: a third of each incident triangle's area (#V).
Eigen::VectorXd VertexAreas(const Eigen::MatrixX3d& V, const MatrixX3i& F);
// Length of the shortest edge incident to each vertex (#V; +inf if isolated).
Eigen::VectorXd ShortestIncidentEdge(const Eigen::MatrixX3d& V, const MatrixX3i& F);

// Topology summary used by the builder to validate surfaces.
struct SurfaceTopology {
  bool closed = false;           // no boundary edge
  bool edge_manifold = false;    // every edge in at most 2 triangles
  bool oriented = false;         // every interior edge used once in each direction
  int boundary_edges = 0;
  int non_manifold_edges = 0;
  int degenerate_triangles = 0;  // repeated corner index
};
SurfaceTopology AnalyzeSurface(const MatrixX3i& F, int num_vertices);

// Best rigid alignment (Kabsch, no scaling) of P onto Q (both #V by 3):
// returns the RMS and maximum residual after alignment in metres.
void RigidAlignmentError(const Eigen::MatrixX3d& P, const Eigen::MatrixX3d& Q, double* rms_m,
                         double* max_m);

}  // namespace respira::sim
