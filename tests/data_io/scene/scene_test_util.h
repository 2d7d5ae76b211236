#pragma once
// Fixtures of the scene tests: a scratch directory and small meshes.
#include <filesystem>
#include <string>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "respira/data_io/mesh_io.h"
#include "respira/sim/geometry.h"

namespace respira::data_io::testing {

// A fresh directory under the system temp dir, removed at destruction.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& tag) {
    path_ = (std::filesystem::temp_directory_path() /
             ("respira_" + tag + "_" + std::to_string(::getpid())))
                .string();
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// Icosphere of `subdivisions` levels and radius_m, as a mesh in `unit`.
inline Mesh Icosphere(int subdivisions, double radius_m, LengthUnit unit) {
  Eigen::MatrixX3d V;
  sim::MatrixX3i F;
  sim::MakeIcosphere(subdivisions, radius_m, Eigen::Vector3d::Zero(), &V, &F);
  Mesh m;
  m.V = V / MetresPer(unit);
  m.F = F;
  m.unit = unit;
  return m;
}

// The faces of `m` selected by keep(face centroid), with unused vertices
// dropped (vertex order preserved).
template <typename Keep>
Mesh SubMesh(const Mesh& m, Keep keep) {
  std::vector<int> faces, remap(m.V.rows(), -1);
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::RowVector3d c = (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))) / 3;
    if (keep(c)) faces.push_back(static_cast<int>(f));
  }
  for (int f : faces)
    for (int k = 0; k < 3; ++k) remap[m.F(f, k)] = 0;
  int next = 0;
  for (auto& r : remap)
    if (r == 0) r = next++;
  Mesh out;
  out.unit = m.unit;
  out.V.resize(next, 3);
  for (Eigen::Index v = 0; v < m.V.rows(); ++v)
    if (remap[v] >= 0) out.V.row(remap[v]) = m.V.row(v);
  out.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i)
    for (int k = 0; k < 3; ++k) out.F(static_cast<Eigen::Index>(i), k) = remap[m.F(faces[i], k)];
  return out;
}

// {"vertices": [...], "triangles": [...], "units": ...} of a mesh.
inline nlohmann::json InlineMesh(const Mesh& m) {
  nlohmann::json j;
  j["vertices"] = nlohmann::json::array();
  for (Eigen::Index v = 0; v < m.V.rows(); ++v) j["vertices"].push_back({m.V(v, 0), m.V(v, 1), m.V(v, 2)});
  j["triangles"] = nlohmann::json::array();
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) j["triangles"].push_back({m.F(f, 0), m.F(f, 1), m.F(f, 2)});
  j["units"] = LengthUnitToString(m.unit);
  return j;
}

}  // namespace respira::data_io::testing
