#pragma once
// Implementation of CastModel (model.h).
#include <stdexcept>

namespace respira::sim {

namespace internal {
template <typename U>
std::vector<U> CastVector(const std::vector<double>& v) {
  std::vector<U> out;
  out.reserve(v.size());
  for (double x : v) out.push_back(U(x));
  return out;
}
}  // namespace internal

template <typename U>
Model<U> CastModel(const Model<double>& m) {
  Model<U> out;
  out.x = m.x.template cast<U>();
  out.v = m.v.template cast<U>();
  out.x_rest = m.x_rest;
  out.mass_kg = internal::CastVector<U>(m.mass_kg);
  out.damping_N_s_per_m = internal::CastVector<U>(m.damping_N_s_per_m);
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
    q.memory.alpha_m = internal::CastVector<U>(r.memory.alpha_m);
    q.memory.beta_m = internal::CastVector<U>(r.memory.beta_m);
    q.memory.gamma_m = internal::CastVector<U>(r.memory.gamma_m);
    q.memory.stiffening_strain = U(r.memory.stiffening_strain);
    q.memory.ring_radius_m = r.memory.ring_radius_m;
    q.memory.in_offset = r.memory.in_offset;
    q.memory.in_slot = r.memory.in_slot;
    q.membrane.youngs_modulus_times_thickness_N_per_m = U(r.membrane.youngs_modulus_times_thickness_N_per_m);
    q.membrane.poisson_ratio = U(r.membrane.poisson_ratio);
    q.membrane.bending_modulus_N_m = U(r.membrane.bending_modulus_N_m);
    q.membrane.rest_inverse = r.membrane.rest_inverse;
    q.membrane.rest_area_m2 = r.membrane.rest_area_m2;
    q.membrane.hinge = r.membrane.hinge;
    q.membrane.hinge_rest_angle_rad = r.membrane.hinge_rest_angle_rad;
    q.membrane.hinge_weight = r.membrane.hinge_weight;
    out.regions.push_back(std::move(q));
  }
  for (const auto& c : m.compartments) {
    Compartment<U> q;
    q.name = c.name;
    q.triangles = c.triangles;
    q.target_volume_m3 = U(c.target_volume_m3);
    q.tolerance_m3 = c.tolerance_m3;
    q.contents_density_kg_per_m3 = U(c.contents_density_kg_per_m3);
    q.vertices = c.vertices;
    q.corner_offset = c.corner_offset;
    q.corner = c.corner;
    out.compartments.push_back(std::move(q));
  }
  out.gravity_m_per_s2 = m.gravity_m_per_s2.template cast<U>();
  for (const auto& f : m.local_forces)
    out.local_forces.push_back({f.name, f.elements, Vec3<U>(f.force_N.template cast<U>()), f.factor.template Cast<U>()});
  for (const auto& p : m.pressure_loads)
    out.pressure_loads.push_back({p.name, p.triangles, U(p.pressure_Pa), p.factor.template Cast<U>()});
  for (const auto& a : m.actuators) {
    LinearActuator<U> q;
    q.name = a.name;
    q.element = a.element;
    q.k_N_per_m = U(a.k_N_per_m);
    q.target_kind = static_cast<typename LinearActuator<U>::TargetKind>(a.target_kind);
    q.target_point_m = a.target_point_m.template cast<U>();
    q.target_element = a.target_element;
    // A function target written for double cannot be carried over.
    if (a.target_kind == LinearActuator<double>::TargetKind::kFunction)
      throw std::invalid_argument("CastModel: actuator '" + a.name +
                                  "' has a function target, which cannot change scalar type");
    out.actuators.push_back(std::move(q));
  }
  for (const auto& l : m.links) {
    ElasticLink<U> q;
    q.name = l.name;
    q.element = l.element;
    q.corners = l.corners;
    q.barycentric = l.barycentric;
    q.k_N_per_m = U(l.k_N_per_m);
    q.rest_length_m = U(l.rest_length_m);
    out.links.push_back(q);
  }
  for (const auto& b : m.rigid_bodies) {
    RigidBody<U> q;
    q.name = b.name;
    q.region = b.region;
    q.motion = b.motion;
    q.mass_kg = U(b.mass_kg);
    q.inertia_body_kg_m2 = b.inertia_body_kg_m2.template cast<U>();
    q.centre_m = b.centre_m.template cast<U>();
    q.orientation = b.orientation.template cast<U>();
    q.velocity_m_per_s = b.velocity_m_per_s.template cast<U>();
    q.angular_velocity_rad_per_s = b.angular_velocity_rad_per_s.template cast<U>();
    q.elements = b.elements;
    q.offsets_body_m = b.offsets_body_m;
    q.rest_centre_m = b.rest_centre_m;
    q.drive_axis = b.drive_axis;
    q.drive_pivot_m = b.drive_pivot_m;
    q.drive_angle_rad = b.drive_angle_rad;
    q.drive_translation_m = b.drive_translation_m;
    q.drive_translation_factor = b.drive_translation_factor;
    out.rigid_bodies.push_back(std::move(q));
  }
  out.joints = m.joints;
  for (const auto& l : m.layers) out.layers.push_back({l.region, l.nodes, l.binding});
  for (const auto& l : m.lungs) {
    LungMechanics<U> q;
    q.name = l.name;
    q.region = l.region;
    q.layer = l.layer;
    q.nodes = l.nodes;
    q.faces = l.faces;
    q.compliance_m3_per_Pa = U(l.compliance_m3_per_Pa);
    q.resistance_Pa_s_per_m3 = U(l.resistance_Pa_s_per_m3);
    q.relaxation_volume_m3 = U(l.relaxation_volume_m3);
    q.curve_volume_m3 = l.curve_volume_m3;
    q.curve_pressure_Pa = l.curve_pressure_Pa;
    q.abdominal_compartment = l.abdominal_compartment;
    q.balanced_pleural_pressure_Pa = l.balanced_pleural_pressure_Pa;
    out.lungs.push_back(std::move(q));
  }
  for (const auto& c : m.contacts) out.contacts.push_back({c.name, c.elements, c.surface, c.margin_m});
  out.planes = m.planes;
  for (const auto& mc : m.muscles) out.muscles.push_back(CastMuscleContraction<U>(mc));
  out.imposed_displacements = m.imposed_displacements;
  out.tracked = m.tracked;
  return out;
}

}  // namespace respira::sim
