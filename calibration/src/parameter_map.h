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
enum class FieldKind {
  kMass,          // mass_kg[index]
  kDamping,       // damping_N_s_per_m[index]
  kShapeMemoryK,  // regions[index].memory.k_elasticity_N_per_m
  kContractionK,  // muscles[index].k_N_per_m
  kLinkK,         // links[index].k_N_per_m
  kActuatorK,     // actuators[index].k_N_per_m
  kRigidMass,     // rigid_bodies[index].mass_kg
  kRigidInertia,  // rigid_bodies[index].inertia_body_kg_m2(sub / 3, sub % 3)
  kGravity,       // gravity_m_per_s2(sub)
  kLungCompliance,       // lungs[index].compliance_m3_per_Pa
  kLungResistance,       // lungs[index].resistance_Pa_s_per_m3
  kLungRelaxationVolume, // lungs[index].relaxation_volume_m3 (moves with C_L under rest_pleural_pressure_Pa)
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
    case FieldKind::kLungCompliance:
      return m.lungs[f.index].compliance_m3_per_Pa;
    case FieldKind::kLungResistance:
      return m.lungs[f.index].resistance_Pa_s_per_m3;
    case FieldKind::kLungRelaxationVolume:
      return m.lungs[f.index].relaxation_volume_m3;
    case FieldKind::kGravity:
      break;
  }
  return m.gravity_m_per_s2(f.sub);
}

// All fields of a model, in a fixed order.
std::vector<FieldRef> AllFields(const sim::Model<double>& m);
// "mass_kg of element 12", "k_N_per_m of link 'sternum_3'", ...
std::string FieldLabel(const sim::Model<double>& m, const FieldRef& f);

// The numbers of a model and its options that a fit cannot change (geometry,
// rest lengths, activation timing, loads, settings), in groups named for
// messages.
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
