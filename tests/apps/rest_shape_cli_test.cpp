// respira rest-shape: a shell hanging from its top cap, observed loaded
// (upright, gravity -z). The written rest-shape scene, settled under the same
// gravity, must reproduce the observed geometry within 0.1 mm; the summary
// gives the iterations and the residual in mm; bad options exit 2 naming them.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "cli_test_util.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/scene.h"
#include "respira/sim/geometry.h"
#include "respira/sim/rest_shape.h"

namespace respira {
namespace {

namespace fs = std::filesystem;

class RestShapeCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("respira_rest_shape_cli_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "observed");
    data_io::Mesh mesh;
    sim::MakeIcosphere(2, 0.05, Eigen::Vector3d::Zero(), &mesh.V, &mesh.F);  // 162 nodes
    mesh.unit = data_io::LengthUnit::kMetre;
    observed_ = mesh.V.transpose();
    data_io::WriteMesh((dir_ / "observed" / "shell.ply").string(), mesh);
    std::ofstream((dir_ / "observed" / "scene.json").string()) << R"({
      "format": "respira-scene", "version": 1,
      "simulation": {"time_step_s": 2e-4, "duration_s": 0.1},
      "regions": [{"name": "shell", "mesh": {"file": "shell.ply", "units": "m"}, "mass_kg": 2.0,
                   "k_elasticity_N_per_m": 200,
                   "membrane": {"youngs_modulus_times_thickness_N_per_m": 1e4, "poisson_ratio": 0.3,
                                "bending_modulus_N_m": 1e-3}}],
      "constraints": [{"type": "fixed", "elements": {"above_z_m": 0.02}}]
    })";
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  sim::Matrix3X<double> observed_;
};

TEST_F(RestShapeCli, UprightHangingShellHoldsStill) {
  std::string out;
  const std::string scene = (dir_ / "observed" / "scene.json").string();
  const std::string rest_dir = (dir_ / "rest").string();
  ASSERT_EQ(testing::RunRespira("rest-shape '" + scene + "' --posture upright --out '" + rest_dir + "'", &out), 0)
      << out;
  nlohmann::json summary;
  std::ifstream(rest_dir + "/rest_shape.json") >> summary;
  EXPECT_TRUE(summary["converged"].get<bool>()) << summary.dump(2);
  EXPECT_LT(summary["residual_mm"].get<double>(), 0.01);
  EXPECT_GE(summary["iterations"].get<int>(), 2);
  // A real load: taken as its own rest shape the observation sags by 0.52 mm
  // (measured), five times the 0.1 mm the rest shape must hold it to.
  EXPECT_GT(summary["sag_of_observation_as_rest_mm"].get<double>(), 0.4);

  data_io::Scene rest = data_io::LoadScene(rest_dir + "/scene.json");
  EXPECT_EQ(rest.model.gravity_m_per_s2, Eigen::Vector3d(0, 0, -9.81));
  ASSERT_EQ(rest.model.num_elements(), observed_.cols());
  sim::EquilibriumOptions eo;
  eo.simulation = rest.options;
  eo.speed_tolerance_m_per_s = 1e-8;
  const sim::EquilibriumSummary es = sim::SettleToEquilibrium(&rest.model, eo);
  ASSERT_TRUE(es.converged) << es.message;
  EXPECT_LT((rest.model.x - observed_).colwise().norm().maxCoeff(), 1e-4);
}

TEST_F(RestShapeCli, BadOptionsNameThemselves) {
  std::string out;
  const std::string scene = (dir_ / "observed" / "scene.json").string();
  EXPECT_EQ(testing::RunRespira("rest-shape '" + scene + "' --posture none --out '" + (dir_ / "r").string() + "'",
                                &out),
            2);
  EXPECT_NE(out.find("--posture"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(testing::RunRespira("rest-shape '" + (dir_ / "missing.json").string() + "' --posture supine --out '" +
                                    (dir_ / "r").string() + "'",
                                &out),
            2);
  EXPECT_NE(out.find("missing.json"), std::string::npos) << out;
}

}  // namespace
}  // namespace respira
