// `respira phantom sphere` and `respira simulate`, end to end: the built
// program is run (RESPIRA_CLI) and its exit codes, messages and files checked.
#include <gtest/gtest.h>

#include "apps/cli_test_util.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#ifndef RESPIRA_CLI
#error "the CLI tests need RESPIRA_CLI (the path of the respira program)"
#endif

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

struct Result {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

Result RunCli(const std::string& args) {
  Result r;
  r.exit_code = respira::testing::RunRespira(args, &r.output);
  return r;
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() /
            ("respira_cli_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
             std::to_string(::getpid())))
               .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string Path(const std::string& name) const { return dir_ + "/" + name; }
  static std::string Read(const std::string& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  // Column `name` of a monitors.csv, all rows.
  static std::vector<double> Column(const std::string& csv_path, const std::string& name) {
    return respira::testing::ReadCsv(csv_path).Column(name);
  }
  std::string dir_;
};

TEST_F(Cli, PhantomSphere642SimulatesEndToEnd) {
  const Result phantom = RunCli("phantom sphere --nodes 642 --out '" + Path("sphere") + "'");
  ASSERT_EQ(phantom.exit_code, 0) << phantom.output;
  ASSERT_TRUE(fs::exists(Path("sphere/scene.json")));
  ASSERT_TRUE(fs::exists(Path("sphere/sphere.ply")));
  const Json scene = Json::parse(Read(Path("sphere/scene.json")));
  EXPECT_EQ(scene["regions"][0]["mesh"]["units"], "m");  // issue 8 item 6: every phantom writes metres
  const double dt = scene["simulation"]["time_step_s"].get<double>();
  EXPECT_GT(dt, 0.0);

  // The default phantom at its default time step: completes, guard silent.
  const Result run = RunCli("simulate '" + Path("sphere/scene.json") + "' --out '" + Path("run") + "'");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find(Path("run") + "/monitors.csv"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("100% "), std::string::npos) << "plain progress lines when not on a terminal";
  EXPECT_EQ(run.output.find("warning"), std::string::npos) << run.output;
  for (const char* f : {"monitors.csv", "simulation.pvd", "summary.json", "frames/frame_000000.vtp"})
    EXPECT_TRUE(fs::exists(Path("run/") + f)) << f;
  EXPECT_FALSE(fs::exists(Path("run/monitors.csv.partial")));

  const Json s = Json::parse(Read(Path("run/summary.json")));
  const double duration = scene["simulation"]["duration_s"].get<double>();
  EXPECT_EQ(s["termination_type"], "completed");
  EXPECT_TRUE(s["stop_reason"].is_null());
  EXPECT_EQ(s["nodes"], 642);
  EXPECT_EQ(s["steps"].get<int64_t>(), std::llround(duration / dt));
  EXPECT_NEAR(s["simulated_time_s"].get<double>(), duration, 1e-12);
  EXPECT_GT(s["wall_time_s"].get<double>(), 0.0);
  EXPECT_GE(s["critical_time_step_s"].get<double>(), 2 * dt);  // the phantom's margin
  EXPECT_TRUE(s["warnings"].empty());
  const double v_end = s["final_volumes_m3"]["compartments"]["sphere"].get<double>();
  const double v_target = s["target_volumes_m3"]["sphere"].get<double>();
  EXPECT_NEAR(v_end / v_target, 1.0, 1e-9);
  // The volume is that of a 50 mm sphere (inscribed polyhedron, within 1%).
  EXPECT_NEAR(v_target, 4.0 / 3 * M_PI * 0.05 * 0.05 * 0.05, 0.01 * v_target);

  // Every monitor sample keeps the volume, while the push really moved the patch.
  const auto volume = Column(Path("run/monitors.csv"), "sphere.volume_m3");
  ASSERT_EQ(static_cast<int>(volume.size()), s["outputs"]["monitor_rows"].get<int>());
  ASSERT_GT(volume.size(), 100u);
  for (double v : volume) ASSERT_NEAR(v / v_target, 1.0, 1e-9);
  const auto pushed = Column(Path("run/monitors.csv"), "pushed.x_m");
  const auto centroid = Column(Path("run/monitors.csv"), "sphere.centroid_x_m");
  ASSERT_EQ(pushed.size(), volume.size());
  double indentation = 0;
  for (size_t i = 0; i < pushed.size(); ++i)
    indentation = std::max(indentation, (pushed[0] - centroid[0]) - (pushed[i] - centroid[i]));
  EXPECT_GT(indentation, 1e-3);  // m
  EXPECT_LT(indentation, 0.02);
  const std::string pvd = Read(Path("run/simulation.pvd"));
  EXPECT_NE(pvd.find("timestep=\"0\""), std::string::npos) << pvd.substr(0, 400);
}

TEST_F(Cli, PhantomSphere2562IsStableAtItsDefaultTimeStep) {
  ASSERT_EQ(RunCli("phantom sphere --nodes 2562 --out '" + Path("s") + "'").exit_code, 0);
  // Through the ramp of the push (0.1 s to 0.3 s).
  const Result run = RunCli("simulate '" + Path("s/scene.json") + "' --out '" + Path("run") + "' --duration-s 0.3");
  EXPECT_EQ(run.exit_code, 0) << run.output;
  const Json s = Json::parse(Read(Path("run/summary.json")));
  EXPECT_EQ(s["termination_type"], "completed");
  EXPECT_EQ(s["nodes"], 2562);
}

TEST_F(Cli, PhantomRejectsNodeCountsThatAreNoIcosphere) {
  const Result r = RunCli("phantom sphere --nodes 1000 --out '" + Path("x") + "'");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("1000 is not one of them (valid: 12, 42, 162, 642, 2562, 10242, 40962"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(Path("x/scene.json")));
}

TEST_F(Cli, UnstableRunExitsWithCode3AndKeepsMonitors) {
  ASSERT_EQ(RunCli("phantom sphere --nodes 642 --out '" + Path("s") + "'").exit_code, 0);
  const Result run =
      RunCli("simulate '" + Path("s/scene.json") + "' --out '" + Path("run") + "' --time-step-s 0.004 --duration-s 1");
  EXPECT_EQ(run.exit_code, 3) << run.output;
  EXPECT_NE(run.output.find("warning: time step 0.004 s exceeds the explicit stability limit"), std::string::npos)
      << run.output;
  EXPECT_NE(run.output.find("stopped early (unstable)"), std::string::npos) << run.output;
  const Json s = Json::parse(Read(Path("run/summary.json")));
  EXPECT_EQ(s["termination_type"], "unstable");
  ASSERT_TRUE(s["stop_reason"].is_object()) << s.dump(2);
  EXPECT_EQ(s["stop_reason"]["region"], "sphere");
  const double stop_time = s["stop_reason"]["time_s"].get<double>();
  const double suggested = s["stop_reason"]["suggested_time_step_s"].get<double>();
  EXPECT_GT(suggested, 0.0);
  EXPECT_LT(suggested, s["critical_time_step_s"].get<double>());
  EXPECT_FALSE(s["warnings"].empty());
  // Monitors up to the last good step.
  const auto time = Column(Path("run/monitors.csv"), "time_s");
  ASSERT_GE(time.size(), 2u);
  EXPECT_NEAR(time.back(), stop_time, 1e-12);
  EXPECT_EQ(static_cast<int>(time.size()), s["outputs"]["monitor_rows"].get<int>());
  // The suggested time step works.
  char dt[32];
  std::snprintf(dt, sizeof dt, "%.17g", suggested);
  const Result again = RunCli("simulate '" + Path("s/scene.json") + "' --out '" + Path("run2") +
                           "' --duration-s 0.05 --time-step-s " + dt);
  EXPECT_EQ(again.exit_code, 0) << again.output;
}

TEST_F(Cli, MissingSceneFileIsAClearError) {
  const Result r = RunCli("simulate '" + Path("nope.json") + "' --out '" + Path("run") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("respira: error: " + Path("nope.json") + ": no such file"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(Path("run/summary.json")));
}

TEST_F(Cli, BadSceneNamesTheJsonPointer) {
  ASSERT_EQ(RunCli("phantom sphere --nodes 642 --out '" + Path("s") + "'").exit_code, 0);
  Json scene = Json::parse(Read(Path("s/scene.json")));
  scene["regions"][0]["mass_kg"] = "heavy";
  std::ofstream(Path("bad.json")) << scene.dump(2);
  const Result r = RunCli("simulate '" + Path("bad.json") + "' --out '" + Path("run") + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find(Path("bad.json") + ": /regions/0/mass_kg: expected a number, got string"),
            std::string::npos)
      << r.output;
}

TEST_F(Cli, OverridesAndOutputDirectoryFromTheScene) {
  ASSERT_EQ(RunCli("phantom sphere --nodes 642 --out '" + Path("s") + "' --duration-s 0.5").exit_code, 0);
  Json scene = Json::parse(Read(Path("s/scene.json")));
  EXPECT_DOUBLE_EQ(scene["simulation"]["duration_s"].get<double>(), 0.5);
  scene["output"] = {{"directory", "from_scene"}};
  std::ofstream(Path("s/with_output.json")) << scene.dump(2);
  // No --out: the scene's output.directory, relative to the scene file.
  const Result r = RunCli("simulate '" + Path("s/with_output.json") + "' --duration-s 0.01 --time-step-s 5e-4 --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json s = Json::parse(Read(Path("s/from_scene/summary.json")));
  EXPECT_EQ(s["steps"], 20);
  EXPECT_DOUBLE_EQ(s["time_step_s"].get<double>(), 5e-4);
  EXPECT_EQ(s["threads"], 2);
}

}  // namespace
