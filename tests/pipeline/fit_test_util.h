#pragma once
// A small subject for the fit pipeline's tests, generated in test code (the
// demo's generator, pipeline/synthetic_subject.h, writes the real thing): the
// 20 mm trunk moved by a known rigid motion (a rotation about the vertical
// axis, so that gravity and the breath's dynamics are unchanged and the
// subject's lung volume curve is the generic's), as
//   markers.csv     every 25th front/side skin vertex, 3 frames at 100 Hz
//   placement.json  the placement map of those vertices
//   labels.nii      a 4-phase label map (1 lung above, 2 abdomen below) of the
//                   subject's diaphragm, lowered by 0, 4, 8, 4 mm per phase
//   volume.csv      the generic trunk's lung volume over the first 0.3 s of its 0.5 s breath
//   fit.json        a configuration of all of it (calibration: the diaphragm's
//                   contraction stiffness as a factor, truth 1, start 1.4)
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "respira/data_io/markers.h"
#include "respira/data_io/nifti.h"
#include "respira/data_io/scene.h"
#include "respira/phantoms/trunk.h"
#include "respira/sim/simulator.h"

namespace respira::testing {

namespace fit_fs = std::filesystem;

inline Eigen::Matrix4d FitTwinTruth() {
  Eigen::Matrix4d S = Eigen::Matrix4d::Identity();
  S.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(4 * 3.14159265358979323846 / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  S.topRightCorner<3, 1>() = Eigen::Vector3d(0.015, -0.01, 0.005);
  return S;
}

inline Eigen::Vector3d Apply(const Eigen::Matrix4d& S, const Eigen::Vector3d& p) {
  return S.topLeftCorner<3, 3>() * p + S.topRightCorner<3, 1>();
}

inline void WriteTextFile(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// The subject's files under dir; returns the fit configuration's path.
inline std::string MakeFitTwin(const std::string& dir) {
  fit_fs::create_directories(dir);
  phantoms::TrunkOptions t;
  t.mean_edge_m = 0.02;
  t.period_s = 0.5;
  t.contraction_s = 0.2;
  t.relaxation_s = 0.2;
  t.duration_s = 0.5;
  phantoms::WriteTrunkPhantom(t, dir + "/generic");
  data_io::Scene scene = data_io::LoadScene(dir + "/generic/scene.json");
  const sim::Model<double>& m = scene.model;
  const Eigen::Matrix4d S = FitTwinTruth();

  // Markers and their placement.
  const auto& skin = m.regions[static_cast<size_t>(m.FindRegion("skin"))];
  std::vector<int> vertices;
  for (size_t i = 0; i < skin.elements.size(); i += 25)
    if (m.x(1, skin.elements[i]) > -0.05) vertices.push_back(static_cast<int>(i));
  data_io::MarkerTrajectories traj;
  for (size_t k = 0; k < vertices.size(); ++k) traj.labels.push_back("M" + std::to_string(100 + k));
  traj.rate_hz = 100;
  traj.Resize(3, static_cast<int>(vertices.size()));
  for (int f = 0; f < 3; ++f)
    for (size_t k = 0; k < vertices.size(); ++k)
      traj.Set(f, static_cast<int>(k), Apply(S, m.x.col(skin.elements[static_cast<size_t>(vertices[k])])));
  data_io::WriteMarkerCsv(dir + "/markers.csv", traj);
  std::ostringstream map;
  map << R"({"format": "respira-marker-placement", "version": 1, "markers": [)";
  for (size_t k = 0; k < vertices.size(); ++k)
    map << (k ? ",\n" : "") << R"({"label": ")" << traj.labels[k] << R"(", "region": "skin", "vertex": )"
        << vertices[k] << "}";
  map << "]}\n";
  WriteTextFile(dir + "/placement.json", map.str());

  // The label map: the subject diaphragm's height over each voxel column.
  const auto& dome = m.regions[static_cast<size_t>(m.FindRegion("diaphragm"))];
  std::map<sim::Index, Eigen::Vector3d> p;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (auto e : dome.elements) {
    p[e] = Apply(S, m.x.col(e));
    lo = lo.cwiseMin(p[e]);
    hi = hi.cwiseMax(p[e]);
  }
  const double h = 0.004;  // voxel edge, m
  lo -= Eigen::Vector3d(2 * h, 2 * h, 0.04);
  hi += Eigen::Vector3d(2 * h, 2 * h, 0.04);
  data_io::Volume v;
  const int64_t nx = static_cast<int64_t>((hi.x() - lo.x()) / h),
                ny = static_cast<int64_t>((hi.y() - lo.y()) / h),
                nz = static_cast<int64_t>((hi.z() - lo.z()) / h);
  const double drop_m[4] = {0.0, 0.004, 0.008, 0.004};
  v.dims = {nx, ny, nz, 4};
  v.data.assign(static_cast<size_t>(nx * ny * nz * 4), 0.0f);
  v.T_ras_from_voxel.topLeftCorner<3, 3>() = h * Eigen::Matrix3d::Identity();
  v.T_ras_from_voxel.topRightCorner<3, 1>() = lo;
  v.affine_source = data_io::AffineSource::kSform;
  v.voxel_size_m = Eigen::Vector3d::Constant(h);
  v.frame_interval_s = 0.1;
  for (int64_t i = 0; i < nx; ++i)
    for (int64_t j = 0; j < ny; ++j) {
      const double x = lo.x() + h * i, y = lo.y() + h * j;
      double top = -1e9;  // the highest crossing of the vertical line (x, y)
      for (Eigen::Index f = 0; f < dome.triangles.rows(); ++f) {
        const Eigen::Vector3d a = p[dome.triangles(f, 0)], b = p[dome.triangles(f, 1)],
                              c = p[dome.triangles(f, 2)];
        const double det = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
        if (std::abs(det) < 1e-14) continue;
        const double u = ((x - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (y - a.y())) / det;
        const double w = ((b.x() - a.x()) * (y - a.y()) - (x - a.x()) * (b.y() - a.y())) / det;
        if (u < 0 || w < 0 || u + w > 1) continue;
        top = std::max(top, a.z() + u * (b.z() - a.z()) + w * (c.z() - a.z()));
      }
      if (top < -1e8) continue;
      for (int64_t t4 = 0; t4 < 4; ++t4)
        for (int64_t k = 0; k < nz; ++k) {
          const double z = lo.z() + h * k, d = z - (top - drop_m[t4]);
          if (std::abs(d) < 0.03)
            v.data[static_cast<size_t>(i + nx * (j + ny * (k + nz * t4)))] = d > 0 ? 1.0f : 2.0f;
        }
    }
  data_io::NiftiWriteOptions wo;
  wo.datatype = 2;
  data_io::WriteNifti(dir + "/labels.nii", v, wo);

  // The generic's lung volume over its breath (= the subject's: a rigid motion).
  {
    sim::SimulationOptions o = scene.options;
    o.duration_s = 0.3;
    o.time_step_s = 0.001;
    o.monitor_every_n_steps = 10;
    sim::Model<double> model = scene.model;
    sim::Simulator<double> s(&model, o);
    const auto& cols = s.MonitorColumns();
    const size_t col =
        static_cast<size_t>(std::find(cols.begin(), cols.end(), "lungs.volume_m3") - cols.begin());
    std::ostringstream csv;
    csv.precision(17);
    csv << "time_s,lungs.volume_m3\n";
    s.Run([&](const sim::Simulator<double>& sm) {
      if (sm.steps() % 20 == 0 && col < cols.size())
        csv << sm.time_s() << "," << sm.SampleMonitors()[col] << "\n";
      return true;
    });
    WriteTextFile(dir + "/volume.csv", csv.str());
  }

  nlohmann::json c = {
      {"format", "respira-fit"},
      {"version", 1},
      {"subject",
       {{"id", "TWIN"},
        {"markers", {{"file", "markers.csv"}, {"placement", "placement.json"}, {"marker_sigma_mm", 1.0}}},
        {"mri",
         {{"file", "labels.nii"},
          {"label_lung", {1}},
          {"label_abdomen", {2}},
          {"frame", "markers"},
          {"phase_times_s", {0.0, 0.1, 0.2, 0.25}},
          {"reference_phase", 0}}},
        {"curves", {{{"file", "volume.csv"}}}}}},
      {"model", {{"scene", "generic/scene.json"}}},
      {"registration", {{"accept_poor_fit", true}}},
      {"calibration",
       {{"scene", "@register/subject/scene.json"},
        {"simulation", {{"duration_s", 0.3}, {"time_step_s", 0.001}}},
        {"parameters",
         {{{"name", "diaphragm_k"},
           {"pointers", {"/regions/name=diaphragm/contraction/k_N_per_m"}},
           {"mode", "factor"},
           {"start", 1.4},
           {"lower", 0.5},
           {"upper", 2.0}}}},
        {"data",
         {{{"kind", "monitor"},
           {"file", "volume.csv"},
           {"columns", {{"lungs.volume_m3", 1}}},
           {"sigma", 1e-6}}}},
        {"solver", {{"derivatives", "forward"}, {"max_iterations", 6}}}}},
      {"simulation", {{"duration_s", 0.3}, {"frame_every_n_steps", 150}}},
      {"report", {{"title", "twin"}}}};
  WriteTextFile(dir + "/fit.json", c.dump(2));
  return dir + "/fit.json";
}

// `sha256sum FILE`'s digest.
inline std::string Sha256Sum(const std::string& path) {
  FILE* p = ::popen(("sha256sum '" + path + "'").c_str(), "r");
  char buf[128] = {0};
  const size_t n = p ? std::fread(buf, 1, 64, p) : 0;
  if (p) ::pclose(p);
  return std::string(buf, n);
}

}  // namespace respira::testing
