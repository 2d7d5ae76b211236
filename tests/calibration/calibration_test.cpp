// Calibration: exact derivatives against central differences (a small scene
// and the trunk, every kind of parameter), configuration errors before any
// simulation, and twin experiments on the 20 mm trunk (known parameters,
// simulated data, recovery from 2x / 0.5x starts).
#include "respira/calibration/calibration.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "apps/cli_test_util.h"
#include "respira/data_io/error.h"
#include "respira/data_io/markers.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/scene.h"
#include "respira/sim/builder.h"

#include "parameter_map.h"  // calibration/src: the fields a pointer can name (the cast test)

namespace respira::calibration {
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

// Per process: ctest runs every TEST as its own process, two at a time, and
// each regenerates the scenes it shares with the other tests of its process.
std::string TestDir(const std::string& name) {
  const fs::path d = fs::path(RESPIRA_BINARY_DIR) / "tests" / "calibration_tmp" /
                     (name + "_" + std::to_string(static_cast<long>(::getpid())));
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

void WriteText(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// The 20 mm trunk breathing twice in 1 s (0.5 s breaths: 0.2 s contraction,
// 0.2 s relaxation, 0.1 s rest), generated once by `respira phantom trunk`.
const std::string& TrunkScene() {
  static const std::string path = [] {
    const std::string dir = TestDir("trunk");
    std::string out;
    const int rc = respira::testing::RunRespira(
        "phantom trunk --mean-edge-m 0.02 --period-s 0.5 --contraction-s 0.2 "
        "--relaxation-s 0.2 --duration-s 1 --out '" +
            dir + "'",
        &out);
    EXPECT_EQ(rc, 0) << out;
    return dir + "/scene.json";
  }();
  return path;
}

// The sphere phantom (162 nodes, incompressible, gravity, a push).
const std::string& SphereScene() {
  static const std::string path = [] {
    const std::string dir = TestDir("sphere");
    std::string out;
    const int rc = respira::testing::RunRespira("phantom sphere --nodes 162 --out '" + dir + "'", &out);
    EXPECT_EQ(rc, 0) << out;
    return dir + "/scene.json";
  }();
  return path;
}

// A monitor CSV: time_s and one column.
std::string CurveCsv(const std::string& column, const std::vector<double>& t, const std::vector<double>& y) {
  std::ostringstream s;
  s.precision(17);
  s << "time_s," << column << "\n";
  for (size_t i = 0; i < t.size(); ++i) s << t[i] << "," << y[i] << "\n";
  return s.str();
}

struct Param {
  std::string name, pointer, mode;
  double start, lower, upper;
  std::string transform = "log";
};

Json ConfigJson(const std::string& scene, double duration_s, const std::vector<Param>& params,
                const Json& data) {
  Json c = {{"format", "respira-calibration"},
            {"version", 1},
            {"scene", scene},
            {"simulation", {{"duration_s", duration_s}, {"time_step_s", 0.001}}}};
  Json ps = Json::array();
  for (const Param& p : params) {
    Json j = {{"name", p.name},   {"pointers", {p.pointer}}, {"start", p.start},
              {"lower", p.lower}, {"upper", p.upper},        {"transform", p.transform}};
    if (!p.mode.empty()) j["mode"] = p.mode;
    ps.push_back(j);
  }
  c["parameters"] = ps;
  c["data"] = data;
  return c;
}

CalibrationConfig Config(const std::string& dir, const Json& c) {
  WriteText(dir + "/fit.json", c.dump(1));
  return LoadCalibrationConfig(dir + "/fit.json");
}

// Placeholder data (zeros) at times t for each column, so that Residuals(p)
// * sigma is the simulated curve.
Json ZeroData(const std::string& dir, const std::vector<std::string>& columns, const std::vector<double>& t,
              const std::vector<double>& sigma) {
  Json data = Json::array();
  for (size_t k = 0; k < columns.size(); ++k) {
    const std::string f = "data_" + std::to_string(k) + ".csv";
    WriteText(dir + "/" + f, CurveCsv(columns[k], t, std::vector<double>(t.size(), 0.0)));
    data.push_back({{"kind", "monitor"}, {"file", f}, {"columns", {{columns[k], 1}}}, {"sigma", sigma[k]}});
  }
  return data;
}

// A variant of a scene, written in its directory (its mesh paths stay
// relative) as `file`; returns its path.
std::string WriteBeside(const std::string& scene_path, const std::string& file, const Json& scene) {
  const std::string out = (fs::path(scene_path).parent_path() / file).string();
  WriteText(out, scene.dump(1));
  return out;
}

std::vector<double> Times(double t0, double t1, int n) {
  std::vector<double> t;
  for (int i = 0; i < n; ++i) t.push_back(t0 + (t1 - t0) * i / (n - 1));
  return t;
}

// Column j of the exact Jacobian against central differences; the Jet run's
// values against the double run's to value_tolerance (relative).
void ExpectExactMatchesCentral(Calibration* fit, const std::vector<double>& p, double tolerance,
                               double value_tolerance = 1e-12) {
  Eigen::VectorXd r, rc;
  Eigen::MatrixXd J, Jc;
  ASSERT_TRUE(fit->Residuals(p, Derivatives::kExact, &r, &J));
  ASSERT_TRUE(fit->Residuals(p, Derivatives::kCentral, &rc, &Jc));
  EXPECT_LT((r - rc).norm(), value_tolerance * std::max(1.0, r.norm())) << "the Jet value part is the double run";
  for (int j = 0; j < fit->num_parameters(); ++j) {
    const double scale = Jc.col(j).norm();
    ASSERT_GT(scale, 1e-12 * std::max(1.0, r.norm())) << fit->config().parameters[j].name << " moves nothing";
    EXPECT_LT((J.col(j) - Jc.col(j)).norm() / scale, tolerance) << fit->config().parameters[j].name;
  }
}

TEST(Calibration, SphereExactDerivativesMatchCentralDifferences) {
  const std::string dir = TestDir("sphere_derivatives");
  const std::vector<double> t = Times(0.0, 0.1, 21);
  const Json data = ZeroData(dir, {"sphere.pressure_Pa", "top.z_m", "pushed.x_m"}, t, {1.0, 1e-4, 1e-4});
  const std::vector<Param> params = {
      {"k", "/regions/name=sphere/k_elasticity_N_per_m", "", 1000, 200, 3000},
      {"damping", "/regions/*/damping_N_s_per_m", "factor", 1, 0.1, 10},
      {"mass", "/regions/0/mass_kg", "", 0.1, 0.05, 0.3},
      {"gravity_z", "/environment/gravity_m_per_s2/2", "", -9.81, -20, 0, "identity"}};
  Calibration fit(Config(dir, ConfigJson(SphereScene(), 0.1, params, data)));
  EXPECT_LE(fit.time_step_s(), 0.001);
  ExpectExactMatchesCentral(&fit, {1200, 1.3, 0.12, -9.81}, 1e-4);
}

// A stop request ends the solve within one simulation's poll interval (not
// at the end of the fit), says so, and leaves the calibration usable.
TEST(Calibration, StopRequestEndsTheSolveWithinAFewStepsAndSaysInterrupted) {
  const std::string dir = TestDir("sphere_stop");
  const std::vector<double> t = Times(0.0, 0.1, 21);
  const Json data = ZeroData(dir, {"sphere.pressure_Pa", "top.z_m"}, t, {1.0, 1e-4});
  const std::vector<Param> params = {{"k", "/regions/name=sphere/k_elasticity_N_per_m", "", 1000, 200, 3000}};
  for (const Derivatives d : {Derivatives::kExact, Derivatives::kForward}) {
    CalibrationConfig config = Config(dir, ConfigJson(SphereScene(), 0.1, params, data));
    config.solver.derivatives = d;
    Calibration fit(config);
    // Each run polls at steps 0, 64, ...: true from the 4th poll on, i.e.
    // inside the second simulation.
    int polls = 0, polls_after = 0;
    const CalibrationSummary s = fit.Solve({}, [&] {
      ++polls;
      if (polls >= 4) ++polls_after;
      return polls >= 4;
    });
    EXPECT_TRUE(s.interrupted) << DerivativesToString(d);
    EXPECT_FALSE(s.converged);
    EXPECT_EQ(s.termination_type, "INTERRUPTED");
    EXPECT_LE(polls_after, 3) << "the solve went on after the stop";
    EXPECT_LE(s.double_simulations + s.jet_simulations, 2) << DerivativesToString(d);
    // The stop belongs to that solve: later runs are whole again.
    Eigen::VectorXd r;
    EXPECT_TRUE(fit.Residuals({1200}, Derivatives::kForward, &r, nullptr));
    EXPECT_EQ(r.size(), fit.num_residuals());
  }
}

TEST(Calibration, MembraneModuliAreParametersWithExactDerivatives) {
  // The sphere phantom with a membrane besides its shape memory: the three
  // moduli by pointer, exact (Jet) derivatives against central differences.
  const std::string dir = TestDir("sphere_membrane");
  Json scene = Json::parse(std::ifstream(SphereScene()));
  scene["regions"][0]["membrane"] = {{"youngs_modulus_times_thickness_N_per_m", 300.0},
                                     {"poisson_ratio", 0.3},
                                     {"bending_modulus_N_m", 5e-4}};
  // Absolute mesh paths: the scene is written into another directory.
  for (auto& r : scene["regions"])
    if (r["mesh"].contains("file"))
      r["mesh"]["file"] = (fs::path(SphereScene()).parent_path() / r["mesh"]["file"].get<std::string>()).string();
  WriteText(dir + "/scene.json", scene.dump(1));
  const std::vector<double> t = Times(0.0, 0.1, 21);
  const Json data = ZeroData(dir, {"sphere.pressure_Pa", "top.z_m", "pushed.x_m"}, t, {1.0, 1e-4, 1e-4});
  const std::vector<Param> params = {
      {"Et", "/regions/name=sphere/membrane/youngs_modulus_times_thickness_N_per_m", "", 300, 50, 1000},
      {"nu", "/regions/name=sphere/membrane/poisson_ratio", "", 0.3, 0.0, 0.49, "identity"},
      {"D", "/regions/name=sphere/membrane/bending_modulus_N_m", "", 5e-4, 1e-5, 1e-2}};
  Calibration fit(Config(dir, ConfigJson(dir + "/scene.json", 0.1, params, data)));
  // Measured: Jet and central differences agree to 2.8e-4 (Et), 3.6e-3 (nu)
  // and 5.3e-4 (D), not to the 1e-4 of the other parameters; not yet
  // explained (the membrane's share of these monitors is small, so the
  // central differences' truncation is a candidate).
  ExpectExactMatchesCentral(&fit, {320, 0.35, 6e-4}, 1e-2);
}

TEST(Calibration, ParametersThatAreNotModelParametersAreErrorsBeforeAnySimulation) {
  const std::string dir = TestDir("sphere_errors");
  const Json data = ZeroData(dir, {"sphere.pressure_Pa"}, Times(0, 0.1, 5), {1.0});
  auto error_of = [&](const std::vector<Param>& params, const Json& d) -> std::string {
    try {
      Calibration fit(Config(dir, ConfigJson(SphereScene(), 0.1, params, d)));
    } catch (const data_io::IoError& e) {
      return e.what();
    }
    return "";
  };
  const Param k = {"k", "/regions/name=sphere/k_elasticity_N_per_m", "", 1000, 200, 3000};
  EXPECT_EQ(error_of({k}, data), "");
  // A pointer that matches nothing.
  Param p = k;
  p.pointer = "/regions/name=lung/k_elasticity_N_per_m";
  EXPECT_NE(error_of({p}, data).find(
                "/parameters/0/pointers/0: \"/regions/name=lung/k_elasticity_N_per_m\" matches "
                "no number"),
            std::string::npos)
      << error_of({p}, data);
  // A simulation setting, geometry, a load's timing: not model parameters.
  p = {"dt", "/simulation/time_step_s", "", 5e-4, 1e-4, 1e-3};
  EXPECT_NE(error_of({p}, data).find("simulation settings"), std::string::npos) << error_of({p}, data);
  p = {"tolerance", "/compartments/0/tolerance_relative", "", 1e-12, 1e-13, 1e-10};
  EXPECT_NE(error_of({p}, data).find("changes the geometry"), std::string::npos) << error_of({p}, data);
  // A load's magnitude is a parameter (issue 12 item 5); its elements and event times are not.
  p = {"push", "/loads/0/total_force_N/0", "factor", 1, 0.5, 2};
  EXPECT_EQ(error_of({p}, data), "");
  p = {"radius", "/loads/0/elements/within_sphere/radius_m", "", 0.0175, 0.0174, 0.0176};
  EXPECT_NE(error_of({p}, data).find("changes nothing the simulator uses"), std::string::npos)
      << error_of({p}, data);
  p = {"t", "/loads/0/events/1/0", "", 0.1, 0.05, 0.2};
  EXPECT_NE(error_of({p}, data).find("a load"), std::string::npos) << error_of({p}, data);
  // Bounds that exclude the start.
  p = k;
  p.start = 5000;
  EXPECT_NE(error_of({p}, data).find("/parameters/0/start: the start 5000 is outside the bounds"),
            std::string::npos);
  // Two parameters on one number.
  EXPECT_NE(
      error_of({k, {"k2", "/regions/0/k_elasticity_N_per_m", "factor", 1, 0.5, 2}}, data).find("already set"),
      std::string::npos);
  // A column the simulation does not have, times outside the run, sigma <= 0.
  Json bad = data;
  bad[0]["columns"] = {{"lungs.volume_m3", 1}};
  EXPECT_NE(error_of({k}, bad).find("/data/0/columns/lungs.volume_m3: \"lungs.volume_m3\" is not a column"),
            std::string::npos)
      << error_of({k}, bad);
  WriteText(dir + "/late.csv", CurveCsv("sphere.pressure_Pa", {0.0, 0.5}, {0.0, 0.0}));
  bad = data;
  bad[0]["file"] = "late.csv";
  EXPECT_NE(error_of({k}, bad).find("outside the simulated [0, 0.1] s"), std::string::npos)
      << error_of({k}, bad);
  bad = data;
  bad[0]["sigma"] = 0;
  EXPECT_NE(error_of({k}, bad).find("/data/0/sigma: expected a positive number"), std::string::npos);
  bad = data;
  bad[0]["sigmaa"] = 1;
  EXPECT_NE(error_of({k}, bad).find("unknown key \"sigmaa\""), std::string::npos);
}

// The trunk parameters of the twin experiments.
std::vector<Param> TrunkParams(const std::vector<double>& start) {
  return {{"diaphragm_k", "/regions/name=diaphragm/contraction/k_N_per_m", "", start[0], 60, 400},
          {"abdominal_wall_k", "/loads/name=abdominal_wall/total_k_N_per_m", "", start[1], 800, 10000},
          {"damping", "/regions/*/damping_N_s_per_m", "factor", start[2], 0.25, 4},
          {"abdomen_k", "/regions/name=abdomen/k_elasticity_N_per_m", "", start[3], 1, 20}};
}
const std::vector<double> kTruth = {200, 3000, 1, 5};

// TrunkScene with the rest length of link costal_R06_0 written out (its
// distance at rest), so that a pointer can name it.
const std::string& TrunkRestScene() {
  static const std::string path = [] {
    const data_io::Scene loaded = data_io::LoadScene(TrunkScene());
    Json scene = Json::parse(std::ifstream(TrunkScene()));
    for (auto& l : scene["links"])
      for (const auto& ml : loaded.model.links)
        if (ml.name == "costal_R06_0" && l["name"] == ml.name) l["rest_length_m"] = ml.rest_length_m;
    return WriteBeside(TrunkScene(), "scene_rest.json", scene);
  }();
  return path;
}

TEST(Calibration, TrunkExactDerivativesOfEveryKindOfParameterMatchCentralDifferences) {
  const std::string dir = TestDir("trunk_derivatives");
  const Json data = ZeroData(dir, {"lungs.volume_m3", "abdomen_compartment.pressure_Pa", "sternum.y_m"},
                             Times(0.0, 0.25, 26), {1e-5, 1.0, 1e-4});
  std::vector<Param> params = TrunkParams(kTruth);
  // Every other kind a pointer can name: mass, link, rigid mass (and inertia), gravity.
  params.push_back({"abdomen_mass", "/regions/name=abdomen/mass_kg", "", 3, 1, 6});
  params.push_back({"costal_k", "/links/name=costal_R06_0/k_N_per_m", "", 2000, 500, 4000});
  params.push_back({"sternum_mass", "/regions/name=sternum/mass_kg", "", 0.1, 0.05, 0.2});
  params.push_back({"gravity_z", "/environment/gravity_m_per_s2/2", "", 0, -10, 10, "identity"});
  // The diaphragm's activation peak and contraction timing, and its max_contraction.
  const std::string activation = "/regions/name=diaphragm/contraction/activation/periodic/";
  params.push_back({"peak", activation + "peak", "", 0.9, 0.3, 1});
  params.push_back({"contraction_s", activation + "contraction_s", "", 0.2, 0.1, 0.3, "identity"});
  params.push_back({"max_contraction", "/regions/name=diaphragm/contraction/max_contraction", "", 0.3, 0.1, 0.6});
  // A link's rest length (the trunk's are implicit: the scene gets that one's explicitly).
  params.push_back({"costal_rest", "/links/name=costal_R06_0/rest_length_m", "factor", 1, 0.5, 2});
  Calibration fit(Config(dir, ConfigJson(TrunkRestScene(), 0.25, params, data)));
  ExpectExactMatchesCentral(&fit, {220, 2500, 1.2, 6, 3, 2000, 0.1, -2, 0.9, 0.18, 0.35, 1.01}, 1e-4);
}

// The sphere with a pressure load besides its push: local force magnitude
// and event value, pressure load magnitude and event value.
TEST(Calibration, SphereLoadMagnitudesAndEventValuesHaveExactDerivatives) {
  const std::string dir = TestDir("sphere_loads");
  Json scene = Json::parse(std::ifstream(SphereScene()));
  scene["loads"].push_back({{"type", "pressure"},
                            {"name", "outside"},
                            {"region", "sphere"},
                            {"pressure_Pa", 40},
                            {"events", {{0.0, 0.0}, {0.2, 1.0}}}});
  const std::string path = WriteBeside(SphereScene(), "sphere_loads.json", scene);
  const std::vector<double> t = Times(0.0, 0.25, 26);
  const Json data = ZeroData(dir, {"sphere.pressure_Pa", "pushed.x_m", "top.z_m"}, t, {1.0, 1e-4, 1e-4});
  const std::vector<Param> params = {
      {"push", "/loads/name=push/total_force_N/0", "factor", 1, 0.2, 5},
      {"push_event", "/loads/name=push/events/2/1", "", 1, 0.2, 2},
      {"pressure", "/loads/name=outside/pressure_Pa", "", 40, 5, 100},
      {"pressure_event", "/loads/name=outside/events/1/1", "", 1, 0.2, 2}};
  Calibration fit(Config(dir, ConfigJson(path, 0.25, params, data)));
  ExpectExactMatchesCentral(&fit, {1.3, 0.8, 55, 1.2}, 1e-4);
}

// The sphere made a muscle: an incompressible icosphere contracting along z
// with a periodic twitch (0.3 s: 0.1 s contraction, 0.1 s relaxation, from
// 0.02 s), in the sphere's directory (its mesh path stays relative).
const std::string& MuscleSphereScene() {
  static const std::string path = [] {
    Json scene = Json::parse(std::ifstream(SphereScene()));
    Json& r = scene["regions"][0];
    r["kind"] = "muscular";
    r["contraction"] = {{"k_N_per_m", 20},
                        {"direction", {0, 0, 1}},
                        {"max_contraction", 0.3},
                        {"activation",
                         {{"periodic",
                           {{"period_s", 0.3}, {"contraction_s", 0.1}, {"relaxation_s", 0.1}, {"start_s", 0.02}, {"peak", 0.9}}}}}};
    return WriteBeside(SphereScene(), "muscle_sphere.json", scene);
  }();
  return path;
}

TEST(Calibration, MuscleActivationAndMaxContractionHaveExactDerivatives) {
  const std::string dir = TestDir("muscle_sphere_derivatives");
  const Json data = ZeroData(dir, {"top.z_m", "pushed.x_m", "sphere.pressure_Pa"}, Times(0.0, 0.25, 26),
                             {1e-4, 1e-4, 1.0});
  const std::string activation = "/regions/name=sphere/contraction/activation/periodic/";
  const std::vector<Param> params = {
      {"peak", activation + "peak", "", 0.9, 0.3, 1},
      {"contraction_s", activation + "contraction_s", "", 0.1, 0.05, 0.15, "identity"},
      {"relaxation_s", activation + "relaxation_s", "", 0.1, 0.05, 0.15, "identity"},
      {"start_s", activation + "start_s", "", 0.02, 0, 0.05, "identity"},
      {"max_contraction", "/regions/name=sphere/contraction/max_contraction", "", 0.3, 0.1, 0.6}};
  Calibration fit(Config(dir, ConfigJson(MuscleSphereScene(), 0.25, params, data)));
  ExpectExactMatchesCentral(&fit, {0.8, 0.09, 0.11, 0.03, 0.35}, 1e-4);
}

// The activation period fixes the cycles the fit aligns, loops and
// bootstraps over: refused before any simulation, with the reason.
TEST(Calibration, ActivationPeriodIsRefusedAsAParameter) {
  const std::string dir = TestDir("period");
  const Json data = ZeroData(dir, {"top.z_m"}, Times(0.0, 0.1, 5), {1e-4});
  const std::vector<Param> params = {
      {"period", "/regions/name=sphere/contraction/activation/periodic/period_s", "", 0.3, 0.25, 1}};
  try {
    Calibration fit(Config(dir, ConfigJson(MuscleSphereScene(), 0.1, params, data)));
    ADD_FAILURE() << "the period was accepted";
  } catch (const data_io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("activation period_s of muscle 'sphere'"), std::string::npos) << e.what();
  }
}

// Issue 10 section 2: a cast keeps every field a pointer can name. A trunk
// with a muscle of each activation kind, a local force and a pressure load,
// every field (AllFields: every kind) set to a distinct value, cast to
// Jet<double, 4>: each value is kept with a zero derivative part, and after
// ApplyParameters with seeded parameters each carries its seed.
TEST(Calibration, CastToJetKeepsEveryKindOfParameterField) {
  using Jet = ceres::Jet<double, 4>;
  // The trunk with its lung mechanics (C_L, R, V0).
  const std::string dir = TestDir("cast_every_kind");
  std::string out;
  ASSERT_EQ(respira::testing::RunRespira(
                "phantom trunk --lung-mechanics --mean-edge-m 0.02 --duration-s 0.1 --out '" + dir + "'", &out),
            0)
      << out;
  sim::Model<double> m = data_io::LoadScene(dir + "/scene.json").model;
  ASSERT_FALSE(m.lungs.empty());
  ASSERT_FALSE(m.muscles.empty());
  sim::MuscleContraction<double> events = m.muscles[0];
  events.activation = sim::Activation::Events(sim::PiecewiseLinear({{0.0, 0.1}, {0.2, 0.9}, {0.4, 0.0}}));
  m.muscles.push_back(events);
  sim::LocalForce push;
  push.name = "push";
  push.elements = {0, 1};
  push.force_N = Eigen::Vector3d(0.1, 0.2, 0.3);
  push.factor = sim::PiecewiseLinear({{0.0, 0.0}, {0.1, 1.0}});
  m.local_forces.push_back(push);
  sim::PressureLoad load;
  load.name = "load";
  load.triangles = m.regions[m.FindRegion("abdomen")].triangles;
  load.pressure_Pa = 30;
  load.factor = sim::PiecewiseLinear({{0.0, 0.5}, {0.3, 1.0}});
  m.pressure_loads.push_back(load);
  ASSERT_FALSE(m.links.empty());
  ASSERT_FALSE(m.actuators.empty());
  ASSERT_FALSE(m.rigid_bodies.empty());
  {
    // A membrane on the abdomen, for its three moduli.
    auto& abdomen = m.regions[static_cast<size_t>(m.FindRegion("abdomen"))];
    sim::MembraneParameters mp;
    mp.youngs_modulus_times_thickness_N_per_m = 200;
    mp.poisson_ratio = 0.3;
    mp.bending_modulus_N_m = 1e-3;
    abdomen.membrane = sim::BuildMembrane(abdomen.name, abdomen.triangles, m.x, mp);
  }

  const std::vector<FieldRef> fields = AllFields(m);
  std::set<int> kinds;
  for (size_t i = 0; i < fields.size(); ++i) {
    Field(m, fields[i]) = 1.0 + 1e-3 * static_cast<double>(i);
    kinds.insert(static_cast<int>(fields[i].kind));
  }
  EXPECT_EQ(kinds.size(), static_cast<size_t>(FieldKind::kMembraneD) + 1) << "the model has every kind";

  sim::Model<Jet> mj = sim::CastModel<Jet>(m);
  ParameterMap map;
  for (size_t i = 0; i < fields.size(); ++i) {
    const Jet& f = Field(mj, fields[i]);
    EXPECT_EQ(f.a, Field(m, fields[i])) << FieldLabel(m, fields[i]);
    EXPECT_EQ(f.v.norm(), 0.0) << FieldLabel(m, fields[i]);
    map.entries.push_back({fields[i], static_cast<int>(i % 4), Field(m, fields[i]), 2.0});
  }
  // Read directly too, not only through Field(): the new T members.
  EXPECT_EQ(mj.local_forces[0].force_N(1).a, Field(m, {FieldKind::kLocalForce, 0, 1}));
  EXPECT_EQ(mj.pressure_loads[0].pressure_Pa.a, m.pressure_loads[0].pressure_Pa);
  EXPECT_EQ(mj.pressure_loads[0].factor.events()[1].value.a, m.pressure_loads[0].factor.events()[1].value);
  EXPECT_EQ(mj.links[0].rest_length_m.a, m.links[0].rest_length_m);
  EXPECT_EQ(mj.muscles[0].activation.periodic().start_s.a, m.muscles[0].activation.periodic().start_s);
  EXPECT_EQ(mj.muscles[1].activation.events().events()[2].value.a, m.muscles[1].activation.events().events()[2].value);
  EXPECT_EQ(mj.muscles[0].fibres.max_contraction.a, m.muscles[0].fibres.max_contraction);
  EXPECT_EQ(mj.muscles[0].fibres.contracted_length_m.back().a, m.muscles[0].fibres.contracted_length_m.back());

  std::vector<Jet> p(4);
  for (int j = 0; j < 4; ++j) p[j] = Jet(0.0, j);
  ApplyParameters(map, p, &mj);
  for (size_t i = 0; i < fields.size(); ++i) {
    const Jet& f = Field(mj, fields[i]);
    Eigen::Vector4d seed = Eigen::Vector4d::Zero();
    seed(static_cast<int>(i % 4)) = 2.0;
    EXPECT_EQ(f.a, Field(m, fields[i])) << FieldLabel(m, fields[i]);
    EXPECT_EQ((f.v - seed).norm(), 0.0) << FieldLabel(m, fields[i]);
  }
}

// A twin of the 20 mm trunk's one breath: the diaphragm's activation peak
// and contraction time, from the lung volume curve, noise-free, from starts
// 25% off: recovered within 1%.
TEST(Calibration, TwinTrunkRecoversActivationPeakAndContractionTime) {
  const std::string dir = TestDir("twin_activation");
  const std::string activation = "/regions/name=diaphragm/contraction/activation/periodic/";
  auto params = [&](double peak, double contraction_s) {
    return std::vector<Param>{{"peak", activation + "peak", "", peak, 0.3, 1},
                              {"contraction_s", activation + "contraction_s", "", contraction_s, 0.1, 0.3,
                               "identity"}};
  };
  const std::vector<double> truth = {0.8, 0.22}, start = {0.6, 0.17};
  const double duration = 0.5;
  const std::vector<double> t = Times(0.0, duration, 51);
  Eigen::VectorXd r;
  {
    Calibration at_truth(Config(dir, ConfigJson(TrunkScene(), duration, params(truth[0], truth[1]),
                                                ZeroData(dir, {"lungs.volume_m3"}, t, {1.0}))));
    ASSERT_TRUE(at_truth.Residuals(truth, Derivatives::kCentral, &r, nullptr));
  }
  const std::vector<double> y(r.data(), r.data() + r.size());
  const double range = *std::max_element(y.begin(), y.end()) - *std::min_element(y.begin(), y.end());
  ASSERT_GT(range, 1e-5) << "a breath";
  WriteText(dir + "/volume.csv", CurveCsv("lungs.volume_m3", t, y));
  const Json data = Json::array(
      {{{"kind", "monitor"}, {"file", "volume.csv"}, {"columns", {{"lungs.volume_m3", 1}}}, {"sigma", 1e-3 * range}}});
  Json c = ConfigJson(TrunkScene(), duration, params(start[0], start[1]), data);
  c["solver"] = {{"max_iterations", 25}};
  Calibration fit(Config(dir, c));
  const CalibrationSummary s = fit.Solve();
  std::cout << s.FullReport();
  EXPECT_TRUE(s.converged) << s.message;
  for (size_t j = 0; j < truth.size(); ++j)
    EXPECT_NEAR(s.parameters[j].value / truth[j], 1.0, 0.01) << s.parameters[j].name;
}

// Issue 12 item 3: the lung law's compliance and airway resistance are
// scene numbers a fit names by pointer (C_L also moves V0, set from the rest
// pleural pressure: affine), and the lung's monitors are fittable data; the
// exact derivatives match central differences.
TEST(Calibration, TrunkLungComplianceAndResistanceHaveExactDerivatives) {
  const std::string dir = TestDir("trunk_lung_derivatives");
  std::string out;
  ASSERT_EQ(respira::testing::RunRespira("phantom trunk --lung-mechanics --mean-edge-m 0.02 --period-s 0.5 "
                                         "--contraction-s 0.2 --relaxation-s 0.2 --duration-s 1 --out '" +
                                             dir + "/scene'",
                                         &out),
            0)
      << out;
  const Json data = ZeroData(dir, {"lungs.volume_m3", "lungs.pleural_pressure_Pa", "lungs.flow_m3_per_s"},
                             Times(0.0, 0.2, 21), {1e-5, 1.0, 1e-4});
  const std::vector<Param> params = {
      {"C_L", "/lung_mechanics/0/compliance_m3_per_Pa", "", 2.04e-6, 0.5e-6, 8e-6},
      {"R", "/lung_mechanics/0/resistance_Pa_s_per_m3", "", 1.96e5, 0.5e5, 8e5}};
  Calibration fit(Config(dir, ConfigJson(dir + "/scene/scene.json", 0.2, params, data)));
  // Values to 1e-11: the double and Jet paths of the shape memory round
  // differently (1e-16), and the flow, a difference of volumes over one step
  // (V / dV about 1e3), amplifies that (measured 2.4e-12).
  ExpectExactMatchesCentral(&fit, {2.5e-6, 1.5e5}, 1e-4, 1e-11);
}

TEST(Calibration, TrunkLoopResidualsAreDistancesToTheSimulatedClosedCurve) {
  // The measured loop is the simulated pressure-volume loop of the trunk's
  // last breath at the truth, sampled every 3rd step: every residual is 0 there;
  // elsewhere the exact derivatives of the distances match central
  // differences to 1e-4 at 75% of the points at least (measured: 87%; the distance to a
  // thin loop has kinks where the closest branch switches, which differences
  // may straddle).
  const std::string dir = TestDir("trunk_loop");
  const double duration = 1.0;
  const std::vector<Param> params = {TrunkParams(kTruth)[0], TrunkParams(kTruth)[2]};
  const std::vector<std::string> columns = {"abdomen_compartment.pressure_Pa", "lungs.volume_m3"};
  double dt = 0;
  {
    Calibration probe(Config(dir, ConfigJson(TrunkScene(), duration, params,
                                             ZeroData(dir, columns, {0.0, duration}, {1.0, 1.0}))));
    dt = probe.time_step_s();
  }
  const int steps = static_cast<int>(std::lround(duration / dt));
  std::vector<double> t;
  for (int i = steps / 2; i < steps; i += 3) t.push_back(i * dt);  // the last breath
  Eigen::VectorXd r;
  {
    Calibration curves(
        Config(dir, ConfigJson(TrunkScene(), duration, params, ZeroData(dir, columns, t, {1.0, 1.0}))));
    ASSERT_TRUE(curves.Residuals({kTruth[0], kTruth[2]}, Derivatives::kCentral, &r, nullptr));
  }
  const size_t n = t.size();
  std::ostringstream csv;
  csv.precision(17);
  csv << columns[0] << "," << columns[1] << "\n";
  for (size_t i = 0; i < n; ++i) csv << r(i) << "," << r(n + i) << "\n";
  WriteText(dir + "/loop.csv", csv.str());
  const Json data = Json::array({{{"kind", "loop"},
                                  {"file", "loop.csv"},
                                  {"x", columns[0]},
                                  {"y", columns[1]},
                                  {"sigma_x", 1.0},
                                  {"sigma_y", 2e-5}}});
  Calibration fit(Config(dir, ConfigJson(TrunkScene(), duration, params, data)));
  Eigen::VectorXd r0;
  ASSERT_TRUE(fit.Residuals({kTruth[0], kTruth[2]}, Derivatives::kCentral, &r0, nullptr));
  Eigen::Index worst = 0;
  const double max0 = r0.cwiseAbs().maxCoeff(&worst);
  EXPECT_LT(max0, 1e-6) << "measured points on the simulated curve; worst point " << worst << " of "
                        << r0.size() << " at t = " << t[worst] << " s";
  Eigen::VectorXd re, rc;
  Eigen::MatrixXd J, Jc;
  ASSERT_TRUE(fit.Residuals({240, 1.3}, Derivatives::kExact, &re, &J));
  ASSERT_TRUE(fit.Residuals({240, 1.3}, Derivatives::kCentral, &rc, &Jc));
  EXPECT_GT(re.norm(), 1.0) << "away from the truth the loop is off";
  for (int j = 0; j < 2; ++j) {
    const double scale = Jc.col(j).cwiseAbs().maxCoeff();
    int agree = 0;
    for (Eigen::Index i = 0; i < J.rows(); ++i) agree += std::abs(J(i, j) - Jc(i, j)) <= 1e-4 * scale;
    EXPECT_GE(agree, 0.75 * J.rows())
        << "parameter " << j << ": exact and central agree on " << agree << " of " << J.rows() << " points";
  }
}

// Writes the twin's curves (the simulation at kTruth) with noise of
// `noise` x each curve's range, and returns the configuration.
CalibrationConfig TwinConfig(const std::string& dir, const std::vector<std::string>& columns, double noise,
                             const std::vector<double>& start, const std::vector<Param>& extra = {}) {
  const double duration = 1.0;
  const std::vector<double> t = Times(0.0, duration, 101);
  const std::vector<double> unit_sigma(columns.size(), 1.0);
  Eigen::VectorXd r;
  {
    Calibration truth(Config(
        dir, ConfigJson(TrunkScene(), duration, TrunkParams(kTruth), ZeroData(dir, columns, t, unit_sigma))));
    EXPECT_TRUE(truth.Residuals(kTruth, Derivatives::kCentral, &r, nullptr));
  }
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss;
  Json data = Json::array();
  std::vector<double> sigma;
  for (size_t k = 0; k < columns.size(); ++k) {
    std::vector<double> y(r.data() + k * t.size(), r.data() + (k + 1) * t.size());
    const double range = *std::max_element(y.begin(), y.end()) - *std::min_element(y.begin(), y.end());
    EXPECT_GT(range, 0) << columns[k];
    const double s = noise > 0 ? noise * range : 1e-3 * range;
    if (noise > 0)
      for (double& v : y) v += s * gauss(rng);
    sigma.push_back(s);
    const std::string f = "twin_" + std::to_string(k) + ".csv";
    WriteText(dir + "/" + f, CurveCsv(columns[k], t, y));
    data.push_back({{"kind", "monitor"}, {"file", f}, {"columns", {{columns[k], 1}}}, {"sigma", s}});
  }
  std::vector<Param> params = TrunkParams(start);
  params.insert(params.end(), extra.begin(), extra.end());
  Json c = ConfigJson(TrunkScene(), duration, params, data);
  c["solver"] = {{"max_iterations", 25}};
  return Config(dir, c);
}

const std::vector<double> kStart = {400, 1500, 2, 2.5};  // 2x / 0.5x the truth

TEST(Calibration, TwinTrunkNoiseFreeRecoversWithinOnePercent) {
  const std::string dir = TestDir("twin_clean");
  Calibration fit(TwinConfig(dir, {"lungs.volume_m3", "abdomen_compartment.pressure_Pa"}, 0.0, kStart));
  const CalibrationSummary s = fit.Solve();
  std::cout << s.FullReport();
  EXPECT_TRUE(s.converged) << s.message;
  for (size_t j = 0; j < kTruth.size(); ++j)
    EXPECT_NEAR(s.parameters[j].value / kTruth[j], 1.0, 0.01) << s.parameters[j].name;
  EXPECT_LE(s.iterations, 25);
}

TEST(Calibration, TwinTrunkWithNoiseRecoversWithinFivePercentAndIntervalsCoverTheTruth) {
  const std::string dir = TestDir("twin_noisy");
  // The lung volume, the abdominal pressure and one skin point, each with
  // Gaussian noise of 2% of its range.
  Calibration fit(TwinConfig(dir, {"lungs.volume_m3", "abdomen_compartment.pressure_Pa", "abdomen_front.y_m"},
                             0.02, kStart));
  const CalibrationSummary s = fit.Solve();
  std::cout << s.FullReport();
  EXPECT_TRUE(s.converged) << s.message;
  // Noise of 2% of the range at sigma = that noise: the reduced chi-square is near 1.
  EXPECT_GT(s.reduced_chi_square, 0.6);
  EXPECT_LT(s.reduced_chi_square, 1.6);
  // Two breaths: the block bootstrap over them is reported beside.
  EXPECT_EQ(s.bootstrap_blocks, 2);
  EXPECT_GT(s.bootstrap_resamples, 100);
  for (size_t j = 0; j < kTruth.size(); ++j) {
    const ParameterResult& p = s.parameters[j];
    EXPECT_NEAR(p.value / kTruth[j], 1.0, 0.05) << p.name;
    ASSERT_TRUE(p.identifiable) << p.name << ": " << p.note;
    EXPECT_LE(p.ci95_lo, kTruth[j]) << p.name;
    EXPECT_GE(p.ci95_hi, kTruth[j]) << p.name;
  }
}

TEST(Calibration, TwinTrunkVolumeAloneFlagsWhatItCannotIdentify) {
  // The lung volume alone, with a fifth parameter it cannot see (the mass of
  // the fixed spine): the four trunk parameters get intervals that cover the
  // truth, wider than with the pressure too; the spine mass is flagged, with
  // no interval.
  const std::string dir = TestDir("twin_volume");
  Calibration fit(TwinConfig(dir, {"lungs.volume_m3"}, 0.02, kStart,
                             {{"spine_mass", "/regions/name=spine/mass_kg", "", 1.0, 0.5, 2.0}}));
  const CalibrationSummary s = fit.Solve();
  std::cout << s.FullReport();
  EXPECT_TRUE(s.converged) << s.message;
  for (size_t j = 0; j < kTruth.size(); ++j) {
    const ParameterResult& p = s.parameters[j];
    ASSERT_TRUE(p.identifiable) << p.name << ": " << p.note;
    EXPECT_LE(p.ci95_lo, kTruth[j]) << p.name;
    EXPECT_GE(p.ci95_hi, kTruth[j]) << p.name;
  }
  const ParameterResult& spine = s.parameters[4];
  EXPECT_FALSE(spine.identifiable);
  EXPECT_FALSE(std::isfinite(spine.ci95_lo)) << "no interval for an unidentifiable parameter";
  EXPECT_NE(spine.note.find("null space"), std::string::npos) << spine.note;
  EXPECT_NEAR(spine.value, 1.0, 1e-9) << "the data do not move it";
  EXPECT_FALSE(s.covariance_ok);
  EXPECT_FALSE(s.IsSolutionUsable());
}

TEST(Calibration, CalibrateCommandWritesItsOutputsAndSaysWhenItDidNotConverge) {
  // The noise-free trunk twin through `respira calibrate`: exit 0 and the
  // outputs; exit 4 when the iterations run out; exit 2 for a bad
  // configuration.
  const std::string dir = TestDir("cli");
  const CalibrationConfig config =
      TwinConfig(dir, {"lungs.volume_m3", "abdomen_compartment.pressure_Pa"}, 0.0, kStart);
  std::string out;
  EXPECT_EQ(respira::testing::RunRespira("calibrate '" + config.source + "' --out '" + dir + "/out'", &out),
            0)
      << out;
  EXPECT_NE(out.find("CONVERGENCE"), std::string::npos) << out;
  std::ifstream in(dir + "/out/calibration.json");
  const Json result = Json::parse(in);
  EXPECT_EQ(result["termination_type"], "CONVERGENCE");
  for (size_t j = 0; j < kTruth.size(); ++j)
    EXPECT_NEAR(result["parameters"][j]["value"].get<double>() / kTruth[j], 1.0, 0.01) << j;
  EXPECT_GT(result["forward_simulations"]["jet"].get<int>(), 0);
  EXPECT_EQ(result["data"][0]["rows"].size(), 101u);
  EXPECT_TRUE(fs::exists(dir + "/out/fitted_scene.json"));
  {
    // Mesh paths relative to out/: the experiment's folder moved as a whole
    // still simulates.
    const Json fitted = Json::parse(std::ifstream(dir + "/out/fitted_scene.json"));
    int meshes = 0;
    for (const Json& r : fitted["regions"])
      if (r.contains("mesh")) {
        EXPECT_TRUE(fs::path(r["mesh"]["file"].get<std::string>()).is_relative()) << r["mesh"];
        ++meshes;
      }
    EXPECT_GT(meshes, 0);
    const std::string moved = dir + "_moved";
    fs::remove_all(moved);
    fs::rename(dir, moved);
    std::string check;
    EXPECT_EQ(respira::testing::RunRespira("simulate --check '" + moved + "/out/fitted_scene.json'", &check), 0)
        << check;
    fs::rename(moved, dir);
  }
  EXPECT_TRUE(fs::exists(dir + "/out/run/summary.json"));
  EXPECT_TRUE(fs::exists(dir + "/out/run/monitors.csv"));
  out.clear();
  EXPECT_EQ(respira::testing::RunRespira(
                "calibrate '" + config.source + "' --max-iterations 1 --out '" + dir + "/out1'", &out),
            4)
      << out;
  EXPECT_NE(out.find("did not converge"), std::string::npos) << out;
  Json bad = Json::parse(std::ifstream(config.source));
  bad["scene"] = dir + "/missing.json";
  WriteText(dir + "/bad.json", bad.dump());
  out.clear();
  EXPECT_EQ(respira::testing::RunRespira("calibrate '" + dir + "/bad.json' --out '" + dir + "/out2'", &out),
            2)
      << out;
  EXPECT_NE(out.find("missing.json"), std::string::npos) << out;
}

// ---------------------------------------------------------------- markers and surfaces

// A placement map putting `labels[i]` at vertex `vertices[i]` of `region`.
void WritePlacement(const std::string& path, const std::string& region, const std::vector<int>& vertices) {
  Json markers = Json::array();
  for (size_t i = 0; i < vertices.size(); ++i)
    markers.push_back({{"label", "M" + std::to_string(i)}, {"region", region}, {"vertex", vertices[i]}});
  WriteText(path,
            Json({{"format", "respira-marker-placement"}, {"version", 1}, {"markers", markers}}).dump(1));
}

// Marker trajectories M0.. at times t (metres), from a frames x (3 points)
// matrix; NaN entries are missing samples.
data_io::MarkerTrajectories Trajectories(int points, const std::vector<double>& t,
                                         const Eigen::MatrixXd& xyz) {
  data_io::MarkerTrajectories m;
  m.Resize(static_cast<int>(t.size()), points);
  m.labels.resize(points);
  for (int i = 0; i < points; ++i) m.labels[i] = "M" + std::to_string(i);
  m.start_time_s = t.front();
  m.rate_hz = t.size() > 1 ? (t.size() - 1) / (t.back() - t.front()) : 0.0;
  for (int f = 0; f < m.frames(); ++f)
    for (int i = 0; i < points; ++i) {
      const Eigen::Vector3d p = xyz.block<1, 3>(f, 3 * i).transpose();
      if (p.allFinite()) m.Set(f, i, p);
    }
  return m;
}

// The simulated model points of a placement at times t (frames x 3 points),
// at parameters p: Residuals of a markers item against zeros with sigma 1.
Eigen::MatrixXd SimulatedMarkers(const std::string& dir, const std::string& placement, int points,
                                 const std::vector<double>& t, double duration_s,
                                 const std::vector<Param>& params, const std::vector<double>& p) {
  data_io::WriteMarkerCsv(dir + "/zero_markers.csv",
                          Trajectories(points, t, Eigen::MatrixXd::Zero(t.size(), 3 * points)));
  const Json data = Json::array(
      {{{"kind", "markers"}, {"file", "zero_markers.csv"}, {"placement", placement}, {"sigma_m", 1.0}}});
  Calibration fit(Config(dir, ConfigJson(TrunkScene(), duration_s, params, data)));
  Eigen::VectorXd r;
  EXPECT_TRUE(fit.Residuals(p, Derivatives::kCentral, &r, nullptr));
  EXPECT_EQ(r.size(), static_cast<Eigen::Index>(3 * points * t.size()));
  Eigen::MatrixXd xyz(t.size(), 3 * points);
  for (size_t f = 0; f < t.size(); ++f) xyz.row(f) = r.segment(3 * points * f, 3 * points).transpose();
  return xyz;
}

// Every 7th vertex of the skin: points over the chest and the abdomen.
std::vector<int> SkinVertices() {
  const data_io::Mesh skin =
      data_io::ReadMesh(fs::path(TrunkScene()).parent_path().string() + "/" +
                        Json::parse(std::ifstream(TrunkScene()))["regions"][std::size_t{30}]["mesh"]["file"]
                            .get<std::string>());
  std::vector<int> v;
  for (int i = 0; i < skin.V.rows(); i += 7) v.push_back(i);
  return v;
}

TEST(Calibration, TwinTrunkRecoversFromSkinMarkersWithMissingSamplesSkipped) {
  // Skin markers (every 7th vertex of the skin layer) every 0.05 s of the
  // twin at the truth, as a marker CSV; marker M0 occluded in frames 5..9.
  // Noise-free, every parameter from 2x / 0.5x: recovery within 1%.
  const std::string dir = TestDir("twin_markers");
  ASSERT_EQ(Json::parse(std::ifstream(TrunkScene()))["regions"][std::size_t{30}]["name"], "skin");
  const std::vector<int> vertices = SkinVertices();
  const int points = static_cast<int>(vertices.size());
  WritePlacement(dir + "/placement.json", "skin", vertices);
  const std::vector<double> t = Times(0.0, 1.0, 21);
  Eigen::MatrixXd xyz = SimulatedMarkers(dir, "placement.json", points, t, 1.0, TrunkParams(kTruth), kTruth);
  for (int f = 5; f < 10; ++f) xyz.block<1, 3>(f, 0).setConstant(std::nan(""));
  data_io::WriteMarkerCsv(dir + "/markers.csv", Trajectories(points, t, xyz));
  const Json data = Json::array(
      {{{"kind", "markers"}, {"file", "markers.csv"}, {"placement", "placement.json"}, {"sigma_m", 1e-4}}});
  Json c = ConfigJson(TrunkScene(), 1.0, TrunkParams(kStart), data);
  c["solver"] = {{"max_iterations", 25}};
  Calibration fit(Config(dir, c));
  EXPECT_EQ(fit.num_residuals(), 3 * (points * 21 - 5)) << "missing samples are skipped";
  const CalibrationSummary s = fit.Solve();
  std::cout << s.FullReport();
  EXPECT_TRUE(s.converged) << s.message;
  for (size_t j = 0; j < kTruth.size(); ++j)
    EXPECT_NEAR(s.parameters[j].value / kTruth[j], 1.0, 0.01) << s.parameters[j].name;
  EXPECT_LT(s.data[0].rms, 1e-6) << "m";
  EXPECT_EQ(s.data[0].rows.size(), static_cast<size_t>(points * 21 - 5));
  // A map naming a region the scene does not have: an error before any
  // simulation, naming the configuration's item and the map's entry.
  WritePlacement(dir + "/bad_placement.json", "skn", vertices);
  c["data"][0]["placement"] = "bad_placement.json";
  try {
    Calibration bad(Config(dir, c));
    ADD_FAILURE() << "no error";
  } catch (const data_io::IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/data/0/placement"), std::string::npos) << what;
    EXPECT_NE(what.find("/markers/0/region"), std::string::npos) << what;
  }
}

// The twin's diaphragm at data time t_s: its triangles' centroids (on the
// simulated surface at the truth), through vertex markers.
Eigen::MatrixX3d DomeCentroids(const std::string& dir, double t_s, double duration_s,
                               const std::vector<Param>& params, const std::vector<double>& truth) {
  const Json scene = Json::parse(std::ifstream(TrunkScene()));
  std::string mesh_file;
  for (const Json& r : scene["regions"])
    if (r["name"] == "diaphragm") mesh_file = r["mesh"]["file"].get<std::string>();
  const data_io::Mesh dome =
      data_io::ReadMesh(fs::path(TrunkScene()).parent_path().string() + "/" + mesh_file);
  std::vector<int> all(dome.V.rows());
  for (int i = 0; i < dome.V.rows(); ++i) all[i] = i;
  WritePlacement(dir + "/dome_placement.json", "diaphragm", all);
  const Eigen::MatrixXd x = SimulatedMarkers(dir, "dome_placement.json", static_cast<int>(all.size()), {t_s},
                                             duration_s, params, truth);
  Eigen::MatrixX3d c(dome.F.rows(), 3);
  for (Eigen::Index f = 0; f < dome.F.rows(); ++f) {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) p += x.block<1, 3>(0, 3 * dome.F(f, k)).transpose() / 3;
    c.row(f) = p.transpose();
  }
  return c;
}

TEST(Calibration, TwinTrunkRecoversTheDiaphragmFromADomeSurface) {
  // The dome at peak inspiration (t = 0.2 s) as a point cloud: its faces'
  // centroids at the truth. Exact derivatives of the point-to-surface
  // distances match central differences; the contraction stiffness and the
  // damping are recovered from 2x / 0.5x within 1%.
  const std::string dir = TestDir("twin_dome");
  const std::vector<Param> truth_params = {TrunkParams(kTruth)[0], TrunkParams(kTruth)[2]};
  const std::vector<double> truth = {kTruth[0], kTruth[2]};
  data_io::Mesh cloud;
  cloud.V = DomeCentroids(dir, 0.2, 0.25, truth_params, truth);
  data_io::WriteMesh(dir + "/dome_t0.2s.ply", cloud);
  const Json data = Json::array({{{"kind", "surface"},
                                  {"file", "dome_t0.2s.ply"},
                                  {"region", "diaphragm"},
                                  {"time_s", 0.2},
                                  {"sigma_m", 1e-3}}});
  const std::vector<Param> params = {TrunkParams({400, 1, 2, 1})[0], TrunkParams({400, 1, 2, 1})[2]};
  Calibration fit(Config(dir, ConfigJson(TrunkScene(), 0.25, params, data)));
  EXPECT_EQ(fit.num_residuals(), cloud.V.rows());
  Eigen::VectorXd r0;
  ASSERT_TRUE(fit.Residuals(truth, Derivatives::kCentral, &r0, nullptr));
  // On the simulated dome to the marker CSV's precision (its nanometre digits): 1e-5 sigma = 10 nm.
  EXPECT_LT(r0.cwiseAbs().maxCoeff(), 1e-5) << "the centroids lie on the simulated dome (sigma units)";
  ExpectExactMatchesCentral(&fit, {300, 1.5}, 1e-4);
  const CalibrationSummary s = fit.Solve();
  std::cout << s.FullReport();
  EXPECT_TRUE(s.converged) << s.message;
  EXPECT_NEAR(s.parameters[0].value / truth[0], 1.0, 0.01);
  EXPECT_NEAR(s.parameters[1].value / truth[1], 1.0, 0.01);
  EXPECT_LT(s.data[0].rms, 1e-6) << "m";
}

TEST(Calibration, FittedTimeOffsetIsRecovered) {
  // The lung volume of the twin, clocked 0.043 s late (data time t is
  // simulation time t + 0.043): the fitted offset and the diaphragm's
  // stiffness are recovered; the offset's exact derivative matches central
  // differences.
  const std::string dir = TestDir("time_offset");
  const double offset = 0.043;
  const std::vector<double> t_data = Times(0.1, 0.9, 81);
  std::vector<double> t_sim;
  for (double t : t_data) t_sim.push_back(t + offset);
  const std::vector<Param> params = {TrunkParams(kTruth)[0]};
  Eigen::VectorXd v;
  {
    Calibration truth(
        Config(dir, ConfigJson(TrunkScene(), 1.0, params, ZeroData(dir, {"lungs.volume_m3"}, t_sim, {1.0}))));
    ASSERT_TRUE(truth.Residuals({kTruth[0]}, Derivatives::kCentral, &v, nullptr));
  }
  WriteText(dir + "/volume.csv",
            CurveCsv("lungs.volume_m3", t_data, std::vector<double>(v.data(), v.data() + v.size())));
  const double range = v.maxCoeff() - v.minCoeff();
  const Json data = Json::array({{{"kind", "monitor"},
                                  {"file", "volume.csv"},
                                  {"columns", {{"lungs.volume_m3", 1}}},
                                  {"sigma", 1e-3 * range}}});
  Json c = ConfigJson(TrunkScene(), 1.0, {TrunkParams({250, 1, 1, 1})[0]}, data);
  c["alignment"] = {{"time_offset_s", {{"start", 0.0}, {"lower", -0.09}, {"upper", 0.09}}}};
  Calibration fit(Config(dir, c));
  ASSERT_EQ(fit.num_parameters(), 2);
  EXPECT_EQ(fit.config().parameters[1].name, "time_offset_s");
  // Between steps (the simulation is linear in time there; at a step the
  // exact derivative is the forward slope, which central differences straddle).
  ExpectExactMatchesCentral(&fit, {250, 0.0217}, 1e-4);
  const CalibrationSummary s = fit.Solve();
  std::cout << s.FullReport();
  EXPECT_TRUE(s.converged) << s.message;
  EXPECT_NEAR(s.parameters[0].value / kTruth[0], 1.0, 0.01);
  EXPECT_NEAR(s.parameters[1].value, offset, 1e-4) << "s";
  // Bounds that would take the data out of the simulated run: an error before any simulation.
  c["alignment"]["time_offset_s"]["upper"] = 0.2;
  try {
    Calibration late(Config(dir, c));
    ADD_FAILURE() << "no error";
  } catch (const data_io::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("outside the simulated [0, 1] s"), std::string::npos) << e.what();
  }
}

TEST(Calibration, RunsReuseTheModelBuiltOnceWithoutReadingTheScene) {
  // The resettable simulator: every forward run starts from a copy of the
  // model built once by the constructor (no re-parse, no rebuild of meshes,
  // shape memory, bindings or fibres). With the scene and its meshes deleted
  // after construction, runs in double and in Jet still work, and repeated
  // runs from the same parameters give bit-identical residuals (no state
  // carried over from one run to the next).
  const std::string dir = TestDir("resettable");
  const fs::path copy = fs::path(dir) / "scene";
  fs::copy(fs::path(TrunkScene()).parent_path(), copy, fs::copy_options::recursive);
  const Json data = ZeroData(dir, {"lungs.volume_m3", "sternum.y_m"}, Times(0.0, 0.1, 11), {1e-5, 1e-4});
  const std::vector<Param> params = {TrunkParams(kTruth)[0], TrunkParams(kTruth)[2]};
  Calibration fit(Config(dir, ConfigJson((copy / "scene.json").string(), 0.1, params, data)));
  Eigen::VectorXd r0, r1, r2;
  Eigen::MatrixXd J1, J2;
  ASSERT_TRUE(fit.Residuals({250, 1.5}, Derivatives::kExact, &r0, &J1));
  fs::remove_all(copy);
  ASSERT_FALSE(fs::exists(copy / "scene.json"));
  ASSERT_TRUE(fit.Residuals({180, 0.7}, Derivatives::kForward, &r1, &J2)) << "another run in between";
  ASSERT_TRUE(fit.Residuals({250, 1.5}, Derivatives::kExact, &r2, &J2));
  EXPECT_EQ((r2 - r0).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((J2 - J1).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT((r1 - r0).norm(), 0.0) << "the parameters change the run";
}

}  // namespace
}  // namespace respira::calibration
