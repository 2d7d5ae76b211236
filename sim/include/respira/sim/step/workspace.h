#pragma once
// Scratch state of the step, sized once by Simulator so that stepping does not
// allocate. Not part of the model: it can be rebuilt from it at any time.
#include <algorithm>
#include <array>
#include <cstddef>
#include <map>
#include <utility>
#include <vector>

#include "respira/sim/model.h"
#include "respira/sim/parallel.h"
#include "respira/sim/shape_memory.h"

namespace respira::sim {

// Fixed block size for parallel sums: partial sums over fixed blocks, then a
// serial sum over blocks, so that results do not depend on the thread count.
constexpr int kReductionBlock = 1024;
// Largest ring (valence) the shape memory supports without allocation.
constexpr int kMaxRing = kShapeMemoryMaxRing;

// Nodes of a region's shape memory ordered for the vectorised kernel: runs
// of internal::kPackLanes nodes with the same ring size and closedness
// (`groups` of them, first), then the rest. Rest data: built once by the
// simulator (StepWorkspace::memory_order).
struct ShapeMemoryOrder {
  std::vector<int32_t> node;
  int groups = 0;
};

template <typename T>
ShapeMemoryOrder MakeShapeMemoryOrder(const ShapeMemory<T>& sm, int lanes) {
  ShapeMemoryOrder order;
  const int nodes = static_cast<int>(sm.ring_closed.size());
  // Buckets by (ring size, closed), nodes ascending within each.
  std::map<std::pair<int, int>, std::vector<int32_t>> bucket;
  for (int l = 0; l < nodes; ++l)
    bucket[{sm.ring_offset[l + 1] - sm.ring_offset[l], sm.ring_closed[l]}].push_back(l);
  std::vector<int32_t> rest;
  for (const auto& [key, list] : bucket) {
    const size_t full = list.size() / static_cast<size_t>(lanes) * static_cast<size_t>(lanes);
    order.node.insert(order.node.end(), list.begin(), list.begin() + static_cast<std::ptrdiff_t>(full));
    rest.insert(rest.end(), list.begin() + static_cast<std::ptrdiff_t>(full), list.end());
  }
  order.groups = static_cast<int>(order.node.size()) / lanes;
  std::sort(rest.begin(), rest.end());
  order.node.insert(order.node.end(), rest.begin(), rest.end());
  return order;
}

template <typename T>
struct StepWorkspace {
  Matrix3X<T> force;             // N, per element
  Matrix3X<T> x_previous;        // positions at the start of the step
  Matrix3X<T> v_previous;        // velocities at the start of the step
  Matrix3X<T> x_unconstrained;   // after integration, before projection
  Matrix3X<T> acceleration_previous;  // velocity Verlet only
  bool first_step = true;
  std::vector<uint8_t> pinned;   // fixed or imposed: infinite mass for projections
  std::vector<uint8_t> imposed;  // element has an imposed displacement
  std::vector<T> inverse_mass;   // 0 for pinned elements
  // Shape memory buffers, per region: self residual forces (3 by nodes) and
  // reaction forces per ring entry (3 by total ring length).
  std::vector<Matrix3X<T>> memory_self;
  std::vector<Matrix3X<T>> memory_ring;
  std::vector<ShapeMemoryOrder> memory_order;  // per region, for the vectorised kernel
  // Compartment buffers: corner gradients (3 by 3F), per-element direction d.
  Matrix3X<T> corner_gradient;
  Matrix3X<T> direction;         // 3 by #elements
  std::vector<T> block_sums;
  std::vector<std::array<T, 4>> block_cubic;
  // Outputs of the last projection, per compartment.
  std::vector<T> pressure_Pa;
  std::vector<double> residual_m3;
  int last_sweeps = 0;
  // Per compartment: 1 if another constraint can change its volume (it
  // shares an element with another compartment or a contact pair, or holds
  // elements of a rigid body that a joint moves), so that it must be swept
  // with them; 0: it is projected once per step, exactly (see
  // ProjectConstraints). Set by Simulator from the model's topology.
  std::vector<uint8_t> compartment_coupled;
  // Rigid bodies: elements slaved to a body, poses at the start of the step,
  // and whether a joint corrected the body in this step.
  std::vector<int> rigid_owner;  // body index per element, -1 if none
  std::vector<Vec3<T>> rigid_force, rigid_torque;
  std::vector<Vec3<T>> rigid_centre_previous;
  std::vector<Eigen::Quaternion<T>> rigid_orientation_previous;
  std::vector<uint8_t> rigid_corrected;
  // Layer placement buffers and contact search trees, one per layer / pair.
  std::vector<LayerScratch<T>> layer_scratch;
  std::vector<SurfaceSearch> contact_search;
  // Per-node pass lists (ascending element indices), set by Simulator from
  // the model's topology. With node_lists false (a workspace made by hand)
  // every per-node pass runs over all elements. Fixed elements that nothing
  // moves are in none of the lists: after the first step (a full pass) no
  // pass touches them.
  bool node_lists = false;
  std::vector<int32_t> integrated;      // not pinned: integrated, projected
  std::vector<int32_t> placed;          // imposed, not layer nodes: rigid elements, imposed displacements
  std::vector<int32_t> force_elements;  // whose force some part of the step reads
  // Layers placed only when the step is sampled (StepWorkspace::sampled) or
  // every step (layer_lazy 0: a contact, compartment, force or another layer
  // reads its nodes). layer_fresh: its nodes were placed from the current
  // positions (at the end of the last step). layer_placed_now: placed in
  // the step under way.
  bool full_step = true;  // this step runs every pass over all elements (the first one)
  bool sampled = true;    // the caller reads the state after this step
  std::vector<uint8_t> layer_lazy, layer_fresh, layer_placed_now;
  // Lungs (lung.h), per lung: the volume at the start of the last completed
  // step (lung_has_previous 0 before the first), for the backward-difference
  // flow; the state the last force pass applied; grad V per lung node.
  double lung_time_step_s = 0.0;
  std::vector<T> lung_previous_volume_m3;
  std::vector<uint8_t> lung_has_previous;
  std::vector<LungState<T>> lung_state;
  std::vector<Matrix3X<T>> lung_gradient;
  // Shortest rest edge incident to each element (m), for the stability guard.
  std::vector<double> shortest_edge_m;
  // Region of each element (first one), for messages.
  std::vector<int> region_of_element;
  // Implicit contraction LAFs (implicit_contraction.h; all empty when off):
  // per element 1 if an integrated end of a contraction segment, and its
  // summed LAF stiffness K_i at the current step (N/m); the flagged elements.
  std::vector<uint8_t> contraction_node;
  std::vector<T> contraction_stiffness_N_per_m;
  std::vector<int32_t> contraction_nodes;
  double contraction_lumping = 0.0;
};

}  // namespace respira::sim
