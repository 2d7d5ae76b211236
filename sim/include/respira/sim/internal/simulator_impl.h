#pragma once
// Implementation of Simulator<T> (simulator.h). Kept in a header because the
// simulator is a template (double, ceres::Jet); Simulator<double> is
// instantiated once in sim/src/simulator.cpp.
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "respira/sim/step/adjust_velocities.h"
#include "respira/sim/step/forces.h"
#include "respira/sim/step/integrate.h"
#include "respira/sim/step/project_constraints.h"
#include "respira/sim/step/rigid_step.h"
#include "respira/sim/volume.h"

namespace respira::sim {

template <typename T>
Simulator<T>::Simulator(Model<T>* model, const SimulationOptions& options)
    : model_(model), options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument("SimulationOptions: " + error);
  const int n = model_->num_elements();
  if (static_cast<int>(model_->mass_kg.size()) != n || model_->v.cols() != n ||
      static_cast<int>(model_->fixed.size()) != n ||
      static_cast<int>(model_->damping_N_s_per_m.size()) != n)
    throw std::invalid_argument("Model: per-element arrays disagree in size");
  ws_.force.setZero(3, n);
  ws_.x_previous = model_->x;
  ws_.v_previous = model_->v;
  ws_.x_unconstrained = model_->x;
  ws_.acceleration_previous.setZero(3, n);
  ws_.direction.setZero(3, n);
  ws_.pinned.assign(n, 0);
  ws_.imposed.assign(n, 0);
  ws_.inverse_mass.assign(n, T(0));
  for (const ImposedDisplacement& d : model_->imposed_displacements)
    for (Index e : d.elements) ws_.imposed.at(e) = 1;
  // Elements of rigid regions are placed by their body: for the element
  // integrator and the projections they are pinned, and their velocity is
  // that of their prescribed motion (as for imposed displacements).
  ws_.rigid_owner.assign(n, -1);
  for (size_t b = 0; b < model_->rigid_bodies.size(); ++b)
    for (Index e : model_->rigid_bodies[b].elements) {
      if (ws_.rigid_owner.at(e) >= 0)
        throw std::invalid_argument("Model: element " + std::to_string(e) + " belongs to two rigid bodies");
      ws_.rigid_owner[e] = static_cast<int>(b);
      ws_.imposed[e] = 1;
    }
  // Layer nodes are placed from the regions they follow.
  for (const auto& layer : model_->layers)
    for (Index e : layer.nodes) ws_.imposed.at(e) = 1;
  ws_.layer_scratch.resize(model_->layers.size());
  ws_.contact_search.resize(model_->contacts.size());
  for (int i = 0; i < n; ++i) {
    ws_.pinned[i] = model_->fixed[i] || ws_.imposed[i];
    if (!(ValueOf(model_->mass_kg[i]) > 0.0))
      throw std::invalid_argument("Model: element " + std::to_string(i) + " has no positive mass");
    if (!ws_.pinned[i]) ws_.inverse_mass[i] = T(1) / model_->mass_kg[i];
  }
  MakeNodeLists();
  if (options_.implicit_contraction) PrepareImplicitContraction(*model_, options_.implicit_contraction_lumping, &ws_);
  if (options_.threads > 1) pool_ = std::make_unique<internal::ThreadPool>(options_.threads);
  // A compartment none of whose elements can move keeps its volume by itself,
  // and its projection has nothing to move (it used to fail at step 0 with
  // "no real solution"): a modelling error, named here.
  for (const auto& c : model_->compartments) {
    bool movable = c.vertices.empty();
    for (Index e : c.vertices) movable |= !model_->fixed[e];
    if (!movable)
      throw std::invalid_argument("Model: compartment '" + c.name + "': all " + std::to_string(c.vertices.size()) +
                                  " of its elements are fixed, so its volume constraint has nothing to move; "
                                  "free some of them or remove the compartment");
  }
  size_t max_corners = 0;
  for (const auto& c : model_->compartments) max_corners = std::max<size_t>(max_corners, 3 * c.triangles.rows());
  ws_.corner_gradient.setZero(3, static_cast<Eigen::Index>(max_corners));
  ws_.pressure_Pa.assign(model_->compartments.size(), T(0));
  {
    // Which constraints can move a compartment's elements (its coupling).
    std::vector<int> users(n, 0);  // compartments and contacts using an element
    for (const auto& c : model_->compartments)
      for (Index e : c.vertices) ++users[e];
    for (const auto& pair : model_->contacts) {
      std::vector<uint8_t> in(n, 0);
      for (Index e : pair.elements) in[e] = 1;
      for (Eigen::Index f = 0; f < pair.surface.rows(); ++f)
        for (int k = 0; k < 3; ++k) in[pair.surface(f, k)] = 1;
      for (int i = 0; i < n; ++i) users[i] += in[i];
    }
    for (const PlaneObstacle& plane : model_->planes)
      for (Index e : plane.elements) ++users[e];
    std::vector<uint8_t> jointed_body(model_->rigid_bodies.size(), 0);
    for (const Joint& j : model_->joints) {
      if (j.body_a >= 0) jointed_body[j.body_a] = 1;
      if (j.body_b >= 0) jointed_body[j.body_b] = 1;
    }
    ws_.compartment_coupled.assign(model_->compartments.size(), 0);
    for (size_t c = 0; c < model_->compartments.size(); ++c)
      for (Index e : model_->compartments[c].vertices) {
        const int body = ws_.rigid_owner[e];
        if (users[e] > 1 || (body >= 0 && jointed_body[body])) ws_.compartment_coupled[c] = 1;
      }
  }
  ws_.residual_m3.assign(model_->compartments.size(), 0.0);
  {
    const size_t nl = model_->lungs.size();
    ws_.lung_time_step_s = options_.time_step_s;
    ws_.lung_previous_volume_m3.assign(nl, T(0));
    ws_.lung_has_previous.assign(nl, 0);
    ws_.lung_state.resize(nl);
    ws_.lung_gradient.resize(nl);
    for (const LungMechanics<T>& lung : model_->lungs) {
      if (lung.layer >= 0 && model_->layers.at(lung.layer).binding.nodes != lung.nodes)
        throw std::invalid_argument("Model: lung '" + lung.name + "': its nodes are not those of its layer");
      if (lung.abdominal_compartment >= static_cast<int>(model_->compartments.size()))
        throw std::invalid_argument("Model: lung '" + lung.name + "': no such abdominal compartment");
    }
  }
  ws_.memory_self.resize(model_->regions.size());
  ws_.memory_ring.resize(model_->regions.size());
  ws_.memory_order.resize(model_->regions.size());
  ws_.shortest_edge_m.assign(n, std::numeric_limits<double>::infinity());
  ws_.region_of_element.assign(n, -1);
  for (size_t r = 0; r < model_->regions.size(); ++r) {
    const Region<T>& region = model_->regions[r];
    ws_.memory_self[r].setZero(3, static_cast<Eigen::Index>(region.elements.size()));
    ws_.memory_ring[r].setZero(3, static_cast<Eigen::Index>(region.memory.ring.size()));
    ws_.memory_order[r] = MakeShapeMemoryOrder(region.memory, internal::kPackLanes);
    for (Index e : region.elements)
      if (ws_.region_of_element[e] < 0) ws_.region_of_element[e] = static_cast<int>(r);
    for (Eigen::Index f = 0; f < region.triangles.rows(); ++f)
      for (int k = 0; k < 3; ++k) {
        const Index a = region.triangles(f, k), b = region.triangles(f, (k + 1) % 3);
        const double len = (model_->x_rest.col(a) - model_->x_rest.col(b)).norm();
        ws_.shortest_edge_m[a] = std::min(ws_.shortest_edge_m[a], len);
        ws_.shortest_edge_m[b] = std::min(ws_.shortest_edge_m[b], len);
      }
  }
  // Monitor columns (MonitorColumns in simulator.h).
  monitor_region_volume_.assign(model_->regions.size(), 0);
  for (size_t r = 0; r < model_->regions.size(); ++r) {
    const Region<T>& region = model_->regions[r];
    bool has_compartment = false;
    for (const auto& c : model_->compartments) has_compartment |= (c.name == region.name);
    for (const auto& l : model_->lungs) has_compartment |= (l.name == region.name);  // its own volume column
    bool rigid = false;  // a rigid body's volume is constant: only on request
    for (const RigidBody<T>& b : model_->rigid_bodies) rigid |= (b.region == static_cast<int>(r));
    monitor_region_volume_[r] = region.closed && !has_compartment && (!rigid || options_.monitor_rigid_volumes);
  }
  columns_.push_back("time_s");
  for (size_t r = 0; r < model_->regions.size(); ++r) {
    const std::string& name = model_->regions[r].name;
    if (monitor_region_volume_[r]) columns_.push_back(name + ".volume_m3");
    columns_.push_back(name + ".kinetic_energy_J");
    columns_.push_back(name + ".centroid_x_m");
    columns_.push_back(name + ".centroid_y_m");
    columns_.push_back(name + ".centroid_z_m");
  }
  for (const auto& c : model_->compartments) {
    columns_.push_back(c.name + ".volume_m3");
    columns_.push_back(c.name + ".pressure_Pa");
    columns_.push_back(c.name + ".residual_m3");
  }
  for (const LungMechanics<T>& l : model_->lungs) {
    for (const char* c : {".volume_m3", ".flow_m3_per_s", ".alveolar_pressure_Pa", ".pleural_pressure_Pa"})
      columns_.push_back(l.name + c);
    if (l.abdominal_compartment >= 0) columns_.push_back(l.name + ".transdiaphragmatic_pressure_Pa");
  }
  for (const TrackedElement& t : model_->tracked) {
    columns_.push_back(t.name + ".x_m");
    columns_.push_back(t.name + ".y_m");
    columns_.push_back(t.name + ".z_m");
  }
  for (const Joint& j : model_->joints) {
    columns_.push_back(j.name + ".angle_rad");
    joint_rest_relative_.push_back(JointRelativeRotation(j));
  }
}

template <typename T>
ParallelOptions Simulator<T>::Parallel() const {
  return ParallelOptions{options_.threads, options_.parallel_min_items, pool_.get()};
}

template <typename T>
void Simulator<T>::MakeNodeLists() {
  const int n = model_->num_elements();
  std::vector<uint8_t> layer_node(n, 0), needs_force(n, 0), read(n, 0);
  for (const auto& layer : model_->layers)
    for (Index e : layer.nodes) layer_node.at(e) = 1;
  bool read_all = false;  // a target function may read any element
  auto both = [&](Index e) { needs_force.at(e) = read.at(e) = 1; };
  for (const Region<T>& r : model_->regions) {
    if ((r.kind != RegionKind::kElastic && r.kind != RegionKind::kMuscular) || r.memory.ring_offset.empty()) continue;
    for (Index e : r.elements) both(e);
    for (Index e : r.memory.ring) read.at(e) = 1;
  }
  for (const RigidBody<T>& b : model_->rigid_bodies)
    for (Index e : b.elements) needs_force.at(e) = 1;
  for (const ElasticLink<T>& l : model_->links) {
    both(l.element);
    for (Index e : l.corners) both(e);
  }
  for (const LinearActuator<T>& a : model_->actuators) {
    both(a.element);
    if (a.target_kind == LinearActuator<T>::TargetKind::kElement) both(a.target_element);
    if (a.target_kind == LinearActuator<T>::TargetKind::kFunction) read_all = true;
  }
  for (const LocalForceT<T>& lf : model_->local_forces)
    for (Index e : lf.elements) needs_force.at(e) = 1;
  for (const PressureLoadT<T>& pl : model_->pressure_loads)
    for (Eigen::Index f = 0; f < pl.triangles.rows(); ++f)
      for (int k = 0; k < 3; ++k) both(pl.triangles(f, k));
  for (const MuscleContraction<T>& mc : model_->muscles)
    for (const auto& [i, j] : mc.fibres.segments) both(i), both(j);
  for (const auto& c : model_->compartments)
    for (Index e : c.vertices) read.at(e) = 1;
  for (const auto& pair : model_->contacts) {
    for (Index e : pair.elements) read.at(e) = 1;
    for (Eigen::Index f = 0; f < pair.surface.rows(); ++f)
      for (int k = 0; k < 3; ++k) read.at(pair.surface(f, k)) = 1;
  }
  for (const PlaneObstacle& plane : model_->planes)
    for (Index e : plane.elements) read.at(e) = 1;
  for (const auto& layer : model_->layers)
    for (Index e : layer.binding.followed_vertices) read.at(e) = 1;
  // A lung's volume is read at every step (so a lung layer is placed every
  // step); its pleural forces land on what it follows, or on its own nodes.
  for (const LungMechanics<T>& lung : model_->lungs) {
    for (Index e : lung.nodes) read.at(e) = 1;
    if (lung.layer < 0)
      for (Index e : lung.nodes) both(e);
    else
      for (Index e : model_->layers[lung.layer].binding.followed_vertices) both(e);
  }
  ws_.integrated.clear();
  ws_.placed.clear();
  ws_.force_elements.clear();
  for (int i = 0; i < n; ++i) {
    if (!ws_.pinned[i]) ws_.integrated.push_back(i);
    if (ws_.imposed[i] && !layer_node[i]) ws_.placed.push_back(i);
    if (needs_force[i] || !ws_.pinned[i]) ws_.force_elements.push_back(i);
  }
  const size_t nl = model_->layers.size();
  ws_.layer_lazy.assign(nl, 0);
  ws_.layer_fresh.assign(nl, 1);  // the first step places every layer (a full step)
  ws_.layer_placed_now.assign(nl, 0);
  for (size_t l = 0; l < nl; ++l) {
    bool lazy = !read_all;
    for (Index e : model_->layers[l].nodes) lazy = lazy && !read[e];
    ws_.layer_lazy[l] = lazy;
  }
  ws_.node_lists = true;
}

template <typename T>
Eigen::Quaterniond Simulator<T>::JointRelativeRotation(const Joint& j) const {
  auto orientation = [&](int body) -> Eigen::Quaterniond {
    if (body < 0) return Eigen::Quaterniond::Identity();  // the world
    const auto& q = model_->rigid_bodies.at(body).orientation;
    return Eigen::Quaterniond(ValueOf(q.w()), ValueOf(q.x()), ValueOf(q.y()), ValueOf(q.z()));
  };
  return orientation(j.body_a).conjugate() * orientation(j.body_b);
}

template <typename T>
double Simulator<T>::JointAngle(int joint) const {
  const Joint& j = model_->joints.at(joint);
  // The rotation of b relative to a since the start, in a's frame:
  // R_a^T R_b (R_a^T R_b)_0^T. For a hinge it turns about axis_a_body.
  Eigen::Quaterniond d = JointRelativeRotation(j) * joint_rest_relative_.at(joint).conjugate();
  if (d.w() < 0) d.coeffs() = -d.coeffs();  // the same rotation, angle in [-pi, pi]
  if (j.type == JointType::kHinge) {
    const Eigen::Vector3d axis = j.axis_a_body.normalized();
    return 2.0 * std::atan2(d.vec().dot(axis), d.w());
  }
  return 2.0 * std::atan2(d.vec().norm(), d.w());
}

template <typename T>
bool Simulator<T>::Step(bool sampled) {
  const double dt = options_.time_step_s;
  const ParallelOptions par = Parallel();
  SaveStart(sampled);
  // 1. Sum of the applied forces on every element.
  const Matrix3X<T>& v_est = VelocityForForces(*model_, options_.integrator, dt, &ws_, &velocity_scratch_);
  ComputeForces(*model_, model_->x, v_est, time_s_, par, /*include_damping=*/true, &ws_);
  if (!ws_.contraction_node.empty()) ImplicitContractionStiffness(*model_, model_->x, time_s_, dt, &ws_);
  // 2. Explicit integration, without constraints: elements, then rigid
  //    bodies from the force and torque of their elements.
  IntegrateUnconstrained(model_, options_.integrator, dt, par, &ws_);
  if (!model_->rigid_bodies.empty()) {
    SumRigidForces(*model_, ws_.force, &ws_.rigid_force, &ws_.rigid_torque);
    IntegrateRigidBodies(model_, time_s_ + dt, dt, ws_.rigid_force, ws_.rigid_torque, &ws_);
    PlaceRigidElements(model_);
    // Only rigid elements moved since IntegrateUnconstrained saved x.
    for (const RigidBody<T>& body : model_->rigid_bodies)
      for (Index e : body.elements) ws_.x_unconstrained.col(e) = model_->x.col(e);
  }
  // 3. Constraints: imposed displacements and incompressibility.
  std::string error;
  if (!ProjectConstraints(model_, time_s_ + dt, dt, par, options_.constraints.max_sweeps, &ws_, &error)) {
    stop_ = StopReason{steps_, time_s_, "", -1, error, 0.0, false};
    failure_ = TerminationType::kConstraintFailure;
    RestoreStart();
    return false;
  }
  // 4. Velocities include the displacements imposed by the constraints.
  // The guard's screen runs in AdjustVelocities' pass; the exact check only
  // when it raises a doubt (AdjustRigidVelocities moves no element).
  const bool guard = options_.guard.enabled;
  const bool clean = AdjustVelocities(model_, dt, par, &ws_, guard ? options_.guard.max_fraction_of_edge : -1.0);
  AdjustRigidVelocities(model_, dt, ws_);
  if (guard && !clean && !CheckStep()) {
    RestoreStart();
    failure_ = TerminationType::kUnstable;
    return false;
  }
  // The lung volumes at the start of this step: the flow's backward difference.
  for (size_t k = 0; k < model_->lungs.size(); ++k) {
    ws_.lung_previous_volume_m3[k] = ws_.lung_state[k].volume_m3;
    ws_.lung_has_previous[k] = 1;
  }
  ++steps_;
  time_s_ = options_.time_step_s * static_cast<double>(steps_);  // no drift from summing dt
  return true;
}

template <typename T>
void Simulator<T>::SaveStart(bool sampled) {
  // The state restored if the step fails (no allocation: same sizes). With
  // the node lists, IntegrateUnconstrained saves the integrated elements;
  // here the placed ones and the layers placed from the current positions
  // (the others have not moved, or are re-placed before they are read).
  ws_.full_step = !ws_.node_lists || steps_ == 0;
  ws_.sampled = sampled;
  std::fill(ws_.layer_placed_now.begin(), ws_.layer_placed_now.end(), 0);
  if (ws_.full_step) {
    ws_.x_previous = model_->x;
    ws_.v_previous = model_->v;
    return;
  }
  auto save = [&](Index e) {
    ws_.x_previous.col(e) = model_->x.col(e);
    ws_.v_previous.col(e) = model_->v.col(e);
  };
  for (Index e : ws_.placed) save(e);
  for (size_t l = 0; l < model_->layers.size(); ++l)
    if (ws_.layer_fresh[l] || !ws_.layer_lazy[l])
      for (Index e : model_->layers[l].nodes) save(e);
}

template <typename T>
void Simulator<T>::RestoreStart() {
  if (ws_.full_step) {
    model_->x = ws_.x_previous;
    model_->v = ws_.v_previous;
  } else {
    auto restore = [&](Index e) {
      model_->x.col(e) = ws_.x_previous.col(e);
      model_->v.col(e) = ws_.v_previous.col(e);
    };
    for (Index e : ws_.integrated) restore(e);
    for (Index e : ws_.placed) restore(e);
    // A lazy layer placed in this step only: its velocity is that of its
    // last placement before.
    for (size_t l = 0; l < model_->layers.size(); ++l)
      if (ws_.layer_placed_now[l] || !ws_.layer_lazy[l])
        for (Index e : model_->layers[l].nodes) restore(e);
  }
  for (size_t b = 0; b < ws_.rigid_centre_previous.size() && b < model_->rigid_bodies.size(); ++b) {
    model_->rigid_bodies[b].centre_m = ws_.rigid_centre_previous[b];
    model_->rigid_bodies[b].orientation = ws_.rigid_orientation_previous[b];
  }
}

template <typename T>
void Simulator<T>::PlaceStaleLayers() {
  const ParallelOptions par = Parallel();
  for (size_t l = 0; l < model_->layers.size(); ++l) {
    if (!ws_.node_lists || ws_.layer_fresh[l]) continue;
    const auto& layer = model_->layers[l];
    PlaceLayer(model_->x, layer.binding, layer.nodes, &model_->x, &ws_.layer_scratch[l], par);
    ws_.layer_fresh[l] = 1;
  }
}

template <typename T>
bool Simulator<T>::CheckStep() {
  const int n = model_->num_elements();
  const double frac = options_.guard.max_fraction_of_edge;
  // Layer nodes are placed from the surfaces they follow, not integrated: a
  // jump of one (more than the same fraction of its edge) is a geometric fold (a normal line swinging across a
  // concave or creased part of the followed surface), which a smaller time
  // step does not cure. An integrated node moving too far (or any non-finite
  // value) is a time-step instability; it comes first, since a layer follows
  // an unstable surface as well.
  std::vector<int> layer_of(model_->layers.empty() ? 0 : n, -1);
  for (size_t l = 0; l < model_->layers.size(); ++l)
    for (Index e : model_->layers[l].nodes) layer_of[e] = static_cast<int>(l);
  auto fill = [&](int i, const std::string& what, double suggested) {
    const int r = ws_.region_of_element[i];
    stop_.step = steps_;
    stop_.time_s = time_s_;
    stop_.element = i;
    stop_.region = r >= 0 ? model_->regions[r].name : "";
    stop_.what = what;
    stop_.suggested_time_step_s = suggested;
    stop_.geometric_fold = suggested == 0.0;
  };
  auto moved_text = [&](int i, double moved) {
    std::ostringstream s;
    s << "element moved " << moved << " m in one step, more than " << frac << " of its shortest incident edge ("
      << ws_.shortest_edge_m[i] << " m)";
    return s.str();
  };
  int fold_node = -1;
  double fold_moved = 0;
  for (int i = 0; i < n; ++i) {
    if (model_->fixed[i]) continue;
    // A lazy layer not placed in this step has not moved.
    if (!layer_of.empty() && layer_of[i] >= 0 && !ws_.full_step && ws_.node_lists &&
        !ws_.layer_placed_now[layer_of[i]])
      continue;
    bool finite = true;
    for (int k = 0; k < 3; ++k)
      if (!IsFiniteValue(model_->x(k, i)) || !IsFiniteValue(model_->v(k, i))) finite = false;
    if (!finite) {
      fill(i, "non-finite position or velocity", 0.5 * options_.time_step_s);
      return false;
    }
    // Squared lengths: no square root per element on the fast path.
    double moved2 = 0;
    for (int k = 0; k < 3; ++k) {
      const double dk = ValueOf(model_->x(k, i)) - ValueOf(ws_.x_previous(k, i));
      moved2 += dk * dk;
    }
    const double limit = frac * ws_.shortest_edge_m[i];
    if (moved2 <= limit * limit) continue;
    if (!layer_of.empty() && layer_of[i] >= 0) {
      if (fold_node < 0) fold_node = i, fold_moved = std::sqrt(moved2);
      continue;
    }
    fill(i, moved_text(i, std::sqrt(moved2)), 0.5 * options_.time_step_s);
    return false;
  }
  if (fold_node < 0) return true;
  const int node = fold_node;
  // Its layer's triangles that inverted (normal turned by more than 90 degrees)
  // in this step, as evidence of the fold. Not a reason to stop on its own:
  // a near-degenerate layer triangle flips on round-off (the twin trunk of
  // tests/calibration has such triangles and never jumps).
  auto normal = [](const auto& x, const Triangles& F, Eigen::Index f) {
    Eigen::Vector3d p[3];
    for (int k = 0; k < 3; ++k)
      for (int d = 0; d < 3; ++d) p[k](d) = ValueOf(x(d, F(f, k)));
    return Eigen::Vector3d((p[1] - p[0]).cross(p[2] - p[0]));
  };
  int inverted = 0;
  const Triangles& LF = model_->regions[model_->layers[layer_of[node]].region].triangles;
  for (Eigen::Index f = 0; f < LF.rows(); ++f)
    if (normal(model_->x, LF, f).dot(normal(ws_.x_previous, LF, f)) < 0) ++inverted;
  const typename Model<T>::Layer& layer = model_->layers[layer_of[node]];
  // The regions of the followed triangle this node hangs from.
  std::vector<std::string> followed;
  const LayerBinding& b = layer.binding;
  for (size_t j = 0; j < b.nodes.size(); ++j) {
    if (b.nodes[j] != node) continue;
    for (Index c : b.corners[j]) {
      const int r = ws_.region_of_element[c];
      if (r >= 0 && std::find(followed.begin(), followed.end(), model_->regions[r].name) == followed.end())
        followed.push_back(model_->regions[r].name);
    }
  }
  std::ostringstream s;
  s << "geometric fold of layer '" << model_->regions[layer.region].name << "'";
  if (!followed.empty()) {
    s << " (following";
    for (size_t k = 0; k < followed.size(); ++k) s << (k ? ", '" : " '") << followed[k] << "'";
    s << ")";
  }
  s << ": ";
  s << "layer node " << moved_text(node, fold_moved).substr(std::string("element ").size());
  if (inverted > 0) s << "; " << inverted << " of the layer's triangles inverted in this step";
  s << ". Layer nodes are placed from the surfaces they follow, not integrated: a smaller time step does not "
       "help; the followed surface folds under the layer (check its shape, the layer's offset and the loads)";
  fill(node, s.str(), 0.0);
  return false;
}

template <typename T>
SimulationSummary Simulator<T>::Run(const std::function<bool(const Simulator&)>& observer) {
  const auto run_start = std::chrono::steady_clock::now();
  SimulationSummary summary;
  summary.nodes = model_->num_elements();
  summary.time_step_s = options_.time_step_s;
  if (options_.guard.estimate_critical_time_step) {
    summary.critical_time_step_s = EstimateCriticalTimeStep();
    if (summary.critical_time_step_s > 0 && options_.time_step_s > summary.critical_time_step_s) {
      std::ostringstream s;
      s << "time_step_s = " << options_.time_step_s << " exceeds the explicit stability limit of about "
        << summary.critical_time_step_s << " s (2 sqrt(m/k_eff)); the run may diverge";
      summary.warnings.push_back(s.str());
    }
  }
  // The lungs' pressure-volume law acts along one mode that the estimate
  // above does not see (lung layer nodes are not perturbed): its own limits.
  for (size_t k = 0; options_.guard.estimate_critical_time_step && k < model_->lungs.size(); ++k) {
    std::string which;
    const double limit = LungTimeStepLimit(static_cast<int>(k), &which);
    if (limit > 0 && options_.time_step_s > limit) {
      std::ostringstream s;
      s << "time_step_s = " << options_.time_step_s << " exceeds the explicit limit of lung '"
        << model_->lungs[k].name << "', about " << limit << " s (" << which << "); the run may diverge";
      summary.warnings.push_back(s.str());
    }
    if (limit > 0 && (summary.critical_time_step_s == 0.0 || limit < summary.critical_time_step_s))
      summary.critical_time_step_s = limit;
  }
  const int64_t total = static_cast<int64_t>(std::llround(options_.duration_s / options_.time_step_s));
  bool keep_going = observer ? observer(*this) : true;
  double wall = 0.0;
  TerminationType termination = TerminationType::kCompleted;
  while (keep_going && steps_ < total) {
    const auto t0 = std::chrono::steady_clock::now();
    // Sampled: the observer is called after this step, or it is the last.
    const int64_t next = steps_ + 1;
    const bool ok = Step(next == total || (observer && options_.monitor_every_n_steps > 0 &&
                                           next % options_.monitor_every_n_steps == 0));
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!ok) {
      termination = failure_;
      break;
    }
    const bool last = steps_ == total;
    const bool sample = options_.monitor_every_n_steps > 0 && steps_ % options_.monitor_every_n_steps == 0;
    if (observer && (sample || last)) keep_going = observer(*this);
    if (!keep_going) termination = TerminationType::kStoppedByObserver;
  }
  // After a failure the model holds the last good state: let the observer
  // record it, unless it was just recorded.
  if (termination != TerminationType::kCompleted && termination != TerminationType::kStoppedByObserver &&
      observer && !(options_.monitor_every_n_steps > 0 && steps_ % options_.monitor_every_n_steps == 0)) {
    PlaceStaleLayers();
    observer(*this);
  }
  PlaceStaleLayers();  // the caller reads the final state
  if (termination == TerminationType::kUnstable && !stop_.geometric_fold && summary.critical_time_step_s > 0)
    stop_.suggested_time_step_s = std::min(stop_.suggested_time_step_s, 0.9 * summary.critical_time_step_s);
  summary.termination_type = termination;
  summary.steps = steps_;
  summary.simulated_time_s = time_s_;
  summary.wall_time_s = wall;
  summary.stop = termination == TerminationType::kCompleted ? StopReason{} : stop_;
  for (size_t r = 0; r < model_->regions.size(); ++r)
    if (model_->regions[r].closed)
      summary.final_volumes_m3.emplace_back(model_->regions[r].name, ValueOf(RegionVolume(static_cast<int>(r))));
  for (size_t c = 0; c < model_->compartments.size(); ++c)
    summary.final_volumes_m3.emplace_back(model_->compartments[c].name + " (compartment)",
                                          ValueOf(CompartmentVolume(static_cast<int>(c))));
  std::ostringstream msg;
  switch (termination) {
    case TerminationType::kCompleted: msg << "completed " << steps_ << " steps"; break;
    case TerminationType::kStoppedByObserver: msg << "stopped by the observer after " << steps_ << " steps"; break;
    default:
      msg << "step " << stop_.step << " at t = " << stop_.time_s << " s failed: " << stop_.what;
      if (!stop_.region.empty()) msg << " (region '" << stop_.region << "', element " << stop_.element << ")";
      if (stop_.suggested_time_step_s > 0) msg << "; try time_step_s <= " << stop_.suggested_time_step_s;
  }
  summary.message = msg.str();
  summary.total_wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
  return summary;
}

template <typename T>
T Simulator<T>::RegionVolume(int region) const {
  return SurfaceVolume(model_->x, model_->regions.at(region).triangles);
}

template <typename T>
T Simulator<T>::CompartmentVolume(int compartment) const {
  return sim::CompartmentVolume(model_->x, model_->compartments.at(compartment),
                                Parallel(),
                                &ws_.block_sums);
}

template <typename T>
T Simulator<T>::KineticEnergy(int region) const {
  for (const RigidBody<T>& b : model_->rigid_bodies)
    if (b.region == region)
      return T(0.5) * b.mass_kg * b.velocity_m_per_s.squaredNorm() +
             T(0.5) * b.angular_velocity_rad_per_s.dot(b.AngularMomentum());
  T e = T(0);
  for (Index i : model_->regions.at(region).elements)
    e += T(0.5) * model_->mass_kg[i] * model_->v.col(i).squaredNorm();
  return e;
}

template <typename T>
std::vector<double> Simulator<T>::SampleMonitors() const {
  std::vector<double> out;
  out.reserve(columns_.size());
  out.push_back(time_s_);
  for (size_t r = 0; r < model_->regions.size(); ++r) {
    const Region<T>& reg = model_->regions[r];
    if (monitor_region_volume_[r]) out.push_back(ValueOf(RegionVolume(static_cast<int>(r))));
    out.push_back(ValueOf(KineticEnergy(static_cast<int>(r))));
    Vec3<T> c = Vec3<T>::Zero();
    for (Index i : reg.elements) c += model_->x.col(i);
    c /= T(static_cast<double>(std::max<size_t>(1, reg.elements.size())));
    for (int k = 0; k < 3; ++k) out.push_back(ValueOf(c(k)));
  }
  for (size_t c = 0; c < model_->compartments.size(); ++c) {
    const double v = ValueOf(CompartmentVolume(static_cast<int>(c)));
    out.push_back(v);
    out.push_back(ValueOf(ws_.pressure_Pa[c]));
    out.push_back(v - ValueOf(model_->compartments[c].target_volume_m3));
  }
  for (size_t k = 0; k < model_->lungs.size(); ++k) {
    const LungState<T> s = LungStateNow(static_cast<int>(k));
    out.insert(out.end(), {ValueOf(s.volume_m3), ValueOf(s.flow_m3_per_s), ValueOf(s.alveolar_pressure_Pa),
                           ValueOf(s.pleural_pressure_Pa)});
    const int c = model_->lungs[k].abdominal_compartment;
    if (c >= 0) out.push_back(ValueOf(ws_.pressure_Pa[c]) - ValueOf(s.pleural_pressure_Pa));
  }
  for (const TrackedElement& t : model_->tracked)
    for (int k = 0; k < 3; ++k) out.push_back(ValueOf(model_->x(k, t.element)));
  for (size_t j = 0; j < model_->joints.size(); ++j) out.push_back(JointAngle(static_cast<int>(j)));
  return out;
}

template <typename T>
LungState<T> Simulator<T>::LungStateNow(int lung) const {
  const LungMechanics<T>& l = model_->lungs.at(lung);
  Matrix3X<T> gradient;
  const T volume = LungVolumeAndGradient(model_->x, l, &gradient);
  const T flow = ws_.lung_has_previous[lung]
                     ? LungFlowM3PerS(volume, ws_.lung_previous_volume_m3[lung], options_.time_step_s)
                     : T(0);
  return LungStateFrom(l, volume, flow);
}

template <typename T>
double Simulator<T>::LungMobility(int lung) const {
  // G: the pleural force per pascal on every element (AddPleuralForces with
  // P_pl = 1), then sum_e |G_e|^2 / m_e over the integrated elements and,
  // for each free rigid body, |G_b|^2 / M_b + t^T I^-1 t with G_b the sum and
  // t the torque of G over its elements about its centre.
  const LungMechanics<T>& l = model_->lungs.at(lung);
  const int n = model_->num_elements();
  Matrix3X<T> gradient;
  LungVolumeAndGradient(model_->x, l, &gradient);
  Matrix3X<T> G = Matrix3X<T>::Zero(3, n);
  AddPleuralForces(l, l.layer >= 0 ? &model_->layers[l.layer].binding : nullptr, gradient, T(1), &G);
  double mu = 0.0;
  for (int e = 0; e < n; ++e)
    if (!ws_.pinned[e]) {
      const double g2 = ValueOf(G.col(e).squaredNorm());
      if (g2 > 0) mu += g2 / ValueOf(model_->mass_kg[e]);
    }
  for (const RigidBody<T>& b : model_->rigid_bodies) {
    if (!b.movable()) continue;
    Eigen::Vector3d f = Eigen::Vector3d::Zero(), t = Eigen::Vector3d::Zero();
    Eigen::Vector3d c;
    for (int k = 0; k < 3; ++k) c(k) = ValueOf(b.centre_m(k));
    for (Index e : b.elements) {
      Eigen::Vector3d g, x;
      for (int k = 0; k < 3; ++k) g(k) = ValueOf(G(k, e)), x(k) = ValueOf(model_->x(k, e));
      f += g;
      t += (x - c).cross(g);
    }
    Eigen::Matrix3d I;
    const auto Iw = b.InertiaWorld();
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) I(r, k) = ValueOf(Iw(r, k));
    mu += f.squaredNorm() / ValueOf(b.mass_kg) + t.dot(I.ldlt().solve(t));
  }
  return mu;
}

template <typename T>
double Simulator<T>::LungTimeStepLimit(int lung, std::string* which) const {
  const LungMechanics<T>& l = model_->lungs.at(lung);
  const double mu = LungMobility(lung);
  if (!(mu > 0)) return 0.0;
  // The recoil's stiffness G G^T / C_L along the volume mode (C_L: the
  // compliance at the current volume for a curve).
  double compliance = ValueOf(l.compliance_m3_per_Pa);
  if (!l.curve_volume_m3.empty()) {
    const double v = ValueOf(SurfaceVolume(model_->x, model_->regions[l.region].triangles)), h = 1e-9;
    const double slope = (ValueOf(LungRecoilPressurePa(l, T(v + h))) - ValueOf(LungRecoilPressurePa(l, T(v - h)))) / (2 * h);
    compliance = slope > 0 ? 1.0 / slope : 0.0;
  }
  const double stiffness_limit = compliance > 0 ? 2.0 * std::sqrt(compliance / mu) : 0.0;
  const double R = ValueOf(l.resistance_Pa_s_per_m3);
  const double damping_limit = R > 0 ? 2.0 / (R * mu) : 0.0;
  double limit = 0.0;
  if (stiffness_limit > 0) limit = stiffness_limit;
  if (damping_limit > 0 && (limit == 0.0 || damping_limit < limit)) limit = damping_limit;
  if (which) *which = limit == damping_limit ? "2 / (R mu), the airway resistance as an explicit damper"
                                             : "2 sqrt(C_L / mu), the lung recoil";
  return limit;
}

template <typename T>
double Simulator<T>::EstimateCriticalTimeStep(int iterations) const {
  // Power iteration on M^-1 K, with K u from central differences of the
  // forces (damping and constant loads cancel in the difference).
  const int n = model_->num_elements();
  StepWorkspace<T> ws = ws_;
  Matrix3X<double> u(3, n);
  uint64_t state = 0x9E3779B97F4A7C15ull;  // fixed seed: deterministic estimate
  double mean_edge = 0.0;
  int counted = 0;
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      u(k, i) = ws_.pinned[i] ? 0.0 : (static_cast<double>(state >> 11) / 9007199254740992.0 - 0.5);
    }
    if (std::isfinite(ws_.shortest_edge_m[i])) {
      mean_edge += ws_.shortest_edge_m[i];
      ++counted;
    }
  }
  const double eps = 1e-7 * (counted ? mean_edge / counted : 1.0);
  const Matrix3X<T> v0 = Matrix3X<T>::Zero(3, n);
  // Muscles count at their peak activation, not at time_s_ (a muscle at rest
  // at t = 0 would add no stiffness): ComputeForces adds k a(t_s), this the
  // rest up to k max_t a(t). Integrated implicitly (implicit_contraction.h)
  // they do not limit the step: this takes away what ComputeForces added.
  const bool implicit = options_.implicit_contraction;
  auto add_peak_muscles = [&](const Matrix3X<T>& x, Matrix3X<T>* force) {
    for (const MuscleContraction<T>& mc : model_->muscles) {
      const T now = ContractionStiffness(mc, time_s_);
      const T extra = implicit ? T(-now) : T(PeakContractionStiffness(mc) - now);
      if (ValueOf(extra) != 0.0) AddContractionForces(x, mc.fibres, extra, force);
    }
  };
  double lambda = 0.0;
  for (int it = 0; it < iterations; ++it) {
    const double norm = u.norm();
    if (norm == 0.0) return 0.0;
    u /= norm;
    const Matrix3X<T> xp = model_->x + (eps * u).template cast<T>();
    const Matrix3X<T> xm = model_->x - (eps * u).template cast<T>();
    ComputeForces(*model_, xp, v0, time_s_, Parallel(), false, &ws);
    add_peak_muscles(xp, &ws.force);
    Matrix3X<double> fp(3, n);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) fp(k, i) = ValueOf(ws.force(k, i));
    ComputeForces(*model_, xm, v0, time_s_, Parallel(), false, &ws);
    add_peak_muscles(xm, &ws.force);
    Matrix3X<double> w(3, n);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k)
        w(k, i) = ws_.pinned[i] ? 0.0 : -(fp(k, i) - ValueOf(ws.force(k, i))) / (2 * eps) /
                                            ValueOf(model_->mass_kg[i]);
    lambda = w.norm();
    u = w;
  }
  if (!(lambda > 0.0)) return 0.0;
  return 2.0 / std::sqrt(lambda);
}

}  // namespace respira::sim
