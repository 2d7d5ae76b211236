#pragma once
// Shared fixtures of the sim tests: point-mass models, icospheres, energies.
#include <random>

#include <Eigen/Geometry>

#include "respira/sim/builder.h"
#include "respira/sim/geometry.h"
#include "respira/sim/shape_memory.h"
#include "respira/sim/simulator.h"

namespace respira::sim::testing {

// One free element at x0 (m) with velocity v0 (m/s): no regions.
inline Model<double> PointMass(double mass_kg, const Eigen::Vector3d& x0, const Eigen::Vector3d& v0,
                               double damping_N_s_per_m = 0.0) {
  Model<double> m;
  m.x = x0;
  m.v = v0;
  m.x_rest = m.x;
  m.mass_kg = {mass_kg};
  m.damping_N_s_per_m = {damping_N_s_per_m};
  m.fixed = {0};
  return m;
}

struct SphereSpec {
  int subdivisions = 2;  // 162 nodes
  double radius_m = 0.05;
  double mass_kg = 0.1;
  double k_N_per_m = 100.0;
  double damping_N_s_per_m = 0.0;
  bool incompressible = false;
};

inline Model<double> ElasticSphere(const SphereSpec& s, ModelBuilder* builder_out = nullptr) {
  Eigen::MatrixX3d V;
  MatrixX3i F;
  MakeIcosphere(s.subdivisions, s.radius_m, Eigen::Vector3d::Zero(), &V, &F);
  ModelBuilder b;
  RegionParameters p;
  p.mass_kg = s.mass_kg;
  p.k_elasticity_N_per_m = s.k_N_per_m;
  p.damping_N_s_per_m = s.damping_N_s_per_m;
  p.require_closed = true;
  b.AddRegion("sphere", V, F, p);
  if (s.incompressible) b.AddCompartment("sphere", {"sphere"});
  Model<double> m = b.Build();
  if (builder_out) *builder_out = b;
  return m;
}

// sum over the region's nodes l of node_energy(l, |P_l - T_l|^2), with T_l
// from ShapeMemoryTarget (J).
template <typename T, typename NodeEnergy>
T SumOverShapeMemoryNodes(const Region<T>& r, const Matrix3X<T>& x, NodeEnergy node_energy) {
  const ShapeMemory<T>& sm = r.memory;
  T e = T(0);
  for (size_t l = 0; l < r.elements.size(); ++l) {
    const int b = sm.ring_offset[l], n = sm.ring_offset[l + 1] - b;
    Matrix3X<T> Q(3, n);
    for (int j = 0; j < n; ++j) Q.col(j) = x.col(sm.ring[b + j]);
    const Vec3<T> t = ShapeMemoryTarget(Q, sm.ring_closed[l] != 0, sm.alpha_m[l], sm.beta_m[l], sm.gamma_m[l]);
    e += node_energy(l, (Vec3<T>(x.col(r.elements[l])) - t).squaredNorm());
  }
  return e;
}

// E = 1/2 k sum |P_i - T_i|^2 of one region (J).
template <typename T>
T ShapeMemoryEnergy(const Region<T>& r, const Matrix3X<T>& x) {
  return SumOverShapeMemoryNodes(r, x, [&](size_t, const T& s) { return T(0.5) * r.memory.k_elasticity_N_per_m * s; });
}

// Elastic (shape-memory) forces only, at positions x.
inline Matrix3X<double> ElasticForces(const Model<double>& m, const Matrix3X<double>& x) {
  Model<double> q = m;
  q.gravity_m_per_s2.setZero();
  q.local_forces.clear();
  q.pressure_loads.clear();
  q.actuators.clear();
  std::fill(q.damping_N_s_per_m.begin(), q.damping_N_s_per_m.end(), 0.0);
  StepWorkspace<double> ws;
  ws.force.setZero(3, x.cols());
  ws.memory_self.resize(q.regions.size());
  ws.memory_ring.resize(q.regions.size());
  for (size_t r = 0; r < q.regions.size(); ++r) {
    ws.memory_self[r].setZero(3, q.regions[r].elements.size());
    ws.memory_ring[r].setZero(3, q.regions[r].memory.ring.size());
  }
  const Matrix3X<double> v0 = Matrix3X<double>::Zero(3, x.cols());
  ComputeForces(q, x, v0, 0.0, ParallelOptions{}, false, &ws);
  return ws.force;
}

inline Eigen::Matrix3d RandomRotation(std::mt19937* rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Quaterniond q(n(*rng), n(*rng), n(*rng), n(*rng));
  return q.normalized().toRotationMatrix();
}

// Closed box of edge lengths l centred at c: 8 vertices, 12 outward triangles.
inline void Box(const Eigen::Vector3d& l, const Eigen::Vector3d& c, Eigen::MatrixX3d* V, MatrixX3i* F) {
  V->resize(8, 3);
  for (int i = 0; i < 8; ++i)
    V->row(i) = (c + Eigen::Vector3d((i & 1 ? 0.5 : -0.5) * l.x(), (i & 2 ? 0.5 : -0.5) * l.y(),
                                     (i & 4 ? 0.5 : -0.5) * l.z()))
                    .transpose();
  F->resize(12, 3);
  *F << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5;
}

// Open surface: the faces of (V, F) whose vertices all satisfy keep(v).
template <typename Keep>
void CutMesh(const Eigen::MatrixX3d& V, const MatrixX3i& F, Keep keep, Eigen::MatrixX3d* Vo, MatrixX3i* Fo) {
  std::vector<int> map(V.rows(), -1);
  std::vector<Eigen::Vector3i> faces;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (keep(V.row(F(f, 0))) && keep(V.row(F(f, 1))) && keep(V.row(F(f, 2)))) faces.push_back(F.row(f));
  int n = 0;
  for (auto& t : faces)
    for (int k = 0; k < 3; ++k)
      if (map[t[k]] < 0) map[t[k]] = n++;
  Vo->resize(n, 3);
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (map[i] >= 0) Vo->row(map[i]) = V.row(i);
  Fo->resize(faces.size(), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) (*Fo)(f, k) = map[faces[f][k]];
}

// The net force sum_i f_i (N) and the net torque about the origin
// sum_i x_i x f_i (N m) of a force field f on positions x (3 by n each).
struct NetForceTorque {
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();
};
inline NetForceTorque NetForceAndTorque(const Matrix3X<double>& x, const Matrix3X<double>& f) {
  NetForceTorque n;
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    n.force += f.col(i);
    n.torque += x.col(i).cross(f.col(i));
  }
  return n;
}

}  // namespace respira::sim::testing
