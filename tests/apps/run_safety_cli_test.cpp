// Run safety of the command line, end to end on the built program
// (RESPIRA_CLI): one exit-code table, --version, output directories replaced
// as a whole (manifest, --force), SIGTERM mid-run, odd durations, projected
// output sizes and `simulate --check`.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "apps/cli_test_util.h"
#include "respira/data_io/nifti.h"
#include "test_files.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using respira::testing::ReadText;
using respira::testing::ReadCsv;

class RunSafety : public respira::testing::CliTempDir {
 protected:
  RunSafety() : CliTempDir("respira_run_safety_") {}
  void SetUp() override {
    CliTempDir::SetUp();
    fs::create_directories(dir_);
  }
  std::string Path(const std::string& name) const { return dir_ + "/" + name; }
  int Cli(const std::string& args, std::string* output) { return respira::testing::RunRespira(args, output); }
  // The 642-node sphere phantom (a scene of 0.5 s) in DIR/s.
  void MakeSphere() {
    std::string out;
    ASSERT_EQ(Cli("phantom sphere --nodes 642 --duration-s 0.5 --out '" + Path("s") + "'", &out), 0) << out;
  }
  // Entries of the temporary directory whose name marks a staging directory.
  std::vector<std::string> StagingDirs() const {
    std::vector<std::string> v;
    for (const auto& e : fs::directory_iterator(dir_))
      if (e.path().filename().string().find(".respira-staging-") != std::string::npos)
        v.push_back(e.path().string());
    return v;
  }
};

TEST_F(RunSafety, VersionPrintsVersionAndCommit) {
  std::string out;
  EXPECT_EQ(Cli("--version", &out), 0) << out;
  EXPECT_EQ(out.rfind("respira 0.1.0 (git ", 0), 0u) << out;
  EXPECT_NE(out.find(")"), std::string::npos) << out;
}

TEST_F(RunSafety, UsageErrorsExit2NotCli11Codes) {
  for (const char* args :
       {"", "simulate", "simulate x.json --no-such-option", "info", "simulate --duration-s abc x"}) {
    std::string out;
    EXPECT_EQ(Cli(args, &out), 2) << "respira " << args << "\n" << out;
  }
  std::string help;
  EXPECT_EQ(Cli("--help", &help), 0) << help;
  EXPECT_NE(help.find("Exit codes: 0 success; 1 internal error; 2 bad input or usage"), std::string::npos)
      << help;
}

TEST_F(RunSafety, UnknownPhantomAndCommandNameTheChoices) {
  std::string out;
  EXPECT_EQ(Cli("phantom foo", &out), 2) << out;
  EXPECT_NE(
      out.find("respira: error: unknown phantom 'foo'; expected one of sphere, rbc, trunk, complex-object, "
               "biceps"),
      std::string::npos)
      << out;
  out.clear();
  EXPECT_EQ(Cli("frobnicate", &out), 2) << out;
  EXPECT_NE(out.find("unknown command 'frobnicate'; expected one of simulate, phantom, info, import-mri"),
            std::string::npos)
      << out;
}

TEST_F(RunSafety, ZeroStepRunIsAnError) {
  MakeSphere();
  std::string out;
  EXPECT_EQ(Cli("simulate '" + Path("s/scene.json") + "' --out '" + Path("run") +
                    "' --time-step-s 1 --duration-s 0.01",
                &out),
            2)
      << out;
  EXPECT_NE(out.find("duration_s = 0.01 s is less than half the time step of 1 s: the run would do 0 steps"),
            std::string::npos)
      << out;
  EXPECT_FALSE(fs::exists(Path("run")));
}

TEST_F(RunSafety, DurationNotAMultipleOfTheStepWarnsWhatRuns) {
  MakeSphere();
  std::string out;
  ASSERT_EQ(Cli("simulate '" + Path("s/scene.json") + "' --out '" + Path("run") +
                    "' --time-step-s 0.0004 --duration-s 0.001",
                &out),
            0)
      << out;
  // 0.001 / 0.0004 = 2.5, rounded to 3 steps: 0.0012 s.
  EXPECT_NE(
      out.find("warning: duration_s = 0.001 s is not a whole number of time steps of 0.0004 s: running 3 "
               "steps, to t = 0.0012 s"),
      std::string::npos)
      << out;
  const Json s = Json::parse(ReadText(Path("run/summary.json")));
  EXPECT_EQ(s["steps"], 3);
  EXPECT_NEAR(s["simulated_time_s"].get<double>(), 0.0012, 1e-15);
  EXPECT_EQ(s["warnings"][0].get<std::string>().rfind("duration_s = 0.001 s", 0), 0u) << s["warnings"];
}

TEST_F(RunSafety, CompartmentWithAllElementsFixedIsABuildError) {
  MakeSphere();
  Json scene = Json::parse(ReadText(Path("s/scene.json")));
  scene["constraints"] =
      Json::array({{{"type", "fixed"}, {"name", "all"}, {"elements", {{"region", "sphere"}}}}});
  scene["loads"] = Json::array();
  std::ofstream(Path("s/fixed.json")) << scene.dump(2);
  std::string out;
  EXPECT_EQ(Cli("simulate '" + Path("s/fixed.json") + "' --out '" + Path("run") + "'", &out), 2) << out;
  EXPECT_NE(out.find("compartment 'sphere': all 642 of its elements are fixed"), std::string::npos) << out;
  EXPECT_EQ(out.find("no real solution"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(Path("run")));
}

TEST_F(RunSafety, HugeRunFailsFastWithItsProjectedSize) {
  MakeSphere();
  std::string out;
  // 1e11 steps: a frame every few steps of 642 nodes (~96 kB each): hundreds of TB.
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(Cli("simulate '" + Path("s/scene.json") + "' --out '" + Path("run") +
                    "' --duration-s 1e8 --time-step-s 1e-3",
                &out),
            2)
      << out;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(60)) << "it must not run";
  EXPECT_NE(out.find("100000000000 steps"), std::string::npos) << out;
  EXPECT_NE(out.find("projected output: "), std::string::npos) << out;
  EXPECT_NE(out.find("more than --max-output-gb 1 GB allows"), std::string::npos) << out;
  EXPECT_TRUE(out.find(" TB,") != std::string::npos || out.find(" PB,") != std::string::npos) << out;
  EXPECT_FALSE(fs::exists(Path("run")));
}

TEST_F(RunSafety, ProjectedSizeMatchesWhatIsWritten) {
  MakeSphere();
  std::string out;
  ASSERT_EQ(
      Cli("simulate '" + Path("s/scene.json") + "' --out '" + Path("run") + "' --duration-s 0.05", &out), 0)
      << out;
  const size_t at = out.find("projected output: ");
  ASSERT_NE(at, std::string::npos) << out;
  const Json s = Json::parse(ReadText(Path("run/summary.json")));
  // "projected output: R monitor rows (...), F frame(s) of up to ..."
  long long rows = 0, frames = 0;
  ASSERT_EQ(std::sscanf(out.c_str() + at, "projected output: %lld monitor rows", &rows), 1);
  const size_t comma = out.find("), ", at);
  ASSERT_EQ(std::sscanf(out.c_str() + comma + 3, "%lld frame", &frames), 1);
  EXPECT_EQ(rows, s["outputs"]["monitor_rows"].get<long long>());
  EXPECT_EQ(frames, s["outputs"]["frames"].get<long long>());
  // Each frame is at most the projected (uncompressed) size, and not far below
  // it: zlib takes frames to 15-30% (frame 0, at rest with zero velocities,
  // compresses best: 15% on this sphere).
  uintmax_t frame_bytes = fs::file_size(Path("run/frames/frame_000000.vtp"));
  double projected_frame = 0;
  const size_t up_to = out.find("of up to ", at);
  ASSERT_EQ(std::sscanf(out.c_str() + up_to, "of up to %lf kB", &projected_frame), 1) << out.substr(at, 200);
  EXPECT_LE(frame_bytes, projected_frame * 1e3 * 1.01);
  EXPECT_GE(frame_bytes, projected_frame * 1e3 * 0.1);
}

TEST_F(RunSafety, CheckValidatesAndWritesNothing) {
  MakeSphere();
  std::string out;
  EXPECT_EQ(Cli("simulate '" + Path("s/scene.json") + "' --out '" + Path("run") + "' --check", &out), 0)
      << out;
  EXPECT_NE(out.find("642 nodes"), std::string::npos) << out;
  EXPECT_NE(out.find("critical time step about"), std::string::npos) << out;
  EXPECT_NE(out.find("projected output: "), std::string::npos) << out;
  EXPECT_NE(out.find("check passed: nothing was run or written"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(Path("run")));
  EXPECT_TRUE(StagingDirs().empty());
  // A bad scene: exit 2.
  Json scene = Json::parse(ReadText(Path("s/scene.json")));
  scene["regions"][0]["mass_kg"] = -1;
  std::ofstream(Path("s/bad.json")) << scene.dump(2);
  out.clear();
  EXPECT_EQ(Cli("simulate '" + Path("s/bad.json") + "' --check", &out), 2) << out;
  // An output directory that would be refused: exit 2, and it is untouched.
  fs::create_directories(Path("mine"));
  std::ofstream(Path("mine/notes.txt")) << "mine";
  out.clear();
  EXPECT_EQ(Cli("simulate '" + Path("s/scene.json") + "' --out '" + Path("mine") + "' --check", &out), 2)
      << out;
  EXPECT_NE(out.find("holds no respira run"), std::string::npos) << out;
}

TEST_F(RunSafety, ForeignDirectoryIsRefusedUnlessForcedAndItsFilesAreKept) {
  MakeSphere();
  fs::create_directories(Path("mine/frames"));
  std::ofstream(Path("mine/frames/frame_000001.vtp")) << "the user's";
  std::string out;
  const std::string run =
      "simulate '" + Path("s/scene.json") + "' --out '" + Path("mine") + "' --duration-s 0.01";
  EXPECT_EQ(Cli(run, &out), 2) << out;
  EXPECT_NE(out.find(Path("mine") + ": is not empty and holds no respira run"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(Path("mine/summary.json")));
  out.clear();
  ASSERT_EQ(Cli(run + " --force", &out), 0) << out;
  EXPECT_TRUE(fs::exists(Path("mine/summary.json")));
  EXPECT_EQ(ReadText(Path("mine/frames/frame_000001.vtp.kept")), "the user's") << out;
  EXPECT_NE(out.find("kept (not respira's)"), std::string::npos) << out;
  const Json manifest = Json::parse(ReadText(Path("mine/.respira_manifest.json")));
  EXPECT_EQ(manifest["format"], "respira-run-manifest");
  EXPECT_NE(manifest["command"].get<std::string>().find("respira simulate"), std::string::npos);
  for (const auto& f : manifest["files"])
    EXPECT_EQ(f.get<std::string>().find(".kept"), std::string::npos) << f;
}

// Starts `respira args...` with stdout+stderr into log; returns its pid.
pid_t Spawn(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    // Whatever the test runner ignores (a background job ignores SIGINT), the
    // program starts with the default dispositions, as from a terminal.
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(RESPIRA_CLI));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(RESPIRA_CLI, argv.data());
    ::_exit(127);
  }
  return pid;
}

size_t LineCount(const std::string& path) {
  std::ifstream in(path);
  size_t n = 0;
  std::string line;
  while (std::getline(in, line)) ++n;
  return n;
}

// The issue's defect: a run killed by SIGTERM left the earlier run's
// summary.json and monitors.csv beside its own frames, and a .partial.
TEST_F(RunSafety, SigtermMidRunLeavesOneConsistentRun) {
  MakeSphere();
  std::string out;
  // An earlier, complete run of 0.5 s (about 50 frames) in the same directory.
  ASSERT_EQ(Cli("simulate '" + Path("s/scene.json") + "' --out '" + Path("run") + "'", &out), 0) << out;
  const Json earlier = Json::parse(ReadText(Path("run/summary.json")));
  const int earlier_frames = earlier["outputs"]["frames"].get<int>();

  // A long run (1000 s) into it, stopped by SIGTERM once it has written a few monitor rows.
  const pid_t pid = Spawn({"simulate", Path("s/scene.json"), "--out", Path("run"), "--duration-s", "1000",
                           "--max-output-gb", "1000"},
                          Path("log.txt"));
  ASSERT_GT(pid, 0);
  const std::string partial = Path(".run.respira-staging-" + std::to_string(pid) + "/monitors.csv.partial");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(240);
  while (LineCount(partial) < 4 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_GE(LineCount(partial), 4u) << ReadText(Path("log.txt"));
  // While it runs, the earlier run is intact.
  EXPECT_EQ(ReadText(Path("run/summary.json")), earlier.dump(2) + "\n");
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  const std::string log = ReadText(Path("log.txt"));
  ASSERT_TRUE(WIFEXITED(status)) << log;
  EXPECT_EQ(WEXITSTATUS(status), 143) << log;
  EXPECT_NE(log.find("interrupted by SIGTERM"), std::string::npos) << log;

  // One consistent run: the new summary, no .partial, no staging directory.
  EXPECT_TRUE(StagingDirs().empty());
  EXPECT_FALSE(fs::exists(Path("run/monitors.csv.partial")));
  const Json s = Json::parse(ReadText(Path("run/summary.json")));
  EXPECT_EQ(s["termination_type"], "interrupted");
  ASSERT_TRUE(s["stop_reason"].is_object()) << s.dump(2);
  EXPECT_EQ(s["stop_reason"]["what"], "interrupted by SIGTERM");
  EXPECT_TRUE(s["solution_usable"].get<bool>());
  EXPECT_DOUBLE_EQ(s["duration_s"].get<double>(), 1000.0);
  const int64_t steps = s["steps"].get<int64_t>();
  EXPECT_GT(steps, 0);
  EXPECT_LT(steps, 1000000);
  // Monitors end at the last step.
  const auto csv = ReadCsv(Path("run/monitors.csv"));
  ASSERT_EQ(static_cast<int>(csv.rows.size()), s["outputs"]["monitor_rows"].get<int>());
  EXPECT_DOUBLE_EQ(csv.Column("time_s").back(), s["simulated_time_s"].get<double>());
  EXPECT_NEAR(s["simulated_time_s"].get<double>(), steps * s["time_step_s"].get<double>(), 1e-9);
  // Exactly this run's frames, all listed by the .pvd; none of the earlier run's beyond them.
  const int frames = s["outputs"]["frames"].get<int>();
  int on_disk = 0;
  for (const auto& e : fs::directory_iterator(Path("run/frames"))) {
    ++on_disk;
    EXPECT_EQ(e.path().extension(), ".vtp");
  }
  EXPECT_EQ(on_disk, frames);
  const std::string pvd = ReadText(Path("run/simulation.pvd"));
  char last[32];
  std::snprintf(last, sizeof last, "frame_%06d.vtp", frames - 1);
  EXPECT_NE(pvd.find(last), std::string::npos) << pvd;
  std::snprintf(last, sizeof last, "frame_%06d.vtp", frames);
  EXPECT_EQ(pvd.find(last), std::string::npos) << pvd;
  std::cout << "interrupted after " << steps << " steps, " << frames
            << " frames (earlier run: " << earlier_frames << " frames)\n";
  // The manifest lists exactly the run's files.
  const Json manifest = Json::parse(ReadText(Path("run/.respira_manifest.json")));
  EXPECT_EQ(static_cast<int>(manifest["files"].size()), frames + 3);  // + monitors, pvd, summary
}

// Ctrl-C: the same consistent stop, exit 130, the summary naming SIGINT.
TEST_F(RunSafety, SigintStopsAtAStepAndExits130) {
  MakeSphere();
  const pid_t pid = Spawn({"simulate", Path("s/scene.json"), "--out", Path("run"), "--duration-s", "1000",
                           "--max-output-gb", "1000"},
                          Path("log.txt"));
  ASSERT_GT(pid, 0);
  const std::string partial = Path(".run.respira-staging-" + std::to_string(pid) + "/monitors.csv.partial");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(240);
  while (LineCount(partial) < 3 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_GE(LineCount(partial), 3u) << ReadText(Path("log.txt"));
  ASSERT_EQ(::kill(pid, SIGINT), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << ReadText(Path("log.txt"));
  EXPECT_EQ(WEXITSTATUS(status), 130) << ReadText(Path("log.txt"));
  const Json s = Json::parse(ReadText(Path("run/summary.json")));
  EXPECT_EQ(s["termination_type"], "interrupted");
  EXPECT_EQ(s["stop_reason"]["what"], "interrupted by SIGINT");
  EXPECT_EQ(static_cast<int>(ReadCsv(Path("run/monitors.csv")).rows.size()),
            s["outputs"]["monitor_rows"].get<int>());
  EXPECT_TRUE(StagingDirs().empty());
}

// Issue 8 item 2: importing a 3-phase image and then a 1-phase image into the
// same directory left diaphragm_phase01/02.* of the first beside a summary of one phase.
TEST_F(RunSafety, ImportMriReplacesTheEarlierImport) {
  const std::string seg = std::string(RESPIRA_TEST_DATA_DIR) + "/thorax/example_seg.nii.gz";
  respira::data_io::Volume v = respira::data_io::ReadNifti(seg);
  ASSERT_EQ(v.nt(), 1);
  const size_t n = v.data.size();
  v.dims[3] = 3;
  v.data.resize(3 * n);
  std::copy(v.data.begin(), v.data.begin() + n, v.data.begin() + n);
  std::copy(v.data.begin(), v.data.begin() + n, v.data.begin() + 2 * n);
  v.frame_interval_s = 1.0;
  respira::data_io::WriteNifti(Path("three.nii.gz"), v);
  std::string out;
  const std::string labels = " --label-lung 14 --label-abdomen 5 --out '" + Path("dome") + "'";
  ASSERT_EQ(Cli("import-mri '" + Path("three.nii.gz") + "'" + labels, &out), 0) << out;
  ASSERT_TRUE(fs::exists(Path("dome/diaphragm_phase02.ply")));
  ASSERT_EQ(Cli("import-mri '" + seg + "'" + labels, &out), 0) << out;
  for (const char* f :
       {"diaphragm_phase01.vtp", "diaphragm_phase01.ply", "diaphragm_phase02.vtp", "diaphragm_phase02.ply"})
    EXPECT_FALSE(fs::exists(Path("dome/") + f)) << f;
  EXPECT_EQ(Json::parse(ReadText(Path("dome/summary.json")))["phases"].size(), 1u);
  const Json manifest = Json::parse(ReadText(Path("dome/.respira_manifest.json")));
  EXPECT_EQ(manifest["files"],
            Json::parse(R"(["diaphragm.pvd", "diaphragm_phase00.ply", "diaphragm_phase00.vtp", "summary.json"])"));
  EXPECT_TRUE(StagingDirs().empty());
}

}  // namespace
