// Speed of MRI import (issue 4, "Speed"): read a 256^3 float32 .nii.gz and
// extract the diaphragm dome; target < 2 s on the project's 2-core machine.
// nibabel's load(...).get_fdata() on the same file is timed in the same run
// (scripts/bench_nibabel.py, /usr/bin/python3 with Debian's python3-nibabel).
//
// The input is written once, to $RESPIRA_BENCH_DIR (default
// <tmp>/respira_bench)/thorax256_v1.nii.gz, and reused by later runs: a
// synthetic thorax-like intensity volume, 256^3 voxels of 1.5 mm, RAS: a body
// (elliptic cylinder, tissue 600) in air (0), two lungs (80) resting on
// paraboloid domes, +-20 deterministic noise so that gzip sees realistic
// float mantissas. The dome is extracted in intensity mode (threshold 300).
//
//   build/bench/import_mri_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "respira/data_io/diaphragm.h"
#include "respira/data_io/nifti.h"

namespace {

using respira::data_io::Volume;

constexpr int kN = 256;
constexpr double kVoxel_m = 0.0015;

// splitmix64 -> uniform in [-1, 1): deterministic noise per voxel.
double Noise(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  x ^= x >> 31;
  return static_cast<double>(x >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

float Thorax(double x, double y, double z, uint64_t index) {
  const double noise = 20.0 * Noise(index);
  if ((x / 0.16) * (x / 0.16) + (y / 0.11) * (y / 0.11) > 1.0) return static_cast<float>(noise);  // air
  for (int side : {-1, 1}) {
    const double xc = 0.075 * side;
    const double z0 = side > 0 ? -0.020 : -0.035;  // the right dome is higher
    const double r2 = (x - xc) * (x - xc) + y * y;
    const bool in_lung = ((x - xc) / 0.055) * ((x - xc) / 0.055) + (y / 0.075) * (y / 0.075) < 1.0 &&
                         z > z0 - r2 / (2 * 0.09);
    if (in_lung) return static_cast<float>(80.0 + noise);
  }
  return static_cast<float>(600.0 + noise);
}

std::string InputPath() {
  const char* env = std::getenv("RESPIRA_BENCH_DIR");
  const std::filesystem::path dir =
      env ? std::filesystem::path(env) : std::filesystem::temp_directory_path() / "respira_bench";
  std::filesystem::create_directories(dir);
  const std::filesystem::path path = dir / "thorax256_v1.nii.gz";
  if (!std::filesystem::exists(path)) {
    Volume v;
    v.dims = {kN, kN, kN, 1};
    v.datatype = 16;
    v.voxel_size_m = Eigen::Vector3d::Constant(kVoxel_m);
    v.T_ras_from_voxel = Eigen::Matrix4d::Identity();
    v.T_ras_from_voxel.topLeftCorner<3, 3>() *= kVoxel_m;
    v.T_ras_from_voxel.topRightCorner<3, 1>().setConstant(-0.5 * (kN - 1) * kVoxel_m);
    v.data.resize(static_cast<size_t>(kN) * kN * kN);
    uint64_t at = 0;
    for (int k = 0; k < kN; ++k)
      for (int j = 0; j < kN; ++j)
        for (int i = 0; i < kN; ++i, ++at) {
          const Eigen::Vector4d p = v.T_ras_from_voxel * Eigen::Vector4d(i, j, k, 1);
          v.data[at] = Thorax(p.x(), p.y(), p.z(), at);
        }
    respira::data_io::WriteNifti(path.string(), v);
    std::fprintf(stderr, "import_mri_bench: wrote %s (%.1f MB)\n", path.c_str(),
                 std::filesystem::file_size(path) / 1e6);
  }
  return path.string();
}

const std::string& Input() {
  static const std::string path = InputPath();
  return path;
}

respira::data_io::DiaphragmOptions Options() {
  respira::data_io::DiaphragmOptions o;
  o.threshold = 300.0;
  // Noise tilts the vertical body and lung walls: keep clearly up-facing parts.
  o.min_up_component = 0.3;
  return o;
}

void Report(benchmark::State& state, const std::vector<respira::data_io::DiaphragmPhase>& phases) {
  state.counters["triangles"] = static_cast<double>(phases.at(0).triangles);
  state.counters["area_cm2"] = phases.at(0).area_m2 * 1e4;
  state.counters["apex_z_mm"] = phases.at(0).apex_height_m * 1e3;
}

void BM_ReadNifti(benchmark::State& state) {
  const std::string& path = Input();
  for (auto _ : state) {
    Volume v = respira::data_io::ReadNifti(path);
    benchmark::DoNotOptimize(v.data.data());
  }
}

void BM_Diaphragm(benchmark::State& state) {
  const Volume v = respira::data_io::ReadNifti(Input());
  std::vector<respira::data_io::DiaphragmPhase> phases;
  for (auto _ : state) phases = respira::data_io::ExtractDiaphragm(v, Options());
  Report(state, phases);
}

// The figure: read + diaphragm surface extraction.
void BM_ReadNiftiAndDiaphragm(benchmark::State& state) {
  const std::string& path = Input();
  std::vector<respira::data_io::DiaphragmPhase> phases;
  for (auto _ : state) {
    const Volume v = respira::data_io::ReadNifti(path);
    phases = respira::data_io::ExtractDiaphragm(v, Options());
  }
  Report(state, phases);
}

// nibabel, timed by the script itself (interpreter start-up excluded).
void BM_NibabelLoadGetFdata(benchmark::State& state) {
  const std::string script = std::string(RESPIRA_TEST_DATA_DIR) + "/../../scripts/bench_nibabel.py";
  for (auto _ : state) {
    const std::string cmd = "/usr/bin/python3 " + script + " " + Input() + " --repeat 1 --seconds-only";
    std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
    double seconds = -1;
    if (!pipe || std::fscanf(pipe.get(), "%lf", &seconds) != 1 || !(seconds > 0)) {
      state.SkipWithError("scripts/bench_nibabel.py failed (python3-nibabel missing?)");
      break;
    }
    state.SetIterationTime(seconds);
  }
}

BENCHMARK(BM_ReadNifti)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_Diaphragm)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_ReadNiftiAndDiaphragm)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_NibabelLoadGetFdata)->Unit(benchmark::kMillisecond)->Iterations(3)->UseManualTime();

}  // namespace

BENCHMARK_MAIN();
