// `respira info --json` against the reference readers' values (nibabel for
// NIfTI, ezc3d for C3D) recorded in tests/data/*/truth.json.
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "apps/cli_test_util.h"
#include <nlohmann/json.hpp>

namespace {

using nlohmann::json;

struct CliRun {
  int exit_code;
  std::string out;
};

CliRun RunCli(const std::string& args) {
  CliRun r;
  r.exit_code = respira::testing::RunRespira(args, &r.out);
  return r;
}

json Truth(const std::string& folder) {
  std::ifstream in(std::string(RESPIRA_TEST_DATA_DIR) + "/" + folder + "/truth.json");
  return json::parse(in);
}

TEST(InfoCli, NiftiMatchesNibabel) {
  const json truth = Truth("nifti");
  for (auto it = truth.begin(); it != truth.end(); ++it) {
    const std::string path = std::string(RESPIRA_TEST_DATA_DIR) + "/nifti/" + it.key();
    const CliRun r = RunCli("info --json " + path);
    const json& t = it.value();
    if (t.contains("error")) {  // nibabel refuses it: so must respira, naming the file
      EXPECT_NE(r.exit_code, 0) << it.key();
      EXPECT_NE(r.out.find(it.key()), std::string::npos) << r.out;
      continue;
    }
    ASSERT_EQ(r.exit_code, 0) << it.key() << ": " << r.out;
    const json j = json::parse(r.out);
    SCOPED_TRACE(it.key());
    EXPECT_EQ(j["format"], t["format"]);
    EXPECT_EQ(j["shape"], t["shape"]);
    EXPECT_EQ(j["datatype"], t["datatype"]);
    EXPECT_EQ(j["affine_source"], t["affine_source"]);
    EXPECT_EQ(j["nan_count"], t["nan_count"]);
    const double sum = t["scaled_sum"];
    EXPECT_NEAR(j["scaled_sum"].get<double>(), sum, 1e-9 * std::max(1.0, std::abs(sum)));
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(j["voxel_size_m"][k].get<double>(), t["voxel_size_m"][k].get<double>(), 1e-12);
    if (t.contains("affine_ras_m")) {
      for (int k = 0; k < 16; ++k) {
        EXPECT_NEAR(j["affine_ras_m"][k].get<double>(), t["affine_ras_m"][k].get<double>(), 1e-9) << "entry " << k;
      }
    }
  }
}

TEST(InfoCli, C3dMatchesEzc3d) {
  const json truth = Truth("c3d");
  for (auto it = truth.begin(); it != truth.end(); ++it) {
    const std::string path = std::string(RESPIRA_TEST_DATA_DIR) + "/c3d/" + it.key();
    const CliRun r = RunCli("info --json " + path);
    ASSERT_EQ(r.exit_code, 0) << it.key() << ": " << r.out;
    const json j = json::parse(r.out);
    const json& t = it.value();
    SCOPED_TRACE(it.key());
    EXPECT_EQ(j["format"], "c3d");
    EXPECT_EQ(j["points"], t["points"]);
    EXPECT_EQ(j["frames"], t["frames"]);
    EXPECT_EQ(j["labels"], t["labels"]);
    EXPECT_EQ(j["missing_samples"], t["missing_samples"]);
    EXPECT_DOUBLE_EQ(j["rate_hz"].get<double>(), t["rate_hz"].get<double>());
    EXPECT_NEAR(j["valid_sum_m"].get<double>(), t["valid_sum_m"].get<double>(),
                1e-9 * std::abs(t["valid_sum_m"].get<double>()));
    for (auto p = t["first_frame_m"].begin(); p != t["first_frame_m"].end(); ++p) {
      if (p.value().is_null()) {
        EXPECT_TRUE(j["first_frame_m"][p.key()].is_null()) << p.key();
      } else {
        for (int k = 0; k < 3; ++k)
          EXPECT_NEAR(j["first_frame_m"][p.key()][k].get<double>(), p.value()[k].get<double>(), 1e-9) << p.key();
      }
    }
  }
}

TEST(InfoCli, BadInputGivesClearErrors) {
  CliRun r = RunCli("info /nonexistent/scan.nii.gz");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("/nonexistent/scan.nii.gz"), std::string::npos) << r.out;
  r = RunCli("info " + std::string(RESPIRA_TEST_DATA_DIR) + "/c3d/read_NOTworking2.c3d");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("read_NOTworking2.c3d"), std::string::npos) << r.out;
  r = RunCli("info " + std::string(RESPIRA_TEST_DATA_DIR) + "/c3d/PROVENANCE.md");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("unknown file type"), std::string::npos) << r.out;
  r = RunCli("info " + std::string(RESPIRA_TEST_DATA_DIR) + "/nifti/malformed/crash-1.nii");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("crash-1.nii"), std::string::npos) << r.out;
}

}  // namespace
