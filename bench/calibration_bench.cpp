// The twin trunk calibration (4 parameters started at 2x / 0.5x the truth)
// with exact derivatives (ceres::Jet) against central and forward
// differences, side by side: iterations, simulation-equivalents (a Jet run
// counted as its wall time over a double run's) and wall time.
//
//   build/bench/calibration_bench [--mean-edge-m 0.02] [--duration-s 4]
//
// The trunk is written by `respira phantom trunk` (default mesh, one 4 s
// breath unless told otherwise); the data are its own simulated lung volume
// and abdominal pressure curves (noise-free).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "respira/calibration/calibration.h"

namespace {

namespace fs = std::filesystem;
using respira::calibration::Derivatives;
using Json = nlohmann::json;

std::string g_mean_edge = "";  // empty: the phantom's default mesh
double g_duration_s = 4.0;
double g_period_s = 4.0;

std::string Dir() {
  static const std::string dir = [] {
    const fs::path d = fs::temp_directory_path() / "respira_calibration_bench";
    fs::remove_all(d);
    fs::create_directories(d);
    std::ostringstream cmd;
    // The phantom's phases (1.5 s + 1.5 s of a 4 s breath) scaled to the period.
    cmd << "'" << RESPIRA_CLI << "' phantom trunk --duration-s " << g_duration_s << " --period-s "
        << g_period_s << " --contraction-s " << 0.375 * g_period_s << " --relaxation-s " << 0.375 * g_period_s
        << (g_mean_edge.empty() ? "" : " --mean-edge-m " + g_mean_edge) << " --out '" << d.string()
        << "' >/dev/null";
    if (std::system(cmd.str().c_str()) != 0) {
      std::fprintf(stderr, "respira phantom trunk failed: %s\n", cmd.str().c_str());
      std::exit(1);
    }
    return d.string();
  }();
  return dir;
}

Json Params(const double* start) {
  const char* names[] = {"diaphragm_k", "abdominal_wall_k", "damping", "abdomen_k"};
  const char* ptrs[] = {"/regions/name=diaphragm/contraction/k_N_per_m",
                        "/loads/name=abdominal_wall/total_k_N_per_m", "/regions/*/damping_N_s_per_m",
                        "/regions/name=abdomen/k_elasticity_N_per_m"};
  const double lo[] = {60, 800, 0.25, 1}, hi[] = {400, 10000, 4, 20};
  Json ps = Json::array();
  for (int j = 0; j < 4; ++j) {
    Json p = {
        {"name", names[j]}, {"pointers", {ptrs[j]}}, {"start", start[j]}, {"lower", lo[j]}, {"upper", hi[j]}};
    if (j == 2) p["mode"] = "factor";
    ps.push_back(p);
  }
  return ps;
}

const double kTruth[] = {200, 3000, 1, 5};
const double kStart[] = {400, 1500, 2, 2.5};
const char* kColumns[] = {"lungs.volume_m3", "abdomen_compartment.pressure_Pa"};

std::string WriteConfig(const std::string& dir, const Json& data, const double* start,
                        const std::string& name) {
  Json c = {{"format", "respira-calibration"},
            {"version", 1},
            {"scene", dir + "/scene.json"},
            {"simulation", {{"duration_s", g_duration_s}, {"time_step_s", 0.001}}},
            {"parameters", Params(start)},
            {"data", data},
            {"solver", {{"max_iterations", 30}}}};
  const std::string path = dir + "/" + name;
  std::ofstream(path) << c.dump(1);
  return path;
}

// The twin's data files (the simulation at the truth), written once.
std::string TwinConfig() {
  static const std::string path = [] {
    const std::string dir = Dir();
    const int rows = 101;
    Json zeros = Json::array();
    for (int k = 0; k < 2; ++k) {
      std::ofstream f(dir + "/zero_" + std::to_string(k) + ".csv");
      f << "time_s," << kColumns[k] << "\n";
      for (int i = 0; i < rows; ++i) f << g_duration_s * i / (rows - 1) << ",0\n";
      zeros.push_back({{"kind", "monitor"},
                       {"file", "zero_" + std::to_string(k) + ".csv"},
                       {"columns", {{kColumns[k], 1}}},
                       {"sigma", 1}});
    }
    respira::calibration::Calibration truth(
        respira::calibration::LoadCalibrationConfig(WriteConfig(dir, zeros, kTruth, "truth.json")));
    Eigen::VectorXd r;
    truth.Residuals({kTruth[0], kTruth[1], kTruth[2], kTruth[3]}, Derivatives::kCentral, &r, nullptr);
    Json data = Json::array();
    for (int k = 0; k < 2; ++k) {
      const Eigen::VectorXd y = r.segment(k * rows, rows);
      std::ofstream f(dir + "/twin_" + std::to_string(k) + ".csv");
      f.precision(17);
      f << "time_s," << kColumns[k] << "\n";
      for (int i = 0; i < rows; ++i) f << g_duration_s * i / (rows - 1) << "," << y(i) << "\n";
      data.push_back({{"kind", "monitor"},
                      {"file", "twin_" + std::to_string(k) + ".csv"},
                      {"columns", {{kColumns[k], 1}}},
                      {"sigma", 1e-3 * (y.maxCoeff() - y.minCoeff())}});
    }
    return WriteConfig(dir, data, kStart, "twin.json");
  }();
  return path;
}

void BM_TwinTrunkCalibration(benchmark::State& state) {
  const Derivatives d = static_cast<Derivatives>(state.range(0));
  respira::calibration::CalibrationConfig config = respira::calibration::LoadCalibrationConfig(TwinConfig());
  config.solver.derivatives = d;
  config.solver.bootstrap_resamples = 0;
  respira::calibration::CalibrationSummary s;
  for (auto _ : state) {
    respira::calibration::Calibration fit(config);
    s = fit.Solve();
  }
  const double per_double = s.double_simulations > 0 ? s.double_simulation_wall_s / s.double_simulations : 0;
  const double equivalents =
      s.double_simulations + (per_double > 0 ? s.jet_simulation_wall_s / per_double : 0.0);
  double worst = 0;
  for (int j = 0; j < 4; ++j) worst = std::max(worst, std::abs(s.parameters[j].value / kTruth[j] - 1));
  state.counters["iterations"] = s.iterations;
  state.counters["double_sims"] = s.double_simulations;
  state.counters["jet_sims"] = s.jet_simulations;
  state.counters["sim_equivalents"] = equivalents;
  state.counters["fit_wall_s"] = s.wall_time_s;
  state.counters["worst_rel_error"] = worst;
  state.counters["converged"] = s.converged;
  state.SetLabel(respira::calibration::DerivativesToString(d));
}
BENCHMARK(BM_TwinTrunkCalibration)
    ->Arg(static_cast<int>(Derivatives::kExact))
    ->Arg(static_cast<int>(Derivatives::kCentral))
    ->Arg(static_cast<int>(Derivatives::kForward))
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

}  // namespace

int main(int argc, char** argv) {
  // Our own flags first (Google Benchmark rejects unknown ones).
  int out = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--mean-edge-m" && i + 1 < argc)
      g_mean_edge = argv[++i];
    else if (a == "--duration-s" && i + 1 < argc)
      g_duration_s = g_period_s = std::atof(argv[++i]);
    else
      argv[out++] = argv[i];
  }
  argc = out;
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
