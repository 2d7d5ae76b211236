// RunDirectory: a run replaces the earlier one as a whole, through a staging
// directory; files respira did not write are refused or (with force) kept;
// stale staging directories of crashed runs are cleaned only if they are ours.
#include "respira/data_io/run_directory.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "scene_test_util.h"
#include "test_files.h"

namespace respira::data_io {
namespace {

namespace fs = std::filesystem;
using respira::testing::ReadText;
using respira::testing::WriteText;

// Everything in dir (relative paths, sorted), hidden files included.
std::vector<std::string> Listing(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    out.push_back(fs::path(e.path()).lexically_relative(dir).generic_string());
  std::sort(out.begin(), out.end());
  return out;
}

// A "run": writes files (relative path -> content) into DIR through a RunDirectory.
void WriteRun(const std::string& dir, const std::vector<std::pair<std::string, std::string>>& files,
              bool force = false) {
  RunDirectory run(dir, {force, "respira test", "0.0 (test)"});
  for (const auto& [name, text] : files) WriteText(run.staging() + "/" + name, text);
  EXPECT_TRUE(fs::exists(run.staging()));
  EXPECT_EQ(fs::path(run.staging()).parent_path(), fs::path(dir).parent_path()) << "staging beside DIR";
  run.Commit();
  EXPECT_FALSE(fs::exists(run.staging())) << "the staging directory is gone after the swap";
}

TEST(RunDirectory, FirstRunCreatesDirectoryWithManifest) {
  testing::ScratchDir root("rundir_first");
  const std::string dir = root / "out";
  WriteRun(dir, {{"summary.json", "{}"}, {"frames/frame_000000.vtp", "f0"}});
  EXPECT_EQ(Listing(dir), (std::vector<std::string>{".respira_manifest.json", "frames",
                                                    "frames/frame_000000.vtp", "summary.json"}));
  const auto manifest = nlohmann::json::parse(ReadText(dir + "/.respira_manifest.json"));
  EXPECT_EQ(manifest["command"], "respira test");
  EXPECT_EQ(manifest["respira_version"], "0.0 (test)");
  EXPECT_EQ(RunDirectory::ManifestFiles(dir),
            (std::vector<std::string>{"frames/frame_000000.vtp", "summary.json"}));
  EXPECT_EQ(Listing(root.path()),
            (std::vector<std::string>{"out", "out/.respira_manifest.json", "out/frames",
                                      "out/frames/frame_000000.vtp", "out/summary.json"}))
      << "no staging directory left beside it";
}

TEST(RunDirectory, SecondRunReplacesTheFirstAsAWhole) {
  testing::ScratchDir root("rundir_replace");
  const std::string dir = root / "out";
  WriteRun(dir, {{"summary.json", "old"},
                 {"monitors.csv", "old"},
                 {"frames/frame_000000.vtp", "0"},
                 {"frames/frame_000001.vtp", "1"},
                 {"old_only/x.txt", "x"}});
  WriteRun(dir, {{"summary.json", "new"}, {"frames/frame_000000.vtp", "0 new"}});
  EXPECT_EQ(Listing(dir), (std::vector<std::string>{".respira_manifest.json", "frames",
                                                    "frames/frame_000000.vtp", "summary.json"}));
  EXPECT_EQ(ReadText(dir + "/summary.json"), "new");
  EXPECT_EQ(ReadText(dir + "/frames/frame_000000.vtp"), "0 new");
}

TEST(RunDirectory, EarlierRunStaysIntactUntilCommit) {
  testing::ScratchDir root("rundir_intact");
  const std::string dir = root / "out";
  WriteRun(dir, {{"summary.json", "old"}, {"monitors.csv", "old"}});
  {
    RunDirectory run(dir, {});
    WriteText(run.staging() + "/monitors.csv", "new, half-written");
    EXPECT_EQ(ReadText(dir + "/summary.json"), "old");
    EXPECT_EQ(ReadText(dir + "/monitors.csv"), "old");
    // destroyed without Commit (an exception during the run)
  }
  EXPECT_EQ(Listing(dir),
            (std::vector<std::string>{".respira_manifest.json", "monitors.csv", "summary.json"}));
  EXPECT_EQ(ReadText(dir + "/monitors.csv"), "old");
  EXPECT_EQ(Listing(root.path()).size(), 4u) << "the staging directory was removed";
}

TEST(RunDirectory, RefusesADirectoryWithoutManifest) {
  testing::ScratchDir root("rundir_foreign");
  const std::string dir = root / "mine";
  WriteText(dir + "/thesis.tex", "precious");
  try {
    RunDirectory run(dir, {});
    FAIL() << "a directory of the user's was accepted";
  } catch (const IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(dir + ": is not empty and holds no respira run (no .respira_manifest.json; it holds "
                              "'thesis.tex')"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("--force"), std::string::npos) << what;
  }
  EXPECT_EQ(Listing(root.path()), (std::vector<std::string>{"mine", "mine/thesis.tex"})) << "nothing created";
  // An empty directory is fine.
  fs::create_directories(root / "empty");
  WriteRun(root / "empty", {{"a.txt", "a"}});
  EXPECT_EQ(ReadText(root / "empty/a.txt"), "a");
}

TEST(RunDirectory, RefusesFilesNotInTheManifest) {
  testing::ScratchDir root("rundir_extra");
  const std::string dir = root / "out";
  WriteRun(dir, {{"summary.json", "old"}});
  WriteText(dir + "/notes.txt", "the user's");
  EXPECT_THROW(RunDirectory r(dir, {}), IoError);
  try {
    RunDirectory::Check(dir, false);
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("holds 1 file(s) that respira did not write ('notes.txt')"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(RunDirectory::Check(dir, true), (std::vector<std::string>{"notes.txt"}));
}

TEST(RunDirectory, ForceKeepsForeignFilesAndNeverDeletesThem) {
  testing::ScratchDir root("rundir_force");
  const std::string dir = root / "out";
  WriteRun(dir,
           {{"summary.json", "old"}, {"frames/frame_000000.vtp", "0"}, {"frames/frame_000001.vtp", "1"}});
  WriteText(dir + "/notes.txt", "notes");
  WriteText(dir + "/frames/frame_000099.vtp", "the user's frame");
  WriteText(dir + "/mine/data.csv", "data");
  WriteText(dir + "/report.json", "the user's report");
  RunDirectory run(dir, {true, "", ""});
  WriteText(run.staging() + "/summary.json", "new");
  WriteText(run.staging() + "/report.json", "respira's report");  // same name as a user's file
  WriteText(run.staging() + "/frames/frame_000000.vtp", "0 new");
  run.Commit();
  EXPECT_EQ(ReadText(dir + "/summary.json"), "new");
  EXPECT_EQ(ReadText(dir + "/notes.txt"), "notes");
  EXPECT_EQ(ReadText(dir + "/frames/frame_000099.vtp"), "the user's frame");
  EXPECT_EQ(ReadText(dir + "/mine/data.csv"), "data");
  EXPECT_EQ(ReadText(dir + "/report.json"), "respira's report");
  EXPECT_EQ(ReadText(dir + "/report.json.kept"), "the user's report");
  EXPECT_FALSE(fs::exists(dir + "/frames/frame_000001.vtp")) << "the earlier run's file";
  EXPECT_EQ(run.kept(),
            (std::vector<std::string>{"frames/frame_000099.vtp", "mine", "notes.txt", "report.json.kept"}));
  // The kept files are still not respira's: the next run refuses them, or keeps them again.
  EXPECT_EQ(RunDirectory::ManifestFiles(dir),
            (std::vector<std::string>{"frames/frame_000000.vtp", "report.json", "summary.json"}));
  EXPECT_THROW(RunDirectory::Check(dir, false), IoError);
}

TEST(RunDirectory, CleansStaleStagingOnlyIfItIsRespiras) {
  testing::ScratchDir root("rundir_stale");
  const std::string dir = root / "out";
  // A crashed run: marker with a pid that no longer exists (pid_max is at most 2^22).
  const std::string crashed = root / ".out.respira-staging-99999999";
  WriteText(crashed + "/.respira_staging", "99999999\n");
  WriteText(crashed + "/monitors.csv.partial", "half");
  // Same name pattern but no marker: not ours, kept.
  const std::string other = root / ".out.respira-staging-12";
  WriteText(other + "/keep.txt", "keep");
  // A live process's staging directory (ours: getppid() is alive), kept.
  const std::string live = root / (".out.respira-staging-" + std::to_string(::getppid()));
  WriteText(live + "/.respira_staging", std::to_string(::getppid()) + "\n");
  WriteRun(dir, {{"summary.json", "s"}});
  EXPECT_FALSE(fs::exists(crashed));
  EXPECT_TRUE(fs::exists(other + "/keep.txt"));
  EXPECT_TRUE(fs::exists(live));
}

TEST(RunDirectory, MalformedManifestIsAClearError) {
  testing::ScratchDir root("rundir_badmanifest");
  const std::string dir = root / "out";
  WriteText(dir + "/.respira_manifest.json",
        R"({"format": "respira-run-manifest", "files": ["../../etc/passwd"]})");
  try {
    RunDirectory::Check(dir, false);
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(".respira_manifest.json: /files/0: expected a relative path inside"),
              std::string::npos)
        << e.what();
  }
  WriteText(dir + "/.respira_manifest.json", "{ not json");
  EXPECT_THROW(RunDirectory::Check(dir, false), IoError);
  EXPECT_TRUE(RunDirectory::Check(dir, true).empty())
      << "forced: only the manifest itself, which is respira's";
}

TEST(RunDirectory, PathThatIsAFileIsRefused) {
  testing::ScratchDir root("rundir_file");
  WriteText(root / "f", "x");
  EXPECT_THROW(RunDirectory r(root / "f", {}), IoError);
  EXPECT_THROW(RunDirectory r(root / "f", {true, "", ""}), IoError);
}

}  // namespace
}  // namespace respira::data_io
