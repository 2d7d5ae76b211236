#pragma once
// What every phantom returns: a ready-to-run scene in memory (the scene JSON
// text, its meshes in metres and any side files), which can be loaded as a
// data_io::Scene without touching the disk, or written as DIR/scene.json +
// meshes. One header per phantom (sphere.h, rbc.h, complex_object.h,
// biceps.h, trunk.h) declares its options and its two entry points,
// Make<Name>Phantom (in memory) and Write<Name>Phantom (to a directory).
#include <Eigen/Core>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "respira/data_io/mesh.h"
#include "respira/data_io/scene.h"

namespace respira::phantoms {

// Bad phantom options. option() is the field of the options struct at fault
// (e.g. "mean_edge_m"), problem() what is wrong with it; what() is
// "option: problem". The command line maps the field to its flag.
class OptionError : public std::invalid_argument {
 public:
  OptionError(const std::string& option, const std::string& problem)
      : std::invalid_argument(option + ": " + problem), option_(option), problem_(problem) {}
  const std::string& option() const { return option_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string option_;
  std::string problem_;
};

// Optional progress of a long build: called with the fraction done in [0, 1]
// and what is being done ("meshing", "time step", ...). May be empty.
using ProgressCallback = std::function<void(double fraction, const std::string& stage)>;

// Gravity of a posture: supine (lying on the back, -y), upright (-z), none.
enum class Posture { kNone, kSupine, kUpright };
const char* PostureName(Posture posture);  // "none", "supine", "upright"
// Parses "none", "supine" or "upright"; false otherwise.
bool ParsePosture(const std::string& text, Posture* posture);
// Gravity (m/s^2, RAS): (0, -9.81, 0), (0, 0, -9.81) or zero.
Eigen::Vector3d GravityOf(Posture posture);

// One mesh of a scene, written as name.ply (binary PLY, metres). V is rounded
// to float32 as the file stores it, so the in-memory scene is exactly the one
// a reader of the files gets.
struct PhantomMesh {
  std::string name;  // the file is name + ".ply"
  data_io::Mesh mesh;
};

// A side file written next to scene.json (e.g. the RBC's protocol.json).
struct PhantomFile {
  std::string name;
  std::string text;
};

struct PhantomScene {
  std::string scene_json;  // the text of scene.json (meshes referenced by file name)
  std::vector<PhantomMesh> meshes;
  std::vector<PhantomFile> files;
  double time_step_s = 0;  // the scene's time step
  double steps = 0;        // duration / time step
  std::string summary;     // one line: node counts etc., for the command line

  // The mesh written as name.ply; throws std::out_of_range if there is none.
  const data_io::Mesh& Mesh(const std::string& name) const;
  // The scene as `respira simulate` would load it from the written files
  // (meshes given inline, nothing read from disk). `name` is the scene's name
  // in error messages and Scene::source.
  data_io::Scene Load(const std::string& name = "scene.json") const;
};

// Writes DIR/<mesh>.ply for every mesh, the side files and DIR/scene.json
// (last), each atomically; creates DIR if needed. Throws data_io::IoError.
void WritePhantomScene(const PhantomScene& scene, const std::string& dir);

// "10, 42, 162, ...": the node counts of icospheres, for error messages.
std::string ValidIcosphereNodes();

}  // namespace respira::phantoms
