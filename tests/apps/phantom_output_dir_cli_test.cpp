// `respira phantom <model> --out DIR` follows the output-directory policy of
// every run (data_io::RunDirectory): DIR is replaced as a whole, a DIR holding
// files respira did not write is refused unless --force (then they are kept),
// and a respira run inside it (`simulate DIR/scene.json --out DIR/run`) is
// kept without --force.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "apps/cli_test_util.h"

namespace {

namespace fs = std::filesystem;
using respira::testing::RunRespira;

class PhantomOutputDirCli : public respira::testing::CliTempDir {
 protected:
  PhantomOutputDirCli() : CliTempDir("respira_phantom_out_") {}
  std::string Path(const std::string& name) const { return dir_ + "/" + name; }
};

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The top-level entries of a directory, sorted.
std::vector<std::string> Entries(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// The vertex count a PLY header declares.
int PlyVertices(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  while (std::getline(in, line) && line != "end_header") {
    std::istringstream s(line);
    std::string element, name;
    int count = -1;
    if (s >> element >> name >> count && element == "element" && name == "vertex") return count;
  }
  return -1;
}

TEST_F(PhantomOutputDirCli, ForeignFileIsRefusedNamedAndKeptWithForce) {
  const std::string d = Path("mine");
  fs::create_directories(d);
  std::ofstream(d + "/notes.txt") << "my notes\n";
  std::string out;
  EXPECT_EQ(RunRespira("phantom sphere --nodes 162 --out '" + d + "'", &out), 2) << out;
  EXPECT_NE(out.find("notes.txt"), std::string::npos) << out;
  EXPECT_NE(out.find("--force"), std::string::npos) << out;
  EXPECT_EQ(Entries(d), (std::vector<std::string>{"notes.txt"}));  // nothing written, nothing left behind
  EXPECT_EQ(Entries(dir_), (std::vector<std::string>{"mine"}));    // no staging directory left

  out.clear();
  ASSERT_EQ(RunRespira("phantom sphere --nodes 162 --force --out '" + d + "'", &out), 0) << out;
  EXPECT_NE(out.find("kept " + d + "/notes.txt"), std::string::npos) << out;
  EXPECT_EQ(ReadText(d + "/notes.txt"), "my notes\n");
  EXPECT_EQ(PlyVertices(d + "/sphere.ply"), 162);
  EXPECT_TRUE(fs::exists(d + "/scene.json"));
  // The manifest lists the phantom's files, not the user's.
  const std::string manifest = ReadText(d + "/.respira_manifest.json");
  EXPECT_NE(manifest.find("\"sphere.ply\""), std::string::npos) << manifest;
  EXPECT_NE(manifest.find("respira phantom sphere"), std::string::npos) << manifest;
  EXPECT_EQ(manifest.find("notes.txt"), std::string::npos) << manifest;
}

TEST_F(PhantomOutputDirCli, RerunReplacesThePhantomAndKeepsARunInside) {
  const std::string d = Path("ph");
  std::string out;
  ASSERT_EQ(RunRespira("phantom rbc --nodes 162 --out '" + d + "'", &out), 0) << out;
  ASSERT_TRUE(fs::exists(d + "/protocol.json"));
  // The layout the phantoms suggest: the run in a sub-directory of the phantom.
  ASSERT_EQ(RunRespira("simulate '" + d + "/scene.json' --out '" + d + "/run' --duration-s 0.002", &out), 0)
      << out;
  const std::string summary = ReadText(d + "/run/summary.json");
  ASSERT_FALSE(summary.empty());

  // Another phantom into the same DIR, without --force: the respira run
  // inside is not foreign; the earlier phantom's files all go.
  out.clear();
  ASSERT_EQ(RunRespira("phantom sphere --nodes 642 --out '" + d + "'", &out), 0) << out;
  EXPECT_EQ(Entries(d),
            (std::vector<std::string>{".respira_manifest.json", "run", "scene.json", "sphere.ply"}));
  EXPECT_EQ(ReadText(d + "/run/summary.json"), summary);  // kept as it was
  EXPECT_EQ(PlyVertices(d + "/sphere.ply"), 642);

  // The same phantom with another node count: the mesh is the new one.
  out.clear();
  ASSERT_EQ(RunRespira("phantom sphere --nodes 162 --out '" + d + "'", &out), 0) << out;
  EXPECT_EQ(Entries(d),
            (std::vector<std::string>{".respira_manifest.json", "run", "scene.json", "sphere.ply"}));
  EXPECT_EQ(PlyVertices(d + "/sphere.ply"), 162);
  EXPECT_EQ(Entries(dir_), (std::vector<std::string>{"ph"}));  // no staging or old directory left
  // A run into the phantom's own DIR would replace the scene it reads: refused.
  out.clear();
  EXPECT_EQ(RunRespira("simulate '" + d + "/scene.json' --out '" + d + "' --duration-s 0.002", &out), 2) << out;
  EXPECT_NE(out.find("holds the scene being run"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(d + "/scene.json"));
  // And the new scene runs into the same run directory.
  out.clear();
  EXPECT_EQ(RunRespira("simulate '" + d + "/scene.json' --out '" + d + "/run' --duration-s 0.002", &out), 0)
      << out;
}

}  // namespace
