// The phantoms library: the scene in memory is the one written to disk (the
// same model, element by element), options are checked by name, the trunk's
// anatomy names its parts and landmarks, the sphere writes metres, and the
// progress callback runs from 0 to 1.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "respira/data_io/mesh_io.h"
#include "respira/data_io/scene.h"
#include "respira/phantoms/biceps.h"
#include "respira/phantoms/complex_object.h"
#include "respira/phantoms/rbc.h"
#include "respira/phantoms/sphere.h"
#include "respira/phantoms/trunk.h"
#include "respira/sim/geometry.h"

namespace respira::phantoms {
namespace {

namespace fs = std::filesystem;

class PhantomsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() / ("respira_phantoms_" + std::to_string(::getpid()))).string();
    fs::remove_all(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  // The model loaded from memory equals the one loaded from the written files.
  void ExpectSameModel(const PhantomScene& scene, const std::string& dir) {
    WritePhantomScene(scene, dir);
    const data_io::Scene from_memory = scene.Load();
    const data_io::Scene from_disk = data_io::LoadScene(dir + "/scene.json");
    ASSERT_EQ(from_memory.model.num_elements(), from_disk.model.num_elements());
    EXPECT_EQ(from_memory.model.x, from_disk.model.x);  // bit for bit
    EXPECT_EQ(from_memory.model.mass_kg, from_disk.model.mass_kg);
    EXPECT_EQ(from_memory.model.regions.size(), from_disk.model.regions.size());
    EXPECT_EQ(from_memory.model.links.size(), from_disk.model.links.size());
    EXPECT_EQ(from_memory.options.time_step_s, from_disk.options.time_step_s);
    EXPECT_EQ(from_memory.options.time_step_s, scene.time_step_s);
  }
  std::string dir_;
};

TEST_F(PhantomsTest, InMemoryScenesAreTheWrittenOnes) {
  SphereOptions sphere;
  sphere.nodes = 162;
  ExpectSameModel(MakeSpherePhantom(sphere), dir_ + "/sphere");
  RbcOptions rbc;
  rbc.nodes = 162;
  const PhantomScene cell = MakeRbcPhantom(rbc);
  ExpectSameModel(cell, dir_ + "/rbc");
  EXPECT_TRUE(fs::exists(dir_ + "/rbc/protocol.json"));
  ComplexObjectOptions complex;
  complex.nodes = 162;
  ExpectSameModel(MakeComplexObjectPhantom(complex), dir_ + "/complex");
  BicepsOptions biceps;
  biceps.mean_edge_m = 0.02;
  ExpectSameModel(MakeBicepsPhantom(biceps), dir_ + "/biceps");
  TrunkOptions trunk;
  trunk.mean_edge_m = 0.02;
  trunk.ribs = 5;
  ExpectSameModel(MakeTrunkPhantom(trunk).scene, dir_ + "/trunk");
}

TEST_F(PhantomsTest, RbcTweezersPullBalancedBeadSizedPatchesThroughTheTablesStaircase) {
  // Mills et al. 2004: 4 um beads at opposite ends; the 13 force levels of
  // tests/data/rbc/mills2004_korali.txt (pN).
  RbcOptions rbc;
  rbc.nodes = 642;
  rbc.force_pN = {0, 15.987, 19.338, 30.754, 38.365, 47.245, 67.964, 87.837, 108.949, 130.513, 150.809, 172.374,
                  192.688};
  const data_io::Scene scene = MakeRbcPhantom(rbc).Load();
  const sim::Model<double>& m = scene.model;
  ASSERT_EQ(m.local_forces.size(), 2u);
  const double R = 0.5 * rbc.diameter_m;
  size_t patch_nodes[2] = {0, 0};
  for (int side = 0; side < 2; ++side) {
    const sim::LocalForce& f = m.local_forces[side];
    const Eigen::Vector3d rim((side == 0 ? 1 : -1) * R, 0, 0);
    patch_nodes[side] = f.elements.size();
    // Every node within the bead's radius of the rim point, and only those.
    size_t within = 0;
    for (Eigen::Index e = 0; e < m.x.cols(); ++e) within += (m.x.col(e) - rim).norm() <= 2e-6 ? 1 : 0;
    EXPECT_EQ(f.elements.size(), within);
    for (sim::Index e : f.elements) EXPECT_LE((m.x.col(e) - rim).norm(), 2e-6 + 1e-15);
    // The staircase: 0 then each level held (factor of the largest force).
    std::vector<double> levels;
    for (const sim::TimeEvent& ev : f.factor.events())
      if (levels.empty() || ev.value != levels.back()) levels.push_back(ev.value);
    ASSERT_EQ(levels.size(), rbc.force_pN.size());
    for (size_t k = 0; k < levels.size(); ++k)
      EXPECT_NEAR(levels[k] * f.force_N.x() * f.elements.size(), (side == 0 ? 1 : -1) * rbc.force_pN[k] * 1e-12,
                  1e-24)
          << "level " << k;
  }
  // Balanced: as many nodes on each patch, equal and opposite totals.
  EXPECT_EQ(patch_nodes[0], patch_nodes[1]);
  EXPECT_GE(patch_nodes[0], 10u) << "a 4 um patch on a 642-node cell";
  const Eigen::Vector3d total = m.local_forces[0].force_N * double(patch_nodes[0]) +
                                m.local_forces[1].force_N * double(patch_nodes[1]);
  EXPECT_LT(total.norm(), 1e-25);
  // A 2 um bead holds fewer nodes.
  rbc.bead_diameter_m = 2e-6;
  EXPECT_LT(MakeRbcPhantom(rbc).Load().model.local_forces[0].elements.size(), patch_nodes[0]);
}

TEST_F(PhantomsTest, BadOptionsNameTheOption) {
  std::string error;
  TrunkOptions trunk;
  EXPECT_TRUE(trunk.IsValid(&error)) << error;
  trunk.wall_k_N_per_m = -1;
  EXPECT_FALSE(trunk.IsValid(&error));
  EXPECT_EQ(error, "wall_k_N_per_m: a stiffness must be finite and >= 0 (N/m)");
  try {
    MakeTrunkPhantom(trunk);
    ADD_FAILURE() << "no OptionError";
  } catch (const OptionError& e) {
    EXPECT_EQ(e.option(), "wall_k_N_per_m");
  }
  trunk = TrunkOptions();
  trunk.width_m = 0.1;
  EXPECT_FALSE(trunk.IsValid(&error));
  EXPECT_EQ(error, "width_m: must be in [0.15, 0.6] m");
  trunk = TrunkOptions();
  trunk.bucket_handle_deg = 95;
  EXPECT_FALSE(trunk.IsValid(&error));
  EXPECT_EQ(error, "bucket_handle_deg: must be in [0, 90] degrees (0: pump handle only)");
  SphereOptions sphere;
  sphere.nodes = 1000;
  EXPECT_FALSE(sphere.IsValid(&error));
  EXPECT_EQ(error.rfind("nodes: an icosphere has 10 * 4^k + 2 nodes; 1000 is not one of them", 0), 0u)
      << error;
  RbcOptions rbc;
  rbc.force_pN.clear();
  EXPECT_FALSE(rbc.IsValid(&error));
  EXPECT_EQ(error, "force_pN: give at least one force level");
  rbc = RbcOptions();
  rbc.bead_diameter_m = 8e-6;
  EXPECT_FALSE(rbc.IsValid(&error));
  EXPECT_EQ(error, "bead_diameter_m: must be positive and less than the cell's diameter");
  ComplexObjectOptions complex;
  complex.bone_length_m = 0.07;
  EXPECT_FALSE(complex.IsValid(&error));
  EXPECT_EQ(error.rfind("bone_length_m: ", 0), 0u) << error;
  BicepsOptions biceps;
  biceps.mean_edge_m = 0.05;
  EXPECT_FALSE(biceps.IsValid(&error));
  EXPECT_EQ(error, "mean_edge_m: the mean edge must be in [0.002, 0.02] m");
}

TEST_F(PhantomsTest, TrunkAnatomyNamesItsPartsAndLandmarks) {
  TrunkOptions options;
  options.mean_edge_m = 0.02;
  options.ribs = 5;
  const TrunkPhantom trunk = MakeTrunkPhantom(options);
  const TrunkAnatomy& a = trunk.anatomy;
  ASSERT_EQ(a.ribs.size(), 10u);
  EXPECT_EQ(a.ribs[0], "rib_R01");
  EXPECT_EQ(a.ribs[1], "rib_L01");
  EXPECT_EQ(a.ribs[9], "rib_L05");
  const data_io::Scene scene = trunk.scene.Load();
  for (const std::string& name : {a.spine, a.sternum, a.diaphragm, a.abdomen, a.mediastinum, a.lungs, a.skin})
    EXPECT_GE(scene.model.FindRegion(name), 0) << name;
  for (const std::string& rib : a.ribs) EXPECT_GE(scene.model.FindRegion(rib), 0) << rib;
  // Every landmark is a vertex of its region's mesh.
  for (const TrunkLandmark& l : a.landmarks) {
    const data_io::Mesh& mesh = trunk.scene.Mesh(l.region);
    EXPECT_GE(l.vertex, 0) << l.name;
    EXPECT_LT(l.vertex, mesh.V.rows()) << l.name;
  }
  EXPECT_EQ(a.landmarks.size(), 10u + 5u);
  // The dome apex is the diaphragm's highest vertex, 0.12 height above the rim (z = 0).
  const data_io::Mesh& dome = trunk.scene.Mesh("diaphragm");
  const int apex = a.Landmark("dome_apex").vertex;
  EXPECT_DOUBLE_EQ(dome.V(apex, 2), dome.V.col(2).maxCoeff());
  EXPECT_NEAR(dome.V(apex, 2), 0.12 * options.height_m, 1e-6);
  // The anterior abdominal wall point faces forward (+y), below the rim; the
  // skin landmarks lie in front of it and of the sternum.
  const Eigen::Vector3d front = trunk.scene.Mesh("abdomen").V.row(a.Landmark("abdomen_front").vertex);
  EXPECT_GT(front.y(), 0.05);
  EXPECT_LT(front.z(), 0);
  const Eigen::Vector3d skin_front = trunk.scene.Mesh("skin").V.row(a.Landmark("skin_abdomen_front").vertex);
  EXPECT_GT(skin_front.y(), front.y());
  EXPECT_NEAR(skin_front.z(), front.z(), 0.03);
  const Eigen::Vector3d skin_sternum = trunk.scene.Mesh("skin").V.row(a.Landmark("skin_sternum").vertex);
  EXPECT_GT(skin_sternum.y(), trunk.scene.Mesh("sternum").V.col(1).mean());
  // The rim is shared with the abdomen: rim vertices sit at z = 0.
  ASSERT_FALSE(a.diaphragm_rim.empty());
  for (int v : a.diaphragm_rim) EXPECT_NEAR(dome.V(v, 2), 0.0, 1e-6);
  EXPECT_THROW(a.Landmark("navel"), std::out_of_range);
}

// Issue 8 item 4: at t = 0 every layer node of the trunk lies at its mesh
// position (bound, not moved to a closest point), so the lung volume is that
// of lungs.ply and no triangle collapses. Default trunk, a coarse one, and
// the coarse 12-rib trunk with lung mechanics, whose lungs are those of a
// quiet end-expiration (2.5-3 L; measured 2.81 L; issue 12 item 3).
TEST_F(PhantomsTest, TrunkLayersStartAtTheirMeshes) {
  for (const auto& [edge_m, ribs, lung_mechanics] :
       {std::tuple<double, int, bool>{0.01, 12, false}, {0.02, 5, false}, {0.02, 12, true}}) {
    TrunkOptions options;
    options.mean_edge_m = edge_m;
    options.ribs = ribs;
    options.lung_mechanics = lung_mechanics;
    const TrunkPhantom trunk = MakeTrunkPhantom(options);
    if (lung_mechanics) {
      const data_io::Mesh& lungs = trunk.scene.Mesh(trunk.anatomy.lungs);
      EXPECT_GT(sim::MeshVolume(lungs.V, lungs.F), 2.5e-3);
      EXPECT_LT(sim::MeshVolume(lungs.V, lungs.F), 3.0e-3);
    }
    const data_io::Scene scene = trunk.scene.Load();
    const sim::Model<double>& m = scene.model;
    for (const std::string& name : {trunk.anatomy.lungs, trunk.anatomy.skin}) {
      const int r = m.FindRegion(name);
      ASSERT_GE(r, 0) << name;
      const data_io::Mesh& mesh = trunk.scene.Mesh(name);
      const auto& elements = m.regions[r].elements;
      ASSERT_EQ(static_cast<Eigen::Index>(elements.size()), mesh.V.rows()) << name;
      Eigen::MatrixX3d X(mesh.V.rows(), 3);
      double worst = 0;
      for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
        X.row(i) = m.x.col(elements[i]).transpose();
        worst = std::max(worst, (X.row(i) - mesh.V.row(i)).norm());
      }
      EXPECT_LT(worst, 1e-6) << name << " at " << edge_m << " m";
      const double v0 = sim::MeshVolume(X, mesh.F), v_mesh = sim::MeshVolume(mesh.V, mesh.F);
      if (name == trunk.anatomy.lungs) {
        EXPECT_NEAR(v0 / v_mesh, 1.0, 1e-9) << edge_m;
      }
      double smallest = 1e300;
      for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
        const Eigen::Vector3d a = X.row(mesh.F(f, 0)), b = X.row(mesh.F(f, 1)), c = X.row(mesh.F(f, 2));
        smallest = std::min(smallest, 0.5 * (b - a).cross(c - a).norm());
      }
      // No zero-area triangle: the smallest is a sizeable fraction of edge^2.
      EXPECT_GT(smallest, 0.01 * edge_m * edge_m) << name << " at " << edge_m << " m";
    }
  }
}

// Issue 8 item 6: the sphere is written in metres like the other phantoms.
TEST_F(PhantomsTest, SphereWritesMetres) {
  SphereOptions options;
  options.nodes = 162;
  options.radius_m = 0.05;
  WriteSpherePhantom(options, dir_);
  std::ifstream in(dir_ + "/scene.json");
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("\"units\": \"m\""), std::string::npos);
  EXPECT_EQ(text.str().find("\"mm\""), std::string::npos);
  const data_io::Mesh mesh = data_io::ReadMesh(dir_ + "/sphere.ply");
  EXPECT_NEAR(mesh.V.rowwise().norm().maxCoeff(), 0.05, 1e-8);  // float32 of 0.05 m
  EXPECT_NEAR(mesh.V.rowwise().norm().minCoeff(), 0.05, 1e-8);
}

// Issue 8 item 9: a long build reports progress from 0 to 1 with stages.
TEST_F(PhantomsTest, ProgressRunsFromZeroToOne) {
  std::vector<double> fractions;
  std::vector<std::string> stages;
  SphereOptions options;
  options.nodes = 162;
  options.progress = [&](double f, const std::string& stage) {
    fractions.push_back(f);
    stages.push_back(stage);
  };
  MakeSpherePhantom(options);
  ASSERT_GE(fractions.size(), 3u);
  EXPECT_EQ(fractions.front(), 0.0);
  EXPECT_EQ(fractions.back(), 1.0);
  for (size_t i = 1; i < fractions.size(); ++i) EXPECT_GE(fractions[i], fractions[i - 1]);
  EXPECT_EQ(stages.front(), "meshing");
}

}  // namespace
}  // namespace respira::phantoms
