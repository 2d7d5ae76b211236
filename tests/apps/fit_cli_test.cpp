// `respira fit` end to end through the command line, kept cheap: a subject
// without MRI or calibration (the 20 mm trunk moved rigidly, as markers), so
// the stages are register, simulate and the skipped ones. Checks the exit
// codes, --log-json, resume, a DIR holding foreign files, and SIGTERM during
// the final simulation leaving an incomplete run that a rerun resumes.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "apps/cli_test_util.h"
#include "respira/data_io/markers.h"
#include "respira/data_io/scene.h"
#include "test_files.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using respira::testing::ReadText;
using respira::testing::RunRespira;

class FitCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(
        (fs::temp_directory_path() / ("respira_fit_cli_" + std::to_string(::getpid()))).string());
    fs::remove_all(*dir_);
    std::string out;
    ASSERT_EQ(RunRespira("phantom trunk --mean-edge-m 0.02 --out '" + *dir_ + "/generic'", &out), 0) << out;
    const auto scene = respira::data_io::LoadScene(*dir_ + "/generic/scene.json");
    const auto& m = scene.model;
    const auto& skin = m.regions[static_cast<size_t>(m.FindRegion("skin"))];
    respira::data_io::MarkerTrajectories t;
    std::vector<int> vertices;
    for (size_t i = 0; i < skin.elements.size(); i += 25)
      if (m.x(1, skin.elements[i]) > -0.05) vertices.push_back(static_cast<int>(i));
    for (size_t k = 0; k < vertices.size(); ++k) t.labels.push_back("M" + std::to_string(k));
    t.rate_hz = 100;
    t.Resize(2, static_cast<int>(vertices.size()));
    const Eigen::Vector3d shift(0.01, 0.02, -0.01);
    for (int f = 0; f < 2; ++f)
      for (size_t k = 0; k < vertices.size(); ++k)
        t.Set(f, static_cast<int>(k), m.x.col(skin.elements[static_cast<size_t>(vertices[k])]) + shift);
    respira::data_io::WriteMarkerCsv(*dir_ + "/markers.csv", t);
    std::ofstream map(*dir_ + "/placement.json");
    map << R"({"format": "respira-marker-placement", "version": 1, "markers": [)";
    for (size_t k = 0; k < vertices.size(); ++k)
      map << (k ? ",\n" : "") << R"({"label": "M)" << k << R"(", "region": "skin", "vertex": )" << vertices[k]
          << "}";
    map << "]}\n";
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
  }
  // A configuration of the subject with a final simulation of duration_s.
  static std::string Config(const std::string& name, double duration_s, const Json& extra = Json::object()) {
    Json c = {
        {"format", "respira-fit"},
        {"version", 1},
        {"subject", {{"id", "CLI"}, {"markers", {{"file", "markers.csv"}, {"placement", "placement.json"}}}}},
        {"model", {{"scene", "generic/scene.json"}}},
        {"registration", {{"accept_poor_fit", true}}},
        {"simulation", {{"duration_s", duration_s}, {"time_step_s", 0.001}, {"frame_every_n_steps", 0}}}};
    c.update(extra);
    const std::string path = *dir_ + "/" + name;
    std::ofstream(path) << c.dump(2);
    return path;
  }
  static std::string Path(const std::string& name) { return *dir_ + "/" + name; }
  static std::string* dir_;
};
std::string* FitCli::dir_ = nullptr;

TEST_F(FitCli, BadConfigurationExits2NamingTheFileAndPointer) {
  const std::string config = Config("bad.json", 0.05, {{"subject", {{"id", "CLI"}, {"markerz", 1}}}});
  std::string out;
  EXPECT_EQ(RunRespira("fit '" + config + "' --out '" + Path("bad_run") + "'", &out), 2) << out;
  EXPECT_NE(out.find(config + ": /subject/markerz: unknown key \"markerz\""), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(Path("bad_run")));
}

TEST_F(FitCli, RunsResumesAndLogsJson) {
  const std::string config = Config("fit.json", 0.05);
  std::string out;
  ASSERT_EQ(RunRespira("fit '" + config + "' --out '" + Path("run") + "'", &out), 0) << out;
  const Json fit = Json::parse(ReadText(Path("run/fit.json")));
  EXPECT_EQ(fit["status"], "completed");
  ASSERT_EQ(fit["stages"].size(), 6u);
  EXPECT_EQ(fit["stages"][0]["status"], "skipped");  // no MRI
  EXPECT_EQ(fit["stages"][1]["status"], "completed");
  EXPECT_EQ(fit["stages"][3]["status"], "skipped");  // no calibration
  EXPECT_EQ(fit["stages"][4]["status"], "completed");
  EXPECT_EQ(fit["clock"]["method"], "none");
  const Json reg = Json::parse(ReadText(Path("run/register/registration.json")));
  EXPECT_NEAR(reg["similarity"]["matrix"][1][3].get<double>(), 0.02, 1e-3);
  // The final simulation ran the subject scene (no calibration) for 0.05 s.
  const Json sim = Json::parse(ReadText(Path("run/simulate/summary.json")));
  EXPECT_EQ(sim["termination_type"], "completed");
  EXPECT_EQ(sim["steps"], 50);
  const Json manifest = Json::parse(ReadText(Path("run/.respira_manifest.json")));
  EXPECT_EQ(manifest["format"], "respira-run-manifest");

  // The rerun resumes every stage; --log-json gives one JSON object per line.
  out.clear();
  ASSERT_EQ(RunRespira("fit '" + config + "' --out '" + Path("run") + "' --log-json", &out), 0) << out;
  std::istringstream lines(out);
  std::string line;
  int skipped = 0, summaries = 0;
  while (std::getline(lines, line)) {
    const Json j = Json::parse(line);  // throws (fails the test) on a line that is not JSON
    if (j["event"] == "stage" &&
        j["message"].get<std::string>().rfind("skipped: completed by an earlier run", 0) == 0)
      ++skipped;
    if (j["event"] == "summary") {
      ++summaries;
      EXPECT_EQ(j["status"], "ok");
      EXPECT_EQ(j["exit_code"], 0);
      EXPECT_EQ(j["fit_status"], "completed");
    }
  }
  EXPECT_EQ(skipped, 6) << out;
  EXPECT_EQ(summaries, 1) << out;

  // A directory holding files respira did not write is refused (exit 2), unless --force.
  fs::create_directories(Path("foreign"));
  std::ofstream(Path("foreign/notes.txt")) << "mine";
  out.clear();
  EXPECT_EQ(RunRespira("fit '" + config + "' --out '" + Path("foreign") + "'", &out), 2) << out;
  EXPECT_NE(out.find("respira did not write"), std::string::npos) << out;
  EXPECT_EQ(ReadText(Path("foreign/notes.txt")), "mine");
}

// SIGTERM during the final simulation: exit 143, fit.json "incomplete", no
// staging folder left; a rerun (shorter simulation) resumes from simulate.
TEST_F(FitCli, SigtermLeavesAnIncompleteRunThatResumes) {
  const std::string config = Config("long.json", 1000);
  const std::string log = Path("long.log"), run = Path("long_run");
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    ::execl(RESPIRA_CLI, RESPIRA_CLI, "fit", config.c_str(), "--out", run.c_str(),
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ASSERT_GT(pid, 0);
  const std::string partial = run + "/.staging-simulate/monitors.csv.partial";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(240);
  auto rows = [&] {
    std::ifstream in(partial);
    return std::count(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>(), '\n');
  };
  while (rows() < 4 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_GE(rows(), 4) << ReadText(log);
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << ReadText(log);
  EXPECT_EQ(WEXITSTATUS(status), 143) << ReadText(log);
  const Json fit = Json::parse(ReadText(run + "/fit.json"));
  EXPECT_EQ(fit["status"], "incomplete");
  EXPECT_FALSE(fs::exists(run + "/.staging-simulate"));
  EXPECT_FALSE(fs::exists(run + "/simulate"));
  ASSERT_TRUE(fs::exists(run + "/register/.stage.json"));
  const auto registered_at = fs::last_write_time(run + "/register/.stage.json");

  std::string out;
  ASSERT_EQ(RunRespira("fit '" + Config("long.json", 0.05) + "' --out '" + run + "'", &out), 0) << out;
  EXPECT_EQ(fs::last_write_time(run + "/register/.stage.json"), registered_at);
  EXPECT_EQ(Json::parse(ReadText(run + "/fit.json"))["status"], "completed");
  EXPECT_EQ(Json::parse(ReadText(run + "/fit.json"))["stages"][1]["resumed"], true);
}

}  // namespace
