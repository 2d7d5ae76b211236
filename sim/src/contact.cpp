#include "respira/sim/contact.h"

#include <algorithm>
#include <numeric>
#include <tuple>

namespace respira::sim {

namespace {

ClosestFeature Vertex(const Eigen::Vector3d& p, const Eigen::Vector3d& q, int corner) {
  ClosestFeature f;
  f.kind = FeatureKind::kVertex;
  f.corner = static_cast<int8_t>(corner);
  f.barycentric.setZero();
  f.barycentric(corner) = 1.0;
  f.point = q;
  f.distance_m = (p - q).norm();
  return f;
}

// Edge k (corner k to k+1) at parameter t in (0, 1) from corner k.
ClosestFeature Edge(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b, int k,
                    double t) {
  ClosestFeature f;
  f.kind = FeatureKind::kEdge;
  f.corner = static_cast<int8_t>(k);
  f.barycentric.setZero();
  f.barycentric(k) = 1.0 - t;
  f.barycentric((k + 1) % 3) = t;
  f.point = a + t * (b - a);
  f.distance_m = (p - f.point).norm();
  return f;
}

// Closest point of segment (corner k -> k+1) with exact endpoint regions.
ClosestFeature Segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b, int k) {
  const Eigen::Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? (p - a).dot(ab) / l2 : 0.0;
  if (t <= 0) return Vertex(p, a, k);
  if (t >= 1) return Vertex(p, b, (k + 1) % 3);
  return Edge(p, a, b, k, t);
}

double BoxDistanceSquared(const Eigen::AlignedBox3d& box, const Eigen::Vector3d& p) {
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double lo = box.min()(k) - p(k), hi = p(k) - box.max()(k);
    const double d = std::max({lo, hi, 0.0});
    d2 += d * d;
  }
  return d2;
}

constexpr int kLeafSize = 4;

}  // namespace

ClosestFeature ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                      const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return Vertex(p, a, 0);
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return Vertex(p, b, 1);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return Edge(p, a, b, 0, d1 / (d1 - d3));
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return Vertex(p, c, 2);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return Edge(p, c, a, 2, 1.0 - d2 / (d2 - d6));  // from c towards a
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return Edge(p, b, c, 1, (d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double sum = va + vb + vc;
  if (!(sum > 0) || !std::isfinite(sum)) {
    // Degenerate triangle: the best of its three edges.
    ClosestFeature best = Segment(p, a, b, 0);
    for (const ClosestFeature& f : {Segment(p, b, c, 1), Segment(p, c, a, 2)})
      if (f.distance_m < best.distance_m) best = f;
    return best;
  }
  const double v = vb / sum, w = vc / sum;
  ClosestFeature f;
  f.kind = FeatureKind::kFace;
  f.barycentric = Eigen::Vector3d(1.0 - v - w, v, w);
  f.point = a + v * ab + w * ac;
  f.distance_m = (p - f.point).norm();
  return f;
}

void SurfaceSearch::BuildTopology(const Triangles& surface, Eigen::Index num_elements) {
  const Eigen::Index nf = surface.rows();
  for (Eigen::Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k)
      if (surface(f, k) < 0 || surface(f, k) >= num_elements)
        throw std::invalid_argument("SurfaceSearch: triangle " + std::to_string(f) + " corner " +
                                    std::to_string(k) + " = " + std::to_string(surface(f, k)) +
                                    " is not an element index (there are " + std::to_string(num_elements) + ")");
  surface_ = surface;
  num_elements_ = num_elements;
  vertices_.assign(surface.data(), surface.data() + 3 * nf);
  std::sort(vertices_.begin(), vertices_.end());
  vertices_.erase(std::unique(vertices_.begin(), vertices_.end()), vertices_.end());
  local_.resize(nf, 3);
  for (Eigen::Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k)
      local_(f, k) = static_cast<int32_t>(std::lower_bound(vertices_.begin(), vertices_.end(), surface(f, k)) -
                                          vertices_.begin());
  // Vertex -> faces, ascending face order.
  const size_t nv = vertices_.size();
  vertex_face_offset_.assign(nv + 1, 0);
  for (Eigen::Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) ++vertex_face_offset_[local_(f, k) + 1];
  for (size_t v = 0; v < nv; ++v) vertex_face_offset_[v + 1] += vertex_face_offset_[v];
  vertex_face_.assign(static_cast<size_t>(3 * nf), 0);
  std::vector<int32_t> fill(vertex_face_offset_.begin(), vertex_face_offset_.end() - 1);
  for (Eigen::Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int32_t v = local_(f, k);
      // A degenerate face listing a vertex twice is recorded once per corner.
      vertex_face_[fill[v]++] = static_cast<int32_t>(f);
    }
  // Edge adjacency: sort the directed edges by their undirected key.
  struct DirectedEdge {
    int32_t lo, hi, slot;  // slot = 3 f + k
    bool forward;          // corner k is lo
  };
  std::vector<DirectedEdge> edges;
  edges.reserve(static_cast<size_t>(3 * nf));
  for (Eigen::Index f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int32_t a = local_(f, k), b = local_(f, (k + 1) % 3);
      edges.push_back({std::min(a, b), std::max(a, b), static_cast<int32_t>(3 * f + k), a < b});
    }
  std::sort(edges.begin(), edges.end(), [](const DirectedEdge& u, const DirectedEdge& w) {
    return std::tie(u.lo, u.hi, u.slot) < std::tie(w.lo, w.hi, w.slot);
  });
  opposite_.assign(static_cast<size_t>(3 * nf), -1);
  closed_oriented_ = nf > 0;
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    while (j < edges.size() && edges[j].lo == edges[i].lo && edges[j].hi == edges[i].hi) ++j;
    if (j - i == 2 && edges[i].lo != edges[i].hi) {
      opposite_[edges[i].slot] = edges[i + 1].slot / 3;
      opposite_[edges[i + 1].slot] = edges[i].slot / 3;
      if (edges[i].forward == edges[i + 1].forward) closed_oriented_ = false;
    } else {
      closed_oriented_ = false;
    }
    i = j;
  }
}

Eigen::AlignedBox3d SurfaceSearch::TriangleBox(int32_t f) const {
  Eigen::AlignedBox3d b(P_.col(local_(f, 0)));
  b.extend(P_.col(local_(f, 1)));
  b.extend(P_.col(local_(f, 2)));
  return b;
}

int32_t SurfaceSearch::BuildNode(int32_t begin, int32_t end, const Matrix3X<double>& centroid) {
  const int32_t id = static_cast<int32_t>(nodes_.size());
  nodes_.emplace_back();
  Eigen::AlignedBox3d cbox;
  for (int32_t i = begin; i < end; ++i) cbox.extend(centroid.col(order_[i]));
  const Eigen::Vector3d ext = cbox.sizes();
  int axis = 0;
  ext.maxCoeff(&axis);
  if (end - begin <= kLeafSize || !(ext(axis) > 0)) {
    nodes_[id].first = begin;
    nodes_[id].count = end - begin;
    return id;
  }
  const int32_t mid = begin + (end - begin) / 2;
  // Strict total order (ties by triangle index): the split is unique.
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](int32_t u, int32_t w) {
                     const double cu = centroid(axis, u), cw = centroid(axis, w);
                     return cu < cw || (cu == cw && u < w);
                   });
  BuildNode(begin, mid, centroid);
  const int32_t right = BuildNode(mid, end, centroid);
  nodes_[id].right = right;
  return id;
}

void SurfaceSearch::BuildTree() {
  const int32_t nf = static_cast<int32_t>(local_.rows());
  nodes_.clear();
  order_.resize(nf);
  std::iota(order_.begin(), order_.end(), 0);
  if (nf == 0) return;
  Matrix3X<double> centroid(3, nf);
  for (int32_t f = 0; f < nf; ++f)
    centroid.col(f) = (P_.col(local_(f, 0)) + P_.col(local_(f, 1)) + P_.col(local_(f, 2))) / 3.0;
  nodes_.reserve(static_cast<size_t>(2 * (nf / kLeafSize + 1)));
  BuildNode(0, nf, centroid);
  RefitTree();
}

void SurfaceSearch::RefitTree() {
  // Pre-order layout: children have larger indices than their parent.
  for (int32_t i = static_cast<int32_t>(nodes_.size()) - 1; i >= 0; --i) {
    Node& n = nodes_[i];
    if (n.count > 0) {
      n.box = TriangleBox(order_[n.first]);
      for (int32_t s = n.first + 1; s < n.first + n.count; ++s) n.box.extend(TriangleBox(order_[s]));
    } else {
      n.box = nodes_[i + 1].box.merged(nodes_[n.right].box);
    }
  }
}

bool SurfaceSearch::MayContain(const Eigen::Vector3d& p) const {
  return !nodes_.empty() && nodes_[0].box.contains(p);
}

ClosestFeature SurfaceSearch::Closest(const Eigen::Vector3d& p) const {
  ClosestFeature best;
  if (nodes_.empty()) return best;
  double best2 = std::numeric_limits<double>::infinity();
  // Median splits bound the depth by ~log2(#F): 2 entries per level suffice.
  std::array<std::pair<int32_t, double>, 160> stack;
  int top = 0;
  stack[top++] = {0, BoxDistanceSquared(nodes_[0].box, p)};
  while (top > 0) {
    const auto [id, d2] = stack[--top];
    if (d2 >= best2) continue;
    const Node& n = nodes_[id];
    if (n.count > 0) {
      for (int32_t s = n.first; s < n.first + n.count; ++s) {
        const int32_t f = order_[s];
        ClosestFeature c = ClosestPointOnTriangle(p, P_.col(local_(f, 0)), P_.col(local_(f, 1)), P_.col(local_(f, 2)));
        const double c2 = c.distance_m * c.distance_m;
        if (c2 < best2) {
          best2 = c2;
          best = c;
          best.triangle = f;
        }
      }
      continue;
    }
    const int32_t l = id + 1, r = n.right;
    const double dl = BoxDistanceSquared(nodes_[l].box, p), dr = BoxDistanceSquared(nodes_[r].box, p);
    // Push the farther child first so that the nearer one is searched first.
    if (dl <= dr) {
      if (dr < best2) stack[top++] = {r, dr};
      if (dl < best2) stack[top++] = {l, dl};
    } else {
      if (dl < best2) stack[top++] = {l, dl};
      if (dr < best2) stack[top++] = {r, dr};
    }
  }
  return best;
}

Eigen::Vector3d SurfaceSearch::PseudoNormal(const ClosestFeature& f) const {
  return contact_internal::PseudoNormal<double>(*this, f,
                                                [&](int32_t l) -> Eigen::Vector3d { return P_.col(l); });
}

double SurfaceSearch::SignedDistance(const Eigen::Vector3d& p, ClosestFeature* feature) const {
  const ClosestFeature f = Closest(p);
  if (feature) *feature = f;
  if (f.triangle < 0) return std::numeric_limits<double>::infinity();
  const double side = (p - f.point).dot(PseudoNormal(f));
  return side < 0 ? -f.distance_m : f.distance_m;
}

double SignedDistance(const Matrix3X<double>& x, const Triangles& surface, const Eigen::Vector3d& point) {
  SurfaceSearch s;
  s.Build(x, surface);
  return s.SignedDistance(point);
}

}  // namespace respira::sim
