#pragma once
// Implementation of CastModel (model.h).
#include <stdexcept>

namespace respira::sim {

template <typename U>
Model<U> CastModel(const Model<double>& m) {
  Model<U> out;
  out.x = m.x.template cast<U>();
  out.v = m.v.template cast<U>();
  out.x_rest = m.x_rest;
  out.mass_kg.assign(m.mass_kg.begin(), m.mass_kg.end());
  out.damping_N_s_per_m.assign(m.damping_N_s_per_m.begin(), m.damping_N_s_per_m.end());
  out.fixed = m.fixed;
  for (const auto& r : m.regions) {
    Region<U> q;
    q.name = r.name;
    q.kind = r.kind;
    q.elements = r.elements;
    q.triangles = r.triangles;
    q.closed = r.closed;
    q.memory.k_elasticity_N_per_m = U(r.memory.k_elasticity_N_per_m);
    q.memory.ring_offset = r.memory.ring_offset;
    q.memory.ring = r.memory.ring;
    q.memory.ring_closed = r.memory.ring_closed;
    q.memory.alpha_m.assign(r.memory.alpha_m.begin(), r.memory.alpha_m.end());
    q.memory.beta_m.assign(r.memory.beta_m.begin(), r.memory.beta_m.end());
    q.memory.gamma_m.assign(r.memory.gamma_m.begin(), r.memory.gamma_m.end());
    q.memory.in_offset = r.memory.in_offset;
    q.memory.in_slot = r.memory.in_slot;
    out.regions.push_back(std::move(q));
  }
  for (const auto& c : m.compartments) {
    Compartment<U> q;
    q.name = c.name;
    q.triangles = c.triangles;
    q.target_volume_m3 = U(c.target_volume_m3);
    q.tolerance_m3 = c.tolerance_m3;
    q.vertices = c.vertices;
    q.corner_offset = c.corner_offset;
    q.corner = c.corner;
    out.compartments.push_back(std::move(q));
  }
  out.gravity_m_per_s2 = m.gravity_m_per_s2.template cast<U>();
  out.local_forces = m.local_forces;
  out.pressure_loads = m.pressure_loads;
  for (const auto& a : m.actuators) {
    LinearActuator<U> q;
    q.name = a.name;
    q.element = a.element;
    q.k_N_per_m = U(a.k_N_per_m);
    q.target_kind = a.target_kind;
    q.target_point_m = a.target_point_m.template cast<U>();
    q.target_element = a.target_element;
    // A function target written for double cannot be carried over.
    if (a.target_kind == LinearActuator<double>::TargetKind::kFunction)
      throw std::invalid_argument("CastModel: actuator '" + a.name +
                                  "' has a function target, which cannot change scalar type");
    out.actuators.push_back(std::move(q));
  }
  out.imposed_displacements = m.imposed_displacements;
  out.tracked = m.tracked;
  return out;
}

}  // namespace respira::sim
