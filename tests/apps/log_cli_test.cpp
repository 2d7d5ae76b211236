// --quiet and --log-json (apps/log.h) on several sub-commands of the built
// program: the JSON log parses line by line, has the expected events and ends
// with exactly one summary; --quiet prints no progress and no information.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "apps/cli_test_util.h"

namespace {

using Json = nlohmann::json;

struct Output {
  int exit_code = -1;
  std::string out, err;
};

// Runs `respira ARGS` with stdout and stderr kept apart.
Output RunSplit(const std::string& dir, const std::string& args) {
  Output o;
  const std::string err_file = dir + "/stderr.txt";
  const std::string cmd =
      "cd '" + dir + "' && '" + std::string(RESPIRA_CLI) + "' " + args + " 2> '" + err_file + "'";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return o;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) o.out.append(buf, n);
  const int status = ::pclose(p);
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err_file);
  std::stringstream s;
  s << in.rdbuf();
  o.err = s.str();
  return o;
}

// Every stdout line of a --log-json run as JSON (a failure for a line that is
// not one JSON object with the contract's event, stage and message).
std::vector<Json> Events(const std::string& out) {
  std::vector<Json> events;
  std::stringstream s(out);
  std::string line;
  const std::set<std::string> kinds = {"stage", "progress", "warning", "summary"};
  while (std::getline(s, line)) {
    Json j = Json::parse(line, nullptr, /*allow_exceptions=*/false);
    EXPECT_TRUE(j.is_object()) << "not a JSON object: " << line;
    if (!j.is_object()) continue;
    EXPECT_TRUE(j.contains("event") && kinds.count(j["event"].get<std::string>())) << line;
    EXPECT_TRUE(j.contains("stage") && j["stage"].is_string()) << line;
    EXPECT_TRUE(j.contains("message") && j["message"].is_string()) << line;
    events.push_back(std::move(j));
  }
  return events;
}

std::vector<Json> OfKind(const std::vector<Json>& events, const std::string& kind) {
  std::vector<Json> v;
  for (const Json& e : events)
    if (e["event"] == kind) v.push_back(e);
  return v;
}

class LogCli : public respira::testing::CliTempDir {
 protected:
  LogCli() : CliTempDir("respira_log_cli_") {}
  void SetUp() override {
    CliTempDir::SetUp();
    std::filesystem::create_directories(dir_);
    std::string output;
    ASSERT_EQ(respira::testing::RunRespira("phantom sphere --out '" + dir_ + "/sphere'", &output), 0)
        << output;
  }
};

TEST_F(LogCli, SimulateJsonLogHasStagesProgressAndOneFinalSummary) {
  const Output o = RunSplit(dir_, "simulate sphere/scene.json --out run --duration-s 0.05 --log-json");
  ASSERT_EQ(o.exit_code, 0) << o.err;
  const std::vector<Json> events = Events(o.out);
  ASSERT_GE(events.size(), 3u);
  for (const Json& e : events) EXPECT_EQ(e["stage"], "simulate");
  const std::vector<Json> stages = OfKind(events, "stage");
  ASSERT_FALSE(stages.empty());
  EXPECT_EQ(stages[0]["message"].get<std::string>().rfind("scene sphere/scene.json: 642 nodes", 0), 0u);
  // 250 steps: an event at each 10% (11 with the start), fractions rising to 1.
  const std::vector<Json> progress = OfKind(events, "progress");
  ASSERT_EQ(progress.size(), 11u);
  for (size_t i = 1; i < progress.size(); ++i)
    EXPECT_GT(progress[i]["fraction"].get<double>(), progress[i - 1]["fraction"].get<double>());
  EXPECT_EQ(progress.back()["fraction"].get<double>(), 1.0);
  EXPECT_EQ(progress.back()["message"], "t = 0.05 s");
  ASSERT_EQ(OfKind(events, "summary").size(), 1u);
  const Json& summary = events.back();
  EXPECT_EQ(summary["event"], "summary");
  EXPECT_EQ(summary["status"], "ok");
  EXPECT_EQ(summary["exit_code"], 0);
  EXPECT_EQ(summary["termination_type"], "completed");
  EXPECT_EQ(summary["output_directory"], "run");
  EXPECT_NE(summary["message"].get<std::string>().find("run/monitors.csv  (26 rows)"), std::string::npos);
  EXPECT_EQ(o.err, "");  // no progress bar and no text on stderr
}

TEST_F(LogCli, WarningsAndFailuresAreEventsToo) {
  // Five times the critical time step (about 5.1e-4 s): warned, then unstable.
  const Output o =
      RunSplit(dir_, "simulate sphere/scene.json --out run --duration-s 0.5 --time-step-s 0.0025 --log-json");
  EXPECT_EQ(o.exit_code, 3) << o.out << o.err;
  const std::vector<Json> events = Events(o.out);
  const std::vector<Json> warnings = OfKind(events, "warning");
  ASSERT_FALSE(warnings.empty()) << o.out;
  EXPECT_EQ(warnings[0]["message"].get<std::string>().rfind(
                "time step 0.0025 s exceeds the explicit stability limit", 0),
            0u);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back()["event"], "summary");
  EXPECT_EQ(events.back()["status"], "error");
  EXPECT_EQ(events.back()["exit_code"], 3);
  EXPECT_EQ(o.err.find("respira: warning:"), std::string::npos);  // warnings are JSON, not text

  // Bad input: the error on stderr and in the summary event.
  const Output bad = RunSplit(dir_, "info missing.json --log-json");
  EXPECT_EQ(bad.exit_code, 2);
  const std::vector<Json> bad_events = Events(bad.out);
  ASSERT_EQ(bad_events.size(), 1u);
  EXPECT_EQ(bad_events[0]["stage"], "info");
  EXPECT_EQ(bad_events[0]["error"], "missing.json: no such file");
  EXPECT_NE(bad.err.find("respira: error: missing.json: no such file"), std::string::npos);
}

TEST_F(LogCli, PhantomAndInfoJsonLogs) {
  const Output phantom = RunSplit(dir_, "phantom sphere --out sphere2 --log-json");
  ASSERT_EQ(phantom.exit_code, 0) << phantom.err;
  const std::vector<Json> events = Events(phantom.out);
  ASSERT_GE(OfKind(events, "progress").size(), 2u);
  for (const Json& e : events) EXPECT_EQ(e["stage"], "phantom sphere");
  EXPECT_EQ(events.back()["event"], "summary");
  EXPECT_EQ(events.back()["message"].get<std::string>().rfind("wrote sphere2/scene.json", 0), 0u);

  const Output info = RunSplit(dir_, "--log-json info sphere/scene.json");  // on the app or the command alike
  ASSERT_EQ(info.exit_code, 0) << info.err;
  const std::vector<Json> info_events = Events(info.out);
  ASSERT_EQ(info_events.size(), 1u);
  EXPECT_EQ(info_events[0]["info"]["format"], "respira-scene");
  EXPECT_EQ(info_events[0]["info"]["compartments"], Json::array({"sphere"}));
}

TEST_F(LogCli, QuietPrintsOnlyTheSummary) {
  const Output o = RunSplit(dir_, "simulate sphere/scene.json --out run --duration-s 0.05 --quiet");
  ASSERT_EQ(o.exit_code, 0) << o.err;
  EXPECT_EQ(o.err, "");  // no progress lines ("100% 250/250 steps")
  EXPECT_EQ(o.out.find("scene sphere/scene.json"), std::string::npos) << o.out;
  EXPECT_EQ(o.out.find("projected output"), std::string::npos);
  EXPECT_EQ(o.out.rfind("completed 250 steps", 0), 0u) << o.out;
  EXPECT_NE(o.out.find("run/summary.json"), std::string::npos);
  // Without --quiet the same run reports its plan and progress.
  const Output loud = RunSplit(dir_, "simulate sphere/scene.json --out run2 --duration-s 0.05");
  EXPECT_NE(loud.out.find("scene sphere/scene.json"), std::string::npos);
  EXPECT_NE(loud.err.find("250/250 steps"), std::string::npos);

  const Output both = RunSplit(dir_, "simulate sphere/scene.json --out run3 --quiet --log-json");
  EXPECT_EQ(both.exit_code, 2);
  EXPECT_NE(both.err.find("--quiet and --log-json exclude each other"), std::string::npos);
}

}  // namespace
