// PhantomScene, WritePhantomScene and the typed scene items (scene_json.h).
#include "respira/phantoms/phantom.h"

#include <algorithm>
#include <cmath>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/mesh_io.h"
#include "respira/sim/simulator.h"
#include "scene_json.h"

namespace respira::phantoms {

const char* PostureName(Posture posture) {
  switch (posture) {
    case Posture::kSupine:
      return "supine";
    case Posture::kUpright:
      return "upright";
    case Posture::kNone:
      break;
  }
  return "none";
}

bool ParsePosture(const std::string& text, Posture* posture) {
  for (Posture p : {Posture::kNone, Posture::kSupine, Posture::kUpright})
    if (text == PostureName(p)) {
      *posture = p;
      return true;
    }
  return false;
}

Eigen::Vector3d GravityOf(Posture posture) {
  switch (posture) {
    case Posture::kSupine:
      return Eigen::Vector3d(0, -9.81, 0);
    case Posture::kUpright:
      return Eigen::Vector3d(0, 0, -9.81);
    case Posture::kNone:
      break;
  }
  return Eigen::Vector3d::Zero();
}

std::string ValidIcosphereNodes() {
  std::string s;
  for (int level = 0; level <= 8; ++level)
    s += (s.empty() ? "" : ", ") + std::to_string(10 * (1 << (2 * level)) + 2);
  return s;
}

const data_io::Mesh& PhantomScene::Mesh(const std::string& name) const {
  for (const PhantomMesh& m : meshes)
    if (m.name == name) return m.mesh;
  throw std::out_of_range("phantom scene: no mesh named '" + name + "'");
}

data_io::Scene PhantomScene::Load(const std::string& name) const {
  return data_io::ParseScene(internal::InlineSceneText(internal::Json::parse(scene_json), meshes), name, "");
}

void WritePhantomScene(const PhantomScene& scene, const std::string& dir) {
  data_io::MakeDirectories(dir);
  for (const PhantomMesh& m : scene.meshes) data_io::WriteMesh(dir + "/" + m.name + ".ply", m.mesh);
  for (const PhantomFile& f : scene.files) data_io::WriteFileAtomically(dir + "/" + f.name, f.text);
  data_io::WriteFileAtomically(dir + "/scene.json", scene.scene_json);
}

namespace internal {

Json Vec3(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }
Json Vec3(double x, double y, double z) { return Json::array({x, y, z}); }

double NiceFloor(double x) {
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * p <= x * (1 + 1e-12)) return m * p;
  return p;
}

void Require(bool ok, const char* option, const std::string& problem) {
  if (!ok) throw OptionError(option, problem);
}

Json SceneHeader(const std::string& description, double duration_s, const Eigen::Vector3d& gravity_m_per_s2,
                 bool stability_guard) {
  O simulation{
      {"time_step_s", 1e-3}, {"duration_s", duration_s}, {"integrator", "symplectic_euler"}, {"threads", 1}};
  if (stability_guard) simulation["stability_guard"] = O{{"enabled", true}, {"max_fraction_of_edge", 0.5}};
  O scene{{"format", "respira-scene"},
          {"version", data_io::kSceneFormatVersion},
          {"simulation", simulation},
          {"environment", O{{"gravity_m_per_s2", Vec3(gravity_m_per_s2)}}}};
  if (!description.empty()) scene["description"] = description;
  return scene;
}

Json Activation(const PeriodicActivation& a) {
  return O{{"periodic", O{{"period_s", a.period_s},
                          {"contraction_s", a.contraction_s},
                          {"relaxation_s", a.relaxation_s},
                          {"start_s", a.start_s},
                          {"peak", a.peak}}}};
}

Json RigidRegion(const std::string& name, const Json& mesh, double mass_kg, bool fixed,
                 double damping_N_s_per_m, bool closed) {
  O r{{"name", name},
      {"kind", "rigid"},
      {"mesh", mesh},
      {"mass_kg", mass_kg},
      {"rigid", O{{"motion", fixed ? "fixed" : "free"}}}};
  if (damping_N_s_per_m >= 0) r["damping_N_s_per_m"] = damping_N_s_per_m;
  if (closed) r["closed"] = true;
  return r;
}

Json ElasticRegion(const std::string& name, const Json& mesh, double mass_kg, double k_elasticity_N_per_m,
                   double damping_N_s_per_m, bool closed) {
  O r{{"name", name},
      {"kind", "elastic"},
      {"mesh", mesh},
      {"mass_kg", mass_kg},
      {"k_elasticity_N_per_m", k_elasticity_N_per_m},
      {"damping_N_s_per_m", damping_N_s_per_m}};
  if (closed) r["closed"] = true;
  return r;
}

Json LayerRegion(const std::string& name, const Json& mesh, const std::vector<std::string>& follows,
                 double offset_m) {
  O layer{{"follows", follows}};
  if (offset_m >= 0) layer["offset_m"] = offset_m;
  return O{{"name", name}, {"kind", "layer"}, {"mesh", mesh}, {"layer", layer}};
}

Json MuscularRegion(const std::string& name, const Json& mesh, double mass_kg, double k_elasticity_N_per_m,
                    double damping_N_s_per_m, bool closed, const Json& fibres, double k_N_per_m,
                    double min_abs_cos, double max_contraction, const PeriodicActivation& activation) {
  O contraction = fibres;
  contraction["k_N_per_m"] = k_N_per_m;
  contraction["min_abs_cos"] = min_abs_cos;
  contraction["max_contraction"] = max_contraction;
  contraction["activation"] = Activation(activation);
  O r{{"name", name},
      {"kind", "muscular"},
      {"mesh", mesh},
      {"mass_kg", mass_kg},
      {"k_elasticity_N_per_m", k_elasticity_N_per_m},
      {"damping_N_s_per_m", damping_N_s_per_m},
      {"contraction", contraction}};
  if (closed) r["closed"] = true;
  return r;
}

Json FibreDirection(const Eigen::Vector3d& direction) { return O{{"direction", Vec3(direction)}}; }
Json FibreRims(const std::vector<int>& rim_a, const std::vector<int>& rim_b) {
  return O{{"rims", O{{"a", rim_a}, {"b", rim_b}}}};
}

Json Compartment(const std::string& name, const std::vector<std::string>& regions) {
  return O{{"name", name}, {"regions", regions}, {"tolerance_relative", 1e-12}};
}

Json Vertices(const std::string& region, const std::vector<int>& vertices) {
  return O{{"region", region}, {"vertices", vertices}};
}
Json WithinSphere(const std::string& region, const Eigen::Vector3d& centre_m, double radius_m) {
  return O{{"region", region}, {"within_sphere", O{{"centre_m", Vec3(centre_m)}, {"radius_m", radius_m}}}};
}
Json BelowZ(const std::string& region, double z_m) { return O{{"region", region}, {"below_z_m", z_m}}; }
Json FixedConstraint(const std::string& name, const Json& elements) {
  return O{{"type", "fixed"}, {"name", name}, {"elements", elements}};
}

Json Link(const std::string& name, const std::string& region_a, int vertex_a, const std::string& region_b,
          double k_N_per_m, double rest_length_m) {
  O l{{"name", name},
      {"region_a", region_a},
      {"vertex_a", vertex_a},
      {"region_b", region_b},
      {"k_N_per_m", k_N_per_m}};
  if (rest_length_m >= 0) l["rest_length_m"] = rest_length_m;
  return l;
}

Json HingeJoint(const std::string& name, const std::string& region_a, const std::string& region_b,
                const Eigen::Vector3d& anchor_m, const Eigen::Vector3d& axis) {
  return O{{"name", name},
           {"type", "hinge"},
           {"region_a", region_a},
           {"region_b", region_b},
           {"anchor_m", Vec3(anchor_m)},
           {"axis", Vec3(axis)}};
}

Json TrackVertex(const std::string& name, const std::string& region, int vertex) {
  return O{{"name", name}, {"region", region}, {"vertex", vertex}};
}
Json TrackNearest(const std::string& name, const std::string& region, const Eigen::Vector3d& point_m) {
  return O{{"name", name}, {"region", region}, {"nearest_to_m", Vec3(point_m)}};
}

Json SceneAssembler::Mesh(const std::string& name, const Eigen::MatrixX3d& V, const sim::MatrixX3i& F) {
  PhantomMesh m;
  m.name = name;
  m.mesh.V = V.cast<float>().cast<double>();
  m.mesh.F = F;
  m.mesh.unit = data_io::LengthUnit::kMetre;
  meshes_.push_back(std::move(m));
  return O{{"file", name + ".ply"}, {"units", "m"}};
}

const Eigen::MatrixX3d& SceneAssembler::V(const std::string& name) const {
  for (const PhantomMesh& m : meshes_)
    if (m.name == name) return m.mesh.V;
  throw std::out_of_range("phantom: no mesh named '" + name + "'");
}

std::string InlineSceneText(const Json& scene, const std::vector<PhantomMesh>& meshes) {
  Json inline_scene = scene;
  for (Json& region : inline_scene["regions"]) {
    Json& mesh = region["mesh"];
    if (!mesh.contains("file")) continue;
    const std::string file = mesh["file"];
    const auto it = std::find_if(meshes.begin(), meshes.end(),
                                 [&](const PhantomMesh& m) { return m.name + ".ply" == file; });
    if (it == meshes.end())
      throw std::logic_error("phantom: the scene names a mesh it does not have: " + file);
    Json vertices = Json::array(), triangles = Json::array();
    for (Eigen::Index i = 0; i < it->mesh.V.rows(); ++i)
      vertices.push_back(Json::array({it->mesh.V(i, 0), it->mesh.V(i, 1), it->mesh.V(i, 2)}));
    for (Eigen::Index f = 0; f < it->mesh.F.rows(); ++f)
      triangles.push_back(Json::array({it->mesh.F(f, 0), it->mesh.F(f, 1), it->mesh.F(f, 2)}));
    mesh = O{{"vertices", std::move(vertices)},
             {"triangles", std::move(triangles)},
             {"units", data_io::LengthUnitToString(it->mesh.unit)}};
  }
  return inline_scene.dump();
}

data_io::Scene SceneAssembler::Parse(const Json& scene) const {
  return data_io::ParseScene(InlineSceneText(scene, meshes_), "scene.json", "");
}

double SceneAssembler::StableTimeStep(const Json& scene) const {
  data_io::Scene s = Parse(scene);
  loaded_ = true;
  sim::Simulator<double> simulator(&s.model, s.options);
  const double critical = simulator.EstimateCriticalTimeStep();
  if (!(critical > 0)) throw std::runtime_error("phantom: could not estimate the critical time step");
  return NiceFloor(0.5 * critical);
}

PhantomScene SceneAssembler::Finish(Json scene, double time_step_s, std::string summary) {
  Progress(0.6, "loading the scene for its critical time step");
  if (!(time_step_s > 0)) time_step_s = StableTimeStep(scene);
  Json& sim = scene["simulation"];
  sim["time_step_s"] = time_step_s;
  const double steps = std::round(sim["duration_s"].get<double>() / time_step_s);
  sim["monitor_every_n_steps"] = std::max(1, static_cast<int>(std::round(steps / 500)));
  sim["frame_every_n_steps"] = std::max(1, static_cast<int>(std::round(steps / 50)));
  if (!loaded_) {
    Progress(0.8, "checking the scene");
    Parse(scene);  // throws if anything is wrong
  }
  PhantomScene out;
  out.scene_json = scene.dump(2) + "\n";
  out.meshes = std::move(meshes_);
  out.time_step_s = time_step_s;
  out.steps = steps;
  out.summary = std::move(summary);
  Progress(1.0, "done");
  return out;
}

}  // namespace internal

}  // namespace respira::phantoms
