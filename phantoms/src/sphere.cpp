// The sphere phantom: see sphere.h.
#include "respira/phantoms/sphere.h"

#include <cmath>

#include "respira/sim/geometry.h"
#include "scene_json.h"

namespace respira::phantoms {

using namespace internal;

bool SphereOptions::IsValid(std::string* error) const {
  return NoOptionError(
      [&] {
        Require(sim::IcosphereSubdivisionsForNodes(nodes) >= 0, "nodes",
                "an icosphere has 10 * 4^k + 2 nodes; " + std::to_string(nodes) +
                    " is not one of them (valid: " + ValidIcosphereNodes() + ", ...)");
        Require(radius_m > 0 && std::isfinite(radius_m), "radius_m", "must be positive and finite");
        Require(mass_kg > 0 && std::isfinite(mass_kg), "mass_kg", "must be positive and finite");
        Require(k_elasticity_N_per_m >= 0 && std::isfinite(k_elasticity_N_per_m), "k_elasticity_N_per_m",
                "must be >= 0 and finite");
        Require(damping_time_s > 0 && std::isfinite(damping_time_s), "damping_time_s",
                "must be positive and finite");
        Require(std::isfinite(push_N), "push_N", "must be finite");
        Require(duration_s >= 0 && std::isfinite(duration_s), "duration_s", "must be >= 0 and finite");
        Require(time_step_s >= 0 && std::isfinite(time_step_s), "time_step_s", "must be >= 0 (0: automatic)");
      },
      error);
}

PhantomScene MakeSpherePhantom(const SphereOptions& a) {
  ThrowIfInvalid(a);
  SceneAssembler scene(a.progress);
  scene.Progress(0.0, "meshing");
  Eigen::MatrixX3d V;
  sim::MatrixX3i F;
  sim::MakeIcosphere(sim::IcosphereSubdivisionsForNodes(a.nodes), a.radius_m, Eigen::Vector3d::Zero(), &V,
                     &F);
  const Json mesh = scene.Mesh("sphere", V, F);
  scene.Progress(0.3, "building the scene");

  const double R = a.radius_m;
  const double push_N = a.push_N != 0.0 ? a.push_N : 0.2 * 642.0 / a.nodes;
  const double damping = a.mass_kg / a.nodes / a.damping_time_s;
  Json push =
      O{{"type", "local_force"},
        {"name", "push"},
        {"elements", WithinSphere("sphere", Eigen::Vector3d(R, 0, 0), 0.35 * R)},
        {"total_force_N", Vec3(-push_N, 0.0, 0.0)},
        {"events", Json::array({Json::array({0.0, 0.0}), Json::array({0.1, 0.0}), Json::array({0.3, 1.0}),
                                Json::array({0.6, 1.0}), Json::array({0.8, 0.0})})}};
  Json s =
      SceneHeader("respira phantom sphere: elastic incompressible icosphere of " + std::to_string(a.nodes) +
                      " nodes falling under gravity in a viscous medium, pushed sideways on a patch",
                  a.duration_s, Eigen::Vector3d(0, 0, -9.81), false);
  s["regions"] =
      Json::array({ElasticRegion("sphere", mesh, a.mass_kg, a.k_elasticity_N_per_m, damping, true)});
  s["compartments"] = Json::array({Compartment("sphere", {"sphere"})});
  s["loads"] = Json::array({push});
  s["monitors"] = O{{"track", Json::array({TrackNearest("pushed", "sphere", Eigen::Vector3d(R, 0, 0)),
                                           TrackNearest("top", "sphere", Eigen::Vector3d(0, 0, R))})}};
  return scene.Finish(
      s, a.time_step_s,
      "sphere.ply: " + std::to_string(a.nodes) + " nodes, " + std::to_string(F.rows()) + " triangles, in m");
}

PhantomScene WriteSpherePhantom(const SphereOptions& options, const std::string& dir) {
  PhantomScene scene = MakeSpherePhantom(options);
  WritePhantomScene(scene, dir);
  return scene;
}

}  // namespace respira::phantoms
