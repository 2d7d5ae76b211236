// Uses the installed respira::sim: an incompressible icosphere pushed for a
// few steps keeps its volume; the icosphere's volume is close to the ball's.
#include <cmath>
#include <cstdio>

#include "respira/sim/builder.h"
#include "respira/sim/geometry.h"
#include "respira/sim/simulator.h"

int main() {
  using namespace respira::sim;
  Eigen::MatrixX3d V;
  MatrixX3i F;
  MakeIcosphere(2, 0.05, Eigen::Vector3d::Zero(), &V, &F);
  const double ball = 4.0 / 3.0 * M_PI * 0.05 * 0.05 * 0.05;
  const double volume = MeshVolume(V, F);
  if (!(volume < ball && volume > 0.95 * ball)) {
    std::printf("respira consumer: icosphere volume %g m^3, ball %g m^3\n", volume, ball);
    return 1;
  }
  ModelBuilder builder;
  RegionParameters p;
  p.mass_kg = 0.1;
  p.k_elasticity_N_per_m = 100.0;
  p.damping_N_s_per_m = 1e-3;
  p.require_closed = true;
  builder.AddRegion("ball", V, F, p);
  builder.AddCompartment("ball", {"ball"});
  builder.SetGravity(Eigen::Vector3d(0, 0, -9.81));
  Model<double> model = builder.Build();
  SimulationOptions options;
  options.time_step_s = 1e-4;
  options.duration_s = 1e-2;
  Simulator<double> simulator(&model, options);
  for (int i = 0; i < 100; ++i)
    if (!simulator.Step()) {
      std::printf("respira consumer: step %d failed\n", i);
      return 1;
    }
  const double after = MeshVolume(model.x.transpose(), F);
  if (!(std::abs(after - volume) <= 1e-9 * volume)) {
    std::printf("respira consumer: volume %g -> %g m^3\n", volume, after);
    return 1;
  }
  std::printf("respira consumer: ok (volume %.6g m^3 kept over 100 steps)\n", after);
  return 0;
}
