#include "respira/sim/types.h"

namespace respira::sim {

const char* RegionKindToString(RegionKind k) {
  switch (k) {
    case RegionKind::kRigid: return "rigid";
    case RegionKind::kElastic: return "elastic";
    case RegionKind::kMuscular: return "muscular";
    case RegionKind::kLayer: return "layer";
  }
  return "unknown";
}

bool RegionKindFromString(const std::string& s, RegionKind* k) {
  for (RegionKind c : {RegionKind::kRigid, RegionKind::kElastic, RegionKind::kMuscular, RegionKind::kLayer})
    if (s == RegionKindToString(c)) {
      *k = c;
      return true;
    }
  return false;
}

const char* IntegratorTypeToString(IntegratorType t) {
  return t == IntegratorType::kSymplecticEuler ? "symplectic_euler" : "velocity_verlet";
}

bool IntegratorTypeFromString(const std::string& s, IntegratorType* t) {
  if (s == "symplectic_euler") {
    *t = IntegratorType::kSymplecticEuler;
    return true;
  }
  if (s == "velocity_verlet") {
    *t = IntegratorType::kVelocityVerlet;
    return true;
  }
  return false;
}

}  // namespace respira::sim
