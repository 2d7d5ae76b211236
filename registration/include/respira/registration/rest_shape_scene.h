#pragma once
// The rest-shape scene (issue 12 item 1): a scene whose meshes are an
// observed, loaded geometry (imaging: the body on a table under gravity) ->
// the scene of its unloaded rest shape, whose equilibrium under the same
// loads is the observation (sim::SolveRestShape, sim/.../rest_shape.h).
//
//   RestShapeSceneOptions o;
//   o.gravity_m_per_s2 = {0, -9.81, 0};  o.table = true;   // supine
//   RestShapeSceneReport r = WriteRestShapeScene("subject/scene.json", o, "out/rest", "out/.work");
//   // out/rest/scene.json + <region>.ply: `respira simulate` holds it still (within the tolerance)
//
// The loads of the observation are written into the rest-shape scene: the
// gravity, and with `table` a frictionless plane obstacle (contact.h) behind
// the body: its normal is -g / |g|, through the lowest point along g of the
// elastic and muscular regions, one contact per such region (named
// "table_<region>"; existing plane contacts are kept as they are).
// Every iterate's scene is written by WriteSubjectScene (subject_scene.h)
// with the identity transform, so that every rest-dependent quantity (shape
// memory, membrane rest data, default link rest lengths, layer offsets,
// compartment target volumes, rigid mass properties, joint anchors) is
// re-derived by the scene loader from the iterate, exactly as for a subject.
// Explicit LAF targets and explicit link rest lengths are kept as given.
//
// Errors: a scene that does not load, or an equilibrium that fails, throws
// data_io::IoError naming the scene.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "respira/sim/rest_shape.h"

namespace respira::registration {

struct RestShapeSceneOptions {
  Eigen::Vector3d gravity_m_per_s2 = Eigen::Vector3d(0, -9.81, 0);
  bool table = false;  // a table plane behind the body (supine)
  // tolerance_m, max_iterations, the equilibrium's damping and tolerances;
  // equilibrium.simulation is the scene's, with `threads`.
  sim::RestShapeOptions rest;
  int threads = 1;
};

struct RestShapeSceneReport {
  sim::RestShapeSummary summary;
  std::string scene_path;               // DIR/scene.json
  std::vector<std::string> mesh_paths;  // one per region
  std::vector<std::string> problems;    // of the written scene (SubjectSceneReport::problems)
};

// Writes DIR/scene.json and its meshes (the rest shape) and
// DIR/rest_shape.json (the summary: iterations, residual per iteration in mm,
// converged). work_dir: scratch space for the iterates' scenes (created,
// removed at the end).
RestShapeSceneReport WriteRestShapeScene(const std::string& scene_path, const RestShapeSceneOptions& options,
                                         const std::string& out_dir, const std::string& work_dir);

}  // namespace respira::registration
