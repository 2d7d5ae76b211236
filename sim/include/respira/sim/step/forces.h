#pragma once
// Step part 1 of the paper (section 2.4): for each region, for each element,
// the sum of the applied forces. Force fields (gravity), the viscous medium,
// locally applied forces, pressure loads, Linear Actuator Forces, and the
// shape-memory LAF of elastic regions.
#include <algorithm>
#include <map>
#include <type_traits>
#include <utility>
#include <vector>

#include "respira/sim/hydrostatic.h"
#include "respira/sim/internal/jet_pack.h"
#include "respira/sim/internal/parallel_for.h"
#include "respira/sim/membrane.h"
#include "respira/sim/muscle.h"
#include "respira/sim/shape_memory.h"
#include "respira/sim/shape_memory_stiffening.h"
#include "respira/sim/step/workspace.h"
#include "respira/sim/volume.h"

namespace respira::sim {

// The ring of a node read in place: Q(k, j) is coordinate k of ring node j.
template <typename T>
struct RingView {
  const Matrix3X<T>& x;
  const Index* ring;
  int n;
  int cols() const { return n; }
  const T& operator()(int k, int j) const { return x(k, ring[j]); }
};

// Shape-memory forces of one region, added to `force`. Parallel over nodes;
// the gather is in a fixed order, so the sum is the same for any thread count.
// `order` (optional): the grouping of MakeShapeMemoryOrder; without it, runs
// of consecutive nodes are grouped where they match. Jets take the grouped
// path too (JetPack lanes) when no tangent flows into the rest coordinates.
template <typename T>
void AddShapeMemoryForces(const Region<T>& region, const Matrix3X<T>& x, const ParallelOptions& par,
                          Matrix3X<T>* self, Matrix3X<T>* ring_force, Matrix3X<T>* force,
                          const ShapeMemoryOrder* order = nullptr) {
  const ShapeMemory<T>& sm = region.memory;
  const int nodes = static_cast<int>(region.elements.size());
  const T k = sm.k_elasticity_N_per_m;
  constexpr bool kJet = internal::JetTraits<T>::kIsJet;
  // Rest coordinates into which no parameter flows (calibration frees no
  // geometry) are taken as doubles by the Jet kernels: a Jet times a double
  // costs half a Jet times a Jet.
  const bool constant_rest =
      internal::TangentsAreZero(sm.alpha_m) && internal::TangentsAreZero(sm.beta_m) &&
      internal::TangentsAreZero(sm.gamma_m);
  // Scalar path, one node at a time (any T).
  auto one = [&](int l) {
    const int begin = sm.ring_offset[l];
    const int n = sm.ring_offset[l + 1] - begin;
    const RingView<T> Q{x, sm.ring.data() + begin, n};  // no copy of the ring
    auto reaction = ring_force->middleCols(begin, n);
    Vec3<T> r;
    if (kJet && constant_rest) {
      r = ShapeMemoryResidualAndReaction(Q, sm.ring_closed[l] != 0, ValueOf(sm.alpha_m[l]), ValueOf(sm.beta_m[l]),
                                         ValueOf(sm.gamma_m[l]), Vec3<T>(x.col(region.elements[l])), k, reaction);
    } else {
      r = ShapeMemoryResidualAndReaction(Q, sm.ring_closed[l] != 0, sm.alpha_m[l], sm.beta_m[l], sm.gamma_m[l],
                                         Vec3<T>(x.col(region.elements[l])), k, reaction);
    }
    self->col(l) = -k * r;
  };
  bool grouped = false;  // else the scalar path for every node
  const bool stiffened = ValueOf(sm.stiffening_strain) > 0;
  if (stiffened) {
    // Strain-stiffened memory: one node at a time (the packed path is linear).
    internal::ParallelFor(nodes, par, [&](int l) {
      const int begin = sm.ring_offset[l];
      const int n = sm.ring_offset[l + 1] - begin;
      const RingView<T> Q{x, sm.ring.data() + begin, n};
      auto reaction = ring_force->middleCols(begin, n);
      T k_of_e;
      const Vec3<T> r = StiffenedShapeMemoryResidualAndReaction(
          Q, sm.ring_closed[l] != 0, sm.alpha_m[l], sm.beta_m[l], sm.gamma_m[l], Vec3<T>(x.col(region.elements[l])),
          k, sm.stiffening_strain, sm.ring_radius_m[l], reaction, &k_of_e);
      self->col(l) = -k_of_e * r;
    });
  } else if constexpr (std::is_same_v<T, double> || kJet) {
    grouped = constant_rest;
    // Groups of kPackLanes nodes with the same ring size and kind go through
    // the kernel together (internal::Pack for double, internal::JetPack for
    // Jets: lanes of nodes, the tangents beside the values). The formula is
    // the scalar path's, but the compiler may contract multiply-adds
    // differently in the two, so which path a node takes is fixed by the
    // grouping (deterministic, and the same for any thread count).
    using internal::Pack;
    using Lane = typename internal::LaneOf<T>::type;
    constexpr int L = internal::kPackLanes;
    const int groups = order ? order->groups : nodes / L;
    auto group = [&](int q) {
      int node[L];
      for (int i = 0; i < L; ++i) node[i] = order ? order->node[L * q + i] : L * q + i;
      const int l0 = node[0];
      int begin[L];
      bool same = true;
      const int n = sm.ring_offset[l0 + 1] - sm.ring_offset[l0];
      for (int i = 0; i < L; ++i) {
        begin[i] = sm.ring_offset[node[i]];
        same = same && sm.ring_offset[node[i] + 1] - begin[i] == n && sm.ring_closed[node[i]] == sm.ring_closed[l0];
      }
      if (!same) {
        for (int i = 0; i < L; ++i) one(node[i]);
        return;
      }
      struct GroupRing {
        const Matrix3X<T>& x;
        const Index* ring;
        const int* begin;
        int n;
        int cols() const { return n; }
        Lane operator()(int c, int j) const {
          Lane p;
          for (int i = 0; i < L; ++i) internal::SetLane(&p, i, x(c, ring[begin[i] + j]));
          return p;
        }
      } Q{x, sm.ring.data(), begin, n};
      internal::S3<Lane> p;
      Pack alpha, beta, gamma;
      Lane k_lanes;
      for (int i = 0; i < L; ++i) {
        const Index e = region.elements[node[i]];
        internal::SetLane(&p.x, i, x(0, e));
        internal::SetLane(&p.y, i, x(1, e));
        internal::SetLane(&p.z, i, x(2, e));
        alpha[i] = ValueOf(sm.alpha_m[node[i]]);
        beta[i] = ValueOf(sm.beta_m[node[i]]);
        gamma[i] = ValueOf(sm.gamma_m[node[i]]);
        internal::SetLane(&k_lanes, i, k);
      }
      Matrix3X<T>& rf = *ring_force;
      const internal::S3<Lane> r = internal::ShapeMemoryKernel(
          Q, sm.ring_closed[l0] != 0, alpha, beta, gamma, p, k_lanes, [&](int j, const internal::S3<Lane>& v) {
            for (int i = 0; i < L; ++i) {
              rf(0, begin[i] + j) = internal::GetLane<T>(v.x, i);
              rf(1, begin[i] + j) = internal::GetLane<T>(v.y, i);
              rf(2, begin[i] + j) = internal::GetLane<T>(v.z, i);
            }
          });
      for (int i = 0; i < L; ++i)
        self->col(node[i]) = -k * Vec3<T>(internal::GetLane<T>(r.x, i), internal::GetLane<T>(r.y, i),
                                          internal::GetLane<T>(r.z, i));
    };
    if (grouped) {
      internal::ParallelFor(groups, par, group, /*work=*/nodes);
      for (int k = groups * L; k < nodes; ++k) one(order ? order->node[k] : k);
    }
  }
  if (!grouped && !stiffened) internal::ParallelFor(nodes, par, one);
  internal::ParallelFor(nodes, par, [&](int l) {
    // Scalar sums: fewer instructions than Eigen's packets for 3-vectors.
    T fx = (*self)(0, l), fy = (*self)(1, l), fz = (*self)(2, l);
    for (int s = sm.in_offset[l]; s < sm.in_offset[l + 1]; ++s) {
      const int slot = sm.in_slot[s];
      fx += (*ring_force)(0, slot);
      fy += (*ring_force)(1, slot);
      fz += (*ring_force)(2, slot);
    }
    const Index e = region.elements[l];
    (*force)(0, e) += fx;
    (*force)(1, e) += fy;
    (*force)(2, e) += fz;
  });
}

// The pleural forces of every lung (lung.h) at positions x, with the flow
// from the volume at the start of the last completed step; records the state
// applied in ws->lung_state.
template <typename T>
void AddLungForces(const Model<T>& model, const Matrix3X<T>& x, StepWorkspace<T>* ws) {
  for (size_t k = 0; k < model.lungs.size(); ++k) {
    const LungMechanics<T>& lung = model.lungs[k];
    if (ws->lung_gradient.size() < model.lungs.size()) {
      ws->lung_gradient.resize(model.lungs.size());
      ws->lung_state.resize(model.lungs.size());
    }
    const T volume = LungVolumeAndGradient(x, lung, &ws->lung_gradient[k]);
    const bool previous = k < ws->lung_has_previous.size() && ws->lung_has_previous[k];
    const T flow = previous ? LungFlowM3PerS(volume, ws->lung_previous_volume_m3[k], ws->lung_time_step_s) : T(0);
    ws->lung_state[k] = LungStateFrom(lung, volume, flow);
    AddPleuralForces(lung, lung.layer >= 0 ? &model.layers[lung.layer].binding : nullptr, ws->lung_gradient[k],
                     ws->lung_state[k].pleural_pressure_Pa - T(lung.balanced_pleural_pressure_Pa), &ws->force);
  }
}

// All forces at time t_s on positions x and velocities v_est (the velocity
// estimate the integrator supplies for velocity-dependent forces).
template <typename T>
void ComputeForces(const Model<T>& model, const Matrix3X<T>& x, const Matrix3X<T>& v_est,
                   double t_s, const ParallelOptions& par, bool include_damping, StepWorkspace<T>* ws) {
  Matrix3X<T>& f = ws->force;
  const int n = model.num_elements();
  // Force fields and the viscous medium: F = m g - c v. With the node lists
  // only on the elements whose force is read (the others keep 0).
  auto field = [&](int i) {
    // Gravity on a rigid body acts on its mass at its centre (rigid_step.h).
    const bool rigid = !ws->rigid_owner.empty() && ws->rigid_owner[i] >= 0;
    Vec3<T> fi = rigid ? Vec3<T>::Zero() : Vec3<T>(model.mass_kg[i] * model.gravity_m_per_s2);
    if (include_damping) fi -= model.damping_N_s_per_m[i] * v_est.col(i);
    f.col(i) = fi;
  };
  if (ws->node_lists) {
    const std::vector<int32_t>& list = ws->force_elements;
    internal::ParallelFor(static_cast<int>(list.size()), par, [&](int k) { field(list[k]); });
  } else {
    internal::ParallelFor(n, par, field);
  }
  // Locally applied forces, known in intensity and direction at any time.
  for (const LocalForceT<T>& lf : model.local_forces) {
    const T s = lf.factor(t_s);
    // Skipped only in double: a Jet factor of value 0 may carry a derivative.
    if constexpr (std::is_same_v<T, double>) {
      if (s == 0.0) continue;
    }
    const Vec3<T> F = lf.force_N * s;
    for (Index e : lf.elements) f.col(e) += F;
  }
  // Pressure loads: F_i = -p grad_i V (serial: small and rare).
  for (const PressureLoadT<T>& pl : model.pressure_loads) {
    const T p = pl.pressure_Pa * pl.factor(t_s);
    for (Eigen::Index t = 0; t < pl.triangles.rows(); ++t) {
      const Index a = pl.triangles(t, 0), b = pl.triangles(t, 1), c = pl.triangles(t, 2);
      Vec3<T> ga, gb, gc;
      FaceVolumeGradient<T>(x.col(a), x.col(b), x.col(c), &ga, &gb, &gc);
      f.col(a) -= p * ga;
      f.col(b) -= p * gb;
      f.col(c) -= p * gc;
    }
  }
  // The weight of compartments' contents on their walls (hydrostatic.h).
  for (const Compartment<T>& c : model.compartments) AddHydrostaticForces(c, model.gravity_m_per_s2, x, &f);
  // Linear Actuator Forces F = -k (P - P_target).
  for (const LinearActuator<T>& a : model.actuators) {
    Vec3<T> target = a.target_point_m;
    switch (a.target_kind) {
      case LinearActuator<T>::TargetKind::kFixedPoint: target = a.target_point_m; break;
      case LinearActuator<T>::TargetKind::kElement: target = x.col(a.target_element); break;
      case LinearActuator<T>::TargetKind::kFunction: target = a.target_function(x, t_s); break;
    }
    const Vec3<T> F = -a.k_N_per_m * (Vec3<T>(x.col(a.element)) - target);
    f.col(a.element) += F;
    if (a.target_kind == LinearActuator<T>::TargetKind::kElement) f.col(a.target_element) -= F;
  }
  // Elastic links between an element and a point of another surface.
  for (const ElasticLink<T>& l : model.links) {
    const Vec3<T> q = l.barycentric(0) * x.col(l.corners[0]) + l.barycentric(1) * x.col(l.corners[1]) +
                      l.barycentric(2) * x.col(l.corners[2]);
    const Vec3<T> d = Vec3<T>(x.col(l.element)) - q;
    const T len = Sqrt(d.squaredNorm());
    if (ValueOf(len) == 0.0) continue;
    const Vec3<T> F = -l.k_N_per_m * (len - l.rest_length_m) / len * d;
    f.col(l.element) += F;
    for (int k = 0; k < 3; ++k) f.col(l.corners[k]) -= l.barycentric(k) * F;
  }
  // Muscle contraction: LAFs along the fibres, stiffness k a(t).
  for (const MuscleContraction<T>& mc : model.muscles) AddMuscleContractionForces(mc, x, t_s, &f);
  // Local shape memory of elastic and muscular regions.
  for (size_t r = 0; r < model.regions.size(); ++r) {
    const Region<T>& region = model.regions[r];
    if (region.kind != RegionKind::kElastic && region.kind != RegionKind::kMuscular) continue;
    if (region.memory.ring_offset.empty()) continue;
    AddShapeMemoryForces(region, x, par, &ws->memory_self[r], &ws->memory_ring[r], &f,
                         r < ws->memory_order.size() ? &ws->memory_order[r] : nullptr);
  }
  // Membranes (in-plane St-Venant-Kirchhoff and hinge bending, membrane.h).
  for (const Region<T>& region : model.regions)
    if (!region.membrane.empty()) AddMembraneForces(region.membrane, region.triangles, x, &f);
  // Lungs with their own pressure: the pleural pressure on what they follow.
  AddLungForces(model, x, ws);
}

}  // namespace respira::sim
