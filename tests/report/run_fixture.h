#pragma once
// A small synthetic fit run directory with known errors, written by the
// report tests (the layout of FIT_CONTRACT / docs/FIT_FORMAT.md):
//   markers: three markers moving linearly in time, sampled at 10 Hz over
//            [0, 1] s; the simulated ones are the measured plus a constant
//            offset of 1, 2 and 3 mm (marker A misses one sample)
//   surfaces: per phase, a measured height field over a 62.5 mm square (a 5x5
//            grid: border at 0, the 3x3 interior at 1..9 h, plus 0.5 h per phase; h = 1/1024 m)
//            against a simulated plane z = 0 over the same square
//   loop:    measured (P, V) = (P0 + a cos wt, V0 + b sin wt), 200 samples of one period; simulated
//            V = V0 + C (P - P0) with P = P0 + A sin wt, C A = 0.9 b, so the simulated volume is 0.9 times
//            the measured swing
//   parameters: two, one with a truth
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "respira/data_io/markers.h"
#include "respira/data_io/mesh_io.h"

namespace respira::report::testing {

namespace fs = std::filesystem;

struct FixtureTruth {
  static constexpr double kPi = 3.14159265358979323846;
  static constexpr int kLoopSamples = 200;
  static constexpr double kP0 = 500, kA = 300, kV0 = 3e-3, kB = 5e-4, kPeriod = 4.0;
  static constexpr double kSimAmplitude = 400;                     // Pa
  static constexpr double kCompliance = 0.9 * kB / kSimAmplitude;  // m3 per Pa
  static constexpr int kPhases = 3;
  // PLY stores floats: lengths that floats hold exactly (1/64 m grid, 1/1024 m ~ 1 mm heights).
  static constexpr double kSpacing = 1.0 / 64, kHeightUnit = 1.0 / 1024;
};

inline void WriteText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

inline void WriteJson(const fs::path& path, const nlohmann::json& j) { WriteText(path, j.dump(1)); }

// A CSV of one period of the loop: the header, then kLoopSamples rows of
// t and row(w t) (w = 2 pi / kPeriod), at full precision.
template <typename Row>
void WriteLoopCsv(const fs::path& path, const std::string& header, Row row) {
  using T = FixtureTruth;
  std::string text = header + "\n";
  for (int i = 0; i < T::kLoopSamples; ++i) {
    const double t = T::kPeriod * i / T::kLoopSamples;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", t);
    text += buf;
    for (double v : row(2 * T::kPi / T::kPeriod * t)) {
      std::snprintf(buf, sizeof buf, ",%.17g", v);
      text += buf;
    }
    text += "\n";
  }
  WriteText(path, text);
}

// The measured height field (5 x 5 grid, 10 mm spacing) of phase `phase`.
inline data_io::Mesh HeightField(int phase) {
  data_io::Mesh m;
  m.V.resize(25, 3);
  m.F.resize(32, 3);
  int interior = 0;
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 5; ++i) {
      const bool border = i == 0 || j == 0 || i == 4 || j == 4;
      const double h = border ? 0.0 : FixtureTruth::kHeightUnit * (++interior + 0.5 * phase);
      m.V.row(5 * j + i) << FixtureTruth::kSpacing * i, FixtureTruth::kSpacing * j, h;
    }
  int f = 0;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) {
      const int a = 5 * j + i;
      m.F.row(f++) << a, a + 1, a + 6;
      m.F.row(f++) << a, a + 6, a + 5;
    }
  return m;
}

inline data_io::Mesh Plane() {
  data_io::Mesh m;
  m.V.resize(4, 3);
  const double L = 4 * FixtureTruth::kSpacing;
  m.V << 0, 0, 0, L, 0, 0, L, L, 0, 0, L, 0;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 2, 3;
  return m;
}

inline void WriteSyntheticRun(const fs::path& dir) {
  using T = FixtureTruth;
  fs::remove_all(dir);
  fs::create_directories(dir / "inputs");
  // Markers (measured, marker file clock = simulation clock here).
  const char* labels[3] = {"A", "B", "C"};
  const char* regions[3] = {"skin", "skin", "sternum"};
  data_io::MarkerTrajectories mt;
  mt.Resize(11, 3);
  mt.labels = {"A", "B", "C"};
  mt.rate_hz = 10;
  for (int f = 0; f < 11; ++f)
    for (int k = 0; k < 3; ++k) {
      const double t = 0.1 * f;
      mt.positions_m.block<1, 3>(f, 3 * k) << 0.1 * k + 0.01 * t, 0.2 - 0.02 * t, 0.005 * t;
      mt.valid(f, k) = true;
    }
  mt.positions_m.block<1, 3>(4, 0).setConstant(NAN);  // a gap in A
  mt.valid(4, 0) = false;
  data_io::WriteMarkerCsv((dir / "inputs/markers.csv").string(), mt);
  std::string sim = "time_s";
  for (const char* l : labels) sim += std::string(",") + l + ".x_m," + l + ".y_m," + l + ".z_m";
  sim += "\n";
  for (int s = 0; s <= 40; ++s) {  // 40 Hz: linear motion, so interpolation is exact
    const double t = 0.025 * s;
    char buf[512];
    std::snprintf(buf, sizeof buf, "%.17g", t);
    sim += buf;
    for (int k = 0; k < 3; ++k) {
      const double off = 1e-3 * (k + 1);  // along (0.6, 0, 0.8): |offset| = off
      std::snprintf(buf, sizeof buf, ",%.17g,%.17g,%.17g", 0.1 * k + 0.01 * t + 0.6 * off, 0.2 - 0.02 * t,
                    0.005 * t + 0.8 * off);
      sim += buf;
    }
    sim += "\n";
  }
  WriteText(dir / "simulate/markers_simulated.csv", sim);

  // Surfaces.
  fs::create_directories(dir / "import");
  for (int p = 0; p < T::kPhases; ++p) {
    char name[64];
    std::snprintf(name, sizeof name, "import/diaphragm_phase%02d.ply", p);
    data_io::WriteMesh((dir / name).string(), HeightField(p));
    std::snprintf(name, sizeof name, "simulate/phase_%02d_diaphragm.ply", p);
    data_io::WriteMesh((dir / name).string(), Plane());
  }

  // The registered subject's diaphragm: one triangle under three corners of
  // the measured dome (all of whose heights are >= 0), 3, 4 and 5 h deep, so
  // its vertices are exactly 3, 4 and 5 h from the dome.
  {
    data_io::Mesh tri;
    const double L = 4 * T::kSpacing, h = T::kHeightUnit;
    tri.V.resize(3, 3);
    tri.V << 0, 0, -3 * h, L, 0, -4 * h, L, L, -5 * h;
    tri.F.resize(1, 3);
    tri.F << 0, 1, 2;
    fs::create_directories(dir / "register/subject");
    data_io::WriteMesh((dir / "register/subject/diaphragm.ply").string(), tri);
    WriteJson(dir / "register/subject/scene.json",
              {{"regions",
                {{{"name", "skin"}, {"mesh", {{"file", "skin.ply"}, {"units", "m"}}}},
                 {{"name", "diaphragm"}, {"mesh", {{"file", "diaphragm.ply"}, {"units", "m"}}}}}}});
  }

  // Loop.
  WriteLoopCsv(dir / "inputs/vp.csv", "time_s,lungs.volume_m3,abdomen_compartment.pressure_Pa",
               [](double wt) {
                 return std::vector<double>{T::kV0 + T::kB * std::sin(wt), T::kP0 + T::kA * std::cos(wt)};
               });
  WriteLoopCsv(dir / "simulate/monitors.csv",
               "time_s,lungs.volume_m3,abdomen_compartment.pressure_Pa,abdomen_compartment.volume_m3",
               [](double wt) {
                 const double P = T::kP0 + T::kSimAmplitude * std::sin(wt);
                 return std::vector<double>{T::kV0 + T::kCompliance * (P - T::kP0), P, 1e-3};
               });

  // Registration.
  nlohmann::json each = nlohmann::json::array();
  for (int k = 0; k < 3; ++k)
    each.push_back({{"label", labels[k]},
                    {"region", regions[k]},
                    {"measured_m", {0.1 * k, 0.2, 0.0}},
                    {"model_m", {0.1 * k, 0.2, 0.0005 * (k + 1)}},
                    {"residual_m", {0, 0, -0.0005 * (k + 1)}},
                    {"distance_m", 0.0005 * (k + 1)},
                    {"outlier", false}});
  auto stats = [](double mean, double rms, double max, double p95, int n) {
    return nlohmann::json{{"count", n}, {"mean_m", mean}, {"rms_m", rms}, {"max_m", max}, {"p95_m", p95}};
  };
  WriteJson(dir / "register/registration.json",
            {{"format", "respira-registration"},
             {"version", 1},
             {"inputs", {{"frame", 0}, {"frame_time_s", 0.0}}},
             {"warnings", {"a registration warning"}},
             {"similarity", {{"scale", 1.1}}},
             {"stages",
              {{{"name", "similarity"},
                {"termination_type", "converged"},
                {"markers", stats(0.01, 0.011, 0.015, 0.015, 3)},
                {"per_region",
                 {{"skin", stats(0.009, 0.0095, 0.01, 0.01, 2)},
                  {"sternum", stats(0.015, 0.015, 0.015, 0.015, 1)}}},
                {"per_surface", {{"dome", stats(0.02, 0.021, 0.03, 0.03, 25)}}}},
               {{"name", "piecewise"},
                {"termination_type", "converged"},
                {"markers", stats(0.001, 0.00108, 0.0015, 0.0015, 3)},
                {"per_region", nlohmann::json::object()},
                {"per_surface", nlohmann::json::object()}},
               {{"name", "tracking"}, {"termination_type", "skipped"}, {"markers", stats(0, 0, 0, 0, 0)}}}},
             {"markers", {{"inliers", stats(0.001, 0.00108, 0.0015, 0.0015, 3)}, {"each", each}}},
             {"per_region",
              {{"skin", stats(0.00075, 0.00079, 0.001, 0.001, 2)},
               {"sternum", stats(0.0015, 0.0015, 0.0015, 0.0015, 1)}}},
             {"surfaces",
              {// A surface of another region first: the report takes the diaphragm's.
               {{"name", "skin_scan"},
                {"region", "skin"},
                {"alignment", {{1, 0, 0, 0.5}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}},
                {"measured_to_model", stats(0.05, 0.05, 0.05, 0.05, 10)},
                {"hausdorff_m", 0.06}},
               {{"name", "dome"},
                {"region", "diaphragm"},
                {"alignment", {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}},
                {"measured_to_model", stats(0.002, 0.0025, 0.004, 0.004, 25)},
                {"hausdorff_m", 0.0045}}}}});

  // Tracking (registered marker RMS per frame).
  WriteText(dir / "register/tracking.csv", "time_s,marker_rms_m\n0,0.001\n0.5,0.0012\n1,0.0011\n");

  // Calibration.
  WriteJson(dir / "calibrate/calibration.json", {{"format", "respira-calibration-result"},
                                                 {"version", 1},
                                                 {"parameters",
                                                  {{{"name", "k_lungs"},
                                                    {"value", 105.0},
                                                    {"standard_error", 2.5},
                                                    {"ci95", {100.1, 109.9}},
                                                    {"lower", 10},
                                                    {"upper", 1000},
                                                    {"identifiable", true},
                                                    {"at_bound", false}},
                                                   {{"name", "damping"},
                                                    {"value", 0.5},
                                                    {"standard_error", nullptr},
                                                    {"ci95", nullptr},
                                                    {"lower", 0.1},
                                                    {"upper", 0.5},
                                                    {"identifiable", false},
                                                    {"at_bound", true}}}}});

  // The run's own records.
  const std::string markers_path = (dir / "inputs/markers.csv").string();
  WriteJson(dir / "fit.json",
            {{"format", "respira-fit-run"},
             {"version", 1},
             {"subject_id", "SYN01"},
             {"status", "completed"},
             {"title", "synthetic run"},
             {"stages",
              {{{"name", "import"},
                {"status", "completed"},
                {"wall_time_s", 0.5},
                {"message", ""},
                {"warnings", {"an import warning"}}},
               {{"name", "register"}, {"status", "completed"}, {"wall_time_s", 2.0}, {"message", ""}},
               {{"name", "rest_shape"}, {"status", "skipped"}, {"wall_time_s", 0.0}, {"message", "issue 12"}},
               {{"name", "calibrate"}, {"status", "completed"}, {"wall_time_s", 30.0}, {"message", ""}},
               {{"name", "simulate"}, {"status", "completed"}, {"wall_time_s", 3.0}, {"message", ""}}}},
             {"clock",
              {{"method", "acquisition_time"},
               {"phase_times_s", {0.0, 0.4, 0.8}},
               {"phase_times_simulation_s", {0.0, 0.4, 0.8}},
               {"reference_phase", 0},
               {"marker_time_offset_s", 0.0}}},
             {"inputs", {{"markers", markers_path}, {"curves", {"inputs/vp.csv"}}}},
             {"truth", {{"parameters", {{{"name", "k_lungs"}, {"truth", 100.0}}}}}}});
  WriteJson(dir / "provenance.json",
            {{"program", {{"version", "0.1.0"}, {"git_commit", "abc123"}}},
             {"machine", {{"hostname", "test"}, {"cores", 2}, {"os", "Linux"}}},
             {"started_utc", "2026-12-15T19:00:00Z"},
             {"finished_utc", "2026-12-15T19:01:00Z"},
             {"inputs", {{{"path", markers_path}, {"sha256", "00ff"}, {"size_bytes", 1234}}}}});
  WriteJson(dir / "calibrate/.stage.json",
            {{"stage", "calibrate"}, {"status", "completed"}, {"wall_time_s", 30.0}, {"warnings", {"slow"}}});
}

}  // namespace respira::report::testing
