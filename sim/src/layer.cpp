#include "respira/sim/layer.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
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

// With measured offsets, PlaceLayer at rest must put every node back where
// it is: a node whose smooth normal line meets no followed point (nothing
// lies beneath it, e.g. skin above the top of what it follows) would be
// moved to the closest point's normal, away from its mesh position. That is
// an error naming the node (the layer's geometry or its followed regions
// must change), not a silent fallback. Tolerance: 1e-9 of the followed
// surface's size.
void CheckRestPositions(const Matrix3X<double>& x, const LayerBinding& b) {
  Matrix3X<double> placed = x;
  PlaceLayer(x, b, b.nodes, &placed);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (Index e : b.followed_vertices) {
    lo = lo.cwiseMin(x.col(e));
    hi = hi.cwiseMax(x.col(e));
  }
  const double tolerance_m = 1e-9 * (hi - lo).norm();
  size_t bad = 0, first = 0;
  double worst = 0;
  for (size_t i = 0; i < b.size(); ++i) {
    const double d = (placed.col(b.nodes[i]) - x.col(b.nodes[i])).norm();
    if (!(d <= tolerance_m)) {
      if (bad++ == 0) first = i;
      worst = std::max(worst, d);
    }
  }
  if (bad == 0) return;
  const Eigen::Vector3d p = x.col(b.nodes[first]);
  char where[160];
  std::snprintf(where, sizeof where, "(%.4g, %.4g, %.4g) m", p.x(), p.y(), p.z());
  throw std::invalid_argument("layer node " + std::to_string(first) + " (element " +
                              std::to_string(b.nodes[first]) + ") at " + where +
                              " cannot be bound at its rest position: no point of the followed surface has a "
                              "normal through it, so it "
                              "would be placed " +
                              std::to_string(1e3 * (placed.col(b.nodes[first]) - p).norm()) + " mm away (" +
                              std::to_string(bad) + " such nodes, up to " + std::to_string(1e3 * worst) +
                              " mm); follow a region that lies beneath it, or move it");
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

  // The followed surface's connected components, each with its own search:
  // a node that its closest point cannot hold (beside an edge of one part,
  // e.g. skin between the ends of two ribs) may lie on the normal of
  // another part (the diaphragm beneath), which a walk from the closest
  // point never reaches. Built only when such a node turns up.
  struct Component {
    std::vector<Eigen::Index> rows;  // rows of `followed`
    SurfaceSearch search;
    Matrix3X<double> normal;  // vertex normals, columns as search.vertices()
  };
  std::vector<Component> components;
  auto build_components = [&] {
    const int nv = static_cast<int>(b.followed_vertices.size());
    std::vector<int> parent(nv);
    for (int v = 0; v < nv; ++v) parent[v] = v;
    auto find = [&](int v) {
      while (parent[v] != v) v = parent[v] = parent[parent[v]];
      return v;
    };
    for (Eigen::Index f = 0; f < b.followed_local.rows(); ++f)
      for (int k = 1; k < 3; ++k) parent[find(b.followed_local(f, k))] = find(b.followed_local(f, 0));
    std::vector<int> id(nv, -1);
    for (Eigen::Index f = 0; f < b.followed_local.rows(); ++f) {
      int& c = id[find(b.followed_local(f, 0))];
      if (c < 0) {
        c = static_cast<int>(components.size());
        components.emplace_back();
      }
      components[c].rows.push_back(f);
    }
    for (Component& c : components) {
      Triangles t(static_cast<Eigen::Index>(c.rows.size()), 3);
      for (size_t r = 0; r < c.rows.size(); ++r)
        t.row(static_cast<Eigen::Index>(r)) = followed.row(c.rows[r]);
      c.search.Build(x, t);
      c.normal.resize(3, static_cast<Eigen::Index>(c.search.vertices().size()));
      for (size_t v = 0; v < c.search.vertices().size(); ++v) {
        const auto it =
            std::lower_bound(b.followed_vertices.begin(), b.followed_vertices.end(), c.search.vertices()[v]);
        c.normal.col(static_cast<Eigen::Index>(v)) =
            normals.vertex_normal.col(it - b.followed_vertices.begin());
      }
    }
  };
  auto holds = [&](const Eigen::Vector3d& p, const Foot& foot) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero(), nrm = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      c += foot.barycentric(k) * x.col(followed(foot.face, k));
      nrm += foot.barycentric(k) * normals.vertex_normal.col(b.followed_local(foot.face, k));
    }
    return (c + foot.offset_m * nrm.normalized() - p).norm() <= 1e-12 * (1 + std::abs(foot.offset_m));
  };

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
        (smooth.offset_m > 0) == (dist > 0)) {
      // A normal foot much farther than the closest point is taken only when
      // the closest point cannot hold the node where it is (its normal line
      // misses the node: the node sits beside an edge of what it follows).
      if (std::abs(smooth.offset_m) <= 2 * std::abs(dist) || (!offset_m && !holds(p, foot))) foot = smooth;
    }
    if (!offset_m && dist != 0 && !holds(p, foot)) {
      // The nearest normal foot on any part of the followed surface.
      if (components.empty()) build_components();
      double best = std::numeric_limits<double>::infinity();
      for (const Component& c : components) {
        ClosestFeature cf;
        const double cd = c.search.SignedDistance(p, &cf);
        Foot cand;
        if (cd == 0 || !NormalFoot(p, c.search, c.normal, cf, cd, &cand) || !(std::abs(cand.offset_m) < best))
          continue;
        best = std::abs(cand.offset_m);
        cand.face = static_cast<int32_t>(c.rows[static_cast<size_t>(cand.face)]);
        foot = cand;
      }
    }
    b.triangle[i] = foot.face;
    for (int k = 0; k < 3; ++k) {
      b.corners[i][k] = followed(foot.face, k);
      b.corner_local[i][k] = b.followed_local(foot.face, k);
    }
    b.barycentric[i] = foot.barycentric;
    b.rest_distance_m[i] = dist;
    b.offset_m[i] = offset_m ? *offset_m : foot.offset_m;
  }
  if (!offset_m) CheckRestPositions(x, b);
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
