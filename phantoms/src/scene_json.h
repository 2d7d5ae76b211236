#pragma once
// Private to the phantoms: typed calls that build the scene JSON (one place
// for the spelling of each scene item, docs/SCENE_FORMAT.md), and
// SceneAssembler, which collects the meshes, chooses the time step and
// validates the scene the way `respira simulate` loads it.
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "respira/phantoms/phantom.h"
#include "respira/sim/geometry.h"

namespace respira::phantoms::internal {

using Json = nlohmann::json;
// Objects are spelled O{...} and arrays Json::array(...): braced
// initialisers alone are ambiguous for one-element arrays.
using O = Json::object_t;

Json Vec3(const Eigen::Vector3d& v);
Json Vec3(double x, double y, double z);

// The largest "nice" number (1, 2 or 5 times a power of ten) <= x.
double NiceFloor(double x);

// Throws OptionError(option, problem) unless ok.
void Require(bool ok, const char* option, const std::string& problem);

// The body of an options struct's IsValid: runs check() (a sequence of
// Require calls) and turns its OptionError into *error.
template <typename Check>
bool NoOptionError(Check check, std::string* error) {
  try {
    check();
  } catch (const OptionError& e) {
    if (error) *error = e.what();
    return false;
  }
  return true;
}

// Throws the OptionError that options.IsValid reports, if any.
template <typename Options>
void ThrowIfInvalid(const Options& options) {
  std::string error;
  if (options.IsValid(&error)) return;
  const size_t colon = error.find(": ");
  throw OptionError(error.substr(0, colon), colon == std::string::npos ? error : error.substr(colon + 2));
}

// ---- scene items (keys as in docs/SCENE_FORMAT.md)

// The scene's header: format, version, description, simulation (a
// placeholder time step, replaced by SceneAssembler::Finish), gravity.
Json SceneHeader(const std::string& description, double duration_s, const Eigen::Vector3d& gravity_m_per_s2,
                 bool stability_guard);

struct PeriodicActivation {
  double period_s = 1, contraction_s = 0.5, relaxation_s = 0.5, start_s = 0, peak = 1;
};
Json Activation(const PeriodicActivation& a);

// A rigid region; damping_N_s_per_m < 0: none given. closed: states
// "closed": true (checked by the loader).
Json RigidRegion(const std::string& name, const Json& mesh, double mass_kg, bool fixed,
                 double damping_N_s_per_m = -1, bool closed = false);
// An elastic region (shape memory k per node).
Json ElasticRegion(const std::string& name, const Json& mesh, double mass_kg, double k_elasticity_N_per_m,
                   double damping_N_s_per_m, bool closed = false);
// A layer following `follows`; offset_m < 0: each node at its rest distance.
Json LayerRegion(const std::string& name, const Json& mesh, const std::vector<std::string>& follows,
                 double offset_m = -1);
// A muscular region contracting along fibres given by `fibres` (either
// {"direction": [...]} or {"rims": {"a": [...], "b": [...]}}).
Json MuscularRegion(const std::string& name, const Json& mesh, double mass_kg, double k_elasticity_N_per_m,
                    double damping_N_s_per_m, bool closed, const Json& fibres, double k_N_per_m,
                    double min_abs_cos, double max_contraction, const PeriodicActivation& activation);
Json FibreDirection(const Eigen::Vector3d& direction);
Json FibreRims(const std::vector<int>& rim_a, const std::vector<int>& rim_b);

// An incompressible compartment of whole regions.
Json Compartment(const std::string& name, const std::vector<std::string>& regions);
// Element selections.
Json Vertices(const std::string& region, const std::vector<int>& vertices);
Json WithinSphere(const std::string& region, const Eigen::Vector3d& centre_m, double radius_m);
Json BelowZ(const std::string& region, double z_m);
Json FixedConstraint(const std::string& name, const Json& elements);
// An elastic link from a vertex of region_a to region_b (its nearest point);
// rest_length_m < 0: the distance at rest.
Json Link(const std::string& name, const std::string& region_a, int vertex_a, const std::string& region_b,
          double k_N_per_m, double rest_length_m = -1);
Json HingeJoint(const std::string& name, const std::string& region_a, const std::string& region_b,
                const Eigen::Vector3d& anchor_m, const Eigen::Vector3d& axis);
Json TrackVertex(const std::string& name, const std::string& region, int vertex);
Json TrackNearest(const std::string& name, const std::string& region, const Eigen::Vector3d& point_m);

// Collects the meshes of a phantom and turns its scene JSON into a
// PhantomScene.
class SceneAssembler {
 public:
  explicit SceneAssembler(ProgressCallback progress) : progress_(std::move(progress)) {}

  // Keeps (V, F) (metres) as name.ply, rounded to float32 as the file
  // stores it, and returns the scene's mesh object {"file", "units": "m"}.
  Json Mesh(const std::string& name, const Eigen::MatrixX3d& V, const sim::MatrixX3i& F);
  const Eigen::MatrixX3d& V(const std::string& name) const;

  // The scene with every mesh file replaced by its inline vertices and
  // triangles, parsed as `respira simulate` would (throws data_io::IoError).
  data_io::Scene Parse(const Json& scene) const;
  // A time step with a safety factor of at least 2 on the explicit limit of
  // the scene at rest (sim::Simulator::EstimateCriticalTimeStep), rounded
  // down to a nice number so that the scene file reads well.
  double StableTimeStep(const Json& scene) const;

  // Sets the time step (StableTimeStep if time_step_s <= 0), the sampling
  // intervals (about 500 monitor rows and 50 frames), validates the scene by
  // loading it and returns it with its meshes. If StableTimeStep already
  // loaded the scene (which differs from the final one only in its
  // description, time step and sampling), it is not loaded again: loading is
  // most of the time of a large phantom (a 655k-node sphere: ~10 s each).
  PhantomScene Finish(Json scene, double time_step_s, std::string summary);

  void Progress(double fraction, const std::string& stage) const {
    if (progress_) progress_(fraction, stage);
  }

 private:
  ProgressCallback progress_;
  std::vector<PhantomMesh> meshes_;
  mutable bool loaded_ = false;  // StableTimeStep loaded the scene
};

// Inline form of a scene (every region mesh file replaced by the mesh).
std::string InlineSceneText(const Json& scene, const std::vector<PhantomMesh>& meshes);

}  // namespace respira::phantoms::internal
