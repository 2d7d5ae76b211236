#include "parameter_map.h"

namespace respira::calibration {

std::vector<FieldRef> AllFields(const sim::Model<double>& m) {
  std::vector<FieldRef> f;
  for (int i = 0; i < m.num_elements(); ++i) f.push_back({FieldKind::kMass, i, 0});
  for (int i = 0; i < m.num_elements(); ++i) f.push_back({FieldKind::kDamping, i, 0});
  for (size_t i = 0; i < m.regions.size(); ++i) f.push_back({FieldKind::kShapeMemoryK, int(i), 0});
  for (size_t i = 0; i < m.regions.size(); ++i) f.push_back({FieldKind::kStiffeningStrain, int(i), 0});
  for (size_t i = 0; i < m.muscles.size(); ++i) f.push_back({FieldKind::kContractionK, int(i), 0});
  for (size_t i = 0; i < m.links.size(); ++i) f.push_back({FieldKind::kLinkK, int(i), 0});
  for (size_t i = 0; i < m.actuators.size(); ++i) f.push_back({FieldKind::kActuatorK, int(i), 0});
  for (size_t i = 0; i < m.rigid_bodies.size(); ++i) {
    f.push_back({FieldKind::kRigidMass, int(i), 0});
    for (int k = 0; k < 9; ++k) f.push_back({FieldKind::kRigidInertia, int(i), k});
  }
  for (int k = 0; k < 3; ++k) f.push_back({FieldKind::kGravity, 0, k});
  for (size_t i = 0; i < m.regions.size(); ++i) {
    if (m.regions[i].membrane.empty()) continue;
    for (FieldKind k : {FieldKind::kMembraneEt, FieldKind::kMembraneNu, FieldKind::kMembraneD})
      f.push_back({k, int(i), 0});
  }
  for (size_t i = 0; i < m.muscles.size(); ++i) {
    const sim::Activation& a = m.muscles[i].activation;
    if (a.kind() == sim::Activation::Kind::kPeriodic) {
      for (FieldKind k : {FieldKind::kActivationPeriod, FieldKind::kActivationContraction,
                          FieldKind::kActivationRelaxation, FieldKind::kActivationStart, FieldKind::kActivationPeak})
        f.push_back({k, int(i), 0});
    } else {
      for (size_t e = 0; e < a.events().events().size(); ++e) f.push_back({FieldKind::kActivationEvent, int(i), int(e)});
    }
    f.push_back({FieldKind::kMaxContraction, int(i), 0});
    for (size_t s = 0; s < m.muscles[i].fibres.size(); ++s) f.push_back({FieldKind::kContractedLength, int(i), int(s)});
  }
  for (size_t i = 0; i < m.links.size(); ++i) f.push_back({FieldKind::kLinkRestLength, int(i), 0});
  for (size_t i = 0; i < m.local_forces.size(); ++i) {
    for (int k = 0; k < 3; ++k) f.push_back({FieldKind::kLocalForce, int(i), k});
    for (size_t e = 0; e < m.local_forces[i].factor.events().size(); ++e)
      f.push_back({FieldKind::kLocalForceEvent, int(i), int(e)});
  }
  for (size_t i = 0; i < m.pressure_loads.size(); ++i) {
    f.push_back({FieldKind::kPressure, int(i), 0});
    for (size_t e = 0; e < m.pressure_loads[i].factor.events().size(); ++e)
      f.push_back({FieldKind::kPressureEvent, int(i), int(e)});
  }
  for (size_t i = 0; i < m.lungs.size(); ++i)
    for (FieldKind k : {FieldKind::kLungCompliance, FieldKind::kLungResistance, FieldKind::kLungRelaxationVolume})
      f.push_back({k, int(i), 0});
  return f;
}

std::string FieldLabel(const sim::Model<double>& m, const FieldRef& f) {
  const std::string i = std::to_string(f.index), sub = std::to_string(f.sub);
  auto muscle = [&](const std::string& what) { return what + " of muscle '" + m.muscles[f.index].region + "'"; };
  switch (f.kind) {
    case FieldKind::kMass:
      return "mass_kg of element " + i;
    case FieldKind::kDamping:
      return "damping_N_s_per_m of element " + i;
    case FieldKind::kShapeMemoryK:
      return "k_elasticity_N_per_m of region '" + m.regions[f.index].name + "'";
    case FieldKind::kStiffeningStrain:
      return "stiffening_strain of region '" + m.regions[f.index].name + "'";
    case FieldKind::kContractionK:
      return muscle("contraction k_N_per_m");
    case FieldKind::kLinkK:
      return "k_N_per_m of link '" + m.links[f.index].name + "'";
    case FieldKind::kActuatorK:
      return "k_N_per_m of LAF '" + m.actuators[f.index].name + "'";
    case FieldKind::kRigidMass:
      return "mass_kg of rigid body '" + m.rigid_bodies[f.index].name + "'";
    case FieldKind::kRigidInertia:
      return "inertia of rigid body '" + m.rigid_bodies[f.index].name + "'";
    case FieldKind::kGravity:
      return "gravity_m_per_s2";
    case FieldKind::kMembraneEt:
      return "membrane youngs_modulus_times_thickness_N_per_m of region '" + m.regions[f.index].name + "'";
    case FieldKind::kMembraneNu:
      return "membrane poisson_ratio of region '" + m.regions[f.index].name + "'";
    case FieldKind::kMembraneD:
      return "membrane bending_modulus_N_m of region '" + m.regions[f.index].name + "'";
    case FieldKind::kActivationPeriod:
      return muscle("activation period_s");
    case FieldKind::kActivationContraction:
      return muscle("activation contraction_s");
    case FieldKind::kActivationRelaxation:
      return muscle("activation relaxation_s");
    case FieldKind::kActivationStart:
      return muscle("activation start_s");
    case FieldKind::kActivationPeak:
      return muscle("activation peak");
    case FieldKind::kActivationEvent:
      return muscle("activation event " + sub);
    case FieldKind::kMaxContraction:
      return muscle("max_contraction");
    case FieldKind::kContractedLength:
      return muscle("contracted length of fibre segment " + sub);
    case FieldKind::kLinkRestLength:
      return "rest_length_m of link '" + m.links[f.index].name + "'";
    case FieldKind::kLocalForce:
      return "force_N of local force '" + m.local_forces[f.index].name + "'";
    case FieldKind::kLocalForceEvent:
      return "event " + sub + " of local force '" + m.local_forces[f.index].name + "'";
    case FieldKind::kPressure:
      return "pressure_Pa of pressure load '" + m.pressure_loads[f.index].name + "'";
    case FieldKind::kPressureEvent:
      return "event " + sub + " of pressure load '" + m.pressure_loads[f.index].name + "'";
    case FieldKind::kLungCompliance:
      return "compliance_m3_per_Pa of lung '" + m.lungs[f.index].name + "'";
    case FieldKind::kLungResistance:
      return "resistance_Pa_s_per_m3 of lung '" + m.lungs[f.index].name + "'";
    case FieldKind::kLungRelaxationVolume:
      return "relaxation_volume_m3 of lung '" + m.lungs[f.index].name + "'";
  }
  return "?";
}

namespace {
// The event times (the values are fields).
void AddTimes(std::vector<double>* v, const sim::PiecewiseLinear& f) {
  for (const sim::TimeEvent& e : f.events()) v->push_back(e.time_s);
}
// Times and values, for functions that are not parameters.
void Add(std::vector<double>* v, const sim::PiecewiseLinear& f) {
  for (const sim::TimeEvent& e : f.events()) {
    v->push_back(e.time_s);
    v->push_back(e.value);
  }
}
template <typename M>
void AddMatrix(std::vector<double>* v, const M& x) {
  for (Eigen::Index c = 0; c < x.cols(); ++c)
    for (Eigen::Index r = 0; r < x.rows(); ++r) v->push_back(sim::ValueOf(x(r, c)));
}
}  // namespace

std::vector<std::pair<std::string, std::vector<double>>> Fingerprint(const sim::Model<double>& m,
                                                                     const sim::SimulationOptions& o) {
  std::vector<std::pair<std::string, std::vector<double>>> g;
  auto group = [&](const std::string& name) -> std::vector<double>& {
    return g.emplace_back(name, std::vector<double>{}).second;
  };
  {
    auto& v = group("the simulation settings (time step, duration, ...), which are not model parameters");
    v = {o.time_step_s,
         o.duration_s,
         double(int(o.integrator)),
         double(o.monitor_every_n_steps),
         double(o.constraints.max_sweeps),
         double(o.guard.enabled),
         o.guard.max_fraction_of_edge};
  }
  {
    auto& v = group("the geometry (positions, shape-memory rest data, elements)");
    AddMatrix(&v, m.x);
    AddMatrix(&v, m.x_rest);
    AddMatrix(&v, m.v);
    for (uint8_t f : m.fixed) v.push_back(f);
    for (const auto& r : m.regions) {
      v.push_back(double(r.elements.size()));
      for (size_t k = 0; k < r.memory.alpha_m.size(); ++k)
        v.insert(v.end(), {r.memory.alpha_m[k], r.memory.beta_m[k], r.memory.gamma_m[k]});
      v.insert(v.end(), r.memory.ring_radius_m.begin(), r.memory.ring_radius_m.end());
      // Membrane rest data (the moduli are fields).
      v.insert(v.end(), r.membrane.rest_area_m2.begin(), r.membrane.rest_area_m2.end());
      v.insert(v.end(), r.membrane.hinge_rest_angle_rad.begin(), r.membrane.hinge_rest_angle_rad.end());
      v.insert(v.end(), r.membrane.hinge_weight.begin(), r.membrane.hinge_weight.end());
    }
    for (const auto& c : m.compartments) v.insert(v.end(), {c.target_volume_m3, c.tolerance_m3});
    for (const auto& l : m.layers) v.insert(v.end(), l.binding.offset_m.begin(), l.binding.offset_m.end());
    for (const auto& c : m.contacts) v.push_back(c.margin_m);
  }
  {
    auto& v = group("a lung's recoil curve or balanced pleural pressure");
    for (const auto& l : m.lungs) {
      v.insert(v.end(), l.curve_volume_m3.begin(), l.curve_volume_m3.end());
      v.insert(v.end(), l.curve_pressure_Pa.begin(), l.curve_pressure_Pa.end());
      v.push_back(l.balanced_pleural_pressure_Pa);
    }
  }
  {
    auto& v = group("a muscle's fibres or the kind or event times of its activation");
    for (const auto& mc : m.muscles) {
      v.insert(v.end(), mc.fibres.rest_length_m.begin(), mc.fibres.rest_length_m.end());
      v.push_back(double(int(mc.activation.kind())));
      AddTimes(&v, mc.activation.events());
    }
  }
  {
    auto& v = group("a link's attachment");
    for (const auto& l : m.links) v.insert(v.end(), {l.barycentric.x(), l.barycentric.y(), l.barycentric.z()});
  }
  {
    auto& v = group("a load's elements or event times, a LAF target or a constraint");
    for (const auto& f : m.local_forces) {
      v.push_back(double(f.elements.size()));
      AddTimes(&v, f.factor);
    }
    for (const auto& p : m.pressure_loads) AddTimes(&v, p.factor);
    for (const auto& a : m.actuators) AddMatrix(&v, a.target_point_m);
    for (const auto& d : m.imposed_displacements) {
      v.insert(v.end(), {d.displacement_m.x(), d.displacement_m.y(), d.displacement_m.z()});
      Add(&v, d.factor);
    }
    for (const auto& b : m.rigid_bodies) {
      AddMatrix(&v, b.centre_m);
      Add(&v, b.drive_angle_rad);
      Add(&v, b.drive_translation_factor);
      v.insert(v.end(), {b.drive_translation_m.x(), b.drive_translation_m.y(), b.drive_translation_m.z()});
    }
  }
  return g;
}

}  // namespace respira::calibration
