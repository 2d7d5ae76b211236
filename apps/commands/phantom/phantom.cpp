// The shared helpers of the phantoms and the registry of `respira phantom`.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "commands/phantom/phantom.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/scene.h"
#include "respira/sim/simulator.h"

namespace respira::apps {

namespace phantom {

// The largest "nice" number (1, 2 or 5 times a power of ten) <= x.
double NiceFloor(double x) {
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * p <= x * (1 + 1e-12)) return m * p;
  return p;
}

// A time step with a safety factor of at least 2 on the explicit limit of the
// scene at rest (sim::Simulator::EstimateCriticalTimeStep), rounded down to a
// nice number so that the scene file reads well.
double StableTimeStep(const Json& scene, const std::string& dir) {
  data_io::Scene s = data_io::ParseScene(scene.dump(), dir + "/scene.json", dir);
  sim::Simulator<double> simulator(&s.model, s.options);
  const double critical = simulator.EstimateCriticalTimeStep();
  if (!(critical > 0)) throw std::runtime_error("phantom: could not estimate the critical time step");
  return NiceFloor(0.5 * critical);
}

// Sets the time step (if not given), the sampling intervals (about 500
// monitor rows and 50 frames), validates the scene by loading it the way
// `respira simulate` will, and writes DIR/scene.json atomically.
void WritePhantomScene(Json scene, const std::string& dir, double time_step_s) {
  if (!(time_step_s > 0)) time_step_s = StableTimeStep(scene, dir);
  Json& sim = scene["simulation"];
  sim["time_step_s"] = time_step_s;
  const double steps = std::round(sim["duration_s"].get<double>() / time_step_s);
  sim["monitor_every_n_steps"] = std::max(1, static_cast<int>(std::round(steps / 500)));
  sim["frame_every_n_steps"] = std::max(1, static_cast<int>(std::round(steps / 50)));
  const std::string text = scene.dump(2) + "\n";
  data_io::ParseScene(text, dir + "/scene.json", dir);  // throws if anything is wrong
  data_io::WriteFileAtomically(dir + "/scene.json", text);
  std::printf("wrote %s/scene.json (time step %g s, %g steps)\n", dir.c_str(), time_step_s, steps);
  std::printf("run it with: respira simulate %s/scene.json --out %s/run\n", dir.c_str(), dir.c_str());
}

Eigen::Vector3d GravityForPosture(const std::string& posture) {
  if (posture == "supine") return Eigen::Vector3d(0, -9.81, 0);
  if (posture == "upright") return Eigen::Vector3d(0, 0, -9.81);
  if (posture == "none") return Eigen::Vector3d::Zero();
  throw data_io::IoError("--posture", "", "expected supine, upright or none, got '" + posture + "'");
}

std::string ValidIcosphereNodes() {
  std::string s;
  for (int level = 0; level <= 8; ++level) s += (s.empty() ? "" : ", ") + std::to_string(10 * (1 << (2 * level)) + 2);
  return s;
}

Json WriteMeshPly(const std::string& dir, const std::string& name, const Eigen::MatrixX3d& V,
                    const sim::MatrixX3i& F) {
  data_io::Mesh mesh;
  mesh.V = V;
  mesh.F = F;
  mesh.unit = data_io::LengthUnit::kMetre;
  data_io::WriteMesh(dir + "/" + name + ".ply", mesh);
  return Json::object_t{{"file", name + ".ply"}, {"units", "m"}};
}

}  // namespace phantom

namespace {

using PhantomRegistrar = void (*)(CLI::App& phantom, CommandRunner& run);
constexpr PhantomRegistrar kPhantoms[] = {
    phantom::AddSpherePhantom,         phantom::AddRbcPhantom,    phantom::AddTrunkPhantom,
    phantom::AddComplexObjectPhantom,  phantom::AddBicepsPhantom,
};

}  // namespace

void AddPhantomCommand(CLI::App& app, CommandRunner& run) {
  auto* cmd = app.add_subcommand(
      "phantom", "Write a synthetic scene (scene.json + meshes) for tests and demos: sphere, rbc, trunk, "
                 "complex-object, biceps");
  cmd->require_subcommand(1);
  for (PhantomRegistrar add : kPhantoms) add(*cmd, run);
}

}  // namespace respira::apps
