// CheckMesh: one sort of the 3F half-edges gives the edges with their
// triangle counts and directions; a union-find over triangle corners, joined
// across each manifold edge, gives the fans around every vertex.
#include "respira/data_io/mesh_checks.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <vector>

#include <Eigen/Geometry>

#include "respira/data_io/error.h"

namespace respira::data_io {

namespace {

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  size_t Find(size_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  void Join(size_t a, size_t b) {
    a = Find(a);
    b = Find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);  // deterministic roots
  }

 private:
  std::vector<size_t> parent_;
};

struct HalfEdge {
  int lo, hi;   // lo < hi
  int tri;
  int corner;   // the triangle corner the half-edge leaves from
  bool forward; // traversed lo -> hi
};

std::string Num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string Edge(const std::array<int, 2>& e) { return std::to_string(e[0]) + "-" + std::to_string(e[1]); }

}  // namespace

MeshReport CheckMesh(const Mesh& mesh) {
  MeshReport r;
  const int nv = static_cast<int>(mesh.V.rows());
  const int nf = static_cast<int>(mesh.F.rows());
  r.vertices = nv;
  r.triangles = nf;
  if (nf > 0 && (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= nv))
    throw IoError("", "F", "vertex index out of range [0, " + std::to_string(nv) + ")");
  const double s = MetresPer(mesh.unit);
  auto P = [&](int i) -> Eigen::Vector3d { return s * mesh.V.row(i).transpose(); };

  // Per-triangle geometry.
  std::vector<char> used(static_cast<size_t>(nv), 0);
  double signed6 = 0.0;
  for (int f = 0; f < nf; ++f) {
    const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    used[size_t(a)] = used[size_t(b)] = used[size_t(c)] = 1;
    const Eigen::Vector3d pa = P(a), pb = P(b), pc = P(c);
    const Eigen::Vector3d n = (pb - pa).cross(pc - pa);
    const double longest2 = std::max({(pb - pa).squaredNorm(), (pc - pb).squaredNorm(), (pa - pc).squaredNorm()});
    r.area_m2 += 0.5 * n.norm();
    signed6 += pa.dot(pb.cross(pc));
    if (a == b || b == c || a == c || n.norm() <= 1e-12 * longest2) {
      if (r.degenerate_triangles++ == 0) r.example_degenerate_triangle = f;
    }
  }
  int referenced = 0;
  for (char u : used) referenced += u;
  r.unreferenced_vertices = nv - referenced;

  // Half-edges sorted by edge, then triangle.
  std::vector<HalfEdge> he;
  he.reserve(3 * size_t(nf));
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int u = mesh.F(f, k), v = mesh.F(f, (k + 1) % 3);
      if (u == v) continue;
      he.push_back({std::min(u, v), std::max(u, v), f, k, u < v});
    }
  std::sort(he.begin(), he.end(), [](const HalfEdge& x, const HalfEdge& y) {
    if (x.lo != y.lo) return x.lo < y.lo;
    if (x.hi != y.hi) return x.hi < y.hi;
    return x.tri < y.tri || (x.tri == y.tri && x.corner < y.corner);
  });

  // Corner (f, k) is node 3f + k. Triangles sharing a vertex through a
  // manifold edge join their corners at both ends of that edge.
  UnionFind corners(3 * size_t(nf));
  UnionFind comps(static_cast<size_t>(nv));
  UnionFind bverts(static_cast<size_t>(nv));
  std::vector<char> on_boundary(static_cast<size_t>(nv), 0);
  auto corner_of = [&](int f, int vtx) {
    for (int k = 0; k < 3; ++k)
      if (mesh.F(f, k) == vtx) return 3 * size_t(f) + size_t(k);
    return size_t(0);  // unreachable: vtx is a corner of f
  };
  double len_sum = 0.0;
  double len_min = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < he.size();) {
    size_t j = i;
    int fwd = 0, bwd = 0;
    while (j < he.size() && he[j].lo == he[i].lo && he[j].hi == he[i].hi) {
      (he[j].forward ? fwd : bwd)++;
      ++j;
    }
    const std::array<int, 2> e{he[i].lo, he[i].hi};
    const int uses = int(j - i);
    ++r.edges;
    const double len = (P(e[1]) - P(e[0])).norm();
    len_sum += len;
    len_min = std::min(len_min, len);
    comps.Join(size_t(e[0]), size_t(e[1]));
    if (uses == 1) {
      if (r.boundary_edges++ == 0) r.example_boundary_edge = e;
      bverts.Join(size_t(e[0]), size_t(e[1]));
      on_boundary[size_t(e[0])] = on_boundary[size_t(e[1])] = 1;
    } else if (uses > 2) {
      if (r.nonmanifold_edges++ == 0) r.example_nonmanifold_edge = e;
    } else {
      const int f1 = he[i].tri, f2 = he[i + 1].tri;
      if (f1 != f2) {
        for (int vtx : e) corners.Join(corner_of(f1, vtx), corner_of(f2, vtx));
      }
    }
    if (fwd > 1 || bwd > 1) {
      if (r.misoriented_edges++ == 0) r.example_misoriented_edge = e;
    }
    i = j;
  }
  r.mean_edge_length_m = r.edges > 0 ? len_sum / r.edges : 0.0;
  r.min_edge_length_m = r.edges > 0 ? len_min : 0.0;

  // Fans: distinct corner roots per vertex.
  {
    std::vector<std::pair<int, size_t>> vr;  // (vertex, fan root)
    vr.reserve(3 * size_t(nf));
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) vr.push_back({mesh.F(f, k), corners.Find(3 * size_t(f) + size_t(k))});
    std::sort(vr.begin(), vr.end());
    vr.erase(std::unique(vr.begin(), vr.end()), vr.end());
    for (size_t i = 0; i < vr.size();) {
      size_t j = i;
      while (j < vr.size() && vr[j].first == vr[i].first) ++j;
      if (j - i > 1 && r.nonmanifold_vertices++ == 0) r.example_nonmanifold_vertex = vr[i].first;
      i = j;
    }
  }

  // Components (over referenced vertices; triangles join their corners even
  // when an edge is degenerate) and boundary loops.
  for (int f = 0; f < nf; ++f) {
    comps.Join(size_t(mesh.F(f, 0)), size_t(mesh.F(f, 1)));
    comps.Join(size_t(mesh.F(f, 0)), size_t(mesh.F(f, 2)));
  }
  for (int v = 0; v < nv; ++v) {
    if (used[size_t(v)] && comps.Find(size_t(v)) == size_t(v)) ++r.components;
    if (on_boundary[size_t(v)] && bverts.Find(size_t(v)) == size_t(v)) ++r.boundary_loops;
  }

  r.euler_characteristic = referenced - r.edges + nf;
  r.closed = nf > 0 && r.boundary_edges == 0;
  r.manifold = r.nonmanifold_edges == 0 && r.nonmanifold_vertices == 0;
  r.oriented = r.misoriented_edges == 0;
  r.volume_m3 = r.closed ? signed6 / 6.0 : std::numeric_limits<double>::quiet_NaN();
  return r;
}

std::string MeshReport::Summary() const {
  std::string s = std::to_string(vertices) + " vertices";
  if (unreferenced_vertices) s += " (" + std::to_string(unreferenced_vertices) + " unused)";
  s += ", " + std::to_string(triangles) + " triangles, " + std::to_string(edges) + " edges; ";
  s += closed ? "closed" : "open (" + std::to_string(boundary_edges) + " boundary edges in " +
                               std::to_string(boundary_loops) + " boundary loops)";
  s += manifold ? ", manifold" : ", NOT manifold (" + std::to_string(nonmanifold_edges) + " edges in 3+ triangles, " +
                                     std::to_string(nonmanifold_vertices) + " bow-tie vertices)";
  s += oriented ? ", consistently oriented" : ", NOT consistently oriented (" + std::to_string(misoriented_edges) +
                                                  " edges traversed twice in the same direction)";
  s += "; " + std::to_string(degenerate_triangles) + " degenerate triangles";
  s += "; " + std::to_string(components) + (components == 1 ? " component" : " components");
  s += ", Euler characteristic " + std::to_string(euler_characteristic);
  s += "; area " + Num(area_m2) + " m^2";
  if (closed) s += ", volume " + Num(volume_m3) + " m^3";
  s += "; edge length mean " + Num(mean_edge_length_m) + " m, min " + Num(min_edge_length_m) + " m.";
  return s;
}

void RequireClosedManifold(const Mesh& mesh, const std::string& name) {
  const MeshReport r = CheckMesh(mesh);
  if (r.triangles == 0) throw IoError(name, "", "a closed surface is required, but the mesh has no triangles");
  if (r.closed && r.manifold && r.oriented) return;
  std::string why;
  auto add = [&](const std::string& w) { why += (why.empty() ? "" : "; ") + w; };
  if (!r.closed)
    add("it is open: " + std::to_string(r.boundary_edges) + " boundary edges (used by one triangle) in " +
        std::to_string(r.boundary_loops) + " loops, e.g. edge " + Edge(r.example_boundary_edge));
  if (r.nonmanifold_edges)
    add(std::to_string(r.nonmanifold_edges) + " non-manifold edges (used by 3 or more triangles), e.g. edge " +
        Edge(r.example_nonmanifold_edge));
  if (r.nonmanifold_vertices)
    add(std::to_string(r.nonmanifold_vertices) +
        " non-manifold vertices (triangles around it form several fans), e.g. vertex " +
        std::to_string(r.example_nonmanifold_vertex));
  if (!r.oriented)
    add("not consistently oriented: " + std::to_string(r.misoriented_edges) +
        " edges traversed twice in the same direction (flipped triangles), e.g. edge " +
        Edge(r.example_misoriented_edge));
  throw IoError(name, "", "a closed manifold surface is required, but " + why);
}

}  // namespace respira::data_io
