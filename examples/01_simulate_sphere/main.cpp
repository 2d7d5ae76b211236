// Example 1: build an elastic, incompressible sphere with the library API,
// push it, and print its volume and pressure as it runs.
//   build/examples/example_01_simulate_sphere
#include <cstdio>

#include "respira/sim/builder.h"
#include "respira/sim/geometry.h"
#include "respira/sim/simulator.h"

int main() {
  using namespace respira::sim;
  // A 642-node icosphere of radius 5 cm (metres, SI everywhere).
  Eigen::MatrixX3d V;
  MatrixX3i F;
  MakeIcosphere(3, 0.05, Eigen::Vector3d::Zero(), &V, &F);

  ModelBuilder builder;
  RegionParameters p;
  p.mass_kg = 0.1;
  p.k_elasticity_N_per_m = 1000.0;  // shape-memory LAF stiffness
  p.damping_N_s_per_m = 2e-3;       // viscous medium, per element
  p.require_closed = true;
  builder.AddRegion("sphere", V, F, p);
  builder.AddCompartment("sphere", {"sphere"});  // keep its volume
  Model<double> model = builder.Build();

  // Push the north cap down for 0.2 s, then release.
  LocalForce push;
  push.name = "push";
  for (Index e = 0; e < model.num_elements(); ++e)
    if (model.x(2, e) > 0.045) push.elements.push_back(e);
  push.force_N = Eigen::Vector3d(0, 0, -0.01);
  push.factor = PiecewiseLinear({{0.0, 0.0}, {0.1, 1.0}, {0.2, 1.0}, {0.3, 0.0}});
  model.local_forces.push_back(push);

  SimulationOptions options;
  options.time_step_s = 2e-4;
  options.duration_s = 0.5;
  options.monitor_every_n_steps = 250;
  Simulator<double> simulator(&model, options);
  const SimulationSummary summary = simulator.Run([](const Simulator<double>& s) {
    std::printf("t = %.3f s  volume = %.9e m^3  pressure = %8.3f Pa\n", s.time_s(),
                ValueOf(s.CompartmentVolume(0)), ValueOf(s.CompartmentPressures()[0]));
    return true;
  });
  std::printf("%s\n", summary.FullReport().c_str());
  return summary.IsSolutionUsable() ? 0 : 1;
}
