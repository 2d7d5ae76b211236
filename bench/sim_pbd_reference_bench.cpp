// The position-based-dynamics reference step of issue 13, timed side by side
// with respira's step on the same icosphere (issue 2's sphere: one elastic
// region + its incompressible compartment, gravity, a viscous medium).
//
// The reference is a PBD balloon (Mueller et al. 2007; Bender et al. 2014,
// "position-based simulation methods", section 4.4): per step
//   1. v += dt (g - c v / m);  p = x + dt v        (prediction)
//   2. one Gauss-Seidel sweep of the distance constraints |p_i - p_j| = L_ij
//      over all edges (stiffness 1, inverse masses);
//   3. one global volume correction: lambda = (V(p) - V0) / sum_i w_i |grad_i V|^2,
//      p_i -= w_i lambda grad_i V(p) (the exact gradient of the global
//      constraint, gathered from the faces);
//   4. v = (p - x) / dt;  x = p.
// Same masses, damping and rest shape as the respira model, compiled with the
// same flags, state in the same layout (Eigen 3 x n columns).
//
// BM_SideBySide alternates blocks of steps of the two (so both see the same
// machine load) and reports the CPU time of each per node-step and their
// ratio "ratio_respira_over_pbd" (issue 13's target: <= 1.0, aim 0.8). CPU
// time is this thread's (CLOCK_THREAD_CPUTIME_ID): on a loaded machine wall
// time measures the other processes.
//   build/bench/sim_pbd_reference_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>
#include <time.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <vector>

#include "respira/sim/builder.h"
#include "respira/sim/geometry.h"
#include "bench_sphere.h"
#include "respira/sim/simulator.h"

namespace {

using namespace respira::sim;

// Issue 2's sphere (bench/sim_step_bench.cpp).
Model<double> Sphere(int subdivisions) {
  return respira::bench::BenchSphere(subdivisions);
}

constexpr double kTimeStep_s = 1e-5;

class PbdBalloon {
 public:
  explicit PbdBalloon(const Model<double>& m) : x_(m.x), v_(m.v), p_(m.x), grad_(3, m.x.cols()) {
    const int n = m.num_elements();
    w_.resize(n);
    damping_.resize(n);
    for (int i = 0; i < n; ++i) {
      w_[i] = 1.0 / m.mass_kg[i];
      damping_[i] = m.damping_N_s_per_m[i];
    }
    g_ = m.gravity_m_per_s2;
    F_ = m.compartments.at(0).triangles;
    std::vector<std::pair<int, int>> e;
    for (Eigen::Index f = 0; f < F_.rows(); ++f)
      for (int k = 0; k < 3; ++k) {
        const int a = static_cast<int>(F_(f, k)), b = static_cast<int>(F_(f, (k + 1) % 3));
        e.emplace_back(std::min(a, b), std::max(a, b));
      }
    std::sort(e.begin(), e.end());
    e.erase(std::unique(e.begin(), e.end()), e.end());
    for (const auto& [a, b] : e) {
      edge_.push_back({a, b});
      rest_.push_back((x_.col(a) - x_.col(b)).norm());
    }
    v0_ = Volume(x_);
  }

  void Step(double dt) {
    const int n = static_cast<int>(x_.cols());
    for (int i = 0; i < n; ++i) {
      v_.col(i) += dt * (g_ - damping_[i] * w_[i] * v_.col(i));
      p_.col(i) = x_.col(i) + dt * v_.col(i);
    }
    for (size_t k = 0; k < edge_.size(); ++k) {
      const int a = edge_[k][0], b = edge_[k][1];
      const Eigen::Vector3d d = p_.col(a) - p_.col(b);
      const double len = d.norm();
      const double s = (len - rest_[k]) / ((w_[a] + w_[b]) * len);
      p_.col(a) -= w_[a] * s * d;
      p_.col(b) += w_[b] * s * d;
    }
    grad_.setZero();
    double six_v = 0;
    for (Eigen::Index f = 0; f < F_.rows(); ++f) {
      const Index a = F_(f, 0), b = F_(f, 1), c = F_(f, 2);
      const Eigen::Vector3d pa = p_.col(a), pb = p_.col(b), pc = p_.col(c);
      const Eigen::Vector3d bc = pb.cross(pc);
      six_v += pa.dot(bc);
      grad_.col(a) += bc;
      grad_.col(b) += pc.cross(pa);
      grad_.col(c) += pa.cross(pb);
    }
    double denominator = 0;
    for (int i = 0; i < n; ++i) denominator += w_[i] * grad_.col(i).squaredNorm();
    // grad_ holds 6 grad V: lambda for the 6-scaled gradient and volume.
    const double lambda = (six_v - 6 * v0_) / denominator;
    const double inv_dt = 1.0 / dt;
    for (int i = 0; i < n; ++i) {
      p_.col(i) -= w_[i] * lambda * grad_.col(i);
      v_.col(i) = (p_.col(i) - x_.col(i)) * inv_dt;
      x_.col(i) = p_.col(i);
    }
  }

  double Volume(const Matrix3X<double>& x) const {
    double s = 0;
    for (Eigen::Index f = 0; f < F_.rows(); ++f) s += x.col(F_(f, 0)).dot(x.col(F_(f, 1)).cross(x.col(F_(f, 2))));
    return s / 6;
  }
  double volume_error() const { return Volume(x_) / v0_ - 1; }

 private:
  Matrix3X<double> x_, v_, p_, grad_;
  std::vector<double> w_, damping_, rest_;
  std::vector<std::array<int, 2>> edge_;
  Eigen::Vector3d g_;
  Triangles F_;
  double v0_ = 0;
};

double ThreadCpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

void BM_PbdStep(benchmark::State& state) {
  Model<double> m = Sphere(static_cast<int>(state.range(0)));
  PbdBalloon pbd(m);
  for (auto _ : state) pbd.Step(kTimeStep_s);
  if (!(std::abs(pbd.volume_error()) < 1e-3)) state.SkipWithError("PBD balloon lost its volume");
  state.counters["nodes"] = m.num_elements();
  state.counters["ns_per_node_step"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * m.num_elements() * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_RespiraStep(benchmark::State& state) {
  Model<double> m = Sphere(static_cast<int>(state.range(0)));
  SimulationOptions o;
  o.time_step_s = kTimeStep_s;
  Simulator<double> s(&m, o);
  for (auto _ : state)
    if (!s.Step()) state.SkipWithError("step failed");
  state.counters["nodes"] = m.num_elements();
  state.counters["ns_per_node_step"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * m.num_elements() * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// Blocks of 16 steps of each in turn; CPU time of each.
void BM_SideBySide(benchmark::State& state) {
  Model<double> m = Sphere(static_cast<int>(state.range(0)));
  Model<double> m_pbd = m;
  PbdBalloon pbd(m_pbd);
  SimulationOptions o;
  o.time_step_s = kTimeStep_s;
  Simulator<double> s(&m, o);
  constexpr int kBlock = 16;
  double respira_s = 0, pbd_s = 0;
  for (auto _ : state) {
    double t0 = ThreadCpuSeconds();
    for (int k = 0; k < kBlock; ++k)
      if (!s.Step()) state.SkipWithError("step failed");
    double t1 = ThreadCpuSeconds();
    respira_s += t1 - t0;
    for (int k = 0; k < kBlock; ++k) pbd.Step(kTimeStep_s);
    pbd_s += ThreadCpuSeconds() - t1;
  }
  const double node_steps = static_cast<double>(state.iterations()) * kBlock * m.num_elements();
  state.counters["nodes"] = m.num_elements();
  state.counters["respira_ns"] = 1e9 * respira_s / node_steps;
  state.counters["pbd_ns"] = 1e9 * pbd_s / node_steps;
  state.counters["ratio_respira_over_pbd"] = respira_s / pbd_s;
}

}  // namespace

// 2562, 10242 and 40962 nodes.
BENCHMARK(BM_PbdStep)->Arg(4)->Arg(5)->Arg(6)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RespiraStep)->Arg(4)->Arg(5)->Arg(6)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_SideBySide)->Arg(4)->Arg(5)->Arg(6)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_MAIN();
