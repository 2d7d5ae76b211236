#include "respira/sim/layer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace respira::sim {

LayerBinding BindLayer(const Matrix3X<double>& x, const std::vector<Index>& layer_nodes, const Triangles& followed,
                       std::optional<double> offset_m) {
  if (followed.rows() == 0 && !layer_nodes.empty())
    throw std::invalid_argument("BindLayer: the followed surface has no triangles");
  if (offset_m && !std::isfinite(*offset_m)) throw std::invalid_argument("BindLayer: offset_m is not finite");
  for (Index e : layer_nodes)
    if (e < 0 || e >= x.cols())
      throw std::invalid_argument("BindLayer: layer node " + std::to_string(e) + " is not an element index (there are " +
                                  std::to_string(x.cols()) + ")");
  SurfaceSearch search;
  search.Build(x, followed);  // validates the followed indices
  for (Index e : layer_nodes)
    if (search.IsSurfaceElement(e))
      throw std::invalid_argument("BindLayer: layer node " + std::to_string(e) +
                                  " is also a vertex of the followed surface");

  LayerBinding b;
  b.followed = followed;
  b.followed_vertices = search.vertices();
  b.followed_local = search.local_triangles();
  b.vertex_face_offset = search.vertex_face_offset();
  b.vertex_face = search.vertex_face();
  const size_t n = layer_nodes.size();
  b.nodes = layer_nodes;
  b.corners.resize(n);
  b.barycentric.resize(n);
  b.offset_m.resize(n);
  b.rest_distance_m.resize(n);
  b.triangle.resize(n);
  b.corner_local.resize(n);
  for (size_t i = 0; i < n; ++i) {
    ClosestFeature f;
    const double d = search.SignedDistance(x.col(layer_nodes[i]), &f);
    b.triangle[i] = f.triangle;
    for (int k = 0; k < 3; ++k) {
      b.corners[i][k] = followed(f.triangle, k);
      b.corner_local[i][k] = b.followed_local(f.triangle, k);
    }
    b.barycentric[i] = f.barycentric;
    b.rest_distance_m[i] = d;
    b.offset_m[i] = offset_m ? *offset_m : d;
  }
  return b;
}

}  // namespace respira::sim
