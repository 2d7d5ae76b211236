#pragma once
// Non-penetration between regions (issue 3): an element may not cross another
// region's closed surface. It is a projection constraint of the constraint
// phase: an element found inside is put back on the outside, and the velocity
// update of the step (v += (x - x_unconstrained) / dt) turns the move into the
// contact impulse.
//
// Spatial search: SurfaceSearch, a bounding volume hierarchy (axis-aligned
// boxes, median split along the longest centroid axis, <= 4 triangles per leaf)
// over one triangulated surface, built once from its topology and refitted to
// the current positions at every call (the tree keeps its structure; only the
// boxes follow the motion). sim/ takes no CGAL.
//
// Inside test (Baerentzen & Aanaes 2005, "Signed distance computation using
// the angle weighted pseudonormal", IEEE TVCG 11(3)): take the closest point c
// of the surface and its feature (face interior, edge or vertex); p is inside
// iff (p - c) . N < 0, where N is the feature's pseudo-normal:
//   face:   the face's unit normal;
//   edge:   the sum of the unit normals of its two faces;
//   vertex: sum over incident faces of (angle at the vertex) * unit normal.
// This is exact for closed, oriented (counter-clockwise from outside),
// edge-manifold surfaces, convex or not.
//
// Distances in metres. Signed distances are negative inside, positive outside.
// Determinism: every query is a fixed-order tree descent (ties keep the first
// triangle met), so results do not depend on the thread count.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "respira/sim/internal/parallel_for.h"
#include "respira/sim/parallel.h"
#include "respira/sim/types.h"

namespace respira::sim {

// Which part of a triangle holds the closest point.
enum class FeatureKind : uint8_t { kFace, kEdge, kVertex };

// Closest point of a surface to a query point.
struct ClosestFeature {
  int32_t triangle = -1;           // row of the surface's Triangles; -1 if the surface is empty
  FeatureKind kind = FeatureKind::kFace;
  int8_t corner = 0;               // kEdge: the edge from corner k to corner (k+1) % 3; kVertex: corner k
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();  // of `point` on `triangle` (>= 0, sum 1)
  Eigen::Vector3d point = Eigen::Vector3d::Zero();        // closest point, m
  double distance_m = std::numeric_limits<double>::infinity();  // |p - point|
};

// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision
// Detection 5.1.5: Voronoi regions of vertices, edges, face). Exact region
// classification; a degenerate (zero-area) triangle falls back to its edges.
// `triangle` of the result is left at -1.
ClosestFeature ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                      const Eigen::Vector3d& b, const Eigen::Vector3d& c);

// Closest-point and signed-distance queries on one triangulated surface whose
// corners are global element indices (columns of the model's x).
class SurfaceSearch {
 public:
  // Topology (distinct vertices, vertex->face CSR, edge adjacency) and tree for
  // `surface` at positions x (3 by #elements). Throws std::invalid_argument if
  // a corner index is outside [0, x.cols()).
  template <typename T>
  void Build(const Matrix3X<T>& x, const Triangles& surface);
  // Same triangles, new positions: refits the boxes (O(#F), no allocation).
  template <typename T>
  void Refit(const Matrix3X<T>& x);
  // Refit if `surface` equals the triangles of the last Build (and x has as
  // many columns), else Build. This is what the projection calls every step.
  template <typename T>
  void Update(const Matrix3X<T>& x, const Triangles& surface);

  // Closest point (exhaustive in effect: branch and bound, exact).
  ClosestFeature Closest(const Eigen::Vector3d& p) const;
  // Signed distance (m): negative inside, positive outside, 0 on the surface.
  // The sign is meaningful where closed_oriented() (otherwise it is the side
  // of the nearest feature's pseudo-normal). Optionally returns the feature.
  double SignedDistance(const Eigen::Vector3d& p, ClosestFeature* feature = nullptr) const;
  // Unit pseudo-normal of a feature at the current (refitted) positions.
  Eigen::Vector3d PseudoNormal(const ClosestFeature& f) const;
  // False when p is outside the surface's bounding box (hence outside a
  // closed surface): a cheap rejection.
  bool MayContain(const Eigen::Vector3d& p) const;

  // Every undirected edge is used by exactly two faces, once in each direction.
  bool closed_oriented() const { return closed_oriented_; }
  bool IsSurfaceElement(Index e) const { return std::binary_search(vertices_.begin(), vertices_.end(), e); }
  Eigen::Index num_triangles() const { return local_.rows(); }
  const Triangles& triangles() const { return surface_; }  // global indices, as given
  // Distinct global element indices of the surface, ascending; "local" vertex
  // indices below index this vector.
  const std::vector<Index>& vertices() const { return vertices_; }
  const Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>& local_triangles() const { return local_; }
  // Faces incident to local vertex v: vertex_face[vertex_face_offset[v] ..
  // vertex_face_offset[v+1]), ascending face order.
  const std::vector<int32_t>& vertex_face_offset() const { return vertex_face_offset_; }
  const std::vector<int32_t>& vertex_face() const { return vertex_face_; }
  // The face across edge k of face f (3 f + k), or -1 on a boundary or
  // non-manifold edge.
  int32_t OppositeFace(Eigen::Index f, int k) const { return opposite_[3 * f + k]; }
  // Current positions of the local vertices (3 by #vertices, m).
  const Matrix3X<double>& positions() const { return P_; }

 private:
  struct Node {
    Eigen::AlignedBox3d box;
    int32_t first = 0;   // leaf: first slot in order_
    int32_t count = 0;   // leaf: number of triangles (> 0); internal: 0
    int32_t right = 0;   // internal: index of the right child (the left one is this + 1)
  };
  void BuildTopology(const Triangles& surface, Eigen::Index num_elements);
  void BuildTree();
  void RefitTree();
  int32_t BuildNode(int32_t begin, int32_t end, const Matrix3X<double>& centroid);
  Eigen::AlignedBox3d TriangleBox(int32_t f) const;

  Triangles surface_;
  Eigen::Index num_elements_ = -1;
  std::vector<Index> vertices_;
  Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor> local_;
  std::vector<int32_t> vertex_face_offset_, vertex_face_;
  std::vector<int32_t> opposite_;
  bool closed_oriented_ = false;
  Matrix3X<double> P_;
  std::vector<Node> nodes_;
  std::vector<int32_t> order_;
};

// Signed distance (m, negative inside) of `point` to the closed surface
// `surface` at positions x. Builds a SurfaceSearch each call (O(#F log #F)):
// for many points build one SurfaceSearch and call its SignedDistance.
double SignedDistance(const Matrix3X<double>& x, const Triangles& surface, const Eigen::Vector3d& point);

struct ContactResult {
  int tested = 0;            // listed elements examined (not pinned, not on the surface)
  int projected = 0;         // of those, found inside and moved out
  double max_depth_m = 0.0;  // largest depth below the surface before projection (0: none)
};

// Moves every listed element that lies strictly inside the closed surface to
// the outside:
//   x_e <- c + margin_m N,
// with c the closest surface point and N the unit pseudo-normal of its
// feature (for a face: the face normal, so the element ends at distance
// margin_m from the face plane). Where the result is still closer than
// margin_m (concave edges and vertices, where the outward normal cone is
// narrower than the pseudo-normal suggests), up to 3 corrections
// x_e += (margin_m - d) N' at the new closest feature follow. On convex
// parts the final distance is margin_m to round-off.
//
//   x: 3 by #elements, positions (the surface's vertices are read from it too);
//   pinned: empty (nothing pinned) or #elements, 1 = never moved;
//   elements: distinct global indices to test; elements of the surface itself
//             and pinned ones are skipped; outside elements are untouched
//             (bit-identical);
//   surface: closed, oriented triangles (global indices), counter-clockwise
//            from outside; throws std::invalid_argument otherwise or on an
//            index out of range;
//   margin_m >= 0;
//   search: optional cache, updated (refit, or rebuilt if the triangles
//           changed) at each call; nullptr builds a temporary one.
// Differentiable: the search and the inside test run on ValueOf(x); the new
// position is computed in T from the feature's corners (exact derivatives of
// c + margin N; the concave corrections add their step with a double length).
template <typename T>
ContactResult ProjectOutOfSurface(Matrix3X<T>* x, const std::vector<uint8_t>& pinned,
                                  const std::vector<Index>& elements, const Triangles& surface, double margin_m,
                                  SurfaceSearch* search = nullptr, const ParallelOptions& par = ParallelOptions{});

// A plane obstacle (a table under a supine body, a floor): every listed
// element stays on the side the unit normal points to, at least margin_m
// from the plane: n . (x - point_m) >= margin_m. A support without friction:
// the projection moves an element along n only, and the step's velocity
// update turns the move into the (inelastic) contact impulse, like the
// surface contact above.
struct PlaneObstacle {
  std::string name;
  std::vector<Index> elements;
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d unit_normal = Eigen::Vector3d::UnitY();
  double margin_m = 0.0;
};

// Moves every listed, unpinned element closer than margin_m to the plane (or
// behind it) onto n . (x - p) = margin_m. Returns the number moved (and the
// largest depth below the margin in *max_depth_m if given). Differentiable:
// the test runs on the value, the move x -= (n . (x - p) - margin) n in T.
template <typename T>
int ProjectAbovePlane(Matrix3X<T>* x, const std::vector<uint8_t>& pinned, const PlaneObstacle& plane,
                      double* max_depth_m = nullptr) {
  int moved = 0;
  double deepest = 0.0;
  const Vec3<T> n = plane.unit_normal.template cast<T>();
  const T offset = T(plane.unit_normal.dot(plane.point_m) + plane.margin_m);
  for (Index e : plane.elements) {
    if (!pinned.empty() && pinned[e]) continue;
    const T gap = n.dot(x->col(e)) - offset;
    if (!(ValueOf(gap) < 0.0)) continue;
    deepest = std::max(deepest, -ValueOf(gap));
    x->col(e) -= gap * n;
    ++moved;
  }
  if (max_depth_m) *max_depth_m = deepest;
  return moved;
}

// ---------------------------------------------------------------------------
// Implementation (templates).

namespace contact_internal {

template <typename T>
Vec3<T> Normalized(const Vec3<T>& v) {
  const T n2 = v.squaredNorm();
  if (!(ValueOf(n2) > 0)) return Vec3<T>::Zero();
  return v / Sqrt(n2);
}

// Unit normal of local face f, positions from pos(local vertex) -> Vec3<T>.
template <typename T, typename Pos>
Vec3<T> FaceUnitNormal(const SurfaceSearch& s, Eigen::Index f, const Pos& pos) {
  const auto& L = s.local_triangles();
  const Vec3<T> a = pos(L(f, 0)), b = pos(L(f, 1)), c = pos(L(f, 2));
  return Normalized<T>((b - a).cross(c - a));
}

// Unit pseudo-normal of a feature (see the header comment).
template <typename T, typename Pos>
Vec3<T> PseudoNormal(const SurfaceSearch& s, const ClosestFeature& f, const Pos& pos) {
  const auto& L = s.local_triangles();
  switch (f.kind) {
    case FeatureKind::kFace:
      return FaceUnitNormal<T>(s, f.triangle, pos);
    case FeatureKind::kEdge: {
      Vec3<T> n = FaceUnitNormal<T>(s, f.triangle, pos);
      const int32_t g = s.OppositeFace(f.triangle, f.corner);
      if (g >= 0) n += FaceUnitNormal<T>(s, g, pos);
      return Normalized<T>(n);
    }
    case FeatureKind::kVertex: {
      using std::atan2;
      const int32_t v = L(f.triangle, f.corner);
      Vec3<T> n = Vec3<T>::Zero();
      for (int32_t s_ = s.vertex_face_offset()[v]; s_ < s.vertex_face_offset()[v + 1]; ++s_) {
        const int32_t g = s.vertex_face()[s_];
        const int j = L(g, 0) == v ? 0 : (L(g, 1) == v ? 1 : 2);
        const Vec3<T> a = pos(L(g, j)), b = pos(L(g, (j + 1) % 3)), c = pos(L(g, (j + 2) % 3));
        const Vec3<T> e1 = b - a, e2 = c - a;
        const Vec3<T> cr = e1.cross(e2);
        const T cn2 = cr.squaredNorm();
        if (!(ValueOf(cn2) > 0)) continue;  // degenerate face: no normal, no angle
        const T cn = Sqrt(cn2);
        const T angle = atan2(cn, e1.dot(e2));
        n += (angle / cn) * cr;
      }
      return Normalized<T>(n);
    }
  }
  return Vec3<T>::Zero();
}

inline Eigen::Vector3d ValueOfColumn(const Matrix3X<double>& x, Eigen::Index e) { return x.col(e); }
template <typename T>
Eigen::Vector3d ValueOfColumn(const Matrix3X<T>& x, Eigen::Index e) {
  return Eigen::Vector3d(ValueOf(x(0, e)), ValueOf(x(1, e)), ValueOf(x(2, e)));
}
template <typename T>
Eigen::Vector3d ValueOfVector(const Vec3<T>& v) {
  return Eigen::Vector3d(ValueOf(v(0)), ValueOf(v(1)), ValueOf(v(2)));
}

}  // namespace contact_internal

template <typename T>
void SurfaceSearch::Build(const Matrix3X<T>& x, const Triangles& surface) {
  BuildTopology(surface, x.cols());
  P_.resize(3, static_cast<Eigen::Index>(vertices_.size()));
  for (size_t k = 0; k < vertices_.size(); ++k) P_.col(k) = contact_internal::ValueOfColumn(x, vertices_[k]);
  BuildTree();
}

template <typename T>
void SurfaceSearch::Refit(const Matrix3X<T>& x) {
  if (x.cols() != num_elements_) throw std::invalid_argument("SurfaceSearch::Refit: positions have another element count than at Build");
  for (size_t k = 0; k < vertices_.size(); ++k) P_.col(k) = contact_internal::ValueOfColumn(x, vertices_[k]);
  RefitTree();
}

template <typename T>
void SurfaceSearch::Update(const Matrix3X<T>& x, const Triangles& surface) {
  const bool same = x.cols() == num_elements_ && surface.rows() == surface_.rows() &&
                    (surface.rows() == 0 || surface == surface_);
  if (same)
    Refit(x);
  else
    Build(x, surface);
}

template <typename T>
ContactResult ProjectOutOfSurface(Matrix3X<T>* x, const std::vector<uint8_t>& pinned,
                                  const std::vector<Index>& elements, const Triangles& surface, double margin_m,
                                  SurfaceSearch* search, const ParallelOptions& par) {
  if (!(margin_m >= 0) || !std::isfinite(margin_m))
    throw std::invalid_argument("ProjectOutOfSurface: margin_m must be finite and >= 0");
  if (!pinned.empty() && static_cast<Eigen::Index>(pinned.size()) != x->cols())
    throw std::invalid_argument("ProjectOutOfSurface: pinned must be empty or have one entry per element");
  for (Index e : elements)
    if (e < 0 || e >= x->cols())
      throw std::invalid_argument("ProjectOutOfSurface: element index " + std::to_string(e) + " out of range");
  SurfaceSearch local;
  SurfaceSearch& s = search ? *search : local;
  s.Update(*x, surface);
  if (!s.closed_oriented())
    throw std::invalid_argument("ProjectOutOfSurface: the surface is not closed and oriented");

  const auto& V = s.vertices();
  const int n = static_cast<int>(elements.size());
  int tested = 0, projected = 0;
  double max_depth = 0.0;
  Matrix3X<T>& X = *x;
  // Listed elements are not surface vertices, so the surface does not move
  // while elements are projected: iterations are independent. The counts
  // are sums and the depth a maximum, whatever the order of the ranges.
  std::mutex totals;
  auto one = [&](int i, int* tested_here, int* projected_here, double* depth_here) {
    const Index e = elements[i];
    if ((!pinned.empty() && pinned[e]) || s.IsSurfaceElement(e)) return;
    ++*tested_here;
    const Eigen::Vector3d p = contact_internal::ValueOfColumn(X, e);
    if (!s.MayContain(p)) return;
    ClosestFeature f;
    const double d = s.SignedDistance(p, &f);
    if (!(d < 0)) return;
    ++*projected_here;
    *depth_here = std::max(*depth_here, -d);
    const auto pos = [&](int32_t l) -> Vec3<T> { return X.col(V[l]); };
    const auto& L = s.local_triangles();
    const Vec3<T> N = contact_internal::PseudoNormal<T>(s, f, pos);
    Vec3<T> q;
    if (f.kind == FeatureKind::kFace) {
      const Vec3<T> pe = X.col(e);
      const Vec3<T> a = pos(L(f.triangle, 0));
      q = pe + (T(margin_m) - (pe - a).dot(N)) * N;  // = projection on the plane + margin N
    } else if (f.kind == FeatureKind::kEdge) {
      const Vec3<T> pe = X.col(e);
      const Vec3<T> a = pos(L(f.triangle, f.corner)), b = pos(L(f.triangle, (f.corner + 1) % 3));
      const Vec3<T> ab = b - a;
      const T t = (pe - a).dot(ab) / ab.squaredNorm();
      q = a + t * ab + T(margin_m) * N;
    } else {
      q = pos(L(f.triangle, f.corner)) + T(margin_m) * N;
    }
    for (int it = 0; it < 3; ++it) {
      ClosestFeature g;
      const double dq = s.SignedDistance(contact_internal::ValueOfVector<T>(q), &g);
      if (dq >= margin_m * (1 - 1e-9)) break;
      q += T(margin_m - dq) * contact_internal::PseudoNormal<T>(s, g, pos);
    }
    X.col(e) = q;
  };
  internal::ParallelForRanges(n, par, [&](int begin, int end) {
    int tested_here = 0, projected_here = 0;
    double depth_here = 0.0;
    internal::RunRangeOutlined([&](int i) { one(i, &tested_here, &projected_here, &depth_here); }, begin, end);
    std::lock_guard<std::mutex> lock(totals);
    tested += tested_here;
    projected += projected_here;
    max_depth = std::max(max_depth, depth_here);
  });
  return {tested, projected, max_depth};
}

}  // namespace respira::sim
