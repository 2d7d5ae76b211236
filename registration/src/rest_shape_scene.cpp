// The rest-shape scene: see respira/registration/rest_shape_scene.h.
#include "respira/registration/rest_shape_scene.h"

#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/scene.h"
#include "respira/registration/subject_scene.h"

namespace respira::registration {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

Json ToJson(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

// The observation's scene with its loads (gravity, table) and absolute mesh
// paths, so that it can be read from the work directory.
Json LoadedScene(const std::string& scene_path, const data_io::Scene& scene, const RestShapeSceneOptions& o) {
  Json j;
  try {
    j = Json::parse(data_io::ReadFileToString(scene_path));
  } catch (const Json::exception& e) {
    throw data_io::IoError(scene_path, "", e.what());
  }
  const fs::path base = fs::absolute(fs::path(scene_path)).parent_path();
  for (auto& region : j["regions"])
    if (region.contains("mesh") && region["mesh"].contains("file")) {
      const fs::path p(region["mesh"]["file"].get<std::string>());
      if (p.is_relative()) region["mesh"]["file"] = (base / p).lexically_normal().string();
    }
  j.erase("output");
  j["environment"]["gravity_m_per_s2"] = ToJson(o.gravity_m_per_s2);
  if (o.table) {
    if (!(o.gravity_m_per_s2.norm() > 0))
      throw data_io::IoError(scene_path, "/environment/gravity_m_per_s2", "a table needs gravity to lie under");
    const Eigen::Vector3d down = o.gravity_m_per_s2.normalized();
    const sim::Model<double>& m = scene.model;
    double lowest = -std::numeric_limits<double>::infinity();
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    std::vector<std::string> supported;
    for (const auto& r : m.regions) {
      if (r.kind != sim::RegionKind::kElastic && r.kind != sim::RegionKind::kMuscular) continue;
      supported.push_back(r.name);
      for (sim::Index e : r.elements)
        if (m.x.col(e).dot(down) > lowest) lowest = m.x.col(e).dot(down), point = m.x.col(e);
    }
    if (supported.empty())
      throw data_io::IoError(scene_path, "/regions", "a table supports elastic or muscular regions; there is none");
    for (const std::string& name : supported)
      j["contacts"].push_back(Json{{"name", "table_" + name},
                                   {"region_a", name},
                                   {"plane", {{"point_m", ToJson(point)}, {"normal", ToJson(-down)}}}});
  }
  return j;
}

}  // namespace

RestShapeSceneReport WriteRestShapeScene(const std::string& scene_path, const RestShapeSceneOptions& options,
                                         const std::string& out_dir, const std::string& work_dir) {
  const data_io::Scene observed = data_io::LoadScene(scene_path);
  data_io::MakeDirectories(work_dir);
  const std::string loaded_path = (fs::path(work_dir) / "loaded_scene.json").string();
  data_io::WriteFileAtomically(loaded_path, LoadedScene(scene_path, observed, options).dump(2) + "\n");
  data_io::Scene loaded;
  try {
    loaded = data_io::LoadScene(loaded_path);
  } catch (const data_io::IoError& e) {
    throw data_io::IoError(scene_path, "", std::string("with the posture's loads: ") + e.what());
  }

  sim::RestShapeProblem problem;
  problem.observed_m = loaded.model.x;
  SubjectSceneOptions quick;
  quick.check_self_intersections = false;
  quick.load_back = false;
  int iterate = 0;
  problem.build = [&](const sim::Matrix3X<double>& rest_m) {
    const std::string dir = (fs::path(work_dir) / ("iterate_" + std::to_string(iterate++))).string();
    WriteSubjectScene(loaded_path, rest_m, Eigen::Matrix4d::Identity(), dir, quick);
    sim::Model<double> m = data_io::LoadScene((fs::path(dir) / "scene.json").string()).model;
    fs::remove_all(dir);
    return m;
  };
  sim::RestShapeOptions rest = options.rest;
  rest.equilibrium.simulation = loaded.options;
  rest.equilibrium.simulation.threads = options.threads;

  RestShapeSceneReport report;
  sim::Matrix3X<double> rest_m;
  try {
    report.summary = sim::SolveRestShape(problem, rest, &rest_m);
  } catch (const std::invalid_argument& e) {
    throw data_io::IoError(scene_path, "", std::string("rest shape: ") + e.what());
  }
  const SubjectSceneReport written = WriteSubjectScene(loaded_path, rest_m, Eigen::Matrix4d::Identity(), out_dir);
  report.scene_path = written.scene_path;
  report.mesh_paths = written.mesh_paths;
  report.problems = written.problems;

  const sim::RestShapeSummary& s = report.summary;
  Json summary{{"format", "respira-rest-shape"},
               {"version", 1},
               {"observed_scene", scene_path},
               {"gravity_m_per_s2", ToJson(options.gravity_m_per_s2)},
               {"table", options.table},
               {"converged", s.converged},
               {"iterations", s.iterations},
               {"tolerance_mm", rest.tolerance_m * 1e3},
               {"residual_mm", s.final_residual_m() * 1e3},
               {"residual_mm_per_iteration", Json::array()},
               {"sag_of_observation_as_rest_mm", s.initial_sag_m * 1e3},
               {"max_rest_shape_correction_mm", s.max_correction_m * 1e3},
               {"unsettled_equilibria", s.unsettled_iterations},
               {"message", s.message},
               {"problems", written.problems}};
  for (double r : s.residual_m) summary["residual_mm_per_iteration"].push_back(r * 1e3);
  data_io::WriteFileAtomically((fs::path(out_dir) / "rest_shape.json").string(), summary.dump(2) + "\n");
  std::error_code ec;
  fs::remove_all(work_dir, ec);
  return report;
}

}  // namespace respira::registration
