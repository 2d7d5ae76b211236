#pragma once
// JSON scene files -> a ready-to-run simulation (sim::Model + options).
//
// The format is documented in docs/SCENE_FORMAT.md. In short:
//   {
//     "format": "respira-scene", "version": 1,
//     "simulation":  {"time_step_s": 5e-4, "duration_s": 1.0, ...},
//     "environment": {"gravity_m_per_s2": [0, 0, -9.81]},
//     "regions":     [{"name": "sphere", "kind": "elastic",
//                      "mesh": {"file": "sphere.ply", "units": "mm"},
//                      "mass_kg": 0.1, "k_elasticity_N_per_m": 100, ...}],
//     "compartments":[{"name": "sphere", "regions": ["sphere"]}],
//     "loads":       [{"type": "local_force", "elements": {...}, "force_N": [..], "events": [[t_s, f], ..]}],
//     "constraints": [{"type": "fixed", "elements": {...}}],
//     "monitors":    {"track": [{"name": "apex", "region": "sphere", "vertex": 0}]},
//     "output":      {"directory": "run"}
//   }
// Every quantity carries its unit in its key; inside, everything is SI
// (meshes in mm are converted to metres when loaded).
//
// Errors: anything wrong (bad JSON, unknown key anywhere, wrong type, missing
// required key, non-finite number, missing or unreadable mesh, open or
// non-manifold surface where a closed one is required, a model the simulator
// rejects) throws IoError whose file is the scene and whose field is the JSON
// pointer of the offending item, e.g.
//   "scene.json: /regions/0/k_elasticity_N_per_m: expected a number, got string"
// Errors of a mesh file name the mesh file and are prefixed with the scene
// path, e.g. "scene.json: /regions/0/mesh/file: sphere.ply: line 3: ...".
#include <string>
#include <vector>

#include "respira/sim/model.h"
#include "respira/sim/simulator.h"

namespace respira::data_io {

// A loaded scene: the model at rest, the run options and the output settings.
struct Scene {
  sim::Model<double> model;
  sim::SimulationOptions options;  // monitor_every_n_steps = the CSV sampling interval
  // VTK frames every this many steps (also at t = 0 and at the end); 0: only
  // the first and the last frame.
  int frame_every_n_steps = 0;
  std::string source;              // the scene's path (or the name given to ParseScene)
  // "output.directory" resolved against the scene's directory; empty if the
  // scene does not name one (then the caller must choose).
  std::string output_directory;
  // "output.frame_point_precision" == "float32": frame points as float32.
  bool frame_points_float32 = false;
};

// Reads and parses a scene file; relative paths inside it are relative to the
// file's directory. Throws IoError.
Scene LoadScene(const std::string& path);

// Parses scene JSON from memory. `name` is used as the file in error messages
// and as Scene::source; relative mesh paths and the output directory are
// resolved against `base_dir` (may be empty: the current directory).
Scene ParseScene(const std::string& json_text, const std::string& name, const std::string& base_dir);

// The current scene format version; scenes with another "version" are
// rejected (with a message saying which versions are supported).
constexpr int kSceneFormatVersion = 1;

}  // namespace respira::data_io
