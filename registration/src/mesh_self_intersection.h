#pragma once
// Self-intersection test of one triangle mesh, with CGAL behind this header
// (CGAL's headers take long to compile: only mesh_self_intersection.cpp
// includes them).
#include <Eigen/Core>
#include <utility>
#include <vector>

namespace respira::registration::internal {

// The pairs (f, g), f < g, of non-adjacent triangles of (V: #V by 3, F: #F
// by 3) that intersect (CGAL::Polygon_mesh_processing::self_intersections,
// the pair-listing form of does_self_intersect), rows of F, sorted.
std::vector<std::pair<int, int>> SelfIntersections(const Eigen::MatrixX3d& V,
                                                   const Eigen::Matrix<int, Eigen::Dynamic, 3>& F);

}  // namespace respira::registration::internal
