#pragma once
// Layer regions (issue 3; the paper's passive layers: skin, lungs). A layer has
// no dynamics of its own: each layer node is bound at rest to a point of the
// followed surface (a triangle and barycentric coordinates of the foot point)
// and a signed offset along that surface's normal, and is re-placed from it
// every step:
//
//   x_node = sum_k b_k x_{c_k} + offset_m * n,
//   n = normalise( sum_k b_k nv_{c_k} ),
//   nv_v = normalise( sum_{faces f at v} (x_b - x_a) x (x_c - x_a) )
//
// c_k the followed triangle's corners, b_k the barycentric coordinates; nv the
// area-weighted vertex normals of the followed surface (the cross product is
// twice the face area times its unit normal), so n varies smoothly across
// triangles and a layer over a curved surface stays smooth. Positive offsets
// are outward (the side the counter-clockwise faces' normals point to),
// negative inward. Units: metres.
//
// The followed surface is the union of one or several regions' triangles
// (e.g. ribs + abdomen for the skin); it need not be closed. Each node follows
// the nearest point of the union.
#include <array>
#include <optional>
#include <vector>

#include "respira/sim/contact.h"
#include "respira/sim/internal/parallel_for.h"
#include "respira/sim/parallel.h"
#include "respira/sim/types.h"

namespace respira::sim {

struct LayerBinding {
  // ---- one entry per layer node, in the order of the layer_nodes given to BindLayer
  std::vector<Index> nodes;                           // the layer nodes (global element indices)
  std::vector<std::array<Index, 3>> corners;          // followed triangle, global element indices
  std::vector<Eigen::Vector3d> barycentric;           // of the foot point on it (>= 0, sum 1)
  std::vector<double> offset_m;                       // signed offset along n (+ outward), m
  std::vector<double> rest_distance_m;                // signed distance to the surface at binding, m
  std::vector<int32_t> triangle;                      // row of `followed`
  std::vector<std::array<int32_t, 3>> corner_local;   // corners as indices into followed_vertices
  // ---- the followed surface, for its vertex normals
  Triangles followed;                                 // global element indices, counter-clockwise outward
  std::vector<Index> followed_vertices;               // its distinct elements, ascending
  Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor> followed_local;  // corners as local indices
  // Faces incident to local vertex v: vertex_face[vertex_face_offset[v] ..
  // vertex_face_offset[v+1]), ascending (fixed summation order).
  std::vector<int32_t> vertex_face_offset;
  std::vector<int32_t> vertex_face;
  // The followed vertices that some node's triangle uses (local indices,
  // ascending) and the faces incident to them (ascending): the only normals
  // PlaceLayer needs. (The skin binds to the outer side of the ribs, the
  // lungs to the inner side: about half of each rib's faces.) Empty: all.
  std::vector<int32_t> used_vertices;
  std::vector<int32_t> used_faces;

  size_t size() const { return nodes.size(); }
};

// Binds each layer node (columns of x, metres) to a foot point on the
// `followed` triangles. The foot is the point of the surface whose smooth
// normal line (n above) passes through the node, found by Newton from the
// closest point (SurfaceSearch, a BVH: O(log #F) per node) and walking across
// edges; where that fails or lands on another side or more than twice as far
// as the closest point, the closest point itself.
// offset_m given: every node's offset is that value (the layer is re-placed
// at that distance by PlaceLayer, e.g. -0.005 for lungs 5 mm inside the
// ribs). Not given: each node keeps its measured signed distance along the
// smooth normal (rest_distance_m holds the true signed distance to the
// surface; the sign is the closest feature's pseudo-normal side, see
// contact.h; the two agree in sign and differ by the normal's tilt), and
// PlaceLayer at rest must put every node back where it is: a node that only
// the closest-point fallback binds (nothing of the followed surface lies
// beneath it along a normal) would move, so it is an error naming the node
// (tolerance 1e-9 of the followed surface's size; measured ~1e-14 relative).
// Throws std::invalid_argument on an empty followed surface, an index out of
// range, a non-finite offset, a layer node that is also a followed vertex
// (it would follow itself), or, with measured offsets, a node that cannot be
// bound at its rest position ("layer node i (element e) at (x, y, z) m ...",
// i the index into layer_nodes, with the count of such nodes).
LayerBinding BindLayer(const Matrix3X<double>& x, const std::vector<Index>& layer_nodes, const Triangles& followed,
                       std::optional<double> offset_m);

// Scratch buffers of PlaceLayer (sized at the first call, then reused).
template <typename T>
struct LayerScratch {
  Matrix3X<T> face_normal;    // 3 by #followed faces, (x_b - x_a) x (x_c - x_a)
  Matrix3X<T> vertex_normal;  // 3 by #followed_vertices, unit (0 where undefined)
};

// Unit area-weighted vertex normals of the followed surface at positions x
// (3 by #elements) into scratch->vertex_normal (column v for
// followed_vertices[v]; only the used_vertices when the binding lists them,
// the other columns are left as they are). Deterministic for any thread
// count.
template <typename T>
void FollowedVertexNormals(const Matrix3X<T>& x, const LayerBinding& b, LayerScratch<T>* scratch,
                           const ParallelOptions& par = ParallelOptions{});

// Places every layer node from the followed surface's positions (formula at
// the top). x_followed_source and *x may be the same matrix (layer nodes are
// never followed vertices). layer_nodes must be binding.nodes (checked by
// size). scratch: optional buffers to avoid allocation every step.
template <typename T>
void PlaceLayer(const Matrix3X<T>& x_followed_source, const LayerBinding& binding,
                const std::vector<Index>& layer_nodes, Matrix3X<T>* x, LayerScratch<T>* scratch = nullptr,
                const ParallelOptions& par = ParallelOptions{});

// ---------------------------------------------------------------------------
// Implementation (templates).

template <typename T>
void FollowedVertexNormals(const Matrix3X<T>& x, const LayerBinding& b, LayerScratch<T>* scratch,
                           const ParallelOptions& par) {
  const auto& L = b.followed_local;
  const auto& V = b.followed_vertices;
  const int nf = static_cast<int>(L.rows());
  const int nv = static_cast<int>(V.size());
  if (scratch->face_normal.cols() != nf) scratch->face_normal.setZero(3, nf);
  if (scratch->vertex_normal.cols() != nv) scratch->vertex_normal.setZero(3, nv);
  Matrix3X<T>& fn = scratch->face_normal;
  Matrix3X<T>& vn = scratch->vertex_normal;
  const bool subset = !b.used_faces.empty();
  const int faces = subset ? static_cast<int>(b.used_faces.size()) : nf;
  const int vertices = subset ? static_cast<int>(b.used_vertices.size()) : nv;
  internal::ParallelForOutlined(faces, par, [&](int k) {
    const int f = subset ? b.used_faces[k] : k;
    const Vec3<T> a = x.col(V[L(f, 0)]), bb = x.col(V[L(f, 1)]), c = x.col(V[L(f, 2)]);
    fn.col(f) = (bb - a).cross(c - a);
  });
  internal::ParallelForOutlined(vertices, par, [&](int k) {
    const int v = subset ? b.used_vertices[k] : k;
    Vec3<T> n = Vec3<T>::Zero();
    for (int32_t s = b.vertex_face_offset[v]; s < b.vertex_face_offset[v + 1]; ++s) n += fn.col(b.vertex_face[s]);
    vn.col(v) = contact_internal::Normalized<T>(n);
  });
}

template <typename T>
void PlaceLayer(const Matrix3X<T>& x_followed_source, const LayerBinding& binding,
                const std::vector<Index>& layer_nodes, Matrix3X<T>* x, LayerScratch<T>* scratch,
                const ParallelOptions& par) {
  if (layer_nodes.size() != binding.size())
    throw std::invalid_argument("PlaceLayer: layer_nodes has " + std::to_string(layer_nodes.size()) +
                                " entries, the binding " + std::to_string(binding.size()));
  LayerScratch<T> local;
  LayerScratch<T>& s = scratch ? *scratch : local;
  FollowedVertexNormals(x_followed_source, binding, &s, par);
  const int n = static_cast<int>(layer_nodes.size());
  const Matrix3X<T>& src = x_followed_source;
  internal::ParallelForOutlined(n, par, [&](int i) {
    const std::array<Index, 3>& c = binding.corners[i];
    const std::array<int32_t, 3>& cl = binding.corner_local[i];
    const Eigen::Vector3d& w = binding.barycentric[i];
    // Rest data (weights, offsets) as doubles: with Jets a product by a
    // double costs half a product by a Jet; with doubles it is the same.
    const Vec3<T> foot = w(0) * src.col(c[0]) + w(1) * src.col(c[1]) + w(2) * src.col(c[2]);
    const Vec3<T> nrm = contact_internal::Normalized<T>(
        w(0) * s.vertex_normal.col(cl[0]) + w(1) * s.vertex_normal.col(cl[1]) + w(2) * s.vertex_normal.col(cl[2]));
    x->col(layer_nodes[i]) = foot + binding.offset_m[i] * nrm;
  });
}

}  // namespace respira::sim
