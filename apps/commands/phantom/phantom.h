#pragma once
// respira phantom <model> --out DIR: writes a ready-to-run scene
// (DIR/scene.json and its meshes) for tests, benchmarks and demos.
//
// One file per phantom in this folder. Adding a phantom = one function
// `void AddXxxPhantom(CLI::App& phantom, CommandRunner& run)` that adds its
// sub-command and options (declared below), plus one line in kPhantoms
// (phantom.cpp). The helpers here validate a scene by loading it back the way
// `respira simulate` will, and choose a time step from the simulator's
// critical time step estimate.
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "commands/commands.h"
#include "respira/sim/geometry.h"

namespace respira::apps::phantom {

using Json = nlohmann::json;

// The largest "nice" number (1, 2 or 5 times a power of ten) <= x.
double NiceFloor(double x);

// A time step (s) with a safety factor of at least 2 on the explicit limit of
// the scene at rest (sim::Simulator::EstimateCriticalTimeStep), rounded down
// to a nice number so that the scene file reads well. `dir` is where the
// scene's meshes are.
double StableTimeStep(const Json& scene, const std::string& dir);

// Sets the time step (StableTimeStep if time_step_s <= 0), the sampling
// intervals (about 500 monitor rows and 50 frames), validates the scene by
// loading it the way `respira simulate` will (throws if anything is wrong),
// and writes DIR/scene.json atomically.
void WritePhantomScene(Json scene, const std::string& dir, double time_step_s);

// Gravity (m/s^2, RAS) of a posture: "supine" (lying on the back: -y,
// posterior), "upright" (-z) or "none" (zero). Throws data_io::IoError
// naming --posture otherwise.
Eigen::Vector3d GravityForPosture(const std::string& posture);

// "10, 42, 162, ...": the node counts of icospheres, for error messages.
std::string ValidIcosphereNodes();

// Writes V (#Vx3, metres), F as DIR/name.ply and returns the scene's mesh
// object {"file": "name.ply", "units": "m"}.
Json WriteMeshPly(const std::string& dir, const std::string& name, const Eigen::MatrixX3d& V,
                  const sim::MatrixX3i& F);

// Meshes with make(edge_m), which builds a surface for a requested edge
// length (m) and returns its mean edge (m), so that the mean edge is at most
// target_m: tries target_m, then shrinks the request by the measured excess
// (up to 4 times). Returns the last request; the mesh is the last one built.
template <typename Make>
double MeshWithMeanEdgeAtMost(double target_m, Make make) {
  double request = target_m;
  for (int attempt = 0; attempt < 4; ++attempt) {
    const double mean = make(request);
    if (mean <= target_m) return request;
    request *= 0.995 * target_m / mean;
  }
  make(request);
  return request;
}

// The phantoms, one file each.
void AddSpherePhantom(CLI::App& phantom, CommandRunner& run);         // sphere.cpp
void AddRbcPhantom(CLI::App& phantom, CommandRunner& run);            // rbc.cpp
void AddTrunkPhantom(CLI::App& phantom, CommandRunner& run);          // trunk.cpp
void AddComplexObjectPhantom(CLI::App& phantom, CommandRunner& run);  // complex_object.cpp
void AddBicepsPhantom(CLI::App& phantom, CommandRunner& run);         // biceps.cpp

}  // namespace respira::apps::phantom
