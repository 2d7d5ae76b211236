#pragma once
// The benchmark sphere of issue 2 (the one model several benchmarks time, so
// that their figures compare): an icosphere of radius 50 mm, 0.1 kg, shape
// memory k = 100 N/m, light damping, one incompressible compartment, gravity.
#include <Eigen/Core>

#include "respira/sim/builder.h"
#include "respira/sim/geometry.h"

namespace respira::bench {

inline sim::Model<double> BenchSphere(int subdivisions) {
  Eigen::MatrixX3d V;
  sim::MatrixX3i F;
  sim::MakeIcosphere(subdivisions, 0.05, Eigen::Vector3d::Zero(), &V, &F);
  sim::ModelBuilder b;
  sim::RegionParameters p;
  p.mass_kg = 0.1;
  p.k_elasticity_N_per_m = 100.0;
  p.damping_N_s_per_m = 1e-4;
  p.require_closed = true;
  b.AddRegion("sphere", V, F, p);
  b.AddCompartment("sphere", {"sphere"});
  b.SetGravity({0, 0, -9.81});
  return b.Build();
}

}  // namespace respira::bench
