// Registration benchmarks (issue 9, section 6). Not part of ctest.
//  - BM_RigidStage/<method>: a 17k-point surface (the trunk's skin, sampled by
//    area) aligned to an independent 17k-point sampling of it moved by 10 deg
//    and 20 mm with 1 mm noise; respira's point-to-plane ICP (normals counted),
//    PCL's ICP and GICP, Open3D's point-to-plane ICP (normals counted) where
//    Open3D is found. One thread each. Counters: rotation and translation error.
//  - BM_FullRegistration: the default trunk to 80 markers + a 50k-point dome.
//  - BM_TrackFrames/<bones only>/<Ceres>: tracking frames per second, full
//    piecewise or bones only, the fixed-structure Gauss-Newton or (reference)
//    the per-frame Ceres problem.
// Run with OMP_NUM_THREADS=1 (Open3D's normals and ICP, PCL's GICP use OpenMP).
#include <benchmark/benchmark.h>

#include <cmath>
#include <ctime>
#include <random>

#include "registration/twin.h"
#include "respira/registration/correspondence.h"
#include "respira/registration/icp.h"
#include "respira/registration/registration.h"

#ifdef RESPIRA_BENCH_HAVE_PCL
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>
#endif
#ifdef RESPIRA_BENCH_HAVE_OPEN3D
#include <open3d/Open3D.h>
#endif

namespace {

using respira::registration::Similarity;

const respira::data_io::Scene& DefaultTrunk() {
  static const respira::data_io::Scene scene = [] {
    const std::string dir = "/tmp/respira_registration_bench_trunk";
    std::string out;
    respira::testing::RunRespira("phantom trunk --out '" + dir + "'", &out);
    return respira::data_io::LoadScene(dir + "/scene.json");
  }();
  return scene;
}

Eigen::Matrix3Xd SampleSkin(const respira::sim::Model<double>& m, int n, uint32_t seed) {
  std::mt19937 rng(seed);
  return respira::registration::testing::SampleSurface(m.x, m.regions[m.FindRegion("skin")].triangles, n,
                                                       &rng);
}

struct RigidData {
  Eigen::Matrix3Xd source, target;
  Similarity truth;  // source -> target
};

const RigidData& Rigid() {
  static const RigidData d = [] {
    RigidData r;
    const auto& m = DefaultTrunk().model;
    r.source = SampleSkin(m, 17000, 1);
    Eigen::Matrix3Xd t = SampleSkin(m, 17000, 2);
    r.truth.R =
        Eigen::AngleAxisd(10 * M_PI / 180, Eigen::Vector3d(0.2, 0.9, 0.4).normalized()).toRotationMatrix();
    r.truth.t = 0.02 * Eigen::Vector3d(0.6, 0.0, 0.8);
    std::mt19937 rng(3);
    std::normal_distribution<double> g(0, 1e-3);
    r.target.resize(3, t.cols());
    for (Eigen::Index i = 0; i < t.cols(); ++i)
      r.target.col(i) = r.truth.Apply(t.col(i)) + Eigen::Vector3d(g(rng), g(rng), g(rng));
    return r;
  }();
  return d;
}

void Report(benchmark::State& state, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  const RigidData& d = Rigid();
  state.counters["rot_err_deg"] =
      respira::registration::RotationAngle(R.transpose() * d.truth.R) * 180 / M_PI;
  // Translation error at the source centroid (independent of the origin).
  const Eigen::Vector3d c = d.source.rowwise().mean();
  state.counters["trans_err_mm"] = 1e3 * ((R * c + t) - d.truth.Apply(c)).norm();
}

void BM_RigidStage_Respira(benchmark::State& state) {
  const RigidData& d = Rigid();
  Similarity T;
  for (auto _ : state) {
    respira::registration::PointIndex index(d.target);
    const Eigen::Matrix3Xd normals =
        respira::registration::EstimateNormals(index, 10, d.target.rowwise().mean());
    T = Similarity();
    respira::registration::IcpOptions o;
    o.max_distance_m = 0.05;
    const auto s = respira::registration::AlignPointToPlane(d.source, index, normals, o, &T);
    state.counters["iterations"] = s.iterations;
    benchmark::DoNotOptimize(T);
  }
  Report(state, T.R, T.t);
}
BENCHMARK(BM_RigidStage_Respira)->Unit(benchmark::kMillisecond)->Iterations(3);

#ifdef RESPIRA_BENCH_HAVE_PCL
pcl::PointCloud<pcl::PointXYZ>::Ptr ToPcl(const Eigen::Matrix3Xd& P) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  for (Eigen::Index i = 0; i < P.cols(); ++i) c->push_back(pcl::PointXYZ(P(0, i), P(1, i), P(2, i)));
  return c;
}

template <class Reg>
void RunPcl(benchmark::State& state, Reg* reg) {
  const RigidData& d = Rigid();
  auto src = ToPcl(d.source), dst = ToPcl(d.target);
  Eigen::Matrix4f M = Eigen::Matrix4f::Identity();
  for (auto _ : state) {
    reg->setInputSource(src);
    reg->setInputTarget(dst);
    reg->setMaximumIterations(50);
    reg->setMaxCorrespondenceDistance(0.05);
    reg->setTransformationEpsilon(1e-10);
    pcl::PointCloud<pcl::PointXYZ> out;
    reg->align(out);
    M = reg->getFinalTransformation();
  }
  const Eigen::Matrix4d Md = M.cast<double>();
  Report(state, Md.topLeftCorner<3, 3>(), Md.topRightCorner<3, 1>());
}

void BM_RigidStage_PclIcp(benchmark::State& state) {
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  RunPcl(state, &icp);
}
BENCHMARK(BM_RigidStage_PclIcp)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_RigidStage_PclGicp(benchmark::State& state) {
  pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
  RunPcl(state, &gicp);
}
BENCHMARK(BM_RigidStage_PclGicp)->Unit(benchmark::kMillisecond)->Iterations(1);
#endif

#ifdef RESPIRA_BENCH_HAVE_OPEN3D
void BM_RigidStage_Open3dPointToPlane(benchmark::State& state) {
  const RigidData& d = Rigid();
  auto to = [](const Eigen::Matrix3Xd& P) {
    auto c = std::make_shared<open3d::geometry::PointCloud>();
    for (Eigen::Index i = 0; i < P.cols(); ++i) c->points_.push_back(P.col(i));
    return c;
  };
  auto src = to(d.source);
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  for (auto _ : state) {
    auto dst = to(d.target);
    dst->EstimateNormals(open3d::geometry::KDTreeSearchParamKNN(10));
    const auto r = open3d::pipelines::registration::RegistrationICP(
        *src, *dst, 0.05, Eigen::Matrix4d::Identity(),
        open3d::pipelines::registration::TransformationEstimationPointToPlane(),
        open3d::pipelines::registration::ICPConvergenceCriteria(1e-10, 1e-10, 50));
    M = r.transformation_;
  }
  Report(state, M.topLeftCorner<3, 3>(), M.topRightCorner<3, 1>());
}
BENCHMARK(BM_RigidStage_Open3dPointToPlane)->Unit(benchmark::kMillisecond)->Iterations(3);
#endif

void BM_FullRegistration(benchmark::State& state) {
  namespace rt = respira::registration::testing;
  const auto& m = DefaultTrunk().model;
  rt::SubjectOptions so;
  so.dome_points = 50000;
  const rt::Subject s = rt::MakeSubject(m, so);
  const auto p = rt::MakeProblem(m, s, true);
  respira::registration::RegistrationSummary sum;
  for (auto _ : state) {
    respira::registration::RegistrationResult r;
    sum = respira::registration::Register(p, respira::registration::RegistrationOptions(), &r);
    const rt::Errors E = rt::Measure(m, s, r.x_subject);
    state.counters["skin_near_rms_mm"] = 1e3 * E.skin_near_rms_m;
    state.counters["dome_mean_mm"] = 1e3 * E.dome_mean_m;
  }
  state.SetLabel(sum.termination_type);
}
BENCHMARK(BM_FullRegistration)->Unit(benchmark::kMillisecond)->Iterations(1);

// Tracking: 20 distinct frames (the warp growing by 2% per frame, fresh
// noise, outliers and gaps each), played forwards and backwards (neighbours
// follow each other, as in a breath) to `frames` frames. Only the tracking
// stage is timed (Track registers the reference frame first).
void BM_TrackFrames(benchmark::State& state) {
  namespace rt = respira::registration::testing;
  const auto& m = DefaultTrunk().model;
  rt::SubjectOptions so;
  so.dome_points = 2000;
  const rt::Subject ref = rt::MakeSubject(m, so);
  std::vector<respira::registration::MarkerFrame> distinct;
  for (int f = 1; f <= 20; ++f) {
    rt::SubjectOptions fo = so;
    fo.warp_gain = 1.0 + 0.02 * f;
    fo.seed = so.seed + f;
    fo.dome_points = 10;
    distinct.push_back(rt::MakeSubject(m, fo).frame);
  }
  const bool ceres = state.range(1) != 0;
  const size_t n = ceres ? 20 : 400;  // the Ceres path runs at a few frames per second
  std::vector<respira::registration::MarkerFrame> frames;
  for (size_t f = 0; f < n; ++f) {
    const size_t k = f % 40;
    frames.push_back(distinct[k < 20 ? k : 39 - k]);
  }
  const auto p = rt::MakeProblem(m, ref, true);
  respira::registration::RegistrationOptions o;
  o.track_bones_only = state.range(0) != 0;
  o.track_with_ceres = ceres;
  double track_s = 0, track_cpu_s = 0;
  for (auto _ : state) {
    // CPU time of the tracking stage: Track's minus that of the reference
    // registration alone (the same solve), since the machine may be loaded.
    const std::clock_t c0 = std::clock();
    respira::registration::RegistrationResult ref_fit;
    respira::registration::Register(p, o, &ref_fit);
    const std::clock_t c1 = std::clock();
    std::vector<respira::registration::RegistrationResult> out;
    const auto sum = respira::registration::Track(p, frames, o, &out);
    const std::clock_t c2 = std::clock();
    track_cpu_s = (static_cast<double>(c2 - c1) - static_cast<double>(c1 - c0)) / CLOCKS_PER_SEC;
    track_s = sum.stages.back().time_s;
    state.counters["outer_loops_per_frame"] = static_cast<double>(sum.stages.back().iterations) / frames.size();
    state.SetLabel(sum.termination_type + "; " + sum.stages.back().message);
  }
  state.counters["frames"] = static_cast<double>(frames.size());
  state.counters["frames_per_s"] = frames.size() / track_s;
  state.counters["frames_per_cpu_s"] = frames.size() / track_cpu_s;
}
// Arguments: {0 full piecewise tracking, 1 bones only (track_bones_only)} x
// {0 the fixed-structure Gauss-Newton, 1 the per-frame Ceres problem (reference)}.
BENCHMARK(BM_TrackFrames)
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
