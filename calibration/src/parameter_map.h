#pragma once
// Which sim::Model<T> fields each calibration parameter moves, and how
// (field = a + b p), found by building the model from the scene at several
// parameter values (calibration.h). Private to calibration.
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "respira/calibration/config.h"
#include "respira/sim/model.h"
#include "respira/sim/simulator.h"

namespace respira::calibration {

// Every scene number a fit may free lands in one of these T fields of the
// model. (A cast to Jet keeps them all: tests/calibration check each kind.)
// (kMembraneD stays last: the cast test counts the kinds up to it.)
enum class FieldKind {
  kMass,               // mass_kg[index]
  kDamping,            // damping_N_s_per_m[index]
  kShapeMemoryK,       // regions[index].memory.k_elasticity_N_per_m
  kContractionK,       // muscles[index].k_N_per_m
  kLinkK,              // links[index].k_N_per_m
  kActuatorK,          // actuators[index].k_N_per_m
  kRigidMass,          // rigid_bodies[index].mass_kg
  kRigidInertia,       // rigid_bodies[index].inertia_body_kg_m2(sub / 3, sub % 3)
  kGravity,            // gravity_m_per_s2(sub)
  kActivationPeriod,   // muscles[index].activation.periodic().period_s
  kActivationContraction,  // ... .contraction_s
  kActivationRelaxation,   // ... .relaxation_s
  kActivationStart,    // ... .start_s
  kActivationPeak,     // ... .peak
  kActivationEvent,    // muscles[index].activation.events().value(sub)
  kMaxContraction,     // muscles[index].fibres.max_contraction
  kContractedLength,   // muscles[index].fibres.contracted_length_m[sub] (moves with max_contraction)
  kLinkRestLength,     // links[index].rest_length_m
  kLocalForce,         // local_forces[index].force_N(sub)
  kLocalForceEvent,    // local_forces[index].factor.value(sub)
  kPressure,           // pressure_loads[index].pressure_Pa
  kPressureEvent,      // pressure_loads[index].factor.value(sub)
  kStiffeningStrain,   // regions[index].memory.stiffening_strain
  kMembraneEt,         // regions[index].membrane.youngs_modulus_times_thickness_N_per_m
  kMembraneNu,         // regions[index].membrane.poisson_ratio
  kLungCompliance,     // lungs[index].compliance_m3_per_Pa
  kLungResistance,     // lungs[index].resistance_Pa_s_per_m3
  kLungRelaxationVolume,  // lungs[index].relaxation_volume_m3 (moves with C_L under rest_pleural_pressure_Pa)
  kMembraneD,          // regions[index].membrane.bending_modulus_N_m
};

struct FieldRef {
  FieldKind kind = FieldKind::kMass;
  int index = 0;
  int sub = 0;
};

template <typename T>
T& Field(sim::Model<T>& m, const FieldRef& f) {
  switch (f.kind) {
    case FieldKind::kMass:
      return m.mass_kg[f.index];
    case FieldKind::kDamping:
      return m.damping_N_s_per_m[f.index];
    case FieldKind::kShapeMemoryK:
      return m.regions[f.index].memory.k_elasticity_N_per_m;
    case FieldKind::kStiffeningStrain:
      return m.regions[f.index].memory.stiffening_strain;
    case FieldKind::kContractionK:
      return m.muscles[f.index].k_N_per_m;
    case FieldKind::kLinkK:
      return m.links[f.index].k_N_per_m;
    case FieldKind::kActuatorK:
      return m.actuators[f.index].k_N_per_m;
    case FieldKind::kRigidMass:
      return m.rigid_bodies[f.index].mass_kg;
    case FieldKind::kRigidInertia:
      return m.rigid_bodies[f.index].inertia_body_kg_m2(f.sub / 3, f.sub % 3);
    case FieldKind::kActivationPeriod:
      return m.muscles[f.index].activation.periodic().period_s;
    case FieldKind::kActivationContraction:
      return m.muscles[f.index].activation.periodic().contraction_s;
    case FieldKind::kActivationRelaxation:
      return m.muscles[f.index].activation.periodic().relaxation_s;
    case FieldKind::kActivationStart:
      return m.muscles[f.index].activation.periodic().start_s;
    case FieldKind::kActivationPeak:
      return m.muscles[f.index].activation.periodic().peak;
    case FieldKind::kActivationEvent:
      return m.muscles[f.index].activation.events().value(f.sub);
    case FieldKind::kMaxContraction:
      return m.muscles[f.index].fibres.max_contraction;
    case FieldKind::kContractedLength:
      return m.muscles[f.index].fibres.contracted_length_m[f.sub];
    case FieldKind::kLinkRestLength:
      return m.links[f.index].rest_length_m;
    case FieldKind::kLocalForce:
      return m.local_forces[f.index].force_N(f.sub);
    case FieldKind::kLocalForceEvent:
      return m.local_forces[f.index].factor.value(f.sub);
    case FieldKind::kPressure:
      return m.pressure_loads[f.index].pressure_Pa;
    case FieldKind::kPressureEvent:
      return m.pressure_loads[f.index].factor.value(f.sub);
    case FieldKind::kLungCompliance:
      return m.lungs[f.index].compliance_m3_per_Pa;
    case FieldKind::kLungResistance:
      return m.lungs[f.index].resistance_Pa_s_per_m3;
    case FieldKind::kLungRelaxationVolume:
      return m.lungs[f.index].relaxation_volume_m3;
    case FieldKind::kGravity:
      break;
    case FieldKind::kMembraneEt:
      return m.regions[f.index].membrane.youngs_modulus_times_thickness_N_per_m;
    case FieldKind::kMembraneNu:
      return m.regions[f.index].membrane.poisson_ratio;
    case FieldKind::kMembraneD:
      return m.regions[f.index].membrane.bending_modulus_N_m;
  }
  return m.gravity_m_per_s2(f.sub);
}

// All fields of a model, in a fixed order.
std::vector<FieldRef> AllFields(const sim::Model<double>& m);
// "mass_kg of element 12", "k_N_per_m of link 'sternum_3'", ...
std::string FieldLabel(const sim::Model<double>& m, const FieldRef& f);

// The numbers of a model and its options that a fit cannot change (geometry,
// fibre rest lengths, event times, load directions on elements, LAF targets,
// constraints, settings), in groups named for messages.
std::vector<std::pair<std::string, std::vector<double>>> Fingerprint(const sim::Model<double>& m,
                                                                     const sim::SimulationOptions& o);

struct AffineEntry {
  FieldRef field;
  int parameter = 0;
  double a = 0.0, b = 0.0;  // field = a + b p
};

struct ParameterMap {
  std::vector<AffineEntry> entries;
  std::vector<std::vector<std::string>> labels;  // per parameter: what it moves (for reports)
};

template <typename T>
void ApplyParameters(const ParameterMap& map, const std::vector<T>& p, sim::Model<T>* m) {
  for (const AffineEntry& e : map.entries) Field(*m, e.field) = T(e.a) + T(e.b) * p[e.parameter];
}

// ---- transforms between the solver's u and the parameter p (config.h)
template <typename T>
T FromInternal(const ParameterSpec& s, const T& u) {
  using std::exp;
  switch (s.transform) {
    case Transform::kLog:
      return exp(u);
    case Transform::kLogit:
      return T(s.lower) + T(s.upper - s.lower) / (T(1) + exp(-u));
    case Transform::kIdentity:
      break;
  }
  return u;
}
inline double ToInternal(const ParameterSpec& s, double p) {
  switch (s.transform) {
    case Transform::kLog:
      return std::log(p);
    case Transform::kLogit:
      return std::log((p - s.lower) / (s.upper - p));
    case Transform::kIdentity:
      break;
  }
  return p;
}
// dp / du at u.
inline double InternalSlope(const ParameterSpec& s, double u) {
  switch (s.transform) {
    case Transform::kLog:
      return std::exp(u);
    case Transform::kLogit: {
      const double e = std::exp(-u);
      return (s.upper - s.lower) * e / ((1 + e) * (1 + e));
    }
    case Transform::kIdentity:
      break;
  }
  return 1.0;
}

}  // namespace respira::calibration
