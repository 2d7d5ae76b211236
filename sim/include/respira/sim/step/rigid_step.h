#pragma once
// Rigid bodies inside the step (see rigid.h for the model):
//   part 1 -> SumRigidForces: element forces become body force and torque;
//   part 2 -> IntegrateRigidBodies + PlaceRigidElements;
//   part 3 -> ProjectJoints (in the constraint sweep), then elements re-placed;
//   part 4 -> body velocities of jointed bodies follow their corrected poses.
#include <cmath>

#include "respira/sim/rigid.h"
#include "respira/sim/step/workspace.h"

namespace respira::sim {

template <typename T>
void SumRigidForces(const Model<T>& model, const Matrix3X<T>& force, std::vector<Vec3<T>>* F,
                    std::vector<Vec3<T>>* tau) {
  const size_t nb = model.rigid_bodies.size();
  F->assign(nb, Vec3<T>::Zero());
  tau->assign(nb, Vec3<T>::Zero());
  for (size_t b = 0; b < nb; ++b) {
    const RigidBody<T>& body = model.rigid_bodies[b];
    Vec3<T> f = body.mass_kg * model.gravity_m_per_s2;
    Vec3<T> t = Vec3<T>::Zero();
    for (Index e : body.elements) {
      f += force.col(e);
      t += (Vec3<T>(model.x.col(e)) - body.centre_m).cross(Vec3<T>(force.col(e)));
    }
    (*F)[b] = f;
    (*tau)[b] = t;
  }
}

// Pose of a driven body at time t: rotation about the axis through the pivot,
// then the translation, from the rest pose.
template <typename T>
void DrivenPose(const RigidBody<T>& b, double t_s, Vec3<T>* centre, Eigen::Quaternion<T>* q) {
  const double angle = b.drive_angle_rad(t_s);
  const Eigen::Quaterniond R(Eigen::AngleAxisd(angle, b.drive_axis.normalized()));
  const Eigen::Vector3d c = b.drive_pivot_m + R * (b.rest_centre_m - b.drive_pivot_m) +
                            b.drive_translation_m * b.drive_translation_factor(t_s);
  *centre = c.template cast<T>();
  *q = R.template cast<T>();
}

template <typename T>
void IntegrateRigidBodies(Model<T>* model, double t_end_s, double dt, const std::vector<Vec3<T>>& F,
                          const std::vector<Vec3<T>>& tau, StepWorkspace<T>* ws) {
  ws->rigid_centre_previous.resize(model->rigid_bodies.size());
  ws->rigid_orientation_previous.resize(model->rigid_bodies.size());
  ws->rigid_corrected.assign(model->rigid_bodies.size(), 0);
  for (size_t b = 0; b < model->rigid_bodies.size(); ++b) {
    RigidBody<T>& body = model->rigid_bodies[b];
    ws->rigid_centre_previous[b] = body.centre_m;
    ws->rigid_orientation_previous[b] = body.orientation;
    switch (body.motion) {
      case RigidMotion::kFree: IntegrateRigidBody(&body, F[b], tau[b], dt); break;
      case RigidMotion::kFixed: break;
      case RigidMotion::kDriven: {
        Vec3<T> c;
        Eigen::Quaternion<T> q;
        DrivenPose(body, t_end_s, &c, &q);
        body.velocity_m_per_s = (c - body.centre_m) / T(dt);
        const Eigen::Quaternion<T> dq = q * body.orientation.conjugate();
        body.angular_velocity_rad_per_s = T(2.0 / dt) * (ValueOf(dq.w()) < 0 ? T(-1) : T(1)) * dq.vec();
        body.centre_m = c;
        body.orientation = q;
        break;
      }
    }
  }
}

template <typename T>
void PlaceRigidElements(Model<T>* model) {
  for (const RigidBody<T>& body : model->rigid_bodies) {
    const Eigen::Matrix<T, 3, 3> R = body.orientation.toRotationMatrix();
    for (size_t k = 0; k < body.elements.size(); ++k)
      model->x.col(body.elements[k]) = body.centre_m + R * body.offsets_body_m.col(k).template cast<T>();
  }
}

namespace internal {
template <typename T>
T InverseMassAlong(const RigidBody<T>* b, const Vec3<T>& r, const Vec3<T>& n) {
  if (!b || !b->movable()) return T(0);
  const Vec3<T> rn = r.cross(n);
  return T(1) / b->mass_kg + rn.dot(b->InertiaWorld().inverse() * rn);
}
template <typename T>
void ApplyPositionalImpulse(RigidBody<T>* b, const Vec3<T>& r, const Vec3<T>& p) {
  if (!b || !b->movable()) return;
  b->centre_m += p / b->mass_kg;
  b->orientation = RotateByVector(b->orientation, Vec3<T>(b->InertiaWorld().inverse() * r.cross(p)));
}
template <typename T>
T InverseInertiaAlong(const RigidBody<T>* b, const Vec3<T>& n) {
  if (!b || !b->movable()) return T(0);
  return n.dot(b->InertiaWorld().inverse() * n);
}
template <typename T>
void ApplyAngularImpulse(RigidBody<T>* b, const Vec3<T>& L) {
  if (!b || !b->movable()) return;
  b->orientation = RotateByVector(b->orientation, Vec3<T>(b->InertiaWorld().inverse() * L));
}
}  // namespace internal

// One Gauss-Seidel sweep over the joints. Returns the largest anchor error
// (m) before the sweep's corrections; marks corrected bodies.
template <typename T>
double ProjectJoints(Model<T>* model, StepWorkspace<T>* ws) {
  double worst = 0;
  for (const Joint& j : model->joints) {
    RigidBody<T>* a = j.body_a >= 0 ? &model->rigid_bodies[j.body_a] : nullptr;
    RigidBody<T>* b = j.body_b >= 0 ? &model->rigid_bodies[j.body_b] : nullptr;
    auto anchor = [](RigidBody<T>* body, const Eigen::Vector3d& p) -> Vec3<T> {
      return body ? BodyToWorld(*body, p) : Vec3<T>(p.template cast<T>());
    };
    // Position: bring the two anchors together. The correction is linear in
    // the rotation, so it leaves an O(angle^2) remainder: a few local
    // repetitions remove it before the sweep moves on (Gauss-Seidel across
    // joints then converges at the rate of their coupling alone).
    for (int local = 0; local < 4; ++local) {
    const Vec3<T> pa = anchor(a, j.anchor_a_body_m), pb = anchor(b, j.anchor_b_body_m);
    const Vec3<T> d = pb - pa;
    const T c = Sqrt(d.squaredNorm());
    if (local == 0) worst = std::max(worst, ValueOf(c));
    if (ValueOf(c) <= 0.01 * j.tolerance_m) break;
    {
      const Vec3<T> n = d / c;
      const Vec3<T> ra = a ? Vec3<T>(pa - a->centre_m) : Vec3<T>::Zero();
      const Vec3<T> rb = b ? Vec3<T>(pb - b->centre_m) : Vec3<T>::Zero();
      const T w = internal::InverseMassAlong(a, ra, n) + internal::InverseMassAlong(b, rb, n);
      if (ValueOf(w) > 0) {
        const Vec3<T> p = (c / w) * n;
        internal::ApplyPositionalImpulse(a, ra, p);
        internal::ApplyPositionalImpulse(b, rb, Vec3<T>(-p));
      }
    }
    }
    if (j.type == JointType::kHinge) for (int local = 0; local < 4; ++local) {
      // Axes: rotate so that axis_a and axis_b coincide.
      const Vec3<T> ua = a ? Vec3<T>(a->orientation * j.axis_a_body.template cast<T>())
                           : Vec3<T>(j.axis_a_body.template cast<T>());
      const Vec3<T> ub = b ? Vec3<T>(b->orientation * j.axis_b_body.template cast<T>())
                           : Vec3<T>(j.axis_b_body.template cast<T>());
      const Vec3<T> e = ua.cross(ub);
      const T s = Sqrt(e.squaredNorm());
      if (ValueOf(s) <= 0.01 * j.tolerance_m) break;
      {
        const Vec3<T> n = e / s;
        using std::asin;
        const T theta = ValueOf(s) < 1.0 ? T(asin(s)) : T(0.5 * M_PI);
        const T w = internal::InverseInertiaAlong(a, n) + internal::InverseInertiaAlong(b, n);
        if (ValueOf(w) > 0) {
          const Vec3<T> L = (theta / w) * n;
          internal::ApplyAngularImpulse(a, L);
          internal::ApplyAngularImpulse(b, Vec3<T>(-L));
        }
      }
    }
    if (j.body_a >= 0) ws->rigid_corrected[j.body_a] = 1;
    if (j.body_b >= 0) ws->rigid_corrected[j.body_b] = 1;
  }
  return worst;
}

// Largest joint anchor error (m) of the current poses.
template <typename T>
double JointError(const Model<T>& model) {
  double worst = 0;
  for (const Joint& j : model.joints) {
    const RigidBody<T>* a = j.body_a >= 0 ? &model.rigid_bodies[j.body_a] : nullptr;
    const RigidBody<T>* b = j.body_b >= 0 ? &model.rigid_bodies[j.body_b] : nullptr;
    const Vec3<T> pa = a ? BodyToWorld(*a, j.anchor_a_body_m) : Vec3<T>(j.anchor_a_body_m.template cast<T>());
    const Vec3<T> pb = b ? BodyToWorld(*b, j.anchor_b_body_m) : Vec3<T>(j.anchor_b_body_m.template cast<T>());
    worst = std::max(worst, ValueOf((pb - pa).norm()));
    if (j.type == JointType::kHinge) {
      const Vec3<T> ua = a ? Vec3<T>(a->orientation * j.axis_a_body.template cast<T>())
                           : Vec3<T>(j.axis_a_body.template cast<T>());
      const Vec3<T> ub = b ? Vec3<T>(b->orientation * j.axis_b_body.template cast<T>())
                           : Vec3<T>(j.axis_b_body.template cast<T>());
      // Express the axis misalignment as a distance at unit lever arm.
      worst = std::max(worst, ValueOf(ua.cross(ub).norm()) * 1.0);
    }
  }
  return worst;
}

// Part 4 for jointed bodies: velocities from the corrected poses.
template <typename T>
void AdjustRigidVelocities(Model<T>* model, double dt, const StepWorkspace<T>& ws) {
  for (size_t b = 0; b < model->rigid_bodies.size(); ++b) {
    RigidBody<T>& body = model->rigid_bodies[b];
    if (!body.movable() || !ws.rigid_corrected[b]) continue;
    body.velocity_m_per_s = (body.centre_m - ws.rigid_centre_previous[b]) / T(dt);
    Eigen::Quaternion<T> dq = body.orientation * ws.rigid_orientation_previous[b].conjugate();
    const T sign = ValueOf(dq.w()) < 0 ? T(-1) : T(1);
    body.angular_velocity_rad_per_s = T(2.0 / dt) * sign * dq.vec();
  }
}

}  // namespace respira::sim
