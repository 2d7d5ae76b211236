#include "respira/sim/layer.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace respira::sim {

namespace {

struct Foot {
  int32_t face = -1;
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
  double offset_m = 0.0;
};

// The point of the followed surface whose smooth normal line passes through p
// (so that PlaceLayer at rest puts p back where it is): solve
//   p = c(u, v) + d n(u, v),  c = a + u (b - a) + v (c - a),
//   n = normalise((1 - u - v) n0 + u n1 + v n2),
// for (u, v, d) by Newton from the closest point, walking to the neighbouring
// face across the edge whose barycentric went negative. False if it does not
// converge on a face within a few hops (the caller keeps the closest point).
bool NormalFoot(const Eigen::Vector3d& p, const SurfaceSearch& s, const Matrix3X<double>& vertex_normal,
                const ClosestFeature& start, double rest_distance_m, Foot* foot) {
  const auto& L = s.local_triangles();
  const Matrix3X<double>& P = s.positions();
  int32_t face = start.triangle;
  Eigen::Vector3d w = start.barycentric;
  double d = rest_distance_m;
  for (int hop = 0; hop < 8; ++hop) {
    const Eigen::Vector3d a = P.col(L(face, 0)), b = P.col(L(face, 1)), c = P.col(L(face, 2));
    const Eigen::Vector3d n0 = vertex_normal.col(L(face, 0)), n1 = vertex_normal.col(L(face, 1)),
                          n2 = vertex_normal.col(L(face, 2));
    const double scale = std::max({(b - a).norm(), (c - a).norm(), std::abs(d)});
    double u = w(1), v = w(2);
    double residual = std::numeric_limits<double>::infinity();
    for (int it = 0; it < 30; ++it) {
      const Eigen::Vector3d m = (1 - u - v) * n0 + u * n1 + v * n2;
      const double mn = m.norm();
      if (!(mn > 1e-12)) return false;
      const Eigen::Vector3d n = m / mn;
      const Eigen::Vector3d F = p - (a + u * (b - a) + v * (c - a)) - d * n;
      residual = F.norm();
      if (residual <= 1e-14 * scale) break;
      const Eigen::Matrix3d proj = (Eigen::Matrix3d::Identity() - n * n.transpose()) / mn;
      Eigen::Matrix3d J;
      J.col(0) = -(b - a) - d * proj * (n1 - n0);
      J.col(1) = -(c - a) - d * proj * (n2 - n0);
      J.col(2) = -n;
      const Eigen::Vector3d step = J.fullPivLu().solve(-F);
      if (!step.allFinite()) return false;
      u += step(0);
      v += step(1);
      d += step(2);
      if (std::abs(u) > 10 || std::abs(v) > 10) break;  // far off this face: hop
    }
    w = Eigen::Vector3d(1 - u - v, u, v);
    int k = 0;
    const double lowest = w.minCoeff(&k);
    if (lowest >= -1e-9) {
      if (!(residual <= 1e-9 * scale)) return false;
      w = w.cwiseMax(0.0);
      w /= w.sum();
      foot->face = face;
      foot->barycentric = w;
      foot->offset_m = d;
      return true;
    }
    // The solution lies beyond the edge opposite corner k: edge (k+1 -> k+2).
    const int32_t next = s.OppositeFace(face, (k + 1) % 3);
    if (next < 0) return false;
    face = next;
    w = Eigen::Vector3d::Constant(1.0 / 3.0);
    d = rest_distance_m;
  }
  return false;
}

}  // namespace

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
  LayerScratch<double> normals;
  FollowedVertexNormals(x, b, &normals);

  const size_t n = layer_nodes.size();
  b.nodes = layer_nodes;
  b.corners.resize(n);
  b.barycentric.resize(n);
  b.offset_m.resize(n);
  b.rest_distance_m.resize(n);
  b.triangle.resize(n);
  b.corner_local.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = x.col(layer_nodes[i]);
    ClosestFeature f;
    const double dist = search.SignedDistance(p, &f);
    Foot foot;
    foot.face = f.triangle;
    foot.barycentric = f.barycentric;
    foot.offset_m = dist;
    Foot smooth;
    // Keep the normal foot only when it is the same side and a comparable
    // distance (else the normal line met a remote part of the surface).
    if (dist != 0 && NormalFoot(p, search, normals.vertex_normal, f, dist, &smooth) &&
        (smooth.offset_m > 0) == (dist > 0) && std::abs(smooth.offset_m) <= 2 * std::abs(dist))
      foot = smooth;
    b.triangle[i] = foot.face;
    for (int k = 0; k < 3; ++k) {
      b.corners[i][k] = followed(foot.face, k);
      b.corner_local[i][k] = b.followed_local(foot.face, k);
    }
    b.barycentric[i] = foot.barycentric;
    b.rest_distance_m[i] = dist;
    b.offset_m[i] = offset_m ? *offset_m : foot.offset_m;
  }
  std::vector<uint8_t> used(b.followed_vertices.size(), 0), face_used(static_cast<size_t>(followed.rows()), 0);
  for (const auto& cl : b.corner_local)
    for (int32_t v : cl) used[static_cast<size_t>(v)] = 1;
  for (size_t v = 0; v < used.size(); ++v) {
    if (!used[v]) continue;
    b.used_vertices.push_back(static_cast<int32_t>(v));
    for (int32_t s = b.vertex_face_offset[v]; s < b.vertex_face_offset[v + 1]; ++s) face_used[b.vertex_face[s]] = 1;
  }
  for (size_t f = 0; f < face_used.size(); ++f)
    if (face_used[f]) b.used_faces.push_back(static_cast<int32_t>(f));
  return b;
}

}  // namespace respira::sim
