// CGAL stays in this file: see mesh_self_intersection.h.
#include "mesh_self_intersection.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <array>
#include <iterator>
#include <vector>

namespace respira::registration::internal {

std::vector<std::pair<int, int>> SelfIntersections(const Eigen::MatrixX3d& V,
                                                   const Eigen::Matrix<int, Eigen::Dynamic, 3>& F) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Point = Kernel::Point_3;
  namespace PMP = CGAL::Polygon_mesh_processing;
  std::vector<Point> points;
  points.reserve(static_cast<size_t>(V.rows()));
  for (Eigen::Index i = 0; i < V.rows(); ++i) points.emplace_back(V(i, 0), V(i, 1), V(i, 2));
  std::vector<std::array<std::size_t, 3>> faces;
  faces.reserve(static_cast<size_t>(F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    faces.push_back({static_cast<std::size_t>(F(f, 0)), static_cast<std::size_t>(F(f, 1)),
                     static_cast<std::size_t>(F(f, 2))});
  // The region meshes are manifold and oriented (the scene loader requires
  // it for shape memory); orienting the soup only splits what is not. Both
  // keep the triangles' order, so face i of the mesh is row i of F.
  PMP::orient_polygon_soup(points, faces);
  using Mesh = CGAL::Surface_mesh<Point>;
  Mesh mesh;
  PMP::polygon_soup_to_polygon_mesh(points, faces, mesh);
  std::vector<std::pair<Mesh::Face_index, Mesh::Face_index>> found;
  PMP::self_intersections(mesh, std::back_inserter(found));
  std::vector<std::pair<int, int>> pairs;
  for (const auto& [f, g] : found) {
    const int a = static_cast<int>(f.idx()), b = static_cast<int>(g.idx());
    pairs.emplace_back(std::min(a, b), std::max(a, b));
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

}  // namespace respira::registration::internal
