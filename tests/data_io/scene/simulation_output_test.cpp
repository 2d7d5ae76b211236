// Simulation outputs: monitors.csv (header, rows, precision), frames and the
// .pvd (physical times), summary.json, atomic naming, and an unstable run.
#include "respira/data_io/simulation_output.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/data_io/run_directory.h"
#include "respira/data_io/scene.h"
#include "scene_test_util.h"

namespace respira::data_io {
namespace {

using Json = nlohmann::json;
namespace fs = std::filesystem;

// 162-node incompressible elastic ball pushed on one node, from a scene.
Scene BallScene(double k_N_per_m, double time_step_s, double duration_s) {
  Json j = Json::parse(R"({
      "format": "respira-scene", "version": 1,
      "simulation": {"time_step_s": 1e-3, "duration_s": 1, "monitor_every_n_steps": 4, "frame_every_n_steps": 6},
      "environment": {"gravity_m_per_s2": [0, 0, -9.81]},
      "regions": [{"name": "ball", "mesh": null, "mass_kg": 0.1, "k_elasticity_N_per_m": 100,
                   "damping_N_s_per_m": 0.002, "closed": true}],
      "compartments": [{"name": "ball", "regions": ["ball"]}],
      "loads": [{"type": "local_force", "elements": {"region": "ball", "vertices": [0]}, "force_N": [-0.05, 0, 0]}],
      "monitors": {"track": [{"name": "tip", "region": "ball", "vertex": 0}]}
    })");
  j["regions"][0]["mesh"] = testing::InlineMesh(testing::Icosphere(2, 0.05, LengthUnit::kMetre));
  j["regions"][0]["k_elasticity_N_per_m"] = k_N_per_m;
  j["simulation"]["time_step_s"] = time_step_s;
  j["simulation"]["duration_s"] = duration_s;
  return ParseScene(j.dump(), "ball.json", "");
}

std::vector<std::vector<std::string>> ReadCsv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string c;
    while (std::getline(s, c, ',')) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

struct BallRun {
  sim::SimulationSummary summary;
  std::vector<std::string> columns;
  int64_t steps = 0;
  bool partial_seen_during_run = false;
  bool final_seen_during_run = false;
};

BallRun RunBall(Scene& scene, const std::string& dir) {
  SimulationOutput out(dir, scene.options.monitor_every_n_steps, scene.frame_every_n_steps);
  sim::SimulationOptions o = scene.options;
  o.monitor_every_n_steps = SimulationOutput::ObserverInterval(o.monitor_every_n_steps, scene.frame_every_n_steps);
  sim::Simulator<double> s(&scene.model, o);
  BallRun run;
  run.summary = s.Run([&](const sim::Simulator<double>& sim) {
    out.Observe(sim);
    run.partial_seen_during_run |= fs::exists(dir + "/monitors.csv.partial");
    run.final_seen_during_run |= fs::exists(dir + "/monitors.csv");
    return true;
  });
  out.Finish(s, run.summary, scene.source);
  run.columns = s.MonitorColumns();
  run.steps = s.steps();
  return run;
}

// Frames for ParaView users: region_id per triangle with the region names and
// kinds as field data (to threshold one region out), compressed, in metres;
// float32 points on request (the scene's output.frame_point_precision).
TEST(SimulationOutput, FramesCarryRegionIdsKindsAndUnits) {
  Json j = Json::parse(R"({
      "format": "respira-scene", "version": 1,
      "simulation": {"time_step_s": 5e-4, "duration_s": 0.002, "frame_every_n_steps": 2},
      "regions": [{"name": "ball", "mesh": null, "mass_kg": 0.1, "k_elasticity_N_per_m": 100, "closed": true},
                  {"name": "bone", "kind": "rigid", "mesh": null, "mass_kg": 0.05, "rigid": {"motion": "fixed"}}],
      "output": {"frame_point_precision": "float32"}
    })");
  j["regions"][0]["mesh"] = testing::InlineMesh(testing::Icosphere(2, 0.05, LengthUnit::kMetre));  // 320 triangles
  Mesh bone = testing::Icosphere(1, 0.02, LengthUnit::kMetre);  // 80 triangles
  bone.V.col(0).array() += 0.3;
  j["regions"][1]["mesh"] = testing::InlineMesh(bone);
  for (bool float32 : {false, true}) {
    j["output"]["frame_point_precision"] = float32 ? "float32" : "float64";
    Scene scene = ParseScene(j.dump(), "two.json", "");
    ASSERT_EQ(scene.frame_points_float32, float32);
    testing::ScratchDir dir(float32 ? "sim_output_f32" : "sim_output_f64");
    SimulationOutput out(dir.path(), 0, scene.frame_every_n_steps);
    out.SetFramePointsFloat32(scene.frame_points_float32);
    sim::SimulationOptions o = scene.options;
    o.monitor_every_n_steps = SimulationOutput::ObserverInterval(0, scene.frame_every_n_steps);
    sim::Simulator<double> s(&scene.model, o);
    const auto summary = s.Run([&](const sim::Simulator<double>& sim) {
      out.Observe(sim);
      return true;
    });
    out.Finish(s, summary, scene.source);
    const std::string file = dir / "frames/frame_000000.vtp";
    const PolyDataFrame fr = ReadPolyDataFrame(file);
    ASSERT_EQ(fr.F.rows(), 400);
    ASSERT_EQ(fr.cell_data.size(), 1u);
    EXPECT_EQ(fr.cell_data[0].name, "region_id");
    ASSERT_EQ(fr.cell_data[0].values.size(), 400);
    EXPECT_EQ(fr.cell_data[0].values.head(320).minCoeff(), 0);
    EXPECT_EQ(fr.cell_data[0].values.head(320).maxCoeff(), 0);
    EXPECT_EQ(fr.cell_data[0].values.tail(80).minCoeff(), 1);
    EXPECT_EQ(fr.cell_data[0].values.tail(80).maxCoeff(), 1);
    std::map<std::string, std::vector<std::string>> fields;
    for (const auto& f : fr.field_strings) fields[f.name] = f.values;
    EXPECT_EQ(fields["region_name"], (std::vector<std::string>{"ball", "bone"}));
    EXPECT_EQ(fields["region_kind"], (std::vector<std::string>{"elastic", "rigid"}));
    EXPECT_EQ(fields["units"], (std::vector<std::string>{"m"}));
    const std::string raw = ReadFileToString(file);
    EXPECT_NE(raw.find("compressor=\"vtkZLibDataCompressor\""), std::string::npos);
    // The points' DataArray is the first one after <Points>.
    const size_t points = raw.find("<Points>");
    ASSERT_NE(points, std::string::npos);
    const std::string type = raw.substr(raw.find("type=\"", points) + 6, 7);
    EXPECT_EQ(type, float32 ? "Float32" : "Float64");
    // Frame 0 is the rest state: exact in float64, within float32 rounding.
    const double tol = float32 ? 0.35 * 6e-8 : 0.0;
    EXPECT_LE((fr.V_m.transpose() - scene.model.x_rest).cwiseAbs().maxCoeff(), tol);
  }
  j["output"]["frame_point_precision"] = "float16";
  try {
    ParseScene(j.dump(), "two.json", "");
    ADD_FAILURE() << "float16 accepted";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/output/frame_point_precision"), std::string::npos) << e.what();
  }
}

TEST(SimulationOutput, ObserverIntervalIsTheGcd) {
  EXPECT_EQ(SimulationOutput::ObserverInterval(4, 6), 2);
  EXPECT_EQ(SimulationOutput::ObserverInterval(10, 50), 10);
  EXPECT_EQ(SimulationOutput::ObserverInterval(0, 7), 7);
  EXPECT_EQ(SimulationOutput::ObserverInterval(5, -1), 5);
  EXPECT_EQ(SimulationOutput::ObserverInterval(0, 0), 0);
}

TEST(SimulationOutput, MonitorsFramesPvdAndSummary) {
  testing::ScratchDir dir("sim_output");
  Scene scene = BallScene(100, 5e-4, 0.0105);  // 21 steps
  const BallRun run = RunBall(scene, dir.path());
  ASSERT_EQ(run.summary.termination_type, sim::TerminationType::kCompleted);
  ASSERT_EQ(run.steps, 21);
  EXPECT_TRUE(run.partial_seen_during_run);
  EXPECT_FALSE(run.final_seen_during_run);  // the final name appears only when complete
  EXPECT_FALSE(fs::exists(dir / "monitors.csv.partial"));

  // monitors.csv: header = MonitorColumns, rows at steps 0, 4, ..., 20 and the last (21).
  const auto rows = ReadCsv(dir / "monitors.csv");
  ASSERT_EQ(rows.size(), 1u + 7u);
  EXPECT_EQ(rows[0], run.columns);
  EXPECT_EQ(rows[0][0], "time_s");
  const std::vector<double> times = {0, 2e-3, 4e-3, 6e-3, 8e-3, 1e-2, 1.05e-2};
  const size_t vol = std::find(rows[0].begin(), rows[0].end(), "ball.volume_m3") - rows[0].begin();
  ASSERT_LT(vol, rows[0].size());
  const double v0 = std::stod(rows[1][vol]);
  for (size_t r = 1; r < rows.size(); ++r) {
    ASSERT_EQ(rows[r].size(), run.columns.size());
    EXPECT_NEAR(std::stod(rows[r][0]), times[r - 1], 1e-15);
    EXPECT_NEAR(std::stod(rows[r][vol]) / v0, 1.0, 1e-9);
  }
  // Full precision ("%.17g"): the last row holds the final state to the bit.
  const size_t tip_x = std::find(rows[0].begin(), rows[0].end(), "tip.x_m") - rows[0].begin();
  EXPECT_EQ(std::stod(rows.back()[tip_x]), scene.model.x(0, 0));

  // Frames at steps 0, 6, 12, 18 and the last (21), with their times in the .pvd.
  const auto pvd = ReadPvd(dir / "simulation.pvd");
  ASSERT_EQ(pvd.size(), 5u);
  const std::vector<double> frame_times = {0, 3e-3, 6e-3, 9e-3, 1.05e-2};
  for (size_t i = 0; i < pvd.size(); ++i) {
    EXPECT_NEAR(pvd[i].time_s, frame_times[i], 1e-15);
    char name[64];
    std::snprintf(name, sizeof name, "frames/frame_%06zu.vtp", i);
    EXPECT_EQ(pvd[i].file, name);
  }
  const PolyDataFrame last = ReadPolyDataFrame(dir / pvd.back().file);
  ASSERT_EQ(last.V_m.rows(), 162);
  EXPECT_EQ(last.F.rows(), 320);
  EXPECT_TRUE(last.V_m.transpose().isApprox(scene.model.x, 1e-15));
  ASSERT_GE(last.point_data.size(), 2u);
  EXPECT_EQ(last.point_data[0].name, "velocity_m_per_s");
  EXPECT_TRUE(last.point_data[0].values.transpose().isApprox(scene.model.v, 1e-15));
  EXPECT_NEAR(last.time_s, 1.05e-2, 1e-15);

  // summary.json
  const Json s = Json::parse(ReadFileToString(dir / "summary.json"));
  EXPECT_EQ(s["steps"], 21);
  EXPECT_EQ(s["nodes"], 162);
  EXPECT_EQ(s["termination_type"], "completed");
  EXPECT_TRUE(s["stop_reason"].is_null());
  EXPECT_DOUBLE_EQ(s["time_step_s"].get<double>(), 5e-4);
  EXPECT_NEAR(s["simulated_time_s"].get<double>(), 0.0105, 1e-15);
  EXPECT_GE(s["wall_time_s"].get<double>(), 0.0);
  // Stepping alone, and the whole run with its sampling and writing.
  EXPECT_EQ(s["step_wall_time_s"].get<double>(), s["wall_time_s"].get<double>());
  EXPECT_GT(s["total_wall_time_s"].get<double>(), s["step_wall_time_s"].get<double>());
  EXPECT_GT(s["critical_time_step_s"].get<double>(), 5e-4);
  EXPECT_TRUE(s["warnings"].empty());
  EXPECT_NEAR(s["final_volumes_m3"]["compartments"]["ball"].get<double>() / v0, 1.0, 1e-9);
  EXPECT_EQ(std::stod(rows.back()[vol]), s["final_volumes_m3"]["compartments"]["ball"].get<double>());
  EXPECT_EQ(s["final_volumes_m3"]["regions"]["ball"].get<double>(),
            s["final_volumes_m3"]["compartments"]["ball"].get<double>());
  EXPECT_EQ(s["outputs"]["frames"], 5);
  EXPECT_EQ(s["outputs"]["monitor_rows"], 7);
  EXPECT_EQ(s["scene"], "ball.json");
}

TEST(SimulationOutput, UnstableRunKeepsMonitorsAndWritesStopReason) {
  testing::ScratchDir dir("sim_output_unstable");
  Scene scene = BallScene(1e5, 5e-3, 1.0);  // far beyond the explicit limit
  const BallRun run = RunBall(scene, dir.path());
  ASSERT_EQ(run.summary.termination_type, sim::TerminationType::kUnstable);
  const Json s = Json::parse(ReadFileToString(dir / "summary.json"));
  EXPECT_EQ(s["termination_type"], "unstable");
  EXPECT_FALSE(s["solution_usable"].get<bool>());
  ASSERT_TRUE(s["stop_reason"].is_object());
  EXPECT_EQ(s["stop_reason"]["step"], run.summary.stop.step);
  EXPECT_EQ(s["stop_reason"]["region"], "ball");
  EXPECT_GT(s["stop_reason"]["suggested_time_step_s"].get<double>(), 0.0);
  EXPECT_LT(s["stop_reason"]["suggested_time_step_s"].get<double>(), s["critical_time_step_s"].get<double>());
  EXPECT_FALSE(s["warnings"].empty());
  // The monitors end at the last good step (the state the model was left in).
  const auto rows = ReadCsv(dir / "monitors.csv");
  ASSERT_GE(rows.size(), 2u);
  EXPECT_NEAR(std::stod(rows.back()[0]), s["stop_reason"]["time_s"].get<double>(), 1e-12);
  for (size_t r = 1; r < rows.size(); ++r)
    for (const std::string& c : rows[r]) EXPECT_TRUE(std::isfinite(std::stod(c))) << c;
}

TEST(SimulationOutput, AbandonedRunLeavesNoFinalFiles) {
  testing::ScratchDir dir("sim_output_abandoned");
  Scene scene = BallScene(100, 5e-4, 0.005);
  {
    SimulationOutput out(dir.path(), 2, 5);
    sim::Simulator<double> s(&scene.model, scene.options);
    out.Observe(s);
    EXPECT_TRUE(fs::exists(dir / "monitors.csv.partial"));
    // destroyed without Finish, as when an exception unwinds the run
  }
  EXPECT_FALSE(fs::exists(dir / "monitors.csv"));
  EXPECT_FALSE(fs::exists(dir / "monitors.csv.partial"));
  EXPECT_FALSE(fs::exists(dir / "summary.json"));
}

// A shorter run replacing a longer one through a RunDirectory: none of the
// longer run's frames or summary linger, and a user's file is never removed
// (it used to be, when its name matched frames/frame_*.vtp).
TEST(SimulationOutput, ReplacingALongerRunLeavesNoStaleFrames) {
  testing::ScratchDir root("sim_output_replace");
  const std::string run = root / "run";
  auto run_into = [&](double duration_s, bool force) {
    Scene scene = BallScene(100, 5e-4, duration_s);
    RunDirectory dir(run, {force, "test", "test"});
    RunBall(scene, dir.staging());
    dir.Commit();
  };
  run_into(0.01, false);  // 20 steps, a frame every 6: frames 0..4
  ASSERT_TRUE(fs::exists(run + "/frames/frame_000004.vtp"));
  std::ofstream(run + "/frames/frame_000099.vtp") << "the user's";
  EXPECT_THROW(run_into(0.0025, false), IoError);  // a file respira did not write
  ASSERT_TRUE(fs::exists(run + "/frames/frame_000004.vtp")) << "the earlier run stays intact";
  run_into(0.0025, true);  // 5 steps: frames 0, 1
  EXPECT_TRUE(fs::exists(run + "/frames/frame_000001.vtp"));
  EXPECT_FALSE(fs::exists(run + "/frames/frame_000002.vtp"));
  EXPECT_FALSE(fs::exists(run + "/frames/frame_000004.vtp"));
  std::ifstream kept(run + "/frames/frame_000099.vtp");
  std::string text;
  std::getline(kept, text);
  EXPECT_EQ(text, "the user's");
  const Json summary = Json::parse(ReadFileToString(run + "/summary.json"));
  EXPECT_EQ(summary["steps"], 5);
  EXPECT_EQ(summary["outputs"]["frames"], 2);
}

}  // namespace
}  // namespace respira::data_io
