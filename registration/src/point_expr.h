#pragma once
// Private: every point of the model as a linear expression of the piecewise
// stage's parameters (piecewise.cpp):
//
//   P = c + (1 + ds) cs + sum_b ( (1 + ds) R_b m_b + W_b t_b ) + sum_j w_j u_j
//
// ds refines the similarity's scale about the centroid c0 of the similarity-
// transformed model (cs holds positions relative to c0; c holds c0 times the
// total weight and the measurements), since bones cannot absorb a scale error.
// with (R_b = exp(omega_b), t_b) the pose of rigid body b about its centre in
// the similarity frame (a rest point r of b maps to R_b (r - c_b) + c_b + t_b;
// c_b is folded into c), and u_j the translation of deformation-graph node j
// (displacement d(x) = sum_j w_j(x) u_j, embedded deformation with
// translations only; Sumner et al. 2007 weights). An element of a rigid
// region is one rigid term; an elastic or muscular element is its similarity
// position plus the soft graph; a layer node is its binding (barycentric foot
// on the followed triangle plus the offset along the rest normal, each corner
// carried by its own kind: a bone corner rotates the offset with the bone)
// plus its layer's own correction graph. Differences of expressions (joints,
// shared elements, links) are expressions too, since P is affine in its terms.
#include <Eigen/Core>
#include <vector>

#include "respira/registration/transform_estimation.h"
#include "respira/sim/model.h"

namespace respira::registration::internal {

struct RigidTerm {
  int body = -1;
  double W = 0;                                 // sum of weights
  Eigen::Vector3d m = Eigen::Vector3d::Zero();  // sum of w (r - c_b)
};
struct NodeTerm {
  int node = -1;
  double w = 0;
};
struct PointExpr {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  Eigen::Vector3d cs = Eigen::Vector3d::Zero();
  std::vector<RigidTerm> rigid;
  std::vector<NodeTerm> nodes;
};
// *out += w * e (terms of the same body / node merged).
void AddScaled(const PointExpr& e, double w, PointExpr* out);

// A deformation graph over a set of points: nodes (3 by #nodes) picked
// greedily in point order at spacing >= h, edges to each node's k nearest.
struct Graph {
  int first_node = 0;  // global index of its first node
  Eigen::Matrix3Xd nodes;
  std::vector<std::pair<int, int>> edges;  // local node indices, i < j
  double spacing_m = 0;
};
Graph BuildGraph(const Eigen::Matrix3Xd& points, double spacing_m, int first_node);
// Weights of a point: the k = 4 nearest nodes, w = (1 - d / d_max)^2 with
// d_max the distance of the 5th (normalised).
void GraphWeights(const Graph& g, const Eigen::Vector3d& p, std::vector<NodeTerm>* terms);

struct ModelExpressions {
  Similarity similarity;
  Eigen::Matrix3Xd x_sim;                        // similarity-transformed rest positions
  Eigen::Vector3d c0 = Eigen::Vector3d::Zero();  // their centroid: the centre of the scale refinement
  std::vector<Eigen::Vector3d> centre;           // per rigid body, similarity frame
  std::vector<int> body_of_element;              // -1: not rigid
  std::vector<PointExpr> element;                // per element
  std::vector<Graph> graphs;                     // [0]: the soft graph; then one per layer
  std::vector<int> layer_graph;                  // per model.layers: its graph index (-1: none)
  int num_nodes = 0;
  // Elements both rigid and in an elastic/muscular region: the soft
  // expression that must agree with the rigid one.
  std::vector<std::pair<int, PointExpr>> shared_soft;
  std::vector<uint8_t> is_layer_graph_node;  // per global node
};
ModelExpressions BuildExpressions(const sim::Model<double>& model, const Similarity& S, double spacing_m);

// The subject position of an expression given the scale refinement ds, poses
// (6 per body: angle-axis, translation) and node translations (3 per node).
Eigen::Vector3d Evaluate(const PointExpr& e, double ds, const std::vector<double>& poses,
                         const std::vector<double>& nodes);

}  // namespace respira::registration::internal
