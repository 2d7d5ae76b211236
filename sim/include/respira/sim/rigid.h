#pragma once
// Rigid solid regions (bones) and the joints between them.
//
// A rigid region's elements are slaved to a rigid body: at rest each element
// is coded by its offset r_e in the body frame, and every step it is placed at
//   x_e = c + R r_e,   v_e = v + omega x (x_e - c)
// so pairwise distances are constant to round-off. The forces on the elements
// (from the viscous medium, elastic regions sharing them, links, loads) are
// summed into a force F and a torque tau about the centre of mass c; gravity
// acts on the body mass at c.
//
// Integration (both integrator types): semi-implicit, angular-momentum
// conserving update
//   v += dt F / M,  c += dt v,
//   L += dt tau,  omega = I_w^-1 L,  q <- exp(omega dt / 2) q,  then
//   omega = I_w'^-1 L with the new inertia I_w' = R' I_body R'^T,
// so a torque-free body keeps L exactly and precesses as Euler's equations
// say (tested against the analytic precession rate).
//
// Motion: free; fixed (never moves); driven (rotation by angle(t) about an
// axis through a pivot, plus a translation factor(t) * translation_m, from
// the rest pose).
//
// Joints are position constraints projected in the constraint phase, in the
// manner of Mueller et al. 2020 ("Detailed rigid body simulation with
// extended position based dynamics"): a positional correction along the
// error direction n with generalised inverse masses
//   w = 1/M + (r x n)^T I_w^-1 (r x n),
// swept in turn with the other constraints until every joint error is below
// its tolerance. Ball joints keep two anchor points together; hinges also keep
// two axes aligned. A fixed or driven body has zero inverse mass.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "respira/sim/geometry.h"
#include "respira/sim/time_function.h"
#include "respira/sim/types.h"

namespace respira::sim {

// Mass properties of a closed, outward-oriented triangulated solid of uniform
// density (kg/m^3), by the divergence theorem over the tetrahedra (origin,
// a, b, c). Inertia is about the centre of mass, in the mesh frame (kg m^2).
struct MassProperties {
  double volume_m3 = 0.0;
  double mass_kg = 0.0;
  Eigen::Vector3d centre_of_mass_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia_kg_m2 = Eigen::Matrix3d::Zero();
};
MassProperties ComputeMassProperties(const Eigen::MatrixX3d& V, const MatrixX3i& F, double density_kg_per_m3);

enum class RigidMotion { kFree, kFixed, kDriven };
const char* RigidMotionToString(RigidMotion m);  // "free", "fixed", "driven"
bool RigidMotionFromString(const std::string& s, RigidMotion* m);

template <typename T>
struct RigidBody {
  std::string name;
  int region = -1;
  RigidMotion motion = RigidMotion::kFree;
  T mass_kg = T(1);
  Eigen::Matrix<T, 3, 3> inertia_body_kg_m2 = Eigen::Matrix<T, 3, 3>::Identity();  // about the centre
  // State.
  Vec3<T> centre_m = Vec3<T>::Zero();
  Eigen::Quaternion<T> orientation = Eigen::Quaternion<T>::Identity();  // body -> world
  Vec3<T> velocity_m_per_s = Vec3<T>::Zero();
  Vec3<T> angular_velocity_rad_per_s = Vec3<T>::Zero();  // world frame
  // Rest data.
  std::vector<Index> elements;
  Matrix3X<double> offsets_body_m;  // 3 by #elements
  Eigen::Vector3d rest_centre_m = Eigen::Vector3d::Zero();
  // Driven motion (kDriven), from the rest pose.
  Eigen::Vector3d drive_axis = Eigen::Vector3d::UnitX();
  Eigen::Vector3d drive_pivot_m = Eigen::Vector3d::Zero();
  PiecewiseLinear drive_angle_rad;  // value in radians
  Eigen::Vector3d drive_translation_m = Eigen::Vector3d::Zero();
  PiecewiseLinear drive_translation_factor;

  Eigen::Matrix<T, 3, 3> InertiaWorld() const {
    const Eigen::Matrix<T, 3, 3> R = orientation.toRotationMatrix();
    return R * inertia_body_kg_m2 * R.transpose();
  }
  Vec3<T> AngularMomentum() const { return InertiaWorld() * angular_velocity_rad_per_s; }
  bool movable() const { return motion == RigidMotion::kFree; }
};

enum class JointType { kBall, kHinge };
const char* JointTypeToString(JointType t);  // "ball", "hinge"

// A joint between bodies a and b (b = -1: the world). Anchors and axes are
// stored in each body's frame (for the world: in world coordinates).
struct Joint {
  std::string name;
  JointType type = JointType::kBall;
  int body_a = -1, body_b = -1;
  Eigen::Vector3d anchor_a_body_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d anchor_b_body_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis_a_body = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d axis_b_body = Eigen::Vector3d::UnitZ();
  double tolerance_m = 1e-10;  // position error allowed after projection
};

// Rotates q by the rotation vector theta (rad, world frame): exp(theta/2) q.
template <typename T>
Eigen::Quaternion<T> RotateByVector(const Eigen::Quaternion<T>& q, const Vec3<T>& theta) {
  const T angle2 = theta.squaredNorm();
  Eigen::Quaternion<T> dq;
  if (ValueOf(angle2) < 1e-24) {
    // First order, exact enough below 1e-12 rad and smooth for Jets.
    dq = Eigen::Quaternion<T>(T(1), T(0.5) * theta.x(), T(0.5) * theta.y(), T(0.5) * theta.z());
  } else {
    const T angle = Sqrt(angle2);
    using std::cos;
    using std::sin;
    const T s = sin(T(0.5) * angle) / angle;
    dq = Eigen::Quaternion<T>(cos(T(0.5) * angle), s * theta.x(), s * theta.y(), s * theta.z());
  }
  Eigen::Quaternion<T> out = dq * q;
  out.normalize();
  return out;
}

// One free-body update with force F (N) and torque tau (N m) about the centre.
template <typename T>
void IntegrateRigidBody(RigidBody<T>* b, const Vec3<T>& force_N, const Vec3<T>& torque_N_m, double dt) {
  const T h = T(dt);
  b->velocity_m_per_s += h * force_N / b->mass_kg;
  b->centre_m += h * b->velocity_m_per_s;
  const Vec3<T> L = b->AngularMomentum() + h * torque_N_m;
  const Vec3<T> omega = b->InertiaWorld().inverse() * L;
  b->orientation = RotateByVector(b->orientation, Vec3<T>(h * omega));
  b->angular_velocity_rad_per_s = b->InertiaWorld().inverse() * L;
}

// World position of a body-frame point.
template <typename T>
Vec3<T> BodyToWorld(const RigidBody<T>& b, const Eigen::Vector3d& p_body) {
  return b.centre_m + b.orientation * p_body.template cast<T>();
}

}  // namespace respira::sim
