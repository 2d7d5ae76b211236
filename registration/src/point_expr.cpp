// Model points as expressions of the piecewise parameters (point_expr.h).
#include "point_expr.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "respira/registration/correspondence.h"
#include "respira/sim/layer.h"

namespace respira::registration::internal {

void AddScaled(const PointExpr& e, double w, PointExpr* out) {
  out->c += w * e.c;
  out->cs += w * e.cs;
  for (const RigidTerm& r : e.rigid) {
    auto it = std::find_if(out->rigid.begin(), out->rigid.end(),
                           [&](const RigidTerm& o) { return o.body == r.body; });
    if (it == out->rigid.end()) {
      out->rigid.push_back({r.body, w * r.W, w * r.m});
    } else {
      it->W += w * r.W;
      it->m += w * r.m;
    }
  }
  for (const NodeTerm& n : e.nodes) {
    auto it = std::find_if(out->nodes.begin(), out->nodes.end(),
                           [&](const NodeTerm& o) { return o.node == n.node; });
    if (it == out->nodes.end()) {
      out->nodes.push_back({n.node, w * n.w});
    } else {
      it->w += w * n.w;
    }
  }
}

Graph BuildGraph(const Eigen::Matrix3Xd& points, double spacing_m, int first_node) {
  Graph g;
  g.first_node = first_node;
  g.spacing_m = spacing_m;
  std::vector<Eigen::Vector3d> nodes;
  const double h2 = spacing_m * spacing_m;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    bool near = false;
    for (const Eigen::Vector3d& n : nodes)
      if ((n - points.col(i)).squaredNorm() < h2) {
        near = true;
        break;
      }
    if (!near) nodes.push_back(points.col(i));
  }
  g.nodes.resize(3, static_cast<Eigen::Index>(nodes.size()));
  for (size_t j = 0; j < nodes.size(); ++j) g.nodes.col(static_cast<Eigen::Index>(j)) = nodes[j];
  if (nodes.size() < 2) return g;
  PointIndex index(g.nodes);
  std::vector<int> nb;
  std::vector<double> d2;
  for (Eigen::Index j = 0; j < g.nodes.cols(); ++j) {
    index.Knn(g.nodes.col(j), 7, &nb, &d2);
    for (int k : nb)
      if (k != j) g.edges.emplace_back(std::min<int>(j, k), std::max<int>(j, k));
  }
  std::sort(g.edges.begin(), g.edges.end());
  g.edges.erase(std::unique(g.edges.begin(), g.edges.end()), g.edges.end());
  return g;
}

void GraphWeights(const Graph& g, const Eigen::Vector3d& p, std::vector<NodeTerm>* terms) {
  terms->clear();
  const Eigen::Index n = g.nodes.cols();
  if (n == 0) return;
  if (n == 1) {
    terms->push_back({g.first_node, 1.0});
    return;
  }
  // Brute force over the (few hundred) nodes: 5 smallest squared distances.
  constexpr int K = 4;
  const int k = static_cast<int>(std::min<Eigen::Index>(K + 1, n));
  std::vector<std::pair<double, int>> best;
  best.reserve(n);
  for (Eigen::Index j = 0; j < n; ++j)
    best.emplace_back((g.nodes.col(j) - p).squaredNorm(), static_cast<int>(j));
  std::partial_sort(best.begin(), best.begin() + k, best.end());
  const double dmax = std::sqrt(best[k - 1].first) * (k <= K ? 1.5 : 1.0) + 1e-12;
  double sum = 0;
  const int used = std::min(K, k == K + 1 ? K : k);
  for (int i = 0; i < used; ++i) {
    const double w = std::pow(std::max(0.0, 1.0 - std::sqrt(best[i].first) / dmax), 2);
    if (w > 0) {
      terms->push_back({g.first_node + best[i].second, w});
      sum += w;
    }
  }
  if (sum <= 0) {
    terms->assign(1, {g.first_node + best[0].second, 1.0});
    return;
  }
  for (NodeTerm& t : *terms) t.w /= sum;
}

ModelExpressions BuildExpressions(const sim::Model<double>& model, const Similarity& S, double spacing_m) {
  ModelExpressions ex;
  ex.similarity = S;
  const Eigen::Index ne = model.num_elements();
  ex.x_sim.resize(3, ne);
  for (Eigen::Index e = 0; e < ne; ++e) ex.x_sim.col(e) = S.Apply(model.x.col(e));
  ex.c0 = ex.x_sim.rowwise().mean();
  ex.body_of_element.assign(ne, -1);
  ex.centre.resize(model.rigid_bodies.size());
  for (size_t b = 0; b < model.rigid_bodies.size(); ++b) {
    ex.centre[b] = S.Apply(model.rigid_bodies[b].centre_m);
    for (sim::Index e : model.rigid_bodies[b].elements) ex.body_of_element[e] = static_cast<int>(b);
  }
  // Soft elements: elastic and muscular regions, not rigid.
  std::vector<uint8_t> soft(ne, 0), layer(ne, 0);
  for (const auto& r : model.regions) {
    for (sim::Index e : r.elements) {
      if (r.kind == sim::RegionKind::kElastic || r.kind == sim::RegionKind::kMuscular) soft[e] = 1;
      if (r.kind == sim::RegionKind::kLayer) layer[e] = 1;
    }
  }
  std::vector<int> soft_list;
  for (Eigen::Index e = 0; e < ne; ++e)
    if (soft[e] && ex.body_of_element[e] < 0 && !layer[e]) soft_list.push_back(static_cast<int>(e));
  {
    Eigen::Matrix3Xd P(3, soft_list.size());
    for (size_t i = 0; i < soft_list.size(); ++i) P.col(i) = ex.x_sim.col(soft_list[i]);
    ex.graphs.push_back(BuildGraph(P, spacing_m, 0));
    ex.num_nodes = static_cast<int>(ex.graphs[0].nodes.cols());
  }
  ex.element.resize(ne);
  std::vector<NodeTerm> terms;
  for (Eigen::Index e = 0; e < ne; ++e) {
    PointExpr& p = ex.element[e];
    const int b = ex.body_of_element[e];
    if (b >= 0) {
      p.c = ex.c0;
      p.cs = ex.centre[b] - ex.c0;
      p.rigid.push_back({b, 1.0, ex.x_sim.col(e) - ex.centre[b]});
      if (soft[e]) {
        PointExpr s;
        s.c = ex.c0;
        s.cs = ex.x_sim.col(e) - ex.c0;
        GraphWeights(ex.graphs[0], ex.x_sim.col(e), &s.nodes);
        ex.shared_soft.emplace_back(static_cast<int>(e), std::move(s));
      }
    } else {
      p.c = ex.c0;
      p.cs = ex.x_sim.col(e) - ex.c0;
      if (soft[e] && !layer[e]) GraphWeights(ex.graphs[0], ex.x_sim.col(e), &p.nodes);
    }
  }
  // Layers, in model order (a layer may follow a layer placed before it).
  ex.layer_graph.assign(model.layers.size(), -1);
  for (size_t l = 0; l < model.layers.size(); ++l) {
    const auto& L = model.layers[l];
    const sim::LayerBinding& B = L.binding;
    if (B.size() == 0) continue;
    sim::LayerScratch<double> scratch;
    sim::FollowedVertexNormals(model.x, B, &scratch);
    Eigen::Matrix3Xd P(3, B.size());
    for (size_t i = 0; i < B.size(); ++i) P.col(i) = ex.x_sim.col(B.nodes[i]);
    ex.layer_graph[l] = static_cast<int>(ex.graphs.size());
    ex.graphs.push_back(BuildGraph(P, spacing_m, ex.num_nodes));
    const Graph& g = ex.graphs.back();
    ex.num_nodes += static_cast<int>(g.nodes.cols());
    for (size_t i = 0; i < B.size(); ++i) {
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) n += B.barycentric[i](k) * scratch.vertex_normal.col(B.corner_local[i][k]);
      if (n.norm() > 0) n.normalize();
      const Eigen::Vector3d offset = S.scale * B.offset_m[i] * (S.R * n);
      PointExpr p;
      for (int k = 0; k < 3; ++k) {
        const double w = B.barycentric[i](k);
        if (w == 0) continue;
        const sim::Index c = B.corners[i][k];
        PointExpr corner = ex.element[c];
        // The offset travels with the corner: rotated with a bone, fixed otherwise.
        if (ex.body_of_element[c] >= 0 && corner.rigid.size() == 1 && corner.nodes.empty())
          corner.rigid[0].m += offset;
        else
          corner.cs += offset;
        AddScaled(corner, w, &p);
      }
      GraphWeights(g, ex.x_sim.col(B.nodes[i]), &terms);
      for (const NodeTerm& t : terms) p.nodes.push_back(t);
      ex.element[B.nodes[i]] = std::move(p);
    }
  }
  ex.is_layer_graph_node.assign(ex.num_nodes, 0);
  for (size_t g = 1; g < ex.graphs.size(); ++g)
    for (Eigen::Index j = 0; j < ex.graphs[g].nodes.cols(); ++j)
      ex.is_layer_graph_node[ex.graphs[g].first_node + j] = 1;
  return ex;
}

Eigen::Vector3d Evaluate(const PointExpr& e, double ds, const std::vector<double>& poses,
                         const std::vector<double>& nodes) {
  Eigen::Vector3d P = e.c + (1 + ds) * e.cs;
  for (const RigidTerm& r : e.rigid) {
    const double* q = &poses[6 * r.body];
    const Eigen::Vector3d w(q[0], q[1], q[2]);
    const double a = w.norm();
    const Eigen::Matrix3d R =
        a > 0 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
    P += (1 + ds) * (R * r.m) + r.W * Eigen::Vector3d(q[3], q[4], q[5]);
  }
  for (const NodeTerm& n : e.nodes) P += n.w * Eigen::Vector3d(&nodes[3 * n.node]);
  return P;
}

}  // namespace respira::registration::internal
